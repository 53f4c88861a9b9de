"""Corpus programs whose motions straddle a leg's reach limit: the stretches of each kind
end where brute force says (regression figures, 1 µm of path)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.report import Report
from pkmcheck.validate import validate_program

CORPUS = Path(__file__).resolve().parents[3] / "shared" / "gcode-corpus"
UM = 1e-3  # mm


def report_of(name: str, machine: str) -> tuple[Report, np.ndarray, np.ndarray, np.ndarray]:
    """The report, and per motion its length and start and end points (machine mm)."""
    path = CORPUS / name
    if not path.exists():
        pytest.skip("the shared G-code corpus is not beside the repository")
    m = preset(machine)
    program = interpret(path.read_bytes(), m, name=name)
    report = validate_program(program, m)
    mo = program.motions
    return report, np.linalg.norm(mo.end - mo.start, axis=1), mo.start, mo.end


def stretch(report: Report, line: int, kind: str) -> tuple[int, tuple[float, float]]:
    (v,) = [v for v in report.violations if v.line == line and v.kind == kind]
    return v.motion, v.s


def test_plasmatest_lambda_max_up_to_the_reach() -> None:
    """Line 390 (326.6386, 203.9813) → (378.8848, 219.4975) on isotropic: λ_2 > 3 from the
    start up to s = 0.892657, where the reach (s = 0.893308) is still 35 µm away; it was
    reported up to 0.875 (0.96 mm missed). Line 288: λ_2 > 3 from s = 0.302158, just past
    the reach limit at 0.302099 (it was reported from 0.3046875)."""
    report, length, _, _ = report_of("linuxcnc__plasmatest.ngc", "isotropic")
    i, (a, b) = stretch(report, 390, "lambda_max")
    assert a == 0.0
    assert abs(b - 0.892657) * length[i] <= 2 * UM
    _, (u0, _) = stretch(report, 390, "unreachable")
    assert abs(u0 - 0.893308) * length[i] <= 2 * UM
    i, (a, _) = stretch(report, 288, "lambda_max")
    assert abs(a - 0.302158) * length[i] <= 2 * UM
    _, (_, u1) = stretch(report, 288, "unreachable")
    assert abs(u1 - 0.302099) * length[i] <= 2 * UM
    assert a > u1  # λ_2 ≤ 3 just inside the reach


@pytest.mark.parametrize(
    ("machine", "kind", "exit_s"),
    [("biglide", "lambda_min", 0.363159), ("isotropic", "parallel_singularity", 0.514285)],
)
def test_ugs_square_exits_where_the_mechanism_says(machine: str, kind: str, exit_s: float) -> None:
    """The ``G1 Y0`` lines from (0, 1000): the stretch starts at the reach limit and ends at
    its true exit (it ended at 0.375 on biglide, 11.8 mm too late, and at 0.515625 on
    isotropic, 1.3 mm too late, decided by values of legs clipped to their reach)."""
    report, length, start, end = report_of("ugs__square.nc", machine)
    down = {
        v.line
        for v in report.violations
        if start[v.motion][1] == 1000.0 and end[v.motion][1] == 0.0 and start[v.motion][0] == 0.0
    }
    assert len(down) >= 5
    for line in sorted(down):
        i, (a, b) = stretch(report, line, kind)
        _, (_, u1) = stretch(report, line, "unreachable")
        assert a == u1
        assert abs(b - exit_s) * length[i] <= 2 * UM, (line, b)

"""Every corpus program that interprets validates on the presets, and what it reports is
true: sampled motions' stretches against the brute-force oracle, every motion end inside
the summary's joint ranges, the margin the closest approach to a joint limit or the Z
travel."""

from __future__ import annotations

import numpy as np
import pytest

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.report import Report
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine
from tests.support.bruteforce import mechanism, table_points
from tests.support.references import corpus_files

from .test_bruteforce import compare

#: Motions per preset compared with brute force: half with a reported violation.
SAMPLED = 8
#: Ends of random stretches may sit within the engine's decision band (ε = 1e-9) of the
#: true ones: a few nm of path.
SLACK_MM = 1e-5


@pytest.mark.slow
@pytest.mark.parametrize("name", ["isotropic", "biglide", "ppp"])
def test_corpus_validates(name: str) -> None:
    files = [p for p in corpus_files() if p.suffix in {".nc", ".ngc", ".gcode"}]
    machine = resolve_machine(preset(name))
    rng = np.random.default_rng(11)
    validated = 0
    runs: list[tuple[Report, object, str]] = []
    for path in files:
        try:
            program = interpret(path.read_bytes(), machine, name=path.name)
        except GcodeError:
            continue  # unsupported constructs: the interpreter's tests cover them
        report = validate_program(program, machine)
        motions = program.motions
        assert report.program.motions == len(motions)
        assert report.ok == (report.summary.errors == 0)
        assert report.summary.errors + report.summary.warnings == len(report.violations)
        validated += 1
        if not len(motions):
            continue
        runs.append((report, motions, path.name))
        # every reachable motion end is inside the summary's ranges
        s = report.summary
        assert s.joints is not None and s.margin_mm is not None
        ends = mechanism(report.machine, table_points(report.machine, motions.end[:, 0:2]))
        ok = ~np.isnan(ends.joints).any(axis=1)
        for ax in range(2):
            lo, hi = s.joints[f"rho{ax + 1}"]
            assert lo - 1e-6 <= ends.joints[ok, ax].min(), (path.name, ax)
            assert ends.joints[ok, ax].max() <= hi + 1e-6, (path.name, ax)
        zlo, zhi = s.joints["rho3"]
        assert zlo - 1e-9 <= motions.end[:, 2].min() and motions.end[:, 2].max() <= zhi + 1e-9
        # the margin is the closest approach of ρ_1, ρ_2, Z to their limits
        assert report.machine.joint_limits is not None
        lim = [*report.machine.joint_limits, report.machine.z_travel]
        closest = min(min(s.joints[f"rho{k + 1}"][0] - lim[k][0],
                          lim[k][1] - s.joints[f"rho{k + 1}"][1]) for k in range(3))
        assert s.margin_mm == pytest.approx(closest, abs=1e-6), path.name
    assert validated >= 20
    # sampled motions against brute force: their stretches, entry and exit to 1 µm
    violated = [(r, m, v.motion, p) for r, m, p in runs for v in r.violations]
    clean = [(r, m, int(k), p) for r, m, p in runs for k in rng.choice(len(m), 2)]  # type: ignore[arg-type]
    picks = [violated[k] for k in rng.permutation(len(violated))[: SAMPLED // 2]]
    picks += [clean[k] for k in rng.permutation(len(clean))[: SAMPLED - len(picks)]]
    assert len(picks) == SAMPLED
    for report, motions, i, _ in picks:
        compare(report, motions, i, samples=200_000, slack_mm=SLACK_MM)  # type: ignore[arg-type]

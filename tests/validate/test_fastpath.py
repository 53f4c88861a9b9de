"""The fast pass (certified tiles for short lines) against brute force, on chains of short
CAM-like moves that graze limits; and program coordinates under a G10 L2 R rotation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import InterpretedProgram
from pkmcheck.kinematics import preset
from pkmcheck.report import KINDS
from pkmcheck.validate import validate_program
from tests.support.bruteforce import make_motions

from .test_bruteforce import RHO1_MIN, compare, iso, machine_xy


def _chain(points: np.ndarray, **extra: object) -> list[dict[str, object]]:
    return [
        {"start": tuple(points[k]), "end": tuple(points[k + 1]), **extra}
        for k in range(points.shape[0] - 1)
    ]


@pytest.mark.parametrize(
    ("depth", "violated"),
    [(5e-4, True), (-1e-3, False)],
    ids=["graze-0.5um-deep", "kept-1um-inside"],
)
def test_chain_of_short_lines_grazing_a_joint_limit(depth: float, violated: bool) -> None:
    """1600 moves of 0.05 mm along the table line of test_line_interior_joint_extremum:
    ρ_1 dips to its minimum inside one short move; the limit is grazed by 0.5 µm."""
    m = iso(joint_limits=((RHO1_MIN + depth, 260.0), (-100.0, 380.0)))
    py = np.linspace(-40.0, 40.0, 1601)
    xy = np.array([machine_xy(300.0, y) for y in py])
    pts = np.column_stack([xy, np.zeros(py.size)])
    motions = make_motions(_chain(pts))
    report = validate_program(InterpretedProgram(motions, (), len(motions), "mm"), m)
    mid = np.flatnonzero(np.abs(py[:-1] + 0.025) < 1.0)  # the moves near Py = 0
    found = [compare(report, motions, int(i), samples=20_000) for i in mid]
    assert any(f["joint_limit"] for f in found) is violated
    hits = {v.motion for v in report.violations}
    assert hits <= set(mid.tolist())
    assert report.ok is not violated
    assert report.summary.joints is not None
    assert report.summary.joints["rho1"][0] == pytest.approx(RHO1_MIN, abs=1e-6)


@pytest.mark.parametrize("over", [2e-6, -2e-6])
def test_short_lines_touching_the_z_travel(over: float) -> None:
    """Short moves whose end points sit 2 µm above / below the Z travel maximum."""
    m = iso()
    z_max = m.z_travel[1]
    n = 400
    xy = np.array([machine_xy(300.0 + 0.05 * k, 0.0) for k in range(n + 1)])
    z = np.where(np.arange(n + 1) % 50 == 25, z_max + over, z_max - 0.01)
    motions = make_motions(_chain(np.column_stack([xy, z])))
    report = validate_program(InterpretedProgram(motions, (), n, "mm"), m)
    bad = sorted({v.motion for v in report.violations if v.kind == "z_limit"})
    peaks = [j for j in range(n + 1) if j % 50 == 25]
    expected = sorted(k for j in peaks for k in (j - 1, j)) if over > 0 else []
    assert bad == expected
    for i in bad[:4]:
        compare(report, motions, i, kinds=("z_limit",), samples=20_000)


def test_short_lines_at_the_joint_speed_limit() -> None:
    """Joint speed just above / below the maximum on alternate short moves."""
    m = iso(max_joint_speed=(6000.0, 6000.0, 6000.0))
    rows = []
    for k in range(200):
        a = (*machine_xy(300.0 + 0.05 * k, 10.0), 0.0)
        b = (*machine_xy(300.0 + 0.05 * (k + 1), 10.0), 0.0)
        rows.append({"start": a, "end": b, "feed": 5990.0 if k % 2 else 6100.0})
    motions = make_motions(rows)
    report = validate_program(InterpretedProgram(motions, (), len(rows), "mm"), m)
    for i in range(0, 200, 37):
        compare(report, motions, i, kinds=tuple(KINDS), samples=20_000)


def test_rotated_coordinate_system_reports_program_coordinates() -> None:
    """With G10 L2 P1 R90 the program's X is the machine's Y: the same machine path is
    programmed as X400 (rotated) or Y400 (plain); from/to/extent are in each program's
    own coordinates, i.e. turned by −90°."""
    machine = preset("isotropic")
    plain = interpret(b"G21 G90\nG1 F500 X0 Y0 Z0\nG1 X0 Y400\n", machine)
    rotated = interpret(b"G21 G90\nG10 L2 P1 R90\nG1 F500 X0 Y0 Z0\nG1 X400 Y0\n", machine)
    np.testing.assert_allclose(plain.motions.end, rotated.motions.end, atol=1e-9)
    assert rotated.motions.xy_rotation is not None
    a = validate_program(plain, machine)
    b = validate_program(rotated, machine)
    assert [v.kind for v in a.violations] == [v.kind for v in b.violations]
    assert a.violations
    for va, vb in zip(a.violations, b.violations, strict=True):
        # program (x, y) rotated: x_rot = y_plain, y_rot = −x_plain
        for pa, pb in ((va.from_, vb.from_), (va.to, vb.to)):
            assert pb[0] == pytest.approx(pa[1], abs=1e-9)
            assert pb[1] == pytest.approx(-pa[0], abs=1e-9)
            assert pb[2] == pytest.approx(pa[2], abs=1e-9)
    assert a.program.extent is not None and b.program.extent is not None
    assert b.program.extent.max[0] == pytest.approx(400.0, abs=1e-9)
    assert b.program.extent.min[1] == pytest.approx(-a.program.extent.max[0], abs=1e-9)
    assert b.program.extent.max[0] == pytest.approx(a.program.extent.max[1], abs=1e-9)
    assert math.isclose(a.program.length_mm, b.program.length_mm, rel_tol=1e-12)


def test_short_moves_well_inside_are_decided_by_the_fast_pass() -> None:
    """A random walk of 0.01–0.5 mm moves within 20 mm of the isotropic posture (λ near 1,
    joints 200 mm from their limits, 1000 mm/min): the fast pass proves moves valid on its
    own (a tenth at least; it is meant to take most of such moves) and nothing is
    reported."""
    from pkmcheck.curves import Paths
    from pkmcheck.timing import effective_feeds
    from pkmcheck.validate.fastpass import fast_pass
    from pkmcheck.validate.machine_numbers import make_setup, parse_machine

    m = iso()
    rng = np.random.default_rng(3)
    steps = rng.uniform(-1.0, 1.0, (2000, 2))
    steps *= (rng.uniform(0.01, 0.5, 2000) / np.linalg.norm(steps, axis=1))[:, None]
    walk = np.cumsum(np.vstack([np.zeros(2), steps]), axis=0)
    walk = np.clip(walk, -20.0, 20.0) + np.asarray(machine_xy(400.0, 0.0))
    motions = make_motions(_chain(np.column_stack([walk, np.zeros(walk.shape[0])])))
    paths = Paths.of(motions)
    feeds = effective_feeds(motions, m.rapid_rate, paths.length)
    fast = fast_pass(make_setup(parse_machine(m)), paths, feeds)
    assert fast.accepted.sum() >= len(motions) // 10, int(fast.accepted.sum())
    report = validate_program(InterpretedProgram(motions, (), len(motions), "mm"), m)
    assert report.ok and not report.violations


def test_chain_of_short_lines_over_an_upper_joint_limit() -> None:
    """The chain of 0.05 mm moves along Px = 300, Py ∈ [−40, 40] with ρ_1's upper limit at
    −98.5: ρ_1 = 300 − √(400² − Py²) is above it exactly where Py² > 400² − 398.5², i.e.
    |Py| > 34.609 mm. Exactly the moves reaching there are reported."""
    m = iso(joint_limits=((-150.0, -98.5), (-100.0, 380.0)))
    py = np.linspace(-40.0, 40.0, 1601)
    xy = np.array([machine_xy(300.0, y) for y in py])
    motions = make_motions(_chain(np.column_stack([xy, np.zeros(py.size)])))
    report = validate_program(InterpretedProgram(motions, (), len(motions), "mm"), m)
    edge = math.sqrt(400.0**2 - 398.5**2)
    reach_over = np.maximum(np.abs(py[:-1]), np.abs(py[1:])) > edge
    bad = sorted({v.motion for v in report.violations if v.kind == "joint_limit"})
    assert bad == np.flatnonzero(reach_over).tolist()
    for i in (bad[0], bad[-1]):
        compare(report, motions, i, kinds=("joint_limit",), samples=20_000)

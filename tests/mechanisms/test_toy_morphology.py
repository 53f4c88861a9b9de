"""A morphology defined only in tests/ (:mod:`tests.mechanisms.toy`, a PPP whose second
slide runs at 60°) through validate, fit, zone and trajectory: the seam a new morphology
plugs into, with no line of the library knowing it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pkmcheck.fit import fit_program
from pkmcheck.gcode import interpret
from pkmcheck.kinematics import MachineDescription
from pkmcheck.mechanisms import machine_of, morphology_names
from pkmcheck.report import Report
from pkmcheck.trajectory import joint_trajectory
from pkmcheck.validate import FLOOR_MM, validate_program
from pkmcheck.zone import useful_zone
from tests.mechanisms.toy import GAMMA, K_INV, LAMBDA, SkewedPpp, toy_machine
from tests.support.bruteforce import curve, path_length, stretches

#: The report promises entry and exit points to 1 µm of path.
ENTRY_TOL_MM = 1e-3

#: Lines along X and Y out of the limits and back, a fast move along Y (ρ̇_2 = F/sin γ),
#: a clockwise arc crossing both joints' upper limits, a rapid above the Z travel.
PROGRAM = (
    "G21 G90 G1 F1000 X150 Y0\n"
    "G1 X0 Y0\n"
    "G1 X0 Y150 F27000\n"
    "G2 X0 Y-80 J-115 F1000\n"
    "G0 Z60\n"
)


def _validate(source: str, machine: MachineDescription) -> tuple[Report, object]:
    program = interpret(source, machine)
    return validate_program(program, machine), program


def test_the_toy_is_registered_and_has_no_compiled_kernel() -> None:
    assert "skewed" in morphology_names()
    m = machine_of(toy_machine())
    assert isinstance(m.mechanism, SkewedPpp) and m.mechanism.kernel is None
    # its closed forms: ρ = K⁻¹ P, λ the singular values of K
    rho, ok = m.mechanism.inverse_kinematics(np.array([[50.0, 0.0], [0.5, math.sqrt(0.75)]]))
    assert ok.all()
    np.testing.assert_allclose(rho, [[50.0, 0.0], [0.0, 1.0]], atol=1e-12)
    assert pytest.approx((math.sqrt(0.5), math.sqrt(1.5))) == LAMBDA


def test_validation_is_certified_against_dense_sampling() -> None:
    machine = toy_machine()
    report, program = _validate(PROGRAM, machine)
    motions = program.motions  # type: ignore[attr-defined]
    assert not report.ok and report.verdict == "not_valid"
    got: dict[tuple[int, str, str | None], list[tuple[float, float]]] = {}
    for v in report.violations:
        got.setdefault((v.motion, v.kind, v.axis), []).append(v.s)
    lim = np.array([[-100.0, 100.0], [-100.0, 100.0]])
    expected: dict[tuple[int, str, str | None], list[tuple[float, float]]] = {}
    for i in range(len(motions)):
        def joints(s: np.ndarray, i: int = i) -> np.ndarray:
            return curve(motions, i, s)[:, :2] @ K_INV.T  # carrier: tool, origin 0

        for j, axis in enumerate(("rho1", "rho2")):
            out = stretches(lambda s, j=j: (joints(s)[:, j] < lim[j, 0])
                            | (joints(s)[:, j] > lim[j, 1]), n=20001)
            if out:
                expected[(i, "joint_limit", axis)] = out
        z = stretches(lambda s, i=i: np.abs(curve(motions, i, s)[:, 2]) > 50.0, n=20001)
        if z:
            expected[(i, "z_limit", "rho3")] = z
    expected[(2, "joint_speed", "rho2")] = [(0.0, 1.0)]  # 27000 / sin 60° > 30000 mm/min
    assert set(got) == set(expected)
    for key, spans in expected.items():
        assert len(got[key]) == len(spans), key
        length = path_length(motions, key[0])
        for (a, b), (c, d) in zip(sorted(got[key]), spans, strict=True):
            # reported stretches hold the true one, their ends within 1 µm of path
            assert a <= c + 1e-12 and b >= d - 1e-12, key
            assert (c - a) * length <= ENTRY_TOL_MM and (b - d) * length <= ENTRY_TOL_MM
    # the arc leaves ρ_1's limit at the top of its bulge: ρ_1 = x − y cot γ is greatest on
    # the circle (centre (0, 35), radius 115) where its normal is (sin γ, −cos γ), at −30°,
    # which the clockwise arc from 90° to −90° passes: 115 / sin γ − 35 cot γ. The branch
    # and bound's worst is an attained value within 1e-6 mm of it
    arc = next(v for v in report.violations if v.motion == 3 and v.axis == "rho1")
    top = 115.0 / math.sin(GAMMA) - 35.0 / math.tan(GAMMA)
    assert arc.limit == 100.0 and top - 1e-6 <= arc.worst <= top + 1e-9
    speed = next(v for v in report.violations if v.kind == "joint_speed")
    assert speed.worst == pytest.approx(27000.0 / math.sin(GAMMA))
    assert speed.max_feed == pytest.approx(30000.0 * math.sin(GAMMA))
    assert report.summary.lam == pytest.approx(LAMBDA)
    assert FLOOR_MM < ENTRY_TOL_MM


def test_a_program_inside_the_limits_is_valid() -> None:
    report, _ = _validate("G21 G90 G1 F1000 X40 Y20\nG3 X-40 Y20 I-40 J0\nG1 X0 Y0\n",
                          toy_machine())
    assert report.ok and report.violations == [] and report.summary.margin_mm is not None


def test_zone_is_the_limits_and_the_workspace_their_parallelogram() -> None:
    zone = useful_zone(toy_machine())
    assert zone.verified and zone.explicit_limits
    assert zone.joint_limits == ((-100.0, 100.0), (-100.0, 100.0))
    # area of the image of the 200 mm joint square: 200² sin γ
    assert zone.workspace_area == pytest.approx(200.0**2 * math.sin(GAMMA), rel=1e-9)
    # largest square centred in the parallelogram: h (1 + cot γ) = 100 at its corners
    side = 2.0 * 100.0 / (1.0 + 1.0 / math.tan(GAMMA))
    assert zone.inscribed_square.side == pytest.approx(side, abs=max(zone.tolerance, 0.05) * 4)
    assert zone.lambda_workspace == pytest.approx(LAMBDA)


def test_fit_finds_the_offset_where_the_toy_runs_the_program() -> None:
    # a 40 mm square whose part zero puts it across ρ_1's upper limit
    source = "G21 G90 G0 X90 Y0\nG1 F1000 X130\nY40\nX90\nY0\n"
    before, _ = _validate(source, toy_machine())
    assert not before.ok
    result = fit_program(source, toy_machine())
    assert result.fits and result.report.ok
    # the square's corners, moved by the offset found, lie inside the limits by the margin
    corners = np.array([[90.0, 0.0], [130.0, 0.0], [130.0, 40.0], [90.0, 40.0]])
    rho = (corners + np.asarray(result.offset[:2])) @ K_INV.T
    assert result.margin_mm is not None
    assert np.min(np.minimum(rho + 100.0, 100.0 - rho)) == pytest.approx(
        result.margin_mm, abs=1e-3)


def test_trajectory_is_joint_linear_where_the_mechanism_is_linear() -> None:
    machine = toy_machine()
    program = interpret("G21 G90 G1 F600 X50 Y20\nG2 X50 Y-20 I0 J-20\n", machine)
    traj = joint_trajectory(program.motions, machine, tolerance=0.01)
    # the line needs no intermediate point (its start and its end only): the joints are
    # linear in the table point
    assert int((traj.line == 1).sum()) == 2
    np.testing.assert_allclose(traj.joints[:, :2], traj.points[:, :2] @ K_INV.T, atol=1e-9)
    # along the arc the chords of the joint path, mapped back by K, stay within 0.01 mm
    arc = traj.points[traj.line == 2, :2]
    centre = np.array([50.0, 0.0])
    mids = 0.5 * (arc[1:] + arc[:-1])
    assert np.all(20.0 - np.hypot(*(mids - centre).T) <= 0.01 + 1e-9)
    assert arc.shape[0] > 3


def test_planned_joint_rates_are_the_toys_linear_map() -> None:
    # ρ = K⁻¹ P: along Y at path speed v, ρ̇ = v K⁻¹ e_y = v (−cot γ, 1/sin γ), and the
    # ramps' ρ̈ = a K⁻¹ e_y; a long move and a 0.5 mm one, certified through the toy's own
    # enclosures (its rate and acceleration bounds: the toy has no compiled kernel for
    # _lines.c): the linear map's rates are constant on each piece, so the bounds are the
    # values; under a ρ_2 velocity limit of 60 mm/s (the cruise runs at 100/sin γ = 115.5)
    # the first move is over it from v/sin γ = 60, v = a t: t = 60 sin γ / a after its start
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.dynamics import default_dynamics
    from pkmcheck.planner import joints, plan
    from pkmcheck.planner.timeline import timeline_of_plan
    from pkmcheck.timing import effective_feeds

    machine = toy_machine()
    program = interpret("G21 G90 G1 F6000 X0 Y0\nG1 Y80\nG1 Y80.5\n", machine)
    curves = curves_from_motions(program.motions)
    feeds = effective_feeds(program.motions, machine.rapid_rate, curves.length)
    profile = plan(program.motions, curves, default_dynamics(machine), feeds)
    big = np.full(3, np.inf)
    limit_v = np.array([np.inf, 60.0, np.inf])
    got = joints.certified_joint_peaks(timeline_of_plan(profile, curves), machine, limit_v, big)
    row = np.abs(K_INV[:, 1])
    moving = profile.length > 0
    assert moving.sum() == 2
    np.testing.assert_allclose(got.velocity[moving, :2], profile.peak[moving, None] * row,
                               rtol=1e-12)
    np.testing.assert_allclose(got.acceleration[moving, :2],
                               profile.acceleration[moving, None] * row, rtol=1e-12)
    np.testing.assert_allclose(row, [1.0 / math.tan(GAMMA), 1.0 / math.sin(GAMMA)])
    assert got.upper is not None
    np.testing.assert_allclose(got.upper[moving], got.peaks[moving], rtol=1e-12)
    first = np.flatnonzero(moving)[0]
    start = profile.start[first] + 60.0 * math.sin(GAMMA) / profile.acceleration[first]
    assert got.velocity_over[first, 1, 0] == pytest.approx(start, abs=1e-3)
    assert got.velocity_over[first, 1, 0] <= start
    assert np.isnan(got.velocity_over[first, 0]).all()

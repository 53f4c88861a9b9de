"""Spiral arcs: an arc whose end radius differs from its start radius, as LinuxCNC
accepts (a change of up to 0.028 mm whatever the radius, or of 0.1 % up to 2.8 mm) and
runs at the feed along the spiral's own length. Its length against quadrature, its path
speed along ``s``, and its joint speeds against the brute-force oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as hst

from pkmcheck import check_program, preset
from pkmcheck.curves import curves_from_motions, spiral_lengths
from pkmcheck.gcode.motions import MotionKind
from tests.support.bruteforce import curve_derivative, make_motions, path_length
from tests.validate.test_bruteforce import MACHINES, compare, iso, machine_xy, run


def _quadrature(r0: float, r1: float, sweep: float, rise: float) -> float:
    """∫₀¹ |M'(s)| ds by Gauss–Legendre, 64 points on each of 64 pieces."""
    x, w = np.polynomial.legendre.leggauss(64)
    edges = np.linspace(0.0, 1.0, 65)
    half = 0.5 * np.diff(edges)
    s = edges[:-1, None] + half[:, None] * (x[None, :] + 1.0)
    r = r0 + s * (r1 - r0)
    speed = np.sqrt(rise * rise + (r1 - r0) ** 2 + (r * sweep) ** 2)
    return float((speed * w[None, :]).sum(axis=1) @ half)


@settings(max_examples=300, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(
    log_r=hst.floats(-3.0, 4.0),
    change=hst.floats(-1.0, 1.0),
    log_sweep=hst.floats(-7.0, math.log10(20 * math.pi)),
    rise=hst.sampled_from([0.0, 0.0, 1e-3, 0.5, 40.0]),
)
def test_spiral_length_is_the_integral_of_the_path_speed(
    log_r: float, change: float, log_sweep: float, rise: float
) -> None:
    r0 = 10.0**log_r
    # the largest change LinuxCNC accepts: 0.028 mm, or 0.1 % of the radius up to 2.8 mm
    most = max(2 * 0.01 * math.sqrt(2), min(1e-3 * r0, 100 * 2 * 0.01 * math.sqrt(2)))
    r1 = max(r0 + change * most, 1.27e-3)
    sweep = 10.0**log_sweep
    got = float(spiral_lengths(np.array([r0]), np.array([r1]), np.array([sweep]),
                               np.array([rise]))[0])
    assert got == pytest.approx(_quadrature(r0, r1, sweep, rise), rel=1e-12)


def test_circles_and_helices_keep_their_length_bit_for_bit() -> None:
    # no radius change: the length is √((r·|Δ|)² + rise²), the same doubles as before
    rng = np.random.default_rng(7)
    r = 10.0 ** rng.uniform(-3, 4, 1000)
    sweep = rng.uniform(-30.0, 30.0, 1000)
    rise = rng.choice([0.0, 1.0, -7.5], 1000) * rng.uniform(0, 10, 1000)
    got = spiral_lengths(r, r, sweep, rise)
    assert np.array_equal(got, np.hypot(0.5 * (r + r) * np.abs(sweep), rise))


def test_the_sliver_spiral_by_hand() -> None:
    # 38 mm, 3e-5 rad, 0.02 mm longer at its end, no rise: |M'| = √(0.02² + (r·Δ)²) with
    # r·Δ from 0.00114 to 0.0011406 mm: 0.0200324... mm (the radius change is most of it)
    (length,) = spiral_lengths(np.array([38.0]), np.array([38.02]), np.array([3e-5]),
                               np.array([0.0]))
    u0, u1, a = 38.0 * 3e-5, 38.02 * 3e-5, 0.02

    def f(u: float) -> float:
        return 0.5 * (u * math.hypot(a, u) + a * a * math.asinh(u / a))

    assert length == pytest.approx((f(u1) - f(u0)) / (u1 - u0), rel=1e-12)
    assert length == pytest.approx(math.hypot(0.02, 38.01 * 3e-5), rel=1e-6)
    assert 0.02003 < length < 0.020033


def _spiral_row(r: float, dr: float, sweep: float, rise: float = 0.0,
                centre: tuple[float, float] = (0.0, 0.0), feed: float = 1000.0
                ) -> dict[str, object]:
    cx, cy = centre
    return {
        "kind": MotionKind.ARC, "start": (cx + r, cy, 0.0),
        "end": (cx + (r + dr) * math.cos(sweep), cy + (r + dr) * math.sin(sweep), rise),
        "center": (cx, cy, 0.0), "direction": 1 if sweep > 0 else -1, "feed": feed,
    }


@pytest.mark.parametrize(("r", "dr", "sweep", "rise"), [
    (0.1, 0.028, 2.0, 0.0),  # a small arc: its radius grows by 28 %
    (5.0, -0.02, 4.0, 3.0),  # a shrinking helix
    (1000.0, 1.0, 0.3, 0.0),  # 0.1 % of a large radius
])
def test_tangent_norms_along_a_spiral(r: float, dr: float, sweep: float, rise: float) -> None:
    motions = make_motions([_spiral_row(r, dr, sweep, rise)])
    curves = curves_from_motions(motions)
    s = np.linspace(0.0, 1.0, 2001)
    m = np.zeros(s.size, dtype=np.int64)
    norms = curves.tangent_norms(m, s)
    truth = np.linalg.norm(curve_derivative(motions, 0, s), axis=1)
    np.testing.assert_allclose(norms, truth, rtol=1e-13)
    assert float(curves.length[0]) == pytest.approx(path_length(motions, 0), rel=1e-11)
    # the least over pieces: at most every value inside, attained at one end
    a = np.linspace(0.0, 0.9, 10)
    b = a + 0.1
    least = curves.least_tangent_norms(np.zeros(10, dtype=np.int64), a, b)
    for k in range(10):
        inside = curves.tangent_norms(np.zeros(101, dtype=np.int64), np.linspace(a[k], b[k], 101))
        assert least[k] <= inside.min() * (1 + 1e-15)
        assert least[k] == pytest.approx(min(inside[0], inside[-1]), rel=1e-15)


def test_joint_speeds_on_the_serial_machine_stay_at_the_feed() -> None:
    # on ppp the joints are the table axes: a tool at the feed along the path moves no
    # joint faster than the feed. The spiral grows by 28 % of its radius, so a speed taken
    # as ds/dt = F / length would be off by up to 14 % either way along it.
    m = MACHINES["ppp"].model_copy(update={"max_joint_speed": (1000.0, 1000.0, 1000.0)})
    report, motions = run(m, [_spiral_row(0.1, 0.028, 2.0, feed=995.0)])
    assert not [v for v in report.violations if v.kind == "joint_speed"]
    compare(report, motions, 0, samples=20_000, slack_mm=1e-5)
    # and at a 1 % higher feed than the joints hold the fastest joint is over: where the
    # path runs along its axis, at exactly that feed
    report, motions = run(m, [_spiral_row(0.1, 0.028, 2.0, feed=1010.0)])
    speed = [v for v in report.violations if v.kind == "joint_speed"]
    assert speed
    assert max(v.worst for v in speed) == pytest.approx(1010.0, rel=1e-8)
    compare(report, motions, 0, samples=20_000, slack_mm=1e-5)


@pytest.mark.parametrize("dr", [0.028, -0.028, 0.0])
def test_spirals_against_brute_force_on_isotropic(dr: float) -> None:
    # a 3 mm arc of 300° on the isotropic machine, slow joints: long joint-speed stretches
    m = iso(max_joint_speed=(800.0, 800.0, 15000.0))
    row = _spiral_row(3.0, dr, 300 * math.pi / 180, centre=machine_xy(300.0, 350.0),
                      feed=1500.0)
    report, motions = run(m, [row])
    assert [v for v in report.violations if v.kind == "joint_speed"]
    compare(report, motions, 0, samples=40_000, slack_mm=1e-5)


def test_a_spiral_programmed_in_gcode_is_timed_by_its_length() -> None:
    # G2 from (10, 0) about (0, 0) to a point 0.02 mm further out: LinuxCNC accepts it
    # (abs_err 0.02 ≤ 0.028 mm) and runs the spiral at F
    end = 10.02 / math.sqrt(2)
    program = f"G21 G17 G90\nG0 X10 Y0 Z0\nG2 X{end:.6f} Y{-end:.6f} I-10 J0 F600\nM2\n"
    checked = check_program(program, preset("isotropic"))
    motions = checked.program.motions
    ell = path_length(motions, 1)
    assert float(curves_from_motions(motions).length[1]) == pytest.approx(ell, rel=1e-11)
    info = checked.report.program
    straight = math.dist((0.0, 0.0, 0.0), (10.0, 0.0, 0.0))
    assert info.length_mm == pytest.approx(straight + ell, rel=1e-11)
    rapid = checked.report.machine.rapid_rate
    assert info.duration_s == pytest.approx(60 * (straight / rapid + ell / 600.0), rel=1e-11)


def test_a_spiral_trajectory_is_timed_along_its_length() -> None:
    # the time at each point of the joint trajectory is the length travelled so far over
    # the feed: on a spiral that grows by 28 %, not proportional to s (up to 14 % off)
    from pkmcheck.trajectory import joint_trajectory

    m = MACHINES["ppp"]
    row = _spiral_row(0.1, 0.028, 2.0, feed=60.0)  # 1 mm/s
    motions = make_motions([row])
    traj = joint_trajectory(motions, m, tolerance=1e-4)
    assert traj.t_s.size > 20
    s = _parameters_of(traj.points)
    x, w = np.polynomial.legendre.leggauss(64)
    for sk, tk in zip(s, traj.t_s, strict=True):
        nodes = 0.5 * sk * (x + 1.0)
        travelled = 0.5 * sk * float(
            w @ np.linalg.norm(curve_derivative(motions, 0, nodes), axis=1))
        assert tk == pytest.approx(travelled, rel=1e-9, abs=1e-12)
    assert traj.t_s[-1] == pytest.approx(path_length(motions, 0), rel=1e-11)


def _parameters_of(points: np.ndarray) -> np.ndarray:
    """``s`` of points on the spiral about the origin: the angle's fraction of 2 rad."""
    return np.clip(np.unwrap(np.arctan2(points[:, 1], points[:, 0])) / 2.0, 0.0, 1.0)

"""G64 blending between straight moves (pkmcheck.planner.blend): the blend arc's
parameters derived by hand, the junction kinds, the look-ahead against its sequential
recurrence and the trapezoids with entry and exit speeds against their closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.kinematics.machine import Dynamics
from pkmcheck.planner.blend import ARC, STOP, TANGENT, Blends, line_blends
from pkmcheck.planner.chain import blended_lines
from pkmcheck.planner.joints import certified_joint_peaks
from pkmcheck.planner.lookahead import final_speeds, trapezoid_times

AXIS_V = np.array([250.0, 250.0, 250.0])
AXIS_A = np.array([2000.0, 2000.0, 2000.0])
#: the axes above, the joints at 100 mm/s and 1000 mm/s², a 1 ms servo period
DYNAMICS = Dynamics(max_linear_velocity=250.0, max_linear_acceleration=2000.0,
                    axis_max_velocity=(250.0, 250.0, 250.0),
                    axis_max_acceleration=(2000.0, 2000.0, 2000.0),
                    joint_max_velocity=(100.0, 100.0, 100.0),
                    joint_max_acceleration=(1000.0, 1000.0, 1000.0))


def corner(points: list[tuple[float, float]], feed: float, p: float,
           blending: bool = True) -> tuple[Blends, np.ndarray]:
    pts = np.array([[x, y, 0.0] for x, y in points])
    start, end = pts[:-1], pts[1:]
    n = start.shape[0]
    d = end - start
    length = np.sqrt((d * d).sum(axis=1))
    # a move's limits by the axes' rule: its largest component at the axis limit
    scale = length / np.abs(d).max(axis=1)
    blends = line_blends(start, end, np.full(n, feed), 250.0 * scale, 2000.0 * scale,
                         np.full(n, p), np.full(n - 1, blending), AXIS_V, AXIS_A, 1e-3)
    return blends, length


@pytest.mark.parametrize("p", [0.01, 1.0])
def test_a_right_angle_is_blended_by_the_tolerance(p: float) -> None:
    b, _ = corner([(0, 0), (100, 0), (100, 100)], feed=100.0, p=p)
    assert b.kind.tolist() == [ARC]
    # θ = π/4: the arc may run d = cos θ · P / (1 − sin θ) = P (1 + √2) along each line,
    # its radius tan θ · d = d, its speed √(√3/2 · 2000 · R); then R = v²/a_n again
    d = p * (1.0 + math.sqrt(2.0))
    v = math.sqrt(math.sqrt(3.0) / 2.0 * 2000.0 * d)
    assert b.theta[0] == pytest.approx(math.pi / 4)
    assert b.trim[0] == pytest.approx(d, rel=1e-12)
    assert b.radius[0] == pytest.approx(d, rel=1e-12)
    assert b.speed[0] == pytest.approx(v, rel=1e-12)
    assert b.target[0] == pytest.approx(v, rel=1e-12)
    assert b.arc_length[0] == pytest.approx(d * math.pi / 2, rel=1e-12)
    assert b.acceleration[0] == pytest.approx(2000.0)


def test_a_short_segment_limits_the_blend_to_half_of_it() -> None:
    # a 1 mm leg: the tolerance (1 mm) would take 2.41 mm, the leg's quarter 0.25 mm
    # is the tolerance, d = 0.25 (1 + √2), at most half the leg (0.5 mm)
    b, _ = corner([(0, 0), (100, 0), (100, 1), (0, 1)], feed=200.0, p=1.0)
    d = min(0.25 * (1.0 + math.sqrt(2.0)), 0.5)
    assert b.kind.tolist() == [ARC, ARC]
    assert b.trim == pytest.approx([d, d], rel=1e-12)


def test_straight_on_is_tangent_a_reversal_stops_exact_stop_stops() -> None:
    # 0.01° of turn: the kink's acceleration (100 mm/s per ms + 2000) × 1.7e-4 is
    # 0.0087 of the axes' 2000, below the ratio 0.1: carried through at the feed
    b, _ = corner([(0, 0), (100, 0), (200, 100 * math.tan(math.radians(0.01)))],
                  feed=100.0, p=0.01)
    assert b.kind.tolist() == [TANGENT]
    assert b.kink_speed[0] == pytest.approx(100.0)
    turn = math.radians(0.01)
    assert b.kink_reduce[0] == pytest.approx((100.0 / 1e-3 + 2000.0) * math.sin(turn)
                                             / 2000.0, rel=1e-3)
    back, _ = corner([(0, 0), (100, 0), (0, 0.5)], feed=100.0, p=0.01)
    assert back.kind.tolist() == [STOP]
    exact, _ = corner([(0, 0), (100, 0), (100, 100)], feed=100.0, p=0.01, blending=False)
    assert exact.kind.tolist() == [STOP] and exact.trim[0] == 0.0


def sequential(length: np.ndarray, acc: np.ndarray, maxvel: np.ndarray,
               target: np.ndarray, tangent: np.ndarray, kink: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """The look-ahead's recurrence walked one segment at a time, and the runtime's (its
    end speed at most the look-ahead's and the two targets, what it reaches from the
    previous end, and at least what it can brake to from there)."""
    m = length.size
    vf = np.zeros(m)
    for i in range(m - 2, -1, -1):
        if tangent[i]:
            vf[i] = min(math.sqrt(vf[i + 1] ** 2 + 2 * acc[i + 1] * length[i + 1]),
                        maxvel[i], maxvel[i + 1], kink[i])
    e = np.zeros(m)
    prev = 0.0
    for i in range(m):
        nxt = target[i + 1] if i + 1 < m else 0.0
        cap = min(vf[i], target[i], nxt)
        e[i] = min(cap, math.sqrt(prev**2 + 2 * acc[i] * length[i]))
        # entered too fast to slow down to it, the segment brakes all along and leaves
        # faster (tpCheckEndCondition at the saturated acceleration)
        if tangent[i] and i + 1 < m and prev**2 - 2 * acc[i] * length[i] > e[i] ** 2:
            e[i] = math.sqrt(prev**2 - 2 * acc[i] * length[i])
        prev = e[i]
    return vf, e


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 40))
def test_the_look_ahead_solves_its_recurrence(seed: int, m: int) -> None:
    rng = np.random.default_rng(seed)
    length = rng.uniform(0.01, 20.0, m)
    acc = rng.uniform(200.0, 3000.0, m)
    maxvel = rng.uniform(10.0, 250.0, m)
    target = np.minimum(maxvel, rng.uniform(5.0, 200.0, m))
    tangent = rng.random(m) < 0.8
    kink = np.where(rng.random(m) < 0.3, rng.uniform(1.0, 100.0, m), np.inf)
    planned, reached = final_speeds(length, acc, maxvel, target, tangent, kink, depth=100)
    vf, e = sequential(length, acc, maxvel, target, tangent, kink)
    assert planned == pytest.approx(vf, rel=1e-9, abs=1e-9)
    assert reached == pytest.approx(e, rel=1e-9, abs=1e-9)


def test_the_look_ahead_stops_at_its_depth() -> None:
    # 10 tangent segments of 1 mm at 1000 mm/s²: with a depth of 3, a segment's end is
    # planned when the fourth after it is the newest, taken as stopping half way:
    # v² = 2 a · 3.5 mm; the last four see the program's end
    m = 10
    planned, _ = final_speeds(np.ones(m), np.full(m, 1000.0), np.full(m, 500.0),
                              np.full(m, 500.0), np.ones(m, bool), np.full(m, np.inf),
                              depth=3)
    assert planned[:m - 4] == pytest.approx(np.full(m - 4, math.sqrt(7000.0)))
    assert planned[m - 4:] == pytest.approx(np.sqrt([6000.0, 4000.0, 2000.0, 0.0]))


def test_trapezoids_with_entry_and_exit_speeds() -> None:
    a = np.full(3, 1000.0)
    # at rest both ends, 100 mm at 100 mm/s: 0.1 s up, 0.1 s down, 90 mm of cruise
    # entering at 50, leaving at 100 (its peak): 0.05 s up and 96.25 mm at 100
    # a triangle: 1 mm from 0 to 0, peak √(1000 · 1) = 31.6 mm/s, 2 √(1/1000) s
    t, peak = trapezoid_times(np.array([100.0, 100.0, 1.0]), a,
                              np.array([100.0, 100.0, 100.0]),
                              np.array([0.0, 50.0, 0.0]), np.array([0.0, 100.0, 0.0]))
    assert t == pytest.approx([1.1, 0.05 + 0.9625, 2.0 * math.sqrt(1e-3)], rel=1e-12)
    assert peak == pytest.approx([100.0, 100.0, math.sqrt(1000.0)], rel=1e-12)


def test_a_segment_too_short_to_slow_down_carries_its_speed_into_the_next() -> None:
    """A feed drop after a short tangent segment (a blend arc): 40 mm/s into 0.1 mm at
    1000 mm/s², the next segment's target 20 mm/s. The runtime brakes all along the short
    segment and leaves it at √(40² − 2·1000·0.1) = √1400 = 37.42 mm/s; the next one
    brakes on from there at its own 2000 mm/s² to 20 mm/s, cruises and stops."""
    from pkmcheck.planner.chain import BlendedChain, _straight_curves
    from pkmcheck.planner.lookahead import trapezoid_times as times

    length = np.array([50.0, 0.1, 50.0])
    acc = np.array([2000.0, 1000.0, 2000.0])
    target = np.array([40.0, 40.0, 20.0])
    tangent = np.array([True, True, False])
    _, reached = final_speeds(length, acc, np.full(3, 250.0), target, tangent,
                              np.full(3, np.inf), depth=10)
    assert reached == pytest.approx([40.0, math.sqrt(1400.0), 0.0], rel=1e-12)
    v0 = np.concatenate([[0.0], reached[:-1]])
    t, peak = times(length, acc, target, v0, reached)
    # the short one: one ramp down, (40 − √1400)/1000 s; the next: √1400 → 20 at 2000,
    # the cruise at 20, 20 → 0 at 2000
    brake = (1400.0 - 400.0) / 4000.0
    assert peak[1:] == pytest.approx([40.0, 20.0], rel=1e-12)
    assert t[1] == pytest.approx((40.0 - math.sqrt(1400.0)) / 1000.0, rel=1e-12)
    assert t[2] == pytest.approx((math.sqrt(1400.0) - 20.0) / 2000.0
                                 + (50.0 - brake - 0.1) / 20.0 + 0.01, rel=1e-12)
    # the pieces cover their stretches: d1 − d0 = v0 T + a T²/2, braking first
    ends = np.array([[50.0, 0.0, 0.0], [50.1, 0.0, 0.0], [100.1, 0.0, 0.0]])
    straight = _straight_curves(np.concatenate([np.zeros((1, 3)), ends[:-1]]), ends)
    start = np.concatenate([[0.0], np.cumsum(t)[:-1]])
    chain = BlendedChain(
        blends=None, curves=straight, curve=np.arange(3),  # type: ignore[arg-type]
        owner=np.arange(3), offset=np.zeros(3), length=length, acceleration=acc,
        target=target, v_start=v0, v_end=reached, peak=peak, duration=t, start=start,
        motions=3)
    p = chain._pieces()
    assert p.a[3:].tolist() == [0.0, 0.0, -1000.0, -2000.0, 0.0, -2000.0]
    assert p.d1 - p.d0 == pytest.approx(p.v0 * p.duration + 0.5 * p.a * p.duration**2,
                                        abs=1e-12)


def test_a_blended_right_angle_on_the_serial_machine() -> None:
    from pkmcheck.pipeline import check_program

    machine = check_program("G0 X0 Y0\nM2\n", "ppp").report.machine
    dyn = DYNAMICS
    start = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]])
    end = np.array([[100.0, 0.0, 0.0], [100.0, 100.0, 0.0]])
    chain = blended_lines(start, end, np.full(2, 100.0), np.full(2, 250.0),
                          np.full(2, 2000.0), np.full(2, 1.0), np.array([True, False]), dyn)
    d = 1.0 + math.sqrt(2.0)  # P1 at 90°: the trim and radius (above)
    v = math.sqrt(math.sqrt(3.0) / 2.0 * 2000.0 * d)
    assert chain.owner.tolist() == [0, 0, 1]  # line, its blend arc, line
    assert chain.length == pytest.approx([100.0 - d, d * math.pi / 2, 100.0 - d])
    # the arc runs at its limit all along: entered and left at v
    assert chain.v_start[1:] == pytest.approx([v, v]) and chain.v_end[:2] == pytest.approx([v, v])
    # each line: 0 → 100 mm/s at 2000, cruise, 100 → v; the arc at v
    up, down = 100.0 / 2000.0, (100.0 - v) / 2000.0
    cruise = (100.0 - d - 100.0 * up / 2 - (100.0 + v) * down / 2) / 100.0
    assert chain.total == pytest.approx(2 * (up + down + cruise) + d * math.pi / 2 / v,
                                        rel=1e-12)
    big = np.full(3, 1e9)
    peaks = certified_joint_peaks(chain.timeline(), machine, big, big)
    # a serial machine's joints are the axes: 100 mm/s along X, and on the arc the
    # normal acceleration v²/R = √3/2 · 2000 along Y where the arc leaves the first line
    assert peaks.velocity[0, :2] == pytest.approx([100.0, v], rel=1e-9)
    assert peaks.acceleration[0, 1] == pytest.approx(math.sqrt(3.0) / 2.0 * 2000.0, rel=1e-9)
    # the second line runs along Y only (the arc's end, along X no more, is the first's)
    assert peaks.velocity[1, :2] == pytest.approx([0.0, 100.0], abs=1e-9)


def test_one_move_and_a_zero_length_one_are_exact_stops() -> None:
    dyn = DYNAMICS

    def chain(points: list[list[float]], last_g64: bool = False) -> float:
        pts = np.asarray(points)
        n = pts.shape[0] - 1
        g64 = np.arange(n) < n - 1 if not last_g64 else np.ones(n, bool)
        return blended_lines(pts[:-1], pts[1:], np.full(n, 100.0), np.full(n, 250.0),
                             np.full(n, 2000.0), np.full(n, 0.01), g64, dyn).total

    # 10 mm at 100 mm/s and 2000 mm/s²: 0.05 s up, 0.05 s down, 5 mm at 100
    assert chain([[0, 0, 0], [10, 0, 0]]) == pytest.approx(0.15, rel=1e-12)
    # queued in G64 and never followed: its parabolic end halves its acceleration,
    # 0.1 s up to 100 mm/s over 5 mm and 0.1 s down
    assert chain([[0, 0, 0], [10, 0, 0]], last_g64=True) == pytest.approx(0.2, rel=1e-12)
    # a zero-length move between: two stops, the two moves' exact-stop times
    assert chain([[0, 0, 0], [10, 0, 0], [10, 0, 0], [10, 10, 0]]) == pytest.approx(
        0.30, rel=1e-12)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 400), w=st.integers(1, 120))
def test_the_look_aheads_window_minima_are_the_shifted_passes(seed: int, m: int,
                                                               w: int) -> None:
    # the window's minimum in blocks (van Herk, Gil-Werman) against the w − 1 shifted
    # whole-array minima it replaced, bit for bit; infinities (stops) among the keys
    from pkmcheck.planner.lookahead import _window_minima

    rng = np.random.default_rng(seed)
    key = rng.standard_normal(m) * 1e3
    key[rng.random(m) < 0.1] = np.inf
    best = key.copy()
    for shift in range(1, min(w, m)):
        np.minimum(best[:-shift], key[shift:], out=best[:-shift])
    np.testing.assert_array_equal(_window_minima(key, w), best)
    i = int(rng.integers(m))
    assert _window_minima(key, w)[i] == key[i:i + w].min()

"""``_lines.c``'s fast pass where only a proof is asked for (``under_rtol=None``, a program
of more motions than the report lists): its closed forms of circular arcs and helices,
and of the runs of a motion's pieces on one curve, against dense sampling of ``ρ̇``, ``ρ̈``
along random lines, arcs in every plane and helices under random speed profiles, on
random 2-PRRs carrying the tool or the table; and the program's answer against numpy's
alone (the same decisions, windows and peaks over the limits) on blended programs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.curves import curves_from_motions
from pkmcheck.dynamics import default_dynamics
from pkmcheck.frames import carrier_sign
from pkmcheck.gcode.motions import MotionKind
from pkmcheck.kinematics import MachineDescription
from pkmcheck.mechanisms.parsed import mechanism_for
from pkmcheck.pipeline import check_program
from pkmcheck.planner import joints
from pkmcheck.planner.model import plan_timeline
from pkmcheck.planner.timeline import INSTANT_S, Pieces, Timeline
from pkmcheck.timing import effective_feeds
from tests.planner.test_certified_peaks import _check, _dense, _timeline
from tests.planner.test_compiled_bisection import _blended
from tests.support.bruteforce import make_motions
from tests.support.references import require
from tests.validate.test_random_machines import random_machine, random_rows


def _require() -> None:
    # fail in CI, else skip, when setup.py could not build it (CI has a C compiler)
    require(joints.compiled_fast_pass is not None, "the compiled pkmcheck.planner._lines",
            "setup.py builds it when a C compiler and Python's headers are installed")


def _random_profiles(timeline: Timeline, rng: np.random.Generator, per_curve: int,
                     own_motions: bool) -> Timeline:
    """The program's curves of ``timeline`` each run by ``per_curve`` consecutive pieces
    of random constant accelerations (speeds from 0 to 400 mm/s, some pieces of no
    length, as a planner's ramps of no duration), one motion per curve or (``own_motions``)
    per piece."""
    n = timeline.motions
    length = timeline.curves.length[:n]
    cuts = np.sort(rng.uniform(0, 1, (n, per_curve - 1)), axis=1)
    cuts[rng.random(cuts.shape) < 0.3] = 0.0  # pieces of no length at the start
    cuts = np.sort(cuts, axis=1)
    edges = np.concatenate([np.zeros((n, 1)), cuts, np.ones((n, 1))], axis=1) * length[:, None]
    d0, d1 = edges[:, :-1].ravel(), edges[:, 1:].ravel()
    v0 = rng.uniform(0, 400, d0.size) * (rng.random(d0.size) < 0.9)
    v1 = rng.uniform(0, 400, d0.size)
    dist = d1 - d0
    # d = d0 + v0 τ + a τ²/2 reaches d1 at the end with the speed v1: affine speed, ≥ 0
    duration = np.where(dist > 0, 2 * dist / (v0 + v1), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(duration > 0, (v1 - v0) / duration, rng.uniform(-3000, 3000, d0.size))
    curve = np.repeat(np.arange(n), per_curve)
    pieces = Pieces(curve=curve, motion=np.arange(curve.size) if own_motions else curve,
                    d0=d0, d1=d1, t0=np.concatenate([[0.0], np.cumsum(duration)[:-1]]),
                    duration=duration, v0=v0, a=a)
    motions = curve.size if own_motions else n
    return dataclasses.replace(timeline, pieces=pieces, motions=motions,
                               duration=np.zeros(motions))


def _fast(timeline: Timeline, machine: MachineDescription, lim: np.ndarray
          ) -> tuple[np.ndarray, joints.JointPeaks]:
    """The fast pass alone (``under_rtol=None``): the pieces it leaves, and its peaks."""
    kernel = mechanism_for(machine).kernel
    assert kernel is not None and machine.table_origin is not None
    params = joints._kernel_params(kernel, carrier_sign(machine),
                                   (float(machine.table_origin[0]),
                                    float(machine.table_origin[1])))
    upper, attained = np.zeros((timeline.motions, 6)), np.zeros((timeline.motions, 6))
    left = joints._fast_pass(timeline, params, lim, joints.PEAK_RTOL, None, upper, attained)
    return left, joints.JointPeaks(attained, np.full((timeline.motions, 12), np.nan), upper)


@settings(max_examples=10, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**20), own=st.booleans())
def test_the_arcs_closed_forms_hold_dense_sampling(seed: int, own: bool) -> None:
    _require()
    rng = np.random.default_rng(seed)
    machine = random_machine(rng)
    rows: list[dict[str, object]] = []
    while not any(r.get("kind") == MotionKind.ARC for r in rows):  # some arcs, always
        rows = [r for r in random_rows(rng, float(rng.choice([5.0, 20.0])), 6)
                if "inverse_time" not in r]
    timeline = _random_profiles(_timeline(make_motions(rows), machine), rng, 3, own)
    left, got = _fast(timeline, machine, np.full(6, 1e12))
    assert got.upper is not None
    motion, _, val = _dense(timeline, machine)
    dense = np.zeros((timeline.motions, 6))
    np.maximum.at(dense, motion, val)
    # a motion the fast pass leaves is one whose bounds it could not make finite (a box
    # of a long arc reaching out of a leg's reach); every other is done, its bounds
    # holding every sampled value and its attained values
    done = np.ones(timeline.motions, dtype=bool)
    done[timeline.pieces.motion[left]] = False
    assert np.isfinite(got.upper[done]).all()
    assert (dense[done] <= got.upper[done] * (1 + 1e-9) + 1e-9).all()
    assert (got.peaks[done] <= got.upper[done] * (1 + 1e-12) + 1e-12).all()
    arcs = timeline.curves.is_arc[timeline.pieces.curve]
    assert done[timeline.pieces.motion[arcs]].any()  # some arcs are done there


@pytest.mark.parametrize("machine", ["isotropic", "biglide", "ppp"])
def test_on_short_blend_arcs_the_bounds_are_close_to_the_peaks(machine: str) -> None:
    _require()
    # a wavy circle of 2.5° moves in G64: a blend arc of about 0.04 rad at every corner
    turn = np.radians(np.arange(0.0, 360.0, 2.5))
    lines = ["G21 G90 G94 G64 P0.02", "G1 X20 Y0 Z0 F3000"]
    lines += [f"G1 X{20 * np.cos(a):.4f} Y{20 * np.sin(a) + 0.3 * np.sin(7 * a):.4f}"
              for a in turn[1:]]
    checked = check_program("\n".join([*lines, "M2", ""]), machine)
    resolved, motions = checked.report.machine, checked.program.motions
    curves = curves_from_motions(motions)
    timeline = plan_timeline(motions, curves, default_dynamics(resolved),
                             effective_feeds(motions, resolved.rapid_rate, curves.length))
    assert timeline.curves.is_arc.sum() > 100
    motion, _, val = _dense(timeline, resolved)
    dense = np.zeros((timeline.motions, 6))
    np.maximum.at(dense, motion, val)
    left, got = _fast(timeline, resolved, np.full(6, 1e12))
    assert left.size == 0 and got.upper is not None
    assert (dense <= got.upper * (1 + 1e-9) + 1e-9).all()
    # one enclosure per run of a motion's pieces on one curve: about the peaks still
    legs = (slice(None), [0, 1, 3, 4])
    ratio = got.upper[legs] / dense[legs]
    assert np.median(ratio) < 1.1 and ratio.max() < 3.0


@pytest.mark.parametrize("machine", ["isotropic", "biglide", "ppp"])
def test_on_blend_arcs_it_decides_as_numpy(machine: str) -> None:
    _require()
    timeline, resolved = _blended(machine)
    _, _, val = _dense(timeline, resolved)
    lim = np.quantile(val, 0.9, axis=0) + 1e-3  # some motions over, most under
    c = joints.certified_joint_peaks(timeline, resolved, lim[:3], lim[3:], under_rtol=None)
    with pytest.MonkeyPatch.context() as mp:  # numpy's alone
        mp.setattr(joints, "compiled_fast_pass", None)
        mp.setattr(joints, "compiled_bisection", None)
        n = joints.certified_joint_peaks(timeline, resolved, lim[:3], lim[3:], under_rtol=None)
    assert c.upper is not None and n.upper is not None
    over = n.upper > lim
    assert over.any() and not over.all()
    np.testing.assert_array_equal(c.upper > lim, over)
    np.testing.assert_array_equal(np.isnan(c.windows), np.isnan(n.windows))
    np.testing.assert_allclose(c.windows, n.windows, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c.peaks[over], n.peaks[over], rtol=1e-9)
    np.testing.assert_allclose(c.upper[over], n.upper[over], rtol=1e-9)
    _check(timeline, resolved, lim, c)


def test_threads_and_the_order_of_motions_change_nothing() -> None:
    _require()
    timeline, resolved = _blended("isotropic", 120)
    _, _, val = _dense(timeline, resolved)
    lim = np.quantile(val, 0.9, axis=0) + 1e-3
    one = joints.certified_joint_peaks(timeline, resolved, lim[:3], lim[3:], under_rtol=None)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(joints, "_bisect_threads", lambda pieces: 3)
        three = joints.certified_joint_peaks(timeline, resolved, lim[:3], lim[3:],
                                             under_rtol=None)
    # the motions' pieces in the reverse order of motions (each motion's kept in order):
    # the fast pass takes them by motion
    p = timeline.pieces
    order = np.lexsort((np.arange(len(p)), -p.motion))
    shuffled = dataclasses.replace(timeline, pieces=Pieces(
        curve=p.curve[order], motion=p.motion[order], d0=p.d0[order], d1=p.d1[order],
        t0=p.t0[order], duration=p.duration[order], v0=p.v0[order], a=p.a[order]))
    back = joints.certified_joint_peaks(shuffled, resolved, lim[:3], lim[3:], under_rtol=None)
    for other in (three, back):
        np.testing.assert_array_equal(one.peaks, other.peaks)
        np.testing.assert_array_equal(one.upper, other.upper)  # type: ignore[arg-type]
        np.testing.assert_array_equal(one.windows, other.windows)


def test_the_fast_pass_rejects_pieces_out_of_order_and_writes_nothing() -> None:
    _require()
    two = np.zeros(2)
    # two 1 mm lines, pieces 0 and 1 of motions 1 and 0: not by motion
    curves = [np.zeros((1, 3)), np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 3)),
              np.zeros((1, 3)), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1),
              np.ones(1), np.zeros(1, dtype=np.bool_), np.zeros(0, dtype=np.bool_)]
    controls = np.array([*np.full(6, 1e9), np.nan, 1.001, INSTANT_S])
    upper, attained = np.full((2, 6), -1.0), np.full((2, 6), -1.0)
    status = np.full(2, 7, dtype=np.uint8)
    with pytest.raises(ValueError, match="not by motion"):
        joints.compiled_fast_pass(0, 2, np.zeros(0, dtype=np.int64),
                                  np.zeros(2, dtype=np.int64), np.array([1, 0]), two,
                                  two + 1, two + 1, two + 1, two, *curves, np.zeros(16),
                                  controls, upper, attained, status)
    assert (upper == -1).all() and (attained == -1).all() and (status == 7).all()


def test_a_window_ends_where_the_joint_comes_back_under_its_limit() -> None:
    """On biglide's blend arcs with ρ̈₁ held to 2409.863 mm/s², motion 1's line slows
    down over the limit until 45.46 ms, then its blend arc runs at 6.12 mm/s with ρ̈₁
    rising to 2375 mm/s², 1.4 % under the limit, until 52.70 ms. The arc's last eighth
    of a millisecond was never proven within (its enclosure 2 % wide), and the window
    ran to the arc's end, 7 ms past the last instant over the limit; an interval whose
    ends are within the limit by the peaks' precision is now cut further, and the window
    ends within ``WINDOW_S`` of that instant, compiled and in numpy alike."""
    _require()
    timeline, resolved = _blended("biglide")
    lim = np.array([52.49573, 53.00487, 1e-3, 2409.863002031114, 2385.854, 1e-3])
    motion, t, val = _dense(timeline, resolved)
    rows = motion == 1
    hot = t[rows][val[rows][:, 3] > lim[3]]
    step = float(np.diff(t[rows]).max())
    assert hot.max() == pytest.approx(0.045464, abs=1e-6)
    assert val[rows][t[rows] > hot.max() + 1e-6][:, 3].max() == pytest.approx(2375.19, abs=0.01)
    compiled = joints.certified_joint_peaks(timeline, resolved, lim[:3], lim[3:],
                                            under_rtol=None)
    with pytest.MonkeyPatch.context() as mp:  # numpy's alone
        mp.setattr(joints, "compiled_fast_pass", None)
        mp.setattr(joints, "compiled_bisection", None)
        alone = joints.certified_joint_peaks(timeline, resolved, lim[:3], lim[3:],
                                             under_rtol=None)
    for got in (compiled, alone):
        start, end = got.windows[1, 6:8]
        assert start <= hot.min() + 1e-9 and end >= hot.max() - 1e-9
        assert end <= hot.max() + joints.WINDOW_S + step
    np.testing.assert_allclose(compiled.windows, alone.windows, rtol=0, atol=1e-12)

"""``_chain.c``, the G64 chain's junctions, blend arcs, segments, look-ahead, trapezoids
and timeline pieces in C, against the numpy functions it follows: the same bits on
random G64 programs (lines on a coarse grid, so that collinear runs, right angles,
reversals and moves of no length come up, arcs, rapids, dwells and changes of mode) and
on random straight chains with every kind of junction."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pkmcheck.dynamics import default_dynamics
from pkmcheck.pipeline import check_program
from pkmcheck.planner import chain, chain_kernel
from pkmcheck.planner.blend import ARC, PARABOLIC, STOP, TANGENT, line_blends
from pkmcheck.planner.chain import blended_lines
from pkmcheck.planner.lookahead import final_speeds, trapezoid_times
from tests.planner.test_mixed_modes import timed
from tests.support.references import require

_MOVE = st.tuples(
    st.sampled_from(["G1", "G1", "G1", "G0", "G2", "G3", "G4", "G61", "G64"]),
    st.integers(-3, 3), st.integers(-3, 3), st.integers(-1, 1),
    st.sampled_from([0.0, 0.013, 0.37]),
    st.sampled_from([300, 1200, 6000]),
)


def _program(moves: list[tuple[str, int, int, int, float, int]]) -> str:
    lines = ["G21 G90 G17 G64 P0.01", "G1 X0 Y0 Z0 F1200"]
    x = y = z = 0.0
    for code, dx, dy, dz, jitter, feed in moves:
        if code == "G4":
            lines.append("G4 P0.05")
            continue
        if code in ("G61", "G64"):
            lines.append("G61" if code == "G61" else f"G64 P{jitter or 0.005}")
            continue
        nx, ny, nz = x + 0.5 * dx + jitter, y + 0.5 * dy, z + 0.25 * dz
        if code in ("G2", "G3"):
            if (nx, ny) == (x, y):
                continue
            # a semicircle in XY, centre half way (a helix where Z changes)
            lines.append(f"{code} X{nx:.4f} Y{ny:.4f} Z{nz:.4f} I{(nx - x) / 2:.4f} "
                         f"J{(ny - y) / 2:.4f} F{feed}")
        else:
            lines.append(f"{code} X{nx:.4f} Y{ny:.4f} Z{nz:.4f}"
                         + (f" F{feed}" if code == "G1" else ""))
        x, y, z = nx, ny, nz
    return "\n".join([*lines, "M2", ""])


def _same(a: object, b: object, what: str) -> None:
    """Every array field of dataclasses ``a`` and ``b`` equal to the bit (NaN to NaN)."""
    for f in fields(a):  # type: ignore[arg-type]
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype, (what, f.name)
            assert x.shape == y.shape, (what, f.name)
            same = (x.view(np.uint8) == y.view(np.uint8)).all()
            assert same, (what, f.name, x, y)
        elif x is not None and hasattr(x, "__dataclass_fields__"):
            _same(x, y, f"{what}.{f.name}")
        else:
            assert x == y, (what, f.name)


def _both(monkeypatch: pytest.MonkeyPatch, plan: object) -> tuple[object, object]:
    require(chain_kernel.compiled_chain is not None, "the compiled pkmcheck.planner._chain",
            "setup.py builds it when a C compiler and Python's headers are installed")
    compiled = plan()  # type: ignore[operator]
    with monkeypatch.context() as mp:
        mp.setattr(chain_kernel, "compiled_chain", None)
        numpy_only = plan()  # type: ignore[operator]
    return compiled, numpy_only


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(_MOVE, min_size=1, max_size=30))
def test_compiled_and_numpy_chains_of_random_programs_are_the_same_bits(
        monkeypatch: pytest.MonkeyPatch,
        moves: list[tuple[str, int, int, int, float, int]]) -> None:
    text = _program(moves)
    compiled, numpy_only = _both(monkeypatch, lambda: timed(text))
    (c_timeline, c_chain), (n_timeline, n_chain) = compiled, numpy_only  # type: ignore[misc]
    _same(c_chain, n_chain, "chain")
    _same(c_timeline, n_timeline, "timeline")


def test_a_known_program_s_junctions_and_time_are_numpy_s(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # a square with a reversal, a collinear run, a short lead-in and a dwell: every kind
    # of junction, and the planned time the same to the bit either way
    text = _program([("G1", 2, 0, 0, 0.0, 1200), ("G1", 2, 0, 0, 0.0, 1200),
                     ("G1", 0, 2, 0, 0.0, 1200), ("G1", 0, -2, 0, 0.0, 1200),
                     ("G1", -3, 1, 1, 0.013, 6000), ("G1", 0, 0, 0, 0.013, 6000),
                     ("G2", 3, 1, 0, 0.0, 300), ("G4", 0, 0, 0, 0.0, 300),
                     ("G1", 1, 1, 0, 0.37, 300)])
    compiled, numpy_only = _both(monkeypatch, lambda: timed(text))
    (c_timeline, c_chain), (n_timeline, n_chain) = compiled, numpy_only  # type: ignore[misc]
    kinds = set(n_chain.blends.kind.tolist())
    assert {STOP, ARC} <= kinds
    assert c_timeline.total == n_timeline.total > 0
    _same(c_chain, n_chain, "chain")
    _same(c_timeline, n_timeline, "timeline")


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 2**32 - 1))
def test_compiled_line_blends_are_numpy_s_on_every_kind_of_junction(
        monkeypatch: pytest.MonkeyPatch, seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 40
    steps = rng.normal(0.0, 1.0, (n, 3)) * rng.choice([1e-3, 0.1, 5.0], (n, 1))
    # repeats (collinear), reversals, near-collinear kinks and moves of no length
    pick = rng.random(n)
    for i in range(1, n):
        if pick[i] < 0.15:
            steps[i] = steps[i - 1]
        elif pick[i] < 0.25:
            steps[i] = -steps[i - 1]
        elif pick[i] < 0.35:
            steps[i] = steps[i - 1] + rng.normal(0.0, 1e-4, 3)
        elif pick[i] < 0.4:
            steps[i] = 0.0
    ends = np.cumsum(np.vstack([np.zeros((1, 3)), steps]), axis=0)
    start, end = ends[:-1], ends[1:]
    requested = rng.choice([5.0, 20.0, 100.0], n)
    maxvel = rng.choice([50.0, 200.0], n)
    acceleration = rng.choice([500.0, 2000.0], n)
    tolerance = rng.choice([0.0, 0.001, 0.05], n)
    blending = rng.random(n - 1) < 0.9
    vmax_ax, amax_ax = np.array([100.0, 150.0, 80.0]), np.array([2000.0, 1500.0, 3000.0])
    args = (start, end, requested, maxvel, acceleration, tolerance, blending, vmax_ax,
            amax_ax, 0.001)
    require(chain_kernel.compiled_chain is not None, "the compiled pkmcheck.planner._chain",
            "setup.py builds it when a C compiler and Python's headers are installed")
    for scale in (1.0, 1.2):
        _same(chain._compiled_line_blends(*args, max_feed_scale=scale),
              line_blends(*args, max_feed_scale=scale), "blends")
    dyn = default_dynamics(check_program("G0 X1\nM2\n", "isotropic").report.machine)
    compiled, numpy_only = _both(monkeypatch, lambda: blended_lines(
        start, end, requested, maxvel, acceleration, tolerance,
        np.concatenate([blending, [True]]), dyn, max_feed_scale=1.2))
    _same(compiled, numpy_only, "chain")
    kinds = set(numpy_only.blends.kind.tolist())  # type: ignore[attr-defined]
    assert kinds <= {STOP, TANGENT, ARC, PARABOLIC}


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 7))
def test_compiled_look_ahead_and_trapezoids_are_numpy_s_for_any_depth(
        seed: int, depth: int) -> None:
    require(chain_kernel.compiled_chain is not None, "the compiled pkmcheck.planner._chain",
            "setup.py builds it when a C compiler and Python's headers are installed")
    rng = np.random.default_rng(seed)
    m = 60
    length = rng.choice([0.0, 1e-3, 0.2, 3.0], m) * rng.random(m)
    acc = rng.choice([250.0, 1000.0, 2000.0], m)
    maxvel = rng.choice([5.0, 30.0, 150.0], m)
    target = np.minimum(maxvel, rng.choice([10.0, 40.0], m))
    tangent = rng.random(m) < 0.8
    kink = np.where(rng.random(m) < 0.5, np.inf, rng.uniform(0.0, 50.0, m))
    gap = np.where(rng.random(m) < 0.1, 0.05, 0.0)
    reached, v_start, duration, peak, start = chain._compiled_speeds(
        chain_kernel.compiled_chain, length, acc, maxvel, target, tangent, kink, gap, depth)
    _, expected = final_speeds(length, acc, maxvel, target, tangent, kink, depth)
    v0 = np.concatenate([[0.0], expected[:-1]])
    times, peaks = trapezoid_times(length, acc, target, v0, expected)
    begin = np.cumsum(gap) + np.concatenate([[0.0], np.cumsum(times)[:-1]])
    for got, want in ((reached, expected), (v_start, v0), (duration, times), (peak, peaks),
                      (start, begin)):
        assert (got.view(np.uint8) == want.view(np.uint8)).all(), (got, want)
    # the last segment stops at the chain's end
    assert reached[-1] == 0.0


def test_compiled_straight_limits_are_numpy_s(monkeypatch: pytest.MonkeyPatch) -> None:
    from pkmcheck.planner import limits

    rng = np.random.default_rng(7)
    d = rng.normal(0.0, 1.0, (200, 3)) * (rng.random((200, 3)) < 0.7)
    d[:5] = 0.0  # nothing moves: 0
    d[5] = [-0.0, 0.0, -0.0]
    chord = np.sqrt((d * d).sum(axis=1))
    limit = np.array([100.0, 150.0, 80.0])
    compiled, numpy_only = _both(monkeypatch, lambda: limits._straight(d, chord, limit))
    assert (compiled.view(np.uint8) == numpy_only.view(np.uint8)).all()  # type: ignore[attr-defined]
    # a move along X alone: its chord over its time at the X limit, the X limit itself
    assert numpy_only[np.flatnonzero((d[:, 1] == 0) & (d[:, 2] == 0) & (d[:, 0] != 0))[0]] \
        == pytest.approx(100.0)  # type: ignore[index]
    assert (numpy_only[:6] == 0.0).all()  # type: ignore[index]


def test_a_ramp_of_an_instant_carries_no_acceleration() -> None:
    """A segment entered at 21.166666666627556 mm/s that peaks at 21.166666666666668
    (speeds the planner meant equal, 1.8·10⁻¹² apart: gsender's KB-17 test) ramps for
    3.9·10⁻¹⁴ s at 1000 mm/s²: an instant (``INSTANT_S``), whose acceleration is 0 in
    the compiled pieces and numpy's alike; the segment after it, entered at 20 mm/s,
    ramps for 1.17 ms and keeps its 1000 mm/s² (and its −1000 down to 0.5 mm/s)."""
    from pkmcheck.planner.chain import BlendedChain, _compiled_pieces, _straight_curves
    from pkmcheck.planner.timeline import INSTANT_S

    require(chain_kernel.compiled_chain is not None, "the compiled pkmcheck.planner._chain",
            "setup.py builds it when a C compiler and Python's headers are installed")
    peak = 21.166666666666668
    ends = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    segments = BlendedChain(
        blends=None,  # type: ignore[arg-type]  # the pieces read the segments alone
        curves=_straight_curves(np.array([[0.0, 0.0, 0.0], ends[0]]), ends),
        curve=np.array([0, 1]), owner=np.array([0, 1]), offset=np.zeros(2),
        length=np.array([1.0, 1.0]), acceleration=np.array([1000.0, 1000.0]),
        target=np.array([peak, peak]), peak=np.array([peak, peak]),
        v_start=np.array([21.166666666627556, 20.0]), v_end=np.array([peak, 0.5]),
        duration=np.array([1.0 / peak, 0.06]), start=np.array([0.0, 1.0 / peak]),
        motions=2)
    up = (peak - 21.166666666627556) / 1000.0
    assert 0.0 < up < 1e-13 < INSTANT_S
    for pieces in (segments._pieces(),
                   _compiled_pieces(chain_kernel.compiled_chain, segments)):
        assert pieces.duration[0] == up  # the timing is kept, to the bit
        assert pieces.a.tolist() == [0.0, 0.0, 0.0, 1000.0, 0.0, -1000.0]
        assert pieces.duration[3] == pytest.approx((peak - 20.0) / 1000.0)


def test_the_compiled_passes_take_their_instant_from_the_timeline(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """``_chain.c``'s pieces and ``_lines.c``'s fast pass are given
    ``timeline.INSTANT_S``: raised to a second, every ramp of a short program is an
    instant in the compiled pieces as in numpy's (no acceleration), and the compiled fast
    pass leaves every piece out (no joint peak)."""
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner import joints, timeline
    from pkmcheck.planner.model import plan_timeline
    from pkmcheck.planner.timeline import Pieces
    from pkmcheck.timing import effective_feeds

    require(chain_kernel.compiled_chain is not None and joints.compiled_fast_pass is not None,
            "the compiled pkmcheck.planner._chain and _lines",
            "setup.py builds them when a C compiler and Python's headers are installed")
    checked = check_program("G21 G90 G64\nG1 X10 Y5 F3000\nX20 Y-5\nX30 Y0\nM2\n",
                            "isotropic")
    machine, motions = checked.report.machine, checked.program.motions
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, machine.rapid_rate, curves.length)
    dyn = default_dynamics(machine)
    big = np.full(3, 1e12)

    def planned() -> tuple[Pieces, np.ndarray]:
        tl = plan_timeline(motions, curves, dyn, feeds)
        return tl.pieces, joints.certified_joint_peaks(tl, machine, big, big).peaks

    pieces, peaks = planned()
    assert (pieces.a != 0).any() and (peaks[:, 3:] > 0).any()
    monkeypatch.setattr(timeline, "INSTANT_S", 1.0)
    pieces, peaks = planned()
    assert (pieces.duration < 1.0).all()
    assert (pieces.a == 0).all() and (peaks == 0).all()
    numpy_pieces = chain.blended_motions(
        motions, curves, dyn, feeds)._pieces()  # the same chain's pieces in numpy
    assert (numpy_pieces.a == 0).all()

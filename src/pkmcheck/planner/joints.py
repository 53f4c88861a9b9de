"""Joint velocities and accelerations along planned motions.

Along a motion ``M(s)``, ``s ∈ [0, 1]``, run at path speed ``v(t)`` and tangential
acceleration ``a(t)``, with ``s`` taken proportional to the path length (exact on lines,
circles and helices; on spirals and splines an approximation, docs/timing.md):
``ṡ = v / L``, ``s̈ = a / L``, the tool's ``ṗ = M'ṡ`` and ``p̈ = M''ṡ² + M's̈``. In the
table frame (``P = origin ∓ p``) the machine's mechanism turns the table point's rates
into the joints' (:meth:`pkmcheck.mechanisms.base.Mechanism.joint_rates`:
``ρ̇ = J⁻¹Ṗ`` and ``ρ̈ = J⁻¹P̈ + d(J⁻¹)/dt·Ṗ``; the 2-PRR's closed form is in
``mechanisms/prr2.py``). ``ρ_3 = z``; on a spatial mechanism (the Orthoglide) the three
joints are its legs', from the tool point's rates in 3-D (``mechanisms/orthoglide.py``).

The peaks are certified (:func:`certified_joint_peaks`): over every piece of a timeline
the mechanism's enclosures of ``ρ̇`` and ``ρ̈`` (``rate_bounds``, ``acceleration_bounds``)
on boxes of ``P``, ``Ṗ``, ``P̈`` from the curve's certified ranges, cut where they do
not decide, beside attained values at the intervals' ends. On a mechanism with compiled
closed forms (:attr:`~pkmcheck.mechanisms.base.Mechanism.kernel`) the pieces first go
through ``_lines.c``'s fast pass (:func:`_fast_pass`), closed-form enclosures of straight
pieces and, where only a proof is asked for (``under_rtol=None``), of arcs: a
motion it proves within every limit (and whose peaks it knows to :data:`UNDER_RTOL`) is
done there.
:func:`pkmcheck.planner.rates.joint_rates` evaluates the rates at instants (the timed
trajectory's columns).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray
from pkmcheck.planner.rates import rates_at

if TYPE_CHECKING:
    from pkmcheck.curves import Curves
    from pkmcheck.kinematics.machine import MachineDescription
    from pkmcheck.mechanisms.base import KernelGeometry, Mechanism
    from pkmcheck.planner.timeline import Pieces, Timeline

__all__ = ["PEAK_RTOL", "UNDER_RTOL", "WINDOW_S", "JointPeaks", "certified_joint_peaks"]


def _compiled(module: str, function: str) -> Any:
    """A compiled pass of this package (``_lines.c``, ``_bisect.c``), built at install
    time where a C compiler and Python's headers are; ``None`` elsewhere."""
    import importlib

    try:
        return getattr(importlib.import_module(f"pkmcheck.planner.{module}"), function)
    except ImportError:
        return None


#: The compiled fast pass of lines and arcs, or None (the tests set it to None
#: to run numpy's alone).
compiled_fast_pass = _compiled("_lines", "fast_pass")
#: The compiled bisection of lines and arcs, or None (likewise).
compiled_bisection = _compiled("_bisect", "bisect")


@dataclass(frozen=True)
class JointPeaks:
    """Each motion's joint peaks, and when a joint is over its limit.

    Attributes
    ----------
    peaks : (N, 6)
        The largest ``|ρ̇|`` (mm/s) of ρ_1, ρ_2, ρ_3, then the largest ``|ρ̈|`` (mm/s²).
    windows : (N, 12)
        Per joint the first and last instant (s from the program's start) over its
        velocity limit, then over its acceleration limit; NaN where never. Certified
        (:func:`certified_joint_peaks`): the first and last instant not proven within the
        limit, of a motion whose upper bound is over it.
    upper : (N, 6) or None
        Certified upper bounds of the peaks, in the order of ``peaks``
        (:func:`certified_joint_peaks`); ``None`` where the peaks are evaluated only.
    """

    peaks: FloatArray
    windows: FloatArray
    upper: FloatArray | None = None

    @property
    def velocity(self) -> FloatArray:
        """``(N, 3)``: the velocity peaks."""
        return self.peaks[:, :3]

    @property
    def acceleration(self) -> FloatArray:
        """``(N, 3)``: the acceleration peaks."""
        return self.peaks[:, 3:]

    @property
    def velocity_over(self) -> FloatArray:
        """``(N, 3, 2)``: the windows over the velocity limits."""
        return self.windows[:, :6].reshape(-1, 3, 2)

    @property
    def acceleration_over(self) -> FloatArray:
        """``(N, 3, 2)``: the windows over the acceleration limits."""
        return self.windows[:, 6:].reshape(-1, 3, 2)


# -- certified peaks ------------------------------------------------------------------

#: The relative precision of a certified peak over its joint's limit: the upper bound
#: less the attained value, over the attained value.
PEAK_RTOL = 1e-3
#: The relative precision of the peaks of a motion proven within its limits (what the
#: report lists per motion; ``None`` to stop at the proof).
UNDER_RTOL = 1e-2
#: The time resolution of an over-limit window's ends, s.
WINDOW_S = 1e-3
#: Most cuts of a piece (4⁻²⁴ of it): a joint whose peak touches its limit to the last
#: bits cannot be decided; it is then counted over (the upper bound decides).
MAX_ROUNDS = 24
#: The parts an undecided interval is cut into (four rather than two: fewer rounds of
#: whole-array passes, whose count is the cost on a small program).
_PARTS = 4
#: Most cuts of an interval whose bounds are not finite.
_UNBOUNDED_ROUNDS = 6


@dataclass(frozen=True)
class _Frame:
    """What every enclosure of a timeline needs, computed once."""

    curves: Curves
    family: Any  # pkmcheck.curves.Family of x, y, z
    sign: float
    origin: FloatArray
    mechanism: Mechanism


def _frame(timeline: Timeline, machine: MachineDescription) -> _Frame:
    from pkmcheck.curves import Family
    from pkmcheck.frames import carrier_sign
    from pkmcheck.mechanisms.parsed import mechanism_for

    assert machine.table_origin is not None
    fam = Family.of(timeline.curves, np.eye(3), np.zeros(3))
    return _Frame(timeline.curves, fam, carrier_sign(machine),
                  np.asarray(machine.table_origin, dtype=np.float64), mechanism_for(machine))


def _stretch(pieces: Pieces, k: IntArray, tau: FloatArray, length: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
    """Curve parameter ``s`` and path speed ``v`` (mm/s, ≥ 0) of pieces ``k`` at local
    times ``tau``: ``d = d_0 + v_0 τ + a τ²/2`` held within the piece's stretch, ``s = d/L``
    (the planner's parameter, proportional to the path: the module docstring)."""
    v0, a = pieces.v0[k], pieces.a[k]
    d = np.clip(pieces.d0[k] + v0 * tau + 0.5 * a * tau * tau, pieces.d0[k], pieces.d1[k])
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(length > 0, np.clip(d / length, 0.0, 1.0), 0.0)
    return s, np.maximum(v0 + a * tau, 0.0)


def _mul(al: FloatArray, ah: FloatArray, bl: FloatArray, bh: FloatArray
         ) -> tuple[FloatArray, FloatArray]:
    from pkmcheck.curves import mul_range

    return mul_range(al, ah, bl, bh)


def _enclose(fr: _Frame, pieces: Pieces, k: IntArray, ta: FloatArray, tb: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
    """Certified enclosures ``(K, 6)`` of ``ρ̇_1, ρ̇_2, ρ̇_3`` (mm/s) and ``ρ̈_1, ρ̈_2, ρ̈_3``
    (mm/s²) over the local times ``[ta, tb]`` of pieces ``k``.

    Along the stretch the curve parameter runs monotonically over ``[s(ta), s(tb)]`` (the
    speed is ≥ 0) and the speed over the hull of its ends (affine in time): the curve's
    certified ranges of ``M``, ``M'``, ``M''`` there (:func:`pkmcheck.curves.family_ranges`)
    give boxes of ``P``, ``Ṗ = M'·v/L`` and ``P̈ = M''·(v/L)² + M'·a/L`` by interval
    products, and the mechanism turns them into the joints' (``rate_bounds``,
    ``acceleration_bounds``); ``ρ_3 = z``."""
    from pkmcheck.curves import family_ranges

    c = pieces.curve[k]
    length = fr.curves.length[c]
    sa, va = _stretch(pieces, k, ta, length)
    sb, vb = _stretch(pieces, k, tb, length)
    rng = family_ranges(fr.family, fr.curves, c, sa, np.maximum(sa, sb), second=True)
    assert rng.d2_lo is not None and rng.d2_hi is not None
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(length > 0, 1.0 / length, 0.0)
    w_lo, w_hi = np.minimum(va, vb) * inv, np.maximum(va, vb) * inv  # ṡ, ≥ 0
    acc = pieces.a[k] * inv  # s̈
    # machine frame, rows x, y, z: Ṁ = M'ṡ, M̈ = M''ṡ² + M's̈
    d1l, d1h = _mul(rng.d_lo, rng.d_hi, w_lo, w_hi)
    d2l, d2h = _mul(rng.d2_lo, rng.d2_hi, w_lo * w_lo, w_hi * w_hi)
    e_lo, e_hi = _mul(rng.d_lo, rng.d_hi, acc, acc)
    d2l, d2h = d2l + e_lo, d2h + e_hi
    out_lo, out_hi = np.empty((k.size, 6)), np.empty((k.size, 6))
    out_lo[:, 2], out_hi[:, 2] = d1l[2], d1h[2]
    out_lo[:, 5], out_hi[:, 5] = d2l[2], d2h[2]

    d = fr.origin.size  # the mechanism's joints: 2 (Z a slide), or 3 on a spatial one

    def table(lo: FloatArray, hi: FloatArray, shift: FloatArray | float
              ) -> tuple[FloatArray, FloatArray]:
        # P = origin ± M (carrier): a mirrored box when the table carries the part
        if fr.sign > 0:
            return (lo[:d].T + shift), (hi[:d].T + shift)
        return (shift - hi[:d].T), (shift - lo[:d].T)

    p_lo, p_hi = table(rng.lo, rng.hi, fr.origin)
    v_lo, v_hi = table(d1l, d1h, 0.0)
    a_lo, a_hi = table(d2l, d2h, 0.0)
    mech = fr.mechanism
    out_lo[:, :d], out_hi[:, :d] = mech.rate_bounds(p_lo, p_hi, v_lo, v_hi)
    out_lo[:, 3:3 + d], out_hi[:, 3:3 + d] = mech.acceleration_bounds(
        p_lo, p_hi, v_lo, v_hi, a_lo, a_hi)
    return out_lo, out_hi


def _values(fr: _Frame, machine: MachineDescription, pieces: Pieces, k: IntArray,
            tau: FloatArray) -> FloatArray:
    """``|ρ̇|`` and ``|ρ̈|`` ``(K, 6)`` at local times ``tau`` of pieces ``k``: attained
    values (:func:`rates_at`)."""
    c = pieces.curve[k]
    length = fr.curves.length[c]
    s, v = _stretch(pieces, k, tau, length)
    vel, acc = rates_at(fr.curves, machine, c, s, v, pieces.a[k], length)
    out: FloatArray = np.abs(np.concatenate([vel, acc], axis=1))
    return out


def _cut(fr: _Frame, machine: MachineDescription, pieces: Pieces, k: IntArray,
         ta: FloatArray, tb: FloatArray, va: FloatArray, vb: FloatArray, parts: int
         ) -> tuple[IntArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Intervals ``[ta, tb]`` of pieces ``k`` (their ends' values ``va``, ``vb``, ``(K, 6)``)
    cut into ``parts`` equal ones each, evaluated at the new ends; each interval's parts
    where it stood, so that the order by motion is kept."""
    if parts == 1 or not k.size:
        return k, ta, tb, va, vb
    u = np.arange(1, parts) / parts
    inner = ta[:, None] + (tb - ta)[:, None] * u
    vi = _values(fr, machine, pieces, np.repeat(k, parts - 1), inner.ravel())
    edges = np.concatenate([ta[:, None], inner, tb[:, None]], axis=1)
    vals = np.concatenate([va[:, None], vi.reshape(k.size, parts - 1, 6), vb[:, None]], axis=1)
    return (np.repeat(k, parts), edges[:, :-1].ravel(), edges[:, 1:].ravel(),
            vals[:, :-1].reshape(-1, 6), vals[:, 1:].reshape(-1, 6))


@dataclass(frozen=True)
class _Segments:
    """The runs of equal motion of intervals sorted by motion: per-motion reductions."""

    rows: IntArray
    starts: IntArray

    @staticmethod
    def of(motion: IntArray) -> _Segments:
        """The runs of ``motion (K,)``, sorted."""
        starts = np.flatnonzero(np.concatenate([[True], motion[1:] != motion[:-1]]))
        return _Segments(motion[starts], starts)

    def raise_to(self, out: FloatArray, values: FloatArray) -> None:
        """``out[m] = max(out[m], values of m's intervals)``, ``values (K, 6)``."""
        if self.starts.size:
            out[self.rows] = np.maximum(out[self.rows],
                                        np.maximum.reduceat(values, self.starts, axis=0))

    def lower_to(self, out: FloatArray, values: FloatArray) -> None:
        """``out[m] = min(out[m], values of m's intervals)``."""
        if self.starts.size:
            out[self.rows] = np.minimum(out[self.rows],
                                        np.minimum.reduceat(values, self.starts, axis=0))


def _magnitudes(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The range of ``|x|`` for ``x ∈ [lo, hi]``."""
    top = np.maximum(np.abs(lo), np.abs(hi))
    low = np.where((lo <= 0.0) & (hi >= 0.0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    return low, top


def certified_joint_peaks(timeline: Timeline, machine: MachineDescription,
                          limit_v: FloatArray, limit_a: FloatArray, *,
                          rtol: float = PEAK_RTOL, under_rtol: float | None = UNDER_RTOL
                          ) -> JointPeaks:
    """Every motion's joint peaks, certified over the whole of every piece of a timeline.

    Each piece (constant tangential acceleration on an exact curve) starts as one time
    interval; every interval gets certified enclosures of ``ρ̇`` and ``ρ̈`` (:func:`_enclose`)
    and its ends their attained values (:func:`rates_at`). An interval is cut in four,
    all the undecided ones of the timeline at once, while for some joint and kind its
    upper bound is over the limit and over the motion's attained peak by more than
    ``rtol`` of it, or is over the attained peak by more than ``under_rtol`` of it, or it
    straddles the limit between the first (last) instant not proven within it and the
    first (last) one proven over it, these more than :data:`WINDOW_S` apart; at most
    :data:`MAX_ROUNDS` times. So, per motion, joint and kind: either every upper bound is
    within the limit (proven under it everywhere; the peak known to ``under_rtol``), or
    the peak is known to ``rtol`` (attained value and upper bound) and the window's ends
    to :data:`WINDOW_S` (where a point is proven over the limit).

    Parameters
    ----------
    timeline
        The timed program (:func:`pkmcheck.planner.timeline.timeline_of_plan`).
    machine
        The resolved machine (table origin set).
    limit_v, limit_a : (3,)
        The joints' limits, mm/s and mm/s².
    rtol
        The relative precision of a peak over its limit.
    under_rtol
        The relative precision of every other peak (``None``: a motion proven within its
        limits keeps attained values at some instants of its pieces only, and upper
        bounds that prove it).

    Returns
    -------
    JointPeaks
        ``peaks`` the attained values (largest ``|ρ̇|``, ``|ρ̈|`` evaluated), ``upper``
        their certified upper bounds, ``windows`` the first and last instant not proven
        within the limit where the upper bound is over it (NaN elsewhere), each per
        motion.
    """
    from pkmcheck.frames import carrier_sign
    from pkmcheck.mechanisms.parsed import mechanism_for
    from pkmcheck.planner.timeline import INSTANT_S

    n = timeline.motions
    lim = np.concatenate([np.asarray(limit_v, float), np.asarray(limit_a, float)])
    attained, upper = np.zeros((n, 6)), np.zeros((n, 6))
    windows = np.full((n, 12), np.nan)
    kernel = mechanism_for(machine).kernel
    params: list[float] = []
    if kernel is not None:
        assert machine.table_origin is not None
        params = _kernel_params(kernel, carrier_sign(machine),
                                (float(machine.table_origin[0]),
                                 float(machine.table_origin[1])))
    # a piece of at most an instant (timeline.INSTANT_S) is left out: it is the jump of
    # the acceleration between two pieces, whose one-sided values the pieces on either
    # side attain; evaluated on its own (at a jump of curvature, with the acceleration
    # of neither side) it gave values the machine never has
    if compiled_fast_pass is not None and kernel is not None and len(timeline.pieces):
        k = _fast_pass(timeline, params, lim, rtol, under_rtol, upper, attained)
        k = k[timeline.pieces.duration[k] > INSTANT_S]
    else:
        k = np.flatnonzero(timeline.pieces.duration > INSTANT_S)
    if k.size and compiled_bisection is not None and kernel is not None:
        # the motions whose pieces are lines and arcs only go to the compiled bisection
        spline = timeline.curves.spline
        if spline is not None and spline.any():
            odd = np.zeros(n, dtype=bool)
            odd[timeline.pieces.motion[k[spline[timeline.pieces.curve[k]]]]] = True
            plain, k = k[~odd[timeline.pieces.motion[k]]], k[odd[timeline.pieces.motion[k]]]
        else:
            plain, k = k, k[:0]
        if plain.size:
            _compiled_bisect(timeline, plain, params, lim, rtol, under_rtol, attained, upper,
                             windows)
    if k.size:  # the rest, on the curves and motions it touches only
        sub, um = _restrict(timeline, k)
        _merge(attained, upper, windows, um, *_bisect(sub, machine, lim, rtol, under_rtol))
    return JointPeaks(attained, windows, upper)


def _merge(attained: FloatArray, upper: FloatArray, windows: FloatArray, um: IntArray,
           att: FloatArray, up: FloatArray, win: FloatArray) -> None:
    """A bisection's answer for motions ``um`` into the program's ``(N, 6)``/``(N, 12)``."""
    attained[um] = np.maximum(attained[um], att)
    # a motion's straight pieces done by the fast pass keep their bounds beside those of
    # its curved pieces (within the limits: they add no window)
    upper[um], windows[um] = np.maximum(upper[um], up), win


def _flat(x: FloatArray) -> FloatArray:
    """``x`` as the compiled passes read it: C-contiguous float64."""
    out: FloatArray = np.ascontiguousarray(x, dtype=np.float64)
    return out


def _ints(x: IntArray) -> IntArray:
    """``x`` as the compiled passes read it: C-contiguous int64."""
    out: IntArray = np.ascontiguousarray(x, dtype=np.int64)
    return out


def _compiled_bisect(timeline: Timeline, k: IntArray, params: list[float], lim: FloatArray,
                     rtol: float, under_rtol: float | None, attained: FloatArray,
                     upper: FloatArray, windows: FloatArray) -> None:
    """:func:`_bisect` of pieces ``k`` (on lines and arcs) in ``_bisect.c``: the same
    rounds, enclosures and decisions, each motion to the end in turn, on the timeline's
    own arrays (no copy), merged into the program's ``(N, 6)``/``(N, 12)`` as
    :func:`_merge` does."""
    p, c = timeline.pieces, timeline.curves
    mk = p.motion[k]
    if mk.size > 1 and bool((mk[1:] < mk[:-1]).any()):
        k = k[np.argsort(mk, kind="stable")]  # by motion, as _restrict orders them

    controls = [*lim, rtol, np.nan if under_rtol is None else under_rtol, WINDOW_S,
                MAX_ROUNDS, _UNBOUNDED_ROUNDS, _PARTS]
    shared = (_ints(p.curve), _ints(p.motion), _flat(p.d0), _flat(p.d1), _flat(p.t0),
              _flat(p.duration), _flat(p.v0), _flat(p.a), _flat(c.base), _flat(c.lin),
              _flat(c.ea), _flat(c.eb), _flat(c.r0), _flat(c.dr), _flat(c.phi0),
              _flat(c.sweep), _flat(c.length), np.ascontiguousarray(c.is_arc, dtype=np.bool_),
              np.asarray(params, dtype=np.float64), np.asarray(controls, dtype=np.float64),
              attained, upper, windows)
    _by_motion_threads(compiled_bisection, _ints(k), p.motion, shared)


def _by_motion_threads(compiled: Any, k: IntArray, motion: IntArray,
                       shared: tuple[Any, ...]) -> None:
    """``compiled(k, *shared)`` of a compiled pass (``_bisect.c``) whose pieces ``k`` are
    in motion order, on parts of ``k`` cut between motions, side by side for a large
    program: each motion's answer is its own pieces' and is written in its own rows
    only, and the C releases the GIL, so the parts' results are the one pass's to the
    bit."""
    _side_by_side([functools.partial(compiled, part, *shared)
                   for part in _by_motion_parts(k, motion, _bisect_threads(k.size))])


def _side_by_side(calls: list[Callable[[], object]]) -> None:
    """Calls of compiled passes that release the GIL, each on its own thread (one call:
    on this one)."""
    if len(calls) == 1:
        calls[0]()
        return
    import threading

    errors: list[BaseException] = []

    def run(call: Callable[[], object]) -> None:
        try:
            call()
        except BaseException as exc:  # raised on the caller's thread below
            errors.append(exc)

    # the first call on this thread: one thread fewer to start (a window's passes are
    # short, a thread's start is not free)
    others = [threading.Thread(target=run, args=(c,), name="pkmcheck") for c in calls[1:]]
    for t in others:
        t.start()
    run(calls[0])
    for t in others:
        t.join()
    if errors:
        raise errors[0]


#: Pieces below which a compiled pass runs on one thread (a thread's start, some 0.1 ms,
#: costs more than a small program's whole bisection: the pocket sample has about 100
#: pieces; 8,192 pieces take some 5 ms).
_THREADED_PIECES = 8_192


def _bisect_threads(pieces: int) -> int:
    """Threads for a compiled pass over ``pieces`` pieces: the cores this process
    may run on, at most two (the benchmark machine's), one for a small program."""
    import os

    if pieces < _THREADED_PIECES:
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on every platform
        cores = os.cpu_count() or 1
    return max(1, min(cores, 2))


def _by_motion_parts(k: IntArray, motion: IntArray, parts: int) -> list[IntArray]:
    """Pieces ``k`` (in motion order) cut in at most ``parts`` runs of about equal size,
    each cut between two motions (a motion's pieces stay together)."""
    if parts <= 1 or k.size < 2:
        return [k]
    return [np.ascontiguousarray(x) for x in np.split(k, _motion_cuts(motion[k], parts))]


def _motion_cuts(mk: IntArray, parts: int) -> list[int]:
    """Where to cut a sequence of pieces of motions ``mk`` (sorted) into at most
    ``parts`` runs of about equal size, each cut between two motions."""
    cuts: list[int] = []
    for i in range(1, parts):  # `parts` is at most 2: no loop over the pieces
        at = int(np.searchsorted(mk, mk[(i * mk.size) // parts], side="left"))
        if 0 < at < mk.size and (not cuts or at > cuts[-1]):
            cuts.append(at)
    return cuts


def _restrict(timeline: Timeline, k: IntArray) -> tuple[Timeline, IntArray]:
    """The timeline of pieces ``k`` alone (in motion order), on the curves they run and
    numbering the motions they belong to from 0; and those motions (``(M,)``, sorted)."""
    from pkmcheck.planner.timeline import Pieces, Timeline

    p = timeline.pieces
    k = k[np.argsort(p.motion[k], kind="stable")]
    um, lm = np.unique(p.motion[k], return_inverse=True)
    uc, lc = np.unique(p.curve[k], return_inverse=True)
    pieces = Pieces(curve=lc, motion=lm, d0=p.d0[k], d1=p.d1[k], t0=p.t0[k],
                    duration=p.duration[k], v0=p.v0[k], a=p.a[k])
    return Timeline(curves=timeline.curves.subset(uc), pieces=pieces, motions=um.size,
                    duration=timeline.duration[um], total=timeline.total,
                    model=timeline.model), um


def _bisect(timeline: Timeline, machine: MachineDescription, lim: FloatArray, rtol: float,
            under_rtol: float | None) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`certified_joint_peaks`' bisection over every piece of a timeline (its
    pieces in motion order): attained values, upper bounds ``(M, 6)`` and windows
    ``(M, 12)`` of its M motions."""
    pieces = timeline.pieces
    n = timeline.motions
    fr = _frame(timeline, machine)
    attained = np.zeros((n, 6))
    upper = np.zeros((n, 6))
    # per motion and quantity: the first and last instant of the intervals not proven
    # within the limit (retired ones), and of those proven over it or evaluated over it
    first, last = np.full((n, 6), np.inf), np.full((n, 6), -np.inf)
    sure_first, sure_last = first.copy(), last.copy()
    # the intervals in motion order, kept so (parts replace their parent in place), so
    # that every per-motion gathering is one segmented reduction
    k = np.arange(len(pieces))
    ta, tb = np.zeros(k.size), pieces.duration.copy()
    both = _values(fr, machine, pieces, np.concatenate([k, k]), np.concatenate([ta, tb]))
    va, vb = both[:k.size], both[k.size:]  # each interval's ends' values
    for depth in range(MAX_ROUNDS + 1):
        if not k.size:
            break
        mot = pieces.motion[k]
        seg = _Segments.of(mot)
        at, bt = (pieces.t0[k] + ta)[:, None], (pieces.t0[k] + tb)[:, None]
        seg.raise_to(attained, np.maximum(va, vb))
        lo, hi = _enclose(fr, pieces, k, ta, tb)
        a_lo, a_hi = _magnitudes(lo, hi)
        a_hi = np.where(np.isnan(a_hi), np.inf, a_hi)  # no bound: over
        a_hi = np.maximum(a_hi, np.maximum(va, vb))  # rounding aside, it holds them
        peak = attained[mot]
        over = a_hi > lim
        # what is proven over the limit: an interval's every point, or an end's value
        sure, end_a, end_b = a_lo > lim, va > lim, vb > lim
        seg.lower_to(sure_first, np.where(sure | end_a, at, np.where(end_b, bt, np.inf)))
        seg.raise_to(sure_last, np.where(sure | end_b, bt, np.where(end_a, at, -np.inf)))
        lead, trail = first.copy(), last.copy()
        seg.lower_to(lead, np.where(over, at, np.inf))
        seg.raise_to(trail, np.where(over, bt, -np.inf))
        need = over & (a_hi > peak * (1.0 + rtol))
        if under_rtol is not None:
            need |= a_hi > peak * (1.0 + under_rtol)
        # a window's ends, to WINDOW_S: the first instant over the limit lies between
        # the first interval not proven within it and the first point proven over it;
        # while they are further apart the intervals straddling the limit between them
        # are cut (and the same at the end), down to WINDOW_S / 8 (a joint that runs
        # along its limit, within the bounds' rounding, is never proven either side),
        # and below it while both its ends are within the limit by the peaks' precision
        # (a stretch that comes near the limit, not along it: at a 1.4 % margin a blend
        # arc's last eighth of a millisecond was left over, the window 7 ms too long)
        clear = (va * (1.0 + rtol) < lim) & (vb * (1.0 + rtol) < lim)
        straddle = over & (a_lo <= lim) & (((tb - ta) > 0.125 * WINDOW_S)[:, None] | clear)
        sf, sl = sure_first[mot], sure_last[mot]
        with np.errstate(invalid="ignore"):  # ∞ − ∞: nothing over, nothing to resolve
            need |= straddle & (sf - lead[mot] > WINDOW_S) & (at < sf)
            need |= straddle & (trail[mot] - sl > WINDOW_S) & (bt > sl)
        split = need.any(axis=1) if depth < MAX_ROUNDS else np.zeros(k.size, dtype=bool)
        if depth >= _UNBOUNDED_ROUNDS:
            # an interval with no finite bound (a leg at its reach limit, a motion out of
            # reach) is cut a few times only: it would stay unbounded
            split &= np.isfinite(a_hi).all(axis=1)
        done = ~split
        if done.any():
            rest = _Segments.of(mot[done])
            rest.raise_to(upper, a_hi[done])
            od = over[done]
            rest.lower_to(first, np.where(od, at[done], np.inf))
            rest.raise_to(last, np.where(od, bt[done], -np.inf))
        k, ta, tb, va, vb = k[split], ta[split], tb[split], va[split], vb[split]
        k, ta, tb, va, vb = _cut(fr, machine, pieces, k, ta, tb, va, vb, _PARTS)
    windows = np.full((n, 12), np.nan)
    hot = upper > lim
    windows[:, 0::2] = np.where(hot, first, np.nan)
    windows[:, 1::2] = np.where(hot, last, np.nan)
    return attained, upper, windows


def _kernel_params(kernel: KernelGeometry, sign: float, origin: tuple[float, float]
                   ) -> list[float]:
    """The compiled passes' mechanism and frame (``P_*`` of ``_lines.c`` and
    ``_bisect.c``): serial or not, the carrier's sign, the table origin (mm), then per
    leg its rail's origin (mm), direction, length (mm) and working mode."""
    params = [float(kernel.serial), sign, *origin]
    if kernel.serial:
        return params + [0.0] * 12
    for i in range(2):
        params += [*kernel.origins[i], *kernel.dirs[i], kernel.lengths[i], kernel.modes[i]]
    return params


def _fast_pass(timeline: Timeline, params: list[float], lim: FloatArray, rtol: float,
               under_rtol: float | None, upper: FloatArray, attained: FloatArray) -> IntArray:
    """``_lines.c``'s closed-form enclosures, one per piece, gathered per motion into
    ``upper`` and ``attained`` ``(N, 6)``; the pieces left for the bisection (sorted).

    The straight pieces of a motion whose bounds over them are within every limit (and
    within ``under_rtol`` of its attained values) are done; the bisection gets every
    curved piece and the straight pieces of the other motions, whose bounds are cleared.
    Without ``under_rtol`` (the peaks of a motion within its limits are not asked for)
    arcs (blend arcs, arcs, helices, spirals) of a motion whose straight pieces are
    done get a closed form too, their bounds padded by ``1 + rtol``: a motion whose
    every piece is then within every limit is done, its arcs with it. Its true peaks are
    then under ``lim / (1 + rtol)``, where the bisection too ends every interval within
    the limit (it cuts one over the limit only while over the attained peak by
    ``rtol``): the fast pass decides no motion otherwise than the bisection would. A
    motion with a spline piece leaves its curved pieces to the bisection. Where only a
    proof is asked for, a motion is first enclosed once per run of its pieces on one
    curve (their ranges of speed and acceleration joined: wider than each piece's, so
    within the limits it proves each piece within), piece by piece only where that does
    not prove it within."""
    from pkmcheck.planner.timeline import INSTANT_S

    pieces, curves = timeline.pieces, timeline.curves
    motion = pieces.motion
    grouped = motion.size < 2 or not bool((motion[1:] < motion[:-1]).any())
    order = None if grouped else np.argsort(motion, kind="stable")
    seq = motion if order is None else motion[order]  # the pieces' motions, in pass order
    status = np.zeros(timeline.motions, dtype=np.uint8)
    controls = [*lim, np.nan if under_rtol is None else under_rtol,
                1.0 + rtol if under_rtol is None else 0.0, INSTANT_S]
    spline = (np.zeros(0, dtype=np.bool_) if curves.spline is None
              else np.ascontiguousarray(curves.spline, dtype=np.bool_))
    shared = (np.zeros(0, dtype=np.int64) if order is None else _ints(order),
              _ints(pieces.curve), _ints(motion), _flat(pieces.d0), _flat(pieces.d1),
              _flat(pieces.duration), _flat(pieces.v0), _flat(pieces.a), _flat(curves.base),
              _flat(curves.lin), _flat(curves.ea), _flat(curves.eb), _flat(curves.r0),
              _flat(curves.dr), _flat(curves.phi0), _flat(curves.sweep),
              _flat(curves.length), np.ascontiguousarray(curves.is_arc, dtype=np.bool_),
              spline, np.asarray(params, dtype=np.float64),
              np.asarray(controls, dtype=np.float64), upper, attained, status)
    ends = [0, *_motion_cuts(seq, _bisect_threads(seq.size)), seq.size]
    _side_by_side([functools.partial(compiled_fast_pass, lo, hi, *shared)
                   for lo, hi in itertools.pairwise(ends)])
    # the pieces of the motions not done (few): status 1, their curved pieces; 2, all
    left = np.flatnonzero(status)
    first = np.searchsorted(seq, left, side="left")
    count = np.searchsorted(seq, left, side="right") - first
    at = np.arange(int(count.sum())) + np.repeat(first - np.cumsum(count) + count, count)
    k = at if order is None else order[at]
    keep = (status[motion[k]] == 2) | curves.is_arc[pieces.curve[k]]
    out: IntArray = np.sort(k[keep])
    return out

"""Certification of a morphology the compiled closed-form enclosures do not know.

For a mechanism whose :attr:`~pkmcheck.mechanisms.base.Mechanism.kernel` is ``None``,
every motion is paved in ``s`` as the closed-form path paves it (:mod:`pkmcheck.validate`),
with enclosures built from the mechanism's own interval hooks instead of closed forms:

- the machine point ``M`` and its derivative over a piece ``[s0, s1]``: the certified
  ranges of :func:`pkmcheck.curves.family_ranges` (exact along lines, natural ∩
  mean-value forms along arcs, Bernstein ranges along splines), so the table points
  ``P = T + c M_xy`` of the piece lie in an axis-aligned box and their ``s``-derivatives
  in another;
- every position margin (reach, joint limits, the λ bounds, the singularity thresholds)
  over that box: :meth:`~pkmcheck.mechanisms.base.Mechanism.box_bounds`;
- the joints' ``s``-rates over the two boxes:
  :meth:`~pkmcheck.mechanisms.base.Mechanism.rate_bounds`; a joint's speed is its rate
  times ``F / |M'(s)|``, bounded with the least and the greatest path speed of the piece;
- Z and its speed from the ranges of ``M_z`` and ``M_z'``;
- a check added at run time (:func:`pkmcheck.checks.registered`) by its own ``bound``
  and ``value``, over a :class:`~pkmcheck.validate.problem.Problem` of the program's
  curves whose setup holds the machine's frame and limits (:func:`_setup`).

The checks are the one declaration's (:mod:`pkmcheck.checks`, read through
:func:`pkmcheck.validate.layout.layout`): the rows, the kinds that need the mechanism,
the severities, axes, limits and message templates are those the closed-form path
reads, and the messages are written by the same function
(:mod:`pkmcheck.validate.violations`), so a check reads the same on both paths.

The decision is the closed-form path's: a margin is proven where its lower bound is
≥ −ε (:data:`~pkmcheck.validate.machine_numbers.DECISION_EPS`), violated where its upper bound is
< −ε, and a piece with an undecided margin is halved until it is no longer than
:data:`~pkmcheck.validate.machine_numbers.FLOOR_MM` of path, where it counts as violating. A kind
that needs the mechanism is decided only where both chains are proven to reach, and is
not reported where a chain is proven not to (there the mechanism does not exist); at the
floor it is reported only where the reach is proven. So no stretch of a violation hides
between pieces, whatever the morphology, as long as its hooks are certified enclosures.

Before any paving, a fast pass (:func:`_fast`) proves the straight motions it can from
one box each, all at once: a segment lies in the box of its ends, so every margin over it
is bounded by one call of each hook over those boxes; only the motions it does not
prove are paved. (Measured, it saves nothing yet: the paving's first round encloses each
whole motion in one box too, exactly on lines, at the same cost; the summary's sampling
below costs several times either. A tile grid sharing the hooks' calls among motions, as
the closed-form path's has, is what would.) The worst value of each stretch is found by
branch and bound on the same enclosures (:func:`_worst`): an attained value within 1e-6
of the true extreme of the declared quantity (:func:`_tolerances`), unless its budget
runs out first.

What differs from the closed-form path, stated: the program-wide extremes of the summary
are the most extreme of the values at 33 points of each motion, inner bounds of the true
extremes rather than extremes certified to 1e-6; a joint-speed stretch's ``max_feed`` is
taken from the enclosures' lower bounds over 64 pieces of it, an outer bound (it may
promise less than the joints hold, never more); and the fast pass proves straight
motions one box each, where the closed-form path shares the enclosures of a tile grid
among the motions of a tile.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.checks import PARALLEL_THRESHOLD, SERIAL_THRESHOLD, MachineNumbers, Margin
from pkmcheck.curves import Curves, Family, Paths, family_ranges
from pkmcheck.errors import PkmcheckError
from pkmcheck.frames import machine_to_program
from pkmcheck.gcode.motions import Motions
from pkmcheck.mechanisms.base import BoxBounds
from pkmcheck.mechanisms.parsed import Machine
from pkmcheck.mechanisms.spatial import SpatialBoxBounds
from pkmcheck.report import Violation
from pkmcheck.validate.layout import Layout, layout
from pkmcheck.validate.machine_numbers import DECISION_EPS, FLOOR_MM, Setup
from pkmcheck.validate.pave import Records, merge_stretches
from pkmcheck.validate.problem import Problem, make_problem
from pkmcheck.validate.violations import _what

__all__ = ["GenericOutcome", "certify"]

#: Rounds of halving before the budget is spent (2⁻⁶⁰ of a motion is below any floor).
_MAX_ROUNDS = 60
#: Most pieces one round examines; beyond it the undecided pieces are reported.
_MAX_PIECES = 1 << 20
#: Points of each stretch at which its worst-value search starts (64 pieces).
_WORST_SAMPLES = 65
#: Rounds of halving of the worst-value search (2⁻⁴⁰ of a stretch is far below 1 µm).
_MAX_WORST_ROUNDS = 40
#: Most pieces one round of the worst-value search examines (all stretches together).
_MAX_WORST_PIECES = 1 << 16
#: Points of each motion at which the summary's extremes are taken.
_SUMMARY_SAMPLES = 33


@dataclass(frozen=True, eq=False)
class GenericOutcome:
    """What the generic paving found.

    Attributes
    ----------
    violations
        The report's violations, by motion and parameter.
    capped
        Whether the refinement budget was spent (undecided pieces reported).
    joints
        ``{rho1, rho2, rho3: (min, max)}`` over every reachable point sampled, mm, or
        ``None`` without motions.
    margin_mm
        The smallest distance of a joint to its limit over the points sampled, mm.
    lam
        ``(min λ_1, max λ_2)`` over the points sampled.
    """

    violations: list[Violation]
    capped: bool
    joints: dict[str, tuple[float, float]] | None
    margin_mm: float | None
    lam: tuple[float, float] | None


class PaveRun(Protocol):
    """What the paving and the violations read of one certification, whatever the
    mechanism's dimension (the spatial paving, :mod:`pkmcheck.validate.spatial`, runs
    the same bisection and writes its violations alike): the checks in force, the
    curves paved and their feeds, the numbers the declared limits read, and every
    margin's enclosure over pieces."""

    @property
    def lay(self) -> Layout: ...

    @property
    def curves(self) -> Curves: ...

    @property
    def feeds(self) -> FloatArray: ...

    @property
    def st(self) -> MachineNumbers: ...

    @property
    def pb(self) -> Problem | None: ...

    @property
    def reach_rows(self) -> BoolArray: ...

    @property
    def leg_rows(self) -> BoolArray: ...

    def enclose(self, idx: IntArray, s0: FloatArray, s1: FloatArray
                ) -> tuple[FloatArray, FloatArray]: ...


@dataclass(frozen=True, eq=False)
class _Run:
    """What every enclosure of one certification reads: the machine, the program's
    curves and feeds, the checks in force (:func:`pkmcheck.validate.layout.layout`, the
    one declaration both paths read) and, for a check added at run time, the
    :class:`~pkmcheck.validate.problem.Problem` its hooks take."""

    m: Machine
    fam: Family
    curves: Curves
    feeds: FloatArray
    lay: Layout
    st: Setup
    pb: Problem | None

    @property
    def reach_rows(self) -> BoolArray:
        """``(rows,)``: the rows of the ``unreachable`` check."""
        kinds = [c.kind for c in self.lay.checks]
        out: BoolArray = self.lay.kind_of_sub == kinds.index("unreachable")
        return out

    @property
    def leg_rows(self) -> BoolArray:
        """``(rows,)``: the rows of the checks that need the mechanism (decided only
        where both chains reach; :attr:`pkmcheck.checks.Check.needs_legs`)."""
        out: BoolArray = ~self.lay.legless[self.lay.kind_of_sub]
        return out

    def enclose(self, idx: IntArray, s0: FloatArray, s1: FloatArray
                ) -> tuple[FloatArray, FloatArray]:
        """Every margin's enclosure ``(rows, n)`` over pieces ``[s0, s1]`` of motions
        ``idx``."""
        return _enclose(self, idx, s0, s1)


def _setup(m: Machine) -> Setup:
    """The numbers the checks' declared limits (:attr:`pkmcheck.checks.Margin.limit`)
    and a run-time check's hooks read: the machine's frame, joint limits, λ bounds and
    joint speeds, and the chains' reach lengths. The compiled kernels' leg numbers
    (rails, modes, ``τ``) are NaN: a mechanism without a kernel has none, and a hook that
    read them would get NaN margins, undecided down to the floor (reported), never a
    silent pass."""
    nan2 = np.full((2, 2), np.nan)
    return Setup(
        serial=m.mechanism.is_serial, carrier=m.carrier, table_origin=m.table_origin,
        origins=nan2, dirs=nan2, lengths=np.asarray(m.mechanism.reach_lengths, np.float64),
        modes=np.full(2, np.nan), tau=float("nan"), s12=float("nan"), c12=float("nan"),
        limits=m.limits, lam_bounds=m.lambda_bounds, vmax=m.max_joint_speed,
    )


def _boxes(m: Machine, fam: Family, curves: Curves, idx: IntArray, s0: FloatArray,
           s1: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray,
                                    FloatArray, FloatArray]:
    """Table-point box, its ``s``-derivative box (each ``(n, 2)``, mm) and the ranges of
    ``z`` and ``z'`` ``(2, n)`` over pieces ``[s0, s1]`` of motions ``idx``."""
    rg = family_ranges(fam, curves, idx, s0, s1, second=False)
    c, t = m.carrier, m.table_origin
    if c > 0:
        p_lo, p_hi = t + rg.lo[:2].T, t + rg.hi[:2].T
        d_lo, d_hi = rg.d_lo[:2].T, rg.d_hi[:2].T
    else:
        p_lo, p_hi = t - rg.hi[:2].T, t - rg.lo[:2].T
        d_lo, d_hi = -rg.d_hi[:2].T, -rg.d_lo[:2].T
    return (p_lo, p_hi, d_lo, d_hi, np.stack([rg.lo[2], rg.hi[2]]),
            np.stack([rg.d_lo[2], rg.d_hi[2]]))


def abs_range(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The range of ``|x|`` for ``x ∈ [lo, hi]``; an end that is NaN (an enclosure that
    says nothing) makes it ``[0, ∞]``, so that a speed bounded by it is never proven."""
    top = np.fmax(np.abs(lo), np.abs(hi))
    top = np.where(np.isnan(lo) | np.isnan(hi), np.inf, top)
    low = np.where((lo <= 0.0) & (hi >= 0.0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    low = np.where(np.isnan(low), 0.0, low)
    return low, top


def path_speeds(curves: Curves, idx: IntArray, s0: FloatArray, s1: FloatArray
                 ) -> tuple[FloatArray, FloatArray]:
    """The least and the greatest ``|M'(s)|`` over each piece, mm (``r`` is affine in
    ``s`` on arcs, so the path speed is extreme at an end; splines: their own bounds)."""
    least = curves.least_tangent_norms(idx, s0, s1)
    most = np.maximum(curves.tangent_norms(idx, s0), curves.tangent_norms(idx, s1))
    spl = indices(curves.is_spline[idx])
    if spl.size:
        most[spl] = curves.most_speeds(idx[spl], s0[spl], s1[spl])
    return least, most


def _speeds(m: Machine, p_lo: FloatArray, p_hi: FloatArray, rate: tuple[FloatArray, FloatArray],
            dz: FloatArray, feed: FloatArray, least: FloatArray, most: FloatArray,
            cone: FloatArray | None) -> list[tuple[FloatArray, FloatArray]]:
    """The joint-speed margins' enclosures ``1 − |ρ̇_i| / ρ̇_max,i`` of the three joints.

    ``|ρ̇_i| = |dρ_i/ds| · F / |M'(s)|``: its upper bound divides by the least path speed,
    its lower bound by the greatest. Where the path speed may vanish (a cusp of a spline)
    the upper bound is also ``‖m_i‖ F``: the table's speed is at most the feed, and
    ``‖m_i‖₂ ≤ max |m_i · d|`` over ``d ∈ [−1, 1]²`` (the mechanism's rate bounds); Z's is
    ``F``. On a spline, ``cone`` ``(3, n)`` bounds ``|m_i · M'| / |M'|`` without dividing
    by ``|M'|`` (:func:`_cone_bounds`). A piece along which the machine point does not
    move (``|M'| = 0``) moves no joint.
    """
    r_lo, r_hi = rate
    ones = np.ones(p_lo.shape)
    u_lo, u_hi = m.mechanism.rate_bounds(p_lo, p_hi, -ones, ones)
    row_norm = np.maximum(np.abs(u_lo), np.abs(u_hi))
    out = []
    for i in range(3):
        a_lo, a_hi = abs_range(r_lo[:, i], r_hi[:, i]) if i < 2 else abs_range(dz[0], dz[1])
        cap = feed * (row_norm[:, i] if i < 2 else 1.0)
        if cone is not None:
            cap = np.fmin(cap, feed * cone[i])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            top = np.fmin(np.where(a_hi > 0, a_hi * feed / least, 0.0), cap)
            low = np.where(most > 0, a_lo * feed / most, 0.0)
        top = np.where(most > 0, top, 0.0)
        vmax = m.max_joint_speed[i]
        out.append((1.0 - top / vmax, 1.0 - low / vmax))
    return out


def _cone_bounds(m: Machine, curves: Curves, idx: IntArray, p_lo: FloatArray,
                 p_hi: FloatArray) -> FloatArray | None:
    """On splines, bounds ``(3, n)`` of ``|m_i · M'(s)| / |M'(s)|`` over the pieces, that
    stay finite where ``|M'|`` vanishes (a cusp: a G5 at rest at an end), else ∞.

    ``M'`` is a quadratic Bézier curve with control vectors ``c_k = 3 (P_{k+1} − P_k)``, a
    combination ``Σ w_k c_k`` with ``w_k ≥ 0``, so its direction is ``v / |v|`` for ``v``
    in the hull of the unit vectors ``ĉ_k`` of the nonzero ones; where every two of them
    make ``ĉ_j · ĉ_k ≥ γ > 0``, ``|v|² ≥ γ`` and ``|m_i · M'| / |M'| ≤ max_k |m_i · ĉ_k| / √γ``
    (``m_i`` over the table-point box: the mechanism's rate bounds; Z's row is ``e_z``).
    """
    if curves.spline is None or curves.c1 is None or curves.c2 is None:
        return None
    n = idx.size
    out = np.full((3, n), np.inf)
    k = indices(curves.spline[idx])
    if k.size == 0:
        return None
    mk = idx[k]
    pts = (curves.base[mk], curves.c1[mk], curves.c2[mk], curves.base[mk] + curves.lin[mk])
    vec = [b - a for a, b in itertools.pairwise(pts)]
    norm = [np.sqrt((v * v).sum(axis=1)) for v in vec]
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = [np.where(nv[:, None] > 0, v / nv[:, None], np.nan) for v, nv in zip(vec, norm,
                                                                                 strict=True)]
    gamma = np.full(k.size, 1.0)
    for a in range(3):
        for b in range(a + 1, 3):
            dot = (unit[a] * unit[b]).sum(axis=1)
            gamma = np.fmin(gamma, dot)  # a zero control vector (NaN) takes no part
    ok = gamma > 0
    sign = -1.0 if m.carrier < 0 else 1.0
    best = np.zeros((3, k.size))
    for u in unit:
        d = np.nan_to_num(sign * u[:, :2])
        r_lo, r_hi = m.mechanism.rate_bounds(p_lo[k], p_hi[k], d, d)
        best[:2] = np.maximum(best[:2], np.maximum(np.abs(r_lo), np.abs(r_hi)).T)
        best[2] = np.maximum(best[2], np.abs(np.nan_to_num(u[:, 2])))
    with np.errstate(divide="ignore", invalid="ignore"):
        out[:, k] = np.where(ok, best / np.sqrt(np.where(ok, gamma, 1.0)), np.inf)
    return out


def position_rows(bb: BoxBounds | SpatialBoxBounds, limits: FloatArray,
                  lam_bounds: tuple[float, float], j_lo: FloatArray, j_hi: FloatArray
                  ) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Enclosures ``(lo, hi)`` ``(n,)`` of the position margins, by the name the
    declaration gives each (:attr:`pkmcheck.checks.Margin.name`), from a mechanism's box
    bounds (planar or spatial: one row per leg of ``j_lo``, ``j_hi``, the joints'
    enclosure ``(n, legs)``) and the joint ``limits`` ``(legs, 2)`` or more; each is ≥ 0
    exactly where its check holds."""
    lam_min, lam_max = lam_bounds
    rows: dict[str, tuple[FloatArray, FloatArray]] = {
        "lambda_min": (bb.lam_lo[:, 0] / lam_min - 1.0, bb.lam_hi[:, 0] / lam_min - 1.0),
        "lambda_max": (1.0 - bb.lam_hi[:, 1] / lam_max, 1.0 - bb.lam_lo[:, 1] / lam_max),
        "parallel": (bb.parallel_lo, bb.parallel_hi),
    }
    for i in range(j_lo.shape[1]):  # the legs
        rows[f"reach_{i}"] = (bb.reach_lo[:, i], bb.reach_hi[:, i])
        rows[f"serial_{i}"] = (bb.serial_lo[:, i], bb.serial_hi[:, i])
        rows[f"rho_lo_{i}"] = (j_lo[:, i] - limits[i, 0], j_hi[:, i] - limits[i, 0])
        rows[f"rho_hi_{i}"] = (limits[i, 1] - j_hi[:, i], limits[i, 1] - j_lo[:, i])
    return rows


def _builtin(m: Machine, bb: BoxBounds, z: FloatArray,
             speeds: list[tuple[FloatArray, FloatArray]]
             ) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Enclosures ``(lo, hi)`` ``(n,)`` of the built-in checks' margins
    (:func:`position_rows`, Z travel and the joint speeds)."""
    lim = m.limits
    rows = position_rows(bb, lim, m.lambda_bounds, bb.joints_lo, bb.joints_hi)
    rows["z_lo"] = (z[0] - lim[2, 0], z[1] - lim[2, 0])
    rows["z_hi"] = (lim[2, 1] - z[1], lim[2, 1] - z[0])
    for i, speed in enumerate(speeds):
        rows[f"speed_{i}"] = speed
    return rows


def margin_rows(run: PaveRun, idx: IntArray, s0: FloatArray, s1: FloatArray,
             builtin: dict[str, tuple[FloatArray, FloatArray]]
             ) -> tuple[FloatArray, FloatArray]:
    """Enclosures ``(lo, hi)`` ``(rows, n)`` of every margin row of the checks in force,
    in the layout's order: the built-in ones from ``builtin``, a check added at run time
    from its own ``bound``."""
    lo = np.empty((run.lay.n_sub, idx.size))
    hi = np.empty((run.lay.n_sub, idx.size))
    for c in run.lay.checks:  # the few checks, not the pieces
        a, b = c.rows
        if c.bound is None:
            for r in range(a, b):
                lo[r], hi[r] = builtin[run.lay.margins[r].name]
        else:
            assert run.pb is not None
            got_lo, got_hi = c.bound(run.pb, idx, s0, s1)
            lo[a:b] = np.asarray(got_lo, np.float64).reshape(b - a, idx.size)
            hi[a:b] = np.asarray(got_hi, np.float64).reshape(b - a, idx.size)
    return np.nan_to_num(lo, nan=-np.inf), np.nan_to_num(hi, nan=np.inf)


def _enclose(run: _Run, idx: IntArray, s0: FloatArray, s1: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
    """Every margin's enclosure over pieces ``[s0, s1]`` of motions ``idx``."""
    m, curves = run.m, run.curves
    p_lo, p_hi, d_lo, d_hi, z, dz = _boxes(m, run.fam, curves, idx, s0, s1)
    bb = m.mechanism.box_bounds(p_lo, p_hi, (SERIAL_THRESHOLD, PARALLEL_THRESHOLD))
    rate = m.mechanism.rate_bounds(p_lo, p_hi, d_lo, d_hi)
    least, most = path_speeds(curves, idx, s0, s1)
    cone = _cone_bounds(m, curves, idx, p_lo, p_hi)
    speeds = _speeds(m, p_lo, p_hi, rate, dz, run.feeds[idx], least, most, cone)
    return margin_rows(run, idx, s0, s1, _builtin(m, bb, z, speeds))


def _decide(run: PaveRun, lo: FloatArray, hi: FloatArray
            ) -> tuple[BoolArray, BoolArray, BoolArray]:
    """Per piece and row (each ``(n, rows)``): proven, violated, and whether both chains
    are proven to reach ``(n,)``; the kinds that need the mechanism are decided only
    where both chains reach, and there is nothing to report where one is proven not to."""
    reach_rows, leg_rows = run.reach_rows, run.leg_rows
    ok: BoolArray = np.ascontiguousarray((lo >= -DECISION_EPS).T)
    bad: BoolArray = np.ascontiguousarray((hi < -DECISION_EPS).T)
    reach_in: BoolArray = np.all(ok[:, reach_rows], axis=1)
    reach_out: BoolArray = np.any(bad[:, reach_rows], axis=1)
    bad[:, leg_rows] &= reach_in[:, None]
    ok[:, leg_rows] = (ok[:, leg_rows] & reach_in[:, None]) | reach_out[:, None]
    return ok, bad, reach_in


def _fast(run: _Run) -> BoolArray:
    """``(N,)``: the straight motions proven valid for every check from one box each,
    before any paving (the closed-form path's :mod:`~pkmcheck.validate.fastpass` does the
    same on its tile grid).

    A segment lies in the box of its two ends, so the table points of a straight motion
    lie in the box of its ends' table points (exact, no curve ranges needed), and its
    ``s``-derivative is the constant ``c·D`` (``D`` the motion's displacement, ``|M'| = |D|``
    all along). One call of each of the mechanism's hooks over those boxes then bounds
    every margin of every straight motion at once (:func:`_builtin`, :func:`_speeds`: the
    paving's own enclosures, on these boxes); a motion whose every margin is proven is
    accepted, and only the others are paved. Arcs and splines, motions with a non-finite
    value, and every motion while a check added at run time is in force (its hooks take
    pieces of curves, not boxes) are left to the paving.
    """
    curves = run.curves
    n = len(curves)
    accepted: BoolArray = np.zeros(n, dtype=bool)
    if n == 0 or run.lay.extra:
        return accepted
    m = run.m
    start, lin = curves.base, curves.lin
    straight = ~curves.is_arc & np.isfinite(start).all(axis=1) & np.isfinite(lin).all(axis=1)
    k = indices(straight)
    if k.size == 0:
        return accepted
    a = m.to_table(start[k])
    b = m.to_table(start[k] + lin[k])
    p_lo, p_hi = np.minimum(a, b), np.maximum(a, b)
    d = m.carrier * lin[k, :2]  # dP/ds, constant along the segment
    z0, z1 = start[k, 2], start[k, 2] + lin[k, 2]
    z = np.stack([np.minimum(z0, z1), np.maximum(z0, z1)])
    dz = np.stack([lin[k, 2], lin[k, 2]])
    speed = curves.length[k]
    bb = m.mechanism.box_bounds(p_lo, p_hi, (SERIAL_THRESHOLD, PARALLEL_THRESHOLD))
    rate = m.mechanism.rate_bounds(p_lo, p_hi, d, d)
    speeds = _speeds(m, p_lo, p_hi, rate, dz, run.feeds[k], speed, speed, None)
    lo, hi = margin_rows(run, k, np.zeros(k.size), np.ones(k.size), _builtin(m, bb, z, speeds))
    ok, _, _ = _decide(run, lo, hi)
    accepted[k] = np.all(ok, axis=1)
    return accepted


def pave_pieces(run: PaveRun, first: tuple[FloatArray, FloatArray] | None = None,
                idx: IntArray | None = None) -> tuple[Records, bool]:
    """Violating pieces ``(row, motion, s0, s1)`` of motions ``idx`` (every motion by
    default), and whether the budget ran out; ``first``: the enclosures ``(lo, hi)`` of
    those whole motions, when the caller has them (the first round's)."""
    curves = run.curves
    idx = np.arange(len(curves)) if idx is None else idx
    n = idx.size
    s0, s1 = np.zeros(n), np.ones(n)
    leg_rows = run.leg_rows
    open_: BoolArray = np.ones((n, run.lay.n_sub), dtype=bool)
    found: list[tuple[IntArray, IntArray, FloatArray, FloatArray]] = []
    capped = False
    for rnd in range(_MAX_ROUNDS):
        lo, hi = first if rnd == 0 and first is not None else run.enclose(idx, s0, s1)
        ok, bad, reach_in = _decide(run, lo, hi)
        hit: BoolArray = open_ & bad
        open_ = np.asarray(open_ & ~ok & ~bad)
        floor = (s1 - s0) * curves.speed_bound[idx] <= FLOOR_MM
        at_floor: BoolArray = open_ & floor[:, None]
        at_floor[:, leg_rows] &= reach_in[:, None]
        hit |= at_floor
        open_[floor] = False
        r, c = np.nonzero(hit)
        found.append((c, idx[r], s0[r], s1[r]))
        live = indices(np.any(open_, axis=1))
        idx, s0, s1, open_ = idx[live], s0[live], s1[live], open_[live]
        if live.size == 0:
            break
        if 2 * live.size > _MAX_PIECES:
            break
        mid = 0.5 * (s0 + s1)
        idx = np.concatenate([idx, idx])
        s0, s1 = np.concatenate([s0, mid]), np.concatenate([mid, s1])
        open_ = np.concatenate([open_, open_])
    if idx.size:  # the budget is spent: what is still undecided is reported
        capped = True
        r, c = np.nonzero(open_)
        found.append((c, idx[r], s0[r], s1[r]))
    if not found:
        none = np.zeros(0, np.int64)
        return Records(none, none, np.zeros(0), np.zeros(0)), capped
    rows = [np.concatenate([f[k] for f in found]) for k in range(4)]
    return Records(rows[0].astype(np.int64), rows[1].astype(np.int64),
                   rows[2].astype(np.float64), rows[3].astype(np.float64)), capped


def _quantity(margin: Margin, g: FloatArray, limit: float) -> FloatArray:
    """The quantity a built-in margin row declares as its worst value
    (:attr:`pkmcheck.checks.Margin.quantity`) at the generic margin ``g`` of that row,
    against its declared ``limit``: the inverse of how :func:`_builtin` measures it, by
    the mechanisms' conventions (:class:`~pkmcheck.mechanisms.base.BoxBounds`): reach
    ``1 − (n/L)²``, serial ``β² − β_min²``, parallel ``δ − δ_min``."""
    q = margin.quantity
    if q in ("rho", "z"):  # the joint's value, from its distance to the bound it violates
        out: FloatArray = limit + g if margin.side == 0 else limit - g
    elif q == "lam1":
        out = limit * (1.0 + g)
    elif q in ("lam2", "speed"):
        out = limit * (1.0 - g)
    elif q == "n":
        out = limit * np.sqrt(np.maximum(1.0 - g, 0.0))
    elif q == "beta":
        out = np.sqrt(np.maximum(g + limit * limit, 0.0))
    elif q == "delta":
        out = g + limit
    else:
        raise ValueError(f"margin {margin.name!r}: the generic paving has no {q!r} value")
    return out


#: What a worst-value search gives per stretch: the parameter of its worst point, the
#: declared quantity there, the declared limit, and a lower bound of the stretch's
#: margin over the whole stretch (``max_feed`` is read from it: never more than the
#: joints hold).
Worsts = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


def _tolerances(run: PaveRun, rows: IntArray, g: FloatArray) -> FloatArray:
    """How close, in each row's margin ``g``, the worst-value search must get so that the
    quantity the row declares is within 1e-6 of the true extreme (:func:`_quantity`
    inverts ``g``; the closed-form path's rule, :mod:`pkmcheck.validate.worst`): 1e-6 mm
    of a joint, of Z and of ``δ``; 1e-6 relative of ``λ``, of a speed and of the distance
    to a rail (``n = L √(1 − g)``: a gap ``Δg`` moves ``n`` by ``n·Δg / (2 (1 − g))``);
    ``β = √(g + β_min²)``: a gap ``1e-6 β`` moves ``β`` by < 1e-6 at any ``β ≥ 0``. 1e-6
    of the margin for a check added at run time. Never below 1e-12 (the search ends)."""
    tol = np.full(rows.shape, 1e-6)
    for r in np.unique(rows).tolist():  # the rows found, not the pieces
        sel = rows == r
        margin = run.lay.margins[r]
        if run.lay.checks[int(run.lay.kind_of_sub[r])].bound is not None:
            continue
        q, gs = margin.quantity, g[sel]
        if q == "lam1":
            tol[sel] = 1e-6 * np.abs(1.0 + gs)
        elif q in ("lam2", "speed", "n"):
            tol[sel] = 1e-6 * np.abs(1.0 - gs)
        elif q == "beta":
            tol[sel] = 1e-6 * np.sqrt(np.maximum(gs + margin.limit(run.st) ** 2, 0.0))
    out: FloatArray = np.maximum(np.nan_to_num(tol, nan=1e-12, posinf=1e-6), 1e-12)
    return out


def _row_values(run: PaveRun, rows: IntArray, m: IntArray, a: FloatArray, b: FloatArray
                ) -> FloatArray:
    """The enclosures' lower bound ``(n,)`` of row ``rows[k]`` over piece ``[a, b]`` of
    motion ``m[k]`` (a degenerate piece ``a == b``: the point's own value)."""
    lo, _ = run.enclose(m, a, b)
    out: FloatArray = lo[rows, np.arange(rows.size)]
    return out


def _worst(run: PaveRun, rec: Records) -> Worsts:
    """Per stretch, where its margin row is least, by branch and bound on the box
    enclosures: the point found, the declared quantity there (a check added at run time:
    its own ``value``), the declared limit, and a lower bound of the row's margin over
    the whole stretch (what its ``max_feed`` is taken from).

    The stretch is cut into :data:`_WORST_SAMPLES` − 1 pieces; the best value is the least
    of the row's values at the pieces' ends, an attained value. A piece whose enclosure's
    lower bound cannot beat the best by more than :func:`_tolerances` is dropped, the
    others are halved and their midpoints evaluated, until no piece is left: the best is
    then within the tolerance of the true least margin over the stretch. If
    :data:`_MAX_WORST_ROUNDS` rounds or :data:`_MAX_WORST_PIECES` pieces are spent first,
    the best stays what was found (an attained value, an inner bound of the extreme): so
    it does where the extreme is at the edge of the reach (``β`` and ``λ_1`` go to 0 there
    with an infinite slope, and the enclosures of pieces that straddle the edge are not
    finite), which the closed-form path bisects apart and this search only creeps
    towards.
    """
    k = rec.kind.size
    cut = np.linspace(0.0, 1.0, _WORST_SAMPLES)
    # the row's values at the cut points (degenerate pieces: a point's own values)
    s = (rec.s0[:, None] + (rec.s1 - rec.s0)[:, None] * cut[None, :]).ravel()
    g = _row_values(run, np.repeat(rec.kind, cut.size), np.repeat(rec.motion, cut.size), s, s)
    g_row = g.reshape(k, cut.size)
    at = np.argmin(g_row, axis=1)
    best = g_row[np.arange(k), at]
    s_w = s.reshape(k, cut.size)[np.arange(k), at]
    # the pieces between them and their enclosures
    own = np.repeat(np.arange(k), cut.size - 1)
    a = s.reshape(k, cut.size)[:, :-1].ravel()
    b = s.reshape(k, cut.size)[:, 1:].ravel()
    lb = _row_values(run, rec.kind[own], rec.motion[own], a, b)
    outer = np.full(k, np.inf)
    np.minimum.at(outer, own, lb)
    outer = np.minimum(outer, best)
    for _ in range(_MAX_WORST_ROUNDS):
        live = indices(lb < best[own] - _tolerances(run, rec.kind[own], best[own]))
        if live.size == 0 or 2 * live.size > _MAX_WORST_PIECES:
            break
        own, a, b = own[live], a[live], b[live]
        mid = 0.5 * (a + b)
        g_mid = _row_values(run, rec.kind[own], rec.motion[own], mid, mid)
        # the least midpoint value of each stretch improves its best
        order = np.lexsort((g_mid, own))
        first = np.ones(order.size, dtype=bool)
        first[1:] = own[order][1:] != own[order][:-1]
        top = order[first]
        better = g_mid[top] < best[own[top]]
        best[own[top[better]]] = g_mid[top[better]]
        s_w[own[top[better]]] = mid[top[better]]
        own = np.concatenate([own, own])
        a, b = np.concatenate([a, mid]), np.concatenate([mid, b])
        lb = _row_values(run, rec.kind[own], rec.motion[own], a, b)
    worst = quantities(run, rec, s_w, best)
    limit = np.empty(k)
    for r in np.unique(rec.kind).tolist():  # the rows found, not the stretches
        limit[indices(rec.kind == r)] = run.lay.margins[r].limit(run.st)
    return s_w, worst, limit, outer


def quantities(run: PaveRun, rec: Records, s_w: FloatArray, g_w: FloatArray) -> FloatArray:
    """Per stretch of ``rec``, the quantity its margin row declares as the worst value
    (:attr:`pkmcheck.checks.Margin.quantity`) at its point ``s_w``, where that row's
    margin is ``g_w`` (a check added at run time: its own ``value`` there)."""
    worst = np.empty(rec.kind.size)
    for r in np.unique(rec.kind).tolist():  # the rows found, not the stretches
        sel = indices(rec.kind == r)
        margin = run.lay.margins[r]
        check = run.lay.checks[int(run.lay.kind_of_sub[r])]
        if check.value is not None:
            assert run.pb is not None
            got = np.asarray(check.value(run.pb, rec.motion[sel], s_w[sel]), np.float64)
            worst[sel] = got.reshape(len(check.margins), -1)[r - check.rows[0]]
        else:
            with np.errstate(over="ignore", invalid="ignore"):  # refused by the writer
                worst[sel] = _quantity(margin, g_w[sel], float(margin.limit(run.st)))
    return worst


def write_violations(run: PaveRun, motions: Motions, rec: Records,
                     worst_of: Callable[[PaveRun, Records], Worsts] = _worst,
                     index: IntArray | None = None) -> list[Violation]:
    """One violation per stretch of ``rec``: its check's declared severity, axis and
    words, its worst quantity as ``worst_of`` finds it (by default among
    :data:`_WORST_SAMPLES` points). ``index`` maps the run's curves to ``motions``
    (``None``: the run paves every motion, in order)."""
    k = rec.kind.size
    if k == 0:
        return []
    lay, curves, feeds = run.lay, run.curves, run.feeds
    _, worst, limit, outer = worst_of(run, rec)
    feed = feeds[rec.motion]
    # max_feed from the enclosures' lower bound over the stretch (outer: it never
    # promises more than the joints hold)
    with np.errstate(divide="ignore", invalid="ignore"):
        max_feed = feed / (1.0 - outer)
    glob = rec.motion if index is None else index[rec.motion]
    bad = ~(np.isfinite(worst) & np.isfinite(limit))
    if bad.any():  # as the closed-form path refuses them: a report holds finite numbers
        r = int(indices(bad)[0])
        name = lay.checks[int(lay.kind_of_sub[rec.kind[r]])].kind
        raise PkmcheckError(
            f"the validation of line {int(motions.line[glob[r]])} produced a {name} value "
            "that is not a finite number (the mechanism's enclosures bound nothing there); "
            "expected every result to fit a double")
    p_from = machine_to_program(motions, glob, curves.points(rec.motion, rec.s0))
    p_to = machine_to_program(motions, glob, curves.points(rec.motion, rec.s1))
    kind = lay.kind_of_sub[rec.kind]
    # the words of the closed-form path: the check's declared template, filled alike
    what = _what(lay, kind, rec.kind, worst.tolist(), limit.tolist(), feed.tolist(),
                 max_feed.tolist())
    out = []
    for r in range(k):
        check = lay.checks[int(kind[r])]
        speed = check.kind == "joint_speed"
        s0, s1 = float(rec.s0[r]), float(rec.s1[r])
        out.append(Violation(
            kind=check.kind,
            severity=check.severity,
            line=int(motions.line[glob[r]]),
            motion=int(glob[r]),
            s=(s0, s1),
            **{"from": tuple(float(v) for v in p_from[r])},
            to=tuple(float(v) for v in p_to[r]),
            worst=float(worst[r]),
            limit=float(limit[r]),
            axis=lay.margins[int(rec.kind[r])].axis,
            message=f"{what[r]} (s = {s0:.6f}..{s1:.6f} of the motion)",
            max_feed=float(max_feed[r]) if speed else None,
        ))
    return out


def _summary(m: Machine, curves: Curves) -> tuple[
        dict[str, tuple[float, float]] | None, float | None, tuple[float, float] | None]:
    """Joint ranges, the least joint margin and the λ range over :data:`_SUMMARY_SAMPLES`
    points of every motion (reachable points only)."""
    n = len(curves)
    if n == 0:
        return None, None, None
    u = np.linspace(0.0, 1.0, _SUMMARY_SAMPLES)
    idx = np.repeat(np.arange(n), u.size)
    pts = curves.points(idx, np.tile(u, n))
    post = m.mechanism.postures(m.to_table(pts[:, :2]))
    ok = post.reachable
    rho = np.concatenate([post.joints, pts[:, 2:3]], axis=1)[ok]
    if rho.shape[0] == 0:
        z = pts[:, 2]
        return ({"rho3": (float(z.min()), float(z.max()))}, None, None)
    lim = m.limits
    margin = float(np.min(np.minimum(rho - lim[:, 0], lim[:, 1] - rho)))
    lam = post.amplification_factors[ok]
    joints = {name: (float(rho[:, j].min()), float(rho[:, j].max()))
              for j, name in enumerate(("rho1", "rho2", "rho3"))}
    return joints, margin, (float(lam[:, 0].min()), float(lam[:, 1].max()))


def certify(m: Machine, paths: Paths, feeds: FloatArray) -> GenericOutcome:
    """Pave every motion of ``paths`` on machine ``m`` with the mechanism's interval hooks.

    Parameters
    ----------
    m
        A resolved machine (its mechanism's :meth:`box_bounds` and :meth:`rate_bounds`
        certified enclosures).
    paths
        The program's motions as exact curves.
    feeds : (N,)
        Each motion's effective feed, mm/min.

    Returns
    -------
    GenericOutcome
    """
    n = len(paths)
    curves = paths.curves(np.arange(n))
    fam = Family.of(curves, np.eye(3), np.zeros(3))
    lay = layout()
    st = _setup(m)
    # a check added at run time takes the enclosures' problem (its curves and frame)
    pb = make_problem(st, curves, feeds) if lay.extra else None
    run = _Run(m, fam, curves, feeds, lay, st, pb)
    accepted = _fast(run)
    pieces, capped = pave_pieces(run, idx=indices(~accepted))
    stretches = merge_stretches(pieces)
    order = np.lexsort((stretches.kind, stretches.s0, stretches.motion))
    rec = Records(stretches.kind[order], stretches.motion[order], stretches.s0[order],
                  stretches.s1[order])
    violations = write_violations(run, paths.motions, rec)
    joints, margin, lam = _summary(m, curves)
    return GenericOutcome(violations, capped, joints, margin, lam)


"""The spatial validation's branch and bound (:func:`minimize`), and what it finds: each
stretch's worst value (:func:`worsts`) and the summary's certified extremes
(:func:`summary`). The argument is :mod:`pkmcheck.validate.spatial`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.curves import Family, Paths, family_ranges
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.mechanisms.parsed import Machine
from pkmcheck.mechanisms.spatial import SpatialBoxBounds
from pkmcheck.validate import spatial_kernel
from pkmcheck.validate.generic import (
    PaveRun,
    Worsts,
    quantities,
)
from pkmcheck.validate.layout import Layout
from pkmcheck.validate.machine_numbers import DECISION_EPS, FLOOR_MM
from pkmcheck.validate.pave import Records
from pkmcheck.validate.spatial_enclose import (
    SpatialNumbers,
    SpatialRun,
    enclose_joints,
    enclose_lambda,
    enclose_reach_joints,
    to_base,
)
from pkmcheck.validate.spatial_fast import (
    N_OBJ,
    FastResult,
    least_point_objectives,
    objectives,
    summary_tol,
)
from pkmcheck.validate.spatial_lambda import lambda_ends, monotone_ends, monotone_pieces
from pkmcheck.validate.spatial_lines import (
    LineWorsts,
    lambda_lines,
    line_frame,
    line_worsts,
)

# --- branch and bound ----------------------------------------------------------------

__all__ = ["minimize", "piece_objectives", "summary", "worsts"]

#: Rounds of halving of a worst-value or extreme search (2⁻⁶⁰ of a motion is below the
#: floor) and the most pieces it keeps.
_MAX_ROUNDS = 60
_MAX_PIECES = 1 << 18
#: Stretches whose worst values one search looks for together.
_STRETCHES = 1 << 15
#: How close a worst value or an extreme gets to the true one, by what it measures:
#: joints (mm) and the dimensionless margins, speed margins (of the maximum speed).
TOL_ABS = {"rho": 1e-6, "speed": 1e-9}
TOL_DEFAULT = 1e-7



@dataclass(frozen=True, eq=False)
class _Found:
    """A branch and bound's result per group and objective ``(G, O)``: the least value
    attained (``+∞``: no valid point), where, and the least lower bound (an outer
    bound of the true minimum)."""

    value: FloatArray
    motion: IntArray
    s: FloatArray
    lower: FloatArray
    capped: bool


def minimize(
    bound: Callable[[IntArray, FloatArray, FloatArray, IntArray, bool], FloatArray],
    speed_bound: FloatArray,
    group: IntArray,
    motion: IntArray,
    s0: FloatArray,
    s1: FloatArray,
    value: FloatArray,
    at_m: IntArray,
    at_s: FloatArray,
    tol: Callable[[FloatArray, IntArray], FloatArray],
    first: FloatArray | None = None,
    monotone: Callable[[IntArray, FloatArray, FloatArray, IntArray], BoolArray] | None = None,
) -> _Found:
    """Minimize O objectives over the pieces of G groups, vectorised over all pieces.

    ``bound(motion, s0, s1, group, point)`` gives ``(O, k)``: lower bounds over pieces
    (``−∞`` undecided, ``+∞`` no valid point there), or, ``point`` true and ``s0 = s1``,
    the values at points (``+∞`` where invalid). Starting from the attained ``value``
    ``(G, O)`` (at motion ``at_m``, parameter ``at_s``), each round evaluates every
    piece's bound and the value at its midpoint, drops the pieces that cannot beat the
    best by more than ``tol(best, group)`` (``(O, k)``, the pieces' best values and
    groups), and halves the others; a piece no longer than
    :data:`FLOOR_MM` of path is left with its lower bound counted in ``lower``.
    ``first`` ``(O, k)``, where given, is ``bound`` over the first pieces, known already.
    ``monotone(motion, s0, s1, group)``, where given (one objective), marks the pieces
    ``(k,)`` along which the objective is proven monotone: least at an end, and both ends
    of a piece still searched are points already valued (the first pieces' ends, then
    midpoints), so such a piece is dropped, its least value being attained already.
    """
    value, at_m, at_s = value.copy(), at_m.copy(), at_s.copy()
    g_n, o_n = value.shape
    lower = np.full((g_n, o_n), np.inf)
    capped = False

    def live_of(lb: FloatArray, grp: IntArray) -> BoolArray:
        best = value[grp].T  # (O, k)
        with np.errstate(invalid="ignore"):
            thr = np.where(np.isfinite(best), best - tol(best, grp), np.inf)
        out: BoolArray = lb < thr
        return out

    def attain(mot: IntArray, at: FloatArray, grp: IntArray) -> None:
        """Fold the values at points ``(mot, at)`` into the best of their groups."""
        pv = bound(mot, at, at, grp, True)
        if g_n == 1:  # one group (the summary's): the first least value of each row
            with np.errstate(invalid="ignore"):
                pv = np.where(np.isfinite(pv), pv, np.inf)
            first = np.argmin(pv, axis=1)
            v = pv[np.arange(o_n), first]
            better = indices(v < value[0])
            value[0, better] = v[better]
            at_m[0, better] = mot[first[better]]
            at_s[0, better] = at[first[better]]
            return
        for o in range(o_n):  # the few objectives, not the pieces
            v = pv[o]
            fin = indices(np.isfinite(v))
            if fin.size == 0:
                continue
            order = fin[np.lexsort((v[fin], grp[fin]))]
            first = order[np.r_[True, grp[order][1:] != grp[order][:-1]]]
            g = grp[first]
            better = v[first] < value[g, o]
            g, first = g[better], first[better]
            value[g, o] = v[first]
            at_m[g, o] = mot[first]
            at_s[g, o] = at[first]

    for rnd in range(_MAX_ROUNDS):
        if motion.size == 0:
            break
        lb = first if rnd == 0 and first is not None else bound(motion, s0, s1, group, False)
        # points only on the pieces that may still beat the best (a point's value costs
        # as much as a piece's bound)
        cand = indices(np.asarray(live_of(lb, group).any(axis=0), dtype=bool))
        if cand.size:
            mc, a, b, gc = motion[cand], s0[cand], s1[cand], group[cand]
            if rnd == 0:  # the ends of the first pieces too (every later end is a midpoint)
                attain(np.concatenate([mc, mc, mc]), np.concatenate([a, 0.5 * (a + b), b]),
                       np.concatenate([gc, gc, gc]))
            else:
                attain(mc, 0.5 * (a + b), gc)
        live = live_of(lb, group)
        floor = (s1 - s0) * speed_bound[motion] <= FLOOR_MM
        if monotone is not None:  # the pieces left to halve, and proven least at an end
            test = indices(live[0] & ~floor)
            if test.size:
                live[0, test[monotone(motion[test], s0[test], s1[test], group[test])]] = False
        done = live & floor[None, :]
        if done.any():
            r, c = np.nonzero(done)
            np.minimum.at(lower, (group[c], r), lb[r, c])
        keep = indices(live.any(axis=0) & ~floor)
        if keep.size == 0:
            motion = motion[:0]
            break
        if 2 * keep.size > _MAX_PIECES:
            r, c = np.nonzero(live[:, keep])
            np.minimum.at(lower, (group[keep][c], r), lb[r, keep[c]])
            capped = True
            motion = motion[:0]
            break
        m_, a, b, gr = motion[keep], s0[keep], s1[keep], group[keep]
        half = 0.5 * (a + b)
        motion = np.concatenate([m_, m_])
        s0, s1 = np.concatenate([a, half]), np.concatenate([half, b])
        group = np.concatenate([gr, gr])
    if motion.size:  # rounds spent
        capped = True
        lb = bound(motion, s0, s1, group, False)
        for o in range(o_n):
            np.minimum.at(lower[:, o], group, lb[o])
    return _Found(value, at_m, at_s, np.minimum(lower, value), capped)


# --- worst values ----------------------------------------------------------------------


def _joint_rows(lay: Layout) -> tuple[IntArray, FloatArray]:
    """Per margin row, the leg of a joint-limit row (−1 for the others) and its side
    (``+1``: ``ρ − lo``, ``−1``: ``hi − ρ``)."""
    leg = np.full(lay.n_sub, -1, np.int64)
    side = np.zeros(lay.n_sub)
    for r, mg in enumerate(lay.margins):  # the few rows
        for prefix, sign in (("rho_lo_", 1.0), ("rho_hi_", -1.0)):
            if mg.name.startswith(prefix) and mg.index is not None:
                leg[r], side[r] = mg.index, sign
    return leg, side


def _lambda_lines(sp: SpatialRun, rec: Records, rest: IntArray, row_tol: FloatArray
                  ) -> LineWorsts:
    """The λ stretches of ``rest`` on straight motions wholly within reach, where the
    kernel knows the mechanism (:func:`pkmcheck.validate.spatial_kernel.usable`):
    searched by :func:`minimize` on the compiled enclosures (the tiles', over the box of
    each piece's ends), then valued by the numpy enclosure at the point found (the value
    is attained; the bound is the kernel's, outward by its Weyl margin)."""
    none = LineWorsts(np.zeros(0, np.int64), np.zeros(0), np.zeros(0), np.zeros(0))
    mech = sp.mech
    if not spatial_kernel.usable(mech) or rest.size == 0:
        return none
    lines = lambda_lines(sp, cast(OrthoglideMechanism, mech), rec, rest)
    cand, w, v, a, b, least = lines.at, lines.w, lines.v, lines.a, lines.b, lines.least
    k = cand.size
    if k == 0:
        return none
    kind_tol = row_tol[rec.kind[cand]]

    w, v = np.ascontiguousarray(w), np.ascontiguousarray(v)
    least_u8 = least.astype(np.uint8)

    def bound(j: IntArray, s0: FloatArray, s1: FloatArray, gr: IntArray, point: bool
              ) -> FloatArray:
        # every point of these lines is the mechanism's: no reach to test
        out: FloatArray = spatial_kernel.lambda_line_bounds(mech, sp.st, w, v, least_u8,
                                                            j, s0, s1)[None, :]
        return out

    def tol(best: FloatArray, gr: IntArray) -> FloatArray:
        out: FloatArray = kind_tol[gr][None, :]
        return out

    def monotone(j: IntArray, s0: FloatArray, s1: FloatArray, gr: IntArray) -> BoolArray:
        # the decisions of numpy's search on the same pieces (its lines' own form)
        mono, _ = monotone_ends(cast(OrthoglideMechanism, mech), w[j], v[j], s0, s1, least[j])
        return mono

    speed = sp.curves.speed_bound[rec.motion[cand]]
    s_w, low = np.empty(k), np.empty(k)
    for b0 in range(0, k, _STRETCHES):  # batches: each search's pieces stay bounded
        g = np.arange(b0, min(k, b0 + _STRETCHES))
        found = minimize(bound, speed, g, g, a[g], b[g], np.full((k, 1), np.inf),
                          np.zeros((k, 1), np.int64), a[:, None].copy(), tol,
                          monotone=monotone)
        s_w[g], low[g] = found.s[g, 0], found.lower[g, 0]
    lo, _ = sp.enclose(rec.motion[cand], s_w, s_w)
    value = lo[rec.kind[cand], np.arange(k)]
    return LineWorsts(cand, s_w, value, np.fmin(low, value))


def worsts(run: PaveRun, rec: Records) -> Worsts:
    """Per stretch, the point where its margin row is least (certified to
    :data:`TOL_ABS`), the declared quantity there, the declared limit and the least
    lower bound of the margin over the stretch."""
    sp = cast(SpatialRun, run)
    lay = sp.lay
    k = rec.kind.size
    reach = indices(sp.reach_rows)
    legs = sp.leg_rows
    row_tol = np.array([TOL_ABS.get(lay.margins[r].quantity, TOL_DEFAULT)
                        for r in range(lay.n_sub)])

    row_leg, row_side = _joint_rows(lay)
    mech = sp.mech
    ortho = isinstance(mech, OrthoglideMechanism)
    names = np.array([mg.name for mg in lay.margins])
    is_lam = np.isin(names, ["lambda_min", "lambda_max"])

    def rows_of(mo: IntArray, a: FloatArray, b: FloatArray, row: IntArray
                ) -> tuple[FloatArray, FloatArray]:
        """Each piece's row's margin and its least reach margin, ``(k,)`` each: the
        joint rows and λ's on an Orthoglide from the reach and the joints or λ alone
        (the same bits)."""
        g, r_lo = np.empty(mo.size), np.empty(mo.size)
        none = np.zeros(mo.size, dtype=bool)
        joint = (row_leg[row] >= 0) if ortho else none
        lam_row = is_lam[row] if ortho else none
        sel = indices(lam_row)
        if sel.size:
            reach_lo, lam = enclose_lambda(sp, cast(OrthoglideMechanism, mech), mo[sel],
                                           a[sel], b[sel])
            g[sel] = lam[(names[row[sel]] == "lambda_max").astype(np.int64),
                         np.arange(sel.size)]
            r_lo[sel] = np.nan_to_num(reach_lo, nan=-np.inf).min(axis=1)
        sel = indices(joint)
        if sel.size:
            reach_lo, j_lo, j_hi = enclose_reach_joints(
                sp, cast(OrthoglideMechanism, mech), mo[sel], a[sel], b[sel])
            leg, k = row_leg[row[sel]], np.arange(sel.size)
            lim = sp.st.limits
            g[sel] = np.nan_to_num(np.where(row_side[row[sel]] > 0, j_lo[k, leg] - lim[leg, 0],
                                            lim[leg, 1] - j_hi[k, leg]), nan=-np.inf)
            r_lo[sel] = np.nan_to_num(reach_lo, nan=-np.inf).min(axis=1)
        rest = indices(~joint & ~lam_row)
        if rest.size:
            lo, _ = sp.enclose(mo[rest], a[rest], b[rest])
            g[rest] = lo[row[rest], np.arange(rest.size)]
            r_lo[rest] = lo[reach].min(axis=0)
        return g, r_lo

    def bound(mo: IntArray, a: FloatArray, b: FloatArray, gr: IntArray, point: bool
              ) -> FloatArray:
        row = rec.kind[gr]
        g, r_lo = rows_of(mo, a, b, row)
        if point:  # a point counts if it is one of the mechanism's, for a leg row
            return np.where(legs[row] & (r_lo < 0.0), np.inf, g)[None, :]
        return np.where(legs[row] & (r_lo < -DECISION_EPS), -np.inf, g)[None, :]

    def tol(best: FloatArray, gr: IntArray) -> FloatArray:
        out: FloatArray = row_tol[rec.kind[gr]][None, :]
        return out

    def monotone(mo: IntArray, a: FloatArray, b: FloatArray, gr: IntArray) -> BoolArray:
        """λ's rows on an Orthoglide: the pieces along which σ_max (λ_1's row) or σ_min
        (λ_3's) is proven monotone, on lines by their own form (:func:`monotone_ends`,
        as the compiled search decides them), on other curves from the boxes of their
        points and derivatives (:func:`monotone_pieces`)."""
        row = rec.kind[gr]
        out = np.zeros(mo.size, dtype=bool)
        lam_row = is_lam[row]
        line = lam_row & ~sp.curves.is_arc[mo]
        orth = cast(OrthoglideMechanism, mech)
        sel = indices(line)
        if sel.size:
            w, v = line_frame(sp, mo[sel])
            out[sel], _ = monotone_ends(orth, w, v, a[sel], b[sel],
                                        names[row[sel]] == "lambda_min")
        sel = indices(lam_row & ~line)
        if sel.size:
            rg = family_ranges(sp.fam, sp.curves, mo[sel], a[sel], b[sel], second=False)
            p_lo, p_hi = to_base(sp.m, rg.lo, rg.hi, True)
            d_lo, d_hi = to_base(sp.m, rg.d_lo, rg.d_hi, False)
            out[sel], _ = monotone_pieces(orth, p_lo, p_hi, d_lo, d_hi,
                                          names[row[sel]] == "lambda_min")
        return out

    s_w, g_w, low = np.empty(k), np.empty(k), np.empty(k)
    # the joint limits on lines in closed form (an Orthoglide's), the rest searched
    lw = line_worsts(sp, rec, row_leg, row_side, row_tol)
    s_w[lw.done], g_w[lw.done], low[lw.done] = lw.s, lw.value, lw.lower
    todo = np.ones(k, dtype=bool)
    todo[lw.done] = False
    # λ on lines where it is proven monotone: at an end (an Orthoglide's), the rest searched
    ends = lambda_ends(sp, rec, indices(todo))
    s_w[ends.done], g_w[ends.done], low[ends.done] = ends.s, ends.value, ends.lower
    todo[ends.done] = False
    lam = _lambda_lines(sp, rec, indices(todo), row_tol)
    s_w[lam.done], g_w[lam.done], low[lam.done] = lam.s, lam.value, lam.lower
    todo[lam.done] = False
    rest = indices(todo)
    for b0 in range(0, rest.size, _STRETCHES):  # batches: each search's pieces stay bounded
        g = rest[b0:b0 + _STRETCHES]
        found = minimize(bound, sp.curves.speed_bound, g, rec.motion[g], rec.s0[g],
                          rec.s1[g], np.full((k, 1), np.inf), np.zeros((k, 1), np.int64),
                          rec.s0[:, None].copy(), tol, monotone=monotone if ortho else None)
        s_w[g], g_w[g], low[g] = found.s[g, 0], found.value[g, 0], found.lower[g, 0]
    # a stretch with no valid point at all (a sliver at a reach limit): its lower end
    none = ~np.isfinite(g_w)
    if none.any():
        lo, _ = sp.enclose(rec.motion[none], rec.s0[none], rec.s0[none])
        g_w[none] = lo[rec.kind[none], np.arange(int(none.sum()))]
        s_w[none] = rec.s0[none]
    worst = quantities(run, rec, s_w, g_w)
    limit = np.empty(k)
    for r in np.unique(rec.kind).tolist():  # the rows found, not the stretches
        limit[rec.kind == r] = lay.margins[r].limit(sp.st)
    # the true least margin is at least the pieces' bounds and the attained value less
    # the search's tolerance: max_feed read from it never promises more than is held
    outer = np.fmin(low, g_w - row_tol[rec.kind])
    return s_w, worst, limit, outer


# --- the summary -----------------------------------------------------------------------


def piece_objectives(st: SpatialNumbers, j_lo: FloatArray, j_hi: FloatArray,
                      bb: SpatialBoxBounds) -> FloatArray:
    """The summary's lower bounds ``(9, k)`` over pieces from their enclosures: ``−∞``
    where the reach is not proven (undecided), ``+∞`` where a leg is proven not to
    reach (no point of the mechanism there)."""
    obj = np.nan_to_num(objectives(st, bb, j_lo, j_hi), nan=-np.inf)
    out = np.where(np.all(bb.reach_lo >= -DECISION_EPS, axis=1), obj, -np.inf)
    return np.where(np.any(bb.reach_hi < -DECISION_EPS, axis=1), np.inf, out)


def _shared_ends(todo: IntArray, mo: IntArray, s: FloatArray, pts: FloatArray) -> IntArray:
    """Per point ``(K,)`` (of motions ``todo[mo]`` at ``s``, machine points ``pts``
    ``(K, 3)``): where a motion's end is, to the bit, a point of the next motion's start
    among them (the program's motions join end to start), that start's position, else
    −1. The same point's values are the same bits, and the screen of
    :func:`~pkmcheck.validate.spatial_fast.least_point_objectives` reads the least of
    the points, which a twin does not change: copied, they are every point's own."""
    twin = np.full(mo.size, -1, np.int64)
    ends, starts = indices(s == 1.0), indices(s == 0.0)
    if ends.size == 0 or starts.size == 0:
        return twin
    start_at = np.full(todo.size + 1, -1, np.int64)
    start_at[mo[starts]] = starts
    nxt = mo[ends] + 1
    follows = np.zeros(ends.size, dtype=bool)
    inside = indices(nxt < todo.size)
    follows[inside] = todo[nxt[inside]] == todo[mo[ends[inside]]] + 1
    cand = start_at[np.where(follows, nxt, todo.size)]
    sel = indices(cand >= 0)
    same = np.all(pts[ends[sel]] == pts[cand[sel]], axis=1)
    twin[ends[sel[same]]] = cand[sel[same]]
    return twin


def summary(m: Machine, st: SpatialNumbers, paths: Paths, fast: FastResult, rest: IntArray,
             rest_lower: FloatArray
             ) -> tuple[tuple[dict[str, tuple[float, float]] | None, float | None,
                              tuple[float, float] | None], bool]:
    """The program's joint ranges, least joint margin and λ range (λ_1 min, λ_3 max),
    certified by :func:`minimize` over the fast pass's candidates and the motions it
    did not accept (``rest``, whose whole-motion lower bounds are ``rest_lower``
    ``(9, k)``) that could beat them (reachable points only)."""
    n = len(paths)
    if n == 0:
        return (None, None, None), False
    best = fast.best.copy()
    thr = np.where(np.isfinite(best), best - summary_tol(best[:, None])[:, 0], np.inf)
    cand = fast.candidates[np.any(fast.lower < thr[:, None], axis=0)]
    todo = np.union1d(cand, rest[np.any(rest_lower < thr[:, None], axis=0)])
    best_m, best_s = fast.best_motion.copy(), fast.best_s.copy()
    curves = paths.curves(todo)
    run = SpatialRun(m, Family.of(curves, np.eye(3), np.zeros(3)), curves, np.zeros(todo.size),
               st, todo)

    def bound(mo: IntArray, a: FloatArray, b: FloatArray, gr: IntArray, point: bool
              ) -> FloatArray:
        if point:  # one group: the least of the points is all that counts
            pts = curves.points(mo, a)
            twin = _shared_ends(todo, mo, a, pts)
            own = indices(twin < 0)
            if own.size == mo.size:
                return least_point_objectives(m, st, pts)
            out = np.empty((N_OBJ, mo.size))
            out[:, own] = least_point_objectives(m, st, pts[own])
            dup = indices(twin >= 0)
            out[:, dup] = out[:, twin[dup]]
            return out
        *_, j_lo, j_hi, bb = enclose_joints(run, mo, a, b)
        return piece_objectives(st, j_lo, j_hi, bb)

    k = todo.size
    # the whole motions' bounds: the paved ones' are known (the same enclosures), the
    # fast pass's candidates' are made
    pos = np.minimum(np.searchsorted(rest, todo), max(rest.size - 1, 0))
    paved = rest[pos] == todo if rest.size else np.zeros(k, dtype=bool)
    first = np.empty((rest_lower.shape[0], k))
    first[:, paved] = rest_lower[:, pos[paved]]
    made = indices(~paved)
    first[:, made] = bound(made, np.zeros(made.size), np.ones(made.size),
                           np.zeros(made.size, np.int64), False)
    found = minimize(bound, curves.speed_bound, np.zeros(k, np.int64), np.arange(k),
                      np.zeros(k), np.ones(k), best[None, :], best_m[None, :],
                      best_s[None, :], lambda b, _: summary_tol(b), first)
    v = found.value[0]
    if not np.all(np.isfinite(v[:6])):  # no reachable point at all
        return (None, None, None), found.capped
    joints = {f"rho{i + 1}": (float(v[i]), float(-v[3 + i])) for i in range(3)}
    return (joints, float(v[8]), (float(v[6]), float(-v[7]))), found.capped


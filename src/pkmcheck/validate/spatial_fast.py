"""The spatial validation's fast pass: straight motions accepted without their curves.

From :data:`TILE_MIN` straight motions on, the program's extent is cut into at most
about :data:`TILE_CELLS` cubic tiles, each padded far beyond the rounding of its index
and enclosed once; a line whose ends lie in a 2×2×2 block of proven tiles lies in the
block (a segment is in its ends' box). The other lines are checked as the box of their
ends, in blocks of :data:`BLOCK`. The pass only ever accepts; the rest are paved. It
also keeps what the summary's search needs (:class:`FastResult`).

On an Orthoglide, where the compiled kernel is built, the tiles' enclosures, the lookup
of every motion in the grid, the box pass and the tiled motions' bounds run in C
(:mod:`pkmcheck.validate.spatial_kernel`); the numpy functions here are the reference
(the tests hold the two to the same accepted motions and reports) and the fallback.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.checks import PARALLEL_THRESHOLD, SERIAL_THRESHOLD
from pkmcheck.gcode.motions import MotionKind, Motions
from pkmcheck.mechanisms.orthoglide import (
    OrthoglideMechanism,
    singular_value_brackets,
    singular_values,
)
from pkmcheck.mechanisms.parsed import Machine
from pkmcheck.mechanisms.spatial import SpatialBoxBounds, SpatialMechanism
from pkmcheck.validate import spatial_kernel
from pkmcheck.validate.machine_numbers import DECISION_EPS
from pkmcheck.validate.spatial_enclose import SpatialNumbers, spatial_position_rows, to_base
from pkmcheck.validate.spatial_kernel import TileEnclosures

# --- the fast pass: tiles, then one box per straight motion --------------------------

__all__ = ["BLOCK", "N_OBJ", "FastResult", "fast_pass", "least_point_objectives", "objectives",
           "point_objectives", "summary_tol"]

#: Straight motions the fast pass checks per call (bounds its temporaries).
BLOCK = 65536



@dataclass(frozen=True, eq=False)
class FastResult:
    """What the fast pass found: the motions it accepted, and for the summary the
    accepted motions whose extremes it could not rule out (``candidates``, with the lower
    bounds ``lower (O, k)`` of the summary's objectives over their boxes) and the best
    values attained at points of accepted motions (``best (O,)``, motion, parameter)."""

    accepted: BoolArray
    candidates: IntArray
    lower: FloatArray
    best: FloatArray
    best_motion: IntArray
    best_s: FloatArray


def objectives(st: SpatialNumbers, bb: SpatialBoxBounds, j_lo: FloatArray,
                j_hi: FloatArray) -> FloatArray:
    """Lower bounds ``(9, n)`` of what the summary minimizes: ρ_1..ρ_3, −ρ_1..−ρ_3,
    λ_1, −λ_3 and the least distance of a joint to its limit."""
    return np.vstack([j_lo.T, -j_hi.T, bb.lam_lo[:, 0], -bb.lam_hi[:, 1],
                      least_margin(st, j_lo, j_hi)])


def least_margin(st: SpatialNumbers, j_lo: FloatArray, j_hi: FloatArray) -> FloatArray:
    """``(n,)``: a lower bound of the least distance of a joint to its limits, for joints
    in ``[j_lo, j_hi]`` ``(n, 3)``, mm (column by column)."""
    lim = st.limits
    out: FloatArray = np.minimum(j_lo[:, 0] - lim[0, 0], lim[0, 1] - j_hi[:, 0])
    for i in (1, 2):
        out = np.minimum(out, np.minimum(j_lo[:, i] - lim[i, 0], lim[i, 1] - j_hi[:, i]))
    return out


N_OBJ = 9
#: At most about this many tiles in the fast pass's grid (one enclosure each), and the
#: fewest straight motions for which the grid is made.
TILE_CELLS = 1 << 15
TILE_MIN = 4096


def _position_ok(st: SpatialNumbers, bb: SpatialBoxBounds) -> BoolArray:
    """``(K,)``: every position margin proven over the boxes (reach included)."""
    ok = np.ones(bb.reach_lo.shape[0], dtype=bool)
    for lo, _ in spatial_position_rows(st, bb, bb.joints_lo, bb.joints_hi).values():
        ok &= lo >= -DECISION_EPS  # NaN: not proven
    return ok


def _row_bounds(m_lo: FloatArray, m_hi: FloatArray, d: FloatArray) -> FloatArray:
    """``max |(J⁻¹ d)_i|`` ``(k, 3)`` for ``J⁻¹`` in ``[m_lo, m_hi]`` ``(k, 3, 3)`` and
    vectors ``d`` ``(k, 3)`` (interval products, exact per entry since ``d`` is a
    point), column by column (reductions over an axis of 3 are slow)."""
    out = np.empty(d.shape)
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(3):
            lo = hi = np.zeros(d.shape[0])
            for j in range(3):
                a, b = m_lo[:, i, j] * d[:, j], m_hi[:, i, j] * d[:, j]
                lo, hi = lo + np.minimum(a, b), hi + np.maximum(a, b)
            out[:, i] = np.maximum(np.abs(lo), np.abs(hi))
    return out


def _speeds_ok(st: SpatialNumbers, m_lo: FloatArray, m_hi: FloatArray, u: FloatArray,
               feed: FloatArray) -> BoolArray:
    """``(k,)``: ``|ρ̇_i| = F |J⁻¹ u|_i`` within each maximum for ``J⁻¹`` in
    ``[m_lo, m_hi]`` ``(k, 3, 3)`` and unit directions ``u`` ``(k, 3)``."""
    top = _row_bounds(m_lo, m_hi, u)
    ok = np.ones(u.shape[0], dtype=bool)
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(3):
            ok &= 1.0 - top[:, i] * feed / st.vmax[i] >= -DECISION_EPS
    return ok


def _directions(carrier: float, a: FloatArray, e: FloatArray, length: FloatArray
                ) -> FloatArray:
    """Unit base-frame directions ``(k, 3)`` of straight motions (0 if of no length)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(length[:, None] > 0, carrier * (e - a) / length[:, None], 0.0)


def _block3(x: FloatArray, fill: float, reduce: Callable[[FloatArray, FloatArray], FloatArray]
            ) -> FloatArray:
    """``reduce`` over each 2×2×2 block of tiles (``fill`` past the far edges), on the
    last three axes of ``x``."""
    pad = [(0, 0)] * (x.ndim - 3) + [(0, 1)] * 3
    p = np.pad(x, pad, constant_values=fill)
    out = p[..., :-1, :-1, :-1]
    for di, dj, dk in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1),
                       (1, 1, 1)):
        out = reduce(out, p[..., di:p.shape[-3] - 1 + di, dj:p.shape[-2] - 1 + dj,
                            dk:p.shape[-1] - 1 + dk])
    return out


@dataclass(frozen=True, eq=False)
class _Tiles:
    """What the tile grid gives each straight motion it examined: accepted or not, its
    block of 2×2×2 tiles, and over each block the summary's lower bounds
    ``(9, blocks)`` and ``J⁻¹``'s entries ``[lo, hi]`` ``(blocks, 3, 3)``."""

    accepted: BoolArray
    cell: IntArray
    lower: FloatArray
    inv_lo: FloatArray
    inv_hi: FloatArray


def _tile_enclosures(mech: SpatialMechanism, st: SpatialNumbers, t_lo: FloatArray,
                     t_hi: FloatArray) -> TileEnclosures:
    """The tiles' enclosures ``[t_lo, t_hi]`` ``(K, 3)`` by the mechanism's ``box_bounds``
    and ``rate_bounds`` of the unit vectors (column ``j`` of ``J⁻¹`` is ``J⁻¹ e_j``): the
    reference of :func:`pkmcheck.validate.spatial_kernel.tile_enclosures`."""
    bb = mech.box_bounds(t_lo, t_hi, (SERIAL_THRESHOLD, PARALLEL_THRESHOLD))
    cols = [mech.rate_bounds(t_lo, t_hi, np.tile(e, (t_lo.shape[0], 1)),
                             np.tile(e, (t_lo.shape[0], 1))) for e in np.eye(3)]
    inv_lo = np.stack([c[0] for c in cols], axis=-1).reshape(-1, 9)
    inv_hi = np.stack([c[1] for c in cols], axis=-1).reshape(-1, 9)
    return TileEnclosures(_position_ok(st, bb), inv_lo, inv_hi,
                          objectives(st, bb, bb.joints_lo, bb.joints_hi))


def _lookup(st: SpatialNumbers, carrier: float, g0: FloatArray, inv_h: float,
            shape: tuple[int, ...], start: FloatArray, end: FloatArray, feeds: FloatArray,
            lengths: FloatArray, blk_ok: BoolArray, held: FloatArray, blk_lo: FloatArray,
            blk_hi: FloatArray) -> tuple[BoolArray, IntArray]:
    """Each straight motion's block and whether it proves it, in slices of :data:`BLOCK`
    (views, no gathers): the reference of :func:`pkmcheck.validate.spatial_kernel.lookup`
    (same arguments and results)."""
    n = start.shape[0]
    acc = np.zeros(n, dtype=bool)
    cell = np.zeros(n, np.int64)
    for b0 in range(0, n, BLOCK):
        sl = slice(b0, min(n, b0 + BLOCK))
        a, e = start[sl], end[sl]
        c = np.zeros(a.shape[0], np.int64)
        fits = np.ones(a.shape[0], dtype=bool)
        for k in range(3):  # per axis: the two ends' tiles at most one apart
            # x − g0 ≥ 0: truncation is the floor
            ia = ((a[:, k] - g0[k]) * inv_h).astype(np.int64)
            ie = ((e[:, k] - g0[k]) * inv_h).astype(np.int64)
            fits &= np.abs(ia - ie) <= 1
            c = c * shape[k] + np.minimum(ia, ie)
        fits &= blk_ok[c]
        fast = feeds[sl] <= held[c]
        slow = indices(fits & ~fast)
        if slow.size:
            u = _directions(carrier, a[slow], e[slow], lengths[sl][slow])
            fast[slow] = _speeds_ok(st, blk_lo[c[slow]], blk_hi[c[slow]], u, feeds[sl][slow])
        acc[sl] = fits & fast
        cell[sl] = c
    return acc, cell


def _tile_pass(m: Machine, st: SpatialNumbers, motions: Motions, lines: IntArray,
               lengths: FloatArray, feeds: FloatArray) -> _Tiles:
    """Accept the short straight motions ``lines`` that lie in a 2×2×2 block of proven
    tiles of a grid over their extent (at most about :data:`TILE_CELLS` tiles, one
    enclosure each): a segment lies in its end points' box, which lies in the block.

    """
    none = _Tiles(np.zeros(lines.size, dtype=bool), np.zeros(lines.size, np.int64),
                  np.zeros((N_OBJ, 0)), np.zeros((0, 3, 3)), np.zeros((0, 3, 3)))
    if lines.size < TILE_MIN:  # the box pass alone is cheaper than the grid
        return none
    mech = cast(SpatialMechanism, m.mechanism)
    start, end = motions.start, motions.end
    # every motion's ends (a grid over more than the lines costs nothing in soundness),
    # column by column (a reduction over the rows of an (N, 3) array is ten times slower)
    g0 = np.array([min(start[:, k].min(), end[:, k].min()) for k in range(3)])
    g1 = np.array([max(start[:, k].max(), end[:, k].max()) for k in range(3)])
    if not (np.all(np.isfinite(g0)) and np.all(np.isfinite(g1))):
        return none
    ext = g1 - g0
    floor_h = max(float(ext.max()) / 64.0, 1e-3)
    h = max(floor_h, float(np.cbrt(np.prod(ext + floor_h) / TILE_CELLS)))
    shape = tuple(int(v) for v in (ext / h).astype(np.int64) + 2)
    # padding: ≫ the rounding of floor((x − g0) / h) (relative 1e-16 of the coordinates)
    pad = 1e-7 * max(h, float(np.abs(g0).max()), float(np.abs(g1).max()), 1.0)
    grid = np.stack(np.meshgrid(*(np.arange(k) for k in shape), indexing="ij"), axis=-1)
    centre = g0 + (grid.reshape(-1, 3) + 0.5) * h
    t_lo, t_hi = to_base(m, (centre - 0.5 * h - pad).T, (centre + 0.5 * h + pad).T, True)
    enc = (spatial_kernel.tile_enclosures if spatial_kernel.usable(mech)
           else _tile_enclosures)(mech, st, t_lo, t_hi)
    ok = enc.ok.reshape(shape)
    # J⁻¹'s entries over each tile
    j_lo = enc.inv_lo.reshape(*shape, 9)
    j_hi = enc.inv_hi.reshape(*shape, 9)
    blk_ok = _block3(ok.astype(np.float64), 0.0, np.minimum).ravel() > 0.5
    blk_lo = _block3(np.moveaxis(np.nan_to_num(j_lo, nan=-np.inf), -1, 0), np.inf,
                     np.minimum).reshape(9, -1).T.reshape(-1, 3, 3)
    blk_hi = _block3(np.moveaxis(np.nan_to_num(j_hi, nan=np.inf), -1, 0), -np.inf,
                     np.maximum).reshape(9, -1).T.reshape(-1, 3, 3)
    obj = enc.objectives.reshape(N_OBJ, *shape)
    blk_obj = _block3(np.nan_to_num(obj, nan=-np.inf), np.inf, np.minimum).reshape(N_OBJ, -1)
    # the feed each block holds whatever the direction: |ρ̇_i| = |m_i·Ṗ| ≤ ‖m_i‖ F, and
    # ‖m_i‖ ≤ √Σ_j max|J⁻¹_ij| (a motion above it is checked by its own direction)
    with np.errstate(divide="ignore", invalid="ignore"):
        row = np.sqrt((np.maximum(np.abs(blk_lo), np.abs(blk_hi)) ** 2).sum(axis=2))
        held = np.nan_to_num((st.vmax * (1.0 + DECISION_EPS) / row).min(axis=1), nan=0.0)
    inv_h = 1.0 / h  # the tiles' padding covers the rounding of the product
    args = (st, m.carrier, g0, inv_h, shape, start, end, feeds, lengths, blk_ok, held,
            blk_lo, blk_hi)
    # every motion (the arcs are dropped at the end)
    acc, cell = (spatial_kernel.lookup if spatial_kernel.usable(mech) else _lookup)(*args)
    return _Tiles(acc[lines], cell[lines], blk_obj, blk_lo, blk_hi)


def _line_objectives(m: Machine, st: SpatialNumbers, a: FloatArray, e: FloatArray,
                     slope: FloatArray, j_lo: FloatArray, j_hi: FloatArray, lam: FloatArray
                     ) -> FloatArray:
    """The summary's lower bounds ``(9, k)`` over straight motions from ``a`` to ``e``
    (machine points ``(k, 3)``) wholly within reach: the joints' box enclosure
    ``[j_lo, j_hi]`` intersected with the mean-value form ``ρ(mid) ± slope/2``
    (``slope`` ``(k, 3)`` bounds ``|dρ/ds|`` along the motion, ``s`` its fraction), and
    the λ rows ``lam`` ``(2, k)`` as given."""
    mech = cast(SpatialMechanism, m.mechanism)
    rho_m, _ = mech.inverse_kinematics(m.table_origin + m.carrier * 0.5 * (a + e))
    with np.errstate(invalid="ignore", over="ignore"):
        lo = np.fmax(j_lo, rho_m - 0.5 * slope)
        hi = np.fmin(j_hi, rho_m + 0.5 * slope)
    return np.vstack([lo.T, -hi.T, lam, least_margin(st, lo, hi)])


def _box_pass(m: Machine, st: SpatialNumbers, motions: Motions, idx: IntArray,
              lengths: FloatArray, feeds: FloatArray) -> tuple[BoolArray, FloatArray]:
    """Check the straight motions ``idx`` as the box of their ends each (blocks of
    :data:`BLOCK`): the accepted mask and the summary's lower bounds ``(9, k)`` over
    them (:func:`_line_objectives`)."""
    mech = cast(SpatialMechanism, m.mechanism)
    ok = np.zeros(idx.size, dtype=bool)
    obj = np.empty((N_OBJ, idx.size))
    for b0 in range(0, idx.size, BLOCK):
        blk = idx[b0:b0 + BLOCK]
        a, e = motions.start[blk], motions.end[blk]
        if spatial_kernel.usable(mech):
            ok[b0:b0 + BLOCK], obj[:, b0:b0 + BLOCK] = spatial_kernel.line_boxes(
                m, st, a, e, lengths[blk], feeds[blk])
            continue
        p_lo, p_hi = to_base(m, np.minimum(a, e).T, np.maximum(a, e).T, True)
        d = m.carrier * (e - a)  # dP/ds along the line
        thresholds = (SERIAL_THRESHOLD, PARALLEL_THRESHOLD)
        if isinstance(mech, OrthoglideMechanism):  # the legs' ranges made once for both
            bb, (r_lo, r_hi) = mech.box_and_rate_bounds(p_lo, p_hi, d, d, thresholds)
        else:
            bb = mech.box_bounds(p_lo, p_hi, thresholds)
            r_lo, r_hi = mech.rate_bounds(p_lo, p_hi, d, d)
        length = lengths[blk]
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # ∞: not reached
            slope = np.maximum(np.abs(r_lo), np.abs(r_hi))
            speed = np.where(length[:, None] > 0, slope / length[:, None], 0.0) * feeds[blk, None]
            fine = np.all(1.0 - speed / st.vmax >= -DECISION_EPS, axis=1)
        good = _position_ok(st, bb) & fine
        ok[b0:b0 + BLOCK] = good
        lam = np.vstack([bb.lam_lo[:, 0], -bb.lam_hi[:, 1]])
        obj[:, b0:b0 + BLOCK] = np.where(
            good, _line_objectives(m, st, a, e, slope, bb.joints_lo, bb.joints_hi, lam), -np.inf)
    return ok, obj


def _tiled_objectives(m: Machine, st: SpatialNumbers, motions: Motions, idx: IntArray,
                      cell: IntArray, tiles: _Tiles) -> FloatArray:
    """The summary's lower bounds ``(9, k)`` over tile-accepted straight motions ``idx``
    (their blocks ``cell``) without another enclosure: the joints' mean-value form with
    ``|dρ/ds|`` from the block's ``J⁻¹`` (:func:`_line_objectives`), λ from the block."""
    out = np.empty((N_OBJ, idx.size))
    inf = np.full((min(BLOCK, idx.size), 3), np.inf)
    for b0 in range(0, idx.size, BLOCK):
        blk, c = idx[b0:b0 + BLOCK], cell[b0:b0 + BLOCK]
        a, e = motions.start[blk], motions.end[blk]
        if spatial_kernel.usable(m.mechanism):
            out[:, b0:b0 + BLOCK] = spatial_kernel.tiled_objectives(
                m, st, a, e, c, tiles.inv_lo, tiles.inv_hi, tiles.lower[6:8, c])
            continue
        d = m.carrier * (e - a)
        slope = _row_bounds(tiles.inv_lo[c], tiles.inv_hi[c], d)
        k = blk.size
        out[:, b0:b0 + BLOCK] = _line_objectives(m, st, a, e, slope, -inf[:k], inf[:k],
                                                  tiles.lower[6:8, c])
    return out


def fast_pass(m: Machine, st: SpatialNumbers, motions: Motions, lengths: FloatArray,
               feeds: FloatArray) -> FastResult:
    """Accept straight motions by the tile grid (:func:`_tile_pass`), then by their own
    boxes (:func:`_box_pass`); and keep, for the summary, the accepted motions whose
    lower bounds could beat a value attained on an accepted motion."""
    n = len(motions)
    accepted = np.zeros(n, dtype=bool)
    lines = indices(np.asarray(motions.kind < MotionKind.ARC))
    tiles = _tile_pass(m, st, motions, lines, lengths, feeds)
    by_tile = tiles.accepted
    tiled, cell = lines[by_tile], tiles.cell[by_tile]
    accepted[tiled] = True
    best = np.full(N_OBJ, np.inf)
    best_m = np.zeros(N_OBJ, np.int64)
    best_s = np.zeros(N_OBJ)

    def seed(mots: IntArray, lower: FloatArray) -> None:
        """Attained values at the ends of each objective's most promising motion."""
        nonlocal best, best_m, best_s
        if mots.size == 0:
            return
        at = mots[np.argmin(lower, axis=1)]
        for s_end, pts in ((0.0, motions.start[at]), (1.0, motions.end[at])):
            got = point_objectives(m, st, pts)[np.arange(N_OBJ), np.arange(N_OBJ)]
            better = got < best
            best, best_m = np.where(better, got, best), np.where(better, at, best_m)
            best_s = np.where(better, s_end, best_s)

    def threshold() -> FloatArray:
        out: FloatArray = best - summary_tol(best[:, None])[:, 0]
        return out

    # the tiled motions: their blocks' bounds, then their own where those may win
    cand_t = np.zeros(0, np.int64)
    low_t = np.zeros((N_OBJ, 0))
    if tiled.size:
        used = np.zeros(tiles.lower.shape[1], dtype=bool)
        used[cell] = True
        ub = indices(used)
        first = np.full(tiles.lower.shape[1], -1, np.int64)
        first[cell[::-1]] = tiled[::-1]  # a motion of each used block
        seed(first[ub], tiles.lower[:, ub])
        # a point of every block that may still hold an extreme: tighter best values
        doubt = ub[np.any(tiles.lower[:, ub] < threshold()[:, None], axis=0)]
        if doubt.size:
            got = point_objectives(m, st, motions.start[first[doubt]])
            at = np.argmin(got, axis=1)
            val = got[np.arange(N_OBJ), at]
            better = val < best
            best = np.where(better, val, best)
            best_m = np.where(better, first[doubt][at], best_m)
            best_s = np.where(better, 0.0, best_s)
        maybe = indices(np.any(tiles.lower < threshold()[:, None], axis=0)[cell])
        cand_t = tiled[maybe]
        low_t = _tiled_objectives(m, st, motions, cand_t, cell[maybe], tiles)
        seed(cand_t, low_t)
        # those their block's J⁻¹ leaves in doubt: their own boxes (tighter slopes)
        close = indices(np.any(low_t < threshold()[:, None], axis=0))
        cand_t = cand_t[close]
        _, low_t = _box_pass(m, st, motions, cand_t, lengths, feeds)
    rest_lines = lines[~by_tile]
    ok, low_r = _box_pass(m, st, motions, rest_lines, lengths, feeds)
    accepted[rest_lines[ok]] = True
    cand = np.concatenate([cand_t, rest_lines[ok]])
    lower = np.concatenate([low_t, low_r[:, ok]], axis=1)
    seed(cand, lower)
    keep = indices(np.any(lower < threshold()[:, None], axis=0))
    return FastResult(accepted, cand[keep], lower[:, keep], best, best_m, best_s)


def point_objectives(m: Machine, st: SpatialNumbers, pts: FloatArray) -> FloatArray:
    """The summary's objectives ``(9, n)`` at machine points ``(n, 3)``; ``+∞`` where
    a leg does not reach."""
    mech = cast(SpatialMechanism, m.mechanism)
    p = m.table_origin + m.carrier * pts
    bb = mech.box_bounds(p, p, (SERIAL_THRESHOLD, PARALLEL_THRESHOLD))
    rho, ok = mech.inverse_kinematics(p)
    obj = objectives(st, bb, rho, rho)
    return np.where(ok & np.all(bb.reach_lo >= 0.0, axis=1), obj, np.inf)


#: The reach margin below which :func:`least_point_objectives` reads a point's validity
#: and ``J⁻¹`` of the enclosures (``point_inverse_jacobians`` of
#: :class:`~pkmcheck.mechanisms.orthoglide.OrthoglideMechanism`) rather than of the
#: inverse kinematics: above it ``r_i² ≥ 10⁻⁶ L_i²``, so the two
#: differ by less than 10⁻⁹ of ``J⁻¹``, far inside the brackets' :data:`SV_SLACK`, and
#: the margin's sign is the same in both.
_NEAR_REACH = 1e-6


def least_point_objectives(m: Machine, st: SpatialNumbers, pts: FloatArray) -> FloatArray:
    """The summary's objectives ``(9, n)`` at machine points ``(n, 3)`` as
    :func:`point_objectives` gives them (``+∞`` where a leg does not reach) wherever
    they may be the least of the ``n``; λ's rows elsewhere only bounded below, above
    that least. The least of each row and the first point that attains it are
    :func:`point_objectives`'s, to the bit.

    On an Orthoglide, ``J⁻¹`` is first read of the inverse kinematics
    (:meth:`~pkmcheck.mechanisms.orthoglide.OrthoglideMechanism.solved_points`) and its
    singular values bracketed in closed form
    (:func:`~pkmcheck.mechanisms.orthoglide.singular_value_brackets`); the enclosures'
    own ``J⁻¹`` and LAPACK's singular values are taken only where a point stays in
    contention: ``λ_1 = 1/σ_max``'s lower bound at most the least upper bound, and
    likewise ``−λ_3 = −1/σ_min``, or a reach margin within :data:`_NEAR_REACH` of 0.
    Another mechanism's objectives are :func:`point_objectives`' own."""
    mech = m.mechanism
    if not isinstance(mech, OrthoglideMechanism):
        return point_objectives(m, st, pts)
    p = m.table_origin + m.carrier * pts
    rho, ok, reach, inv = mech.solved_points(p)
    near = indices(ok & (np.any(np.abs(reach) <= _NEAR_REACH, axis=1)
                         | ~np.isfinite(inv).all(axis=(1, 2))))
    exact = np.zeros(p.shape[0], dtype=bool)
    if near.size:  # the enclosures' own, to the bit
        reach[near], inv[near] = mech.point_inverse_jacobians(p[near])
        exact[near] = True
    valid = ok & np.all(reach >= 0.0, axis=1)
    n = pts.shape[0]
    # box_bounds' λ at a point: 1/σ_max and 1/σ_min of J⁻¹; 0 and ∞ where J⁻¹ is not
    # finite (a leg at its reach limit)
    lam1, lam3 = np.zeros(n), np.full(n, np.inf)
    finite = np.isfinite(inv).all(axis=(1, 2))
    fin = indices(valid & finite)
    if fin.size:
        s_lo, s_hi = singular_value_brackets(inv[fin])
        with np.errstate(divide="ignore"):
            # the objectives' brackets: λ_1 in [1/σ_max,hi, 1/σ_max,lo], −λ_3 in
            # [−1/σ_min,lo, −1/σ_min,hi]
            l1_lo, l1_hi = 1.0 / s_hi[:, 0], 1.0 / s_lo[:, 0]
            n3_lo, n3_hi = -1.0 / s_lo[:, 2], -1.0 / s_hi[:, 2]
        # a valid point where J⁻¹ is not finite holds both least values (0 and −∞)
        at_limit = bool(np.any(valid & ~finite))
        cut1 = 0.0 if at_limit else float(l1_hi.min())
        cut3 = -np.inf if at_limit else float(n3_hi.min())
        lam1[fin], lam3[fin] = l1_lo, -n3_lo
        close = fin[(l1_lo <= cut1) | (n3_lo <= cut3)]
        if close.size:
            redo = close[~exact[close]]
            if redo.size:
                _, inv[redo] = mech.point_inverse_jacobians(p[redo])
            sv = singular_values(inv[close])
            with np.errstate(divide="ignore"):
                lam1[close] = 1.0 / sv[:, 0]
                lam3[close] = 1.0 / sv[:, 2]
    obj = np.vstack([rho.T, -rho.T, lam1, -lam3, least_margin(st, rho, rho)])
    out: FloatArray = np.where(valid, obj, np.inf)
    return out


def summary_tol(best: FloatArray) -> FloatArray:
    """How close the summary's extremes ``best`` ``(9, k)`` get: 1e-6 mm for the joints
    and their margin, 1e-6 relative for λ (floored at 1e-9)."""
    out = np.full(best.shape, 1e-6)
    with np.errstate(invalid="ignore"):
        lam = np.abs(best[6:8])
        out[6:8] = np.where(np.isfinite(lam), np.maximum(1e-6 * lam, 1e-9), 1e-6)
    return out


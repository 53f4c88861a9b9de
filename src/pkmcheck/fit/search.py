"""The search of the placement search: the best XY shift of a sampled program.

A program is given as samples ``A_k + w_k Δ`` (machine XY, mm) of its whole path: ``w = 1``
for points that move with the G54 offset, ``0`` for points that do not (the initial
position, G53/G28/G30 moves), in between on lines joining the two. :func:`search` finds

- on a coarse lattice (the whole table), where valid shifts can be: the erosion of a
  *liberal* margin raster (each node the best of its neighbours plus a Lipschitz slack, so
  no valid shift is lost) by the footprint of the moving points, the ray tables of the
  lines hinged on fixed points, and the fixed points' own margin;
- on a fine lattice (spacing ``h`` ≈ 0.5 mm) over the window the coarse pass leaves, the
  same erosion of the exact raster: the region of valid shifts (boundary within the
  footprint's snapping error, ``h/√2``), and its deepest node;
- from there, a pattern search on the exact margin of the samples (inverse kinematics of
  every sample near binding), which is what the returned shift maximizes.

When no shift is valid the same passes run on the joint margin alone (graded also where a
leg cannot reach) and the least bad shift is returned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.fit.grid import (
    BAD,
    Lattice,
    RayTable,
    TableModel,
    boundary_cells,
    erode,
    runs,
    unique_cells,
    valid_margin,
)

__all__ = ["Samples", "SearchResult", "score", "search"]


#: Nodes of the coarse margin raster (its spacing follows from the table's size).
_COARSE_NODES = 120_000
#: Nodes of the raster that ranks rotations (:func:`score`).
_SCORE_NODES = _COARSE_NODES
#: Spacing of the fine lattice, mm: the footprint is snapped to it, so the region's
#: boundary is within h/√2 ≈ 0.35 mm of the sampled one.
_FINE_H = 0.5
#: Work bound of the fine erosion (runs of footprint cells × window nodes); beyond it
#: the fine spacing grows.
_FINE_WORK = 1.0e8
#: Most nodes of the fine window, whatever the work: its arrays (a few float64 planes of
#: this many nodes, 16 MB each) bound the search's memory by the program rather than by
#: the machine's size (a 4-line program on a machine 50 times the isotropic design's
#: size took 2 GB with the work bound alone: one run, a window of 10^8 nodes).
_FINE_NODES = 2_000_000
#: Most tangent planes in one linear program of the refinement.
_LP_ROWS = 40
#: Least position resolution of the ray tables of hinged lines, mm (coarse level).
_RAY_H = 2.0
#: On the fine level: the resolution of a table of its own, if it has at most this many
#: points (else the coarse table serves).
_FINE_RAY_H = 0.5
_FINE_RAY_POINTS = 3_000_000


@dataclass(frozen=True, eq=False)
class Samples:
    """Sampled path: machine XY ``a (K, 2)`` at shift 0, weights ``w (K,)``, the fixed end
    ``f (K, 2)`` of hinged samples (NaN elsewhere)."""

    a: FloatArray
    w: FloatArray
    f: FloatArray


@dataclass(frozen=True, eq=False)
class SearchResult:
    """Outcome of :func:`search`.

    ``fits``: a valid shift was found (by the sampled margin); ``delta (2,)`` the best or
    least bad shift, mm; ``margin`` its exact sampled margin, mm; ``field``, ``x``, ``y``:
    the fine margin field of shifts (rows y) and its node coordinates, for the region.
    """

    fits: bool
    delta: FloatArray
    margin: float
    field: FloatArray | None
    x: FloatArray | None
    y: FloatArray | None


def _sample_margin(model: TableModel, smp: Samples, delta: FloatArray, valid: bool) -> FloatArray:
    m, ok = model.evaluate(smp.a + smp.w[:, None] * delta)
    return valid_margin(m, ok) if valid else m


def _liberal(field: FloatArray, slack: float) -> FloatArray:
    """Each node the best of itself and its 8 neighbours, plus ``slack``."""
    p = np.pad(field, 1, mode="edge")
    out = field.copy()
    ny, nx = field.shape
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            np.maximum(out, p[dy : dy + ny, dx : dx + nx], out=out)
    return np.where(out > BAD / 2, out + slack, out)


def _level(model: TableModel, smp: Samples, lat: Lattice, lo: IntArray, shape: tuple[int, int],
           valid: bool, liberal: bool, tables: dict[int, RayTable | None],
           box: tuple[FloatArray, FloatArray]) -> FloatArray:
    """The margin field of shifts on the block of ``lat`` nodes ``lo``/``shape``.

    ``box``: the table's box (machine XY). ``tables``: the ray tables of the hinged
    lines by fixed point, built on first use at a resolution of at least :data:`_RAY_H`
    (the fine level reuses the coarse level's: interpolated bilinearly, they are off by
    the square of their resolution times the margin's curvature, far below a mm).
    """
    h = lat.h
    moving = smp.w == 1.0
    ny, nx = shape
    out = np.full(shape, np.inf)
    if moving.any():
        cells = boundary_cells(unique_cells(lat.index(smp.a[moving])))
        g_lo = lo + cells.min(axis=0)
        g_shape = (ny + int(np.ptp(cells[:, 1])), nx + int(np.ptp(cells[:, 0])))
        nodes = lat.nodes(g_lo, g_shape).reshape(-1, 2)
        m, ok = model.evaluate(nodes)
        g = (valid_margin(m, ok) if valid else m).reshape(g_shape)
        if liberal:
            g = _liberal(g, model_lipschitz(model) * h)
        out = erode(g, g_lo, cells, lo, shape)
    hinged = (smp.w > 0.0) & ~moving
    if hinged.any():
        deltas = lat.nodes(lo, shape)
        # the moving end y of a hinged sample: a = f + w (y0 − f), so y0 = f + (a − f) / w
        fixed = smp.f[hinged]
        ends = fixed + (smp.a[hinged] - fixed) / smp.w[hinged][:, None]
        keys, inverse = np.unique(np.round(fixed, 6), axis=0, return_inverse=True)
        corners = np.array([deltas[0, 0], deltas[0, -1], deltas[-1, 0], deltas[-1, -1]])
        for k in range(keys.shape[0]):
            mine = inverse.reshape(-1) == k
            y0 = np.unique(np.round(ends[mine], 9), axis=0)
            targets = (y0[:, None, :] + corners[None, :, :]).reshape(-1, 2)
            f = fixed[mine][0]
            rect_lo = y0 + corners.min(axis=0) - 4.0 * h
            rect_hi = y0 + corners.max(axis=0) + 4.0 * h
            around = bool(np.any(np.all((rect_lo <= f) & (f <= rect_hi), axis=1)))
            table = None
            if not liberal:  # a sharper table over this (smaller) block, if affordable
                table = RayTable.build(model, f, targets, max(h, _FINE_RAY_H), valid,
                                       around=around, box=box if valid else None,
                                       max_points=_FINE_RAY_POINTS)
            if table is None:
                if k not in tables:
                    tables[k] = RayTable.build(model, f, targets, max(h, _RAY_H), valid,
                                               around=around, box=box if valid else None)
                table = tables[k]
            assert table is not None
            for end in y0:
                val = table.lookup(deltas + end)
                if liberal:
                    val = np.where(val > BAD / 2, val + model_lipschitz(model) * h, val)
                np.minimum(out, val, out=out)
    fixed_only = smp.w == 0.0
    if fixed_only.any():
        out = np.minimum(out, float(_sample_margin(model, _take(smp, fixed_only), np.zeros(2),
                                                   valid).min()))
    return out


def model_lipschitz(model: TableModel) -> float:
    """A bound of |∇ρ_i| (joint mm per machine mm) where the mechanism is feasible: the
    rows of J⁻¹ have norm at most 1/λ_1 < 1/λ_min (1 for the serial machine)."""
    return model.machine.mechanism.joint_lipschitz(model.lam_bounds)


def _take(smp: Samples, sel: BoolArray | IntArray) -> Samples:
    return Samples(smp.a[sel], smp.w[sel], smp.f[sel])


def _max_min_planes(m: FloatArray, g: FloatArray, radius: float) -> FloatArray:
    """The ``d`` in the box ``|d_i| ≤ radius`` maximizing ``min_k (m_k + g_k·d)``.

    A linear program in ``(d, t)``: its optimum is a vertex where three of the
    constraints (planes or box sides) are active, so every such vertex is formed and the
    best one kept (the planes are few: the lowest :data:`_LP_ROWS`)."""
    k = m.size
    cands = [np.array([[sx, sy] for sx in (-radius, radius) for sy in (-radius, radius)])]
    i, j = np.triu_indices(k, 1)
    dg = g[i] - g[j]
    dm = m[j] - m[i]
    with np.errstate(divide="ignore", invalid="ignore"):
        for side in (-radius, radius):  # two planes and one side of the box
            cands.append(np.stack([np.full(i.size, side), (dm - dg[:, 0] * side) / dg[:, 1]], 1))
            cands.append(np.stack([(dm - dg[:, 1] * side) / dg[:, 0], np.full(i.size, side)], 1))
        if k >= 3:  # three planes
            a, b, c = (x.ravel() for x in np.meshgrid(*(np.arange(k),) * 3, indexing="ij"))
            sel = (a < b) & (b < c)
            a, b, c = a[sel], b[sel], c[sel]
            r1, r2 = g[a] - g[b], g[a] - g[c]
            det = r1[:, 0] * r2[:, 1] - r1[:, 1] * r2[:, 0]
            v1, v2 = m[b] - m[a], m[c] - m[a]
            dx = (v1 * r2[:, 1] - v2 * r1[:, 1]) / det
            dy = (r1[:, 0] * v2 - r2[:, 0] * v1) / det
            cands.append(np.stack([dx, dy], 1))
    d = np.concatenate(cands)
    d = d[np.all(np.isfinite(d), axis=1) & np.all(np.abs(d) <= radius * (1 + 1e-9), axis=1)]
    value = (m[None, :] + d @ g.T).min(axis=1)
    out: FloatArray = d[int(np.argmax(value))]
    return out


def _slp_step(model: TableModel, active: Samples, best: FloatArray, radius: float,
              valid: bool) -> FloatArray | None:
    """The shift within ``radius`` (mm, per axis) that maximizes the least tangent plane
    of the samples nearest to binding; ``None`` if no tangent plane is defined."""
    eps = 1e-4
    m0 = _sample_margin(model, active, best, valid)
    near = np.flatnonzero(m0 <= m0.min() + 2.0 * model_lipschitz(model) * radius + 1e-6)
    if near.size > _LP_ROWS:  # the lowest ones: the LP only proposes, the test decides
        near = near[np.argpartition(m0[near], _LP_ROWS)[:_LP_ROWS]]
    sub = _take(active, near)
    m_near = m0[near]
    mx = _sample_margin(model, sub, best + np.array([eps, 0.0]), valid)
    my = _sample_margin(model, sub, best + np.array([0.0, eps]), valid)
    grad = np.stack([(mx - m_near) / eps, (my - m_near) / eps], axis=1)
    good = np.all(np.isfinite(grad), axis=1) & (m_near > BAD / 2) & (mx > BAD / 2) & (
        my > BAD / 2)
    if not good.any():
        return None
    out: FloatArray = best + _max_min_planes(m_near[good], grad[good], radius)
    return out


def _refine(model: TableModel, smp: Samples, delta: FloatArray, step: float,
            valid: bool) -> tuple[FloatArray, float]:
    """Maximize the exact sampled margin from ``delta`` by sequential linear programming
    in a trust region (initial radius ``step`` mm): the margin is the minimum of smooth
    functions of the shift, its maximum sits where several are equal, which a linear
    program over their tangent planes finds (a pattern search stalls on such ridges).

    The samples that can bind are those within ``2 L T`` of the least margin at a centre
    (``L`` the Lipschitz bound, ``T`` the travel allowed from it); when the search reaches
    the edge of that travel, the centre moves there and the set is taken again.
    """
    best = delta.astype(np.float64)
    travel = 4.0 * step
    radius = step
    for _ in range(12):
        all_m = _sample_margin(model, smp, best, valid)
        best_m = float(all_m.min())
        centre = best.copy()
        band = 2.0 * model_lipschitz(model) * travel + 1e-6
        active = _take(smp, np.flatnonzero(all_m <= best_m + band))
        at_edge = False
        for _ in range(30):
            proposal = _slp_step(model, active, best, radius, valid)
            if proposal is None:
                break
            cand = centre + np.clip(proposal - centre, -travel, travel)
            val = float(_sample_margin(model, active, cand, valid).min())
            if val > best_m + 1e-7:
                best, best_m = cand, val
                radius = min(travel, radius * 1.5)
                at_edge = bool(np.any(np.abs(best - centre) >= 0.999 * travel))
                if at_edge:
                    break
            else:
                radius /= 3.0
                if radius < 1e-3:
                    break
        if not at_edge:
            break
    final = float(_sample_margin(model, smp, best, valid).min())
    return best, final


def _box(dom: tuple[FloatArray, FloatArray], smp: Samples) -> tuple[FloatArray, FloatArray]:
    """Shifts for which the moving points overlap the table's box ``dom`` at all."""
    mv = smp.a[smp.w > 0.0]
    return dom[0] - mv.max(axis=0), dom[1] - mv.min(axis=0)


def _block(lat: Lattice, a: FloatArray, b: FloatArray) -> tuple[IntArray, tuple[int, int]]:
    lo = np.floor(a / lat.h).astype(np.int64)
    hi = np.ceil(b / lat.h).astype(np.int64)
    return lo, (int(hi[1] - lo[1]) + 1, int(hi[0] - lo[0]) + 1)


def search(model: TableModel, smp: Samples) -> SearchResult:
    """The best (largest sampled margin) valid shift, or the least bad one.

    Parameters
    ----------
    model
        The machine's margins.
    smp
        The sampled path (at least one sample with ``w > 0``).
    """
    dom = model.domain()
    a, b = _box(dom, smp)
    area = float(np.prod(b - a + np.ptp(smp.a, axis=0)))
    lat1 = Lattice(max(0.5, math.sqrt(area / _COARSE_NODES)))
    lo1, shape1 = _block(lat1, a, b)
    tables: dict[int, RayTable | None] = {}
    coarse = _level(model, smp, lat1, lo1, shape1, valid=True, liberal=True, tables=tables,
                    box=dom)
    if coarse.max() >= 0.0:
        ok = np.argwhere(coarse >= 0.0)
        r_lo = lo1 + ok.min(axis=0)[::-1] - 2
        r_hi = lo1 + ok.max(axis=0)[::-1] + 2
        n_runs = len(runs(boundary_cells(unique_cells(lat1.index(smp.a[smp.w == 1.0])))))
        span = (r_hi - r_lo + 1) * lat1.h
        h = _FINE_H
        while ((span[0] / h) * (span[1] / h) * max(1, n_runs) * lat1.h / h > _FINE_WORK
               or (span[0] / h + 1) * (span[1] / h + 1) > _FINE_NODES):
            h *= 1.25
        lat2 = Lattice(h)
        lo2, shape2 = _block(lat2, r_lo * lat1.h, r_hi * lat1.h)
        fine = _level(model, smp, lat2, lo2, shape2, valid=True, liberal=False,
                      tables=tables, box=dom)
        if fine.max() >= 0.0:
            iy, ix = np.unravel_index(int(np.argmax(fine)), fine.shape)
            start = (lo2 + np.array([ix, iy])) * h
            delta, margin = _refine(model, smp, start, h, valid=True)
            xs = (lo2[0] + np.arange(shape2[1])) * h
            ys = (lo2[1] + np.arange(shape2[0])) * h
            return SearchResult(margin >= 0.0, delta, margin, fine, xs, ys)
    # nothing fits: the least bad shift by the joint margin alone
    graded = _level(model, smp, lat1, lo1, shape1, valid=False, liberal=False, tables={},
                    box=dom)
    iy, ix = np.unravel_index(int(np.argmax(graded)), graded.shape)
    start = (lo1 + np.array([ix, iy])) * lat1.h
    delta, margin = _refine(model, smp, start, lat1.h, valid=False)
    return SearchResult(False, delta, margin, None, None, None)


def score(model: TableModel, smp: Samples, *, nodes: int = _SCORE_NODES) -> tuple[bool, float]:
    """A quick rank of a sampled placement problem (used to compare rotations): whether
    a coarse pass (about ``nodes`` raster nodes) finds valid shifts, and the coarse field's
    best value (liberal: up to a few mm above the exact margin)."""
    dom = model.domain()
    a, b = _box(dom, smp)
    area = float(np.prod(b - a + np.ptp(smp.a, axis=0)))
    lat1 = Lattice(max(0.5, math.sqrt(area / nodes)))
    lo1, shape1 = _block(lat1, a, b)
    coarse = _level(model, smp, lat1, lo1, shape1, valid=True, liberal=True, tables={},
                    box=dom)
    best = float(coarse.max())
    if best >= 0.0:
        return True, best
    graded = _level(model, smp, lat1, lo1, shape1, valid=False, liberal=False, tables={},
                    box=dom)
    return False, float(graded.max())

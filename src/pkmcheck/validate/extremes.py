"""Extreme values: the worst point of each stretch and the program-wide summary extremes."""

from __future__ import annotations

import math

import numpy as np

from pkmcheck.curves import Curves
from pkmcheck.report import Notice
from pkmcheck.validate.enclose import Problem, enclose, make_problem
from pkmcheck.validate.fastpass import Fast
from pkmcheck.validate.pave import LEGLESS, Records, inside_stretches
from pkmcheck.validate.setup import (
    FLOOR_MM,
    KIND_OF_SUB,
    N_QTY,
    N_SUB,
    BoolArray,
    FloatArray,
    IntArray,
    Setup,
)

# --- worst values -----------------------------------------------------------------------

_SAMPLES = 33
#: Stretches examined together by the worst-value search (memory bound).
_CHUNK = 4096


def worst_points(pb: Problem, st_rec: Records) -> tuple[FloatArray, IntArray, FloatArray]:
    """For every stretch: the margin row with the most negative value, where, and how deep.

    Returns ``(s_worst, sub_index, margin)``. The search samples the stretch at 33 points
    and zooms four times (×16) around the best sample, vectorized over stretches in
    chunks (bounded memory).
    """
    ns = st_rec.kind.size
    best_s = st_rec.s0.copy()
    best_g = np.full(ns, np.inf)
    best_c = np.zeros(ns, dtype=np.int64)
    grid = np.linspace(0.0, 1.0, _SAMPLES)
    for c0 in range(0, ns, _CHUNK):
        sl = slice(c0, min(ns, c0 + _CHUNK))
        kind, s0, s1 = st_rec.kind[sl], st_rec.s0[sl], st_rec.s1[sl]
        k = kind.size
        rows_of_kind = KIND_OF_SUB[:, None] == kind[None, :]  # (SUB, k)
        legless = LEGLESS[kind]
        mm = np.repeat(st_rec.motion[sl], _SAMPLES)
        lo, hi = s0.copy(), s1.copy()
        bs, bg, bc = best_s[sl], best_g[sl], best_c[sl]
        r = np.arange(k)
        for _zoom in range(5):
            s = (lo[:, None] + (hi - lo)[:, None] * grid[None, :]).ravel()
            g = enclose(pb, mm, s, s, points=True)[0].reshape(N_SUB, k, _SAMPLES)
            # a leg-dependent kind is only evaluated where both legs reach (ν unclipped):
            # beyond, its values are those of a clipped, non-existent mechanism
            gone = (g[0] <= 0.0) | (g[1] <= 0.0)
            gone &= ~legless[:, None]
            g = np.where(rows_of_kind[:, :, None] & ~gone[None], g, np.inf)
            col = g.argmin(axis=0)  # (k, SAMPLES)
            gmin = g.min(axis=0)
            j = gmin.argmin(axis=1)
            cand = gmin[r, j]
            better = cand < bg
            bs = np.where(better, s.reshape(k, _SAMPLES)[r, j], bs)
            bc = np.where(better, col[r, j], bc)
            bg = np.where(better, cand, bg)
            step = (hi - lo) / (_SAMPLES - 1)
            lo = np.maximum(s0, bs - step)
            hi = np.minimum(s1, bs + step)
        best_s[sl], best_g[sl], best_c[sl] = bs, bg, bc
    return best_s, best_c, best_g


_SUMMARY_SEARCHES = (
    (0, 1.0),
    (0, -1.0),
    (1, 1.0),
    (1, -1.0),
    (2, 1.0),
    (2, -1.0),
    (3, 1.0),
    (4, -1.0),
)


def _edge_values(st: Setup, curves: Curves, feeds: FloatArray, un: Records) -> FloatArray:
    """ρ_1, ρ_2, ρ_3, λ_1, λ_2 ``(5, K)`` at the reach limits next to the ends of the
    unreachable stretches ``un`` (global motion indices): where ρ_i has an infinite
    slope and λ_1 → 0, so the summary's branch and bound would only creep towards them.

    Each edge is bracketed between the stretch end and a point 1 µm outside it, on the
    reachable side, and bisected (60 halvings); the value is taken at the reachable end of
    the final bracket (both legs reach: a value of the mechanism).
    """
    ends_m = np.concatenate([un.motion[un.s0 > 0.0], un.motion[un.s1 < 1.0]])
    inner = np.concatenate([un.s0[un.s0 > 0.0], un.s1[un.s1 < 1.0]])
    length = curves.length[ends_m]
    step = np.where(length > 0, 1e-3 / np.where(length > 0, length, 1.0), 0.0)
    n0 = int((un.s0 > 0.0).sum())
    outer = np.concatenate([un.s0[un.s0 > 0.0] - step[:n0], un.s1[un.s1 < 1.0] + step[n0:]])
    outer = np.clip(outer, 0.0, 1.0)
    # the reported end may lie up to FLOOR_MM outside the true edge: look 2 FLOOR_MM inside
    into = 2e3 * FLOOR_MM * step  # step is 1e-3 mm of path
    inner = np.concatenate(
        [
            np.minimum(inner[:n0] + into[:n0], un.s1[un.s0 > 0.0]),
            np.maximum(inner[n0:] - into[n0:], un.s0[un.s1 < 1.0]),
        ]
    )
    if ends_m.size == 0:
        return np.zeros((N_QTY, 0))
    motions_u, mi = np.unique(ends_m, return_inverse=True)
    pb = make_problem(st, curves.subset(motions_u), feeds[motions_u])
    m = mi.astype(np.int64)

    def reach(s: FloatArray) -> BoolArray:
        g = enclose(pb, m, s, s, points=True)[0]
        out: BoolArray = (g[0] > 0.0) & (g[1] > 0.0)
        return out

    good = reach(outer) & ~reach(inner)
    r, u = outer.copy(), inner.copy()  # reachable, unreachable ends of the bracket
    for _ in range(60):
        mid = 0.5 * (r + u)
        ok = reach(mid)
        r = np.where(ok, mid, r)
        u = np.where(ok, u, mid)
    q = enclose(pb, m, r, r, points=True)[2]
    keep: FloatArray = q[:, good & reach(r)]
    return keep


def global_extremes(
    st: Setup,
    curves: Curves,
    feeds: FloatArray,
    fast: Fast,
    rest: IntArray,
    rest_bounds: tuple[FloatArray, FloatArray],
    tol: float = 1e-6,
    unreachable: Records | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Program-wide min and max of ρ_1, ρ_2, ρ_3, min λ_1, max λ_2 by branch and bound.

    The motions the fast pass accepted contribute their exact ρ and z ranges (in
    ``fast.seen_*``) and per-block λ bounds; the others (``rest``) their first-round
    enclosures ``rest_bounds`` ``(5, len(rest))`` lo/hi. The best value attained bounds
    an extreme from inside, the enclosures from outside; only motions whose bound can beat
    the best by more than ``tol`` are refined (the most promising 4096 are kept each
    round), so a program whose extremes sit at vertices needs little refinement.
    Returns ``(5,)`` lows and highs (``lows[4]``, ``highs[3]`` are not searched: NaN).

    With ``unreachable`` (the reported unreachable stretches, global motion indices,
    sorted as :func:`unreachable_of`), the extremes are those of the reachable parts:
    pieces wholly inside a stretch are dropped and only points where both legs reach
    (ν unclipped) count as attained values.
    """
    lows = np.full(N_QTY, np.nan)
    highs = np.full(N_QTY, np.nan)
    q_lo, q_hi = rest_bounds
    edge_q = _edge_values(st, curves, feeds, unreachable) if unreachable is not None else None
    for col, sense in _SUMMARY_SEARCHES:
        rest_bound = q_lo[col] if sense > 0 else -q_hi[col]
        best = float(fast.seen_lo[col]) if sense > 0 else -float(fast.seen_hi[col])
        if edge_q is not None and edge_q.shape[1]:
            best = min(best, float((sense * edge_q[col]).min()))
        with np.errstate(invalid="ignore"):
            pick = np.flatnonzero(~(rest_bound >= best - tol))  # NaN bounds are refined too
        cand, all_bound = rest[pick], rest_bound[pick]
        if col >= 3 and fast.lam1_lo.size:
            block = fast.lam1_lo if sense > 0 else -fast.lam2_hi
            mark = np.zeros(block.size + 1, dtype=bool)  # last entry: cell −1
            mark[:-1] = block < best - tol
            if mark.any():
                extra = np.flatnonzero(mark[fast.cell])
                cand = np.concatenate([cand, extra])
                all_bound = np.concatenate([all_bound, block[fast.cell[extra]]])
        all_bound = np.nan_to_num(all_bound, nan=-np.inf)
        if cand.size > 4096:
            top = np.argpartition(all_bound, 4095)[:4096]
            cand, all_bound = cand[top], all_bound[top]
        if cand.size:
            pb = make_problem(st, curves.subset(cand), feeds[cand])
            bound = all_bound
            m = np.arange(cand.size, dtype=np.int64)
            s0, s1 = np.zeros(cand.size), np.ones(cand.size)
            for rnd in range(40):
                if rnd > 2 and not math.isfinite(best):
                    break  # unbounded (e.g. λ at a serial singularity): reported as such
                top = np.argpartition(bound, 63)[:64] if bound.size > 64 else np.arange(bound.size)
                pm = np.concatenate([m[top]] * 3)
                ps = np.concatenate([s0[top], s1[top], 0.5 * (s0[top] + s1[top])])
                g_pt, _, q_pt, _ = enclose(pb, pm, ps, ps, points=True)
                vals = sense * q_pt[col]
                ok = np.isfinite(vals)
                if unreachable is not None:
                    ok &= (g_pt[0] > 0.0) & (g_pt[1] > 0.0)
                vals = vals[ok]
                if vals.size:
                    best = min(best, float(vals.min()))
                keep = np.flatnonzero(bound < best - tol)
                if keep.size == 0:
                    break
                if keep.size > 4096:
                    keep = keep[np.argpartition(bound[keep], 4095)[:4096]]
                m, s0, s1 = m[keep], s0[keep], s1[keep]
                mid = 0.5 * (s0 + s1)
                m = np.concatenate([m, m])
                s0, s1 = np.concatenate([s0, mid]), np.concatenate([mid, s1])
                if unreachable is not None:
                    out = inside_stretches(unreachable, cand[m], s0, s1)
                    if out.any():
                        m, s0, s1 = m[~out], s0[~out], s1[~out]
                        if m.size == 0:
                            break
                _, _, lo, hi = enclose(pb, m, s0, s1)
                bound = lo[col] if sense > 0 else -hi[col]
        if sense > 0:
            lows[col] = best
        else:
            highs[col] = -best
    return lows, highs


def summary_extremes(
    st: Setup,
    curves: Curves,
    feeds: FloatArray,
    fast: Fast,
    rest: IntArray,
    rest_bounds: tuple[FloatArray, FloatArray],
    un: Records,
) -> tuple[
    dict[str, tuple[float, float]] | None, float | None, tuple[float, float] | None, list[Notice]
]:
    """The summary's joint ranges, margin to the joint limits (mm) and λ range, with the
    notice to add when no point of the program is reachable.

    ``un`` are the certified unreachable stretches (global motion indices, sorted as
    :func:`~pkmcheck.validate.pave.unreachable_of`): the extremes are those of the
    reachable part. Returns ``None`` values for an empty program.
    """
    notices: list[Notice] = []
    n = len(curves)
    if n == 0:
        return None, None, None, notices
    everywhere = np.zeros(n, dtype=bool)  # motions wholly unreachable
    everywhere[un.motion[(un.s0 <= 0.0) & (un.s1 >= 1.0)]] = True
    if everywhere.all():
        # no point of the program is reachable: the extremes are those of the legs
        # clipped to their reach (as ever), and the report says so
        lows, highs = global_extremes(st, curves, feeds, fast, rest, rest_bounds)
        if lows[3] < 1e-40:  # the clip of q at a serial singularity, not a value
            lows[3] = 0.0
        notices.append(
            Notice(
                line=0,
                message=(
                    "no point of the program is within the reach of both legs: the "
                    "summary's lambda and joint ranges are those of legs clipped to "
                    "their reach (lambda1 = 0 at the reach limit), not of the mechanism"
                ),
            )
        )
    else:
        lows, highs = global_extremes(
            st, curves, feeds, fast, rest, rest_bounds, unreachable=un if un.kind.size else None
        )
    joints = {f"rho{i + 1}": (float(lows[i]), float(highs[i])) for i in range(3)}
    lim = st.limits
    margin = float(np.min(np.concatenate([lows[:3] - lim[:, 0], lim[:, 1] - highs[:3]])))
    return joints, margin, (float(lows[3]), float(highs[4])), notices

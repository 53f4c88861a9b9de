"""The worst point of each stretch: where its check is worst, to a stated tolerance.

What a check's search minimizes and how close it gets are declared with the check
(:attr:`pkmcheck.checks.Check.objective`, :attr:`~pkmcheck.checks.Check.tolerance`).
"""

from __future__ import annotations

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray, indices
from pkmcheck.checks import SERIAL_THRESHOLD
from pkmcheck.validate.enclose import enclose
from pkmcheck.validate.layout import REACH, Layout, layout
from pkmcheck.validate.pave import Records
from pkmcheck.validate.problem import Problem

#: Stretches examined together by the worst-value search (memory bound).
_CHUNK = 4096
#: Rounds of the worst-value branch and bound, and pieces kept per stretch each round.
#: Where the extreme is unbounded (a joint speed or λ_1 = 0 at the reach limit, λ_2 at
#: a parallel singularity) the search stops after these rounds at the most extreme point
#: found, within 2^-48 of the stretch's length of the point where it blows up.
_WORST_ROUNDS = 48
_WORST_KEEP = 64


def _objective(
    lay: Layout, kind: IntArray, g: FloatArray, lam1: FloatArray, lam2: FloatArray
) -> tuple[FloatArray, IntArray]:
    """The value each stretch's worst point minimizes, and its margin row.

    For a λ kind the quantity itself (``λ_1``, or ``−λ_2``: their margins flatten as λ
    grows, so their precision would not carry to λ); otherwise the smallest margin of
    the kind's rows (``g (SUB, n)``), which is affine in the reported quantity or a
    monotone function of it with a known slope.
    """
    rows = lay.kind_of_sub[:, None] == kind[None, :]
    gk = np.where(rows, g, np.inf)
    row = gk.argmin(axis=0)
    f = gk.min(axis=0)
    f = np.where(lay.objective_is["lam1"][kind], lam1, f)
    f = np.where(lay.objective_is["-lam2"][kind], -lam2, f)
    return f, row.astype(np.int64)


def _tolerance(lay: Layout, kind: IntArray, best: FloatArray) -> FloatArray:
    """How close to the true minimum ``best`` of :func:`_objective` must be, so that the
    reported value is within 1e-6 relative (λ, speeds, distances to a rail) or 1e-6
    absolute (mm for joints and Z, dimensionless for ``δ`` and ``β``) of the extreme.

    ``unreachable``: ``f = 1 − ν²``, ``n = L|ν|``, so ``dn/n = df / (2(1 − f))``;
    ``serial_singularity``: ``f = β² − β_min²``, so ``β − √(β² − 1e-6 β) < 1e-6``;
    ``joint_speed``:
    ``f = 1 − v/v_max``, ``dv/v = df/(1 − f)``; λ: relative.
    """
    tol_is = {name: mask[kind] for name, mask in lay.tolerance_is.items()}
    b = np.where(np.isfinite(best), best, 0.0)
    beta2 = np.maximum(b + SERIAL_THRESHOLD**2, 0.0)
    tol = np.full(kind.shape, 1e-6)
    tol = np.where(tol_is["reach"], 2e-6 * np.abs(1.0 - b), tol)
    # β = √(f + β_min²): a gap of 1e-6·β in f moves β by < 1e-6 at any β ≥ 0
    tol = np.where(tol_is["serial"], 1e-6 * np.sqrt(beta2), tol)
    # speeds tighter (1e-8): max_feed = F / (1 − f) must not promise a feed the joints
    # cannot hold by more than a hair
    tol = np.where(tol_is["speed"], 1e-8 * np.abs(1.0 - b), tol)
    tol = np.where(tol_is["relative"], 1e-6 * np.abs(b), tol)
    out: FloatArray = tol
    return out


def _attained(
    lay: Layout, pb: Problem, kind: IntArray, mo: IntArray, s: FloatArray
) -> tuple[FloatArray, IntArray, FloatArray, FloatArray]:
    """:func:`_objective` at points ``(mo, s)``, ``+inf`` where a kind that needs the
    mechanism is evaluated out of a leg's reach (or on its limit, where ν is clipped),
    its margin row, the margin of that row, and the smaller reach margin
    ``min(1 − ν_1², 1 − ν_2²)`` there."""
    g, _, q, _ = enclose(pb, mo, s, s, points=True)
    f, row = _objective(lay, kind, g, q[3], q[4])
    reach1, reach2 = g[REACH[0]], g[REACH[1]]
    ok = np.isfinite(f) & (lay.legless[kind] | ((reach1 > 0.0) & (reach2 > 0.0)))
    return np.where(ok, f, np.inf), row, g[row, np.arange(row.size)], np.minimum(reach1, reach2)


def _best_per_owner(
    owner: IntArray, f: FloatArray, s: FloatArray, row: IntArray, gr: FloatArray, k: int
) -> tuple[FloatArray, FloatArray, IntArray, FloatArray]:
    """Per owner in ``range(k)``: the smallest ``f``, and its ``s``, ``row`` and margin
    ``gr`` (``inf`` where an owner has no finite value)."""
    order = np.lexsort((f, owner))
    first = indices(np.r_[True, owner[order][1:] != owner[order][:-1]])
    pick = order[first]
    bf = np.full(k, np.inf)
    bs = np.zeros(k)
    br = np.zeros(k, dtype=np.int64)
    bg = np.full(k, np.inf)
    bf[owner[pick]], bs[owner[pick]], br[owner[pick]] = f[pick], s[pick], row[pick]
    bg[owner[pick]] = gr[pick]
    return bf, bs, br, bg


def _edge_ends(
    lay: Layout,
    kind: IntArray,
    a: FloatArray,
    b: FloatArray,
    f: FloatArray,
    row: IntArray,
    gr: FloatArray,
    reach: FloatArray,
) -> tuple[FloatArray, FloatArray, IntArray, FloatArray]:
    """Per stretch, the objective at whichever of its ends lies on a leg's reach limit
    (``1 − ν_i² < 1e-9``; ``f``, ``row``, ``gr``, ``reach`` are the values of
    :func:`_attained` at ``a`` then ``b``), ``inf`` where neither does; its ``s``, row
    and margin."""
    k = kind.size
    edge = (reach < 1e-9) & ~lay.legless[np.concatenate([kind, kind])]
    fe = np.where(edge, f, np.inf)
    pick_b = fe[k:] < fe[:k]
    return (
        np.where(pick_b, fe[k:], fe[:k]),
        np.where(pick_b, b, a),
        np.where(pick_b, row[k:], row[:k]),
        np.where(pick_b, gr[k:], gr[:k]),
    )


def worst_points(pb: Problem, st_rec: Records) -> tuple[FloatArray, IntArray, FloatArray]:
    """For every stretch: where its kind is worst, the margin row there, and the margin.

    A branch and bound on the enclosures of :func:`~pkmcheck.validate.enclose.enclose`:
    the values attained at the ends, midpoints and interior critical points of ρ of the
    pieces bound the extreme from inside, the pieces' enclosures from outside; a piece
    that cannot beat the best value by more than the tolerance of :func:`_tolerance` is
    dropped, the others are halved (the :data:`_WORST_KEEP` most promising per stretch).
    The reported value is within that tolerance of the true extreme over the stretch —
    over its reachable points for a kind that needs the mechanism — wherever that extreme
    is finite. Vectorized over stretches in chunks (bounded memory).

    Returns ``(s_worst, sub_index, margin)``.
    """
    ns = st_rec.kind.size
    lay = layout()
    legless = lay.legless
    best_s = st_rec.s0.copy()
    best_c = np.zeros(ns, dtype=np.int64)
    best_g = np.full(ns, np.inf)
    for c0 in range(0, ns, _CHUNK):
        sl = slice(c0, min(ns, c0 + _CHUNK))
        kind, mo, a, b = st_rec.kind[sl], st_rec.motion[sl], st_rec.s0[sl], st_rec.s1[sl]
        k = kind.size
        own = np.arange(k, dtype=np.int64)
        crit = pb.crit[:, mo]
        # first candidates: the ends, the middle and the critical points of ρ_1, ρ_2
        cs = [a, b, 0.5 * (a + b)] + [
            np.clip(np.nan_to_num(crit[i], nan=0.0), a, b) for i in (0, 1)
        ]
        co = np.concatenate([own] * len(cs))
        sv = np.concatenate(cs)
        f, row, gr, reach = _attained(lay, pb, kind[co], mo[co], sv)
        bf, bs, br, bg = _best_per_owner(co, f, sv, row, gr, k)
        ends = _edge_ends(lay, kind, a, b, f[: 2 * k], row[: 2 * k], gr[: 2 * k], reach[: 2 * k])
        p_own, p0, p1 = own, a.copy(), b.copy()
        converged = np.zeros(k, dtype=bool)
        for rnd in range(_WORST_ROUNDS):
            g_lo, g_hi, q_lo, q_hi = enclose(pb, mo[p_own], p0, p1)
            kp = kind[p_own]
            lb, _ = _objective(lay, kp, g_lo, q_lo[3], q_hi[4])  # −λ_2 ≥ −(its upper bound)
            live = lb < bf[p_own] - _tolerance(lay, kp, bf[p_own])
            # no point of the mechanism on a piece out of a leg's reach
            live &= legless[kp] | (np.minimum(g_hi[REACH[0]], g_hi[REACH[1]]) >= 0.0)
            live &= p1 > p0
            idx = indices(live)
            converged = ~np.isin(own, p_own[idx])
            if idx.size == 0 or rnd == _WORST_ROUNDS - 1:
                break
            order = idx[np.lexsort((lb[idx], p_own[idx]))]
            grp = p_own[order]
            start = indices(np.r_[True, grp[1:] != grp[:-1]])
            rank = np.arange(order.size) - np.repeat(start, np.diff(np.r_[start, order.size]))
            keep = order[rank < _WORST_KEEP]
            mid = 0.5 * (p0[keep] + p1[keep])
            p_own = np.concatenate([p_own[keep], p_own[keep]])
            p0, p1 = np.concatenate([p0[keep], mid]), np.concatenate([mid, p1[keep]])
            # attained values at the new midpoints (the ends were seen already)
            sv = 0.5 * (p0 + p1)
            f, row, gr, _ = _attained(lay, pb, kind[p_own], mo[p_own], sv)
            nf, ns_, nr, ng = _best_per_owner(p_own, f, sv, row, gr, k)
            better = nf < bf
            bf = np.where(better, nf, bf)
            bs = np.where(better, ns_, bs)
            br = np.where(better, nr, br)
            bg = np.where(better, ng, bg)
        # unbounded at a reach limit (λ_1 → 0, speeds → ∞ there): the value at the stretch's
        # end on the limit, the last point of the mechanism (deeper points found by the
        # halvings differ from it only by the rounding of 1 − ν² there), unless the
        # halvings found worse inside: a stretch may also cross a parallel singularity,
        # where λ_2 is unbounded away from its ends
        use = ~converged & np.isfinite(ends[0]) & (ends[0] <= bf)
        bf, bs, br, bg = (np.where(use, e, x) for e, x in zip(ends, (bf, bs, br, bg), strict=True))
        found = np.isfinite(bf)
        best_s[sl] = np.where(found, bs, a)
        best_c[sl] = br
        # the margin at the worst point (λ kinds: their margin row, not the quantity),
        # as evaluated there by _attained
        best_g[sl] = np.where(found, bg, np.inf)
    return best_s, best_c, best_g

"""The certified paving: pieces of every motion refined until each check is decided.

Also the stretches (maximal unions of violating pieces) and their trimming to the
reachable part of each motion. The soundness argument is in :mod:`pkmcheck.validate`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.checks import kinds
from pkmcheck.validate.enclose import enclose
from pkmcheck.validate.layout import N_QTY, REACH, Layout, layout
from pkmcheck.validate.machine_numbers import DECISION_EPS, FLOOR_MM
from pkmcheck.validate.problem import Problem

#: Pieces longer than this (mm of path) are split in eight, shorter ones in two.
_LONG_PIECE_MM = 16.0
#: Safety cap on the number of pieces examined in one round; beyond it the undecided
#: pieces are reported as violating (conservative) and a notice says so.
_MAX_PIECES = 4_000_000
_MAX_ROUNDS = 64

def _by_kind(lay: Layout, sub: BoolArray, out: BoolArray) -> None:
    """Any-of over the margin rows of each kind: ``(SUB, n)`` → ``out (KINDS, n)`` (the
    rows of a kind are consecutive, :mod:`pkmcheck.checks`)."""
    ends = [*lay.group_starts[1:].tolist(), lay.n_sub]
    for g, (a, b) in enumerate(zip(lay.group_starts.tolist(), ends, strict=True)):
        row = out[int(lay.group_kind[g])]
        np.copyto(row, sub[a])
        for r in range(a + 1, b):
            np.logical_or(row, sub[r], out=row)


@dataclass(frozen=True, eq=False)
class Records:
    """Violating pieces: kind index, motion, parameter interval."""

    kind: IntArray
    motion: IntArray
    s0: FloatArray
    s1: FloatArray


#: Pieces evaluated together: large enough to amortize numpy's per-call cost, small
#: enough that temporaries stay in cache and are recycled (whole-array temporaries of
#: millions of elements cost more in page faults than in arithmetic).
_BLOCK = 32768


UNREACHABLE = kinds().index("unreachable")
#: Both legs within this of their reach limits (``1 − ν_i²``, i.e. within ~2e-4 mm of
#: ``|n_i| = L_i``): where β_1², β_2² and δ² are all this small together their box
#: enclosures cannot decide λ_2 (see the package docstring).
_TOUCH = 1e-6


def _classify(
    pb: Problem,
    m: IntArray | None,
    s0: FloatArray,
    s1: FloatArray,
    reach_open: BoolArray | None,
) -> tuple[BoolArray, BoolArray, BoolArray, FloatArray, FloatArray]:
    """Per kind: not proven valid, proven violating; pieces touching the reach limit; and
    the quantity enclosures.

    A kind that needs the mechanism is decided only on pieces where it exists: where some
    leg is proven out of reach on the whole piece there is nothing to report (neither
    flag); where the reach is not decided (``reach_open``: no ancestor proved it, and
    this piece's enclosure does not either) the kind is left undecided whatever its
    enclosure says, since values past the reach are those of legs clipped to it (not
    valid, not violating: the piece is split). A piece *touches* both reach limits where
    ``1 − ν_i² ≤`` :data:`_TOUCH` is not excluded for either leg. Evaluated in blocks of
    :data:`_BLOCK` pieces. Returns ``(KINDS, n)``, ``(n,)`` booleans and ``(5, n)`` quantity bounds.
    """
    n = s0.size
    lay = layout()
    touch = np.empty(n, dtype=bool)
    not_valid = np.empty((lay.n_kinds, n), dtype=bool)
    invalid = np.empty((lay.n_kinds, n), dtype=bool)
    q_lo = np.empty((N_QTY, n))
    q_hi = np.empty((N_QTY, n))
    for a in range(0, n, _BLOCK):
        b = min(n, a + _BLOCK)
        mb = np.arange(a, b, dtype=np.int64) if m is None else m[a:b]
        g_lo, g_hi, ql, qh = enclose(pb, mb, s0[a:b], s1[a:b], first=m is None)
        # a kind is valid iff all its margins are; violating as soon as one margin is
        nv, inv = not_valid[:, a:b], invalid[:, a:b]
        _by_kind(lay, g_lo < -DECISION_EPS, nv)
        _by_kind(lay, g_hi < -DECISION_EPS, inv)
        r1, r2 = REACH
        gone = np.minimum(g_hi[r1], g_hi[r2]) < -DECISION_EPS
        open_ = (np.minimum(g_lo[r1], g_lo[r2]) < -DECISION_EPS) & ~gone
        touch[a:b] = np.maximum(g_lo[r1], g_lo[r2]) <= _TOUCH
        if reach_open is not None:
            open_ &= reach_open[a:b]
        if gone.any() or open_.any():
            for k in lay.leg_kinds.tolist():
                nv[k] = (nv[k] | open_) & ~gone
                inv[k] &= ~(gone | open_)
        q_lo[:, a:b], q_hi[:, a:b] = ql, qh
    return not_valid, invalid, touch, q_lo, q_hi


def _cuts(
    pb: Problem,
    mm: IntArray,
    idx: IntArray,
    s0: FloatArray,
    s1: FloatArray,
    parts: IntArray,
    at_reach: BoolArray,
) -> tuple[IntArray, FloatArray, FloatArray]:
    """Children of the pieces ``idx``: ``parts`` equal parts each, except straight pieces
    whose reach is undecided (``at_reach``), cut at the roots of ``ν_i(s) = ±1`` inside
    them (``ν_i`` is affine along a line: the children lie each on one side of the reach
    limit, up to the rounding of the root). Returns the parent row of each child and the
    children's intervals; children share their boundary values exactly (needed to merge
    stretches)."""
    a, b = s0[idx], s1[idx]
    k = parts[idx].astype(np.float64)
    cols = np.arange(7, dtype=np.float64)[None, :] + 1.0
    cut = np.where(cols < k[:, None], a[:, None] + (b - a)[:, None] * (cols / k[:, None]), np.nan)
    line = at_reach[idx] & ~pb.curves.is_arc[mm[idx]]
    if line.any():
        li = indices(line)
        mo = mm[idx[li]]
        roots = []
        for i in range(2):
            nu0, nup = pb.fam.a[i, mo], pb.fam.b[i, mo]
            for side in (-1.0, 1.0):
                with np.errstate(divide="ignore", invalid="ignore"):
                    r = (side - nu0) / nup
                roots.append(np.where((r > a[li]) & (r < b[li]), r, np.nan))
        rts = np.stack(roots, axis=1)  # (len(li), 4)
        has = np.isfinite(rts).any(axis=1)
        rows = li[has]
        cut[rows] = np.nan
        cut[rows, :4] = rts[has]
    cut.sort(axis=1)  # NaN last
    count = np.isfinite(cut).sum(axis=1) + 1
    rep = np.repeat(np.arange(idx.size), count)
    starts = np.cumsum(count) - count
    j = np.arange(rep.size) - np.repeat(starts, count)
    bounds = np.concatenate([a[:, None], cut, np.full((idx.size, 1), np.nan)], axis=1)
    # the last child ends at the parent's end: put b after the last finite cut
    bounds[np.arange(idx.size), count] = b
    new_s0 = bounds[rep, j]
    new_s1 = bounds[rep, j + 1]
    return idx[rep], new_s0, new_s1


def pave(pb: Problem) -> tuple[Records, tuple[FloatArray, FloatArray], bool]:
    """Run the certified refinement on every motion.

    Returns the violating pieces, the first-round quantity enclosures per motion
    ``(5, N)`` lo/hi, and whether the safety cap was hit.
    """
    n = len(pb.curves)
    # path mm per unit of s, at most (the length but on splines, whose speed varies)
    length = pb.curves.speed_bound
    m: IntArray | None = None  # first round: every motion as one piece, no gathering
    s0 = np.zeros(n)
    s1 = np.ones(n)
    legless = layout().legless
    pending = np.ones((legless.size, n), dtype=bool)
    out: list[tuple[IntArray, IntArray, FloatArray, FloatArray]] = []
    first_q: tuple[FloatArray, FloatArray] = (np.zeros((N_QTY, 0)), np.zeros((N_QTY, 0)))
    capped = False
    for rnd in range(_MAX_ROUNDS):
        if s0.size == 0:
            break
        reach_open = None if m is None else pending[UNREACHABLE]
        kind_notvalid, kind_invalid, touch, q_lo, q_hi = _classify(pb, m, s0, s1, reach_open)
        if rnd == 0:
            first_q = (q_lo, q_hi)
        mixed = pending & kind_notvalid & ~kind_invalid
        invalid = pending & kind_invalid
        mm = np.arange(n, dtype=np.int64) if m is None else m
        width = (s1 - s0) * length[mm]
        at_floor = width <= FLOOR_MM
        split = mixed.any(axis=0) & ~at_floor
        parts = np.where(width > _LONG_PIECE_MM, 8, 2)
        if rnd == _MAX_ROUNDS - 1 or int(parts[split].sum()) > _MAX_PIECES:
            capped = capped or bool(split.any())
            at_floor[:] = True
            split[:] = False
        # An undecided boundary piece is a violation, except for a kind that needs the
        # mechanism on a piece touching both legs' reach limits: there λ_2 and δ may be
        # undecidable at any width (β_1², β_2² and δ² vanish together), and such a piece
        # lies within FLOOR_MM of the limit (see the package docstring).
        keep = at_floor[None, :] & ~(touch[None, :] & ~legless[:, None])
        record = invalid | (mixed & keep)
        kinds, rows = np.nonzero(record)
        if rows.size:
            out.append((kinds.astype(np.int64), mm[rows], s0[rows], s1[rows]))
        if not split.any():
            break
        at_reach = mixed[UNREACHABLE]
        rep, s0, s1 = _cuts(pb, mm, indices(split), s0, s1, parts, at_reach)
        pending = mixed[:, rep]
        m = mm[rep]
    if not out:
        empty = Records(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros(0))
        return empty, first_q, capped
    ks, ms, a0, a1 = (np.concatenate(x) for x in zip(*out, strict=True))
    return Records(ks, ms, a0, a1), first_q, capped


def merge_stretches(rec: Records) -> Records:
    """Merge adjacent violating pieces into maximal stretches, per motion and kind."""
    if rec.kind.size == 0:
        return rec
    order = np.lexsort((rec.s0, rec.kind, rec.motion))
    k, mo, a, b = rec.kind[order], rec.motion[order], rec.s0[order], rec.s1[order]
    new = np.ones(k.size, dtype=bool)
    new[1:] = (k[1:] != k[:-1]) | (mo[1:] != mo[:-1]) | (a[1:] > b[:-1])
    first = indices(new)
    ends = np.maximum.reduceat(b, first)
    return Records(k[first], mo[first], a[first], ends)


def unreachable_of(rec: Records) -> Records:
    """The unreachable stretches of ``rec`` (merged stretches), sorted by motion and s."""
    sel = indices(rec.kind == UNREACHABLE)
    order = sel[np.lexsort((rec.s0[sel], rec.motion[sel]))]
    return Records(rec.kind[order], rec.motion[order], rec.s0[order], rec.s1[order])


def inside_stretches(un: Records, m: IntArray, a: FloatArray, b: FloatArray) -> BoolArray:
    """Pieces ``[a, b]`` of motions ``m`` lying wholly inside an unreachable stretch
    ``un`` (sorted by motion and s, as :func:`unreachable_of`) of the same motion."""
    n, k = m.size, un.motion.size
    if n == 0 or k == 0:
        return np.zeros(n, dtype=bool)
    mo = np.concatenate([un.motion, m])
    s = np.concatenate([un.s0, a])
    tag = np.r_[np.zeros(k, np.int8), np.ones(n, np.int8)]  # a stretch first at ties
    order = np.lexsort((tag, s, mo))
    last = np.maximum.accumulate(np.where(order < k, order, -1))
    j = np.empty(n, dtype=np.int64)
    is_piece = order >= k
    j[order[is_piece] - k] = last[is_piece]
    ok = j >= 0
    jj = np.where(ok, j, 0)
    inside: BoolArray = ok & (un.motion[jj] == m) & (un.s1[jj] >= b)
    return inside


def trim_to_reach(rec: Records) -> Records:
    """Cut every stretch of a leg-dependent kind down to the reachable part of its motion.

    Inside an unreachable stretch the mechanism does not exist (ν is clipped to the
    reach), so only ``unreachable`` and ``z_limit`` are reported there. The parts removed
    are exactly the parts lying in a *reported* unreachable stretch of the same motion:
    a stretch split by one becomes two, one wholly inside is dropped. Nothing outside the
    reported unreachable stretches is removed, so the no-miss argument is unchanged.
    """
    legless = layout().legless
    un = unreachable_of(rec)
    if un.motion.size == 0:
        return rec
    by_motion: dict[int, list[tuple[float, float]]] = {}
    for mo, u0, u1 in zip(un.motion.tolist(), un.s0.tolist(), un.s1.tolist(), strict=True):
        by_motion.setdefault(mo, []).append((u0, u1))
    kinds: list[int] = []
    motions: list[int] = []
    s0s: list[float] = []
    s1s: list[float] = []
    for kd, mo, a, b in zip(
        rec.kind.tolist(), rec.motion.tolist(), rec.s0.tolist(), rec.s1.tolist(), strict=True
    ):
        cuts = by_motion.get(mo) if not legless[kd] else None
        parts = [(a, b)]
        if cuts:
            parts = []
            lo = a
            for u0, u1 in cuts:  # sorted, disjoint
                if u1 <= lo or u0 >= b:
                    continue
                if u0 > lo:
                    parts.append((lo, u0))
                lo = max(lo, u1)
                if lo >= b:
                    break
            if lo < b:
                parts.append((lo, b))
        for p0, p1 in parts:
            kinds.append(kd)
            motions.append(mo)
            s0s.append(p0)
            s1s.append(p1)
    out = Records(
        np.array(kinds, dtype=np.int64),
        np.array(motions, dtype=np.int64),
        np.array(s0s, dtype=np.float64),
        np.array(s1s, dtype=np.float64),
    )
    order = np.lexsort((out.s0, out.kind, out.motion))
    return Records(out.kind[order], out.motion[order], out.s0[order], out.s1[order])

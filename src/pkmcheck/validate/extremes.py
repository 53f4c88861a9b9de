"""The program-wide summary extremes: joint ranges, the margin to the joint limits, and
the λ range, by branch and bound on the enclosures (the worst point of each stretch is
:mod:`pkmcheck.validate.worst`)."""

from __future__ import annotations

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, clipped, indices
from pkmcheck.curves import Paths
from pkmcheck.gcode.motions import Motions
from pkmcheck.report import Notice
from pkmcheck.validate.enclose import enclose
from pkmcheck.validate.fastpass import Fast
from pkmcheck.validate.layout import N_QTY, REACH
from pkmcheck.validate.machine_numbers import FLOOR_MM, Setup
from pkmcheck.validate.pave import Records, inside_stretches
from pkmcheck.validate.points import point_values
from pkmcheck.validate.problem import Problem, make_problem

_BIGGEST = float(np.finfo(np.float64).max)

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


def _edge_values(st: Setup, paths: Paths, feeds: FloatArray, un: Records) -> FloatArray:
    """ρ_1, ρ_2, ρ_3, λ_1, λ_2 ``(5, K)`` at the reach limits next to the ends of the
    unreachable stretches ``un`` (global motion indices): where ρ_i has an infinite
    slope and λ_1 → 0, so the summary's branch and bound would only creep towards them.

    Each edge is bracketed between the stretch end and a point 1 µm outside it, on the
    reachable side, and bisected (60 halvings); the value is taken at the reachable end of
    the final bracket (both legs reach: a value of the mechanism).
    """
    ends_m = np.concatenate([un.motion[un.s0 > 0.0], un.motion[un.s1 < 1.0]])
    inner = np.concatenate([un.s0[un.s0 > 0.0], un.s1[un.s1 < 1.0]])
    length = paths.length[ends_m]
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
    pb = make_problem(st, paths.curves(motions_u), feeds[motions_u])
    m = mi.astype(np.int64)

    def reach(s: FloatArray) -> BoolArray:
        margin = point_values(pb, m, s)[1]  # 1 − ν_i², as enclose's rows 0 and 1
        out: BoolArray = (margin[0] > 0.0) & (margin[1] > 0.0)
        return out

    good = reach(outer) & ~reach(inner)
    r, u = outer.copy(), inner.copy()  # reachable, unreachable ends of the bracket
    for _ in range(60):
        mid = 0.5 * (r + u)
        ok = reach(mid)
        r = np.where(ok, mid, r)
        u = np.where(ok, u, mid)
    q, margin = point_values(pb, m, r)  # the values and the reach from the same ν
    keep: FloatArray = q[:, good & (margin[0] > 0.0) & (margin[1] > 0.0)]
    return keep


def global_extremes(
    st: Setup,
    paths: Paths,
    feeds: FloatArray,
    fast: Fast,
    rest: IntArray,
    rest_bounds: tuple[FloatArray, FloatArray],
    tol: float = 1e-6,
    unreachable: Records | None = None,
    rest_problem: Problem | None = None,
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

    ``rest_problem``, the paving's :class:`Problem` of the motions ``rest`` (row ``j``
    is motion ``rest[j]``), is searched instead of a new one when it holds every
    candidate.
    """
    edge_q = _edge_values(st, paths, feeds, unreachable) if unreachable is not None else None
    bests = search_bests(fast.seen_lo, fast.seen_hi, edge_q)
    searches: list[tuple[IntArray, FloatArray]] = []
    for j in range(len(_SUMMARY_SEARCHES)):
        rc, rb, ec, eb = search_candidates(j, fast, rest, rest_bounds, float(bests[j]), tol)
        searches.append(select_search(np.concatenate([rc, ec]), np.concatenate([rb, eb])))
    given = None if rest_problem is None else (rest, rest_problem)
    bests = _refine_extremes(st, paths, feeds, searches, bests, tol, unreachable, given)
    return lows_highs(bests)


def search_bests(seen_lo: FloatArray, seen_hi: FloatArray, edge_q: FloatArray | None
                 ) -> FloatArray:
    """The best value attained so far of each search of :data:`_SUMMARY_SEARCHES`
    (``sense × value``, minimized): the extremes seen ``(5,)`` and, if given, the values
    at the reach limits ``edge_q`` ``(5, K)`` (:func:`_edge_values`)."""
    bests = np.empty(len(_SUMMARY_SEARCHES))
    for j, (col, sense) in enumerate(_SUMMARY_SEARCHES):
        best = float(seen_lo[col]) if sense > 0 else -float(seen_hi[col])
        if edge_q is not None and edge_q.shape[1]:
            best = min(best, float((sense * edge_q[col]).min()))
        bests[j] = best
    return bests


def search_candidates(
    j: int,
    fast: Fast,
    rest: IntArray,
    rest_bounds: tuple[FloatArray, FloatArray],
    best: float,
    tol: float,
) -> tuple[IntArray, FloatArray, IntArray, FloatArray]:
    """The motions search ``j`` may refine, with the bound of each: those of ``rest``
    whose first-round bound can beat ``best`` by more than ``tol`` (NaN bounds too), and,
    for λ, the accepted motions whose block's bound can (in motion order, each list)."""
    col, sense = _SUMMARY_SEARCHES[j]
    q_lo, q_hi = rest_bounds
    rest_bound = q_lo[col] if sense > 0 else -q_hi[col]
    with np.errstate(invalid="ignore"):
        pick = indices(~(rest_bound >= best - tol))  # NaN bounds are refined too
    extra, extra_bound = np.zeros(0, np.int64), np.zeros(0)
    if col >= 3 and fast.lam1_lo.size:
        block = fast.lam1_lo if sense > 0 else -fast.lam2_hi
        mark = np.zeros(block.size + 1, dtype=bool)  # last entry: cell −1
        mark[:-1] = block < best - tol
        if mark.any():
            extra = indices(mark[fast.cell])
            extra_bound = block[fast.cell[extra]]
    return rest[pick], rest_bound[pick], extra, extra_bound


def select_search(cand: IntArray, all_bound: FloatArray) -> tuple[IntArray, FloatArray]:
    """A search's candidates and bounds as the branch and bound takes them: NaN bounds to
    −inf (refined first), ±inf to ±the largest double, the 4096 most promising."""
    all_bound = search_keys(all_bound)
    if cand.size > SEARCH_CAP:
        top = np.argpartition(all_bound, SEARCH_CAP - 1)[:SEARCH_CAP]
        cand, all_bound = cand[top], all_bound[top]
    return cand, all_bound


#: The most candidates a search of :func:`global_extremes` refines (those of the lowest
#: keys, :func:`search_keys`).
SEARCH_CAP = 4096


def search_keys(all_bound: FloatArray) -> FloatArray:
    """The keys :func:`select_search` ranks candidates by: NaN bounds to −inf, ±inf to
    ±the largest double."""
    # the values of np.nan_to_num(all_bound, nan=-np.inf), without its Python wrapper
    # (which cost more than the search itself on a small program)
    out: FloatArray = np.where(np.isnan(all_bound), -np.inf,
                               clipped(all_bound, -_BIGGEST, _BIGGEST))
    return out


def lows_highs(bests: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(5,)`` lows and highs from the refined bests of the searches (``lows[4]``,
    ``highs[3]`` are not searched: NaN)."""
    lows = np.full(N_QTY, np.nan)
    highs = np.full(N_QTY, np.nan)
    for j, (col, sense) in enumerate(_SUMMARY_SEARCHES):
        if sense > 0:
            lows[col] = bests[j]
        else:
            highs[col] = -bests[j]
    return lows, highs


def refine_extremes(
    st: Setup,
    searches: list[tuple[IntArray, FloatArray]],
    bests: FloatArray,
    tol: float,
    unreachable: Records | None,
    given: tuple[IntArray, Problem],
) -> FloatArray:
    """The branch and bound of :func:`global_extremes` on the problem ``given`` (its
    rows' global motion indices, sorted, and the problem), which holds every candidate."""
    empty = Paths.of(Motions.empty())  # not read: ``given`` holds every candidate
    return _refine_extremes(st, empty, np.zeros(0), searches, bests, tol, unreachable, given)


def _top_per_group(group: IntArray, key: FloatArray, idx: IntArray, cap: int) -> IntArray:
    """The entries ``idx`` with the ``cap`` smallest ``key`` of each ``group``."""
    order = idx[np.lexsort((key[idx], group[idx]))]
    g = group[order]
    start = indices(np.r_[True, g[1:] != g[:-1]])
    rank = np.arange(order.size) - np.repeat(start, np.diff(np.r_[start, order.size]))
    out: IntArray = order[rank < cap]
    return out


#: The summary's search starts from a grid around each candidate's best sampled point
#: when it has at most this many candidates (motion and search pairs): pieces growing
#: geometrically (ratio :data:`_GRID_RATIO`) from :data:`_GRID_FINEST` on either side, so
#: that most pieces are decided by their first enclosure and a small program pays numpy's
#: per-call cost for two or three calls instead of a dozen rounds.
_GRID_CANDIDATES = 512
#: On a smooth extreme ``f(s*) + f''·(s − s*)²/2``, the mean-value form of a piece
#: ``[D, r D]`` from ``s*`` is above ``f(s*)`` iff ``(r + 1)²/8 > r (r − 1)/2`` for the
#: worst slope (``f''·r D``) over the piece: ``r < 2.6``; 1.6 leaves room for the
#: interval over-estimates of the slope.
_GRID_RATIO = 1.6
#: The pieces next to the best sample (the last samples are 2^-14 of the motion apart).
_GRID_FINEST = 2.0**-22
#: The grid's edges on either side of the best sample: ``finest · ratio^k ≤ 1``.
_GRID_OFFSETS = _GRID_FINEST * _GRID_RATIO ** np.arange(40)
_GRID_OFFSETS = _GRID_OFFSETS[_GRID_OFFSETS <= 1.0]
#: Above this many candidates, each whole motion's enclosure is computed before the grids
#: (most are decided by it, and a grid costs ~35 pieces per candidate).
_WHOLE_FIRST = 64


def _search_values(
    pb: Problem,
    m: IntArray,
    s: FloatArray,
    col: IntArray,
    sense: FloatArray,
    reach_needed: bool,
) -> FloatArray:
    """``sense × q[col]`` at points ``(m, s)`` (:func:`point_values`), ``+inf`` where it
    is not an attained value (not finite, or a leg out of reach where ``reach_needed``)."""
    q, reach = point_values(pb, m, s)
    vals = sense * q[col, np.arange(s.size)]
    ok = np.isfinite(vals)
    if reach_needed:
        ok &= (reach[0] > 0.0) & (reach[1] > 0.0)
    out: FloatArray = np.where(ok, vals, np.inf)
    return out


def _distinct_pieces(
    m: IntArray, s0: FloatArray, s1: FloatArray
) -> tuple[IntArray, IntArray]:
    """The first of each distinct piece ``(m, s0, s1)`` (indices into the ``(n,)``
    arrays), and the distinct piece of each: ``first[inv]`` is a piece equal to each."""
    n = m.size
    order = np.lexsort((s1, s0, m))
    ms, a, b = m[order], s0[order], s1[order]
    new = np.ones(n, dtype=bool)
    new[1:] = (ms[1:] != ms[:-1]) | (a[1:] != a[:-1]) | (b[1:] != b[:-1])
    inv = np.empty(n, dtype=np.int64)
    inv[order] = np.cumsum(new) - 1
    first: IntArray = order[new]
    return first, inv


def _piece_bounds(
    pb: Problem,
    m: IntArray,
    s0: FloatArray,
    s1: FloatArray,
    col: IntArray,
    sense: FloatArray,
    reach_needed: bool,
) -> FloatArray:
    """Lower bounds of ``sense × q[col]`` over pieces ``[s0, s1]`` of motions ``m``
    (:func:`enclose`); ``+inf`` where ``reach_needed`` and a leg is proven out of reach on
    the whole piece: it holds no point of the mechanism, so no value to search for (the
    pieces between a reported unreachable stretch's end and the true reach limit, up to
    the stretch's precision, would otherwise be split forever)."""
    # searches of one motion share pieces (λ_1's and λ_2's grids around the same sample,
    # ρ_i's low and high on a short motion): enclose each distinct piece once
    first, inv = _distinct_pieces(m, s0, s1)
    _, g_hi, lo, hi = enclose(pb, m[first], s0[first], s1[first], speeds=False)
    bound = np.where(sense > 0, lo[col, inv], -hi[col, inv])
    if reach_needed:
        bound = np.where(np.minimum(g_hi[REACH[0]], g_hi[REACH[1]])[inv] < 0.0, np.inf, bound)
    out: FloatArray = bound
    return out


#: The first samples of :func:`_sampled_minima` along each motion, and its zoom pattern.
_SAMPLES = np.linspace(0.0, 1.0, 65)
_ZOOM = np.linspace(-1.0, 1.0, 33)
_SAMPLES.flags.writeable = _ZOOM.flags.writeable = False


def _sampled_minima(
    pb: Problem,
    m: IntArray,
    col: IntArray,
    sense: FloatArray,
    reach_needed: bool,
) -> tuple[FloatArray, FloatArray]:
    """Per candidate (motion ``m``, objective ``sense × q[col]``): the best value found by
    sampling 65 points, then zooming twice (33 points over ±h around the best, h
    shrinking by 16: spacings of 2^-10, then 2^-14), and where (``s``). An inner bound only:
    nothing is certified here."""
    k = m.size
    grid = _SAMPLES
    s = np.tile(grid, k)
    own = np.repeat(np.arange(k), grid.size)
    f = _search_values(pb, m[own], s, col[own], sense[own], reach_needed).reshape(k, -1)
    j = f.argmin(axis=1)
    best_f = f[np.arange(k), j]
    best_s = grid[j]
    h = 1.0 / 64.0
    zoom = _ZOOM
    own = np.repeat(np.arange(k), zoom.size)
    zooms = np.tile(zoom, k)
    m_own, col_own, sense_own = m[own], col[own], sense[own]
    for _ in range(2):
        s = np.repeat(best_s, zoom.size) + h * zooms
        s = clipped(s, 0.0, 1.0, out=s)
        f = _search_values(pb, m_own, s, col_own, sense_own, reach_needed).reshape(k, -1)
        j = f.argmin(axis=1)
        fj = f[np.arange(k), j]
        better = fj < best_f
        best_f = np.where(better, fj, best_f)
        best_s = np.where(better, s.reshape(k, -1)[np.arange(k), j], best_s)
        h /= 16.0
    return best_f, best_s


def _grid_around(centre: FloatArray) -> tuple[IntArray, FloatArray, FloatArray]:
    """A partition of ``[0, 1]`` per entry of ``centre`` into pieces growing geometrically
    away from it (:data:`_GRID_OFFSETS`); returns the entry of each piece and its ends."""
    k = centre.size
    if k == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0)
    d = _GRID_OFFSETS
    edges = np.concatenate(
        [
            np.zeros((k, 1)),
            centre[:, None] - d[None, ::-1],
            centre[:, None],
            centre[:, None] + d[None, :],
            np.ones((k, 1)),
        ],
        axis=1,
    )
    edges = clipped(edges, 0.0, 1.0, out=edges)
    a, b = edges[:, :-1], edges[:, 1:]
    own = np.repeat(np.arange(k), a.shape[1]).reshape(k, -1)
    keep = b > a  # the clipped ends collapse
    return own[keep], a[keep], b[keep]


def _candidate_problem(
    st: Setup,
    paths: Paths,
    feeds: FloatArray,
    union: IntArray,
    rest_problem: tuple[IntArray, Problem] | None,
) -> tuple[Problem, IntArray, IntArray]:
    """The problem the branch and bound works on for the candidate motions ``union``
    (sorted global indices): the row of each candidate in it, and the global index of
    each of its rows. The paving's problem when it holds every candidate (always for a
    small program, whose fast pass accepts nothing; for a large one when no motion the
    fast pass accepted is a candidate), else one built for ``union``; a problem's rows
    depend on their own motion only, so either gives the same values."""
    if rest_problem is not None:
        rest, pb = rest_problem
        pos = np.searchsorted(rest, union)
        if pos.size and int(pos[-1]) < rest.size and np.array_equal(rest[pos], union):
            return pb, pos.astype(np.int64), rest
    pb = make_problem(st, paths.curves(union), feeds[union])
    return pb, np.arange(union.size, dtype=np.int64), union


def _refine_extremes(
    st: Setup,
    paths: Paths,
    feeds: FloatArray,
    searches: list[tuple[IntArray, FloatArray]],
    bests: FloatArray,
    tol: float,
    unreachable: Records | None,
    rest_problem: tuple[IntArray, Problem] | None = None,
) -> FloatArray:
    """The branch and bound of :func:`global_extremes`, every search at once (one
    enclosure call per round for all of them: a small program pays numpy's per-call cost
    once per round, not once per search and round). ``searches`` are the candidate
    motions of each search of :data:`_SUMMARY_SEARCHES` and their bounds; ``bests`` the
    values attained so far (``sense × value``, minimized). Returns the refined ``bests``.

    With few candidates, each is first sampled (:func:`_sampled_minima`: attained values
    that tighten ``bests``) and partitioned around its best sample (:func:`_grid_around`);
    the branch and bound then starts from those pieces. Only the starting partition
    changes: every piece is still dropped only on its certified enclosure.
    """
    bests = bests.copy()
    cols = np.array([c for c, _ in _SUMMARY_SEARCHES], dtype=np.int64)
    senses = np.array([s for _, s in _SUMMARY_SEARCHES])
    cands = [c for c, _ in searches]
    if not any(c.size for c in cands):
        return bests
    union, inv = np.unique(np.concatenate(cands), return_inverse=True)
    pb, row, ids = _candidate_problem(st, paths, feeds, union, rest_problem)
    sid = np.repeat(np.arange(len(searches), dtype=np.int64), [c.size for c in cands])
    m = row[inv]
    bound = np.concatenate([b for _, b in searches])
    s0, s1 = np.zeros(m.size), np.ones(m.size)
    reach_needed = unreachable is not None
    if sid.size <= _GRID_CANDIDATES:
        found, centre = _sampled_minima(pb, m, cols[sid], senses[sid], reach_needed)
        np.minimum.at(bests, sid, found)
        if sid.size > _WHOLE_FIRST:
            # many candidates (the fast pass's per-block λ bounds are loose): one
            # enclosure of each whole motion, with the mean-value forms, first
            bound = _piece_bounds(pb, m, s0, s1, cols[sid], senses[sid], reach_needed)
        # candidates whose bound cannot beat the sampled best are done already
        with np.errstate(invalid="ignore"):
            live = ~(bound >= bests[sid] - tol)  # NaN bounds stay
        sid, m, centre = sid[live], m[live], centre[live]
        if sid.size == 0:
            return bests
        own, s0, s1 = _grid_around(centre)
        sid, m = sid[own], m[own]
        if unreachable is not None:
            out = inside_stretches(unreachable, ids[m], s0, s1)
            sid, m, s0, s1 = sid[~out], m[~out], s0[~out], s1[~out]
        bound = _piece_bounds(pb, m, s0, s1, cols[sid], senses[sid], reach_needed)
    for rnd in range(40):
        if rnd > 2:
            # unbounded (e.g. λ at a serial singularity): reported as such
            live = np.isfinite(bests)[sid]
            sid, m, s0, s1, bound = sid[live], m[live], s0[live], s1[live], bound[live]
        if sid.size == 0:
            break
        # values found can only lower the bests: with no piece able to beat them now,
        # none will after this round's samples (the usual end: one sampling saved)
        if not (bound < bests[sid] - tol).any():
            break
        top = _top_per_group(sid, bound, np.arange(sid.size), 64)
        pm = np.concatenate([m[top]] * 3)
        psid = np.concatenate([sid[top]] * 3)
        ps = np.concatenate([s0[top], s1[top], 0.5 * (s0[top] + s1[top])])
        vals = _search_values(pb, pm, ps, cols[psid], senses[psid], reach_needed)
        np.minimum.at(bests, psid, vals)
        # a piece whose midpoint rounds to an end cannot be split: its bound is as good
        # as doubles make it (at a reach limit ρ is known to ~√(2 L² ulp) only, 1e-5 mm)
        mid = 0.5 * (s0 + s1)
        keep = indices((bound < bests[sid] - tol) & (mid > s0) & (mid < s1))
        if keep.size == 0:
            break
        keep = _top_per_group(sid, bound, keep, 4096)
        sid, m, s0, s1 = sid[keep], m[keep], s0[keep], s1[keep]
        # few pieces: numpy's per-call cost dominates a round, so cut each in 16 (four
        # halvings a round); many: halve them
        k = 16 if keep.size <= 512 else 2
        frac = np.arange(k + 1) / k
        edges = s0[:, None] + (s1 - s0)[:, None] * frac[None, :]
        edges[:, -1] = s1
        sid, m = np.repeat(sid, k), np.repeat(m, k)
        s0, s1 = edges[:, :-1].ravel(), edges[:, 1:].ravel()
        wide = s1 > s0  # cuts of a few-ulp piece round onto each other
        sid, m, s0, s1 = sid[wide], m[wide], s0[wide], s1[wide]
        if unreachable is not None:
            out = inside_stretches(unreachable, ids[m], s0, s1)
            if out.any():
                sid, m, s0, s1 = sid[~out], m[~out], s0[~out], s1[~out]
                if sid.size == 0:
                    break
        bound = _piece_bounds(pb, m, s0, s1, cols[sid], senses[sid], reach_needed)
    return bests


def summary_extremes(
    st: Setup,
    paths: Paths,
    feeds: FloatArray,
    fast: Fast,
    rest: IntArray,
    rest_bounds: tuple[FloatArray, FloatArray],
    un: Records,
    rest_problem: Problem | None = None,
) -> tuple[
    dict[str, tuple[float, float]] | None, float | None, tuple[float, float] | None, list[Notice]
]:
    """The summary's joint ranges, margin to the joint limits (mm) and λ range, with the
    notice to add when no point of the program is reachable.

    ``un`` are the certified unreachable stretches (global motion indices, sorted as
    :func:`~pkmcheck.validate.pave.unreachable_of`): the extremes are those of the
    reachable part. Returns ``None`` values for an empty program. ``rest_problem``: as
    :func:`global_extremes`.
    """
    notices: list[Notice] = []
    n = len(paths)
    if n == 0:
        return None, None, None, notices
    everywhere = np.zeros(n, dtype=bool)  # motions wholly unreachable
    everywhere[un.motion[(un.s0 <= 0.0) & (un.s1 >= 1.0)]] = True
    if everywhere.all():
        # no point of the program is reachable: the extremes are those of the legs
        # clipped to their reach (as ever), and the report says so
        lows, highs = global_extremes(
            st, paths, feeds, fast, rest, rest_bounds, rest_problem=rest_problem
        )
    else:
        lows, highs = global_extremes(
            st,
            paths,
            feeds,
            fast,
            rest,
            rest_bounds,
            unreachable=un if un.kind.size else None,
            rest_problem=rest_problem,
        )
    return summary_of(st, lows, highs, bool(everywhere.all()))


def summary_of(st: Setup, lows: FloatArray, highs: FloatArray, unreachable: bool) -> tuple[
    dict[str, tuple[float, float]], float, tuple[float, float], list[Notice]
]:
    """The summary's joint ranges, margin and λ range from the program-wide extremes
    ``(5,)`` (:func:`lows_highs`), with the notice of a program none of whose points is
    within reach when ``unreachable`` (then λ_1's clip is 0)."""
    notices: list[Notice] = []
    if unreachable:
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
    joints = {f"rho{i + 1}": (float(lows[i]), float(highs[i])) for i in range(3)}
    lim = st.limits
    margin = float(np.min(np.concatenate([lows[:3] - lim[:, 0], lim[:, 1] - highs[:3]])))
    return joints, margin, (float(lows[3]), float(highs[4])), notices

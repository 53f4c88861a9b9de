"""The worst value of each stretch the hook-based pavings report, by branch and bound on
their enclosures (:func:`_worst`: within 1e-6 of the declared quantity's extreme, unless
its budget runs out first), and the violations written from the stretches with the
closed-form path's words (:func:`write_violations`)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray, indices
from pkmcheck.checks import Margin
from pkmcheck.errors import PkmcheckError
from pkmcheck.frames import machine_to_program
from pkmcheck.gcode.motions import Motions
from pkmcheck.report import Violation
from pkmcheck.validate.generic_pave import PaveRun
from pkmcheck.validate.pave import Records
from pkmcheck.validate.violations import violation_models

__all__ = ["Worsts", "quantities", "write_violations"]

#: Points of each stretch at which its worst-value search starts (64 pieces).
_WORST_SAMPLES = 65
#: Rounds of halving of the worst-value search (2⁻⁴⁰ of a stretch is far below 1 µm).
_MAX_WORST_ROUNDS = 40
#: Most pieces one round of the worst-value search examines (all stretches together).
_MAX_WORST_PIECES = 1 << 16


def _quantity(margin: Margin, g: FloatArray, limit: float) -> FloatArray:
    """The quantity a built-in margin row declares as its worst value
    (:attr:`pkmcheck.checks.Margin.quantity`) at the generic margin ``g`` of that row,
    against its declared ``limit``: the inverse of how
    :func:`~pkmcheck.validate.generic_boxes._builtin` measures it, by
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
    # the words of the closed-form path: the check's declared template, filled alike
    return violation_models(lay, lay.kind_of_sub[rec.kind], rec.kind, motions.line[glob], glob,
                            rec.s0, rec.s1, p_from, p_to, worst, limit, feed, max_feed)

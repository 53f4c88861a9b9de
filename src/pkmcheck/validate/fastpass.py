"""The fast pass: a certified tile grid that accepts short straight motions at once.

Soundness: tile containment plus the box enclosures of :func:`_box_margins` (see
:func:`fast_pass` and the package docstring). The pass only ever accepts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import BoolArray, FloatArray, indices, linear_rows
from pkmcheck.checks import PARALLEL_THRESHOLD, SERIAL_THRESHOLD
from pkmcheck.curves import Paths, mul_range
from pkmcheck.validate.intervals import d_range, q_of_nu, rho_of, sigma_bounds, sq_range
from pkmcheck.validate.layout import N_QTY, layout, setup_params
from pkmcheck.validate.machine_numbers import DECISION_EPS, Setup, functionals
from pkmcheck.validate.points import point_lambdas
from pkmcheck.validate.problem import compiled_fast_block

if TYPE_CHECKING:
    from collections.abc import Callable
    from concurrent.futures import Executor

#: The compiled block of the fast pass (``_enclose.c``'s ``fast_block``), or None where it
#: was not built, and :func:`_fast_block`'s numpy runs (the tests set it to None for that).
_compiled_block = compiled_fast_block

# --- the fast pass: a certified tile grid for short lines ------------------------------

#: Tiles per side of the fast pass's grid over the program's XY extent.
_TILES = 256


@dataclass(frozen=True, eq=False)
class Fast:
    """What the fast pass decided and learnt, for N motions.

    ``accepted`` motions are proven valid for every check. ``cell`` ``(N,)`` is the block
    of tiles holding each accepted motion (−1 for the others); ``lam1_lo``, ``lam2_hi``
    bound λ_1 from below and λ_2 from above over each block. ``seen_lo``, ``seen_hi``
    ``(5,)`` are the extremes of ρ_1, ρ_2, ρ_3, λ_1, λ_2 at points of the path (attained
    values); over the accepted motions the ranges of ρ_1, ρ_2, ρ_3 are exact and are
    folded in, so only their λ bounds (per block, not per motion: no N-sized arrays) may
    still need refining.
    """

    accepted: BoolArray
    cell: npt.NDArray[np.int32]
    lam1_lo: FloatArray
    lam2_hi: FloatArray
    seen_lo: FloatArray
    seen_hi: FloatArray


def _box_margins(
    st: Setup, nl: FloatArray, nh: FloatArray, tl: FloatArray, th: FloatArray
) -> tuple[BoolArray, FloatArray, FloatArray, FloatArray]:
    """Position checks over boxes of ``(ν_1, ν_2, t_1, t_2)`` (rows of the ``(2, n)`` args).

    Returns whether every position margin (reach, serial and parallel singularity, joint
    limits, λ bounds: every built-in row but Z and the speeds) is proven ``≥ −ε`` over the box,
    the bound ``max |q_i|`` ``(2, n)``, and bounds ``λ_1 ≥ lam1_lo``, ``λ_2 ≤ lam2_hi``.
    The enclosures are those of :func:`enclose` without the path-dependent forms: exact
    ranges of ``ν²``, monotonicity of ``q`` in ``ν``, the natural extension of ``ρ`` and
    the corners of the ``[q_1] × [q_2]`` box.
    """
    eps = -DECISION_EPS
    lim = st.limits
    ok = np.ones(nl.shape[1], dtype=bool)
    qb: list[tuple[FloatArray, FloatArray]] = []
    nu2: list[tuple[FloatArray, FloatArray]] = []
    qabs = np.empty_like(nl)
    for i in range(2):
        sigma = float(st.modes[i])
        a2l, a2h = sq_range(nl[i], nh[i])
        nu2.append((a2l, a2h))
        ok &= 1.0 - a2h >= eps  # reach
        ok &= (1.0 - SERIAL_THRESHOLD**2) - a2h >= eps  # serial singularity
        if sigma > 0:
            ql, qh = q_of_nu(nl[i], sigma), q_of_nu(nh[i], sigma)
        else:
            ql, qh = q_of_nu(nh[i], sigma), q_of_nu(nl[i], sigma)
        qb.append((ql, qh))
        qabs[i] = np.maximum(np.abs(ql), np.abs(qh))
        if st.serial:
            r_lo, r_hi = tl[i], th[i]
        else:
            li = float(st.lengths[i])
            b_lo = np.sqrt(np.maximum(1.0 - a2h, 0.0)) * (sigma * li)
            b_hi = np.sqrt(np.maximum(1.0 - a2l, 0.0)) * (sigma * li)
            r_lo = tl[i] - np.maximum(b_lo, b_hi)
            r_hi = th[i] - np.minimum(b_lo, b_hi)
        ok &= (r_lo - lim[i, 0] >= eps) & (lim[i, 1] - r_hi >= eps)
    (q1l, q1h), (q2l, q2h) = qb
    a1l, a1h = sq_range(q1l, q1h)
    b1l, b1h = sq_range(q2l, q2h)
    dd_lo, dd_hi = d_range(st, q1l, q1h, q2l, q2h)
    _, big_hi, small_lo, _ = sigma_bounds(2.0 + a1l + b1l, 2.0 + a1h + b1h, dd_lo, dd_hi)
    lam_min, lam_max = st.lam_bounds
    ok &= 1.0 - (lam_min * lam_min) * big_hi >= eps
    ok &= (lam_max * lam_max) * small_lo - 1.0 >= eps
    if not st.serial:
        (n1l, n1h), (n2l, n2h) = nu2
        bb_lo = np.sqrt(np.maximum(1.0 - n1h, 0.0) * np.maximum(1.0 - n2h, 0.0))
        bb_hi = np.sqrt(np.maximum(1.0 - n1l, 0.0) * np.maximum(1.0 - n2l, 0.0))
        sgn = st.tau * st.modes[0] * st.modes[1]
        dl, dh = (dd_lo, dd_hi) if sgn > 0 else (-dd_hi, -dd_lo)
        td_lo, _ = mul_range(bb_lo, bb_hi, dl, dh)
        ok &= td_lo - PARALLEL_THRESHOLD >= eps
    with np.errstate(divide="ignore"):
        lam1_lo = 1.0 / np.sqrt(big_hi)
        lam2_hi = 1.0 / np.sqrt(small_lo)
    return ok, qabs, lam1_lo, lam2_hi


def _block(x: npt.NDArray[Any], fill: Any, reduce: Any) -> npt.NDArray[Any]:
    """``reduce`` over each 2×2 block of tiles ``[i, i+1] × [j, j+1]`` (``fill`` past the
    far edges): what a motion spanning at most two tiles per axis needs."""
    p = np.pad(x, ((0, 1), (0, 1)), constant_values=fill)
    out: npt.NDArray[Any] = reduce(reduce(p[:-1, :-1], p[1:, :-1]), reduce(p[:-1, 1:], p[1:, 1:]))
    return out


#: Below this many motions the fast pass only records the vertex values (the paving
#: decides every motion: cheaper than building the tile grid).
_FAST_MIN_MOTIONS = 512
#: Motions the fast pass examines together (temporaries stay in cache, see _BLOCK).
_FAST_BLOCK = 65536


@dataclass(frozen=True)
class GridFrame:
    """What the fast pass's grid is made from, for a whole program checked in chunks (a
    chunk's grid is the whole program's, so that a chunk accepts what the whole would):
    its number of motions, whether they are chained, and the XY extent of its vertices
    (machine coordinates, mm)."""

    motions: int
    chained: bool
    x: tuple[float, float]
    y: tuple[float, float]


def fast_pass(
    st: Setup,
    paths: Paths,
    feeds: FloatArray,
    pool: Executor | None = None,
    frame: GridFrame | None = None,
) -> Fast:
    """Decide most straight motions with one table lookup each (soundness below).

    The program's XY extent (machine coordinates) is cut into at most
    :data:`_TILES` × :data:`_TILES` square tiles; every tile, *padded* by far more than
    the rounding of the tile index computation, is checked once with the box enclosures
    of :func:`_box_margins` (ν_i and t_i are affine in the table point, so their ranges
    over a box are exact). A straight motion whose bounding box lies in a 2×2 block of
    tiles that are all proven lies, as a segment, inside their union (a box), so every
    position margin is ≥ −ε along it. Z is affine along a line (exact range from the end
    points); the joint speeds obey ``|ρ̇_i| / F · ℓ = |t_i' + q_i n_i'| ≤ |t_i'| +
    max|q_i| L_i |ν_i'|`` with ``max|q_i|`` over the block. A motion passing all of this is
    proven valid for every check; every other motion (arcs, long or marginal lines) goes
    to the full refinement of :func:`pave`; so does every motion while a check added at
    run time is in force (the pass knows the built-in checks only). With a ``pool`` (of
    threads), blocks of motions run on it. Each block runs compiled (``_enclose.c``'s
    ``fast_block``, the expressions of :func:`_fast_block` in their order, without the
    GIL) where it was built, else in numpy. With a ``frame``, ``paths`` are a chunk of the
    program ``frame`` describes, and the grid is the program's.
    """
    n = len(paths)
    motions = paths.motions
    seen_lo, seen_hi = np.full(N_QTY, np.inf), np.full(N_QTY, -np.inf)
    none = Fast(
        np.zeros(n, dtype=bool),
        np.full(n, -1, np.int32),
        np.zeros(0),
        np.zeros(0),
        seen_lo,
        seen_hi,
    )
    if n == 0 or layout().extra:
        return none
    w, w0 = functionals(st)
    start, end = motions.start, motions.end
    # chained: the values at the ends of the motions and at the first start are the values
    # at every vertex
    chained = paths.chained if frame is None else frame.chained
    if (n if frame is None else frame.motions) < _FAST_MIN_MOTIONS:
        # a small program: the tile grid (65,536 tiles) costs more than the paving's first
        # round on every motion; only the vertex values are recorded (in one call)
        vertices = np.concatenate([start[:1], end] if chained else [start, end])
        _seen(st, linear_rows(w, vertices, w0), seen_lo, seen_hi)
        return none
    _seen(st, linear_rows(w, start[:1], w0), seen_lo, seen_hi)
    if frame is None:
        (gx0, gx1), (gy0, gy1) = vertex_extent(start, end, chained)
    else:
        (gx0, gx1), (gy0, gy1) = frame.x, frame.y
    if not all(math.isfinite(v) for v in (gx0, gx1, gy0, gy1)):
        return none
    h = max(gx1 - gx0, gy1 - gy0, 1e-3) / _TILES
    nx = int((gx1 - gx0) / h) + 2
    ny = int((gy1 - gy0) / h) + 2
    # padding: ≫ the rounding of floor((x − x0) / h) (relative 1e-16 of the coordinates)
    pad = 1e-7 * max(h, abs(gx0), abs(gx1), abs(gy0), abs(gy1), 1.0)
    cx = np.repeat(gx0 + (np.arange(nx) + 0.5) * h, ny)
    cy = np.tile(gy0 + (np.arange(ny) + 0.5) * h, nx)
    # exact ranges of the functionals ν_1, ν_2, t_1, t_2 over the padded tiles
    cen = w[0, :4, None] * cx[None, :] + w[1, :4, None] * cy[None, :] + w0[:4, None]
    rad = (np.abs(w[0, :4]) + np.abs(w[1, :4]))[:, None] * (0.5 * h + pad)
    t_lo, t_hi = cen - rad, cen + rad
    ok, qabs, lam1_lo, lam2_hi = _box_margins(st, t_lo[0:2], t_hi[0:2], t_lo[2:4], t_hi[2:4])
    ok2 = _block(ok.reshape(nx, ny), False, np.logical_and).ravel()
    qmax = [_block(qabs[i].reshape(nx, ny), np.inf, np.maximum).ravel() for i in range(2)]
    l1 = _block(lam1_lo.reshape(nx, ny), np.inf, np.minimum).ravel()
    l2 = _block(lam2_hi.reshape(nx, ny), -np.inf, np.maximum).ravel()
    fast = Fast(none.accepted, none.cell, l1, l2, seen_lo, seen_hi)
    inputs = _Inputs(st, paths, feeds, w, w0, _Grid(gx0, gy0, h, nx, ny, ok2, qmax), chained,
                     fast)
    if _compiled_block is not None:
        run = _compiled_run(inputs)
    else:
        def run(a0: int) -> tuple[FloatArray, FloatArray]:
            return _fast_block(inputs, slice(a0, min(n, a0 + _FAST_BLOCK)))

    starts = range(0, n, _FAST_BLOCK)
    if pool is not None and len(starts) > 1:
        # numpy releases the GIL in its loops over a block's 65,536 elements: blocks run
        # in parallel on threads, each writing only its own slice of the outputs
        parts = list(pool.map(run, starts))
    else:
        parts = [run(a0) for a0 in starts]
    for lo, hi in parts:
        np.minimum(seen_lo, lo, out=seen_lo)
        np.maximum(seen_hi, hi, out=seen_hi)
    return fast


def vertex_extent(
    start: FloatArray, end: FloatArray, chained: bool
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The X and Y ranges of the motions' vertices ``(N, 3)`` (machine mm): chained, the
    starts and the last end are every vertex (half the reductions)."""
    pts = (start, end[-1:]) if chained else (start, end)
    bounds = [(float(x[:, c].min()), float(x[:, c].max())) for c in (0, 1) for x in pts]
    return ((min(bounds[0][0], bounds[1][0]), max(bounds[0][1], bounds[1][1])),
            (min(bounds[2][0], bounds[3][0]), max(bounds[2][1], bounds[3][1])))


@dataclass(frozen=True, eq=False)
class _Grid:
    """The fast pass's proven tile blocks: origin, tile size (mm), counts, whether each
    2×2 block is proven and the bound of ``|q_i|`` over it."""

    x0: float
    y0: float
    h: float
    nx: int
    ny: int
    ok: BoolArray
    qmax: list[FloatArray]


@dataclass(frozen=True, eq=False)
class _Inputs:
    """What every block of the fast pass reads: the setup, the paths and their feeds
    (mm/min), the functionals ``w (3, 5)``, ``w0 (5,)`` (:func:`functionals`), the grid,
    whether the motions are chained, and the outputs (``fast``)."""

    st: Setup
    paths: Paths
    feeds: FloatArray
    w: FloatArray
    w0: FloatArray
    grid: _Grid
    chained: bool
    fast: Fast


def _fast_block(inputs: _Inputs, sl: slice) -> tuple[FloatArray, FloatArray]:
    """The fast pass over the motions ``sl``: fills ``fast.accepted[sl]`` and
    ``fast.cell[sl]``; returns the extremes seen on them ``(5,)`` lo and hi."""
    st, paths, feeds, w, w0 = inputs.st, inputs.paths, inputs.feeds, inputs.w, inputs.w0
    grid, chained, fast = inputs.grid, inputs.chained, inputs.fast
    seen_lo, seen_hi = np.full(N_QTY, np.inf), np.full(N_QTY, -np.inf)
    lim = st.limits
    eps = -DECISION_EPS
    gx0, gy0, h, nx, ny = grid.x0, grid.y0, grid.h, grid.nx, grid.ny
    pa, pb = paths.motions.start[sl], paths.motions.end[sl]
    # (5, k): ν_1, ν_2, t_1, t_2, z at s = 0 (va) and s = 1 (vb); chained, one vertex row
    # serves as the end of a motion and the start of the next (half the work)
    if chained:
        vv = linear_rows(w, np.concatenate([pa[:1], pb]), w0)
        va, vb = vv[:, :-1], vv[:, 1:]
        rho_v = [rho_of(st, i, vv[i], vv[2 + i]) for i in range(2)]
        rho_a, rho_b = [r[:-1] for r in rho_v], [r[1:] for r in rho_v]
    else:
        va, vb = linear_rows(w, pa, w0), linear_rows(w, pb, w0)
        rho_a = [rho_of(st, i, va[i], va[2 + i]) for i in range(2)]
        rho_b = [rho_of(st, i, vb[i], vb[2 + i]) for i in range(2)]
        _seen(st, va, seen_lo, seen_hi, rho_a)
    _seen(st, vb, seen_lo, seen_hi, rho_b)
    xa, xb, ya, yb = pa[:, 0], pb[:, 0], pa[:, 1], pb[:, 1]
    i0 = np.floor((np.minimum(xa, xb) - gx0) / h)
    j0 = np.floor((np.minimum(ya, yb) - gy0) / h)
    acc = np.floor((np.maximum(xa, xb) - gx0) / h) - i0 <= 1.0
    acc &= np.floor((np.maximum(ya, yb) - gy0) / h) - j0 <= 1.0
    acc &= ~paths.is_arc[sl]
    cell = (np.minimum(i0, nx - 1) * ny + np.minimum(j0, ny - 1)).astype(np.int64)
    acc &= grid.ok[cell]
    # Z travel: exact along a line
    z_lo, z_hi = np.minimum(va[4], vb[4]), np.maximum(va[4], vb[4])
    acc &= (z_lo - lim[2, 0] >= eps) & (lim[2, 1] - z_hi >= eps)
    # joint speeds: ρ̇_i / F · ℓ = t_i' + q_i L_i ν_i' with |q_i| ≤ its max over the block
    der = vb - va  # f' = f(1) − f(0) along a line
    length = paths.length[sl]
    with np.errstate(divide="ignore", invalid="ignore"):
        fol = np.where(length > 0, feeds[sl] / length, 0.0)
    for i in range(2):
        k = np.abs(der[2 + i])
        if not st.serial:
            k += grid.qmax[i][cell] * (float(st.lengths[i]) * np.abs(der[i]))
        acc &= 1.0 - k * fol / st.vmax[i] >= eps
    acc &= 1.0 - np.abs(der[4]) * fol / st.vmax[2] >= eps
    fast.accepted[sl] = acc
    fast.cell[sl] = np.where(acc, cell, -1)
    if not acc.any():
        return seen_lo, seen_hi
    # over the accepted lines ρ_i (ends and the interior critical point) and z have
    # exact ranges: fold them into the attained extremes
    for i in range(2):
        r0, r1 = rho_a[i], rho_b[i]
        # reductions over the accepted motions, without gathering them
        r_lo = min(np.min(r0, where=acc, initial=np.inf), np.min(r1, where=acc, initial=np.inf))
        r_hi = max(
            np.max(r0, where=acc, initial=-np.inf), np.max(r1, where=acc, initial=-np.inf)
        )
        if not st.serial:
            crit = _line_crit(st, i, va, der)
            inside = indices(np.isfinite(crit) & acc)
            if inside.size:
                sc = crit[inside]
                rc = rho_of(
                    st,
                    i,
                    va[i, inside] + sc * der[i, inside],
                    va[2 + i, inside] + sc * der[2 + i, inside],
                )
                r_lo, r_hi = min(r_lo, rc.min()), max(r_hi, rc.max())
        seen_lo[i] = min(seen_lo[i], float(r_lo))
        seen_hi[i] = max(seen_hi[i], float(r_hi))
    seen_lo[2] = min(seen_lo[2], float(np.min(z_lo, where=acc, initial=np.inf)))
    seen_hi[2] = max(seen_hi[2], float(np.max(z_hi, where=acc, initial=-np.inf)))
    return seen_lo, seen_hi


def _compiled_run(inputs: _Inputs) -> Callable[[int], tuple[FloatArray, FloatArray]]:
    """:func:`_fast_block` by block start, in C (``_enclose.c``'s ``fast_block``): the
    arrays laid out once for every block, each block's extremes returned as ``(5,)`` lo
    and hi."""
    assert _compiled_block is not None
    paths, w, w0, grid, fast = inputs.paths, inputs.w, inputs.w0, inputs.grid, inputs.fast
    n, chained = len(paths), inputs.chained
    motions = paths.motions
    params = setup_params(inputs.st)
    numbers = np.array([*w.ravel(), *w0, -DECISION_EPS, grid.x0, grid.y0, grid.h, grid.nx,
                        grid.ny], dtype=np.float64)
    start = np.ascontiguousarray(motions.start, dtype=np.float64)
    end = np.ascontiguousarray(motions.end, dtype=np.float64)
    is_arc = np.ascontiguousarray(paths.is_arc).view(np.uint8)
    length = np.ascontiguousarray(paths.length, dtype=np.float64)
    feeds = np.ascontiguousarray(inputs.feeds, dtype=np.float64)
    ok = np.ascontiguousarray(grid.ok).view(np.uint8)
    qmax = np.ascontiguousarray(np.stack(grid.qmax), dtype=np.float64)
    accepted = fast.accepted.view(np.uint8)
    block = _compiled_block

    def run(a0: int) -> tuple[FloatArray, FloatArray]:
        seen = np.empty((2, N_QTY))
        seen[0], seen[1] = np.inf, -np.inf
        block(params, numbers, start, end, is_arc, length, feeds, ok, qmax, a0,
              min(n, a0 + _FAST_BLOCK), chained, accepted, fast.cell, seen)
        return seen[0], seen[1]

    return run


def _line_crit(st: Setup, i: int, v0: FloatArray, der: FloatArray) -> FloatArray:
    """``s*`` in (0, 1) of the interior critical point of ``ρ_i`` along lines (NaN if none).

    ``v0`` and ``der`` are the functionals at ``s = 0`` and their s-derivatives, ``(5, n)``;
    ``n* / L = −σ sgn(t' ν') |t'| / ℓ_P`` (see :func:`make_problem`).
    """
    tp, nup = der[2 + i], der[i]
    lp = np.hypot(tp, st.lengths[i] * nup)
    with np.errstate(divide="ignore", invalid="ignore"):
        # sgn(t' ν') |t'| = sgn(ν') t' (the same value, two operations fewer)
        nstar = (-st.modes[i] * tp) * np.sign(nup) / lp
        s_star = (nstar - v0[i]) / nup
    ok = (nup != 0) & (lp > 0) & np.isfinite(s_star) & (s_star > 0.0) & (s_star < 1.0)
    return np.where(ok, s_star, np.nan)


def _seen(
    st: Setup,
    vv: FloatArray,
    seen_lo: FloatArray,
    seen_hi: FloatArray,
    rho: list[FloatArray] | None = None,
) -> None:
    """Fold the extremes of ρ_1, ρ_2, z, λ_1, λ_2 at the vertices ``vv (5, V)`` into
    ``seen_lo``, ``seen_hi`` ``(5,)`` (``rho``: ρ_1, ρ_2 there when already computed)."""
    if rho is None:
        rho = [rho_of(st, i, vv[i], vv[2 + i]) for i in range(2)]
    _, _, lam1, lam2 = point_lambdas(st, vv[0], vv[1])
    # ρ and λ only where both legs reach: beyond, ν is clipped and the values are those
    # of a mechanism that does not exist (the points are reported as unreachable)
    reach = np.ones(vv.shape[1], dtype=bool)
    if not st.serial:
        reach = (1.0 - vv[0] * vv[0] > 0.0) & (1.0 - vv[1] * vv[1] > 0.0)
    for col, x in enumerate([*rho, vv[4], lam1, lam2]):
        use = np.isfinite(x)
        if col != 2:  # z (column 2) needs no leg
            use &= reach
        # reductions over the points used, without gathering them
        seen_lo[col] = min(seen_lo[col], float(np.min(x, where=use, initial=np.inf)))
        seen_hi[col] = max(seen_hi[col], float(np.max(x, where=use, initial=-np.inf)))

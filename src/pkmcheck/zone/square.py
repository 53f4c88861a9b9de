"""The largest axis-aligned square inside a set given by a margin function, and its
verification (the useful zone in joint space, the inscribed square in Cartesian space).

Method
------
Both squares are found by the same routine, :func:`_largest_square`, applied to a
*margin* function that is positive exactly on the set (joint space: the smallest of the
leg/rail cosines in their working modes and the relative λ margins; Cartesian space: the
distance of the joints to the zone's limits):

1. the margin is sampled on a coarse grid over a box that holds the set; the chessboard
   distance transform of the positive cells gives, at every cell, the half-side of the
   largest square centred there; the best cell (ties broken towards a reference point)
   starts the search;
2. the set's boundary is sampled finely (spacing ``δ``) in a band around that square, and
   the centre maximising the chessboard distance to the boundary samples is searched on
   shrinking local grids;
3. the half-side is reduced by ``δ`` (what the sampled boundary may be off by) and the
   square is **verified**: the margin is evaluated on its boundary at spacing ``δ/2`` and
   on an interior grid, and every sample must be positive by more than a local Lipschitz
   bound times half the spacing, the bound estimated from the differences of neighbouring
   samples with a safety factor of 2. ``verified`` is false otherwise.

The sampled boundary is within ``δ`` of the true one and the half-side is then shrunk by
``δ``, so the side found is at most ``4δ`` short of the largest square; ``δ`` is
``side / 4400`` of the coarse estimate, which keeps the stated tolerance under 0.1 % of
the side.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pkmcheck.arrays import FloatArray
from pkmcheck.errors import MachineError
from pkmcheck.zone.model import Square

MarginFunction = Callable[[FloatArray], FloatArray]

#: Samples per side of the coarse grids of step 1.
_COARSE_CELLS = 500
#: Boundary resolution δ relative to the coarse square's side (step 2).
_FINE_FRACTION = 1.0 / 4400.0
#: Samples per side of the boundary and interior checks of the verification (step 3).
_VERIFY_INTERIOR = 300
#: Fewest samples across the half-width of a fine boundary strip (step 2), which bounds
#: the strips' size whatever the square's size.
_BAND_SAMPLES = 128
#: Most cells a verification may hold at once (step 3): past it the set is not proven
#: (reported as unverified) rather than refined further. About 100 MB of temporaries.
_MAX_VERIFY_CELLS = 1 << 20


def _grid(lo: FloatArray, hi: FloatArray, n: int) -> tuple[FloatArray, FloatArray, float]:
    step = float(max(hi[0] - lo[0], hi[1] - lo[1]) / (n - 1))
    if not (math.isfinite(step) and step > 0):
        # Descriptions are checked for this (finite, bounded, distinct rails, λ room);
        # a mechanism that still leaves nothing to search is said so, not a trace.
        raise MachineError("", "the mechanism leaves no region to search for a useful zone")
    xs = lo[0] + step * np.arange(math.ceil((hi[0] - lo[0]) / step) + 1)
    ys = lo[1] + step * np.arange(math.ceil((hi[1] - lo[1]) / step) + 1)
    return xs, ys, step


def _chebyshev_clearance(centers: FloatArray, obstacles: FloatArray) -> FloatArray:
    """For each centre (C, 2), the chessboard distance to the nearest obstacle (K, 2)."""
    out = np.full(centers.shape[0], np.inf)
    if obstacles.shape[0] == 0:
        return out
    chunk = max(1, 4_000_000 // obstacles.shape[0])
    for i in range(0, centers.shape[0], chunk):  # chunks bound memory, not a per-point loop
        c = centers[i : i + chunk]
        d = np.maximum(
            np.abs(c[:, None, 0] - obstacles[None, :, 0]),
            np.abs(c[:, None, 1] - obstacles[None, :, 1]),
        )
        out[i : i + chunk] = d.min(axis=1)
    return out


def _coarse_square(
    margin: MarginFunction, lo: FloatArray, hi: FloatArray, reference: FloatArray
) -> tuple[FloatArray, float, float] | None:
    """Step 1 on a grid over ``[lo, hi]``: (centre, half-side, grid step), or None."""
    xs, ys, step = _grid(lo, hi, _COARSE_CELLS)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    inside = (margin(np.stack([gx.ravel(), gy.ravel()], axis=1)) > 0).reshape(gx.shape)
    if not inside.any():
        return None
    # Chessboard distance to the nearest outside cell (the box edge counts as outside),
    # i.e. the half-side of the largest square centred at each cell.
    padded = np.pad(inside, 1, constant_values=False)
    from scipy import ndimage  # lazy: scipy costs ~0.4 s of import at every CLI start

    clearance = ndimage.distance_transform_cdt(padded, metric="chessboard")[1:-1, 1:-1]
    best = clearance.max()
    cand = np.argwhere(clearance == best)
    cand_xy = np.stack([xs[cand[:, 0]], ys[cand[:, 1]]], axis=1)
    pick = int(np.argmin(np.hypot(*(cand_xy - reference).T)))
    return cand_xy[pick], (float(best) - 0.5) * step, step  # edges lie between cells


@dataclass(frozen=True)
class _Band:
    """How step 2 samples the set ``margin > 0`` within the box ``[lo, hi]``: strips of
    half-width ``band`` at spacing ``delta`` (mm in the set's coordinates)."""

    margin: MarginFunction
    lo: FloatArray
    hi: FloatArray
    band: float
    delta: float


def _band_boundary(strips: _Band, center: FloatArray, half: float) -> FloatArray:
    """Outside samples (spacing δ) next to an inside one, in four strips of half-width
    ``band`` along the sides of the square ``(center, half)``: the sampled boundary of
    the set where the largest square can touch it. Points outside ``[lo, hi]`` count as
    outside. Returns (K, 2)."""
    from scipy import ndimage  # lazy, as in _coarse_square

    margin, lo, hi = strips.margin, strips.lo, strips.hi
    band, delta = strips.band, strips.delta

    cx, cy = float(center[0]), float(center[1])
    along = np.arange(-half - band, half + band + delta, delta)
    across = np.arange(-band, band + delta, delta)
    found = []
    for horizontal, offset in ((True, -half), (True, half), (False, -half), (False, half)):
        if horizontal:
            gx, gy = np.meshgrid(cx + along, cy + offset + across, indexing="ij")
        else:
            gx, gy = np.meshgrid(cx + offset + across, cy + along, indexing="ij")
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        inside = (margin(pts) > 0).reshape(gx.shape)
        inside &= (gx >= lo[0]) & (gx <= hi[0]) & (gy >= lo[1]) & (gy <= hi[1])
        # Outside samples with an inside neighbour in the strip (the padding adds none).
        padded = np.pad(inside, 1, constant_values=False)
        grown = ndimage.binary_dilation(padded, structure=np.ones((3, 3), dtype=bool))[1:-1, 1:-1]
        edge = grown & ~inside
        found.append(np.stack([gx[edge], gy[edge]], axis=1))
    return np.concatenate(found)


@dataclass(frozen=True)
class _SquareSearch:
    square: Square
    verified: bool
    tolerance: float


def _largest_square(
    margin: MarginFunction,
    lo: FloatArray,
    hi: FloatArray,
    reference: FloatArray,
) -> _SquareSearch:
    """Largest axis-aligned square where ``margin > 0`` inside the box ``[lo, hi]``."""
    coarse = _coarse_square(margin, lo, hi, reference)
    if coarse is None:
        return _SquareSearch(Square((float(reference[0]), float(reference[1])), 0.0), False, 0.0)
    center, half, step = coarse
    # A second coarse pass on a box just around the first square: the first box may be
    # much larger than the square (an unbounded strip of feasible joints, clipped).
    local_lo = np.maximum(lo, center - half - 3 * step)
    local_hi = np.minimum(hi, center + half + 3 * step)
    refined = _coarse_square(margin, local_lo, local_hi, reference)
    if refined is not None and refined[1] >= half - step:
        center, half, step = refined
    # Step 2: fine boundary samples in a band around the current square, and the centre
    # searched on shrinking local grids (chessboard clearance to those samples). Where
    # the best square reaches the band's outer edge, beyond which nothing was sampled,
    # the band is laid again around it.
    band = 2.0 * step  # the coarse half-side is within one step of the fine one
    # δ follows the square, but never so fine next to the band that the strips' sample
    # count runs away (a sliver of a set: a square far smaller than the grid's step). The
    # strips then hold at most about (4400 + 2·_BAND_SAMPLES) × _BAND_SAMPLES samples, and
    # the tolerance reported (4δ) says what this costs in accuracy.
    delta = max(2.0 * half * _FINE_FRACTION, band / _BAND_SAMPLES, 1e-6)
    strips = _Band(margin, lo, hi, band, delta)
    for _ in range(4):
        center, half, capped = _fine_search(strips, center, half, reference)
        if not capped:
            break
    # Step 3: shrink by what the sampled boundary may be off by, then verify.
    half = max(half - delta, 0.0)
    square = Square((float(center[0]), float(center[1])), 2.0 * half)
    verified = _verify_square(margin, square, delta)
    # Sampled boundary off by ≤ δ, then shrunk by δ: half-side ≤ 2δ short, side ≤ 4δ.
    return _SquareSearch(square, verified, 4.0 * delta)


def _fine_search(
    strips: _Band, center: FloatArray, half: float, reference: FloatArray
) -> tuple[FloatArray, float, bool]:
    """One fine pass of step 2: (centre, half-side, whether the band edge capped it)."""
    obstacles = _band_boundary(strips, center, half)
    center0, reach = center.copy(), half + strips.band
    radius = strips.band
    capped = False
    for _ in range(6):
        offs = np.linspace(-radius, radius, 21)
        ox, oy = np.meshgrid(offs, offs, indexing="ij")
        centers = center + np.stack([ox.ravel(), oy.ravel()], axis=1)
        known = reach - np.max(np.abs(centers - center0), axis=1)
        sampled = _chebyshev_clearance(centers, obstacles)
        clear = np.minimum(sampled, known)
        top = clear.max()
        ties = np.flatnonzero(clear >= top - 1e-12)
        pick = int(ties[np.argmin(np.hypot(*(centers[ties] - reference).T))])
        center, half = centers[pick], float(top)
        capped = bool(known[pick] <= sampled[pick])
        radius /= 5.0
    return center, half, capped


def _verify_square(margin: MarginFunction, square: Square, delta: float) -> bool:
    """Verify ``margin > 0`` on the whole closed square; see :func:`_verify_box`."""
    if square.side <= 0:
        return False
    return _verify_box(margin, np.array(square.lower), np.array(square.upper), delta)


def _verify_box(margin: MarginFunction, lo: FloatArray, hi: FloatArray, delta: float) -> bool:
    """Verify ``margin > 0`` on the whole closed box ``[lo, hi]``, by adaptive cells.

    A Lipschitz constant ``K`` of the margin over the square is estimated from the
    differences of a dense grid of samples (doubled for safety). A cell of side ``h`` is
    proven when the smallest of its corner values exceeds ``K h / √2`` (no point of the
    cell is farther than ``h / √2`` from its nearest corner); failing cells are split in
    four, down to a side of ``δ / 1024`` and at most ``_MAX_VERIFY_CELLS`` cells (past
    either the box is reported unverified). The cells tile the closed box, boundary
    included.
    """
    size = hi - lo
    if np.any(size <= 0):
        return False
    tx = np.linspace(lo[0], hi[0], _VERIFY_INTERIOR)
    ty = np.linspace(lo[1], hi[1], _VERIFY_INTERIOR)
    gx, gy = np.meshgrid(tx, ty, indexing="ij")
    values = margin(np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(gx.shape)
    if not np.all(np.isfinite(values)) or values.min() <= 0:
        return False
    slope = max(
        float(np.abs(np.diff(values, axis=0)).max()) / float(tx[1] - tx[0]),
        float(np.abs(np.diff(values, axis=1)).max()) / float(ty[1] - ty[0]),
    )
    lipschitz = 2.0 * slope
    # Start from a grid covering the box: 64 cells across its smaller width, near-square
    # cells (rectangles where the box is a sliver, at most
    # _MAX_VERIFY_CELLS of them). No point of a w × h cell is
    # farther than hypot(w, h) / 2 from its nearest corner.
    nx = min(math.ceil(64 * size[0] / size.min() - 1e-9), _MAX_VERIFY_CELLS // 64)
    ny = min(math.ceil(64 * size[1] / size.min() - 1e-9), _MAX_VERIFY_CELLS // 64)
    cell = np.array([size[0] / nx, size[1] / ny])
    ci, cj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    lower = np.stack([lo[0] + ci.ravel() * cell[0], lo[1] + cj.ravel() * cell[1]], axis=1)
    floor = delta / 1024.0
    while lower.shape[0]:
        w, h = float(cell[0]), float(cell[1])
        corners = np.concatenate([lower, lower + [w, 0.0], lower + [0.0, h], lower + [w, h]])
        values = margin(corners).reshape(4, -1)
        if not np.all(np.isfinite(values)) or values.min() <= 0:
            return False
        failing = values.min(axis=0) <= lipschitz * math.hypot(w, h) / 2.0
        if not failing.any():
            return True
        if max(w, h) / 2.0 < floor or 4 * int(failing.sum()) > _MAX_VERIFY_CELLS:
            return False
        lower = lower[failing]
        cell = cell / 2.0
        w, h = float(cell[0]), float(cell[1])
        lower = np.concatenate([lower, lower + [w, 0.0], lower + [0.0, h], lower + [w, h]])
    return True

"""The region of valid shifts as a polygon: the zero contour of the fine margin field."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["inside", "polygon_area", "region_polygon"]

FloatArray = npt.NDArray[np.float64]


def polygon_area(poly: FloatArray) -> float:
    """Unsigned area of a closed polygon ``(M, 2)`` (shoelace), mm²."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def inside(poly: FloatArray, point: FloatArray) -> bool:
    """Whether ``point (2,)`` lies inside the closed polygon ``poly (M, 2)`` (even-odd rule)."""
    x, y = poly[:, 0], poly[:, 1]
    x2, y2 = np.roll(x, -1), np.roll(y, -1)
    px, py = float(point[0]), float(point[1])
    crosses = (y > py) != (y2 > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = x + (py - y) * (x2 - x) / (y2 - y)
    return bool(np.count_nonzero(crosses & (px < xs)) % 2 == 1)


def region_polygon(field: FloatArray, xs: FloatArray, ys: FloatArray,
                   point: FloatArray) -> tuple[FloatArray | None, float]:
    """The part of ``{field ≥ 0}`` that holds ``point``: its outer boundary (closed, first
    point repeated) and its area with its holes removed, mm².

    Parameters
    ----------
    field : (ny, nx)
        Margin of shifts at nodes ``(xs[j], ys[i])``, linearly interpolated between them.
    point : (2,)
        A shift in the region (the best one); the nearest piece is taken if the
        interpolated boundary leaves it just outside.
    """
    import contourpy  # a dependency of matplotlib, imported only here

    z = np.where(np.isfinite(field), field, -1.0e9)
    gen = contourpy.contour_generator(xs, ys, z, fill_type=contourpy.FillType.OuterOffset)
    filled: tuple[Any, ...] = gen.filled(0.0, np.inf)
    polys, offsets = filled[0], filled[1]
    best: tuple[FloatArray | None, float] = (None, 0.0)
    best_dist = np.inf
    for pts, off in zip(polys, offsets, strict=True):
        rings = [np.asarray(pts[off[k] : off[k + 1]], dtype=np.float64)
                 for k in range(len(off) - 1)]
        outer = rings[0]
        area = polygon_area(outer) - sum(polygon_area(r) for r in rings[1:])
        if inside(outer, point):
            return _closed(outer), area
        dist = float(np.min(np.hypot(outer[:, 0] - point[0], outer[:, 1] - point[1])))
        if dist < best_dist:
            best, best_dist = (_closed(outer), area), dist
    return best


def _closed(ring: FloatArray) -> FloatArray:
    if ring.shape[0] and not np.array_equal(ring[0], ring[-1]):
        return np.vstack([ring, ring[:1]])
    return ring

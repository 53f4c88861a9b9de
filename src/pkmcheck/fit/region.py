"""The region of valid shifts as a polygon: the zero contour of the fine margin field."""

from __future__ import annotations

from typing import Any

import numpy as np

from pkmcheck.arrays import FloatArray

__all__ = ["inside", "polygon_area", "region_polygon", "simplify_ring"]

#: Largest distance (mm) of a dropped contour vertex from the simplified boundary.
SIMPLIFY_MM = 0.02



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


def simplify_ring(ring: FloatArray, tolerance: float) -> FloatArray:
    """Ramer-Douglas-Peucker on an open polyline ``(M, 2)``: the vertices kept are such
    that every dropped one is within ``tolerance`` of the segment that replaces it."""
    n = ring.shape[0]
    if n <= 2:
        return ring
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = ring[i], ring[j]
        d = b - a
        seg = float(np.hypot(*d))
        pts = ring[i + 1 : j] - a
        if seg == 0.0:
            dist = np.hypot(pts[:, 0], pts[:, 1])
        else:
            dist = np.abs(pts[:, 0] * d[1] - pts[:, 1] * d[0]) / seg
        k = int(np.argmax(dist))
        if dist[k] > tolerance:
            m = i + 1 + k
            keep[m] = True
            stack.extend(((i, m), (m, j)))
    out: FloatArray = ring[keep]
    return out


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
    """The ring simplified (:data:`SIMPLIFY_MM`), its first point repeated last."""
    if ring.shape[0] and np.array_equal(ring[0], ring[-1]):
        ring = ring[:-1]
    if ring.shape[0] < 4:
        return np.vstack([ring, ring[:1]])
    # split at the vertex farthest from the first, simplify both halves
    far = int(np.argmax(np.hypot(*(ring - ring[0]).T)))
    a = simplify_ring(ring[: far + 1], SIMPLIFY_MM)
    b = simplify_ring(np.vstack([ring[far:], ring[:1]]), SIMPLIFY_MM)
    out: FloatArray = np.vstack([a[:-1], b])
    return out

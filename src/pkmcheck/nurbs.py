"""NURBS curves (G5.2/G5.3) as the rational Bézier pieces they are made of.

LinuxCNC's ``knot_vector_creator`` (``nurbs_additional_functions.cc``) gives a G5.2 block
of ``n + 1`` control points and order ``k`` the clamped uniform knot vector
``0 (k times), 1, 2, ..., n − k + 1, n − k + 2 (k times)``: ``n − k + 2`` spans of unit
length, the curve passing through the first and the last control point. On each span
the curve is a rational Bézier curve of degree ``k − 1``; its homogeneous control points
are the blossoms of the span (de Boor's algorithm on the homogeneous points
``(w x, w y, w)``, one step per degree for every span at once). A quadratic piece
(order 3, LinuxCNC's default) is raised to the rational cubic of the same curve
(degree elevation of the homogeneous points: the same point at every parameter), so
that every piece is a rational cubic, the form :mod:`pkmcheck.curves` certifies. The
Bézier parameter of piece ``j`` is the knot parameter ``u − j``: the pieces together
are the whole curve ``u ∈ [0, n − k + 2]``, exactly.

A rational Bézier curve with positive weights lies in the convex hull of its control
points, and so does each of its pieces, whose weights are positive combinations of
the block's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray

__all__ = ["BezierPieces", "knot_vector", "nurbs_pieces", "nurbs_points"]


@dataclass(frozen=True, eq=False)
class BezierPieces:
    """The rational cubic Bézier pieces of one NURBS curve.

    Attributes
    ----------
    points : (S, 4, 2) float64
        The control points of each piece, mm (the first of piece ``j + 1`` is the last
        of piece ``j``).
    weights : (S, 4) float64
        Their weights, positive.
    last : (S,) int64
        The index of the last block control point each piece depends on (piece ``j``
        depends on control points ``last − k + 1 .. last``).
    """

    points: FloatArray
    weights: FloatArray
    last: IntArray


def knot_vector(count: int, order: int) -> FloatArray:
    """LinuxCNC's knot vector for ``count`` control points of order ``order``, ``(count +
    order,)``: ``order`` zeros, ``1 .. count − order``, ``order`` times ``count − order + 1``."""
    n = count - 1
    i = np.arange(n + order + 1)
    return np.clip(i - order + 1, 0, n - order + 2).astype(np.float64)


def nurbs_pieces(points: FloatArray, weights: FloatArray, order: int) -> BezierPieces:
    """Decompose a NURBS curve into rational cubic Bézier pieces.

    Parameters
    ----------
    points : (n + 1, 2)
        Control points, mm.
    weights : (n + 1,)
        Their weights, positive.
    order : int
        3 or 4 (degree 2 or 3), at most ``n + 1``.

    Returns
    -------
    BezierPieces
        ``n − order + 2`` pieces, one per knot span.
    """
    count = points.shape[0]
    p = order - 1
    if not 3 <= order <= 4 or count < order:
        raise ValueError(f"order {order} with {count} control points")
    t = knot_vector(count, order)
    hom = np.concatenate([points * weights[:, None], weights[:, None]], axis=1)  # (n+1, 3)
    spans = np.arange(p, count)  # span I: [t_I, t_I+1], of unit length
    bez = np.empty((spans.size, p + 1, 3))
    for m in range(p + 1):
        # the blossom f(t_I (p − m times), t_I+1 (m times)) of every span, by de Boor
        xs = [t[spans]] * (p - m) + [t[spans + 1]] * m
        d = [hom[spans - p + i] for i in range(p + 1)]
        for r in range(1, p + 1):
            x = xs[r - 1][:, None]
            for i in range(p, r - 1, -1):
                ti = t[spans - p + i]
                tj = t[spans + i + 1 - r]
                alpha = (x - ti[:, None]) / (tj - ti)[:, None]
                d[i] = (1.0 - alpha) * d[i - 1] + alpha * d[i]
        bez[:, m] = d[p]
    if p == 2:  # degree elevation of the homogeneous quadratic to the cubic
        q0, q1, q2 = bez[:, 0], bez[:, 1], bez[:, 2]
        bez = np.stack([q0, (q0 + 2.0 * q1) / 3.0, (2.0 * q1 + q2) / 3.0, q2], axis=1)
    w = bez[:, :, 2]
    pts = bez[:, :, :2] / w[:, :, None]
    # the pieces' ends are the curve's points at the knots: the block's first and last
    # control points exactly at the curve's ends (clamped knots), joined piece to piece
    pts[0, 0] = points[0]
    pts[-1, 3] = points[-1]
    pts[1:, 0] = pts[:-1, 3]
    return BezierPieces(pts, w, spans.astype(np.int64))


def nurbs_points(points: FloatArray, weights: FloatArray, order: int, u: FloatArray
                 ) -> FloatArray:
    """Points of the NURBS curve at knot parameters ``u (K,)`` in ``[0, n − k + 2]``,
    ``(K, 2)`` mm, by the Cox-de Boor recursion of its definition (a reference for the
    pieces of :func:`nurbs_pieces`; half-open spans, the last one closed)."""
    count = points.shape[0]
    t = knot_vector(count, order)
    top = t[-1]
    nb = t.size - 1
    basis = ((t[None, :-1] <= u[:, None]) & (u[:, None] < t[None, 1:])).astype(np.float64)
    basis[u >= top, :] = 0.0
    last_span = int(np.flatnonzero(t[:-1] < top)[-1])
    basis[u >= top, last_span] = 1.0
    for k in range(2, order + 1):
        nb -= 1
        left = t[: nb]
        right = t[k - 1 : nb + k - 1]
        d1 = right - left
        d2 = t[k : nb + k] - t[1 : nb + 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(d1 > 0, (u[:, None] - left) / d1, 0.0)
            b = np.where(d2 > 0, (t[k : nb + k] - u[:, None]) / d2, 0.0)
        basis = a * basis[:, :nb] + b * basis[:, 1 : nb + 1]
    wb = basis * weights[None, :]
    out: FloatArray = (wb @ points) / wb.sum(axis=1)[:, None]
    return out

"""The Pareto front of a sweep: the designs no other beats on both the inscribed square's
side (larger is better) and the λ ratio over it (smaller is better)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import BoolArray

__all__ = ["pareto_front"]


def pareto_front(side: npt.ArrayLike, ratio: npt.ArrayLike) -> BoolArray:
    """Which points are non-dominated, maximizing ``side`` and minimizing ``ratio``.

    A point is dominated when another has a side at least as large and a ratio at least
    as small, one of the two strictly. Points with a NaN are neither on the front nor
    dominate any (designs without a useful zone). Equal points are all on the front or
    all off it.

    Parameters
    ----------
    side : (N,) array_like
        The inscribed square's side, mm.
    ratio : (N,) array_like
        ``max λ_2 / min λ_1`` over it.

    Returns
    -------
    (N,) ndarray of bool

    Notes
    -----
    O(N log N): the distinct points sorted by side (largest first), then ratio (smallest
    first); each is dominated exactly when one before it has a ratio at most its own
    (before it means a larger side, or the same side and a smaller ratio), that is when
    the running minimum of the ratios before it is at most its own.
    """
    s = np.asarray(side, dtype=np.float64).ravel()
    r = np.asarray(ratio, dtype=np.float64).ravel()
    if s.shape != r.shape:
        raise ValueError(f"side {s.shape} and ratio {r.shape} differ in shape")
    front = np.zeros(s.shape, dtype=bool)
    valid = np.isfinite(s) & np.isfinite(r)
    if not valid.any():
        return front
    points, inverse = np.unique(np.stack([s[valid], r[valid]], axis=1), axis=0,
                                return_inverse=True)
    order = np.lexsort((points[:, 1], -points[:, 0]))
    ranked = points[order, 1]
    before = np.concatenate([[np.inf], np.minimum.accumulate(ranked)[:-1]])
    unique_front = np.empty(points.shape[0], dtype=bool)
    unique_front[order] = ranked < before
    front[valid] = unique_front[inverse.ravel()]
    return front

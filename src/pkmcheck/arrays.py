"""The array types of the numeric core (numpy arrays of one dtype, any shape).

Shapes and units are stated where the arrays are used (``(N, 3)`` machine points, mm...).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = [
    "BoolArray",
    "FloatArray",
    "Int8Array",
    "Int16Array",
    "IntArray",
    "clipped",
    "indices",
    "linear_rows",
    "stored_rows",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
Int8Array = npt.NDArray[np.int8]
Int16Array = npt.NDArray[np.int16]


#: Up to this many points :func:`linear_rows` computes its rows at once (beyond, the
#: ``(K, n)`` temporaries cost more than the calls they save: 4.4 ms against 0.95 ms for
#: K = 5 and 65,536 points).
_OUTER_UP_TO = 4096


def linear_rows(w: FloatArray, pts: FloatArray, w0: FloatArray | None = None) -> FloatArray:
    """The linear functionals ``w (3, K)`` (plus ``w0 (K,)``) of points ``pts (n, 3)``,
    as ``(K, n)`` C-contiguous rows: ``out[k] = pts @ w[:, k] + w0[k]``.

    Three multiply-adds per row on the points' columns: with K ≤ 5 this is 3–6 times
    faster than the BLAS product ``w.T @ pts.T`` (measured on 65,536 points: 1.2 ms
    against 7.1 ms; OpenBLAS's threads cost more than they bring on such thin matrices).
    Up to :data:`_OUTER_UP_TO` points every row is computed at once by three outer
    products (numpy's per-call cost dominates there: 12 µs against 32 µs for K = 5 and
    18 points); each element is the same sum of the same products in the same order, so
    both give the same doubles.
    """
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    if pts.shape[0] <= _OUTER_UP_TO:
        every: FloatArray = np.multiply.outer(w[0], x)
        every += np.multiply.outer(w[1], y)
        every += np.multiply.outer(w[2], z)
        if w0 is not None:
            every += w0[:, None]
        return every
    out = np.empty((w.shape[1], pts.shape[0]))
    for k in range(w.shape[1]):
        row = out[k]
        np.multiply(x, w[0, k], out=row)
        row += y * w[1, k]
        row += z * w[2, k]
        if w0 is not None:
            row += w0[k]
    return out


def stored_rows(x: FloatArray) -> FloatArray:
    """The rows ``x`` holds: its first row alone when ``x`` is a broadcast view of one row
    (a column the interpreter keeps as one value, see :class:`~pkmcheck.gcode.motions.Motions`),
    else ``x``. A reduction over them costs one row, not ``N``."""
    return x[:1] if x.shape[0] and x.strides[0] == 0 else x


def clipped(x: FloatArray, lo: float, hi: float, out: FloatArray | None = None) -> FloatArray:
    """``x`` clipped to ``[lo, hi]`` elementwise (NaN stays NaN), into ``out`` if given
    (``out=x`` clips in place): ``np.clip``'s values, as two ufunc calls. ``np.clip``
    goes through a Python wrapper that costs more than the arithmetic on the small
    arrays of a short program, where the enclosures call it dozens of times."""
    res: FloatArray = np.minimum(np.maximum(x, lo, out=out), hi, out=out)
    return res


def indices(mask: BoolArray) -> IntArray:
    """Indices ``(k,)`` where the 1-D ``mask`` is true: ``np.flatnonzero``'s result without
    its Python wrappers (``ravel`` and ``nonzero``), which cost more than the search on
    the short masks of a small program, where the validation makes dozens of them."""
    out: IntArray = mask.nonzero()[0]
    return out

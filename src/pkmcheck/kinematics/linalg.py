"""Closed-form linear algebra on stacks of 2×2 matrices (no per-point SVD)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import FloatArray

__all__ = ["condition_number", "inverse_2x2", "singular_values_2x2"]



def singular_values_2x2(matrices: npt.ArrayLike) -> FloatArray:
    """Singular values of a stack of 2×2 matrices, ascending, in closed form.

    With ``S = ‖M‖_F²`` and ``D = det M``, the squared singular values are
    ``(S ± √(S² − 4D²)) / 2``. The smaller one is computed as
    ``2D² / (S + √(S² − 4D²))`` so that it keeps full relative accuracy near a singular
    matrix, where the difference form cancels.

    Parameters
    ----------
    matrices : (..., 2, 2) array_like

    Returns
    -------
    (..., 2) ndarray
        ``[σ_min, σ_max]`` for every matrix; NaN where the matrix has a NaN.
    """
    m = np.asarray(matrices, dtype=np.float64)
    a, b = m[..., 0, 0], m[..., 0, 1]
    c, d = m[..., 1, 0], m[..., 1, 1]
    with np.errstate(invalid="ignore", over="ignore"):  # inf entries (singular postures)
        return _singular_values(a, b, c, d)


def _singular_values(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> FloatArray:
    frob = a * a + b * b + c * c + d * d
    det = a * d - b * c
    # S² − 4D² = ((a−d)² + (b+c)²)((a+d)² + (b−c)²) ≥ 0: the factored form has no
    # cancellation and is never negative through rounding.
    disc = np.sqrt(((a - d) ** 2 + (b + c) ** 2) * ((a + d) ** 2 + (b - c) ** 2))
    big_sq = 0.5 * (frob + disc)
    with np.errstate(divide="ignore", invalid="ignore"):
        small_sq = np.where(big_sq > 0, det * det / big_sq, 0.0)
    return np.stack([np.sqrt(small_sq), np.sqrt(big_sq)], axis=-1)


def condition_number(matrices: npt.ArrayLike) -> FloatArray:
    """``κ = σ_max / σ_min`` of a stack of 2×2 matrices; ``inf`` for a singular one.

    Parameters
    ----------
    matrices : (..., 2, 2) array_like

    Returns
    -------
    (...) ndarray
    """
    sv = singular_values_2x2(matrices)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(sv[..., 0] > 0, sv[..., 1] / sv[..., 0], np.inf)


def inverse_2x2(matrices: npt.ArrayLike) -> FloatArray:
    """Inverse of a stack of 2×2 matrices by the adjugate; ``inf``/NaN where singular.

    Parameters
    ----------
    matrices : (..., 2, 2) array_like

    Returns
    -------
    (..., 2, 2) ndarray
    """
    m = np.asarray(matrices, dtype=np.float64)
    a, b = m[..., 0, 0], m[..., 0, 1]
    c, d = m[..., 1, 0], m[..., 1, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_det = 1.0 / (a * d - b * c)
    out = np.empty_like(m)
    out[..., 0, 0] = d * inv_det
    out[..., 0, 1] = -b * inv_det
    out[..., 1, 0] = -c * inv_det
    out[..., 1, 1] = a * inv_det
    return out

"""Interval helpers of the enclosures: ranges of ``x²``, ``|x|`` and affine maps, ``q``
of ``ν``, ``ρ`` of the functionals, the σ bounds of ``J⁻¹`` and the range of ``D``."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import FloatArray, IntArray, clipped
from pkmcheck.curves import Ranges, mul_range
from pkmcheck.validate.machine_numbers import Q_CLIP, Setup


def sq_range(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Range of ``x²`` for ``x ∈ [lo, hi]``."""
    a, b = lo * lo, hi * hi
    big = np.maximum(a, b)
    small = np.minimum(a, b)
    small[(lo <= 0) & (hi >= 0)] = 0.0
    return small, big


def abs_range(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Range of ``|x|`` for ``x ∈ [lo, hi]``."""
    al, ah = np.abs(lo), np.abs(hi)
    small = np.minimum(al, ah)
    small[(lo <= 0) & (hi >= 0)] = 0.0
    return small, np.maximum(al, ah)


def q_of_nu(nu: FloatArray, sigma: float) -> FloatArray:
    """``q = ν / (σ √(1 − ν²))`` of ``nu`` (any shape, dimensionless), clipped to ±1e50
    at and beyond ``|ν| = 1``.

    ``sigma`` is a working mode, ±1. At and beyond the reach the root is taken as
    ``1e-150`` (``1 − ν²`` floored at 1e-300: where it is positive it is at least
    ~1.1e-16, so the floor changes nothing else), so the quotient is ``sgn(ν) σ`` times
    at least 1e150, which the clip turns into ``sgn(ν) σ 1e50``; elsewhere the value is
    the plain quotient. (No masks and no ``np.errstate`` for a division by zero: this
    runs a dozen times per enclosure, on arrays small enough for numpy's per-call cost
    to dominate.)
    """
    q = nu / (sigma * np.sqrt(np.maximum(1.0 - nu * nu, 1e-300)))
    return clipped(q, -Q_CLIP, Q_CLIP, out=q)


def rho_of(st: Setup, i: int, nu: FloatArray, t: FloatArray) -> FloatArray:
    """``ρ_i = t_i − σ_i L_i √(1 − ν_i²)`` (ν clipped to the reach)."""
    if st.serial:
        return t
    out: FloatArray = t - float(st.modes[i] * st.lengths[i]) * np.sqrt(
        np.maximum(1.0 - nu * nu, 0.0)
    )
    return out


def lin_range(k: float, lo: FloatArray, hi: FloatArray, c: float) -> tuple[FloatArray, FloatArray]:
    """Range of ``k x + c`` for ``x ∈ [lo, hi]``."""
    a, b = k * lo + c, k * hi + c
    return np.minimum(a, b), np.maximum(a, b)


def take(x: npt.NDArray[Any], m: IntArray | None) -> npt.NDArray[Any]:
    return x if m is None else x[..., m]


def sigma_bounds(
    s_lo: FloatArray, s_hi: FloatArray, dd_lo: FloatArray, dd_hi: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Bounds of ``σ_max²`` and ``σ_min²`` of ``J⁻¹`` over the box ``[S] × [D]``.

    ``σ_max² = (S + √(S² − 4D²))/2`` grows with ``S`` and falls with ``D²``;
    ``σ_min² = 2D²/(S + √(S² − 4D²))`` does the opposite: corners of the ``(S, D²)`` box
    bound both; off the feasible corner (``S_lo < 2√D²_hi``) ``σ_min² ≤ σ_min σ_max = |D|``.
    """
    d2_lo, d2_hi = sq_range(dd_lo, dd_hi)
    disc_l = np.sqrt(np.maximum(s_lo * s_lo - 4.0 * d2_hi, 0.0))
    disc_h = np.sqrt(np.maximum(s_hi * s_hi - 4.0 * d2_lo, 0.0))
    big_lo = 0.5 * (s_lo + disc_l)
    big_hi = 0.5 * (s_hi + disc_h)
    small_lo = 2.0 * d2_lo / (s_hi + disc_h)
    small_hi = np.where(
        s_lo * s_lo >= 4.0 * d2_hi, 2.0 * d2_hi / np.maximum(s_lo + disc_l, 1e-300), np.sqrt(d2_hi)
    )
    return big_lo, big_hi, small_lo, small_hi


def d_range(
    st: Setup, q1l: FloatArray, q1h: FloatArray, q2l: FloatArray, q2h: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Range of ``D = s12 (1 + q1 q2) + c12 (q2 − q1)`` over a q box (bilinear: corners)."""
    c1 = st.s12 * (1.0 + q1l * q2l) + st.c12 * (q2l - q1l)
    c2 = st.s12 * (1.0 + q1l * q2h) + st.c12 * (q2h - q1l)
    c3 = st.s12 * (1.0 + q1h * q2l) + st.c12 * (q2l - q1h)
    c4 = st.s12 * (1.0 + q1h * q2h) + st.c12 * (q2h - q1h)
    return (
        np.minimum(np.minimum(c1, c2), np.minimum(c3, c4)),
        np.maximum(np.maximum(c1, c2), np.maximum(c3, c4)),
    )


def dq_range(
    rg: Ranges, i: int, nu_sq: tuple[FloatArray, FloatArray], sig: float
) -> tuple[FloatArray, FloatArray]:
    """Range of ``q_i' = σ ν' (1 − ν²)^−3/2`` over the pieces (clipped where ``|ν| → 1``;
    used only where :attr:`Pieces.mv_ok`, where it is not clipped); ``nu_sq`` is the
    range of ``ν_i²``."""
    a_l, a_h = nu_sq
    with np.errstate(divide="ignore"):
        k_lo = np.minimum(np.maximum(1.0 - a_l, 0.0) ** -1.5, Q_CLIP)
        k_hi = np.minimum(np.maximum(1.0 - a_h, 0.0) ** -1.5, Q_CLIP)
    return mul_range(
        rg.d_lo[i], rg.d_hi[i], sig * np.minimum(k_lo, k_hi), sig * np.maximum(k_lo, k_hi)
    )

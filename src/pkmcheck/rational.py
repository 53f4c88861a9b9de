"""Rational cubic Bézier curves (the pieces of G5.2/G5.3 NURBS): points, derivatives and
certified enclosures of linear functionals over parameter intervals.

A rational cubic is ``M(s) = A(s)/W(s)`` with ``A = Σ w_k B_k(s) P_k`` and
``W = Σ w_k B_k(s)``, weights ``w_k > 0``. A linear functional ``f = M·v + v_0`` is then
``F/W`` with ``F = Σ w_k f(P_k) B_k``, and

    f' = (F'W − FW') / W²,      f'' = (G'W − 2GW') / W³   with  G = F'W − FW'.

Each is a ratio ``N/D`` of polynomials whose denominator is a power of ``W``. On an
interval ``[t0, t1]`` write both in the Bernstein basis of that interval (of one degree):
``N/D = Σ D_j b_j (N_j/D_j) / Σ D_j b_j`` is a weighted mean of the ratios ``N_j/D_j``
whenever every ``D_j > 0``, so it lies between the least and the greatest of them. The
``D_j`` are positive: ``W``'s Bernstein coefficients on a sub-interval are convex
combinations of the positive weights, and a product of polynomials with positive
Bernstein coefficients has positive Bernstein coefficients. These bounds converge to
the ranges as the intervals shrink (linearly); ``f``'s and ``f'``'s are intersected with
the mean-value forms around the midpoint, which converge quadratically. A denominator
coefficient that rounding leaves non-positive (weights more than about 1e12 apart)
makes the bound infinite: the piece is then split, never accepted on it.

Rounding: the polynomials are formed in the power basis of ``s`` (degree at most 9,
coefficients of the size of the values times small binomials) and shifted to the
interval, a fixed sequence of under two hundred operations per value: relative error
below 1e-13, well inside the decision band of :mod:`pkmcheck.validate` for values of
the size the margins take.
"""

from __future__ import annotations

import functools
from math import comb

import numpy as np

from pkmcheck.arrays import FloatArray

__all__ = [
    "rational_derivatives",
    "rational_points",
    "rational_ranges",
    "rational_speed_bounds",
]

Controls = tuple[FloatArray, FloatArray, FloatArray, FloatArray]
Coeffs = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


def _bern(c: Coeffs, u: FloatArray) -> FloatArray:
    v = 1.0 - u
    out: FloatArray = v * v * v * c[0] + 3.0 * u * v * (v * c[1] + u * c[2]) + u * u * u * c[3]
    return out


def _bern_der(c: Coeffs, u: FloatArray) -> FloatArray:
    v = 1.0 - u
    out: FloatArray = 3.0 * (v * v * (c[1] - c[0]) + 2.0 * u * v * (c[2] - c[1])
                             + u * u * (c[3] - c[2]))
    return out


def _weighted(ctrl: Controls, w: FloatArray) -> Coeffs:
    """The homogeneous control points ``w_k P_k``, each ``(K, 3)``."""
    return (ctrl[0] * w[:, :1], ctrl[1] * w[:, 1:2], ctrl[2] * w[:, 2:3], ctrl[3] * w[:, 3:4])


def _wcoef(w: FloatArray) -> Coeffs:
    return (w[:, 0], w[:, 1], w[:, 2], w[:, 3])


def rational_points(ctrl: Controls, w: FloatArray, s: FloatArray) -> FloatArray:
    """Points of rational cubic Bézier curves, ``(K, 3)`` mm: control points ``ctrl``
    (four ``(K, 3)``), weights ``w (K, 4)``, parameters ``s (K,)``."""
    u = s[:, None]
    num = _bern(_weighted(ctrl, w), u)
    out: FloatArray = num / _bern(_wcoef(w), s)[:, None]
    return out


def rational_derivatives(ctrl: Controls, w: FloatArray, s: FloatArray) -> FloatArray:
    """``dM/ds`` of rational cubic Bézier curves at ``s``, ``(K, 3)`` mm:
    ``(A' − M W')/W``."""
    u = s[:, None]
    hom = _weighted(ctrl, w)
    wc = _wcoef(w)
    den = _bern(wc, s)[:, None]
    point = _bern(hom, u) / den
    out: FloatArray = (_bern_der(hom, u) - point * _bern_der(wc, s)[:, None]) / den
    return out


# --- polynomials in the power basis, coefficients along the last axis ---------------------

def _power(c: Coeffs) -> FloatArray:
    """Power-basis coefficients ``(..., 4)`` of the cubic with Bernstein coefficients ``c``."""
    c0, c1, c2, c3 = c
    return np.stack([c0, 3.0 * (c1 - c0), 3.0 * (c0 - 2.0 * c1 + c2),
                     c3 - 3.0 * c2 + 3.0 * c1 - c0], axis=-1)


def _mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """The product of two polynomials (broadcast over the leading axes)."""
    na, nb = a.shape[-1], b.shape[-1]
    shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1]) + (na + nb - 1,)
    out = np.zeros(shape)
    for i in range(na):
        out[..., i : i + nb] += a[..., i : i + 1] * b
    return out


def _der(a: FloatArray) -> FloatArray:
    n = a.shape[-1]
    if n == 1:
        return np.zeros(a.shape)
    out: FloatArray = a[..., 1:] * np.arange(1, n, dtype=np.float64)
    return out


def _pad(a: FloatArray, n: int) -> FloatArray:
    """``a`` as a polynomial of ``n`` coefficients (degree ``n − 1``)."""
    if a.shape[-1] == n:
        return a
    out = np.zeros(a.shape[:-1] + (n,))
    out[..., : a.shape[-1]] = a
    return out


@functools.cache
def _to_bernstein(n: int) -> FloatArray:
    """The matrix taking power coefficients of ``u ∈ [0, 1]`` (degree ``n``) to Bernstein
    ones: ``β_k = Σ_{j ≤ k} C(k, j)/C(n, j) b_j``."""
    m = np.zeros((n + 1, n + 1))
    for k in range(n + 1):
        for j in range(k + 1):
            m[k, j] = comb(k, j) / comb(n, j)
    return m


def _on_interval(a: FloatArray, t0: FloatArray, t1: FloatArray) -> FloatArray:
    """Bernstein coefficients on ``[t0, t1]`` of polynomials ``a (..., n, d + 1)`` (one
    interval per column ``n``)."""
    d = a.shape[-1] - 1
    b = a.copy()
    # Taylor shift to t0 (synthetic division, d passes)
    for k in range(d):
        for i in range(d - 1, k - 1, -1):
            b[..., i] += t0 * b[..., i + 1]
    h = t1 - t0
    hp = np.ones_like(h)
    for j in range(1, d + 1):
        hp = hp * h
        b[..., j] *= hp
    out: FloatArray = b @ _to_bernstein(d).T
    return out


def _ratio_hull(num: FloatArray, den: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Least and greatest ``num_j/den_j`` (Bernstein coefficients along the last axis);
    infinite where a denominator coefficient is not positive."""
    ok = (den > 0.0).all(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = num / den
    lo: FloatArray = np.where(ok, r.min(axis=-1), -np.inf)
    hi: FloatArray = np.where(ok, r.max(axis=-1), np.inf)
    return lo, hi


def _spread(h: FloatArray, dmax: FloatArray) -> FloatArray:
    """``h · dmax``, the mean-value form's half-width: 0 on a piece of no width even where
    the derivative bound is infinite (a point's range is its value)."""
    out: FloatArray = np.where(h > 0.0, h * dmax, 0.0)
    return out


def rational_ranges(c: Coeffs, w: FloatArray, t0: FloatArray, t1: FloatArray, second: bool
                    ) -> tuple[FloatArray, ...]:
    """Enclosures of ``f = F/W`` (a linear functional of rational cubics), ``f'`` and
    ``f''`` over ``[t0, t1]``, and ``f`` at the ends and the midpoint.

    Parameters
    ----------
    c : four (K, n)
        The functional's values at the four control points of each piece's curve.
    w : (n, 4)
        The curves' weights, positive.
    t0, t1 : (n,)
        The pieces, ``0 ≤ t0 ≤ t1 ≤ 1``.
    second
        Also enclose ``f''`` (zeros otherwise).

    Returns
    -------
    tuple
        ``lo, hi, d_lo, d_hi, d2_lo, d2_hi, v0, v1, fm``, each ``(K, n)``, in the
        functional's unit (per unit of ``s``, per unit of ``s²``).
    """
    wc = _wcoef(w)
    hom = (c[0] * wc[0], c[1] * wc[1], c[2] * wc[2], c[3] * wc[3])
    F = _power(hom)  # (K, n, 4)
    W = _power(wc)  # (n, 4)
    Wd = _der(W)
    G = (_mul(_der(F), W) - _mul(F, Wd))[..., :5]  # degree ≤ 4: the s⁵ terms cancel
    W2 = _mul(W, W)  # degree 6
    tl, th = t0[None, :], t1[None, :]
    v0 = _bern(hom, tl) / _bern(wc, t0)
    v1 = _bern(hom, th) / _bern(wc, t1)
    sm = 0.5 * (t0 + t1)
    h = 0.5 * (t1 - t0)
    fm = _bern(hom, sm[None, :]) / _bern(wc, sm)
    lo, hi = _ratio_hull(_on_interval(F, t0, t1), _on_interval(W, t0, t1)[None])
    d_lo, d_hi = _ratio_hull(_on_interval(_pad(G, 7), t0, t1), _on_interval(W2, t0, t1)[None])
    if second:
        G2 = _mul(_der(G), W) - 2.0 * _mul(G, Wd)  # degree ≤ 6
        W3 = _mul(W2, W)  # degree 9
        d2_lo, d2_hi = _ratio_hull(_on_interval(_pad(G2, 10), t0, t1),
                                   _on_interval(W3, t0, t1)[None])
        # f' by the mean-value form too
        em = (_bern_der(hom, sm[None, :]) - fm * _bern_der(wc, sm)) / _bern(wc, sm)
        hd = _spread(h, np.maximum(np.abs(d2_lo), np.abs(d2_hi)))
        d_lo = np.maximum(d_lo, em - hd)
        d_hi = np.minimum(d_hi, em + hd)
    else:
        d2_lo = d2_hi = np.zeros(v0.shape)
    hd = _spread(h, np.maximum(np.abs(d_lo), np.abs(d_hi)))
    lo = np.maximum(lo, fm - hd)
    hi = np.minimum(hi, fm + hd)
    # the end values belong to the range: keep them inside it despite rounding
    lo = np.minimum(lo, np.minimum(v0, v1))
    hi = np.maximum(hi, np.maximum(v0, v1))
    return lo, hi, d_lo, d_hi, d2_lo, d2_hi, v0, v1, fm


def rational_speed_bounds(ctrl: Controls, w: FloatArray, s0: FloatArray, s1: FloatArray
                          ) -> tuple[FloatArray, FloatArray]:
    """Bounds of ``|dM/ds|`` over pieces ``[s0, s1]`` of rational cubics, each ``(K,)`` mm:
    ``|M'(m)| ∓ h·max|M''|`` (the norm is 1-Lipschitz), ``max|M''|`` from the coordinates'
    enclosures of :func:`rational_ranges`; the lower bound never below 0. A relative 1e-12
    widening covers the rounding of the midpoint speed."""
    coords = tuple(np.stack([p[:, a] for a in range(3)]) for p in ctrl)
    rg = rational_ranges((coords[0], coords[1], coords[2], coords[3]), w, s0, s1, True)
    top = np.sqrt((np.maximum(np.abs(rg[4]), np.abs(rg[5])) ** 2).sum(axis=0))
    sm = 0.5 * (s0 + s1)
    h = 0.5 * (s1 - s0)
    mid = np.sqrt((rational_derivatives(ctrl, w, sm) ** 2).sum(1))
    lo: FloatArray = np.maximum(mid * (1.0 - 1e-12) - h * top * (1.0 + 1e-12), 0.0)
    hi: FloatArray = mid * (1.0 + 1e-12) + h * top * (1.0 + 1e-12)
    return lo, hi


def rational_most_speed(ctrl: Controls, w: FloatArray) -> FloatArray:
    """An upper bound of ``|dM/ds|`` over whole rational cubics, ``(K,)`` mm: the norm of
    the coordinates' derivative enclosures on ``[0, 1]``."""
    k = w.shape[0]
    coords = tuple(np.stack([p[:, a] for a in range(3)]) for p in ctrl)
    rg = rational_ranges((coords[0], coords[1], coords[2], coords[3]), w, np.zeros(k),
                         np.ones(k), False)
    out: FloatArray = np.sqrt((np.maximum(np.abs(rg[2]), np.abs(rg[3])) ** 2).sum(axis=0))
    return out * (1.0 + 1e-12)

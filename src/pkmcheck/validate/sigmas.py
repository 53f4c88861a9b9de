"""The enclosures of ``σ_max²``, ``σ_min²`` of ``J⁻¹`` (the λ checks) and of the
parallel singularity."""

from __future__ import annotations

import numpy as np

from pkmcheck.arrays import FloatArray, clipped
from pkmcheck.checks import PARALLEL_THRESHOLD
from pkmcheck.curves import mul_range
from pkmcheck.validate.intervals import d_range, lin_range, sigma_bounds, sq_range
from pkmcheck.validate.layout import PARALLEL
from pkmcheck.validate.pieces import Pieces

Sig = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


def sigmas(
    pc: Pieces,
    qbox: list[tuple[FloatArray, FloatArray]],
    mid: FloatArray | None,
) -> tuple[Sig, FloatArray, FloatArray]:
    """Bounds of ``σ_max²`` and ``σ_min²`` of ``J⁻¹`` from ``S`` and ``D`` over the q box,
    sharpened by the mean-value forms along the path where ``mid`` (the functionals at
    the pieces' midpoints) is given and :attr:`Pieces.mv_ok`. Returns them and the range
    of ``D``."""
    st = pc.pb.st
    (q1l, q1h), (q2l, q2h) = qbox
    a1l, a1h = sq_range(q1l, q1h)
    a2l, a2h = sq_range(q2l, q2h)
    s_lo, s_hi = 2.0 + a1l + a2l, 2.0 + a1h + a2h
    dd_lo, dd_hi = d_range(st, q1l, q1h, q2l, q2h)
    if mid is not None:
        # Mean-value forms along the path (refinement rounds): the q box holds points off
        # the path, which matters where the path runs along a level set of D (e.g. along
        # a singular curve); f(mid) ± h·max|f'| with f' from the chain rule does not.
        ok = pc.mv_ok
        dq = pc.dq
        h = 0.5 * (pc.s1 - pc.s0)
        qm = pc.q_mid
        # S' = 2 q1 q1' + 2 q2 q2'
        t1 = mul_range(2.0 * q1l, 2.0 * q1h, *dq[0])
        t2 = mul_range(2.0 * q2l, 2.0 * q2h, *dq[1])
        sd = np.maximum(np.abs(t1[0] + t2[0]), np.abs(t1[1] + t2[1]))
        sm = 2.0 + qm[0] ** 2 + qm[1] ** 2
        s_lo = np.where(ok, np.maximum(s_lo, sm - h * sd), s_lo)
        s_hi = np.where(ok, np.minimum(s_hi, sm + h * sd), s_hi)
        # D' = (s12 q2 − c12) q1' + (s12 q1 + c12) q2'
        e1 = mul_range(*lin_range(st.s12, q2l, q2h, -st.c12), *dq[0])
        e2 = mul_range(*lin_range(st.s12, q1l, q1h, st.c12), *dq[1])
        ddd = np.maximum(np.abs(e1[0] + e2[0]), np.abs(e1[1] + e2[1]))
        dm = st.s12 * (1.0 + qm[0] * qm[1]) + st.c12 * (qm[1] - qm[0])
        dd_lo = np.where(ok, np.maximum(dd_lo, dm - h * ddd), dd_lo)
        dd_hi = np.where(ok, np.minimum(dd_hi, dm + h * ddd), dd_hi)
    return sigma_bounds(s_lo, s_hi, dd_lo, dd_hi), dd_lo, dd_hi


def sigmas_bounded(pc: Pieces, td: tuple[FloatArray, FloatArray], sig: Sig) -> Sig:
    """``σ_max²``, ``σ_min²`` bounds sharpened by a form in bounded variables only.

    With ``x = β_1²``, ``y = β_2²`` (``1 − ν_i²``, in [0, 1]) and ``e = δ²`` (in [0, 1]),
    ``S = 1/x + 1/y`` and ``D² = e/(x y)``, so with ``R = √((x + y)² − 4 e x y)``::

        1/σ_max² = λ_1² = 2 x y / (x + y + R)   (increasing in x, y and e)
        σ_min² = 1/λ_2² = 2 e / (x + y + R)       (decreasing in x and y, increasing in e)

    (the signs of the partial derivatives follow from ``e ≤ 1``). Unlike ``S`` and ``D``,
    which blow up as a leg nears its reach limit (``x → 0``), these stay finite and
    correlated there, so pieces next to the reach limit are decided.
    """
    big_lo, big_hi, small_lo, small_hi = sig
    (x_lo, x_hi), (y_lo, y_hi) = pc.beta_sq
    e_lo, e_hi = sq_range(clipped(td[0], -1.0, 1.0), clipped(td[1], -1.0, 1.0))

    def denom(x: FloatArray, y: FloatArray, e: FloatArray) -> FloatArray:
        out: FloatArray = x + y + np.sqrt(np.maximum((x + y) ** 2 - 4.0 * e * x * y, 0.0))
        return out

    with np.errstate(divide="ignore", invalid="ignore"):
        l1_lo = 2.0 * x_lo * y_lo / denom(x_lo, y_lo, e_lo)
        l1_hi = 2.0 * x_hi * y_hi / denom(x_hi, y_hi, e_hi)
        sm_lo = 2.0 * e_lo / denom(x_hi, y_hi, e_lo)
        sm_hi = 2.0 * e_hi / denom(x_lo, y_lo, e_hi)
        big_lo = np.fmax(big_lo, 1.0 / l1_hi)
        big_hi = np.fmin(big_hi, 1.0 / l1_lo)
    small_lo = np.fmax(small_lo, sm_lo)
    small_hi = np.fmin(small_hi, sm_hi)
    return big_lo, big_hi, small_lo, small_hi


def parallel_margin(
    pc: Pieces,
    qbox: list[tuple[FloatArray, FloatArray]],
    mid: FloatArray | None,
    dd_lo: FloatArray,
    dd_hi: FloatArray,
    g_lo: FloatArray,
    g_hi: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """The parallel-singularity margin ``τ δ − δ_min`` (row :data:`PARALLEL`); returns the range of
    ``τ δ``."""
    st, rg = pc.pb.st, pc.rg
    if st.serial:
        g_lo[PARALLEL] = g_hi[PARALLEL] = 1.0 - PARALLEL_THRESHOLD
        one = np.ones(pc.s0.shape[0])
        return one, one
    # τ δ = τ σ_1 σ_2 |β_1| |β_2| D,  |β_i| = √(1 − ν_i²)
    (x_lo, x_hi), (y_lo, y_hi) = pc.beta_sq
    bb_lo, bb_hi = np.sqrt(x_lo * y_lo), np.sqrt(x_hi * y_hi)
    sgn = st.tau * st.modes[0] * st.modes[1]
    dl, dh = (dd_lo, dd_hi) if sgn > 0 else (-dd_hi, -dd_lo)
    td_lo, td_hi = mul_range(bb_lo, bb_hi, dl, dh)
    # and in bounded variables: δ = s12 (β1 β2 + ν1 ν2) + c12 (β1 ν2 − ν1 β2), signed β_i
    beta = pc.signed_beta
    nu = [(rg.lo[i], rg.hi[i]) for i in range(2)]
    bb = mul_range(*beta[0], *beta[1])
    nn = mul_range(*nu[0], *nu[1])
    bn = mul_range(*beta[0], *nu[1])
    nb = mul_range(*nu[0], *beta[1])
    s_l, s_h = lin_range(st.s12, bb[0] + nn[0], bb[1] + nn[1], 0.0)
    c_l, c_h = lin_range(st.c12, bn[0] - nb[1], bn[1] - nb[0], 0.0)
    nat_l, nat_h = lin_range(st.tau, s_l + c_l, s_h + c_h, 0.0)
    td_lo, td_hi = np.maximum(td_lo, nat_l), np.minimum(td_hi, nat_h)
    if mid is not None:
        dm, dmax = _delta_mean_value(pc, qbox, mid)
        h = 0.5 * (pc.s1 - pc.s0)
        ok = pc.mv_ok
        td_lo = np.where(ok, np.maximum(td_lo, st.tau * dm - h * dmax), td_lo)
        td_hi = np.where(ok, np.minimum(td_hi, st.tau * dm + h * dmax), td_hi)
    g_lo[PARALLEL], g_hi[PARALLEL] = td_lo - PARALLEL_THRESHOLD, td_hi - PARALLEL_THRESHOLD
    return td_lo, td_hi


def _delta_mean_value(
    pc: Pieces, qbox: list[tuple[FloatArray, FloatArray]], mid: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``δ`` at the midpoints and a bound of ``|δ'|`` over the pieces.

    ``δ = s12 (β1 β2 + ν1 ν2) + c12 (β1 ν2 − ν1 β2)`` with signed ``β_i`` and
    ``β_i' = −q_i ν_i'``.
    """
    st, rg = pc.pb.st, pc.rg
    n = pc.s0.shape[0]
    beta = pc.signed_beta
    dbeta = []
    for i in range(2):
        nd = mul_range(*qbox[i], rg.d_lo[i], rg.d_hi[i])
        dbeta.append((-nd[1], -nd[0]))
    nu = [(rg.lo[i], rg.hi[i]) for i in range(2)]
    nud = [(rg.d_lo[i], rg.d_hi[i]) for i in range(2)]
    terms_s = [
        mul_range(*dbeta[0], *beta[1]),
        mul_range(*beta[0], *dbeta[1]),
        mul_range(*nud[0], *nu[1]),
        mul_range(*nu[0], *nud[1]),
    ]
    terms_c = [
        mul_range(*dbeta[0], *nu[1]),
        mul_range(*beta[0], *nud[1]),
        mul_range(*nud[0], *beta[1]),
        mul_range(*nu[0], *dbeta[1]),
    ]
    lo_s = terms_s[0][0] + terms_s[1][0] + terms_s[2][0] + terms_s[3][0]
    hi_s = terms_s[0][1] + terms_s[1][1] + terms_s[2][1] + terms_s[3][1]
    lo_c = terms_c[0][0] + terms_c[1][0] - terms_c[2][1] - terms_c[3][1]
    hi_c = terms_c[0][1] + terms_c[1][1] - terms_c[2][0] - terms_c[3][0]
    d_l, d_h = mul_range(lo_s, hi_s, np.full(n, st.s12), np.full(n, st.s12))
    e_l, e_h = mul_range(lo_c, hi_c, np.full(n, st.c12), np.full(n, st.c12))
    dmax = np.maximum(np.abs(d_l + e_l), np.abs(d_h + e_h))
    bm = [float(st.modes[i]) * np.sqrt(np.maximum(1.0 - mid[i] ** 2, 0.0)) for i in range(2)]
    delta_m = st.s12 * (bm[0] * bm[1] + mid[0] * mid[1]) + st.c12 * (
        bm[0] * mid[1] - mid[0] * bm[1]
    )
    return delta_m, dmax

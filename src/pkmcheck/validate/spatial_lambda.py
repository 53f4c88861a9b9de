"""The Orthoglide's λ worst values on straight motions where λ is proven monotone along
the stretch, in place of the branch and bound of :mod:`pkmcheck.validate.spatial_search`.

On a line ``P(s) = W + s·V`` (base frame) the rows of ``M(s) = J⁻¹(P(s))`` are
``m_i = u_i + σ_i n_i / r_i`` with ``n_i(s)`` affine and ``r_i = √(L_i² − |n_i|²)``, so
``M' = dM/ds`` has the rows ``σ_i (n_i' / r_i + n_i (n_i·n_i') / r_i³)``. λ_1 = 1/σ_max
and λ_3 = 1/σ_min of ``M``; ``μ = σ²`` are the roots of the characteristic polynomial
of ``G = MᵀM``,

    q(μ, s) = μ³ − c_2 μ² + c_1 μ − c_0,  c_2 = ‖M‖_F²,  c_1 = ‖cof M‖_F²,  c_0 = det(M)²

(Cauchy–Binet: ``c_1``, the sum of ``G``'s principal 2×2 minors, is the sum of the
squares of ``M``'s 2×2 minors). Let ``I`` enclose the extreme root ``μ_1`` (least) or
``μ_3`` (greatest) over the stretch (Weyl's inequality around the box of ``M``'s entries,
as :meth:`~pkmcheck.mechanisms.orthoglide.OrthoglideMechanism.box_bounds`). Where
``∂q/∂μ = 3μ² − 2c_2 μ + c_1 > 0`` over ``I`` and the stretch (it is
``(μ_1 − μ_2)(μ_1 − μ_3)`` or ``(μ_3 − μ_1)(μ_3 − μ_2)`` at those roots), ``q(·, s)``
has that root alone in ``I``, and it is differentiable in ``s`` with
``dμ/ds = −∂_s q / ∂_μ q``, of the sign of

    c_2' μ² − c_1' μ + c_0'.

Where the interval evaluation of that expression over ``I`` and the stretch excludes 0,
``σ_min`` (``σ_max``) is strictly monotone along the stretch, so the margin's least value
is at one of its ends, exactly: the value reported is the enclosure at that end (the one
the branch and bound reads at its points), and its lower bound too. The other stretches
are left to the branch and bound.

``∂q/∂μ`` is evaluated in its centred form in ``μ`` (around the middle of ``I``), the
others in their natural forms over the boxes of ``M`` and ``M'``. The interval
evaluation rounds to nearest, as the enclosures do; a decision is taken only
with a margin of :data:`_ROUNDING` of the magnitudes of the terms, far above the
rounding of a few dozen operations (10⁻¹⁴ of them).
"""

from __future__ import annotations

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.mechanisms.base import product_range, square_range
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism, singular_values
from pkmcheck.validate.pave import Records
from pkmcheck.validate.spatial_enclose import SpatialRun, enclose_lambda
from pkmcheck.validate.spatial_lines import LineWorsts, lambda_lines

__all__ = ["lambda_ends", "monotone_ends", "monotone_pieces"]

#: The relative margin of the decisions (of the magnitudes of the terms summed).
_ROUNDING = 1e-9
#: Weyl's radius is widened by this much of the centre matrix's Frobenius norm: LAPACK's
#: singular values are accurate to a few units of 2⁻⁵³ of it.
_SVD_MARGIN = 1e-12

Interval = tuple[FloatArray, FloatArray]


def _add(x: Interval, y: Interval) -> Interval:
    return x[0] + y[0], x[1] + y[1]


def _sub(x: Interval, y: Interval) -> Interval:
    return x[0] - y[1], x[1] - y[0]


def _mul(x: Interval, y: Interval) -> Interval:
    return product_range(x[0], x[1], y[0], y[1])


def _magnitude(x: Interval) -> FloatArray:
    out: FloatArray = np.maximum(np.abs(x[0]), np.abs(x[1]))
    return out


#: Per leg, over a piece: ``n_i``'s components, ``n_i' = dn_i/ds``'s and ``n_i·n_i'``,
#: as intervals (``(K, 3)``, ``(K, 3)``, ``(K, 1)``).
LegRanges = tuple[Interval, Interval, Interval]


def _line_legs(mech: OrthoglideMechanism, w: FloatArray, v: FloatArray, a: FloatArray,
               b: FloatArray) -> list[LegRanges]:
    """:data:`LegRanges` over ``s ∈ [a, b]`` on the lines ``W + s·V`` (``w``, ``v``
    ``(K, 3)``, base-frame mm): ``n_i`` affine (exact ranges), ``n_i' = Π_i V`` constant,
    ``n_i·n_i'`` affine (its ends')."""
    out: list[LegRanges] = []
    c, h = 0.5 * (a + b), 0.5 * (b - a)
    for i in range(3):  # the three legs, each over every stretch
        u = mech.rail_directions[i]
        proj = np.eye(3) - np.outer(u, u)
        n1 = v @ proj
        nc = (w + c[:, None] * v - mech.rail_origins[i]) @ proj
        nr = h[:, None] * np.abs(n1)
        n0 = (w - mech.rail_origins[i]) @ proj
        dot0, dot1 = np.einsum("kj,kj->k", n0, n1), np.einsum("kj,kj->k", n1, n1)
        da, db = dot0 + a * dot1, dot0 + b * dot1
        out.append(((nc - nr, nc + nr), (n1, n1),
                    (np.minimum(da, db)[:, None], np.maximum(da, db)[:, None])))
    return out


def _box_legs(mech: OrthoglideMechanism, p_lo: FloatArray, p_hi: FloatArray,
              d_lo: FloatArray, d_hi: FloatArray) -> list[LegRanges]:
    """:data:`LegRanges` over pieces of any curve whose points lie in the boxes
    ``[p_lo, p_hi]`` and their ``s``-derivatives in ``[d_lo, d_hi]`` (each ``(K, 3)``,
    base-frame mm and mm per unit of ``s``): ``n_i = Π_i (P − O_i)`` and
    ``n_i' = Π_i P'`` affine (exact ranges over the boxes), ``n_i·n_i'`` by interval
    products."""
    out: list[LegRanges] = []
    mid, half = 0.5 * (p_lo + p_hi), 0.5 * (p_hi - p_lo)
    dmid, dhalf = 0.5 * (d_lo + d_hi), 0.5 * (d_hi - d_lo)
    for i in range(3):  # the three legs, each over every piece
        u = mech.rail_directions[i]
        proj = np.eye(3) - np.outer(u, u)
        nc, nr = (mid - mech.rail_origins[i]) @ proj, half @ np.abs(proj)
        ec, er = dmid @ proj, dhalf @ np.abs(proj)
        n, n1 = (nc - nr, nc + nr), (ec - er, ec + er)
        dot = _mul((n[0][:, 0], n[1][:, 0]), (n1[0][:, 0], n1[1][:, 0]))
        for j in (1, 2):
            dot = _add(dot, _mul((n[0][:, j], n[1][:, j]), (n1[0][:, j], n1[1][:, j])))
        out.append((n, n1, (dot[0][:, None], dot[1][:, None])))
    return out


def _rows(mech: OrthoglideMechanism, legs: list[LegRanges]
          ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, BoolArray]:
    """Enclosures of ``M = J⁻¹`` and ``M' = dM/ds`` ``(K, 3, 3)`` (lo, hi of each; ``M'``
    per unit of ``s``) from each leg's :data:`LegRanges`, and where every ``r_i`` is
    bounded away from 0."""
    k = legs[0][0][0].shape[0]
    m_lo, m_hi = np.empty((k, 3, 3)), np.empty((k, 3, 3))
    d_lo, d_hi = np.empty((k, 3, 3)), np.empty((k, 3, 3))
    ok = np.ones(k, dtype=bool)
    for i, (n, n1, dot) in enumerate(legs):  # the three legs
        u = mech.rail_directions[i]
        sq_lo, sq_hi = square_range(*n)
        ll = mech.leg_lengths[i] ** 2
        r_lo = np.sqrt(np.maximum(0.0, ll - sq_hi.sum(axis=1)))[:, None]
        r_hi = np.sqrt(np.maximum(0.0, ll - sq_lo.sum(axis=1)))[:, None]
        ok &= r_lo[:, 0] > 0.0
        sig = mech.working_modes[i]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv_r = (1.0 / r_hi, 1.0 / r_lo)
            q = _mul(n, inv_r)  # n_i / r_i
            inv_r3 = (inv_r[0] ** 3, inv_r[1] ** 3)
            e = _add(_mul(n1, inv_r), _mul(_mul(n, dot), inv_r3))
        if sig > 0:
            m_lo[:, i], m_hi[:, i] = u + q[0], u + q[1]
            d_lo[:, i], d_hi[:, i] = e
        else:
            m_lo[:, i], m_hi[:, i] = u - q[1], u - q[0]
            d_lo[:, i], d_hi[:, i] = -e[1], -e[0]
    ok &= np.isfinite(m_lo).all(axis=(1, 2)) & np.isfinite(m_hi).all(axis=(1, 2))
    ok &= np.isfinite(d_lo).all(axis=(1, 2)) & np.isfinite(d_hi).all(axis=(1, 2))
    return m_lo, m_hi, d_lo, d_hi, ok


def monotone_ends(mech: OrthoglideMechanism, w: FloatArray, v: FloatArray, a: FloatArray,
                  b: FloatArray, greatest: BoolArray) -> tuple[BoolArray, BoolArray]:
    """Where ``σ_max`` (``greatest``) or ``σ_min`` of ``J⁻¹`` is proven strictly monotone
    along pieces ``[a, b]`` of the lines ``W + s·V``, and whether it increases.

    Parameters
    ----------
    mech
        The Orthoglide.
    w, v : (K, 3)
        The lines' points at ``s = 0`` and their ``s``-derivatives, base-frame mm; every
        leg reaches every point of each piece
        (:func:`~pkmcheck.validate.spatial_lines.within_reach`).
    a, b : (K,)
        The pieces, ``a < b``.
    greatest : (K,) bool
        ``σ_max`` (λ_1's row), else ``σ_min`` (λ_3's).

    Returns
    -------
    monotone, increasing : (K,) bool
        Proven strictly monotone; and then increasing in ``s`` (else decreasing).
    """
    return _monotone(*_rows(mech, _line_legs(mech, w, v, a, b)), greatest)


def monotone_pieces(mech: OrthoglideMechanism, p_lo: FloatArray, p_hi: FloatArray,
                    d_lo: FloatArray, d_hi: FloatArray, greatest: BoolArray
                    ) -> tuple[BoolArray, BoolArray]:
    """:func:`monotone_ends` over pieces of any curve, from the boxes of their points
    ``[p_lo, p_hi]`` and of their ``s``-derivatives ``[d_lo, d_hi]`` (each ``(K, 3)``,
    base-frame mm and mm per unit of ``s``): ``(K,)`` each."""
    return _monotone(*_rows(mech, _box_legs(mech, p_lo, p_hi, d_lo, d_hi)), greatest)


def _monotone(m_lo: FloatArray, m_hi: FloatArray, d_lo: FloatArray, d_hi: FloatArray,
              ok: BoolArray, greatest: BoolArray) -> tuple[BoolArray, BoolArray]:
    """:func:`monotone_ends`' decision from the enclosures of ``M`` and ``M'``
    ``(K, 3, 3)`` over the pieces (:func:`_rows`)."""
    m, d = (m_lo, m_hi), (d_lo, d_hi)
    zero = np.zeros(ok.size)

    def at(x: Interval, i: int, j: int) -> Interval:
        return x[0][:, i, j], x[1][:, i, j]

    c2, c2d = (zero, zero), (zero, zero)
    c1, c1d = (zero, zero), (zero, zero)
    det_d = (zero, zero)
    cof0: list[Interval] = []
    with np.errstate(invalid="ignore", over="ignore"):
        for i in range(3):  # the nine entries: whole columns each
            i1, i2 = (i + 1) % 3, (i + 2) % 3
            for j in range(3):
                j1, j2 = (j + 1) % 3, (j + 2) % 3
                mij, dij = at(m, i, j), at(d, i, j)
                c2 = _add(c2, square_range(*mij))
                c2d = _add(c2d, _mul(mij, dij))
                # the cofactor of (i, j) (cyclic indices carry its sign) and its derivative
                a11, a22, a12, a21 = at(m, i1, j1), at(m, i2, j2), at(m, i1, j2), at(m, i2, j1)
                cof = _sub(_mul(a11, a22), _mul(a12, a21))
                cofd = _sub(_add(_mul(at(d, i1, j1), a22), _mul(a11, at(d, i2, j2))),
                            _add(_mul(at(d, i1, j2), a21), _mul(a12, at(d, i2, j1))))
                c1 = _add(c1, square_range(*cof))
                c1d = _add(c1d, _mul(cof, cofd))
                det_d = _add(det_d, _mul(dij, cof))
                if i == 0:
                    cof0.append(cof)
        det = (zero, zero)
        for j in range(3):
            det = _add(det, _mul(at(m, 0, j), cof0[j]))
        c2d = (2.0 * c2d[0], 2.0 * c2d[1])
        c1d = (2.0 * c1d[0], 2.0 * c1d[1])
        c0d = _mul((2.0 * det[0], 2.0 * det[1]), det_d)
        # the root's enclosure over the piece: Weyl around the box's centre matrix
        centre = 0.5 * (m_lo + m_hi)
        spread = np.sqrt(np.sum((0.5 * (m_hi - m_lo)) ** 2, axis=(1, 2)))
        spread = spread + _SVD_MARGIN * np.sqrt(np.sum(centre * centre, axis=(1, 2)))
    sv = np.full((ok.size, 3), np.nan)
    fin = indices(ok)
    if fin.size:
        sv[fin] = singular_values(centre[fin])
    sigma = np.where(greatest, sv[:, 0], sv[:, 2])
    s_lo, s_hi = np.maximum(sigma - spread, 0.0), sigma + spread
    mu = (s_lo * s_lo, s_hi * s_hi)
    mu2 = (mu[0] * mu[0], mu[1] * mu[1])
    with np.errstate(invalid="ignore", over="ignore"):
        # ∂q/∂μ = 3μ² − 2 c_2 μ + c_1 > 0: the root alone in the enclosure. Its centred
        # form in μ (∂²q/∂μ² = 6μ − 2 c_2 nearly vanishes where the three σ meet, which
        # the natural form's two terms in μ would not see)
        mu_c = 0.5 * (mu[0] + mu[1])
        rad = np.maximum(mu[1] - mu_c, mu_c - mu[0])
        at_c = _add(_sub((3.0 * mu_c * mu_c,) * 2, _mul((2.0 * c2[0], 2.0 * c2[1]),
                                                        (mu_c, mu_c))), c1)
        curve = _magnitude(_sub((6.0 * mu[0], 6.0 * mu[1]), (2.0 * c2[0], 2.0 * c2[1])))
        dq = (at_c[0] - curve * rad, at_c[1] + curve * rad)
        dq_mag = 3.0 * mu2[1] + 2.0 * _magnitude(c2) * mu[1] + _magnitude(c1)
        # the sign of dμ/ds: c_2' μ² − c_1' μ + c_0'
        slope = _add(_sub(_mul(c2d, mu2), _mul(c1d, mu)), c0d)
        slope_mag = _magnitude(c2d) * mu2[1] + _magnitude(c1d) * mu[1] + _magnitude(c0d)
        simple = dq[0] > _ROUNDING * dq_mag
        up = slope[0] > _ROUNDING * slope_mag
        down = slope[1] < -_ROUNDING * slope_mag
    monotone: BoolArray = ok & np.isfinite(sigma) & simple & (up | down)
    increasing: BoolArray = monotone & up
    return monotone, increasing


def lambda_ends(sp: SpatialRun, rec: Records, todo: IntArray) -> LineWorsts:
    """The λ stretches of ``todo`` on straight motions wholly within reach of an
    Orthoglide whose ``σ_max`` (λ_1's row) or ``σ_min`` (λ_3's) is proven monotone along
    the stretch (:func:`monotone_ends`): the worst value at the end where the margin is
    least, attained and exact (its bound the same value)."""
    empty = np.zeros(0)
    none = LineWorsts(np.zeros(0, np.int64), empty, empty, empty)
    mech = sp.mech
    if not isinstance(mech, OrthoglideMechanism) or todo.size == 0:
        return none
    lines = lambda_lines(sp, mech, rec, todo)
    cand, w, v, a, b, greatest = lines.at, lines.w, lines.v, lines.a, lines.b, lines.least
    if cand.size == 0:
        return none
    mono, up = monotone_ends(mech, w, v, a, b, greatest)
    sel = indices(mono)
    cand, a, b, greatest, up = cand[sel], a[sel], b[sel], greatest[sel], up[sel]
    # λ_1's margin falls as σ_max rises, λ_3's rises with σ_min: the least margin is at
    # the end where σ_max is greatest or σ_min least
    s_w = np.where(up == greatest, b, a)
    # the enclosure at that end, λ's rows alone (the same bits as all the rows')
    _, lam = enclose_lambda(sp, mech, rec.motion[cand], s_w, s_w)
    value = lam[(~greatest).astype(np.int64), np.arange(cand.size)]
    return LineWorsts(cand, s_w, value, value)

"""Enclosures of every margin and quantity over pieces of motions (see the package docstring).

Sections: interval helpers; the problem (functionals along the curves, critical points of
ρ along lines); the enclosure of the legs (reach, serial singularity, ρ, joint speed), of
Z, of ``S``, ``D`` and λ, of the parallel singularity; point values for the report.

Where a C compiler was there at install time, ``_enclose.c`` computes :func:`enclose` and
:func:`point_values` piece by piece in one pass, with the same expressions in the same
order of operations (the first enclosure of an 18-motion program took 0.01 ms instead of
0.5 ms: the numpy functions pay numpy's per-call cost a few hundred times per
enclosure). The numpy functions here are the reference and the fallback; the tests
compare the two on every enclosure the validations of the corpus make and on random
machines.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, clipped, indices
from pkmcheck.curves import Curves, Family, Ranges, family_ranges, mul_range
from pkmcheck.validate.layout import (
    LAMBDA_MAX,
    LAMBDA_MIN,
    MV_REACH,
    N_QTY,
    N_SUB,
    PARALLEL,
    REACH,
    RHO_HI,
    RHO_LO,
    SERIAL,
    SPEED,
    Z_HI,
    Z_LO,
    layout,
    setup_params,
)
from pkmcheck.validate.setup import (
    PARALLEL_THRESHOLD,
    Q_CLIP,
    SERIAL_THRESHOLD,
    Setup,
    functionals,
)


def _compiled_functions() -> tuple[Any, Any, Any]:
    """The compiled :func:`enclose`, :func:`point_values` and fast-pass block
    (``_enclose.c``), built at install time where a C compiler and Python's headers are;
    else None, and the numpy functions compute them."""
    try:
        from pkmcheck.validate import _enclose
    except ImportError:  # pragma: no cover - depends on the install
        return None, None, None
    return _enclose.enclose, _enclose.point_values, _enclose.fast_block


#: The compiled enclosure and point values, or None (the tests set them to None to run
#: the numpy functions); the fast pass's block is :data:`fastpass._compiled_block`.
_compiled, _compiled_points, compiled_fast_block = _compiled_functions()
#: ``flags`` of the compiled enclosure (``_enclose.c``'s ``FLAG_POINTS``, ``FLAG_MV``):
#: point values; the refinement's mean-value forms.
_POINTS, _MV = 1, 2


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


@dataclass(frozen=True, eq=False)
class Problem:
    """Everything the enclosures need, for N motions."""

    st: Setup
    curves: Curves
    fam: Family  # rows ν_1, ν_2, t_1, t_2, z
    #: (N,) ``F / min |M'(s)|`` over the motion, 1/min: the most ``s`` advances per minute
    #: (``F / ℓ`` but on spiral arcs; 0 for zero-length or feedless moves)
    feed_over_len: FloatArray
    crit: FloatArray  # (2, N) s* of ρ_i along lines (NaN if none)
    feed: FloatArray  # (N,) F, mm/min
    #: (N,) arcs whose radius changes: their path speed along ``s`` is not constant
    spiral: BoolArray

    @cached_property
    def any_spline(self) -> bool:
        """Whether any motion is a spline: the compiled enclosures know lines and arcs
        only, so a problem with splines is enclosed by the numpy functions (the
        reference the compiled ones are held to)."""
        return self.curves.spline is not None and bool(self.curves.spline.any())

    @cached_property
    def any_spiral(self) -> bool:
        """Whether any motion is a spiral (asked by every enclosure)."""
        return bool(self.spiral.any())

    @cached_property
    def packed(
        self,
    ) -> tuple[FloatArray, FloatArray, npt.NDArray[np.uint8], FloatArray, FloatArray]:
        """The arrays of the compiled enclosure, made once per problem: the family's
        ``a, b, p, q`` ``(4, 5, N)``; the curves' ``φ_0, Δ, r_0, dr`` ``(4, N)``; ``is_arc``
        as bytes; ``crit`` ``(2, N)``; the machine's numbers and the thresholds, in the
        order of ``_enclose.c``'s ``P_*``."""
        st, c, f = self.st, self.curves, self.fam
        # the family as it was built (no copy: on a large program it is most of the
        # problem's memory); the curves' four columns are a small copy
        fam = f.rows if f.rows is not None else np.stack([f.a, f.b, f.p, f.q])
        arcs = np.ascontiguousarray(np.stack([c.phi0, c.sweep, c.r0, c.dr]), dtype=np.float64)
        params = setup_params(st)
        return (
            np.ascontiguousarray(fam, dtype=np.float64),
            arcs,
            np.ascontiguousarray(c.is_arc).view(np.uint8),
            np.ascontiguousarray(self.crit, dtype=np.float64),
            params,
        )


def make_problem(st: Setup, curves: Curves, feeds: FloatArray) -> Problem:
    w, w0 = functionals(st)
    fam = Family.of(curves, w, w0)
    spiral = curves.spiral
    least = curves.length
    if spiral.any():
        n = len(curves)
        least = np.where(spiral, curves.least_tangent_norms(None, np.zeros(n), np.ones(n)), least)
    fol = _feed_over_least(feeds, least, curves.length)
    crit = np.full((2, len(curves)), np.nan)
    if not st.serial:
        tp = fam.b[2:4]  # t'
        nu0, nup = fam.a[0:2], fam.b[0:2]
        lp = np.hypot(fam.b[2], st.lengths[0] * fam.b[0])  # table-plane length
        with np.errstate(divide="ignore", invalid="ignore"):
            # n* / L = −σ sgn(t' n') |t'| / ℓ_P  (closed-form critical point of ρ_i)
            nstar = -st.modes[:, None] * np.sign(tp * nup) * np.abs(tp) / lp[None, :]
            s_star = (nstar - nu0) / nup
        ok = (~curves.is_arc)[None, :] & (nup != 0) & (lp[None, :] > 0) & np.isfinite(s_star)
        ok &= (s_star > 0.0) & (s_star < 1.0)
        crit = np.where(ok, s_star, np.nan)
    return Problem(st, curves, fam, fol, crit, feeds, spiral)


def rho_of(st: Setup, i: int, nu: FloatArray, t: FloatArray) -> FloatArray:
    """``ρ_i = t_i − σ_i L_i √(1 − ν_i²)`` (ν clipped to the reach)."""
    if st.serial:
        return t
    out: FloatArray = t - float(st.modes[i] * st.lengths[i]) * np.sqrt(
        np.maximum(1.0 - nu * nu, 0.0)
    )
    return out


def _lin(k: float, lo: FloatArray, hi: FloatArray, c: float) -> tuple[FloatArray, FloatArray]:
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


@dataclass(frozen=True, eq=False)
class _Pieces:
    """The pieces one call of :func:`enclose` examines, and what every section shares."""

    pb: Problem
    m: IntArray | None
    s0: FloatArray
    s1: FloatArray
    rg: Ranges
    arc: IntArray  # pieces on arcs
    points: bool
    #: ``(n,)``: both legs stay at least :data:`MV_REACH` inside their reach
    #: (``1 − ν_i² ≥ 1e-12``) on the piece, so the mean-value forms' derivative bounds
    #: (∝ ``(1 − ν²)^−3/2``) are finite and true, and the midpoint is a point of the
    #: mechanism. Elsewhere only the natural forms are used.
    mv_ok: BoolArray
    #: The functionals at the pieces' midpoints, ``(K, n)``, in refinement rounds (the
    #: mean-value forms); ``None`` otherwise.
    mid: FloatArray | None = None
    #: ``(n,)`` a lower bound of ``F / |M'|`` over each piece, 1/min, where it differs
    #: from the upper bound the joint speeds' lower margins use (splines, whose path
    #: speed varies): the margins' upper bounds use it, so that a piece is proven
    #: violating at the slowest advance it may have. ``None``: the same.
    fol_lo: FloatArray | None = None

    @cached_property
    def feeds(self) -> FloatArray:
        """``(n,)`` the feed of each piece's motion, mm/min (the speed along the path)."""
        return take(self.pb.feed, self.m)

    @cached_property
    def nu_sq(self) -> list[tuple[FloatArray, FloatArray]]:
        """Range of ``ν_i²`` of each leg (:func:`sq_range`), computed once: the reach,
        the σ bounds, the parallel singularity and the derivative of ``q`` use it."""
        return [sq_range(self.rg.lo[i], self.rg.hi[i]) for i in range(2)]

    @cached_property
    def beta_sq(self) -> list[tuple[FloatArray, FloatArray]]:
        """Range of ``β_i² = 1 − ν_i²`` of each leg, clipped to [0, 1] (the reach),
        computed once."""
        return [(np.maximum(1.0 - h, 0.0), clipped(1.0 - lo, 0.0, 1.0)) for lo, h in self.nu_sq]

    @cached_property
    def signed_beta(self) -> list[tuple[FloatArray, FloatArray]]:
        """Ranges of the signed ``β_i = σ_i √(1 − ν_i²)`` (ν clipped to the reach),
        computed once."""
        out = []
        for i, (b2l, b2h) in enumerate(self.beta_sq):
            b_l, b_h = np.sqrt(b2l), np.sqrt(b2h)
            out.append((b_l, b_h) if self.pb.st.modes[i] > 0 else (-b_h, -b_l))
        return out

    @cached_property
    def dq(self) -> list[tuple[FloatArray, FloatArray]]:
        """:func:`_dq_range` of each leg (the joint speeds' and σ's mean-value forms use
        it), computed once."""
        return [
            _dq_range(self.rg, i, self.nu_sq[i], float(self.pb.st.modes[i])) for i in range(2)
        ]

    @cached_property
    def q_mid(self) -> list[FloatArray]:
        """``q_i`` of each leg at the pieces' midpoints (needs :attr:`mid`), computed once."""
        assert self.mid is not None
        return [q_of_nu(self.mid[i], float(self.pb.st.modes[i])) for i in range(2)]


def enclose(
    pb: Problem,
    m: IntArray | None,
    s0: FloatArray,
    s1: FloatArray,
    *,
    points: bool = False,
    first: bool = False,
    speeds: bool = True,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Enclosures of every margin and quantity over pieces ``[s0, s1]`` of motions ``m``.

    ``m = None`` means one piece per motion, in order (the first round: no gathering).
    ``points=True`` promises ``s0 == s1`` (point values): the mean-value forms, which
    add nothing at zero width, are skipped. ``first=True`` (whole motions, first round)
    skips the mean-value forms of ``S``, ``D`` and ``δ`` for speed: they only sharpen
    enclosures, which matters on the small pieces of later rounds. ``speeds=False`` (the
    summary's searches, which need the quantities and the reach only) leaves the joint
    and Z speed margins (rows :data:`~pkmcheck.validate.layout.SPEED`) NaN.

    Returns
    -------
    g_lo, g_hi : (layout().n_sub, n)
        Margin enclosures (≥ 0 is valid), rows as :mod:`pkmcheck.checks` numbers them:
        the built-in checks' (the C kernel's), then those of checks added at run time
        (their ``bound``, numpy only).
    q_lo, q_hi : (5, n)
        Enclosures of ρ_1, ρ_2, ρ_3 (mm), λ_1, λ_2.
    """
    g_lo, g_hi, q_lo, q_hi = _builtin(pb, m, s0, s1, points, first, speeds)
    extra = layout().extra
    if not extra:
        return g_lo, g_hi, q_lo, q_hi
    lo, hi = [g_lo], [g_hi]
    for check in extra:
        assert check.bound is not None  # checks.registered refuses a check without one
        b_lo, b_hi = check.bound(pb, m, s0, s1)
        lo.append(np.asarray(b_lo, dtype=np.float64).reshape(len(check.margins), -1))
        hi.append(np.asarray(b_hi, dtype=np.float64).reshape(len(check.margins), -1))
    return np.concatenate(lo), np.concatenate(hi), q_lo, q_hi


def _builtin(
    pb: Problem,
    m: IntArray | None,
    s0: FloatArray,
    s1: FloatArray,
    points: bool,
    first: bool,
    speeds: bool,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`enclose` of the built-in checks' rows: compiled where the C kernel is and
    the problem has no spline, else the numpy functions below."""
    n = s0.shape[0]
    mv = m is not None and not pb.st.serial and n > 0 and not points and not first
    if _compiled is not None and not pb.any_spline:
        fol_c = _feed_over_len(pb, m, s0, s1) if speeds else None
        out = np.empty((2 * N_SUB + 2 * N_QTY, n))
        fam, arcs, is_arc, crit, params = pb.packed
        _compiled(
            fam,
            arcs,
            is_arc,
            crit,
            None if m is None else np.ascontiguousarray(m, dtype=np.int64),
            np.ascontiguousarray(s0, dtype=np.float64),
            np.ascontiguousarray(s1, dtype=np.float64),
            None if fol_c is None else np.ascontiguousarray(fol_c, dtype=np.float64),
            params,
            (_POINTS if points else 0) | (_MV if mv else 0),
            out,
        )
        q0 = 2 * N_SUB
        return out[:N_SUB], out[N_SUB:q0], out[q0 : q0 + N_QTY], out[q0 + N_QTY :]
    rg = family_ranges(pb.fam, pb.curves, m, s0, s1, second=mv and speeds)
    arc = indices(take(pb.curves.is_arc, m))
    inner = np.minimum(1.0 - rg.lo[0] ** 2, 1.0 - rg.hi[0] ** 2)
    inner = np.minimum(inner, np.minimum(1.0 - rg.lo[1] ** 2, 1.0 - rg.hi[1] ** 2))
    mid: FloatArray | None = None
    mid_der: FloatArray | None = None
    if mv:
        mid, mid_der = pb.fam.values(pb.curves, m, 0.5 * (s0 + s1))  # type: ignore[arg-type]
    fol = _feed_over_len(pb, m, s0, s1) if speeds else None
    fol_lo = _spline_feed_lower(pb, m, s0, s1, fol) if fol is not None else None
    pc = _Pieces(pb, m, s0, s1, rg, arc, points, inner >= MV_REACH, mid, fol_lo)
    g_lo = np.empty((N_SUB, n))
    g_hi = np.empty((N_SUB, n))
    q_lo = np.empty((N_QTY, n))
    q_hi = np.empty((N_QTY, n))
    qbox = [_leg(pc, i, fol, mid, mid_der, g_lo, g_hi, q_lo, q_hi) for i in range(2)]
    _z(pc, fol, g_lo, g_hi, q_lo, q_hi)
    sig, dd_lo, dd_hi = _sigmas(pc, qbox, mid)
    td = _parallel(pc, qbox, mid, dd_lo, dd_hi, g_lo, g_hi)
    if not pb.st.serial:
        sig = _sigmas_bounded(pc, td, sig)
    big_lo, big_hi, small_lo, small_hi = sig
    lam_min, lam_max = pb.st.lam_bounds
    # λ_1 = 1/σ_max > λ_min ⟺ 1 − λ_min² σ_max² > 0;  λ_2 = 1/σ_min < λ_max ⟺
    # λ_max² σ_min² − 1 > 0. Both are O(1) near the bound whatever the bounds are.
    g_lo[LAMBDA_MIN] = 1.0 - (lam_min * lam_min) * big_hi
    g_hi[LAMBDA_MIN] = 1.0 - (lam_min * lam_min) * big_lo
    g_lo[LAMBDA_MAX] = (lam_max * lam_max) * small_lo - 1.0
    g_hi[LAMBDA_MAX] = (lam_max * lam_max) * small_hi - 1.0
    with np.errstate(divide="ignore"):
        q_lo[3], q_hi[3] = 1.0 / np.sqrt(big_hi), 1.0 / np.sqrt(big_lo)
        q_lo[4], q_hi[4] = 1.0 / np.sqrt(small_hi), 1.0 / np.sqrt(small_lo)
    return g_lo, g_hi, q_lo, q_hi


def _feed_over_len(pb: Problem, m: IntArray | None, s0: FloatArray, s1: FloatArray
                   ) -> FloatArray:
    """``F / min |M'(s)|`` over each piece, 1/min: a joint's speed is at most
    ``|dρ/ds|`` times it. On a spiral arc ``|M'|`` changes with the radius: the least over
    the piece, so that the bound tightens as the pieces shrink."""
    fol = take(pb.feed_over_len, m)
    if not pb.any_spiral or m is None:
        return fol
    k = indices(pb.spiral[m])
    if k.size:
        mk = m[k]
        least = pb.curves.least_tangent_norms(mk, s0[k], s1[k])
        fol[k] = _feed_over_least(pb.feed[mk], least, pb.curves.length[mk])
    return fol


def _spline_feed_lower(pb: Problem, m: IntArray | None, s0: FloatArray, s1: FloatArray,
                       fol: FloatArray) -> FloatArray | None:
    """``F / max |M'|`` over the pieces, 1/min, on splines (``fol`` elsewhere); ``None``
    without splines. ``max |M'| ≤ |M'(mid)| + h·max|M''|`` (:meth:`Curves.most_speeds`)."""
    if not pb.any_spline:
        return None
    mm = np.arange(len(pb.curves)) if m is None else m
    k = indices(pb.curves.is_spline[mm])
    out = fol.copy()
    if k.size:
        most = pb.curves.most_speeds(mm[k], s0[k], s1[k])
        with np.errstate(divide="ignore", invalid="ignore"):
            out[k] = np.where(most > 0, pb.feed[mm[k]] / most, 0.0)
    return out


#: The least path speed a bound may divide by, mm: a spline's lower bound of ``|M'|`` is 0
#: on a piece where it cannot prove more (a wide piece, a cusp), and the joint speed is
#: then unbounded, not zero (``F`` / this is finite, so that margins stay numbers).
_LEAST_SPEED = 1e-200


def _feed_over_least(feed: FloatArray, least: FloatArray, length: FloatArray) -> FloatArray:
    """``F / least |M'|``, 1/min: 0 for a motion of no length (no speed), and for a lower
    bound of 0 on a motion that has a length, ``F / 1e-200`` (its joints' speed bound
    is then as good as infinite and the piece is split, never accepted)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        out: FloatArray = np.where(
            least > 0, feed / least, np.where(length > 0, feed / _LEAST_SPEED, 0.0))
    return out


def _leg(
    pc: _Pieces,
    i: int,
    fol: FloatArray | None,
    mid: FloatArray | None,
    mid_der: FloatArray | None,
    g_lo: FloatArray,
    g_hi: FloatArray,
    q_lo: FloatArray,
    q_hi: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Reach, serial singularity, joint limits and joint speed of leg ``i`` (rows filled in
    place; the speed's NaN without ``fol``, the pieces' ``F / ℓ``); returns the leg's
    ``q`` range."""
    st, rg = pc.pb.st, pc.rg
    lim = st.limits
    nl, nh = rg.lo[i], rg.hi[i]
    sigma = float(st.modes[i])
    # -- reach and serial singularity: functions of ν² only (exact range) --------
    a2l, a2h = pc.nu_sq[i]
    g_lo[REACH[i]], g_hi[REACH[i]] = 1.0 - a2h, 1.0 - a2l
    ser = 1.0 - SERIAL_THRESHOLD**2
    g_lo[SERIAL[i]], g_hi[SERIAL[i]] = ser - a2h, ser - a2l
    # -- q box: q is monotone in ν ------------------------------------------------
    if sigma > 0:
        ql, qh = q_of_nu(nl, sigma), q_of_nu(nh, sigma)
    else:
        ql, qh = q_of_nu(nh, sigma), q_of_nu(nl, sigma)
    # -- joint ρ_i ----------------------------------------------------------------
    r_lo, r_hi = _rho_range(pc, i, a2l, a2h, ql, qh)
    g_lo[RHO_LO[i]], g_hi[RHO_LO[i]] = r_lo - lim[i, 0], r_hi - lim[i, 0]
    g_lo[RHO_HI[i]], g_hi[RHO_HI[i]] = lim[i, 1] - r_hi, lim[i, 1] - r_lo
    q_lo[i], q_hi[i] = r_lo, r_hi
    # -- joint speed: ρ̇_i / F = (t_i' + q_i n_i') / ℓ --------------------------------
    if fol is None:
        g_lo[SPEED[i]] = g_hi[SPEED[i]] = np.nan
        return ql, qh
    if st.serial:
        k_lo, k_hi = rg.d_lo[2 + i], rg.d_hi[2 + i]
    else:
        li = float(st.lengths[i])
        pl, ph = mul_range(ql, qh, li * rg.d_lo[i], li * rg.d_hi[i])
        k_lo, k_hi = rg.d_lo[2 + i] + pl, rg.d_hi[2 + i] + ph
        if mid is not None and mid_der is not None:
            k_lo, k_hi = _speed_mean_value(pc, i, mid, mid_der, ql, qh, k_lo, k_hi)
    a_lo, a_hi = abs_range(k_lo, k_hi)
    fast = a_hi * fol
    if pc.fol_lo is not None:
        # splines: also |ρ̇_i| = |m_i·ṗ| ≤ |m_i| F = √(1 + q_i²) F (the J⁻¹ row
        # m_i = u_i + q_i u_i^⊥, the table point moving at most at the feed), a bound that
        # does not divide by |M'| and so holds where the path speed vanishes (a cusp, a
        # G5 without I J P Q at rest at its ends)
        top = np.maximum(ql * ql, qh * qh) if not st.serial else 0.0
        fast = np.fmin(fast, np.sqrt(1.0 + top) * pc.feeds)
    g_lo[SPEED[i]] = 1.0 - fast / st.vmax[i]
    g_hi[SPEED[i]] = 1.0 - a_lo * (fol if pc.fol_lo is None else pc.fol_lo) / st.vmax[i]
    return ql, qh


def _speed_mean_value(
    pc: _Pieces,
    i: int,
    mid: FloatArray,
    mid_der: FloatArray,
    ql: FloatArray,
    qh: FloatArray,
    k_lo: FloatArray,
    k_hi: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """``k = t' + q L ν'`` (joint speed per unit of ``s``) sharpened by its mean-value
    form where :attr:`_Pieces.mv_ok`: ``k' = t'' + L (q' ν' + q ν'')`` with
    ``q' = σ ν' (1 − ν²)^−3/2``. Quadratic convergence, so that the worst-speed search
    needs few pieces around a sharp peak."""
    st, rg = pc.pb.st, pc.rg
    assert rg.d2_lo is not None and rg.d2_hi is not None  # asked for where mid is given
    li = float(st.lengths[i])
    a = mul_range(*pc.dq[i], rg.d_lo[i], rg.d_hi[i])
    b = mul_range(ql, qh, rg.d2_lo[i], rg.d2_hi[i])
    dk_lo = rg.d2_lo[2 + i] + li * (a[0] + b[0])
    dk_hi = rg.d2_hi[2 + i] + li * (a[1] + b[1])
    km = mid_der[2 + i] + pc.q_mid[i] * li * mid_der[i]
    h = 0.5 * (pc.s1 - pc.s0)
    dmax = np.maximum(np.abs(dk_lo), np.abs(dk_hi))
    ok = pc.mv_ok
    return (
        np.where(ok, np.maximum(k_lo, km - h * dmax), k_lo),
        np.where(ok, np.minimum(k_hi, km + h * dmax), k_hi),
    )


def _dq_range(
    rg: Ranges, i: int, nu_sq: tuple[FloatArray, FloatArray], sig: float
) -> tuple[FloatArray, FloatArray]:
    """Range of ``q_i' = σ ν' (1 − ν²)^−3/2`` over the pieces (clipped where ``|ν| → 1``;
    used only where :attr:`_Pieces.mv_ok`, where it is not clipped); ``nu_sq`` is the
    range of ``ν_i²``."""
    a_l, a_h = nu_sq
    with np.errstate(divide="ignore"):
        k_lo = np.minimum(np.maximum(1.0 - a_l, 0.0) ** -1.5, Q_CLIP)
        k_hi = np.minimum(np.maximum(1.0 - a_h, 0.0) ** -1.5, Q_CLIP)
    return mul_range(
        rg.d_lo[i], rg.d_hi[i], sig * np.minimum(k_lo, k_hi), sig * np.maximum(k_lo, k_hi)
    )


def _rho_range(
    pc: _Pieces, i: int, a2l: FloatArray, a2h: FloatArray, ql: FloatArray, qh: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Range of ``ρ_i`` over the pieces: exact along lines (ends, critical point, kink at
    the reach limit), natural ∩ mean-value form along arcs."""
    pb, rg, m, s0, s1, arc = pc.pb, pc.rg, pc.m, pc.s0, pc.s1, pc.arc
    st, curves = pb.st, pb.curves
    if st.serial:
        return rg.lo[2 + i], rg.hi[2 + i]
    sigma = float(st.modes[i])
    r0 = rho_of(st, i, rg.v0[i], rg.v0[2 + i])
    r1 = rho_of(st, i, rg.v1[i], rg.v1[2 + i])
    r_lo, r_hi = np.minimum(r0, r1), np.maximum(r0, r1)
    ci = take(pb.crit, m)[i]
    inside = indices((ci > s0) & (ci < s1))
    if inside.size:
        mi = inside if m is None else m[inside]
        val, _ = pb.fam.values(curves, mi, ci[inside])
        rc = rho_of(st, i, val[i], val[2 + i])
        r_lo[inside] = np.minimum(r_lo[inside], rc)
        r_hi[inside] = np.maximum(r_hi[inside], rc)
    # Where a line leaves the reach (|ν| = 1 inside the piece), ρ (ν clipped) has a
    # kink: its value there, t, is an extreme the end values may not show (the
    # reachable side runs steeply up or down to it), so it joins the range.
    kink = indices((a2h >= 1.0) & (a2l <= 1.0) & ~take(curves.is_arc, m))
    if kink.size and not pc.points:
        mk = kink if m is None else m[kink]
        nu0, nup = pb.fam.a[i, mk], pb.fam.b[i, mk]
        t0, tp = pb.fam.a[2 + i, mk], pb.fam.b[2 + i, mk]
        for side in (-1.0, 1.0):
            with np.errstate(divide="ignore", invalid="ignore"):
                sk = (side - nu0) / nup
            hit = np.isfinite(sk) & (sk >= s0[kink]) & (sk <= s1[kink])
            tk = np.where(hit, t0 + sk * tp, np.nan)
            r_lo[kink] = np.fmin(r_lo[kink], tk)
            r_hi[kink] = np.fmax(r_hi[kink], tk)
    if arc.size and not pc.points:
        li = float(st.lengths[i])
        # natural: [t] − σ L √(1 − [ν²])
        b_lo = np.sqrt(np.maximum(1.0 - a2h[arc], 0.0)) * (sigma * li)
        b_hi = np.sqrt(np.maximum(1.0 - a2l[arc], 0.0)) * (sigma * li)
        nat_lo = rg.lo[2 + i, arc] - np.maximum(b_lo, b_hi)
        nat_hi = rg.hi[2 + i, arc] - np.minimum(b_lo, b_hi)
        # mean value: ρ(mid) ± h max|t' + q n'|
        pl, ph = mul_range(ql[arc], qh[arc], li * rg.d_lo[i, arc], li * rg.d_hi[i, arc])
        der = np.maximum(np.abs(rg.d_lo[2 + i, arc] + pl), np.abs(rg.d_hi[2 + i, arc] + ph))
        # the functionals at the arc pieces' midpoints, as the arcs' ranges computed them
        val = rg.arc_mid
        rm = rho_of(st, i, val[i], val[2 + i])
        h = 0.5 * (s1[arc] - s0[arc])
        ok = pc.mv_ok[arc]
        lo_a = np.where(ok, np.maximum(nat_lo, rm - h * der), nat_lo)
        hi_a = np.where(ok, np.minimum(nat_hi, rm + h * der), nat_hi)
        r_lo[arc] = np.minimum(lo_a, r_lo[arc])
        r_hi[arc] = np.maximum(hi_a, r_hi[arc])
    return r_lo, r_hi


def _z(
    pc: _Pieces,
    fol: FloatArray | None,
    g_lo: FloatArray,
    g_hi: FloatArray,
    q_lo: FloatArray,
    q_hi: FloatArray,
) -> None:
    """Z travel and Z speed (exact: ``z`` is a functional of the curve; the speed NaN
    without ``fol``)."""
    st, rg = pc.pb.st, pc.rg
    lim = st.limits
    z_lo, z_hi = rg.lo[4], rg.hi[4]
    g_lo[Z_LO], g_hi[Z_LO] = z_lo - lim[2, 0], z_hi - lim[2, 0]
    g_lo[Z_HI], g_hi[Z_HI] = lim[2, 1] - z_hi, lim[2, 1] - z_lo
    q_lo[2], q_hi[2] = z_lo, z_hi
    if fol is None:
        g_lo[SPEED[2]] = g_hi[SPEED[2]] = np.nan
        return
    a_lo, a_hi = abs_range(rg.d_lo[4], rg.d_hi[4])
    fast = a_hi * fol if pc.fol_lo is None else np.fmin(a_hi * fol, pc.feeds)  # |ż| ≤ F
    g_lo[SPEED[2]] = 1.0 - fast / st.vmax[2]
    g_hi[SPEED[2]] = 1.0 - a_lo * (fol if pc.fol_lo is None else pc.fol_lo) / st.vmax[2]


_Sig = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


def _sigmas(
    pc: _Pieces,
    qbox: list[tuple[FloatArray, FloatArray]],
    mid: FloatArray | None,
) -> tuple[_Sig, FloatArray, FloatArray]:
    """Bounds of ``σ_max²`` and ``σ_min²`` of ``J⁻¹`` from ``S`` and ``D`` over the q box,
    sharpened by the mean-value forms along the path where ``mid`` (the functionals at
    the pieces' midpoints) is given and :attr:`_Pieces.mv_ok`. Returns them and the range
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
        e1 = mul_range(*_lin(st.s12, q2l, q2h, -st.c12), *dq[0])
        e2 = mul_range(*_lin(st.s12, q1l, q1h, st.c12), *dq[1])
        ddd = np.maximum(np.abs(e1[0] + e2[0]), np.abs(e1[1] + e2[1]))
        dm = st.s12 * (1.0 + qm[0] * qm[1]) + st.c12 * (qm[1] - qm[0])
        dd_lo = np.where(ok, np.maximum(dd_lo, dm - h * ddd), dd_lo)
        dd_hi = np.where(ok, np.minimum(dd_hi, dm + h * ddd), dd_hi)
    return sigma_bounds(s_lo, s_hi, dd_lo, dd_hi), dd_lo, dd_hi


def _sigmas_bounded(pc: _Pieces, td: tuple[FloatArray, FloatArray], sig: _Sig) -> _Sig:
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


def _parallel(
    pc: _Pieces,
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
    s_l, s_h = _lin(st.s12, bb[0] + nn[0], bb[1] + nn[1], 0.0)
    c_l, c_h = _lin(st.c12, bn[0] - nb[1], bn[1] - nb[0], 0.0)
    nat_l, nat_h = _lin(st.tau, s_l + c_l, s_h + c_h, 0.0)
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
    pc: _Pieces, qbox: list[tuple[FloatArray, FloatArray]], mid: FloatArray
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


def point_values(pb: Problem, m: IntArray, s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The summary's quantities and the legs' reach margins at points ``(m, s)``.

    A light :func:`enclose` with ``points=True`` for the branch and bounds that only need
    attained values (a few dozen numpy calls instead of a few hundred).

    Returns
    -------
    q : (5, n)
        ρ_1, ρ_2, ρ_3 (mm), λ_1, λ_2 (ν clipped to the reach, as :func:`enclose`).
    reach : (2, n)
        ``1 − ν_i²``: positive where leg ``i`` reaches the point.
    """
    if _compiled_points is not None and not pb.any_spline:
        out = np.empty((N_QTY + 2, m.shape[0]))
        fam, arcs, is_arc, _, params = pb.packed
        _compiled_points(
            fam,
            arcs,
            is_arc,
            np.ascontiguousarray(m, dtype=np.int64),
            np.ascontiguousarray(s, dtype=np.float64),
            params,
            out,
        )
        return out[:N_QTY], out[N_QTY:]
    st = pb.st
    val, _ = pb.fam.values(pb.curves, m, s)
    nu = val[0:2]
    reach = 1.0 - nu * nu
    q_out = np.empty((N_QTY, m.shape[0]))
    q_out[0] = rho_of(st, 0, val[0], val[2])
    q_out[1] = rho_of(st, 1, val[1], val[3])
    q_out[2] = val[4]
    _, _, q_out[3], q_out[4] = point_lambdas(st, val[0], val[1])
    return q_out, reach


def point_lambdas(
    st: Setup, nu1: FloatArray, nu2: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``q (2, n)``, ``D``, ``λ_1`` and ``λ_2`` at points where the legs' ``ν`` are ``nu1``,
    ``nu2`` ``(n,)`` (clipped to the reach, as :func:`q_of_nu`; ``q = 0`` for PPP).

    ``σ_max² = (S + √(S² − 4D²))/2`` and ``σ_min² = D²/σ_max²`` of ``J⁻¹``, with
    ``S = 2 + q_1² + q_2²``; ``λ_1 = 1/σ_max``, ``λ_2 = 1/σ_min``.
    """
    q = np.zeros((2, nu1.shape[0]))
    if not st.serial:
        q[0] = q_of_nu(nu1, float(st.modes[0]))
        q[1] = q_of_nu(nu2, float(st.modes[1]))
    s_f = 2.0 + q[0] * q[0] + q[1] * q[1]
    det = st.s12 * (1.0 + q[0] * q[1]) + st.c12 * (q[1] - q[0])
    big = 0.5 * (s_f + np.sqrt(np.maximum(s_f * s_f - 4.0 * det * det, 0.0)))
    small = det * det / np.maximum(big, 1e-300)
    with np.errstate(divide="ignore"):
        lam1, lam2 = 1.0 / np.sqrt(big), 1.0 / np.sqrt(small)
    return q, det, lam1, lam2


def point_quantities(pb: Problem, m: IntArray, s: FloatArray) -> dict[str, FloatArray]:
    """Quantities the report shows, at points ``(m, s)``; per-leg arrays are ``(2, n)``."""
    st = pb.st
    val, der = pb.fam.values(pb.curves, m, s)
    nu, z = val[0:2], val[4]
    rho = np.stack([rho_of(st, i, val[i], val[2 + i]) for i in range(2)])
    beta = np.sqrt(np.maximum(1.0 - nu * nu, 0.0))
    q, det, lam1, lam2 = point_lambdas(st, nu[0], nu[1])
    sgn = st.tau * st.modes[0] * st.modes[1]
    delta = sgn * beta[0] * beta[1] * det if not st.serial else np.ones(m.shape[0])
    if st.serial:
        k = der[2:4]
    else:
        k = der[2:4] + q * st.lengths[:, None] * der[0:2]
    # ds/dt = F / |M'(s)|: |M'| is the length but on spiral arcs
    length = pb.curves.length[m]
    feed = pb.feed_over_len[m] * length
    if pb.any_spiral:
        spiral = pb.spiral[m]
        length = np.where(spiral, pb.curves.tangent_norms(m, s), length)
        feed = np.where(spiral, pb.feed[m], feed)
    with np.errstate(divide="ignore", invalid="ignore"):
        per_feed = np.abs(np.concatenate([k, der[4:5]])) / np.where(length > 0, length, np.inf)
    return {
        "n": np.abs(nu) * st.lengths[:, None],
        "beta": beta,
        "rho": rho,
        "z": z,
        "lam1": lam1,
        "lam2": lam2,
        "delta": delta,
        "speed": per_feed * feed,
        "speed_per_feed": per_feed,
    }

"""The Orthoglide's joint-limit worst values on straight motions in closed form, in place
of the branch and bound of :mod:`pkmcheck.validate.spatial_search`.

On a line ``P(s) = W + s·V`` (base frame, ``s`` the motion's parameter) leg ``i`` of an
:class:`~pkmcheck.mechanisms.orthoglide.OrthoglideMechanism` has
``ρ_i(s) = t_i(s) − σ_i r_i(s)`` with ``t_i`` affine in ``s`` and
``r_i = √(L_i² − |n_i(s)|²)``, ``n_i`` affine: ``L_i² − |n_i|²`` is a concave quadratic,
so where the leg reaches ``r_i`` is concave and ``ρ_i`` is convex for ``σ_i = +1``,
concave for ``σ_i = −1``. Each joint-limit margin (``ρ_i − lo_i`` or ``hi_i − ρ_i``) is
therefore concave or convex along the stretch, which gives its least value exactly:

- concave: at an end of the stretch;
- convex: at the one zero of its derivative (which increases), found by bisection on its
  sign to the last bit of ``s``, or at an end where the derivative does not change sign.

The value reported is attained: the enclosure at that point (the one the branch and bound
reads at its points). It is certified by convexity: the tangent at the point found,
``f(c) + f'(c)(s − c)``, is below ``f`` over the stretch (a concave margin's least value is
its ends' exactly), less :data:`_ROUNDING`; a stretch whose bound is not within the search's
tolerance of its value, or that is not wholly within reach, is left to the branch and
bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.curves import family_ranges
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.validate.pave import Records
from pkmcheck.validate.spatial_enclose import SpatialRun, to_base

__all__ = ["LineWorsts", "line_frame", "line_worsts", "within_reach"]

#: Halvings of the bisection on the derivative's sign: 2⁻⁶⁰ of a motion's parameter is
#: below the rounding of ``s`` in ``[0, 1]`` (2⁻⁵³).
_HALVINGS = 60
#: What the bound gives away for rounding (mm): the margins are differences of joints of
#: the order of the rails' offsets (10³ mm), rounded to about 10⁻¹³ mm; 10⁻¹⁰ mm is far
#: above that and far below the joints' search tolerance (10⁻⁶ mm).
_ROUNDING = 1e-10
#: The least reach margin ``1 − |n_i|²/L_i²`` at both ends for the closed form: ``r_i``
#: is then bounded away from 0 along the stretch (the margin is concave in ``s``).
_REACH = 1e-9


@dataclass(frozen=True, eq=False)
class LineWorsts:
    """The stretches handled in closed form and their worst values.

    Attributes
    ----------
    done : (K,) int
        Positions in the records of the stretches handled.
    s : (K,)
        Where each margin is least (the motion's parameter).
    value : (K,)
        The margin there, mm (attained: the enclosure at that point).
    lower : (K,)
        A lower bound of the margin over the stretch, mm.
    """

    done: IntArray
    s: FloatArray
    value: FloatArray
    lower: FloatArray


def _legs(sp: SpatialRun, rec: Records, row_leg: IntArray, row_side: FloatArray
          ) -> tuple[IntArray, IntArray, FloatArray]:
    """The stretches that are joint-limit rows on straight motions, their legs and sides
    (``+1``: ``ρ − lo``, ``−1``: ``hi − ρ``)."""
    leg = row_leg[rec.kind]
    straight = ~sp.curves.is_arc[rec.motion]
    cand = indices((leg >= 0) & straight & (rec.s1 > rec.s0))
    return cand, leg[cand], row_side[rec.kind[cand]]


def _slope(mech: OrthoglideMechanism, w: FloatArray, v: FloatArray, leg: IntArray,
           s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``dρ_i/ds`` ``(K,)`` (mm per unit of ``s``) of leg ``leg`` on lines ``W + s·V``
    (``w``, ``v`` ``(K, 3)``, base frame) at ``s``, and the reach margin there."""
    u = mech.rail_directions[leg]
    x = w + s[:, None] * v - mech.rail_origins[leg]
    t1 = np.einsum("kj,kj->k", v, u)
    n = x - np.einsum("kj,kj->k", x, u)[:, None] * u
    n1 = v - t1[:, None] * u
    ll = mech.leg_lengths[leg] ** 2
    nn = np.einsum("kj,kj->k", n, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.sqrt(np.maximum(ll - nn, 0.0))
        d = t1 + mech.working_modes[leg] * np.einsum("kj,kj->k", n, n1) / r
    return d, 1.0 - nn / ll


def line_worsts(sp: SpatialRun, rec: Records, row_leg: IntArray, row_side: FloatArray,
                tol: FloatArray) -> LineWorsts:
    """The joint-limit stretches of straight motions whose worst value has a closed form.

    Parameters
    ----------
    sp
        The run (its mechanism an Orthoglide, else nothing is handled).
    rec
        The stretches (kind = margin row, motion, ``[s0, s1]``).
    row_leg, row_side : (rows,)
        Per margin row, the leg of a joint-limit row (−1 for the others) and its side
        (``+1`` for ``ρ − lo``, ``−1`` for ``hi − ρ``).
    tol : (rows,)
        The search's tolerance per row, mm.

    Returns
    -------
    LineWorsts
        The stretches handled (every leg within reach at both ends, the bound within
        ``tol`` of the value) and their worst values.
    """
    mech = sp.mech
    empty = np.zeros(0)
    if not isinstance(mech, OrthoglideMechanism):
        return LineWorsts(np.zeros(0, np.int64), empty, empty, empty)
    cand, leg, side = _legs(sp, rec, row_leg, row_side)
    mo, a, b = rec.motion[cand], rec.s0[cand], rec.s1[cand]
    w, v = line_frame(sp, mo)
    keep = indices(within_reach(mech, w, v, a, b))
    cand, leg, mo = cand[keep], leg[keep], mo[keep]
    side, a, b, w, v = side[keep], a[keep], b[keep], w[keep], v[keep]
    convex = side * mech.working_modes[leg] > 0
    at = _critical(mech, w, v, leg, side, a, b, convex)
    # the attained values: the enclosure at the critical point of a convex margin, at
    # both ends of a concave one (where it is least)
    cc = indices(~convex)
    pts_m = np.concatenate([mo, mo[cc]])
    pts_s = np.concatenate([np.where(convex, at, a), b[cc]])
    vals = _joint_margins_at(sp, mech, pts_m, pts_s, np.concatenate([leg, leg[cc]]),
                             np.concatenate([side, side[cc]]))
    value, s_w = vals[:cand.size].copy(), pts_s[:cand.size].copy()
    f_at = vals[:cand.size].copy()
    end = vals[cand.size:] < value[cc]
    value[cc[end]], s_w[cc[end]] = vals[cand.size:][end], b[cc[end]]
    # the bound: a concave margin's ends; a convex one's tangent at the critical point
    d, _ = _slope(mech, w, v, leg, at)
    tangent = f_at + np.minimum(side * d * (a - at), side * d * (b - at))
    lower = np.where(convex, np.minimum(tangent, value), value) - _ROUNDING
    good = np.isfinite(value) & (lower >= value - tol[rec.kind[cand]])
    return LineWorsts(cand[good], s_w[good], value[good], lower[good])


def _joint_margins_at(sp: SpatialRun, mech: OrthoglideMechanism, motion: IntArray,
                      s: FloatArray, leg: IntArray, side: FloatArray) -> FloatArray:
    """The joint-limit margin of leg ``leg`` on side ``side`` ``(K,)`` at the points ``s``
    of motions ``motion``, as :func:`pkmcheck.validate.spatial_enclose.enclose_run`'s
    rows give it over the degenerate pieces ``[s, s]`` (the same expressions to the bit,
    without the other rows), mm; ``−∞`` where unknown."""
    rg = family_ranges(sp.fam, sp.curves, motion, s, s, second=False)
    p_lo, p_hi = to_base(sp.m, rg.lo, rg.hi, True)
    _, j_lo, j_hi = mech.joint_bounds(p_lo, p_hi)
    k = np.arange(motion.size)
    lim = sp.st.limits
    out: FloatArray = np.nan_to_num(
        np.where(side > 0, j_lo[k, leg] - lim[leg, 0], lim[leg, 1] - j_hi[k, leg]), nan=-np.inf)
    return out


def line_frame(sp: SpatialRun, motion: IntArray) -> tuple[FloatArray, FloatArray]:
    """Straight motions as base-frame lines ``P(s) = W + s·V``: ``W``, ``V`` ``(K, 3)``,
    mm (``T + c·C`` and ``c·D`` of the curve ``C + s·D``)."""
    c = sp.m.carrier
    return sp.m.table_origin + c * sp.curves.base[motion], c * sp.curves.lin[motion]


@dataclass(frozen=True)
class LambdaLines:
    """The λ stretches on straight motions wholly within reach (:func:`lambda_lines`).

    Attributes
    ----------
    at : (K,) int
        Positions in the records of the stretches.
    w, v : (K, 3)
        Their motions as base-frame lines ``W + s·V`` (:func:`line_frame`), mm.
    a, b : (K,)
        The stretches' ends (the motions' parameter).
    least : (K,) bool
        The stretch is of ``lambda_min`` (its margin least where λ is greatest).
    """

    at: IntArray
    w: FloatArray
    v: FloatArray
    a: FloatArray
    b: FloatArray
    least: BoolArray


def lambda_lines(sp: SpatialRun, mech: OrthoglideMechanism, rec: Records, todo: IntArray
                 ) -> LambdaLines:
    """Of the stretches ``todo``, those of λ's rows (``lambda_min``, ``lambda_max``) on
    straight motions, not degenerate, every point within reach of every leg."""
    names = np.array([mg.name for mg in sp.lay.margins])
    is_lam = np.isin(names, ["lambda_min", "lambda_max"])
    cand = todo[is_lam[rec.kind[todo]] & ~sp.curves.is_arc[rec.motion[todo]]
                & (rec.s1[todo] > rec.s0[todo])]
    w, v = line_frame(sp, rec.motion[cand])
    a, b = rec.s0[cand], rec.s1[cand]
    keep = indices(within_reach(mech, w, v, a, b))
    cand = cand[keep]
    return LambdaLines(cand, w[keep], v[keep], a[keep], b[keep],
                       names[rec.kind[cand]] == "lambda_min")


def within_reach(mech: OrthoglideMechanism, w: FloatArray, v: FloatArray, a: FloatArray,
                 b: FloatArray) -> BoolArray:
    """Whether every leg reaches, with a margin, every point of the lines ``W + s·V``
    (``(K, 3)``) for ``s`` in ``[a, b]``: at both ends, the reach margin being concave
    along a line."""
    ends = np.concatenate([w + a[:, None] * v, w + b[:, None] * v])
    reach = _reach_margin(mech, ends).reshape(2, a.size, 3).min(axis=(0, 2))
    out: BoolArray = reach > _REACH
    return out


def _reach_margin(mech: OrthoglideMechanism, p: FloatArray) -> FloatArray:
    """``1 − |n_i|²/L_i²`` ``(K, 3)`` at base-frame points ``p`` ``(K, 3)``."""
    x = p[:, None, :] - mech.rail_origins[None]
    n = x - np.einsum("kij,ij->ki", x, mech.rail_directions)[:, :, None] * mech.rail_directions
    out: FloatArray = 1.0 - np.einsum("kij,kij->ki", n, n) / mech.leg_lengths[None] ** 2
    return out


def _critical(mech: OrthoglideMechanism, w: FloatArray, v: FloatArray, leg: IntArray,
              side: FloatArray, a: FloatArray, b: FloatArray, convex: BoolArray
              ) -> FloatArray:
    """Where each convex margin's derivative ``side·dρ_i/ds`` changes sign in ``[a, b]``
    (an end where it does not), by bisection on all at once; ``a`` for the others."""
    lo, hi = a.copy(), b.copy()
    d_a, _ = _slope(mech, w, v, leg, a)
    d_b, _ = _slope(mech, w, v, leg, b)
    rising = side * d_a >= 0.0  # least at the start
    falling = side * d_b <= 0.0  # least at the end
    live = indices(convex & ~rising & ~falling)
    for _ in range(_HALVINGS):  # rounds of halving, each over every live stretch
        if live.size == 0:
            break
        mid = 0.5 * (lo[live] + hi[live])
        d, _ = _slope(mech, w[live], v[live], leg[live], mid)
        up = side[live] * d >= 0.0
        hi[live[up]] = mid[up]
        lo[live[~up]] = mid[~up]
    out = 0.5 * (lo + hi)
    out = np.where(falling, b, out)
    return np.where(rising | ~convex, a, out)

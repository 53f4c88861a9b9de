"""The spatial paving's enclosures: every margin of the spatial checks over pieces of
motions (:func:`enclose_run`), from the certified ranges of the curves
(:func:`pkmcheck.curves.family_ranges`) and the mechanism's ``box_bounds`` and
``rate_bounds``; the checks' numbers read of a machine (:class:`SpatialNumbers`).
The argument is :mod:`pkmcheck.validate.spatial`'s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.checks import PARALLEL_THRESHOLD, SERIAL_THRESHOLD, SPATIAL
from pkmcheck.curves import Curves, Family, family_ranges
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.mechanisms.parsed import Machine
from pkmcheck.mechanisms.spatial import SpatialBoxBounds, SpatialMechanism
from pkmcheck.validate.generic import (
    abs_range,
    margin_rows,
    path_speeds,
    position_rows,
)
from pkmcheck.validate.layout import Layout, layout_of
from pkmcheck.validate.problem import Problem

__all__ = ["LAYOUT", "SpatialNumbers", "SpatialRun", "enclose_joints", "enclose_lambda",
           "enclose_lean", "enclose_reach_joints", "enclose_run", "numbers",
           "spatial_position_rows", "to_base"]

#: The spatial checks as arrays (the rows of :data:`pkmcheck.checks.SPATIAL`).
LAYOUT = layout_of(SPATIAL)


@dataclass(frozen=True, eq=False)
class SpatialNumbers:
    """What the spatial checks' declared limits read of a machine
    (:class:`pkmcheck.checks.MachineNumbers`).

    Attributes
    ----------
    limits : (3, 2)
        ``[lo, hi]`` of ρ_1..ρ_3, mm.
    lengths : (3,)
        Each leg's length ``L_i``, mm (the reach margin's scale).
    vmax : (3,)
        The joints' maximum speeds, mm/min.
    lam_bounds : (float, float)
        ``(λ_min, λ_max)``, applied to λ_1 and λ_3.
    """

    limits: FloatArray
    lengths: FloatArray
    vmax: FloatArray
    lam_bounds: tuple[float, float]


def numbers(m: Machine) -> SpatialNumbers:
    """The numbers of a resolved spatial machine. The legs' lengths are the mechanism's
    ``reach_lengths`` ``(3,)`` where it has them, else its ``length_scale`` for each leg
    (the Orthoglide's legs are of one length)."""
    mech = cast(SpatialMechanism, m.mechanism)
    got = getattr(mech, "reach_lengths", None)
    lengths = (np.full(3, float(mech.length_scale)) if got is None
               else np.asarray(got, dtype=np.float64).reshape(3))
    return SpatialNumbers(np.asarray(m.limits, np.float64).reshape(3, 2), lengths,
                          np.asarray(m.max_joint_speed, np.float64).reshape(3),
                          m.lambda_bounds)


def _rows(lay: Layout, kind: str) -> BoolArray:
    out: BoolArray = lay.kind_of_sub == [c.kind for c in lay.checks].index(kind)
    return out


@dataclass(frozen=True, eq=False)
class SpatialRun:
    """One spatial certification: the machine, the curves paved (a subset of the
    program's motions, :attr:`index`), their feeds and the checks' numbers."""

    m: Machine
    fam: Family
    curves: Curves
    feeds: FloatArray
    st: SpatialNumbers
    index: IntArray
    lay: Layout = LAYOUT
    pb: Problem | None = None

    @property
    def mech(self) -> SpatialMechanism:
        return cast(SpatialMechanism, self.m.mechanism)

    @property
    def reach_rows(self) -> BoolArray:
        return _rows(self.lay, "unreachable")

    @property
    def leg_rows(self) -> BoolArray:
        out: BoolArray = ~self.lay.legless[self.lay.kind_of_sub]
        return out

    def enclose(self, idx: IntArray, s0: FloatArray, s1: FloatArray
                ) -> tuple[FloatArray, FloatArray]:
        lo, hi, _, _, _ = enclose_run(self, idx, s0, s1)
        return lo, hi

    def enclose_rows(self, idx: IntArray, s0: FloatArray, s1: FloatArray, need: BoolArray
                     ) -> tuple[FloatArray, FloatArray]:
        """:meth:`enclose` where only the rows ``need`` ``(rows,)`` and the reach are
        read (:func:`enclose_lean`)."""
        return enclose_lean(self, idx, s0, s1, need)


def to_base(m: Machine, lo: FloatArray, hi: FloatArray, point: bool
             ) -> tuple[FloatArray, FloatArray]:
    """The base-frame box ``(n, 3)`` of machine-frame ranges ``(3, n)``: points
    (``T + c·M``) or, ``point`` false, velocities (``c·M'``)."""
    t = m.table_origin if point else np.zeros(3)
    if m.carrier > 0:
        return t + lo.T, t + hi.T
    return t - hi.T, t - lo.T


def _speed_rows(run: SpatialRun, idx: IntArray, s0: FloatArray, s1: FloatArray,
                p_lo: FloatArray, p_hi: FloatArray, rate: tuple[FloatArray, FloatArray]
                ) -> dict[str, tuple[FloatArray, FloatArray]]:
    """The joint-speed margins ``1 − |ρ̇_i|/ρ̇_max,i`` over the pieces."""
    least, most = path_speeds(run.curves, idx, s0, s1)
    feed = run.feeds[idx]
    cusp = indices(least <= 0.0)
    cap = None
    if cusp.size:  # the point moves at most at F: |ρ̇_i| ≤ F max|J⁻¹ d| over d ∈ [−1, 1]³
        ones = np.ones((cusp.size, 3))
        c_lo, c_hi = run.mech.rate_bounds(p_lo[cusp], p_hi[cusp], -ones, ones)
        cap = np.maximum(np.abs(c_lo), np.abs(c_hi)) * feed[cusp, None]
    out: dict[str, tuple[FloatArray, FloatArray]] = {}
    for i in range(3):
        a_lo, a_hi = abs_range(rate[0][:, i], rate[1][:, i])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            top = np.where(a_hi > 0, a_hi * feed / least, 0.0)
            low = np.where(most > 0, a_lo * feed / most, 0.0)
        if cap is not None:
            top[cusp] = np.fmin(top[cusp], cap[:, i])
        top = np.where(most > 0, top, 0.0)  # a point that does not move moves no joint
        vmax = run.st.vmax[i]
        out[f"speed_{i}"] = (1.0 - top / vmax, 1.0 - low / vmax)
    return out


def spatial_position_rows(st: SpatialNumbers, bb: SpatialBoxBounds, j_lo: FloatArray,
                   j_hi: FloatArray) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Enclosures of the position margins from the box bounds and the joints' enclosure
    ``[j_lo, j_hi]`` ``(n, 3)`` (:func:`pkmcheck.validate.generic.position_rows`)."""
    return position_rows(bb, st.limits, st.lam_bounds, j_lo, j_hi)


def enclose_joints(run: SpatialRun, idx: IntArray, s0: FloatArray, s1: FloatArray
                   ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
                              FloatArray, SpatialBoxBounds]:
    """What :func:`enclose_run` builds its margins from over pieces ``[s0, s1]`` of
    motions ``idx``: the base-frame boxes of the points and of their ``s``-derivatives
    ``(n, 3)`` each (``p_lo``, ``p_hi``, ``d_lo``, ``d_hi``), the joints' enclosure
    ``(n, 3)`` (box ∩ mean-value form, ``j_lo``, ``j_hi``) and the box bounds. The
    summary's search reads the last three alone."""
    mech = run.mech
    rg = family_ranges(run.fam, run.curves, idx, s0, s1, second=False)
    p_lo, p_hi = to_base(run.m, rg.lo, rg.hi, True)
    d_lo, d_hi = to_base(run.m, rg.d_lo, rg.d_hi, False)
    thresholds = (SERIAL_THRESHOLD, PARALLEL_THRESHOLD)
    if isinstance(mech, OrthoglideMechanism):  # the legs' ranges made once for both
        bb, rate = mech.box_and_rate_bounds(p_lo, p_hi, d_lo, d_hi, thresholds)
    else:
        bb = mech.box_bounds(p_lo, p_hi, thresholds)
        rate = mech.rate_bounds(p_lo, p_hi, d_lo, d_hi)
    j_lo, j_hi = bb.joints_lo.copy(), bb.joints_hi.copy()
    mv = _mean_value_rows(bb.reach_lo, s0, s1)
    _mean_value_joints(run, mech, idx, s0, s1, mv, (rate[0][mv], rate[1][mv]), j_lo, j_hi)
    return p_lo, p_hi, rate[0], rate[1], j_lo, j_hi, bb


def _mean_value_rows(reach_lo: FloatArray, s0: FloatArray, s1: FloatArray) -> IntArray:
    """The pieces (of ``s0 … s1``) whose whole box is within every leg's reach
    (``reach_lo (K, 3)`` ≥ 0): ρ is differentiable along them, the mean-value form
    applies."""
    return indices(np.all(reach_lo >= 0.0, axis=1) & (s1 > s0))


def _mean_value_joints(run: SpatialRun, mech: SpatialMechanism, idx: IntArray,
                       s0: FloatArray, s1: FloatArray, mv: IntArray,
                       rate: tuple[FloatArray, FloatArray], j_lo: FloatArray,
                       j_hi: FloatArray) -> None:
    """The joints' bounds ``j_lo``, ``j_hi`` ``(K, 3)`` of pieces ``idx`` (``s0 … s1``)
    narrowed in place on the pieces ``mv`` (:func:`_mean_value_rows`) by the mean-value
    form, dρ/ds within the rate bounds ``rate`` of those pieces, each ``(M, 3)`` mm per
    unit of s."""
    if not mv.size:
        return
    mid = 0.5 * (s0[mv] + s1[mv])
    pm = run.m.table_origin + run.m.carrier * run.curves.points(idx[mv], mid)
    rho_m, _ = mech.inverse_kinematics(pm)
    h = (0.5 * (s1[mv] - s0[mv]))[:, None]
    slope = np.maximum(np.abs(rate[0]), np.abs(rate[1]))
    with np.errstate(invalid="ignore", over="ignore"):
        j_lo[mv] = np.fmax(j_lo[mv], rho_m - h * slope)
        j_hi[mv] = np.fmin(j_hi[mv], rho_m + h * slope)


def enclose_reach_joints(run: SpatialRun, mech: OrthoglideMechanism, idx: IntArray,
                         s0: FloatArray, s1: FloatArray
                         ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """What :func:`enclose_joints` gives of the reach and the joints over pieces
    ``[s0, s1]`` of motions ``idx`` on an Orthoglide, the same bits, without ``λ``, the
    singularities and the speeds (the mechanism's ``joint_bounds``, and ``rate_bounds``
    only where the mean-value form applies): the reach margins' lower bounds ``(n, 3)``
    (unclipped) and the joints' enclosure ``(n, 3)``, mm."""
    rg = family_ranges(run.fam, run.curves, idx, s0, s1, second=False)
    p_lo, p_hi = to_base(run.m, rg.lo, rg.hi, True)
    reach_lo, j_lo, j_hi = mech.joint_bounds(p_lo, p_hi)
    # the mean-value form, as there: the rates made on its pieces alone
    mv = _mean_value_rows(reach_lo, s0, s1)
    if mv.size:
        d_lo, d_hi = to_base(run.m, rg.d_lo[:, mv], rg.d_hi[:, mv], False)
        rate = mech.rate_bounds(p_lo[mv], p_hi[mv], d_lo, d_hi)
        _mean_value_joints(run, mech, idx, s0, s1, mv, rate, j_lo, j_hi)
    return reach_lo, j_lo, j_hi


def enclose_lambda(run: SpatialRun, mech: OrthoglideMechanism, idx: IntArray,
                   s0: FloatArray, s1: FloatArray) -> tuple[FloatArray, FloatArray]:
    """What :func:`enclose_run` gives of the reach and of λ's two margins over pieces
    ``[s0, s1]`` of motions ``idx`` on an Orthoglide, the same bits, without the joints,
    the singularities and the speeds (the mechanism's ``lambda_bounds``): the reach
    margins' lower bounds ``(n, 3)`` (unclipped) and the lower bounds ``(2, n)`` of
    ``λ_1/λ_min − 1`` and ``1 − λ_3/λ_max`` (−∞ where unknown)."""
    rg = family_ranges(run.fam, run.curves, idx, s0, s1, second=False)
    p_lo, p_hi = to_base(run.m, rg.lo, rg.hi, True)
    reach_lo, lam_lo, lam_hi = mech.lambda_bounds(p_lo, p_hi)
    lam_min, lam_max = run.st.lam_bounds
    rows = np.stack([lam_lo[:, 0] / lam_min - 1.0, 1.0 - lam_hi[:, 1] / lam_max])
    return reach_lo, np.nan_to_num(rows, nan=-np.inf)


#: The margin rows :func:`enclose_lean` makes alone: the reach, the joints and λ.
_LEAN = ("reach_", "rho_lo_", "rho_hi_", "lambda_min", "lambda_max")


def enclose_lean(run: SpatialRun, idx: IntArray, s0: FloatArray, s1: FloatArray,
                 need: BoolArray) -> tuple[FloatArray, FloatArray]:
    """:func:`enclose_run`'s margin rows ``(rows, n)`` (lo, hi) where only the rows
    ``need`` ``(rows,)`` and the reach rows are read: on an Orthoglide, where those are
    the reach, the joints and λ alone, those rows to the bit
    (:meth:`~pkmcheck.mechanisms.orthoglide.OrthoglideMechanism.reach_joint_rate_bounds`,
    the joints' mean-value form as :func:`enclose_joints`), the others the least (lo) and
    the greatest (hi) doubles, which decide nothing (``nan_to_num`` makes them of ±∞, as
    on every row of :func:`enclose_run`); else every row."""
    mech = run.mech
    names = [mg.name for mg in run.lay.margins]
    want = need | run.reach_rows
    lean = (isinstance(mech, OrthoglideMechanism) and run.lay is LAYOUT
            and all(names[r].startswith(_LEAN) for r in indices(want).tolist()))
    if not lean:
        return run.enclose(idx, s0, s1)
    orth = cast(OrthoglideMechanism, mech)
    rg = family_ranges(run.fam, run.curves, idx, s0, s1, second=False)
    p_lo, p_hi = to_base(run.m, rg.lo, rg.hi, True)
    d_lo, d_hi = to_base(run.m, rg.d_lo, rg.d_hi, False)
    lam_rows = [r for r, nm in enumerate(names) if nm in ("lambda_min", "lambda_max")]
    reach_lo, reach_hi, j_lo, j_hi, lam, rate = orth.reach_joint_rate_bounds(
        p_lo, p_hi, d_lo, d_hi, bool(want[lam_rows].any()))
    mv = _mean_value_rows(reach_lo, s0, s1)
    _mean_value_joints(run, orth, idx, s0, s1, mv, (rate[0][mv], rate[1][mv]), j_lo, j_hi)
    lim = run.st.limits
    rows: dict[str, tuple[FloatArray, FloatArray]] = {}
    for i in range(3):  # the legs, as generic_boxes.position_rows writes them
        rows[f"reach_{i}"] = (reach_lo[:, i], reach_hi[:, i])
        rows[f"rho_lo_{i}"] = (j_lo[:, i] - lim[i, 0], j_hi[:, i] - lim[i, 0])
        rows[f"rho_hi_{i}"] = (lim[i, 1] - j_hi[:, i], lim[i, 1] - j_lo[:, i])
    if lam is not None:
        lam_min, lam_max = run.st.lam_bounds
        rows["lambda_min"] = (lam[0][:, 0] / lam_min - 1.0, lam[1][:, 0] / lam_min - 1.0)
        rows["lambda_max"] = (1.0 - lam[1][:, 1] / lam_max, 1.0 - lam[0][:, 1] / lam_max)
    lo = np.full((run.lay.n_sub, idx.size), -np.inf)
    hi = np.full((run.lay.n_sub, idx.size), np.inf)
    for r in indices(want).tolist():
        lo[r], hi[r] = rows[names[r]]
    return np.nan_to_num(lo, nan=-np.inf), np.nan_to_num(hi, nan=np.inf)


def enclose_run(run: SpatialRun, idx: IntArray, s0: FloatArray, s1: FloatArray
             ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, SpatialBoxBounds]:
    """Every margin's enclosure ``(rows, n)`` over pieces ``[s0, s1]`` of motions
    ``idx``, the joints' enclosure ``(n, 3)`` (box ∩ mean-value form) and the box
    bounds (:func:`enclose_joints`)."""
    p_lo, p_hi, r_lo, r_hi, j_lo, j_hi, bb = enclose_joints(run, idx, s0, s1)
    rows = spatial_position_rows(run.st, bb, j_lo, j_hi)
    rows.update(_speed_rows(run, idx, s0, s1, p_lo, p_hi, (r_lo, r_hi)))
    lo, hi = margin_rows(run, idx, s0, s1, rows)
    return lo, hi, j_lo, j_hi, bb

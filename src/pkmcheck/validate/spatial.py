"""Certified validation of a program's motions on a spatial mechanism.

A spatial mechanism (:class:`~pkmcheck.mechanisms.spatial.SpatialMechanism`: three
coupled joints, the Orthoglide family) moves the base-frame point ``P = T + c·M`` of the
machine point ``M`` in X, Y and Z at once: there is no Z slide, ``ρ_3`` is a leg. Every
motion (lines, arcs in G17/G18/G19, helices, splines) is certified on its exact curve
(:mod:`pkmcheck.curves`) with the guarantee of the planar paving: nothing hides between
samples, and each stretch's entry and exit are known to :data:`FLOOR_MM` of path
(0.1 µm, the report promises 1 µm).

Enclosures over a piece ``[s0, s1]`` of a motion:

- ``M`` and ``M' = dM/ds``: the certified ranges of X, Y and Z of
  :func:`pkmcheck.curves.family_ranges` (exact on lines, natural ∩ mean-value forms on
  arcs and helices in any plane, Bernstein ranges on splines), so the piece's points
  ``P`` lie in an axis-aligned box and their ``s``-derivatives in another;
- every position margin (reach, joint limits, λ_1 above λ_min, λ_3 below λ_max, the
  serial and parallel singularity thresholds) over the box:
  :meth:`~pkmcheck.mechanisms.spatial.SpatialMechanism.box_bounds`;
- the joints intersected with their mean-value form ``ρ(mid) ± h·max|dρ/ds|``, where the
  whole box is within reach (there ``ρ`` is differentiable along the piece and
  ``dρ/ds = J⁻¹(P)·c·M'`` lies in
  :meth:`~pkmcheck.mechanisms.spatial.SpatialMechanism.rate_bounds` of the two boxes):
  exact on lines of a linear mechanism, quadratic convergence otherwise;
- the joint speeds at the programmed feed ``F``: ``|ρ̇_i| = |dρ_i/ds|·F/|M'(s)|``, its
  upper bound dividing by the least path speed of the piece, its lower bound by the
  greatest (:func:`pkmcheck.validate.generic.path_speeds`); where the path speed may
  vanish (a spline's cusp) the upper bound is also ``F·max|J⁻¹(P)·d|`` over unit-box
  ``d`` (the point moves at most at ``F``).

The decision and the bisection are the generic paving's
(:func:`pkmcheck.validate.generic.pave_pieces`, vectorised over every undecided piece
at once): a margin is proven where its lower bound is ≥ −ε
(:data:`DECISION_EPS`), violated where its upper bound is < −ε; an undecided piece is
halved down to :data:`FLOOR_MM` of path, where it counts as violating. The kinds that
need the mechanism are decided only where every leg is proven to reach, and are not
reported where one is proven not to. The checks are :data:`pkmcheck.checks.SPATIAL`:
the planar kinds, words and severities with three legs' rows, no ``z_limit`` (ρ_3 is a
joint, bounded by ``joint_limit``); the violations are written by the generic path's
writer (:func:`pkmcheck.validate.generic.write_violations`, the planar templates).

Fast pass: straight motions are first accepted without building their curves. From
:data:`_TILE_MIN` of them on, the program's extent is cut into at most about
:data:`_TILE_CELLS` cubic tiles, each padded far beyond the rounding of its index and
enclosed once (``box_bounds``, and ``J⁻¹``'s entries from ``rate_bounds`` of the unit
vectors); a line whose ends lie in a 2×2×2 block of proven tiles lies in the block (a
segment is in its ends' box), and its speeds are at most ``F·‖m_i‖`` over the block
(``m_i`` row ``i`` of ``J⁻¹``) or, that failing, ``F·|J⁻¹ u|_i`` by interval products
with its direction ``u``. The other lines are checked as the box of their ends, in
blocks of :data:`_BLOCK`. The fast pass only ever accepts; the rest are paved.

Worst values and the summary's extremes are certified by a branch and bound on the same
enclosures (:func:`_minimize`): a value attained at a point of the stretch (of the
program), and the least lower bound of the pieces left, refined until the two are
within :data:`_TOL_ABS` (1e-6 mm for joints; 1e-7 of the margin for the dimensionless
checks, 1e-9 of the maximum for speeds), or the pieces reach the floor (where λ_1 → 0
at a reach limit the extreme is unbounded: the most extreme value found is reported,
finite, at a point next to it). ``max_feed`` is taken from the lower bound (it never
promises more than the joints hold). Only reachable points count.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.checks import BUILTIN, PARALLEL_THRESHOLD, SERIAL_THRESHOLD, SPATIAL, checks
from pkmcheck.curves import Curves, Family, Paths, family_ranges
from pkmcheck.errors import PkmcheckError
from pkmcheck.gcode.motions import MotionKind, Motions
from pkmcheck.mechanisms.parsed import Machine
from pkmcheck.mechanisms.spatial import SpatialBoxBounds, SpatialMechanism
from pkmcheck.validate.generic import (
    GenericOutcome,
    PaveRun,
    Worsts,
    abs_range,
    margin_rows,
    path_speeds,
    pave_pieces,
    position_rows,
    quantities,
    write_violations,
)
from pkmcheck.validate.layout import Layout, layout_of
from pkmcheck.validate.machine_numbers import DECISION_EPS, FLOOR_MM
from pkmcheck.validate.pave import Records, merge_stretches
from pkmcheck.validate.problem import Problem

__all__ = ["LAYOUT", "SpatialNumbers", "certify_spatial", "numbers"]

#: The spatial checks as arrays (the rows of :data:`pkmcheck.checks.SPATIAL`).
LAYOUT = layout_of(SPATIAL)
#: Straight motions the fast pass checks per call (bounds its temporaries).
_BLOCK = 65536
#: Rounds of halving of a worst-value or extreme search (2⁻⁶⁰ of a motion is below the
#: floor) and the most pieces it keeps.
_MAX_ROUNDS = 60
_MAX_PIECES = 1 << 18
#: Stretches whose worst values one search looks for together.
_STRETCHES = 1 << 15
#: How close a worst value or an extreme gets to the true one, by what it measures:
#: joints (mm) and the dimensionless margins, speed margins (of the maximum speed).
_TOL_ABS = {"rho": 1e-6, "speed": 1e-9}
_TOL_DEFAULT = 1e-7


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
class _Run:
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
        lo, hi, _, _, _ = _enclose(self, idx, s0, s1)
        return lo, hi


def _to_base(m: Machine, lo: FloatArray, hi: FloatArray, point: bool
             ) -> tuple[FloatArray, FloatArray]:
    """The base-frame box ``(n, 3)`` of machine-frame ranges ``(3, n)``: points
    (``T + c·M``) or, ``point`` false, velocities (``c·M'``)."""
    t = m.table_origin if point else np.zeros(3)
    if m.carrier > 0:
        return t + lo.T, t + hi.T
    return t - hi.T, t - lo.T


def _speed_rows(run: _Run, idx: IntArray, s0: FloatArray, s1: FloatArray,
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


def _position_rows(st: SpatialNumbers, bb: SpatialBoxBounds, j_lo: FloatArray,
                   j_hi: FloatArray) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Enclosures of the position margins from the box bounds and the joints' enclosure
    ``[j_lo, j_hi]`` ``(n, 3)`` (:func:`pkmcheck.validate.generic.position_rows`)."""
    return position_rows(bb, st.limits, st.lam_bounds, j_lo, j_hi)


def _enclose(run: _Run, idx: IntArray, s0: FloatArray, s1: FloatArray
             ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, SpatialBoxBounds]:
    """Every margin's enclosure ``(rows, n)`` over pieces ``[s0, s1]`` of motions
    ``idx``, the joints' enclosure ``(n, 3)`` (box ∩ mean-value form) and the box
    bounds."""
    mech = run.mech
    rg = family_ranges(run.fam, run.curves, idx, s0, s1, second=False)
    p_lo, p_hi = _to_base(run.m, rg.lo, rg.hi, True)
    d_lo, d_hi = _to_base(run.m, rg.d_lo, rg.d_hi, False)
    bb = mech.box_bounds(p_lo, p_hi, (SERIAL_THRESHOLD, PARALLEL_THRESHOLD))
    rate = mech.rate_bounds(p_lo, p_hi, d_lo, d_hi)
    j_lo, j_hi = bb.joints_lo.copy(), bb.joints_hi.copy()
    # the mean-value form where the whole box is within every leg's reach (ρ is then
    # differentiable along the piece, dρ/ds within the rate bounds)
    mv = indices(np.all(bb.reach_lo >= 0.0, axis=1) & (s1 > s0))
    if mv.size:
        mid = 0.5 * (s0[mv] + s1[mv])
        pm = run.m.table_origin + run.m.carrier * run.curves.points(idx[mv], mid)
        rho_m, _ = mech.inverse_kinematics(pm)
        h = (0.5 * (s1[mv] - s0[mv]))[:, None]
        slope = np.maximum(np.abs(rate[0][mv]), np.abs(rate[1][mv]))
        with np.errstate(invalid="ignore", over="ignore"):
            j_lo[mv] = np.fmax(j_lo[mv], rho_m - h * slope)
            j_hi[mv] = np.fmin(j_hi[mv], rho_m + h * slope)
    rows = _position_rows(run.st, bb, j_lo, j_hi)
    rows.update(_speed_rows(run, idx, s0, s1, p_lo, p_hi, rate))
    lo, hi = margin_rows(run, idx, s0, s1, rows)
    return lo, hi, j_lo, j_hi, bb


# --- the fast pass: tiles, then one box per straight motion --------------------------


@dataclass(frozen=True, eq=False)
class _Fast:
    """What the fast pass found: the motions it accepted, and for the summary the
    accepted motions whose extremes it could not rule out (``candidates``, with the lower
    bounds ``lower (O, k)`` of the summary's objectives over their boxes) and the best
    values attained at points of accepted motions (``best (O,)``, motion, parameter)."""

    accepted: BoolArray
    candidates: IntArray
    lower: FloatArray
    best: FloatArray
    best_motion: IntArray
    best_s: FloatArray


def _objectives(st: SpatialNumbers, bb: SpatialBoxBounds, j_lo: FloatArray,
                j_hi: FloatArray) -> FloatArray:
    """Lower bounds ``(9, n)`` of what the summary minimizes: ρ_1..ρ_3, −ρ_1..−ρ_3,
    λ_1, −λ_3 and the least distance of a joint to its limit."""
    return np.vstack([j_lo.T, -j_hi.T, bb.lam_lo[:, 0], -bb.lam_hi[:, 1],
                      _least_margin(st, j_lo, j_hi)])


def _least_margin(st: SpatialNumbers, j_lo: FloatArray, j_hi: FloatArray) -> FloatArray:
    """``(n,)``: a lower bound of the least distance of a joint to its limits, for joints
    in ``[j_lo, j_hi]`` ``(n, 3)``, mm (column by column)."""
    lim = st.limits
    out: FloatArray = np.minimum(j_lo[:, 0] - lim[0, 0], lim[0, 1] - j_hi[:, 0])
    for i in (1, 2):
        out = np.minimum(out, np.minimum(j_lo[:, i] - lim[i, 0], lim[i, 1] - j_hi[:, i]))
    return out


_N_OBJ = 9
#: At most about this many tiles in the fast pass's grid (one enclosure each), and the
#: fewest straight motions for which the grid is made.
_TILE_CELLS = 1 << 15
_TILE_MIN = 4096


def _position_ok(st: SpatialNumbers, bb: SpatialBoxBounds) -> BoolArray:
    """``(K,)``: every position margin proven over the boxes (reach included)."""
    ok = np.ones(bb.reach_lo.shape[0], dtype=bool)
    for lo, _ in _position_rows(st, bb, bb.joints_lo, bb.joints_hi).values():
        ok &= lo >= -DECISION_EPS  # NaN: not proven
    return ok


def _row_bounds(m_lo: FloatArray, m_hi: FloatArray, d: FloatArray) -> FloatArray:
    """``max |(J⁻¹ d)_i|`` ``(k, 3)`` for ``J⁻¹`` in ``[m_lo, m_hi]`` ``(k, 3, 3)`` and
    vectors ``d`` ``(k, 3)`` (interval products, exact per entry since ``d`` is a
    point), column by column (reductions over an axis of 3 are slow)."""
    out = np.empty(d.shape)
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(3):
            lo = hi = np.zeros(d.shape[0])
            for j in range(3):
                a, b = m_lo[:, i, j] * d[:, j], m_hi[:, i, j] * d[:, j]
                lo, hi = lo + np.minimum(a, b), hi + np.maximum(a, b)
            out[:, i] = np.maximum(np.abs(lo), np.abs(hi))
    return out


def _speeds_ok(st: SpatialNumbers, m_lo: FloatArray, m_hi: FloatArray, u: FloatArray,
               feed: FloatArray) -> BoolArray:
    """``(k,)``: ``|ρ̇_i| = F |J⁻¹ u|_i`` within each maximum for ``J⁻¹`` in
    ``[m_lo, m_hi]`` ``(k, 3, 3)`` and unit directions ``u`` ``(k, 3)``."""
    top = _row_bounds(m_lo, m_hi, u)
    ok = np.ones(u.shape[0], dtype=bool)
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(3):
            ok &= 1.0 - top[:, i] * feed / st.vmax[i] >= -DECISION_EPS
    return ok


def _directions(m: Machine, a: FloatArray, e: FloatArray, length: FloatArray) -> FloatArray:
    """Unit base-frame directions ``(k, 3)`` of straight motions (0 if of no length)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(length[:, None] > 0, m.carrier * (e - a) / length[:, None], 0.0)


def _block3(x: FloatArray, fill: float, reduce: Callable[[FloatArray, FloatArray], FloatArray]
            ) -> FloatArray:
    """``reduce`` over each 2×2×2 block of tiles (``fill`` past the far edges), on the
    last three axes of ``x``."""
    pad = [(0, 0)] * (x.ndim - 3) + [(0, 1)] * 3
    p = np.pad(x, pad, constant_values=fill)
    out = p[..., :-1, :-1, :-1]
    for di, dj, dk in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, 1), (0, 1, 1),
                       (1, 1, 1)):
        out = reduce(out, p[..., di:p.shape[-3] - 1 + di, dj:p.shape[-2] - 1 + dj,
                            dk:p.shape[-1] - 1 + dk])
    return out


@dataclass(frozen=True, eq=False)
class _Tiles:
    """What the tile grid gives each straight motion it examined: accepted or not, its
    block of 2×2×2 tiles, and over each block the summary's lower bounds
    ``(9, blocks)`` and ``J⁻¹``'s entries ``[lo, hi]`` ``(blocks, 3, 3)``."""

    accepted: BoolArray
    cell: IntArray
    lower: FloatArray
    inv_lo: FloatArray
    inv_hi: FloatArray


def _tile_pass(m: Machine, st: SpatialNumbers, motions: Motions, lines: IntArray,
               lengths: FloatArray, feeds: FloatArray) -> _Tiles:
    """Accept the short straight motions ``lines`` that lie in a 2×2×2 block of proven
    tiles of a grid over their extent (at most about :data:`_TILE_CELLS` tiles, one
    enclosure each): a segment lies in its end points' box, which lies in the block.

    """
    none = _Tiles(np.zeros(lines.size, dtype=bool), np.zeros(lines.size, np.int64),
                  np.zeros((_N_OBJ, 0)), np.zeros((0, 3, 3)), np.zeros((0, 3, 3)))
    if lines.size < _TILE_MIN:  # the box pass alone is cheaper than the grid
        return none
    mech = cast(SpatialMechanism, m.mechanism)
    start, end = motions.start, motions.end
    # every motion's ends (a grid over more than the lines costs nothing in soundness),
    # column by column (a reduction over the rows of an (N, 3) array is ten times slower)
    g0 = np.array([min(start[:, k].min(), end[:, k].min()) for k in range(3)])
    g1 = np.array([max(start[:, k].max(), end[:, k].max()) for k in range(3)])
    if not (np.all(np.isfinite(g0)) and np.all(np.isfinite(g1))):
        return none
    ext = g1 - g0
    floor_h = max(float(ext.max()) / 64.0, 1e-3)
    h = max(floor_h, float(np.cbrt(np.prod(ext + floor_h) / _TILE_CELLS)))
    shape = tuple(int(v) for v in (ext / h).astype(np.int64) + 2)
    # padding: ≫ the rounding of floor((x − g0) / h) (relative 1e-16 of the coordinates)
    pad = 1e-7 * max(h, float(np.abs(g0).max()), float(np.abs(g1).max()), 1.0)
    grid = np.stack(np.meshgrid(*(np.arange(k) for k in shape), indexing="ij"), axis=-1)
    centre = g0 + (grid.reshape(-1, 3) + 0.5) * h
    t_lo, t_hi = _to_base(m, (centre - 0.5 * h - pad).T, (centre + 0.5 * h + pad).T, True)
    bb = mech.box_bounds(t_lo, t_hi, (SERIAL_THRESHOLD, PARALLEL_THRESHOLD))
    ok = _position_ok(st, bb).reshape(shape)
    cols = [mech.rate_bounds(t_lo, t_hi, np.tile(e, (t_lo.shape[0], 1)),
                             np.tile(e, (t_lo.shape[0], 1))) for e in np.eye(3)]
    # J⁻¹'s entries over each tile: column j is J⁻¹ e_j
    j_lo = np.stack([c[0] for c in cols], axis=-1).reshape(*shape, 9)
    j_hi = np.stack([c[1] for c in cols], axis=-1).reshape(*shape, 9)
    blk_ok = _block3(ok.astype(np.float64), 0.0, np.minimum).ravel() > 0.5
    blk_lo = _block3(np.moveaxis(np.nan_to_num(j_lo, nan=-np.inf), -1, 0), np.inf,
                     np.minimum).reshape(9, -1).T.reshape(-1, 3, 3)
    blk_hi = _block3(np.moveaxis(np.nan_to_num(j_hi, nan=np.inf), -1, 0), -np.inf,
                     np.maximum).reshape(9, -1).T.reshape(-1, 3, 3)
    obj = _objectives(st, bb, bb.joints_lo, bb.joints_hi).reshape(_N_OBJ, *shape)
    blk_obj = _block3(np.nan_to_num(obj, nan=-np.inf), np.inf, np.minimum).reshape(_N_OBJ, -1)
    # the feed each block holds whatever the direction: |ρ̇_i| = |m_i·Ṗ| ≤ ‖m_i‖ F, and
    # ‖m_i‖ ≤ √Σ_j max|J⁻¹_ij| (a motion above it is checked by its own direction)
    with np.errstate(divide="ignore", invalid="ignore"):
        row = np.sqrt((np.maximum(np.abs(blk_lo), np.abs(blk_hi)) ** 2).sum(axis=2))
        held = np.nan_to_num((st.vmax * (1.0 + DECISION_EPS) / row).min(axis=1), nan=0.0)
    # every motion in slices (views, no gathers); the arcs are dropped at the end
    n = len(motions)
    acc = np.zeros(n, dtype=bool)
    cell = np.zeros(n, np.int64)
    inv_h = 1.0 / h  # the tiles' padding covers the rounding of the product
    for b0 in range(0, n, _BLOCK):
        sl = slice(b0, min(n, b0 + _BLOCK))
        a, e = start[sl], end[sl]
        c = np.zeros(a.shape[0], np.int64)
        fits = np.ones(a.shape[0], dtype=bool)
        for k in range(3):  # per axis: the two ends' tiles at most one apart
            # x − g0 ≥ 0: truncation is the floor
            ia = ((a[:, k] - g0[k]) * inv_h).astype(np.int64)
            ie = ((e[:, k] - g0[k]) * inv_h).astype(np.int64)
            fits &= np.abs(ia - ie) <= 1
            c = c * shape[k] + np.minimum(ia, ie)
        fits &= blk_ok[c]
        fast = feeds[sl] <= held[c]
        slow = indices(fits & ~fast)
        if slow.size:
            u = _directions(m, a[slow], e[slow], lengths[sl][slow])
            fast[slow] = _speeds_ok(st, blk_lo[c[slow]], blk_hi[c[slow]], u, feeds[sl][slow])
        acc[sl] = fits & fast
        cell[sl] = c
    return _Tiles(acc[lines], cell[lines], blk_obj, blk_lo, blk_hi)


def _line_objectives(m: Machine, st: SpatialNumbers, a: FloatArray, e: FloatArray,
                     slope: FloatArray, j_lo: FloatArray, j_hi: FloatArray, lam: FloatArray
                     ) -> FloatArray:
    """The summary's lower bounds ``(9, k)`` over straight motions from ``a`` to ``e``
    (machine points ``(k, 3)``) wholly within reach: the joints' box enclosure
    ``[j_lo, j_hi]`` intersected with the mean-value form ``ρ(mid) ± slope/2``
    (``slope`` ``(k, 3)`` bounds ``|dρ/ds|`` along the motion, ``s`` its fraction), and
    the λ rows ``lam`` ``(2, k)`` as given."""
    mech = cast(SpatialMechanism, m.mechanism)
    rho_m, _ = mech.inverse_kinematics(m.table_origin + m.carrier * 0.5 * (a + e))
    with np.errstate(invalid="ignore", over="ignore"):
        lo = np.fmax(j_lo, rho_m - 0.5 * slope)
        hi = np.fmin(j_hi, rho_m + 0.5 * slope)
    return np.vstack([lo.T, -hi.T, lam, _least_margin(st, lo, hi)])


def _box_pass(m: Machine, st: SpatialNumbers, motions: Motions, idx: IntArray,
              lengths: FloatArray, feeds: FloatArray) -> tuple[BoolArray, FloatArray]:
    """Check the straight motions ``idx`` as the box of their ends each (blocks of
    :data:`_BLOCK`): the accepted mask and the summary's lower bounds ``(9, k)`` over
    them (:func:`_line_objectives`)."""
    mech = cast(SpatialMechanism, m.mechanism)
    ok = np.zeros(idx.size, dtype=bool)
    obj = np.empty((_N_OBJ, idx.size))
    for b0 in range(0, idx.size, _BLOCK):
        blk = idx[b0:b0 + _BLOCK]
        a, e = motions.start[blk], motions.end[blk]
        p_lo, p_hi = _to_base(m, np.minimum(a, e).T, np.maximum(a, e).T, True)
        bb = mech.box_bounds(p_lo, p_hi, (SERIAL_THRESHOLD, PARALLEL_THRESHOLD))
        d = m.carrier * (e - a)  # dP/ds along the line
        r_lo, r_hi = mech.rate_bounds(p_lo, p_hi, d, d)
        length = lengths[blk]
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # ∞: not reached
            slope = np.maximum(np.abs(r_lo), np.abs(r_hi))
            speed = np.where(length[:, None] > 0, slope / length[:, None], 0.0) * feeds[blk, None]
            fine = np.all(1.0 - speed / st.vmax >= -DECISION_EPS, axis=1)
        good = _position_ok(st, bb) & fine
        ok[b0:b0 + _BLOCK] = good
        lam = np.vstack([bb.lam_lo[:, 0], -bb.lam_hi[:, 1]])
        obj[:, b0:b0 + _BLOCK] = np.where(
            good, _line_objectives(m, st, a, e, slope, bb.joints_lo, bb.joints_hi, lam), -np.inf)
    return ok, obj


def _tiled_objectives(m: Machine, st: SpatialNumbers, motions: Motions, idx: IntArray,
                      cell: IntArray, tiles: _Tiles) -> FloatArray:
    """The summary's lower bounds ``(9, k)`` over tile-accepted straight motions ``idx``
    (their blocks ``cell``) without another enclosure: the joints' mean-value form with
    ``|dρ/ds|`` from the block's ``J⁻¹`` (:func:`_line_objectives`), λ from the block."""
    out = np.empty((_N_OBJ, idx.size))
    inf = np.full((min(_BLOCK, idx.size), 3), np.inf)
    for b0 in range(0, idx.size, _BLOCK):
        blk, c = idx[b0:b0 + _BLOCK], cell[b0:b0 + _BLOCK]
        a, e = motions.start[blk], motions.end[blk]
        d = m.carrier * (e - a)
        slope = _row_bounds(tiles.inv_lo[c], tiles.inv_hi[c], d)
        k = blk.size
        out[:, b0:b0 + _BLOCK] = _line_objectives(m, st, a, e, slope, -inf[:k], inf[:k],
                                                  tiles.lower[6:8, c])
    return out


def _fast_pass(m: Machine, st: SpatialNumbers, motions: Motions, lengths: FloatArray,
               feeds: FloatArray) -> _Fast:
    """Accept straight motions by the tile grid (:func:`_tile_pass`), then by their own
    boxes (:func:`_box_pass`); and keep, for the summary, the accepted motions whose
    lower bounds could beat a value attained on an accepted motion."""
    n = len(motions)
    accepted = np.zeros(n, dtype=bool)
    lines = indices(np.asarray(motions.kind < MotionKind.ARC))
    tiles = _tile_pass(m, st, motions, lines, lengths, feeds)
    by_tile = tiles.accepted
    tiled, cell = lines[by_tile], tiles.cell[by_tile]
    accepted[tiled] = True
    best = np.full(_N_OBJ, np.inf)
    best_m = np.zeros(_N_OBJ, np.int64)
    best_s = np.zeros(_N_OBJ)

    def seed(mots: IntArray, lower: FloatArray) -> None:
        """Attained values at the ends of each objective's most promising motion."""
        nonlocal best, best_m, best_s
        if mots.size == 0:
            return
        at = mots[np.argmin(lower, axis=1)]
        for s_end, pts in ((0.0, motions.start[at]), (1.0, motions.end[at])):
            got = _point_objectives(m, st, pts)[np.arange(_N_OBJ), np.arange(_N_OBJ)]
            better = got < best
            best, best_m = np.where(better, got, best), np.where(better, at, best_m)
            best_s = np.where(better, s_end, best_s)

    def threshold() -> FloatArray:
        out: FloatArray = best - _summary_tol(best[:, None])[:, 0]
        return out

    # the tiled motions: their blocks' bounds, then their own where those may win
    cand_t = np.zeros(0, np.int64)
    low_t = np.zeros((_N_OBJ, 0))
    if tiled.size:
        used = np.zeros(tiles.lower.shape[1], dtype=bool)
        used[cell] = True
        ub = indices(used)
        first = np.full(tiles.lower.shape[1], -1, np.int64)
        first[cell[::-1]] = tiled[::-1]  # a motion of each used block
        seed(first[ub], tiles.lower[:, ub])
        # a point of every block that may still hold an extreme: tighter best values
        doubt = ub[np.any(tiles.lower[:, ub] < threshold()[:, None], axis=0)]
        if doubt.size:
            got = _point_objectives(m, st, motions.start[first[doubt]])
            at = np.argmin(got, axis=1)
            val = got[np.arange(_N_OBJ), at]
            better = val < best
            best = np.where(better, val, best)
            best_m = np.where(better, first[doubt][at], best_m)
            best_s = np.where(better, 0.0, best_s)
        maybe = indices(np.any(tiles.lower < threshold()[:, None], axis=0)[cell])
        cand_t = tiled[maybe]
        low_t = _tiled_objectives(m, st, motions, cand_t, cell[maybe], tiles)
        seed(cand_t, low_t)
        # those their block's J⁻¹ leaves in doubt: their own boxes (tighter slopes)
        close = indices(np.any(low_t < threshold()[:, None], axis=0))
        cand_t = cand_t[close]
        _, low_t = _box_pass(m, st, motions, cand_t, lengths, feeds)
    rest_lines = lines[~by_tile]
    ok, low_r = _box_pass(m, st, motions, rest_lines, lengths, feeds)
    accepted[rest_lines[ok]] = True
    cand = np.concatenate([cand_t, rest_lines[ok]])
    lower = np.concatenate([low_t, low_r[:, ok]], axis=1)
    seed(cand, lower)
    keep = indices(np.any(lower < threshold()[:, None], axis=0))
    return _Fast(accepted, cand[keep], lower[:, keep], best, best_m, best_s)


def _point_objectives(m: Machine, st: SpatialNumbers, pts: FloatArray) -> FloatArray:
    """The summary's objectives ``(9, n)`` at machine points ``(n, 3)``; ``+∞`` where
    a leg does not reach."""
    mech = cast(SpatialMechanism, m.mechanism)
    p = m.table_origin + m.carrier * pts
    bb = mech.box_bounds(p, p, (SERIAL_THRESHOLD, PARALLEL_THRESHOLD))
    rho, ok = mech.inverse_kinematics(p)
    obj = _objectives(st, bb, rho, rho)
    return np.where(ok & np.all(bb.reach_lo >= 0.0, axis=1), obj, np.inf)


def _summary_tol(best: FloatArray) -> FloatArray:
    """How close the summary's extremes ``best`` ``(9, k)`` get: 1e-6 mm for the joints
    and their margin, 1e-6 relative for λ (floored at 1e-9)."""
    out = np.full(best.shape, 1e-6)
    with np.errstate(invalid="ignore"):
        lam = np.abs(best[6:8])
        out[6:8] = np.where(np.isfinite(lam), np.maximum(1e-6 * lam, 1e-9), 1e-6)
    return out


# --- branch and bound ----------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Found:
    """A branch and bound's result per group and objective ``(G, O)``: the least value
    attained (``+∞``: no valid point), where, and the least lower bound (an outer
    bound of the true minimum)."""

    value: FloatArray
    motion: IntArray
    s: FloatArray
    lower: FloatArray
    capped: bool


def _minimize(
    bound: Callable[[IntArray, FloatArray, FloatArray, IntArray, bool], FloatArray],
    speed_bound: FloatArray,
    group: IntArray,
    motion: IntArray,
    s0: FloatArray,
    s1: FloatArray,
    value: FloatArray,
    at_m: IntArray,
    at_s: FloatArray,
    tol: Callable[[FloatArray, IntArray], FloatArray],
) -> _Found:
    """Minimize O objectives over the pieces of G groups, vectorised over all pieces.

    ``bound(motion, s0, s1, group, point)`` gives ``(O, k)``: lower bounds over pieces
    (``−∞`` undecided, ``+∞`` no valid point there), or, ``point`` true and ``s0 = s1``,
    the values at points (``+∞`` where invalid). Starting from the attained ``value``
    ``(G, O)`` (at motion ``at_m``, parameter ``at_s``), each round evaluates every
    piece's bound and the value at its midpoint, drops the pieces that cannot beat the
    best by more than ``tol(best, group)`` (``(O, k)``, the pieces' best values and
    groups), and halves the others; a piece no longer than
    :data:`FLOOR_MM` of path is left with its lower bound counted in ``lower``.
    """
    value, at_m, at_s = value.copy(), at_m.copy(), at_s.copy()
    g_n, o_n = value.shape
    lower = np.full((g_n, o_n), np.inf)
    capped = False

    def live_of(lb: FloatArray, grp: IntArray) -> BoolArray:
        best = value[grp].T  # (O, k)
        with np.errstate(invalid="ignore"):
            thr = np.where(np.isfinite(best), best - tol(best, grp), np.inf)
        out: BoolArray = lb < thr
        return out

    def attain(mot: IntArray, at: FloatArray, grp: IntArray) -> None:
        """Fold the values at points ``(mot, at)`` into the best of their groups."""
        pv = bound(mot, at, at, grp, True)
        for o in range(o_n):  # the few objectives, not the pieces
            v = pv[o]
            fin = indices(np.isfinite(v))
            if fin.size == 0:
                continue
            order = fin[np.lexsort((v[fin], grp[fin]))]
            first = order[np.r_[True, grp[order][1:] != grp[order][:-1]]]
            g = grp[first]
            better = v[first] < value[g, o]
            g, first = g[better], first[better]
            value[g, o] = v[first]
            at_m[g, o] = mot[first]
            at_s[g, o] = at[first]

    for rnd in range(_MAX_ROUNDS):
        if motion.size == 0:
            break
        lb = bound(motion, s0, s1, group, False)
        # points only on the pieces that may still beat the best (a point's value costs
        # as much as a piece's bound)
        cand = indices(np.asarray(live_of(lb, group).any(axis=0), dtype=bool))
        if cand.size:
            mc, a, b, gc = motion[cand], s0[cand], s1[cand], group[cand]
            if rnd == 0:  # the ends of the first pieces too (every later end is a midpoint)
                attain(np.concatenate([mc, mc, mc]), np.concatenate([a, 0.5 * (a + b), b]),
                       np.concatenate([gc, gc, gc]))
            else:
                attain(mc, 0.5 * (a + b), gc)
        live = live_of(lb, group)
        floor = (s1 - s0) * speed_bound[motion] <= FLOOR_MM
        done = live & floor[None, :]
        if done.any():
            r, c = np.nonzero(done)
            np.minimum.at(lower, (group[c], r), lb[r, c])
        keep = indices(live.any(axis=0) & ~floor)
        if keep.size == 0:
            motion = motion[:0]
            break
        if 2 * keep.size > _MAX_PIECES:
            r, c = np.nonzero(live[:, keep])
            np.minimum.at(lower, (group[keep][c], r), lb[r, keep[c]])
            capped = True
            motion = motion[:0]
            break
        m_, a, b, gr = motion[keep], s0[keep], s1[keep], group[keep]
        half = 0.5 * (a + b)
        motion = np.concatenate([m_, m_])
        s0, s1 = np.concatenate([a, half]), np.concatenate([half, b])
        group = np.concatenate([gr, gr])
    if motion.size:  # rounds spent
        capped = True
        lb = bound(motion, s0, s1, group, False)
        for o in range(o_n):
            np.minimum.at(lower[:, o], group, lb[o])
    return _Found(value, at_m, at_s, np.minimum(lower, value), capped)


# --- worst values ----------------------------------------------------------------------


def _worsts(run: PaveRun, rec: Records) -> Worsts:
    """Per stretch, the point where its margin row is least (certified to
    :data:`_TOL_ABS`), the declared quantity there, the declared limit and the least
    lower bound of the margin over the stretch."""
    sp = cast(_Run, run)
    lay = sp.lay
    k = rec.kind.size
    reach = indices(sp.reach_rows)
    legs = sp.leg_rows
    row_tol = np.array([_TOL_ABS.get(lay.margins[r].quantity, _TOL_DEFAULT)
                        for r in range(lay.n_sub)])

    def bound(mo: IntArray, a: FloatArray, b: FloatArray, gr: IntArray, point: bool
              ) -> FloatArray:
        lo, _ = sp.enclose(mo, a, b)
        row = rec.kind[gr]
        g = lo[row, np.arange(mo.size)]
        r_lo = lo[reach].min(axis=0)
        if point:  # a point counts if it is one of the mechanism's, for a leg row
            return np.where(legs[row] & (r_lo < 0.0), np.inf, g)[None, :]
        return np.where(legs[row] & (r_lo < -DECISION_EPS), -np.inf, g)[None, :]

    def tol(best: FloatArray, gr: IntArray) -> FloatArray:
        out: FloatArray = row_tol[rec.kind[gr]][None, :]
        return out

    s_w, g_w, low = np.empty(k), np.empty(k), np.empty(k)
    for b0 in range(0, k, _STRETCHES):  # batches: each search's pieces stay bounded
        sl = slice(b0, min(k, b0 + _STRETCHES))
        g = np.arange(sl.start, sl.stop)
        found = _minimize(bound, sp.curves.speed_bound, g, rec.motion[sl], rec.s0[sl],
                          rec.s1[sl], np.full((k, 1), np.inf), np.zeros((k, 1), np.int64),
                          rec.s0[:, None].copy(), tol)
        s_w[sl], g_w[sl], low[sl] = found.s[sl, 0], found.value[sl, 0], found.lower[sl, 0]
    # a stretch with no valid point at all (a sliver at a reach limit): its lower end
    none = ~np.isfinite(g_w)
    if none.any():
        lo, _ = sp.enclose(rec.motion[none], rec.s0[none], rec.s0[none])
        g_w[none] = lo[rec.kind[none], np.arange(int(none.sum()))]
        s_w[none] = rec.s0[none]
    worst = quantities(run, rec, s_w, g_w)
    limit = np.array([lay.margins[r].limit(sp.st) for r in rec.kind.tolist()], np.float64)
    # the true least margin is at least the pieces' bounds and the attained value less
    # the search's tolerance: max_feed read from it never promises more than is held
    outer = np.fmin(low, g_w - row_tol[rec.kind])
    return s_w, worst, limit, outer


# --- the summary -----------------------------------------------------------------------


def _piece_objectives(st: SpatialNumbers, j_lo: FloatArray, j_hi: FloatArray,
                      bb: SpatialBoxBounds) -> FloatArray:
    """The summary's lower bounds ``(9, k)`` over pieces from their enclosures: ``−∞``
    where the reach is not proven (undecided), ``+∞`` where a leg is proven not to
    reach (no point of the mechanism there)."""
    obj = np.nan_to_num(_objectives(st, bb, j_lo, j_hi), nan=-np.inf)
    out = np.where(np.all(bb.reach_lo >= -DECISION_EPS, axis=1), obj, -np.inf)
    return np.where(np.any(bb.reach_hi < -DECISION_EPS, axis=1), np.inf, out)


def _summary(m: Machine, st: SpatialNumbers, paths: Paths, fast: _Fast, rest: IntArray,
             rest_lower: FloatArray
             ) -> tuple[tuple[dict[str, tuple[float, float]] | None, float | None,
                              tuple[float, float] | None], bool]:
    """The program's joint ranges, least joint margin and λ range (λ_1 min, λ_3 max),
    certified by :func:`_minimize` over the fast pass's candidates and the motions it
    did not accept (``rest``, whose whole-motion lower bounds are ``rest_lower``
    ``(9, k)``) that could beat them (reachable points only)."""
    n = len(paths)
    if n == 0:
        return (None, None, None), False
    best = fast.best.copy()
    thr = np.where(np.isfinite(best), best - _summary_tol(best[:, None])[:, 0], np.inf)
    cand = fast.candidates[np.any(fast.lower < thr[:, None], axis=0)]
    todo = np.union1d(cand, rest[np.any(rest_lower < thr[:, None], axis=0)])
    best_m, best_s = fast.best_motion.copy(), fast.best_s.copy()
    curves = paths.curves(todo)
    run = _Run(m, Family.of(curves, np.eye(3), np.zeros(3)), curves, np.zeros(todo.size),
               st, todo)

    def bound(mo: IntArray, a: FloatArray, b: FloatArray, gr: IntArray, point: bool
              ) -> FloatArray:
        if point:
            return _point_objectives(m, st, curves.points(mo, a))
        _, _, j_lo, j_hi, bb = _enclose(run, mo, a, b)
        return _piece_objectives(st, j_lo, j_hi, bb)

    k = todo.size
    found = _minimize(bound, curves.speed_bound, np.zeros(k, np.int64), np.arange(k),
                      np.zeros(k), np.ones(k), best[None, :], best_m[None, :],
                      best_s[None, :], lambda b, _: _summary_tol(b))
    v = found.value[0]
    if not np.all(np.isfinite(v[:6])):  # no reachable point at all
        return (None, None, None), found.capped
    joints = {f"rho{i + 1}": (float(v[i]), float(-v[3 + i])) for i in range(3)}
    return (joints, float(v[8]), (float(v[6]), float(-v[7]))), found.capped


# --- the certification -----------------------------------------------------------------


def certify_spatial(m: Machine, paths: Paths, feeds: FloatArray) -> GenericOutcome:
    """Certify every motion of ``paths`` on the spatial machine ``m``.

    Parameters
    ----------
    m
        A resolved machine whose mechanism is a
        :class:`~pkmcheck.mechanisms.spatial.SpatialMechanism` (``table_origin`` (3,),
        ``limits`` (3, 2) of ρ_1..ρ_3, mm).
    paths
        The program's motions as exact curves (machine coordinates, mm).
    feeds : (N,)
        Each motion's effective feed, mm/min.

    Returns
    -------
    GenericOutcome
        The violations (by motion and parameter), whether a refinement budget was
        spent, and the summary's certified extremes.

    Raises
    ------
    PkmcheckError
        If a check added at run time is in force (its enclosures are planar).
    """
    extra = [c.kind for c in checks()[len(BUILTIN):]]
    if extra:
        raise PkmcheckError(f"the check {extra[0]!r} added at run time is planar: it cannot "
                            "be applied on a spatial machine")
    st = numbers(m)
    fast = _fast_pass(m, st, paths.motions, paths.length, feeds)
    rest = indices(~fast.accepted)
    curves = paths.curves(rest)
    run = _Run(m, Family.of(curves, np.eye(3), np.zeros(3)), curves, feeds[rest], st, rest)
    # the whole motions' enclosures: the paving's first round and the summary's bounds
    k = rest.size
    lo, hi, j_lo, j_hi, bb = _enclose(run, np.arange(k), np.zeros(k), np.ones(k))
    pieces, capped = pave_pieces(run, (lo, hi))
    stretches = merge_stretches(pieces)
    order = np.lexsort((stretches.kind, stretches.s0, stretches.motion))
    rec = Records(stretches.kind[order], stretches.motion[order], stretches.s0[order],
                  stretches.s1[order])
    violations = write_violations(run, paths.motions, rec, _worsts, rest)
    (joints, margin, lam), summary_capped = _summary(m, st, paths, fast, rest,
                                                     _piece_objectives(st, j_lo, j_hi, bb))
    return GenericOutcome(violations, capped or summary_capped, joints, margin, lam)

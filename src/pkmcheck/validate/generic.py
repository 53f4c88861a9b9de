"""Certification of a morphology the compiled closed-form enclosures do not know.

For a mechanism whose :attr:`~pkmcheck.mechanisms.base.Mechanism.kernel` is ``None``,
every motion is paved in ``s`` as the closed-form path paves it (:mod:`pkmcheck.validate`),
with enclosures built from the mechanism's own interval hooks instead of closed forms:

- the machine point ``M`` and its derivative over a piece ``[s0, s1]``: the certified
  ranges of :func:`pkmcheck.curves.family_ranges` (exact along lines, natural ∩
  mean-value forms along arcs, Bernstein ranges along splines), so the table points
  ``P = T + c M_xy`` of the piece lie in an axis-aligned box and their ``s``-derivatives
  in another;
- every position margin (reach, joint limits, the λ bounds, the singularity thresholds)
  over that box: :meth:`~pkmcheck.mechanisms.base.Mechanism.box_bounds`;
- the joints' ``s``-rates over the two boxes:
  :meth:`~pkmcheck.mechanisms.base.Mechanism.rate_bounds`; a joint's speed is its rate
  times ``F / |M'(s)|``, bounded with the least and the greatest path speed of the piece;
- Z and its speed from the ranges of ``M_z`` and ``M_z'``.

The decision is the closed-form path's: a margin is proven where its lower bound is
≥ −ε (:data:`~pkmcheck.validate.setup.DECISION_EPS`), violated where its upper bound is
< −ε, and a piece with an undecided margin is halved until it is no longer than
:data:`~pkmcheck.validate.setup.FLOOR_MM` of path, where it counts as violating. A kind
that needs the mechanism is decided only where both chains are proven to reach, and is
not reported where a chain is proven not to (there the mechanism does not exist); at the
floor it is reported only where the reach is proven. So no stretch of a violation hides
between pieces, whatever the morphology, as long as its hooks are certified enclosures.

What differs from the closed-form path, stated: the worst value of each stretch and the
program-wide extremes of the summary are the most extreme of the values at 65 points of
each stretch (33 of each motion for the summary), inner bounds of the true extremes
rather than extremes certified to 1e-6; a joint-speed stretch's ``max_feed`` is taken
from the enclosures' lower bounds over 64 pieces of it, an outer bound (it may promise
less than the joints hold, never more); and there is no fast pass (every motion is
paved).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.curves import Curves, Family, Paths, family_ranges
from pkmcheck.frames import machine_to_program
from pkmcheck.gcode.motions import Motions
from pkmcheck.mechanisms.base import BoxBounds
from pkmcheck.mechanisms.parsed import Machine
from pkmcheck.report import Violation, ViolationKind
from pkmcheck.validate.pave import Records, merge_stretches
from pkmcheck.validate.setup import (
    DECISION_EPS,
    FLOOR_MM,
    PARALLEL_THRESHOLD,
    SERIAL_THRESHOLD,
)

__all__ = ["GenericOutcome", "certify"]

#: The margins of the generic paving, one per (kind, joint, side), in this order; each is
#: ≥ 0 exactly where its check holds (the same checks as the closed-form path's rows).
_ROWS: tuple[tuple[ViolationKind, str | None, str], ...] = (
    ("unreachable", "rho1", "reach"),
    ("unreachable", "rho2", "reach"),
    ("serial_singularity", "rho1", "cos"),
    ("serial_singularity", "rho2", "cos"),
    ("joint_limit", "rho1", "low"),
    ("joint_limit", "rho1", "high"),
    ("joint_limit", "rho2", "low"),
    ("joint_limit", "rho2", "high"),
    ("lambda_min", None, "lambda1"),
    ("lambda_max", None, "lambda2"),
    ("parallel_singularity", None, "delta"),
    ("z_limit", "rho3", "low"),
    ("z_limit", "rho3", "high"),
    ("joint_speed", "rho1", "speed"),
    ("joint_speed", "rho2", "speed"),
    ("joint_speed", "rho3", "speed"),
)
_N = len(_ROWS)
#: Rows that need the mechanism (decided only where both chains reach).
_LEG = np.array([k not in ("unreachable", "z_limit") and a != "rho3" for k, a, _ in _ROWS])
_REACH = np.array([k == "unreachable" for k, _, _ in _ROWS])
#: Rounds of halving before the budget is spent (2⁻⁶⁰ of a motion is below any floor).
_MAX_ROUNDS = 60
#: Most pieces one round examines; beyond it the undecided pieces are reported.
_MAX_PIECES = 1 << 20
#: Points of each stretch at which its worst value is looked for.
_WORST_SAMPLES = 65
#: Points of each motion at which the summary's extremes are taken.
_SUMMARY_SAMPLES = 33


@dataclass(frozen=True, eq=False)
class GenericOutcome:
    """What the generic paving found.

    Attributes
    ----------
    violations
        The report's violations, by motion and parameter.
    capped
        Whether the refinement budget was spent (undecided pieces reported).
    joints
        ``{rho1, rho2, rho3: (min, max)}`` over every reachable point sampled, mm, or
        ``None`` without motions.
    margin_mm
        The smallest distance of a joint to its limit over the points sampled, mm.
    lam
        ``(min λ_1, max λ_2)`` over the points sampled.
    """

    violations: list[Violation]
    capped: bool
    joints: dict[str, tuple[float, float]] | None
    margin_mm: float | None
    lam: tuple[float, float] | None


def _boxes(m: Machine, fam: Family, curves: Curves, idx: IntArray, s0: FloatArray,
           s1: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray,
                                    FloatArray, FloatArray]:
    """Table-point box, its ``s``-derivative box (each ``(n, 2)``, mm) and the ranges of
    ``z`` and ``z'`` ``(2, n)`` over pieces ``[s0, s1]`` of motions ``idx``."""
    rg = family_ranges(fam, curves, idx, s0, s1, second=False)
    c, t = m.carrier, m.table_origin
    if c > 0:
        p_lo, p_hi = t + rg.lo[:2].T, t + rg.hi[:2].T
        d_lo, d_hi = rg.d_lo[:2].T, rg.d_hi[:2].T
    else:
        p_lo, p_hi = t - rg.hi[:2].T, t - rg.lo[:2].T
        d_lo, d_hi = -rg.d_hi[:2].T, -rg.d_lo[:2].T
    return (p_lo, p_hi, d_lo, d_hi, np.stack([rg.lo[2], rg.hi[2]]),
            np.stack([rg.d_lo[2], rg.d_hi[2]]))


def _abs_range(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The range of ``|x|`` for ``x ∈ [lo, hi]``."""
    top = np.maximum(np.abs(lo), np.abs(hi))
    low = np.where((lo <= 0.0) & (hi >= 0.0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    return low, top


def _path_speeds(curves: Curves, idx: IntArray, s0: FloatArray, s1: FloatArray
                 ) -> tuple[FloatArray, FloatArray]:
    """The least and the greatest ``|M'(s)|`` over each piece, mm (``r`` is affine in
    ``s`` on arcs, so the path speed is extreme at an end; splines: their own bounds)."""
    least = curves.least_tangent_norms(idx, s0, s1)
    most = np.maximum(curves.tangent_norms(idx, s0), curves.tangent_norms(idx, s1))
    spl = indices(curves.is_spline[idx])
    if spl.size:
        most[spl] = curves.most_speeds(idx[spl], s0[spl], s1[spl])
    return least, most


def _speeds(m: Machine, p_lo: FloatArray, p_hi: FloatArray, rate: tuple[FloatArray, FloatArray],
            dz: FloatArray, feed: FloatArray, least: FloatArray, most: FloatArray,
            cone: FloatArray | None) -> list[tuple[FloatArray, FloatArray]]:
    """The joint-speed margins' enclosures ``1 − |ρ̇_i| / ρ̇_max,i`` of the three joints.

    ``|ρ̇_i| = |dρ_i/ds| · F / |M'(s)|``: its upper bound divides by the least path speed,
    its lower bound by the greatest. Where the path speed may vanish (a cusp of a spline)
    the upper bound is also ``‖m_i‖ F``: the table's speed is at most the feed, and
    ``‖m_i‖₂ ≤ max |m_i · d|`` over ``d ∈ [−1, 1]²`` (the mechanism's rate bounds); Z's is
    ``F``. On a spline, ``cone`` ``(3, n)`` bounds ``|m_i · M'| / |M'|`` without dividing
    by ``|M'|`` (:func:`_cone_bounds`). A piece along which the machine point does not
    move (``|M'| = 0``) moves no joint.
    """
    r_lo, r_hi = rate
    ones = np.ones(p_lo.shape)
    u_lo, u_hi = m.mechanism.rate_bounds(p_lo, p_hi, -ones, ones)
    row_norm = np.maximum(np.abs(u_lo), np.abs(u_hi))
    out = []
    for i in range(3):
        a_lo, a_hi = _abs_range(r_lo[:, i], r_hi[:, i]) if i < 2 else _abs_range(dz[0], dz[1])
        cap = feed * (row_norm[:, i] if i < 2 else 1.0)
        if cone is not None:
            cap = np.fmin(cap, feed * cone[i])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            top = np.fmin(np.where(a_hi > 0, a_hi * feed / least, 0.0), cap)
            low = np.where(most > 0, a_lo * feed / most, 0.0)
        top = np.where(most > 0, top, 0.0)
        vmax = m.max_joint_speed[i]
        out.append((1.0 - top / vmax, 1.0 - low / vmax))
    return out


def _cone_bounds(m: Machine, curves: Curves, idx: IntArray, p_lo: FloatArray,
                 p_hi: FloatArray) -> FloatArray | None:
    """On splines, bounds ``(3, n)`` of ``|m_i · M'(s)| / |M'(s)|`` over the pieces, that
    stay finite where ``|M'|`` vanishes (a cusp: a G5 at rest at an end), else ∞.

    ``M'`` is a quadratic Bézier curve with control vectors ``c_k = 3 (P_{k+1} − P_k)``, a
    combination ``Σ w_k c_k`` with ``w_k ≥ 0``, so its direction is ``v / |v|`` for ``v``
    in the hull of the unit vectors ``ĉ_k`` of the nonzero ones; where every two of them
    make ``ĉ_j · ĉ_k ≥ γ > 0``, ``|v|² ≥ γ`` and ``|m_i · M'| / |M'| ≤ max_k |m_i · ĉ_k| / √γ``
    (``m_i`` over the table-point box: the mechanism's rate bounds; Z's row is ``e_z``).
    """
    if curves.spline is None or curves.c1 is None or curves.c2 is None:
        return None
    n = idx.size
    out = np.full((3, n), np.inf)
    k = indices(curves.spline[idx])
    if k.size == 0:
        return None
    mk = idx[k]
    pts = (curves.base[mk], curves.c1[mk], curves.c2[mk], curves.base[mk] + curves.lin[mk])
    vec = [b - a for a, b in itertools.pairwise(pts)]
    norm = [np.sqrt((v * v).sum(axis=1)) for v in vec]
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = [np.where(nv[:, None] > 0, v / nv[:, None], np.nan) for v, nv in zip(vec, norm,
                                                                                 strict=True)]
    gamma = np.full(k.size, 1.0)
    for a in range(3):
        for b in range(a + 1, 3):
            dot = (unit[a] * unit[b]).sum(axis=1)
            gamma = np.fmin(gamma, dot)  # a zero control vector (NaN) takes no part
    ok = gamma > 0
    sign = -1.0 if m.carrier < 0 else 1.0
    best = np.zeros((3, k.size))
    for u in unit:
        d = np.nan_to_num(sign * u[:, :2])
        r_lo, r_hi = m.mechanism.rate_bounds(p_lo[k], p_hi[k], d, d)
        best[:2] = np.maximum(best[:2], np.maximum(np.abs(r_lo), np.abs(r_hi)).T)
        best[2] = np.maximum(best[2], np.abs(np.nan_to_num(u[:, 2])))
    with np.errstate(divide="ignore", invalid="ignore"):
        out[:, k] = np.where(ok, best / np.sqrt(np.where(ok, gamma, 1.0)), np.inf)
    return out


def _margins(m: Machine, bb: BoxBounds, z: FloatArray,
             speeds: list[tuple[FloatArray, FloatArray]]) -> tuple[FloatArray, FloatArray]:
    """Enclosures ``(lo, hi)`` of every row of :data:`_ROWS`, each ``(rows, n)``."""
    lim = m.limits
    lam_min, lam_max = m.lambda_bounds
    rows = [
        (bb.reach_lo[:, 0], bb.reach_hi[:, 0]),
        (bb.reach_lo[:, 1], bb.reach_hi[:, 1]),
        (bb.serial_lo[:, 0], bb.serial_hi[:, 0]),
        (bb.serial_lo[:, 1], bb.serial_hi[:, 1]),
        (bb.joints_lo[:, 0] - lim[0, 0], bb.joints_hi[:, 0] - lim[0, 0]),
        (lim[0, 1] - bb.joints_hi[:, 0], lim[0, 1] - bb.joints_lo[:, 0]),
        (bb.joints_lo[:, 1] - lim[1, 0], bb.joints_hi[:, 1] - lim[1, 0]),
        (lim[1, 1] - bb.joints_hi[:, 1], lim[1, 1] - bb.joints_lo[:, 1]),
        (bb.lam_lo[:, 0] / lam_min - 1.0, bb.lam_hi[:, 0] / lam_min - 1.0),
        (1.0 - bb.lam_hi[:, 1] / lam_max, 1.0 - bb.lam_lo[:, 1] / lam_max),
        (bb.parallel_lo, bb.parallel_hi),
        (z[0] - lim[2, 0], z[1] - lim[2, 0]),
        (lim[2, 1] - z[1], lim[2, 1] - z[0]),
        *speeds,
    ]
    lo = np.nan_to_num(np.stack([r[0] for r in rows]), nan=-np.inf)
    hi = np.nan_to_num(np.stack([r[1] for r in rows]), nan=np.inf)
    return lo, hi


def _enclose(m: Machine, fam: Family, curves: Curves, feeds: FloatArray, idx: IntArray,
             s0: FloatArray, s1: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Every margin's enclosure over pieces ``[s0, s1]`` of motions ``idx``."""
    p_lo, p_hi, d_lo, d_hi, z, dz = _boxes(m, fam, curves, idx, s0, s1)
    bb = m.mechanism.box_bounds(p_lo, p_hi, (SERIAL_THRESHOLD, PARALLEL_THRESHOLD))
    rate = m.mechanism.rate_bounds(p_lo, p_hi, d_lo, d_hi)
    least, most = _path_speeds(curves, idx, s0, s1)
    cone = _cone_bounds(m, curves, idx, p_lo, p_hi)
    speeds = _speeds(m, p_lo, p_hi, rate, dz, feeds[idx], least, most, cone)
    return _margins(m, bb, z, speeds)


def _pave(m: Machine, fam: Family, curves: Curves, feeds: FloatArray
          ) -> tuple[Records, bool]:
    """Violating pieces ``(row, motion, s0, s1)`` of every motion, and whether the budget
    ran out."""
    n = len(curves)
    idx = np.arange(n)
    s0, s1 = np.zeros(n), np.ones(n)
    open_: BoolArray = np.ones((n, _N), dtype=bool)
    found: list[tuple[IntArray, IntArray, FloatArray, FloatArray]] = []
    capped = False
    for _ in range(_MAX_ROUNDS):
        lo, hi = _enclose(m, fam, curves, feeds, idx, s0, s1)
        ok: BoolArray = np.ascontiguousarray((lo >= -DECISION_EPS).T)
        bad: BoolArray = np.ascontiguousarray((hi < -DECISION_EPS).T)
        reach_in: BoolArray = np.all(ok[:, _REACH], axis=1)
        reach_out: BoolArray = np.any(bad[:, _REACH], axis=1)
        # the kinds that need the mechanism: decided only where both chains reach, and
        # nothing to report where one is proven not to
        bad[:, _LEG] &= reach_in[:, None]
        ok[:, _LEG] = (ok[:, _LEG] & reach_in[:, None]) | reach_out[:, None]
        hit: BoolArray = open_ & bad
        open_ = np.asarray(open_ & ~ok & ~bad)
        floor = (s1 - s0) * curves.speed_bound[idx] <= FLOOR_MM
        at_floor: BoolArray = open_ & floor[:, None]
        at_floor[:, _LEG] &= reach_in[:, None]
        hit |= at_floor
        open_[floor] = False
        r, c = np.nonzero(hit)
        found.append((c, idx[r], s0[r], s1[r]))
        live = indices(np.any(open_, axis=1))
        idx, s0, s1, open_ = idx[live], s0[live], s1[live], open_[live]
        if live.size == 0:
            break
        if 2 * live.size > _MAX_PIECES:
            break
        mid = 0.5 * (s0 + s1)
        idx = np.concatenate([idx, idx])
        s0, s1 = np.concatenate([s0, mid]), np.concatenate([mid, s1])
        open_ = np.concatenate([open_, open_])
    if idx.size:  # the budget is spent: what is still undecided is reported
        capped = True
        r, c = np.nonzero(open_)
        found.append((c, idx[r], s0[r], s1[r]))
    if not found:
        none = np.zeros(0, np.int64)
        return Records(none, none, np.zeros(0), np.zeros(0)), capped
    rows = [np.concatenate([f[k] for f in found]) for k in range(4)]
    return Records(rows[0].astype(np.int64), rows[1].astype(np.int64),
                   rows[2].astype(np.float64), rows[3].astype(np.float64)), capped


def _point_margins(m: Machine, fam: Family, curves: Curves, feeds: FloatArray, idx: IntArray,
                   s: FloatArray) -> FloatArray:
    """Every margin's value ``(rows, n)`` at points ``s`` of motions ``idx`` (degenerate
    pieces: the enclosures of a point are its values)."""
    lo, _ = _enclose(m, fam, curves, feeds, idx, s, s)
    return lo


def _quantities(m: Machine, rows: IntArray, g: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The checked quantity at margin ``g`` of each row, and the bound it violates: ρ and
    Z in mm against their limits, λ against its bound, a joint's speed (mm/min) against
    its maximum; the mechanism's own reach and singularity margins against 0."""
    lim, (lam_min, lam_max), vmax = m.limits, m.lambda_bounds, m.max_joint_speed
    value = g.copy()
    bound = np.zeros(g.size)
    for r in range(_N):
        sel = rows == r
        if not sel.any():
            continue
        kind, axis, side = _ROWS[r]
        j = {"rho1": 0, "rho2": 1, "rho3": 2}.get(axis or "", 0)
        if kind in ("joint_limit", "z_limit"):
            edge = lim[j, 0] if side == "low" else lim[j, 1]
            value[sel] = edge + g[sel] if side == "low" else edge - g[sel]
            bound[sel] = edge
        elif kind == "lambda_min":
            value[sel], bound[sel] = lam_min * (1.0 + g[sel]), lam_min
        elif kind == "lambda_max":
            value[sel], bound[sel] = lam_max * (1.0 - g[sel]), lam_max
        elif kind == "joint_speed":
            value[sel], bound[sel] = vmax[j] * (1.0 - g[sel]), vmax[j]
    return value, bound


def _messages(rows: IntArray, worst: FloatArray, limit: FloatArray, feed: FloatArray,
              max_feed: FloatArray) -> list[str]:
    """The first clause of each violation's message."""
    out = []
    for r, w, b, f, mf in zip(rows.tolist(), worst.tolist(), limit.tolist(), feed.tolist(),
                              max_feed.tolist(), strict=True):
        kind, axis, side = _ROWS[r]
        if kind == "joint_speed":
            out.append(f"{axis} speed {w:.6g} mm/min exceeds its maximum {b:.6g} mm/min at "
                       f"feed {f:.6g} mm/min; the actuators hold {mf:.6g} mm/min")
        elif kind in ("joint_limit", "z_limit"):
            where = "above its upper" if side == "high" else "below its lower"
            out.append(f"{axis} = {w:.6g} mm {where} limit {b:.6g} mm")
        elif kind in ("lambda_min", "lambda_max"):
            out.append(f"{side} = {w:.6g} beyond its bound {b:.6g}")
        else:
            what = kind.replace("_", " ") + (f" of {axis}" if axis else "")
            out.append(f"{what}: the mechanism's margin {w:.6g} is below zero")
    return out


def _violations(m: Machine, fam: Family, curves: Curves, feeds: FloatArray, motions: Motions,
                rec: Records) -> list[Violation]:
    """One violation per stretch: its worst quantity among :data:`_WORST_SAMPLES` points."""
    k = rec.kind.size
    if k == 0:
        return []
    u = np.linspace(0.0, 1.0, _WORST_SAMPLES)
    idx = np.repeat(rec.motion, u.size)
    s = (rec.s0[:, None] + (rec.s1 - rec.s0)[:, None] * u[None, :]).ravel()
    g = _point_margins(m, fam, curves, feeds, idx, s)
    g_row = g[np.repeat(rec.kind, u.size), np.arange(k * u.size)]
    worst = g_row.reshape(k, u.size).min(axis=1)
    feed = feeds[rec.motion]
    # max_feed from the enclosures' lower bounds over the stretch (outer: it never
    # promises more than the joints hold), the worst value from the samples (inner)
    cut = np.linspace(0.0, 1.0, _WORST_SAMPLES)
    a = (rec.s0[:, None] + (rec.s1 - rec.s0)[:, None] * cut[None, :-1]).ravel()
    b = (rec.s0[:, None] + (rec.s1 - rec.s0)[:, None] * cut[None, 1:]).ravel()
    pieces = np.repeat(rec.motion, cut.size - 1)
    g_out, _ = _enclose(m, fam, curves, feeds, pieces, a, b)
    outer = g_out[np.repeat(rec.kind, cut.size - 1), np.arange(pieces.size)]
    outer = outer.reshape(k, cut.size - 1).min(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        max_feed = feed / (1.0 - outer)
    worst, limit = _quantities(m, rec.kind, worst)
    p_from = machine_to_program(motions, rec.motion, curves.points(rec.motion, rec.s0))
    p_to = machine_to_program(motions, rec.motion, curves.points(rec.motion, rec.s1))
    what = _messages(rec.kind, worst, limit, feed, max_feed)
    out = []
    for r in range(k):
        kind, axis, _ = _ROWS[int(rec.kind[r])]
        s0, s1 = float(rec.s0[r]), float(rec.s1[r])
        out.append(Violation(
            kind=kind,
            severity="warning" if kind == "joint_speed" else "error",
            line=int(motions.line[rec.motion[r]]),
            motion=int(rec.motion[r]),
            s=(s0, s1),
            **{"from": tuple(float(v) for v in p_from[r])},
            to=tuple(float(v) for v in p_to[r]),
            worst=float(worst[r]),
            limit=float(limit[r]),
            axis=axis,
            message=f"{what[r]} (s = {s0:.6f}..{s1:.6f} of the motion)",
            max_feed=float(max_feed[r]) if kind == "joint_speed" else None,
        ))
    return out


def _summary(m: Machine, curves: Curves) -> tuple[
        dict[str, tuple[float, float]] | None, float | None, tuple[float, float] | None]:
    """Joint ranges, the least joint margin and the λ range over :data:`_SUMMARY_SAMPLES`
    points of every motion (reachable points only)."""
    n = len(curves)
    if n == 0:
        return None, None, None
    u = np.linspace(0.0, 1.0, _SUMMARY_SAMPLES)
    idx = np.repeat(np.arange(n), u.size)
    pts = curves.points(idx, np.tile(u, n))
    post = m.mechanism.postures(m.to_table(pts[:, :2]))
    ok = post.reachable
    rho = np.concatenate([post.joints, pts[:, 2:3]], axis=1)[ok]
    if rho.shape[0] == 0:
        z = pts[:, 2]
        return ({"rho3": (float(z.min()), float(z.max()))}, None, None)
    lim = m.limits
    margin = float(np.min(np.minimum(rho - lim[:, 0], lim[:, 1] - rho)))
    lam = post.amplification_factors[ok]
    joints = {name: (float(rho[:, j].min()), float(rho[:, j].max()))
              for j, name in enumerate(("rho1", "rho2", "rho3"))}
    return joints, margin, (float(lam[:, 0].min()), float(lam[:, 1].max()))


def certify(m: Machine, paths: Paths, feeds: FloatArray) -> GenericOutcome:
    """Pave every motion of ``paths`` on machine ``m`` with the mechanism's interval hooks.

    Parameters
    ----------
    m
        A resolved machine (its mechanism's :meth:`box_bounds` and :meth:`rate_bounds`
        certified enclosures).
    paths
        The program's motions as exact curves.
    feeds : (N,)
        Each motion's effective feed, mm/min.

    Returns
    -------
    GenericOutcome
    """
    n = len(paths)
    curves = paths.curves(np.arange(n))
    fam = Family.of(curves, np.eye(3), np.zeros(3))
    pieces, capped = _pave(m, fam, curves, feeds)
    stretches = merge_stretches(pieces)
    order = np.lexsort((stretches.kind, stretches.s0, stretches.motion))
    rec = Records(stretches.kind[order], stretches.motion[order], stretches.s0[order],
                  stretches.s1[order])
    violations = _violations(m, fam, curves, feeds, paths.motions, rec)
    joints, margin, lam = _summary(m, curves)
    return GenericOutcome(violations, capped, joints, margin, lam)


"""The report's violations (kind, where, worst value, limit, message) and the extent."""

from __future__ import annotations

import math

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.curves import Curves, Family, family_ranges
from pkmcheck.errors import PkmcheckError
from pkmcheck.frames import machine_to_program
from pkmcheck.gcode.motions import Motions
from pkmcheck.report import KINDS, Extent, Violation
from pkmcheck.validate.enclose import Problem, point_quantities
from pkmcheck.validate.extremes import worst_points
from pkmcheck.validate.pave import Records
from pkmcheck.validate.setup import (
    PARALLEL_THRESHOLD,
    SERIAL_THRESHOLD,
    SUB_CHECKS,
)


def fmt(v: float) -> str:
    return f"{v:.6g}" if abs(v) < 1e-3 or abs(v) >= 1e6 else f"{v:.4f}"


_UNITS = {"unreachable": "mm", "joint_limit": "mm", "z_limit": "mm", "joint_speed": "mm/min"}


def _check_finite_rows(
    p_from: FloatArray, p_to: FloatArray, rec: Records, max_feed: FloatArray, is_speed: BoolArray
) -> None:
    """Refuse non-finite entry and exit points, parameters or ``max_feed`` (vectorized)."""
    ok = np.isfinite(p_from).all(axis=1) & np.isfinite(p_to).all(axis=1)
    ok &= np.isfinite(rec.s0) & np.isfinite(rec.s1)
    ok &= ~is_speed | np.isfinite(max_feed)
    if not ok.all():
        raise PkmcheckError(
            "the validation produced a violation with a value that is not a finite number; "
            "expected every coordinate and result to fit a double"
        )


def report_violations(
    pb: Problem, motions: Motions, rec: Records, feeds: FloatArray, index: IntArray
) -> list[Violation]:
    """The report's violations of stretches ``rec`` of the motions of ``pb``, which are
    motions ``index`` of ``motions`` (``feeds`` is per motion of ``pb``)."""
    if rec.kind.size == 0:
        return []
    st = pb.st
    s_w, sub, g_w = worst_points(pb, rec)
    q = point_quantities(pb, rec.motion, s_w)
    glob = index[rec.motion]
    p_from = machine_to_program(motions, glob, pb.curves.points(rec.motion, rec.s0))
    p_to = machine_to_program(motions, glob, pb.curves.points(rec.motion, rec.s1))
    # max_feed of a joint_speed stretch: the feed at which its fastest joint, relative to
    # its maximum, just reaches it. The joint-speed margin is 1 − max_i |ρ̇_i| / ρ̇_max,i and
    # |ρ̇_i| is proportional to the feed, so the feed it holds is F / (1 − g_w) with g_w
    # the margin at the worst point found by the zoomed search of worst_points (coarse samples
    # alone miss a sharp peak and report a feed the actuators cannot hold).
    is_speed = np.asarray(KINDS)[rec.kind] == "joint_speed"
    with np.errstate(divide="ignore", invalid="ignore"):
        max_feed = np.where(is_speed, feeds[rec.motion] / (1.0 - g_w), np.nan)
    out: list[Violation] = []
    lim = st.limits.tolist()
    vmax = st.vmax.tolist()
    lengths = st.lengths.tolist()
    lam_min, lam_max = st.lam_bounds
    # Python lists, not numpy scalars, in the per-violation loop (a report may hold tens of
    # thousands); the values are checked finite here, before any model is built
    n_, beta_, rho_, speed_ = (q[k].tolist() for k in ("n", "beta", "rho", "speed"))
    z_, lam1_, lam2_, delta_ = (q[k].tolist() for k in ("z", "lam1", "lam2", "delta"))
    feed_of = feeds[rec.motion].tolist()
    _check_finite_rows(p_from, p_to, rec, max_feed, is_speed)
    kinds, subs, s0s, s1s = rec.kind.tolist(), sub.tolist(), rec.s0.tolist(), rec.s1.tolist()
    lines, globs = motions.line[glob].tolist(), glob.tolist()
    froms, tos, mfs = p_from.tolist(), p_to.tolist(), max_feed.tolist()
    for r in range(len(kinds)):
        kind = KINDS[kinds[r]]
        j = subs[r]
        axis = SUB_CHECKS[j].axis
        leg = 0 if axis == "rho1" else 1
        worst: float
        limit: float
        if kind == "unreachable":
            worst, limit = n_[leg][r], lengths[leg]
            what = (
                f"leg {leg + 1} cannot reach: distance to its rail {fmt(worst)} mm"
                f" > L = {fmt(limit)} mm"
            )
        elif kind == "serial_singularity":
            worst, limit = beta_[leg][r], SERIAL_THRESHOLD
            what = (
                f"leg {leg + 1} near a serial singularity:"
                f" |cos(theta - alpha)| = {fmt(worst)} < {limit}"
            )
        elif kind == "joint_limit":
            worst = rho_[leg][r]
            upper = j in (5, 7)  # rows of the upper joint limits
            limit = lim[leg][1 if upper else 0]
            side = "above its upper" if upper else "below its lower"
            what = f"{axis} = {fmt(worst)} mm {side} limit {fmt(limit)} mm"
        elif kind == "z_limit":
            worst = z_[r]
            upper = j == 12  # row of z <= z_max
            limit = lim[2][1 if upper else 0]
            side = "above the Z travel maximum" if upper else "below the Z travel minimum"
            what = f"z = {fmt(worst)} mm (machine) {side} {fmt(limit)} mm"
        elif kind == "lambda_min":
            worst, limit = lam1_[r], lam_min
            what = f"lambda1 = {fmt(worst)} not above lambda_min = {fmt(limit)}"
        elif kind == "lambda_max":
            worst, limit = lam2_[r], lam_max
            what = f"lambda2 = {fmt(worst)} not below lambda_max = {fmt(limit)}"
        elif kind == "parallel_singularity":
            worst, limit = delta_[r], PARALLEL_THRESHOLD
            what = f"near a parallel singularity: tau * det A / (L1 L2) = {fmt(worst)} < {limit}"
        else:  # joint_speed
            ax = j - 13  # rows 13..15: rho1, rho2, rho3 speeds
            worst, limit = speed_[ax][r], vmax[ax]
            what = (
                f"{axis} speed {fmt(worst)} mm/min exceeds its maximum {fmt(limit)} mm/min "
                f"at feed {fmt(feed_of[r])} mm/min; the actuators hold "
                f"{fmt(mfs[r])} mm/min"
            )
        if not (math.isfinite(worst) and math.isfinite(limit)):
            raise PkmcheckError(
                f"the validation of line {lines[r]} produced a {kind} value that is not a "
                "finite number; expected every result to fit a double"
            )
        s0, s1 = s0s[r], s1s[r]
        out.append(
            Violation(
                kind=kind,
                severity="warning" if kind == "joint_speed" else "error",
                line=lines[r],
                motion=globs[r],
                s=(s0, s1),
                from_=tuple(froms[r]),
                to=tuple(tos[r]),
                worst=worst,
                limit=limit,
                axis=axis,
                message=f"{what} (s = {s0:.6f}..{s1:.6f} of the motion)",
                max_feed=mfs[r] if kind == "joint_speed" else None,
            )
        )
    return out


def extent_of(curves: Curves, motions: Motions) -> Extent | None:
    """Bounding box of every exact curve, program coordinates (:func:`to_program`)."""
    n = len(curves)
    if n == 0:
        return None
    a = machine_to_program(motions, None, motions.start)
    b = machine_to_program(motions, None, motions.end)
    lo = np.minimum(a.min(axis=0), b.min(axis=0))
    hi = np.maximum(a.max(axis=0), b.max(axis=0))
    arc = np.flatnonzero(curves.is_arc)
    if arc.size:
        sub = curves.subset(arc)
        # the same curves in program coordinates: C as a point, D, E_a, E_b as vectors
        off = motions.work_offset[arc]
        lin, ea, eb = (machine_to_program(motions, arc, x + off) for x in (sub.lin, sub.ea, sub.eb))
        prog = Curves(
            machine_to_program(motions, arc, sub.base),
            lin,
            ea,
            eb,
            sub.r0,
            sub.dr,
            sub.phi0,
            sub.sweep,
            sub.length,
            sub.is_arc,
        )
        rg = family_ranges(
            Family.of(prog, np.eye(3), np.zeros(3)),
            prog,
            None,
            np.zeros(arc.size),
            np.ones(arc.size),
        )
        lo = np.minimum(lo, rg.lo.min(axis=1))
        hi = np.maximum(hi, rg.hi.max(axis=1))
    return Extent(
        min=(float(lo[0]), float(lo[1]), float(lo[2])),
        max=(float(hi[0]), float(hi[1]), float(hi[2])),
    )

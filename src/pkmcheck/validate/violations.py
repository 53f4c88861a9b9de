"""The report's violations (kind, where, worst value, limit, message) and the extent."""

from __future__ import annotations

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray
from pkmcheck.curves import Curves, Family, family_ranges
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
    lim = st.limits
    lam_min, lam_max = st.lam_bounds
    for r in range(rec.kind.size):
        kind = KINDS[int(rec.kind[r])]
        j = int(sub[r])
        axis = SUB_CHECKS[j].axis
        leg = 0 if axis == "rho1" else 1
        worst: float
        limit: float
        if kind == "unreachable":
            worst, limit = float(q["n"][leg, r]), float(st.lengths[leg])
            what = (
                f"leg {leg + 1} cannot reach: distance to its rail {fmt(worst)} mm"
                f" > L = {fmt(limit)} mm"
            )
        elif kind == "serial_singularity":
            worst, limit = float(q["beta"][leg, r]), SERIAL_THRESHOLD
            what = (
                f"leg {leg + 1} near a serial singularity:"
                f" |cos(theta - alpha)| = {fmt(worst)} < {limit}"
            )
        elif kind == "joint_limit":
            worst = float(q["rho"][leg, r])
            upper = j in (5, 7)  # rows of the upper joint limits
            limit = float(lim[leg, 1 if upper else 0])
            side = "above its upper" if upper else "below its lower"
            what = f"{axis} = {fmt(worst)} mm {side} limit {fmt(limit)} mm"
        elif kind == "z_limit":
            worst = float(q["z"][r])
            upper = j == 12  # row of z <= z_max
            limit = float(lim[2, 1 if upper else 0])
            side = "above the Z travel maximum" if upper else "below the Z travel minimum"
            what = f"z = {fmt(worst)} mm (machine) {side} {fmt(limit)} mm"
        elif kind == "lambda_min":
            worst, limit = float(q["lam1"][r]), lam_min
            what = f"lambda1 = {fmt(worst)} not above lambda_min = {fmt(limit)}"
        elif kind == "lambda_max":
            worst, limit = float(q["lam2"][r]), lam_max
            what = f"lambda2 = {fmt(worst)} not below lambda_max = {fmt(limit)}"
        elif kind == "parallel_singularity":
            worst, limit = float(q["delta"][r]), PARALLEL_THRESHOLD
            what = f"near a parallel singularity: tau * det A / (L1 L2) = {fmt(worst)} < {limit}"
        else:  # joint_speed
            ax = j - 13  # rows 13..15: rho1, rho2, rho3 speeds
            worst, limit = float(q["speed"][ax, r]), float(st.vmax[ax])
            what = (
                f"{axis} speed {fmt(worst)} mm/min exceeds its maximum {fmt(limit)} mm/min "
                f"at feed {fmt(float(feeds[rec.motion[r]]))} mm/min; the actuators hold "
                f"{fmt(float(max_feed[r]))} mm/min"
            )
        s0, s1 = float(rec.s0[r]), float(rec.s1[r])
        out.append(
            Violation(
                kind=kind,
                severity="warning" if kind == "joint_speed" else "error",
                line=int(motions.line[glob[r]]),
                motion=int(glob[r]),
                s=(s0, s1),
                **{"from": tuple(float(v) for v in p_from[r])},
                to=tuple(float(v) for v in p_to[r]),
                worst=worst,
                limit=limit,
                axis=axis,
                message=f"{what} (s = {s0:.6f}..{s1:.6f} of the motion)",
                max_feed=float(max_feed[r]) if kind == "joint_speed" else None,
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

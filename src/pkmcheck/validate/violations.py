"""The report's violations (kind, where, worst value, limit, message) and the extent."""

from __future__ import annotations

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices, stored_rows
from pkmcheck.curves import Curves, Family, Paths, family_ranges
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
    pb: Problem, motions: Motions, rec: Records, feeds: FloatArray, index: IntArray,
    first: int = 0,
) -> list[Violation]:
    """The report's violations of stretches ``rec`` of the motions of ``pb``, which are
    motions ``index`` of ``motions`` (``feeds`` is per motion of ``pb``); ``motions`` are
    the program's from its motion ``first`` on (a chunk of it)."""
    if rec.kind.size == 0:
        return []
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
    _check_finite_rows(p_from, p_to, rec, max_feed, is_speed)
    worst_a, limit_a = _worst_and_limit(pb, rec.kind, sub, q)
    bad = ~(np.isfinite(worst_a) & np.isfinite(limit_a))
    if bad.any():
        r = int(indices(bad)[0])
        raise PkmcheckError(
            f"the validation of line {int(motions.line[glob[r]])} produced a "
            f"{KINDS[int(rec.kind[r])]} value that is not a finite number; expected every "
            "result to fit a double"
        )
    # Python lists, not numpy scalars, per violation (a report may hold tens of thousands)
    kinds, subs, s0s, s1s = rec.kind.tolist(), sub.tolist(), rec.s0.tolist(), rec.s1.tolist()
    worsts, limits = worst_a.tolist(), limit_a.tolist()
    what = _what(rec.kind, sub, worsts, limits, feeds[rec.motion].tolist(), max_feed.tolist())
    lines, globs = motions.line[glob].tolist(), (glob + first).tolist()
    froms, tos, mfs = p_from.tolist(), p_to.tolist(), max_feed.tolist()
    names = [KINDS[k] for k in kinds]
    axes = [SUB_CHECKS[j].axis for j in subs]
    return [
        _violation(
            {
                "kind": names[r],
                "severity": "warning" if names[r] == "joint_speed" else "error",
                "line": lines[r],
                "motion": globs[r],
                "s": (s0s[r], s1s[r]),
                "from_": tuple(froms[r]),
                "to": tuple(tos[r]),
                "worst": worsts[r],
                "limit": limits[r],
                "axis": axes[r],
                "message": f"{what[r]} (s = {s0s[r]:.6f}..{s1s[r]:.6f} of the motion)",
                "max_feed": mfs[r] if names[r] == "joint_speed" else None,
            }
        )
        for r in range(len(kinds))
    ]


_VIOLATION_FIELDS = frozenset(Violation.model_fields)


def _violation(fields: dict[str, object]) -> Violation:
    """A :class:`Violation` from ``fields`` (every field, by name) without pydantic's
    per-object validation: every value is already of its declared type (Python ints and
    floats from ``tolist``, checked finite; kinds and axes taken from their literals), and
    validating tens of thousands of them one by one dominated a large report's cost. The
    result equals (``==``) and serializes like ``Violation(**fields)``."""
    v = object.__new__(Violation)
    object.__setattr__(v, "__dict__", fields)
    object.__setattr__(v, "__pydantic_fields_set__", set(_VIOLATION_FIELDS))
    object.__setattr__(v, "__pydantic_extra__", None)
    object.__setattr__(v, "__pydantic_private__", None)
    return v


def _worst_and_limit(
    pb: Problem, kind: IntArray, sub: IntArray, q: dict[str, FloatArray]
) -> tuple[FloatArray, FloatArray]:
    """Per stretch, the reported quantity at its worst point and the bound it violates
    (vectorized over stretches; ``sub`` the margin row of :data:`SUB_CHECKS`)."""
    st = pb.st
    r = np.arange(kind.size)
    leg = np.array([0 if c.axis == "rho1" else 1 for c in SUB_CHECKS])[sub]
    upper = np.isin(sub, (5, 7, 12))  # rows of the upper joint and Z limits
    name = np.asarray(KINDS)[kind]
    ax = np.clip(sub - 13, 0, 2)  # rows 13..15: rho1, rho2, rho3 speeds
    lam_min, lam_max = st.lam_bounds
    worst = np.full(kind.size, np.nan)
    limit = np.full(kind.size, np.nan)
    cases = (
        ("unreachable", q["n"][leg, r], st.lengths[leg]),
        ("serial_singularity", q["beta"][leg, r], np.full(kind.size, SERIAL_THRESHOLD)),
        ("joint_limit", q["rho"][leg, r], st.limits[leg, upper.astype(np.int64)]),
        ("z_limit", q["z"], st.limits[2, upper.astype(np.int64)]),
        ("lambda_min", q["lam1"], np.full(kind.size, lam_min)),
        ("lambda_max", q["lam2"], np.full(kind.size, lam_max)),
        ("parallel_singularity", q["delta"], np.full(kind.size, PARALLEL_THRESHOLD)),
        ("joint_speed", q["speed"][ax, r], st.vmax[ax]),
    )
    for k, w, lim in cases:
        sel = name == k
        worst = np.where(sel, w, worst)
        limit = np.where(sel, lim, limit)
    return worst, limit


def _what(
    kind: IntArray,
    sub: IntArray,
    worst: list[float],
    limit: list[float],
    feed: list[float],
    max_feed: list[float],
) -> list[str]:
    """The first clause of each violation's message (its kind, value and bound)."""
    out = [""] * kind.size
    name = np.asarray(KINDS)[kind]
    subs = sub.tolist()

    def rows(k: str) -> list[int]:
        rw: list[int] = indices(name == k).tolist()
        return rw

    for r in rows("unreachable"):
        leg = 1 if SUB_CHECKS[subs[r]].axis == "rho1" else 2
        out[r] = (
            f"leg {leg} cannot reach: distance to its rail {fmt(worst[r])} mm"
            f" > L = {fmt(limit[r])} mm"
        )
    for r in rows("serial_singularity"):
        leg = 1 if SUB_CHECKS[subs[r]].axis == "rho1" else 2
        out[r] = (
            f"leg {leg} near a serial singularity:"
            f" |cos(theta - alpha)| = {fmt(worst[r])} < {limit[r]}"
        )
    for r in rows("joint_limit"):
        side = "above its upper" if subs[r] in (5, 7) else "below its lower"
        out[r] = f"{SUB_CHECKS[subs[r]].axis} = {fmt(worst[r])} mm {side} limit {fmt(limit[r])} mm"
    for r in rows("z_limit"):
        side = "above the Z travel maximum" if subs[r] == 12 else "below the Z travel minimum"
        out[r] = f"z = {fmt(worst[r])} mm (machine) {side} {fmt(limit[r])} mm"
    for r in rows("lambda_min"):
        out[r] = f"lambda1 = {fmt(worst[r])} not above lambda_min = {fmt(limit[r])}"
    for r in rows("lambda_max"):
        out[r] = f"lambda2 = {fmt(worst[r])} not below lambda_max = {fmt(limit[r])}"
    for r in rows("parallel_singularity"):
        out[r] = (
            f"near a parallel singularity: tau * det A / (L1 L2) = {fmt(worst[r])} < {limit[r]}"
        )
    for r in rows("joint_speed"):
        out[r] = (
            f"{SUB_CHECKS[subs[r]].axis} speed {fmt(worst[r])} mm/min exceeds its maximum "
            f"{fmt(limit[r])} mm/min at feed {fmt(feed[r])} mm/min; the actuators hold "
            f"{fmt(max_feed[r])} mm/min"
        )
    return out


def extent_of(paths: Paths) -> Extent | None:
    """Bounding box of every exact curve, program coordinates (:func:`to_program`)."""
    motions = paths.motions
    n = len(paths)
    if n == 0:
        return None
    off = motions.work_offset
    rot = motions.xy_rotation
    frames = stored_rows(off)
    if (rot is None or not rot.any()) and bool((frames == frames[0]).all()):
        # one frame, no rotation: program = machine − offset, and rounding is monotone,
        # so min(x − c) = min(x) − c exactly; chained motions' vertices are the starts
        # and the last end
        pts = (motions.start, motions.end[-1:]) if paths.chained else (motions.start, motions.end)
        lo = np.array([min(float(x[:, c].min()) for x in pts) for c in range(3)]) - off[0]
        hi = np.array([max(float(x[:, c].max()) for x in pts) for c in range(3)]) - off[0]
    else:
        a = machine_to_program(motions, None, motions.start)
        b = machine_to_program(motions, None, motions.end)
        lo = np.array([min(a[:, c].min(), b[:, c].min()) for c in range(3)])
        hi = np.array([max(a[:, c].max(), b[:, c].max()) for c in range(3)])
    arc = indices(paths.is_arc)
    if arc.size:
        sub = paths.curves(arc)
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
            None if sub.c1 is None else machine_to_program(motions, arc, sub.c1),
            None if sub.c2 is None else machine_to_program(motions, arc, sub.c2),
            sub.spline,
            sub.weights,
        )
        rg = family_ranges(
            Family.of(prog, np.eye(3), np.zeros(3)),
            prog,
            None,
            np.zeros(arc.size),
            np.ones(arc.size),
            second=False,
        )
        lo = np.minimum(lo, rg.lo.min(axis=1))
        hi = np.maximum(hi, rg.hi.max(axis=1))
    return Extent(
        min=(float(lo[0]), float(lo[1]), float(lo[2])),
        max=(float(hi[0]), float(hi[1]), float(hi[2])),
    )

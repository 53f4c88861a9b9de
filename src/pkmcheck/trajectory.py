"""Joint trajectories: joint-space subdivision, time stamps and exporters
(docs/design.md, Joint trajectory).

The controller of a parallel machine interpolates *linearly in joint space* between the
points it is given. :func:`joint_trajectory` chooses points on every motion's exact curve
(:mod:`pkmcheck.curves`) such that the Cartesian path of that joint-linear interpolation,
mapped by forward kinematics, deviates from the programmed path by at most ``tolerance``
(default 0.001 mm).

Method: every motion starts as one segment (arcs: one per 22.5° of sweep). For a segment
``[s_a, s_b]`` with joint values ``ρ_a, ρ_b`` the deviation is measured at 15 interior
fractions ``u``: ``|FK((1 − u) ρ_a + u ρ_b) − M(s_a + u (s_b − s_a))|`` in XYZ, the
distance to the programmed point *at the same parameter*, which bounds the distance to
the path from above. A segment is accepted when this is ≤ ``tolerance / 2``; otherwise it
is bisected (vectorized over all segments of all motions, a loop over rounds only). The
deviation of a short segment is a smooth, nearly parabolic function of ``u``
(``h² ρ''/8`` to leading order), so sampling at 1/16 spacing with a factor 2 of headroom
keeps the true maximum below ``tolerance``; the tests check it with dense forward
kinematics.

Time stamps: every motion runs at constant speed along its path, at its programmed feed
(G94, mm/min), in ``1/F`` minutes (G93), or at the machine's rapid rate (G0), so a point
at fraction ``s`` of motion ``i`` has ``t = T_i + s·d_i``. With the controller's dynamics
(``dynamics``) the time stamps are the planner model's instead (docs/timing.md), and each
point also carries the joints' velocity and acceleration there.

Exporters: :func:`to_csv` (``t_s,line,x,y,z,rho1,rho2,rho3``, then with dynamics
``rho1_dot,rho2_dot,rho3_dot,rho1_ddot,rho2_ddot,rho3_ddot``), :func:`to_json`, and
:func:`to_gcode`, a joint-space program (axes X Y Z carry ρ_1 ρ_2 ρ_3, G93 inverse-time
feeds so that every segment keeps its duration) that a trivial-kinematics controller,
and pkmcheck's own interpreter on a ``ppp`` machine, read as it is. ``x, y, z`` are
machine coordinates of the tool, mm.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.curves import Curves, curves_from_motions
from pkmcheck.errors import LimitError, OptionError
from pkmcheck.gcode.motions import Motions
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.mechanisms.parsed import Machine, machine_of
from pkmcheck.report import TrajectoryData
from pkmcheck.timing import motion_durations

if TYPE_CHECKING:
    from pkmcheck.kinematics.machine import Dynamics

__all__ = [
    "RATE_COLUMNS",
    "JointTrajectory",
    "estimate_points",
    "iter_csv",
    "iter_gcode",
    "iter_json",
    "joint_trajectory",
    "to_csv",
    "to_gcode",
    "to_json",
    "to_model",
]


_PROBES = np.arange(1, 16) / 16.0
_MAX_ROUNDS = 40


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """A joint trajectory: ``K`` points in time order.

    Attributes
    ----------
    t_s : (K,)
        Time stamps, s (the first point at 0).
    line : (K,)
        Source line of the motion each point belongs to (the one it ends).
    points : (K, 3)
        Tool position, machine coordinates, mm.
    joints : (K, 3)
        ``[ρ_1, ρ_2, ρ_3]``, mm (NaN where the table point is unreachable); ``ρ_3`` is
        the Z slide's ``z`` on a planar machine, the third leg's joint on a spatial one.
    tolerance_mm : float
        The deviation bound the subdivision was built for, mm.
    velocity, acceleration : (K, 3) or None
        With dynamics, ``[ρ̇_1, ρ̇_2, ρ̇_3]`` (mm/s) and ``[ρ̈_1, ρ̈_2, ρ̈_3]`` (mm/s²) at
        each point under the planner model (at a motion's end, at rest, its
        deceleration); ``None`` without.
    """

    t_s: FloatArray
    line: IntArray
    points: FloatArray
    joints: FloatArray
    tolerance_mm: float
    velocity: FloatArray | None = None
    acceleration: FloatArray | None = None

    @property
    def duration_s(self) -> float:
        """Total duration, s."""
        return float(self.t_s[-1]) if self.t_s.size else 0.0


#: Segments evaluated at once in a subdivision round (bounds the round's temporaries:
#: 15 probes × 3 joints × 8 bytes × this, about 24 MB per array).
_CHUNK = 1 << 16


def _initial_parts(curves: Curves) -> FloatArray:
    """Initial segments of every motion (arcs: one per 22.5° of sweep; splines: 8, as a
    cubic turns at most twice), as floats so that a huge turn count is a number here, not
    an allocation."""
    with np.errstate(invalid="ignore"):
        parts = np.where(curves.is_arc, np.ceil(np.abs(curves.sweep) / (np.pi / 8)), 1.0)
    if curves.spline is not None:
        parts = np.where(curves.spline, _SPLINE_PARTS, parts)
    out: FloatArray = np.maximum(np.nan_to_num(parts, nan=1.0, posinf=np.inf), 1.0)
    return out


#: Initial segments of a spline in the trajectory's subdivision.
_SPLINE_PARTS = 8.0


def estimate_points(curves: Curves, machine: MachineDescription, tolerance: float) -> float:
    """Points :func:`joint_trajectory` is expected to produce, from lengths and tolerance.

    A segment of length ``h`` on a path whose image in joint space bends with radius
    ``R`` deviates by about ``h² / (8 R)``; accepted at ``tolerance / 2``, so
    ``h ≈ sqrt(4 R tolerance)``. ``R`` is taken as the shorter leg (the mechanism's
    scale) or the arc's radius when smaller. Computed without building anything; may be
    ``inf`` (a non-finite length or turn count).
    """
    legs = [leg.length for leg in getattr(machine, "legs", None) or []]
    scale = min(legs) if legs else 1000.0
    radius = np.where(
        curves.is_arc & ~curves.is_spline,
        np.minimum(np.abs(curves.r0) + np.abs(curves.dr), scale), scale
    )
    step = np.sqrt(4.0 * np.maximum(radius, 1e-3) * tolerance)
    with np.errstate(invalid="ignore", over="ignore"):
        by_length = np.ceil(np.nan_to_num(curves.length, nan=np.inf) / step)
    return float(np.maximum(_initial_parts(curves), by_length).sum()) + 1.0


def _too_many(count: float, max_points: int) -> LimitError:
    shown = "an unbounded number of" if not math.isfinite(count) else f"{count:.0f}"
    return LimitError(
        "tolerance",
        f"the trajectory would have {shown} points, more than the limit of {max_points} "
        "(raise the tolerance, or split the program)",
        limit=max_points,
        setting="max_points",
    )


def joint_trajectory(
    motions: Motions,
    machine: MachineDescription | Machine,
    *,
    tolerance: float = 0.001,
    max_points: int | None = None,
    dynamics: Dynamics | None = None,
) -> JointTrajectory:
    """Subdivide every motion so joint-linear interpolation stays within ``tolerance``.

    Parameters
    ----------
    motions
        The interpreter's motions, machine coordinates (mm, mm/min).
    machine
        The parsed machine, or a *resolved* description (``table_origin`` set; see
        :func:`pkmcheck.zone.resolve_machine`), parsed here.
    tolerance
        Largest deviation of the joint-interpolated path from the programmed one, mm
        (requests are held to :func:`pkmcheck.pipeline.check_tolerance`).
    max_points
        Most points the trajectory may have (``None``: no limit). Checked before building
        (:func:`estimate_points`) and before every round of subdivision, so that memory
        stays proportional to the limit: about 100 bytes per point at the end, the
        rounds' temporaries bounded by a fixed chunk.
    dynamics
        The controller's limits: time the points with the planner model and give the
        joints' velocity and acceleration at each (``None``: constant feed, no rates).

    Returns
    -------
    JointTrajectory

    Raises
    ------
    OptionError
        A tolerance that is not a positive number.
    LimitError
        The trajectory would have more than ``max_points`` points.
    """
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise OptionError("tolerance", f"expected a positive length in mm, got {tolerance!r}")
    parsed = machine_of(machine)
    described, kin = parsed.description, parsed.mechanism
    curves = curves_from_motions(motions)
    n = len(motions)
    if n == 0:
        e = np.zeros((0, 3))
        return JointTrajectory(np.zeros(0), np.zeros(0, np.int64), e, e.copy(), tolerance)
    if max_points is not None:
        expected = estimate_points(curves, described, tolerance)
        if expected > max_points:
            raise _too_many(expected, max_points)

    # a spatial mechanism's three joints carry Z too; a planar one's ρ_3 is the slide's z
    spatial = parsed.spatial is not None

    def joints_at(m: IntArray, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        xyz = curves.points(m, s)
        rho, _ = kin.inverse_kinematics(parsed.to_table(xyz))
        if spatial:
            return xyz, rho
        return xyz, np.concatenate([rho, xyz[:, 2:3]], axis=1)

    def within(seg_m: IntArray, seg_a: FloatArray, seg_b: FloatArray) -> BoolArray:
        """Whether each segment's joint-linear path stays within ``tolerance / 2``."""
        _, ra = joints_at(seg_m, seg_a)
        _, rb = joints_at(seg_m, seg_b)
        u = _PROBES[None, :, None]
        rho = (1.0 - u) * ra[:, None, :] + u * rb[:, None, :]  # (S, P, 3)
        flat = rho.reshape(-1, 3)
        mm = np.repeat(seg_m, _PROBES.size)
        ss = (seg_a[:, None] + (seg_b - seg_a)[:, None] * _PROBES[None, :]).ravel()
        xyz = curves.points(mm, ss)
        if spatial:
            p_hat, _ = kin.forward_kinematics(flat)
            sq = ((parsed.to_machine(p_hat) - xyz) ** 2).sum(axis=1)
        else:
            p_hat, _ = kin.forward_kinematics(flat[:, 0:2])
            sq = ((parsed.to_machine(p_hat) - xyz[:, 0:2]) ** 2).sum(axis=1) + (
                flat[:, 2] - xyz[:, 2]) ** 2
        dev = np.sqrt(sq).reshape(-1, _PROBES.size)
        # NaN (unreachable) never asks for a split: the validation reports it
        ok: BoolArray = ~(np.nanmax(np.where(np.isnan(dev), 0.0, dev), axis=1) > half)
        return ok

    # initial segments: one per motion, arcs one per 22.5° of sweep
    parts = _initial_parts(curves).astype(np.int64)
    seg_m = np.repeat(np.arange(n, dtype=np.int64), parts)
    first = np.cumsum(parts) - parts
    j = (np.arange(seg_m.size) - np.repeat(first, parts)).astype(np.float64)
    k = np.repeat(parts, parts).astype(np.float64)
    seg_a = j / k
    seg_b = np.where(j == k - 1, 1.0, (j + 1) / k)
    done_m: list[IntArray] = []
    done_b: list[FloatArray] = []
    done = 0
    half = 0.5 * tolerance
    for rnd in range(_MAX_ROUNDS):
        ok = np.concatenate(
            [
                within(seg_m[i : i + _CHUNK], seg_a[i : i + _CHUNK], seg_b[i : i + _CHUNK])
                for i in range(0, seg_m.size, _CHUNK)
            ]
        )
        short = (seg_b - seg_a) * curves.length[seg_m] <= 1e-6
        ok |= short | (rnd == _MAX_ROUNDS - 1)
        done_m.append(seg_m[ok])
        done_b.append(seg_b[ok])
        done += int(ok.sum())
        if ok.all():
            break
        bad = ~ok
        if max_points is not None and done + 2 * int(bad.sum()) + 1 > max_points:
            raise _too_many(done + 2 * int(bad.sum()) + 1, max_points)
        mid = 0.5 * (seg_a[bad] + seg_b[bad])
        seg_m = np.concatenate([seg_m[bad], seg_m[bad]])
        seg_a, seg_b = np.concatenate([seg_a[bad], mid]), np.concatenate([mid, seg_b[bad]])
    pm = np.concatenate(done_m)
    pb = np.concatenate(done_b)
    order = np.lexsort((pb, pm))
    pm, pb = pm[order], pb[order]
    # the start of the program, then every segment end
    pm = np.concatenate([[0], pm])
    ps = np.concatenate([[0.0], pb])
    xyz, rho = joints_at(pm, ps)
    dur = motion_durations(motions, curves.length, described.rapid_rate) * 60.0
    t0 = np.concatenate([[0.0], np.cumsum(dur)[:-1]])
    # the tool runs at the feed along the path: the time into a motion is its fraction of
    # the length (s itself, but on a spiral arc)
    fraction = curves.length_fractions(pm, ps)
    t = t0[pm] + fraction * dur[pm]
    velocity = acceleration = None
    if dynamics is not None:
        from pkmcheck.planner.naivecam import queued_timeline
        from pkmcheck.planner.rates import rates_at
        from pkmcheck.timing import effective_feeds

        timeline, queued = queued_timeline(
            motions, curves, dynamics, effective_feeds(motions, described.rapid_rate,
                                                       curves.length))
        # in G64 Q a point's instant is its share of the merged segment it runs in
        row, along = ((pm, fraction * curves.length[pm]) if queued is None else
                      queued.along(pm, fraction * curves.length[pm], timeline.curves.length))
        t, speed, acc = timeline.at(row, along)
        velocity, acceleration = rates_at(curves, described, pm, ps, speed, acc,
                                          curves.length[pm])
    return JointTrajectory(
        t_s=t,
        line=motions.line[pm].astype(np.int64),
        points=xyz,
        joints=rho,
        tolerance_mm=float(tolerance),
        velocity=velocity,
        acceleration=acceleration,
    )


#: The names of the rate columns of a trajectory with dynamics, in export order.
RATE_COLUMNS = ("rho1_dot", "rho2_dot", "rho3_dot", "rho1_ddot", "rho2_ddot", "rho3_ddot")


def _rates(traj: JointTrajectory) -> FloatArray | None:
    """``(K, 6)``: the velocity then acceleration columns, or None without dynamics."""
    if traj.velocity is None or traj.acceleration is None:
        return None
    out: FloatArray = np.column_stack([traj.velocity, traj.acceleration])
    return out


def to_model(traj: JointTrajectory) -> TrajectoryData:
    """The trajectory as the report's column-wise model (NaN becomes ``null`` in JSON)."""
    cols = {
        "x": traj.points[:, 0],
        "y": traj.points[:, 1],
        "z": traj.points[:, 2],
        "rho1": traj.joints[:, 0],
        "rho2": traj.joints[:, 1],
        "rho3": traj.joints[:, 2],
    }
    rates = _rates(traj)
    if rates is not None:
        cols.update({name: rates[:, k] for k, name in enumerate(RATE_COLUMNS)})
    return TrajectoryData(
        tolerance_mm=traj.tolerance_mm,
        duration_s=traj.duration_s,
        points=int(traj.t_s.size),
        t_s=traj.t_s.tolist(),
        line=traj.line.tolist(),
        **{k: v.tolist() for k, v in cols.items()},
    )


#: Points per piece of the streamed exporters.
_ROWS = 8192


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _json_numbers(values: FloatArray | IntArray) -> str:
    """``v, v, ...`` for a JSON array, ``null`` where a value is not finite."""
    if values.dtype.kind == "f":
        data: list[float | None] = [_finite_or_none(v) for v in values.tolist()]
        return json.dumps(data, allow_nan=False)[1:-1]
    return json.dumps(values.tolist())[1:-1]


def iter_json(traj: JointTrajectory) -> Iterator[str]:
    """The JSON text of :func:`to_model`, in pieces of a few hundred kB.

    Keys in the model's order; NaN and infinities are written as ``null`` (JSON has
    neither), so the text always parses with a strict reader.
    """
    head = {
        "tolerance_mm": _finite_or_none(traj.tolerance_mm),
        "duration_s": _finite_or_none(traj.duration_s),
        "points": int(traj.t_s.size),
    }
    yield json.dumps(head, allow_nan=False)[:-1]
    columns: list[tuple[str, FloatArray | IntArray]] = [
        ("t_s", traj.t_s),
        ("line", traj.line),
        ("x", traj.points[:, 0]),
        ("y", traj.points[:, 1]),
        ("z", traj.points[:, 2]),
        ("rho1", traj.joints[:, 0]),
        ("rho2", traj.joints[:, 1]),
        ("rho3", traj.joints[:, 2]),
    ]
    rates = _rates(traj)
    if rates is not None:
        columns += [(name, rates[:, k]) for k, name in enumerate(RATE_COLUMNS)]
    for key, column in columns:
        yield f', "{key}": ['
        for i in range(0, column.size, _ROWS):
            yield (", " if i else "") + _json_numbers(column[i : i + _ROWS])
        yield "]"
    yield "}"


def to_json(traj: JointTrajectory) -> str:
    """JSON text of :func:`to_model` (non-finite numbers written as ``null``)."""
    return "".join(iter_json(traj))


def iter_csv(traj: JointTrajectory) -> Iterator[str]:
    """The CSV text of :func:`to_csv`, in pieces of a few thousand rows."""
    rates = _rates(traj)
    extra = "".join(f",{name}" for name in RATE_COLUMNS) if rates is not None else ""
    yield f"t_s,line,x,y,z,rho1,rho2,rho3{extra}\n"
    for i in range(0, traj.t_s.size, _ROWS):
        parts = [traj.points[i : i + _ROWS], traj.joints[i : i + _ROWS]]
        if rates is not None:
            parts.append(rates[i : i + _ROWS])
        data = np.column_stack(parts)
        rows = zip(
            traj.t_s[i : i + _ROWS].tolist(),
            traj.line[i : i + _ROWS].tolist(),
            data.tolist(),
            strict=True,
        )
        yield "".join(
            f"{t:.6f},{ln}," + ",".join(f"{v:.6f}" for v in vals) + "\n" for t, ln, vals in rows
        )


def to_csv(traj: JointTrajectory) -> str:
    """CSV text: header ``t_s,line,x,y,z,rho1,rho2,rho3`` (with dynamics, then the
    joints' velocities and accelerations, :data:`RATE_COLUMNS`), one row per point.

    Times to the µs, lengths to the nm (rates to 1e-6 mm/s and mm/s²).
    """
    return "".join(iter_csv(traj))


def _num(v: float, digits: int = 6) -> str:
    """A number as RS274/NGC reads it: positional, no exponent."""
    return np.format_float_positional(v, precision=digits, unique=False, trim="-")


def iter_gcode(traj: JointTrajectory) -> Iterator[str]:
    """The text of :func:`to_gcode`, in pieces of a few thousand blocks."""
    yield (
        "(pkmcheck joint-space program: X Y Z are rho1 rho2 rho3, mm)\n"
        f"(tolerance {traj.tolerance_mm:g} mm, {traj.t_s.size} points, "
        f"{traj.duration_s:.3f} s)\n"
        "G21 G90 G17 G93\n"
    )
    rho = traj.joints
    prev: FloatArray | None = None
    prev_t = 0.0
    out: list[str] = []
    for i in range(traj.t_s.size):
        if len(out) >= _ROWS:
            yield "".join(out)
            out = []
        r = rho[i]
        if not np.isfinite(r).all():
            out.append(f"(line {int(traj.line[i])}: unreachable posture skipped)\n")
            continue
        axes = f"X{_num(float(r[0]))} Y{_num(float(r[1]))} Z{_num(float(r[2]))}"
        t = float(traj.t_s[i])
        if prev is None:
            out.append(f"G0 {axes}\n")
        else:
            dt_min = (t - prev_t) / 60.0
            if dt_min > 0:
                out.append(f"G1 {axes} F{_num(1.0 / dt_min, 9)}\n")
            elif not np.array_equal(r, prev):
                out.append(f"G0 {axes}\n")
            else:
                continue
        prev, prev_t = r, t
    out.append("M2\n")
    yield "".join(out)


def to_gcode(traj: JointTrajectory) -> str:
    """A joint-space program: X Y Z carry ρ_1 ρ_2 ρ_3 (mm), G93 inverse-time feeds.

    The first block is a ``G0`` to the first posture (zero-length when the machine is
    there already); every later point is a ``G1`` whose ``F`` is ``1 / duration`` in
    1/min, so each segment keeps its time stamp difference. Segments of zero duration
    that move (feedless moves) are written as ``G0``; points that repeat the previous
    one with no time are dropped. Unreachable postures (NaN) cannot be written and are
    skipped with a comment.
    """
    return "".join(iter_gcode(traj))

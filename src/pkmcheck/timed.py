"""The report's ``timing``: the program timed by the planner model, and the joints'
velocities and accelerations checked against their ``[JOINT_n]`` limits (docs/timing.md).

The checks are those of the timed family, declared once in :data:`pkmcheck.checks.TIMED`
(kind, severity, unit, messages, and which of the planner model's peaks and of the
controller's limits each reads); they are warnings: LinuxCNC's planner, in world mode,
holds the Cartesian axes to their limits and lets the joints exceed theirs; whether the
drives follow is the machine's affair.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import FloatArray
from pkmcheck.checks import TIMED

if TYPE_CHECKING:
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.kinematics.machine import Dynamics, MachineDescription
    from pkmcheck.planner.joints import JointPeaks
    from pkmcheck.report import Axis, TimedViolation, Timing

__all__ = ["LIMIT_SLACK", "PER_MOTION_MAX", "timed_violations", "timing_of"]

#: Up to this many motions the timing lists each motion's duration, peaks and feed; a
#: larger program's report keeps the totals and the violations only (10⁶ motions' columns
#: are 150 MB of JSON, more to write than the whole validation costs).
PER_MOTION_MAX = 100_000

_AXES: tuple[Axis, ...] = ("rho1", "rho2", "rho3")
#: Relative slack before a joint counts as over its limit: the bounds are computed in
#: double precision from the same formulas that set the planner's limits, so a joint
#: held exactly at its limit (a serial machine at its axis speed) is not reported.
LIMIT_SLACK = 1e-9


def timed_violations(motions: Motions, peaks: JointPeaks, dynamics: Dynamics,
                     cruise_mm_s: FloatArray) -> list[TimedViolation]:
    """The violations of one joint and kind over runs of consecutive motions.

    Parameters
    ----------
    motions
        The motions (for their lines).
    peaks
        The joints' certified peaks and over-limit windows
        (:func:`pkmcheck.planner.joints.certified_joint_peaks`): a motion is over a
        limit where its upper bound is (its window is set), its ``worst`` the attained
        peak, its ``max_feed`` from the upper bound (a feed that holds).
    dynamics
        The limits (``joint_max_velocity``, ``joint_max_acceleration``).
    cruise_mm_s : (N,)
        Each motion's highest path speed, mm/s.
    """
    from pkmcheck.report import TimedViolation

    bound = peaks.peaks if peaks.upper is None else peaks.upper
    found: list[tuple[int, int, int, int]] = []  # (first motion, check, joint, last motion)
    for k, check in enumerate(TIMED):
        assert check.timed is not None  # every check of the timed family says what it reads
        over = ~np.isnan(getattr(peaks, f"{check.timed.quantity}_over")[:, :, 0])
        for j in range(3):  # a few checks, three joints: runs found by whole-array passes
            edges = np.diff(np.concatenate([[0], over[:, j].astype(np.int8), [0]]))
            starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
            found += [(int(a), k, j, int(b)) for a, b in zip(starts, ends, strict=True)]
    found.sort()
    out: list[TimedViolation] = []
    for first, k, j, last in found:
        check = TIMED[k]
        assert check.timed is not None
        values = getattr(peaks, check.timed.quantity)
        windows = getattr(peaks, f"{check.timed.quantity}_over")
        column = 3 * (check.timed.quantity == "acceleration") + j  # of peaks and bounds
        limit = float(check.timed.limit(dynamics)[j])
        w = first + int(np.argmax(values[first:last + 1, j]))
        worst = float(values[w, j])
        # a feed that holds: from the certified upper bound, never the attained value
        max_feed = (float(cruise_mm_s[w] * 60.0 * limit / bound[w, column])
                    if check.timed.hold_feed else None)
        if worst > limit:
            message = check.message.format(axis=_AXES[j], worst=f"{worst:.4g}",
                                           limit=f"{limit:.4g}", max_feed=f"{max_feed or 0.0:.0f}")
        else:  # within the bounds' precision of the limit: not proven under it
            message = (f"{_AXES[j]} {check.timed.quantity} reaches {worst:.4g} {check.unit}, "
                       f"up to {bound[w, column]:.4g}: not proven within its limit "
                       f"{limit:.4g} {check.unit}")
            if max_feed is not None:
                message += f" (the feed that holds: {max_feed:.0f} mm/min)"
        out.append(TimedViolation(
            kind=check.kind, line=int(motions.line[first]),
            last_line=int(motions.line[last]), motions=(first, last), axis=_AXES[j],
            worst=worst, worst_line=int(motions.line[w]), limit=limit,
            t_start_s=float(windows[first, j, 0]), t_end_s=float(windows[last, j, 1]),
            max_feed=max_feed, message=message,
        ))
    return out


def timing_of(motions: Motions, machine: MachineDescription, dynamics: Dynamics,
              constant_feed_s: float) -> Timing:
    """The report's ``timing`` of a program's motions on a resolved machine: the planner
    LinuxCNC would use, junction by junction (:func:`pkmcheck.planner.model.
    plan_timeline`: exact stop if all is in G61.1, else the blend model), its dwells, and
    the joints' rates along its timeline's pieces.

    Parameters
    ----------
    motions
        The interpreted motions (machine coordinates).
    machine
        The resolved machine (table origin and joint limits set).
    dynamics
        The controller's limits.
    constant_feed_s
        The constant-feed estimate of the program's time, s (kept beside the planner's).
    """
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner.joints import UNDER_RTOL, certified_joint_peaks
    from pkmcheck.planner.naivecam import queued_timeline
    from pkmcheck.report import Timing
    from pkmcheck.timing import effective_feeds

    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, machine.rapid_rate, curves.length)
    # in G64 Q the planner runs the segments the interpreter merges (planner/naivecam.py)
    timeline, queued = queued_timeline(motions, curves, dynamics, feeds)
    limits_v = np.asarray(dynamics.joint_max_velocity)
    limits_a = np.asarray(dynamics.joint_max_acceleration)
    pieces = timeline.pieces
    # each motion's highest path speed (the feed a joint's velocity limit is scaled by)
    cruise = np.zeros(timeline.motions)
    np.maximum.at(cruise, pieces.motion, np.maximum(pieces.v0, pieces.v1))
    per_motion = len(motions) <= PER_MOTION_MAX
    # a joint held exactly at its limit (a serial machine at its axis speed) is not over;
    # the peaks of motions within their limits are known to UNDER_RTOL where the report
    # lists them, else only proven within the limits
    peaks = certified_joint_peaks(timeline, machine,
                                  limits_v * (1 + LIMIT_SLACK), limits_a * (1 + LIMIT_SLACK),
                                  under_rtol=UNDER_RTOL if per_motion else None)
    duration = timeline.duration
    if queued is not None:  # a segment's peaks count for each motion it covers
        peaks, cruise = queued.joint_peaks(peaks), queued.largest(cruise)
        duration = queued.durations(duration)
    hold = None
    if per_motion:
        scale = np.ones(len(motions))
        with np.errstate(divide="ignore", invalid="ignore"):
            for j in range(3):  # three joints: the feed each one holds, the least of them
                peak = peaks.velocity[:, j] if peaks.upper is None else peaks.upper[:, j]
                np.minimum(scale, np.where(peak > 0, limits_v[j] / peak, np.inf), out=scale)
        hold = cruise * 60.0 * scale
    # built without validation: every column is a float64 or int64 array's list
    return Timing.model_construct(
        model="blend" if timeline.model == "blend" else "exact_stop",
        cycle_time_s=timeline.total,
        constant_feed_estimate_s=constant_feed_s,
        accelerating_s=float(pieces.duration[pieces.a != 0].sum()),
        dynamics=dynamics,
        per_motion=per_motion,
        violations=timed_violations(motions, peaks, dynamics, cruise),
        line=motions.line.tolist() if per_motion else None,
        duration_s=duration.tolist() if per_motion else None,
        peak_velocity={a: peaks.velocity[:, j].tolist() for j, a in enumerate(_AXES)} if per_motion
        else None,
        peak_acceleration={a: peaks.acceleration[:, j].tolist() for j, a in enumerate(_AXES)}
        if per_motion else None,
        hold_feed=hold.tolist() if hold is not None else None,
    )

"""The report's ``timing``: the program timed by the planner model, and the joints'
velocities and accelerations checked against their ``[JOINT_n]`` limits (docs/timing.md).

The two checks (:data:`pkmcheck.report.TimedKind`) are warnings: LinuxCNC's planner, in
world mode, holds the Cartesian axes to their limits and lets the joints exceed theirs;
whether the drives follow is the machine's affair.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, get_args

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray

if TYPE_CHECKING:
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.kinematics.machine import Dynamics, MachineDescription
    from pkmcheck.planner.joints import JointRates
    from pkmcheck.report import TimedViolation, Timing

__all__ = ["timed_violations", "timing_of"]

_AXES = ("rho1", "rho2", "rho3")
#: Relative slack before a joint counts as over its limit: the peaks are evaluated in
#: double precision from the same formulas that set the planner's limits, so a joint
#: held exactly at its limit (a serial machine at its axis speed) is not reported.
_SLACK = 1e-9


def timed_violations(motions: Motions, rates: JointRates, dynamics: Dynamics,
                     cruise_mm_s: FloatArray) -> list[TimedViolation]:
    """One violation per motion, joint and kind where the joint exceeds its limit.

    Parameters
    ----------
    motions
        The motions (for their lines).
    rates
        The joints' rates at the evaluated instants (:func:`pkmcheck.planner.joints.joint_rates`).
    dynamics
        The limits (``joint_max_velocity``, ``joint_max_acceleration``).
    cruise_mm_s : (N,)
        Each motion's highest path speed, mm/s.
    """
    from pkmcheck.report import TimedKind, TimedViolation

    kinds = get_args(TimedKind)
    out: list[TimedViolation] = []
    limits = (np.asarray(dynamics.joint_max_velocity), np.asarray(dynamics.joint_max_acceleration))
    values = (rates.velocity, rates.acceleration)
    peaks = (rates.peak_velocity, rates.peak_acceleration)
    units = ("mm/s", "mm/s²")
    found: list[tuple[int, int, int]] = []  # (motion, kind, joint)
    for k in range(2):
        over = peaks[k] > limits[k][None, :] * (1 + _SLACK)
        found += [(int(m), k, int(j)) for m, j in zip(*np.nonzero(over), strict=True)]
    found.sort()
    if not found:
        return out
    per = rates.t.size // rates.peak_velocity.shape[0]
    for m, k, j in found:
        # each motion's instants are contiguous, the same number for every motion
        sel: IntArray = np.arange(m * per, (m + 1) * per)
        hot = sel[np.abs(values[k][sel, j]) > limits[k][j] * (1 + _SLACK)]
        worst = float(peaks[k][m, j])
        max_feed = None
        if k == 0:
            max_feed = float(cruise_mm_s[m] * 60.0 * limits[0][j] / worst)
        what = "velocity" if k == 0 else "acceleration"
        message = (f"{_AXES[j]} {what} {worst:.4g} {units[k]} exceeds its limit "
                   f"{limits[k][j]:.4g} {units[k]}")
        if max_feed is not None:
            message += f" (the feed that holds: {max_feed:.0f} mm/min)"
        out.append(TimedViolation(
            kind=kinds[k], line=int(motions.line[m]), motion=m, axis=_AXES[j],
            worst=worst, limit=float(limits[k][j]), t_start_s=float(rates.t[hot].min()),
            t_end_s=float(rates.t[hot].max()), max_feed=max_feed, message=message,
        ))
    return out


def timing_of(motions: Motions, machine: MachineDescription, dynamics: Dynamics,
              constant_feed_s: float) -> Timing:
    """The report's ``timing`` of a program's motions on a resolved machine.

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
    from pkmcheck.planner import plan
    from pkmcheck.planner.joints import joint_rates
    from pkmcheck.report import Timing
    from pkmcheck.timing import effective_feeds

    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, machine.rapid_rate, curves.length)
    profile = plan(motions, curves, dynamics, feeds)
    rates = joint_rates(profile, curves, machine)
    limits_v = np.asarray(dynamics.joint_max_velocity)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(rates.peak_velocity > 0, limits_v[None, :] / rates.peak_velocity,
                         np.inf).min(axis=1)
    hold = profile.peak * 60.0 * np.minimum(scale, 1.0)
    return Timing(
        cycle_time_s=profile.total,
        constant_feed_estimate_s=constant_feed_s,
        accelerating_s=float((2.0 * profile.ramp).sum()),
        dynamics=dynamics,
        line=motions.line.tolist(),
        duration_s=profile.duration.tolist(),
        peak_velocity={a: rates.peak_velocity[:, j].tolist() for j, a in enumerate(_AXES)},
        peak_acceleration={a: rates.peak_acceleration[:, j].tolist()
                           for j, a in enumerate(_AXES)},
        hold_feed=hold.tolist(),
        violations=timed_violations(motions, rates, dynamics, profile.peak),
    )

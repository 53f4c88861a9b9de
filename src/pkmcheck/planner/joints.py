"""Joint velocities and accelerations along planned motions.

Along a motion ``M(s)``, ``s ∈ [0, 1]``, run at path speed ``v(t)`` and tangential
acceleration ``a(t)``, with ``s`` taken proportional to the path length (exact on lines,
circles and helices; on spirals and splines an approximation, docs/timing.md):
``ṡ = v / L``, ``s̈ = a / L``, the tool's ``ṗ = M'ṡ`` and ``p̈ = M''ṡ² + M's̈``. In the
table frame (``P = origin ∓ p``) the machine's mechanism turns the table point's rates
into the joints' (:meth:`pkmcheck.mechanisms.base.Mechanism.joint_rates`:
``ρ̇ = J⁻¹Ṗ`` and ``ρ̈ = J⁻¹P̈ + d(J⁻¹)/dt·Ṗ``; the 2-PRR's closed form is in
``mechanisms/prr2.py``). ``ρ_3 = z``. Straight short moves of a mechanism with compiled
closed forms (:attr:`~pkmcheck.mechanisms.base.Mechanism.kernel`) go to ``_lines.c``.

The peaks are found by evaluation, not certified bounds: at least :data:`SAMPLES`
instants per profile piece (both ends included, each piece with its own acceleration)
on arcs, splines and motions longer than :data:`DENSE_MM`, more where the motion sweeps
more than :data:`ARC_STEP_RAD` or runs more than :data:`PATH_STEP_MM` between two; the
ends of each piece on shorter straight moves, where the joints' rates change by a
fraction ``~ℓ/r`` of themselves along the move (``ℓ`` its length, ``r`` the legs' reach
across their rails: under 1/100 for ℓ ≤ 1 mm on the presets).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray

if TYPE_CHECKING:
    from pkmcheck.curves import Curves
    from pkmcheck.kinematics.machine import MachineDescription
    from pkmcheck.mechanisms.base import KernelGeometry
    from pkmcheck.planner.profile import Plan
    from pkmcheck.planner.timeline import Timeline

__all__ = ["DENSE_MM", "SAMPLES", "JointPeaks", "JointRates", "joint_peaks", "joint_rates",
           "rates_at", "second_derivatives", "timeline_joint_peaks"]

#: Instants evaluated per piece of a profile (ramp up, cruise, ramp down), ends included.
SAMPLES = 9
#: Straight moves up to this long, mm, are evaluated at their pieces' ends only.
DENSE_MM = 1.0
#: Most sweep between two evaluated instants of an arc, rad (15°): a joint rate that
#: turns with the tangent, ``∝ cos(θ − θ₀)``, is missed by at most 1 − cos 7.5° = 0.9 %.
ARC_STEP_RAD = np.pi / 12
#: Most path between two evaluated instants of a long move or a spline, mm.
PATH_STEP_MM = 10.0
#: The instants per piece a motion may get (the least that meets both steps).
_LADDER = (SAMPLES, 17, 33, 65, 129, 257)
#: The instants per piece on a curve up to :data:`DENSE_MM` long.
_SHORT_LADDER = (2, 3, 5, SAMPLES)
#: Motions evaluated at once (the instants' arrays stay a few tens of MB).
BLOCK = 32_768


def _compiled_function() -> Any:
    """The compiled :func:`_line_rates` peaks and windows (``_lines.c``), built at install
    time where a C compiler and Python's headers are; ``None`` elsewhere."""
    try:
        from pkmcheck.planner import _lines  # type: ignore[attr-defined]
    except ImportError:
        return None
    return _lines.line_peaks


#: The compiled short-move peaks, or None (the tests set it to None to run numpy's).
compiled_line_peaks = _compiled_function()


@dataclass(frozen=True)
class JointRates:
    """Joint rates at the evaluated instants, and their peaks per motion.

    Attributes
    ----------
    motion : (K,)
        The motion of each instant.
    t : (K,)
        The instant, s from the program's start.
    velocity, acceleration : (K, 3)
        ``ρ̇`` (mm/s) and ``ρ̈`` (mm/s²) of ρ_1, ρ_2, ρ_3.
    peak_velocity, peak_acceleration : (N, 3)
        The largest ``|ρ̇|`` and ``|ρ̈|`` of each motion.
    """

    motion: IntArray
    t: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    peak_velocity: FloatArray
    peak_acceleration: FloatArray


def second_derivatives(curves: Curves, m: IntArray, s: FloatArray) -> FloatArray:
    """``d²M/ds²`` for motions ``m`` at parameters ``s``, ``(K, 3)`` mm.

    On an arc ``M = C + s·D + r(s)·e(φ)`` with ``r = r_0 + s·Δr``, ``φ = φ_0 + s·Δ``:
    ``M'' = 2Δr·Δ·e⊥ − r·Δ²·e``; on a cubic Bézier the usual
    ``6[(1−s)(P_0 − 2c_1 + c_2) + s(c_1 − 2c_2 + P_3)]``; 0 on a line.
    """
    out = np.zeros((m.size, 3))
    arc = curves.is_arc[m]
    if curves.spline is not None:
        arc = arc & ~curves.spline[m]
        k = np.flatnonzero(curves.spline[m])
        if k.size and curves.c1 is not None and curves.c2 is not None:
            mk, sk = m[k], s[k][:, None]
            p0, p3 = curves.base[mk], curves.base[mk] + curves.lin[mk]
            c1, c2 = curves.c1[mk], curves.c2[mk]
            out[k] = 6.0 * ((1 - sk) * (p0 - 2 * c1 + c2) + sk * (c1 - 2 * c2 + p3))
    k = np.flatnonzero(arc)
    if k.size:
        mk, sk = m[k], s[k]
        sweep, dr = curves.sweep[mk], curves.dr[mk]
        phi = curves.phi0[mk] + sk * sweep
        r = curves.r0[mk] + sk * dr
        c, sn = np.cos(phi)[:, None], np.sin(phi)[:, None]
        ea, eb = curves.ea[mk], curves.eb[mk]
        out[k] = (2.0 * dr * sweep)[:, None] * (c * eb - sn * ea) - (r * sweep**2)[:, None] * (
            c * ea + sn * eb
        )
    return out


def _instants(profile: Plan, m: IntArray, samples: int
              ) -> tuple[IntArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Motion, time, path position (mm), speed and acceleration of the evaluated instants
    of motions ``m``: ``samples`` per piece, ends included (a piece of no duration is
    evaluated at its start, as often)."""
    u = np.linspace(0.0, 1.0, samples)
    a, v = profile.acceleration[m], profile.peak[m]
    tr, tc = profile.ramp[m], profile.cruise[m]
    d_ramp = 0.5 * v * tr
    # piece 0: accelerate; piece 1: cruise; piece 2: decelerate (local time tau = u·T)
    tau0 = tr[:, None] * u
    tau1 = tc[:, None] * u
    tau2 = tr[:, None] * u
    pos = np.concatenate([
        0.5 * a[:, None] * tau0**2,
        d_ramp[:, None] + v[:, None] * tau1,
        (d_ramp + v * tc)[:, None] + v[:, None] * tau2 - 0.5 * a[:, None] * tau2**2,
    ], axis=1)
    speed = np.concatenate([a[:, None] * tau0, np.broadcast_to(v[:, None], tau1.shape),
                            v[:, None] - a[:, None] * tau2], axis=1)
    acc = np.concatenate([np.broadcast_to(a[:, None], tau0.shape), np.zeros_like(tau1),
                          np.broadcast_to(-a[:, None], tau2.shape)], axis=1)
    t = profile.start[m][:, None] + np.concatenate(
        [tau0, tr[:, None] + tau1, (tr + tc)[:, None] + tau2], axis=1)
    motion = np.repeat(m, 3 * samples)
    return motion, t.ravel(), pos.ravel(), speed.ravel(), acc.ravel()


def rates_at(curves: Curves, machine: MachineDescription, motion: IntArray, s: FloatArray,
             speed: FloatArray, acc: FloatArray, length: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
    """``ρ̇`` (mm/s) and ``ρ̈`` (mm/s²), ``(K, 3)`` each, at parameters ``s`` of motions
    ``motion`` run at path speed ``speed`` (mm/s) and tangential acceleration ``acc``
    (mm/s²); ``length`` (mm) each motion's path length (the module docstring's formulas).
    """
    from pkmcheck.frames import carrier_sign, machine_to_table
    from pkmcheck.mechanisms.parsed import mechanism_for

    with np.errstate(divide="ignore", invalid="ignore"):
        sd = np.where(length > 0, speed / length, 0.0)
        sdd = np.where(length > 0, acc / length, 0.0)
    d1 = curves.derivatives(motion, s)
    d2 = second_derivatives(curves, motion, s)
    pdot = d1 * sd[:, None]
    pddot = d2 * (sd * sd)[:, None] + d1 * sdd[:, None]
    sign = carrier_sign(machine)
    vel = np.empty((s.size, 3))
    accel = np.empty((s.size, 3))
    vel[:, 2], accel[:, 2] = pdot[:, 2], pddot[:, 2]
    tv, ta = sign * pdot[:, :2], sign * pddot[:, :2]  # the table point's rates
    p = machine_to_table(machine, curves.points(motion, s))
    vel[:, :2], accel[:, :2] = mechanism_for(machine).joint_rates(p, tv, ta)
    return vel, accel


def joint_rates(profile: Plan, curves: Curves, machine: MachineDescription,
                m: IntArray | None = None, samples: int = SAMPLES) -> JointRates:
    """``ρ̇`` and ``ρ̈`` at ``samples`` instants per profile piece of motions ``m`` (all
    by default), and their peaks (``(len(m), 3)``).

    Parameters
    ----------
    profile
        The motions' profiles (:func:`pkmcheck.planner.plan`).
    curves
        Their exact curves, machine mm.
    machine
        The resolved machine (table origin set).
    m : (K,), optional
        The motions to evaluate.
    samples
        Instants per piece, ends included.
    """
    if m is None:
        m = np.arange(profile.length.size)
    motion, t, pos, speed, acc = _instants(profile, m, samples)
    length = profile.length[motion]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(length > 0, np.clip(pos / length, 0.0, 1.0), 0.0)
    vel, accel = rates_at(curves, machine, motion, s, speed, acc, length)
    return JointRates(motion, t, vel, accel, _peaks(vel, m.size), _peaks(accel, m.size))


def _peaks(values: FloatArray, n: int) -> FloatArray:
    """The largest ``|values|`` of each of ``n`` motions' instants, ``(n, 3)``: one
    elementwise maximum per instant (numpy's reduction across the short middle axis of
    ``(n, per, 3)`` costs several times more)."""
    rows = np.abs(values).reshape(n, -1, 3)
    out: FloatArray = rows[:, 0].copy()
    for k in range(1, rows.shape[1]):  # the few instants of a motion, not its points
        np.maximum(out, rows[:, k], out=out)
    return out


@dataclass(frozen=True)
class JointPeaks:
    """Each motion's joint peaks, and when a joint is over its limit.

    Attributes
    ----------
    peaks : (N, 6)
        The largest ``|ρ̇|`` (mm/s) of ρ_1, ρ_2, ρ_3, then the largest ``|ρ̈|`` (mm/s²).
    windows : (N, 12)
        Per joint the first and last evaluated instant (s from the program's start) over
        its velocity limit, then over its acceleration limit; NaN where never.
    """

    peaks: FloatArray
    windows: FloatArray

    @property
    def velocity(self) -> FloatArray:
        """``(N, 3)``: the velocity peaks."""
        return self.peaks[:, :3]

    @property
    def acceleration(self) -> FloatArray:
        """``(N, 3)``: the acceleration peaks."""
        return self.peaks[:, 3:]

    @property
    def velocity_over(self) -> FloatArray:
        """``(N, 3, 2)``: the windows over the velocity limits."""
        return self.windows[:, :6].reshape(-1, 3, 2)

    @property
    def acceleration_over(self) -> FloatArray:
        """``(N, 3, 2)``: the windows over the acceleration limits."""
        return self.windows[:, 6:].reshape(-1, 3, 2)


def _windows(t: FloatArray, values: FloatArray, limit: FloatArray, per: int) -> FloatArray:
    """First and last instant of each motion's ``per`` instants where ``|values|`` is
    over ``limit`` (per joint), ``(n, 3, 2)``; NaN where never."""
    over = (np.abs(values) > limit[None, :]).reshape(-1, per, 3)
    tt = t.reshape(-1, per)[:, :, None]
    first = np.where(over, tt, np.inf).min(axis=1)
    last = np.where(over, tt, -np.inf).max(axis=1)
    out = np.stack([first, last], axis=2)
    out[~over.any(axis=1)] = np.nan
    return out


def joint_peaks(profile: Plan, curves: Curves, machine: MachineDescription,
                velocity_limit: FloatArray, acceleration_limit: FloatArray) -> JointPeaks:
    """Every motion's joint peaks and over-limit windows, in blocks of :data:`BLOCK`
    motions; :data:`SAMPLES` instants per piece on arcs, splines and moves longer than
    :data:`DENSE_MM`, the pieces' ends on the others.

    Parameters
    ----------
    profile, curves, machine
        As :func:`joint_rates`.
    velocity_limit, acceleration_limit : (3,)
        The joints' limits, mm/s and mm/s².
    """
    n = profile.length.size
    peaks, windows = np.empty((n, 6)), np.empty((n, 12))
    dense = curves.is_arc | (profile.length > DENSE_MM)
    sparse = np.flatnonzero(~dense)
    # instants per piece: enough that no piece has more than ARC_STEP_RAD of sweep or
    # PATH_STEP_MM of path between two of them (a whole motion's, for every piece)
    with np.errstate(invalid="ignore", over="ignore"):
        steps = np.maximum(np.nan_to_num(np.abs(curves.sweep) / ARC_STEP_RAD),
                           profile.length / PATH_STEP_MM)
    need = np.searchsorted(np.asarray(_LADDER) - 1, np.ceil(steps))
    need = np.minimum(need, len(_LADDER) - 1)
    chosen = np.flatnonzero(dense)
    groups = need[chosen]
    # one evaluation per number of instants the motions need, none for those none needs
    todo = [(chosen[groups == k], _LADDER[k]) for k in np.unique(groups).tolist()]
    todo.append((sparse, 2))
    from pkmcheck.mechanisms.parsed import mechanism_for

    kernel = mechanism_for(machine).kernel  # the compiled closed forms' capability
    if compiled_line_peaks is not None and kernel is not None and sparse.size:
        todo.pop()
        _compiled_lines(profile, curves, machine, kernel, sparse, velocity_limit,
                        acceleration_limit, peaks, windows)
    for chosen, samples in todo:
        for lo in range(0, chosen.size, BLOCK):  # blocks of motions, not points
            m = chosen[lo:lo + BLOCK]
            if samples == 2:
                r = _line_rates(profile, curves, machine, m)
            else:
                r = joint_rates(profile, curves, machine, m, samples)
            peaks[m, :3], peaks[m, 3:] = r.peak_velocity, r.peak_acceleration
            windows[m] = np.nan
            # the windows of the motions over a limit only
            hot = np.flatnonzero((r.peak_velocity > velocity_limit).any(axis=1)
                                 | (r.peak_acceleration > acceleration_limit).any(axis=1))
            if hot.size:
                per = r.t.size // m.size
                rows = (hot[:, None] * per + np.arange(per)).ravel()
                windows[m[hot], :6] = _windows(r.t[rows], r.velocity[rows], velocity_limit,
                                               per).reshape(-1, 6)
                windows[m[hot], 6:] = _windows(r.t[rows], r.acceleration[rows],
                                               acceleration_limit, per).reshape(-1, 6)
    return JointPeaks(peaks, windows)


def _compiled_lines(profile: Plan, curves: Curves, machine: MachineDescription,
                    kernel: KernelGeometry, m: IntArray, velocity_limit: FloatArray,
                    acceleration_limit: FloatArray, peaks: FloatArray, windows: FloatArray
                    ) -> None:
    """:func:`_line_rates`' peaks and windows of straight motions ``m`` by ``_lines.c``,
    written into their rows of ``peaks (N, 6)`` and ``windows (N, 12)``: the closed forms
    of the mechanisms the compiled kernels know (its ``kernel``: the 2-PRR's legs, or the
    serial machine's ``ρ = P``)."""
    assert machine.table_origin is not None
    sign = -1.0 if machine.carrier == "table" else 1.0
    params = [float(kernel.serial), sign, *machine.table_origin]
    if kernel.serial:
        params += [0.0] * 12
    else:
        for i in range(2):
            params += [*kernel.origins[i], *kernel.dirs[i], kernel.lengths[i], kernel.modes[i]]

    def flat(x: FloatArray) -> FloatArray:
        out: FloatArray = np.ascontiguousarray(x, dtype=np.float64)
        return out

    compiled_line_peaks(
        np.ascontiguousarray(m, dtype=np.int64), flat(curves.base), flat(curves.lin),
        flat(profile.length), flat(profile.peak), flat(profile.acceleration),
        flat(profile.ramp), flat(profile.cruise), flat(profile.start),
        np.asarray(params, dtype=np.float64),
        np.concatenate([velocity_limit, acceleration_limit]).astype(np.float64),
        peaks, windows)


def _line_rates(profile: Plan, curves: Curves, machine: MachineDescription, m: IntArray
                ) -> JointRates:
    """:func:`joint_rates` at the pieces' ends of straight motions ``m`` (two instants
    per piece), in closed form: along a line of unit direction ``T`` (table frame)
    ``ρ̇_i = v g_i·T`` and ``ρ̈_i = v² Tᵀ H_i T + a g_i·T``, with ``g_i·T`` and ``Tᵀ H_i T``
    computed once at each of the four points where the pieces meet (the short moves of
    a large program: the same values, fewer operations). ``g`` and ``h`` are the
    mechanism's (:meth:`~pkmcheck.mechanisms.base.Mechanism.joint_rates` along ``T``)."""
    from pkmcheck.frames import carrier_sign, machine_to_table
    from pkmcheck.mechanisms.parsed import mechanism_for

    length = profile.length[m]
    v, a = profile.peak[m], profile.acceleration[m]
    tr, tc, t0 = profile.ramp[m], profile.cruise[m], profile.start[m]
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = np.where(length[:, None] > 0, curves.lin[m] / length[:, None], 0.0)
        sr = np.where(length > 0, 0.5 * v * tr / length, 0.0)
    # the six instants: ramp up (start, end), cruise (start, end), ramp down (start, end)
    t = np.stack([t0, t0 + tr, t0 + tr, t0 + tr + tc, t0 + tr + tc, t0 + 2 * tr + tc], axis=1)
    speed = np.stack([np.zeros_like(v), v, v, v, v, np.zeros_like(v)], axis=1)
    acc = np.stack([a, a, np.zeros_like(a), np.zeros_like(a), -a, -a], axis=1)
    point = (0, 1, 1, 2, 2, 3)  # which of the four points each instant is at
    vel = np.empty((m.size, 6, 3))
    accel = np.empty((m.size, 6, 3))
    vel[:, :, 2] = speed * unit[:, 2:3]
    accel[:, :, 2] = acc * unit[:, 2:3]
    tt = carrier_sign(machine) * unit[:, :2]
    mech = mechanism_for(machine)
    base = curves.base[m]
    still = np.zeros_like(tt)
    for q, f in enumerate((np.zeros_like(sr), sr, 1.0 - sr, np.ones_like(sr))):
        # at each of the four points where the pieces meet, the joints' rates along the
        # line's unit tangent (g·T) and their acceleration at unit speed (Tᵀ H T): then
        # ρ̇ = v g·T and ρ̈ = v² Tᵀ H T + a g·T at the instants there
        at = machine_to_table(machine, base + f[:, None] * curves.lin[m])
        g, h = mech.joint_rates(at, tt, still)
        for k in np.flatnonzero(np.asarray(point) == q).tolist():  # its instants
            vel[:, k, :2] = speed[:, k, None] * g
            accel[:, k, :2] = speed[:, k, None] ** 2 * h + acc[:, k, None] * g
    vel_rows, acc_rows = vel.reshape(-1, 3), accel.reshape(-1, 3)
    return JointRates(np.repeat(m, 6), t.ravel(), vel_rows, acc_rows,
                      _peaks(vel_rows, m.size), _peaks(acc_rows, m.size))


def _piece_instants(timeline: Timeline, k: IntArray, tau: FloatArray
                    ) -> tuple[IntArray, FloatArray, FloatArray, FloatArray]:
    """The curve, its parameter ``s`` (the fraction of its length), the speed (mm/s) and
    the tangential acceleration (mm/s²) at instants ``tau`` (``(K, S)`` s into each of
    pieces ``k``), each ``(K·S,)``: ``d = d_0 + v_0 τ + a τ²/2``, ``v = v_0 + a τ``."""
    p, curves = timeline.pieces, timeline.curves
    samples = tau.shape[1]
    a = p.a[k][:, None]
    d = np.minimum(p.d0[k][:, None] + p.v0[k][:, None] * tau + 0.5 * a * tau**2,
                   p.d1[k][:, None]).ravel()
    curve = np.repeat(p.curve[k], samples)
    length = curves.length[curve]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(length > 0, np.clip(d / length, 0.0, 1.0), 0.0)
    return curve, s, (p.v0[k][:, None] + a * tau).ravel(), np.repeat(p.a[k], samples)


def _piece_line_rates(timeline: Timeline, machine: MachineDescription, k: IntArray,
                      tau: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``ρ̇`` and ``ρ̈`` at instants ``tau`` (``(K, S)`` s into each piece) of pieces ``k``
    on straight curves, ``(K·S, 3)`` each, in closed form: along a line of unit
    direction ``T`` (table frame) ``ρ̇_i = v g_i·T`` and ``ρ̈_i = v² Tᵀ H_i T + a g_i·T``,
    with ``g_i·T`` and ``Tᵀ H_i T`` the mechanism's rates along ``T`` at unit speed (no
    curve derivatives to take)."""
    from pkmcheck.frames import carrier_sign, machine_to_table
    from pkmcheck.mechanisms.parsed import mechanism_for

    curves = timeline.curves
    c, s, speed, acc_t = _piece_instants(timeline, k, tau)
    length = curves.length[c]
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = np.where(length[:, None] > 0, curves.lin[c] / length[:, None], 0.0)
    at = machine_to_table(machine, curves.base[c] + s[:, None] * curves.lin[c])
    tt = carrier_sign(machine) * unit[:, :2]
    g, h = mechanism_for(machine).joint_rates(at, tt, np.zeros_like(tt))
    vel = np.empty((c.size, 3))
    acc = np.empty((c.size, 3))
    vel[:, :2] = speed[:, None] * g
    acc[:, :2] = (speed * speed)[:, None] * h + acc_t[:, None] * g
    vel[:, 2], acc[:, 2] = speed * unit[:, 2], acc_t * unit[:, 2]
    return vel, acc


def timeline_joint_peaks(timeline: Timeline, machine: MachineDescription,
                         limit_v: FloatArray, limit_a: FloatArray) -> JointPeaks:
    """Every motion's joint peaks and over-limit windows along a timeline's pieces, by
    evaluation at instants of each piece (:func:`rates_at`; not certified bounds): both
    ends of a piece on a straight curve up to :data:`DENSE_MM` long (in closed form), on
    an arc that short (a blend arc) enough that no two are :data:`ARC_STEP_RAD` of the
    piece's sweep apart; otherwise at least :data:`SAMPLES` and more so that no two
    instants are more than :data:`ARC_STEP_RAD` of the piece's sweep or
    :data:`PATH_STEP_MM` of its path apart.
    A piece of no duration is not evaluated (its instant is its neighbours'). A piece's
    instants count for the motion it is reported on.

    Parameters
    ----------
    timeline
        The timed program (:mod:`pkmcheck.planner.timeline`).
    machine
        The resolved machine (table origin set).
    limit_v, limit_a : (3,)
        The joints' limits, mm/s and mm/s².
    """
    n = timeline.motions
    peaks, windows = np.zeros((n, 6)), np.full((n, 12), np.nan)
    p, curves = timeline.pieces, timeline.curves
    live = np.flatnonzero(p.duration > 0)
    c = p.curve[live]
    span = p.d1[live] - p.d0[live]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        share = np.where(curves.length[c] > 0, span / curves.length[c], 0.0)
        steps = np.maximum(np.nan_to_num(np.abs(curves.sweep[c]) * share / ARC_STEP_RAD),
                           span / PATH_STEP_MM)
    need = np.minimum(np.searchsorted(np.asarray(_LADDER) - 1, np.ceil(steps)),
                      len(_LADDER) - 1)
    ladder = np.asarray(_LADDER)[need]
    # on a curve up to DENSE_MM long the joints' rates at unit speed hardly change: the
    # instants follow only the tangent's turn (a blend arc's normal acceleration turns
    # with it), ARC_STEP_RAD apart, both ends at least
    short = curves.length[c] <= DENSE_MM
    few = np.asarray(_SHORT_LADDER)[np.minimum(
        np.searchsorted(np.asarray(_SHORT_LADDER) - 1, np.ceil(steps)), len(_SHORT_LADDER) - 1)]
    ladder[short] = np.where(few[short] <= SAMPLES, few[short], ladder[short])
    ladder[short & ~curves.is_arc[c]] = 2
    limits = np.concatenate([limit_v, limit_a])
    for samples in np.unique(ladder).tolist():  # one evaluation per number of instants
        chosen = live[ladder == samples]
        per_block = max(BLOCK * 4 // samples, 1)
        for lo in range(0, chosen.size, per_block):  # blocks of pieces, not points
            k = chosen[lo:lo + per_block]
            tau = p.duration[k][:, None] * np.linspace(0.0, 1.0, samples)
            # straight pieces in closed form, the others (arcs, splines) by rates_at
            straight = ~curves.is_arc[p.curve[k]]
            vel, acc = np.empty((k.size, samples, 3)), np.empty((k.size, samples, 3))
            for part, line in ((np.flatnonzero(straight), True),
                               (np.flatnonzero(~straight), False)):
                if not part.size:
                    continue
                if line:
                    v, a = _piece_line_rates(timeline, machine, k[part], tau[part])
                else:
                    curve, s, speed, acc_t = _piece_instants(timeline, k[part], tau[part])
                    v, a = rates_at(curves, machine, curve, s, speed, acc_t,
                                    curves.length[curve])
                vel[part], acc[part] = v.reshape(-1, samples, 3), a.reshape(-1, samples, 3)
            vel, acc = vel.reshape(-1, 3), acc.reshape(-1, 3)
            values = np.abs(np.concatenate([vel, acc], axis=1))  # (K·samples, 6)
            motion = np.repeat(p.motion[k], samples)
            # the pieces are in time order, their motions too: one maximum per run
            first = np.flatnonzero(np.concatenate([[True], motion[1:] != motion[:-1]]))
            peaks[motion[first]] = np.maximum(peaks[motion[first]],
                                              np.maximum.reduceat(values, first, axis=0))
            over = values > limits[None, :]
            hot = np.flatnonzero(over.any(axis=1))
            if hot.size:
                t = (p.t0[k][:, None] + tau).ravel()[hot]
                for j in range(6):  # six rates: the instants over each limit
                    at = hot[over[hot, j]]
                    if not at.size:
                        continue
                    lo_t = np.full(n, np.inf)
                    hi_t = np.full(n, -np.inf)
                    tt = t[over[hot, j]]
                    np.minimum.at(lo_t, motion[at], tt)
                    np.maximum.at(hi_t, motion[at], tt)
                    seen = np.isfinite(lo_t)
                    col = windows[:, 2 * j:2 * j + 2]
                    col[seen, 0] = np.fmin(col[seen, 0], lo_t[seen])
                    col[seen, 1] = np.fmax(col[seen, 1], hi_t[seen])
    return JointPeaks(peaks, windows)

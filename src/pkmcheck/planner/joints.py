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
    from pkmcheck.planner.timeline import Pieces, Timeline

__all__ = ["DENSE_MM", "SAMPLES", "JointPeaks", "JointRates", "certified_joint_peaks",
           "joint_peaks", "joint_rates", "rates_at", "second_derivatives"]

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
        Per joint the first and last instant (s from the program's start) over its
        velocity limit, then over its acceleration limit; NaN where never. Certified
        (:func:`certified_joint_peaks`): the first and last instant not proven within the
        limit, of a motion whose upper bound is over it.
    upper : (N, 6) or None
        Certified upper bounds of the peaks, in the order of ``peaks``
        (:func:`certified_joint_peaks`); ``None`` where the peaks are evaluated only.
    """

    peaks: FloatArray
    windows: FloatArray
    upper: FloatArray | None = None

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


# -- certified peaks ------------------------------------------------------------------

#: The relative precision of a certified peak over its joint's limit: the upper bound
#: less the attained value, over the attained value.
PEAK_RTOL = 1e-3
#: The relative precision of the peaks of a motion proven within its limits (what the
#: report lists per motion; ``None`` to stop at the proof).
UNDER_RTOL = 1e-2
#: The time resolution of an over-limit window's ends, s.
WINDOW_S = 1e-3
#: Most halvings of a piece (2⁻⁴⁰ of it): a joint whose peak touches its limit to the
#: last bits cannot be decided; it is then counted over (the upper bound decides).
MAX_ROUNDS = 40
#: Most halvings of an interval whose bounds are not finite.
_UNBOUNDED_ROUNDS = 12


@dataclass(frozen=True)
class _Frame:
    """What every enclosure of a timeline needs, computed once."""

    curves: Curves
    family: Any  # pkmcheck.curves.Family of x, y, z
    sign: float
    origin: FloatArray
    mechanism: Any  # pkmcheck.mechanisms.base.Mechanism


def _frame(timeline: Timeline, machine: MachineDescription) -> _Frame:
    from pkmcheck.curves import Family
    from pkmcheck.frames import carrier_sign
    from pkmcheck.mechanisms.parsed import mechanism_for

    assert machine.table_origin is not None
    fam = Family.of(timeline.curves, np.eye(3), np.zeros(3))
    return _Frame(timeline.curves, fam, carrier_sign(machine),
                  np.asarray(machine.table_origin, dtype=np.float64), mechanism_for(machine))


def _stretch(pieces: Pieces, k: IntArray, tau: FloatArray, length: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
    """Curve parameter ``s`` and path speed ``v`` (mm/s, ≥ 0) of pieces ``k`` at local
    times ``tau``: ``d = d_0 + v_0 τ + a τ²/2`` held within the piece's stretch, ``s = d/L``
    (the planner's parameter, proportional to the path: the module docstring)."""
    v0, a = pieces.v0[k], pieces.a[k]
    d = np.clip(pieces.d0[k] + v0 * tau + 0.5 * a * tau * tau, pieces.d0[k], pieces.d1[k])
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(length > 0, np.clip(d / length, 0.0, 1.0), 0.0)
    return s, np.maximum(v0 + a * tau, 0.0)


def _mul(al: FloatArray, ah: FloatArray, bl: FloatArray, bh: FloatArray
         ) -> tuple[FloatArray, FloatArray]:
    from pkmcheck.curves import mul_range

    return mul_range(al, ah, bl, bh)


def _enclose(fr: _Frame, pieces: Pieces, k: IntArray, ta: FloatArray, tb: FloatArray
             ) -> tuple[FloatArray, FloatArray]:
    """Certified enclosures ``(K, 6)`` of ``ρ̇_1, ρ̇_2, ρ̇_3`` (mm/s) and ``ρ̈_1, ρ̈_2, ρ̈_3``
    (mm/s²) over the local times ``[ta, tb]`` of pieces ``k``.

    Along the stretch the curve parameter runs monotonically over ``[s(ta), s(tb)]`` (the
    speed is ≥ 0) and the speed over the hull of its ends (affine in time): the curve's
    certified ranges of ``M``, ``M'``, ``M''`` there (:func:`pkmcheck.curves.family_ranges`)
    give boxes of ``P``, ``Ṗ = M'·v/L`` and ``P̈ = M''·(v/L)² + M'·a/L`` by interval
    products, and the mechanism turns them into the joints' (``rate_bounds``,
    ``acceleration_bounds``); ``ρ_3 = z``."""
    from pkmcheck.curves import family_ranges

    c = pieces.curve[k]
    length = fr.curves.length[c]
    sa, va = _stretch(pieces, k, ta, length)
    sb, vb = _stretch(pieces, k, tb, length)
    rng = family_ranges(fr.family, fr.curves, c, sa, np.maximum(sa, sb), second=True)
    assert rng.d2_lo is not None and rng.d2_hi is not None
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(length > 0, 1.0 / length, 0.0)
    w_lo, w_hi = np.minimum(va, vb) * inv, np.maximum(va, vb) * inv  # ṡ, ≥ 0
    acc = pieces.a[k] * inv  # s̈
    # machine frame, rows x, y, z: Ṁ = M'ṡ, M̈ = M''ṡ² + M's̈
    d1l, d1h = _mul(rng.d_lo, rng.d_hi, w_lo, w_hi)
    d2l, d2h = _mul(rng.d2_lo, rng.d2_hi, w_lo * w_lo, w_hi * w_hi)
    e_lo, e_hi = _mul(rng.d_lo, rng.d_hi, acc, acc)
    d2l, d2h = d2l + e_lo, d2h + e_hi
    out_lo, out_hi = np.empty((k.size, 6)), np.empty((k.size, 6))
    out_lo[:, 2], out_hi[:, 2] = d1l[2], d1h[2]
    out_lo[:, 5], out_hi[:, 5] = d2l[2], d2h[2]

    def table(lo: FloatArray, hi: FloatArray, shift: FloatArray | float
              ) -> tuple[FloatArray, FloatArray]:
        # P = origin ± M (carrier): a mirrored box when the table carries the part
        if fr.sign > 0:
            return (lo[:2].T + shift), (hi[:2].T + shift)
        return (shift - hi[:2].T), (shift - lo[:2].T)

    p_lo, p_hi = table(rng.lo, rng.hi, fr.origin)
    v_lo, v_hi = table(d1l, d1h, 0.0)
    a_lo, a_hi = table(d2l, d2h, 0.0)
    mech = fr.mechanism
    out_lo[:, :2], out_hi[:, :2] = mech.rate_bounds(p_lo, p_hi, v_lo, v_hi)
    out_lo[:, 3:5], out_hi[:, 3:5] = mech.acceleration_bounds(p_lo, p_hi, v_lo, v_hi,
                                                              a_lo, a_hi)
    return out_lo, out_hi


def _values(fr: _Frame, machine: MachineDescription, pieces: Pieces, k: IntArray,
            tau: FloatArray) -> FloatArray:
    """``|ρ̇|`` and ``|ρ̈|`` ``(K, 6)`` at local times ``tau`` of pieces ``k``: attained
    values (:func:`rates_at`)."""
    c = pieces.curve[k]
    length = fr.curves.length[c]
    s, v = _stretch(pieces, k, tau, length)
    vel, acc = rates_at(fr.curves, machine, c, s, v, pieces.a[k], length)
    out: FloatArray = np.abs(np.concatenate([vel, acc], axis=1))
    return out


def _magnitudes(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The range of ``|x|`` for ``x ∈ [lo, hi]``."""
    top = np.maximum(np.abs(lo), np.abs(hi))
    low = np.where((lo <= 0.0) & (hi >= 0.0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    return low, top


def certified_joint_peaks(timeline: Timeline, machine: MachineDescription,
                          limit_v: FloatArray, limit_a: FloatArray, *,
                          rtol: float = PEAK_RTOL, under_rtol: float | None = UNDER_RTOL
                          ) -> JointPeaks:
    """Every motion's joint peaks, certified over the whole of every piece of a timeline.

    Each piece (constant tangential acceleration on an exact curve) starts as one time
    interval; every interval gets certified enclosures of ``ρ̇`` and ``ρ̈`` (:func:`_enclose`)
    and its ends their attained values (:func:`rates_at`). An interval is halved, all the
    undecided ones of the timeline at once, while for some joint and kind its upper bound
    is over the limit and either over the motion's attained peak by more than ``rtol`` of
    it or, straddling the limit, it lasts more than :data:`WINDOW_S` (an over-limit
    window's ends); at most
    :data:`MAX_ROUNDS` times. So, per motion, joint and kind: either every upper bound is
    within the limit (proven under it everywhere), or the peak is known to ``rtol``
    (attained value and upper bound) and the window's ends to :data:`WINDOW_S`.

    Parameters
    ----------
    timeline
        The timed program (:func:`pkmcheck.planner.timeline.timeline_of_plan`).
    machine
        The resolved machine (table origin set).
    limit_v, limit_a : (3,)
        The joints' limits, mm/s and mm/s².
    rtol
        The relative precision of a peak over its limit.
    under_rtol
        The relative precision of every other peak (``None``: a motion proven within its
        limits keeps the attained values of its pieces' ends only).

    Returns
    -------
    JointPeaks
        ``peaks`` the attained values (largest ``|ρ̇|``, ``|ρ̈|`` evaluated), ``upper``
        their certified upper bounds, ``windows`` the first and last instant not proven
        within the limit where the upper bound is over it (NaN elsewhere), each per
        motion.
    """
    pieces = timeline.pieces
    n = timeline.motions
    lim = np.concatenate([np.asarray(limit_v, float), np.asarray(limit_a, float)])
    fr = _frame(timeline, machine)
    attained = np.zeros((n, 6))
    upper = np.zeros((n, 6))
    # per motion and quantity: the first and last instant of the intervals not proven
    # within the limit (retired ones), and of those proven over it or evaluated over it
    first, last = np.full((n, 6), np.inf), np.full((n, 6), -np.inf)
    sure_first, sure_last = first.copy(), last.copy()
    k = np.arange(len(pieces))
    ta, tb = np.zeros(k.size), pieces.duration.copy()
    both = _values(fr, machine, pieces, np.concatenate([k, k]), np.concatenate([ta, tb]))
    va, vb = both[:k.size], both[k.size:]  # each interval's ends' values
    for depth in range(MAX_ROUNDS + 1):
        if not k.size:
            break
        mot = pieces.motion[k]
        at, bt = pieces.t0[k] + ta, pieces.t0[k] + tb
        np.maximum.at(attained, mot, np.maximum(va, vb))
        lo, hi = _enclose(fr, pieces, k, ta, tb)
        a_lo, a_hi = _magnitudes(lo, hi)
        a_hi = np.where(np.isnan(a_hi), np.inf, a_hi)  # no bound: over
        a_hi = np.maximum(a_hi, np.maximum(va, vb))  # rounding aside, it holds them
        peak = attained[mot]
        over = a_hi > lim
        # what is proven over the limit: an interval's every point, or an end's value
        np.minimum.at(sure_first, mot, np.where(a_lo > lim, at[:, None], np.inf))
        np.minimum.at(sure_first, mot, np.where(va > lim, at[:, None], np.inf))
        np.minimum.at(sure_first, mot, np.where(vb > lim, bt[:, None], np.inf))
        np.maximum.at(sure_last, mot, np.where(a_lo > lim, bt[:, None], -np.inf))
        np.maximum.at(sure_last, mot, np.where(va > lim, at[:, None], -np.inf))
        np.maximum.at(sure_last, mot, np.where(vb > lim, bt[:, None], -np.inf))
        lead, trail = first.copy(), last.copy()
        np.minimum.at(lead, mot, np.where(over, at[:, None], np.inf))
        np.maximum.at(trail, mot, np.where(over, bt[:, None], -np.inf))
        need = over & (a_hi > peak * (1.0 + rtol))
        if under_rtol is not None:
            need |= a_hi > peak * (1.0 + under_rtol)
        # a window's ends, to WINDOW_S: the first instant over the limit lies between
        # the first interval not proven within it and the first point proven over it;
        # while they are further apart the intervals straddling the limit between them
        # are halved (and the same at the end)
        # (down to WINDOW_S / 8: a joint that runs along its limit, within the bounds'
        # rounding, is never proven either side of it)
        straddle = over & (a_lo <= lim) & ((tb - ta) > 0.125 * WINDOW_S)[:, None]
        sf, sl = sure_first[mot], sure_last[mot]
        with np.errstate(invalid="ignore"):  # ∞ − ∞: nothing over, nothing to resolve
            need |= straddle & (sf - lead[mot] > WINDOW_S) & (at[:, None] < sf)
            need |= straddle & (trail[mot] - sl > WINDOW_S) & (bt[:, None] > sl)
        split = need.any(axis=1) if depth < MAX_ROUNDS else np.zeros(k.size, dtype=bool)
        if depth >= _UNBOUNDED_ROUNDS:
            # an interval with no finite bound (a leg at its reach limit, a motion out of
            # reach) is halved a few times only: it would stay unbounded
            split &= np.isfinite(a_hi).all(axis=1)
        done = ~split
        if done.any():
            md, od = mot[done], over[done]
            np.maximum.at(upper, md, a_hi[done])
            np.minimum.at(first, md, np.where(od, at[done][:, None], np.inf))
            np.maximum.at(last, md, np.where(od, bt[done][:, None], -np.inf))
        k, ta, tb, va, vb = k[split], ta[split], tb[split], va[split], vb[split]
        mid = 0.5 * (ta + tb)
        vm = _values(fr, machine, pieces, k, mid)
        k = np.concatenate([k, k])
        ta, tb = np.concatenate([ta, mid]), np.concatenate([mid, tb])
        va, vb = np.concatenate([va, vm]), np.concatenate([vm, vb])
    windows = np.full((n, 12), np.nan)
    hot = upper > lim
    windows[:, 0::2] = np.where(hot, first, np.nan)
    windows[:, 1::2] = np.where(hot, last, np.nan)
    return JointPeaks(attained, windows, upper)

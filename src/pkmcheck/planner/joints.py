"""Joint velocities and accelerations along planned motions.

Along a motion ``M(s)``, ``s ∈ [0, 1]``, run at path speed ``v(t)`` and tangential
acceleration ``a(t)``, with ``s`` taken proportional to the path length (exact on lines,
circles and helices; on spirals and splines an approximation, docs/timing.md):
``ṡ = v / L``, ``s̈ = a / L``, the tool's ``ṗ = M'ṡ`` and ``p̈ = M''ṡ² + M's̈``. In the
table frame (``P = origin ∓ p``) each leg's joint ``ρ_i = t_i − σ_i √(L_i² − n_i²)`` has
the gradient ``g_i = u_i + σ_i (n_i / r_i) u_i⊥`` (the row of ``J⁻¹``) and the Hessian
``σ_i L_i² / r_i³ · u_i⊥ u_i⊥ᵀ`` (``r_i = √(L_i² − n_i²)``), so that
``ρ̇_i = g_i·Ṗ`` and ``ρ̈_i = Ṗᵀ H_i Ṗ + g_i·P̈`` — which is ``J⁻¹p̈ + d(J⁻¹)/dt·ṗ``.
``ρ_3 = z``.

The peaks are found by dense evaluation: :data:`SAMPLES` instants per profile piece
(both ends included, each piece with its own acceleration), not certified bounds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray

if TYPE_CHECKING:
    from pkmcheck.curves import Curves
    from pkmcheck.kinematics.machine import MachineDescription
    from pkmcheck.planner.profile import Plan

__all__ = ["SAMPLES", "JointRates", "joint_rates", "second_derivatives"]

#: Instants evaluated per piece of a profile (ramp up, cruise, ramp down), ends included.
SAMPLES = 9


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


def _instants(profile: Plan) -> tuple[IntArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Motion, time, path position (mm), speed and acceleration of every evaluated
    instant: :data:`SAMPLES` per piece, pieces of zero duration still evaluated once
    at their start (a motion's start is at rest)."""
    n = profile.length.size
    u = np.linspace(0.0, 1.0, SAMPLES)
    a, v, tr, tc = profile.acceleration, profile.peak, profile.ramp, profile.cruise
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
    t = profile.start[:, None] + np.concatenate(
        [tau0, tr[:, None] + tau1, (tr + tc)[:, None] + tau2], axis=1)
    motion = np.repeat(np.arange(n), 3 * SAMPLES)
    return motion, t.ravel(), pos.ravel(), speed.ravel(), acc.ravel()


def joint_rates(profile: Plan, curves: Curves, machine: MachineDescription) -> JointRates:
    """``ρ̇`` and ``ρ̈`` at :data:`SAMPLES` instants per profile piece, and the peaks.

    Parameters
    ----------
    profile
        The motions' profiles (:func:`pkmcheck.planner.plan`).
    curves
        Their exact curves, machine mm.
    machine
        The resolved machine (table origin set).
    """
    from pkmcheck.frames import carrier_sign, machine_to_table
    from pkmcheck.kinematics.morphology import Prr2Kinematics

    motion, t, pos, speed, acc = _instants(profile)
    length = profile.length[motion]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(length > 0, np.clip(pos / length, 0.0, 1.0), 0.0)
        sd = np.where(length > 0, speed / length, 0.0)
        sdd = np.where(length > 0, acc / length, 0.0)
    d1 = curves.derivatives(motion, s)
    d2 = second_derivatives(curves, motion, s)
    pdot = d1 * sd[:, None]
    pddot = d2 * (sd * sd)[:, None] + d1 * sdd[:, None]
    sign = carrier_sign(machine)
    vel = np.empty((t.size, 3))
    accel = np.empty((t.size, 3))
    vel[:, 2], accel[:, 2] = pdot[:, 2], pddot[:, 2]
    tv, ta = sign * pdot[:, :2], sign * pddot[:, :2]  # the table point's rates
    if machine.morphology == "prr2":
        kin = Prr2Kinematics.from_machine(machine)
        p = machine_to_table(machine, curves.points(motion, s))
        for i in range(2):  # two legs: the loop is over legs, not points
            u = kin.rail_directions[i]
            perp = np.array([-u[1], u[0]])
            w = p - kin.rail_origins[i]
            n = u[0] * w[:, 1] - u[1] * w[:, 0]
            leg, mode = kin.leg_lengths[i], kin.working_modes[i]
            r = np.sqrt(np.maximum(leg * leg - n * n, 0.0))
            with np.errstate(divide="ignore", invalid="ignore"):
                q = mode * n / r
                h = mode * leg * leg / r**3
            along = tv @ u
            across = tv @ perp
            vel[:, i] = along + q * across
            accel[:, i] = h * across * across + ta @ u + q * (ta @ perp)
    else:
        vel[:, :2], accel[:, :2] = tv, ta
    n_motions = profile.length.size
    peak_v = np.abs(vel).reshape(n_motions, -1, 3).max(axis=1)
    peak_a = np.abs(accel).reshape(n_motions, -1, 3).max(axis=1)
    return JointRates(motion, t, vel, accel, peak_v, peak_a)

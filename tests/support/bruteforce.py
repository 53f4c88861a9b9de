"""Brute-force oracle for the validation tests: dense samples and bisection.

Independent of :mod:`pkmcheck.curves` and :mod:`pkmcheck.validate`: the curve is
re-derived here from the motion's fields, and every check uses
:meth:`Prr2Kinematics.postures` (the kinematics module's own closed forms).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from pkmcheck.gcode.motions import PLANE_AXES, MotionKind, Motions
from pkmcheck.kinematics import MachineDescription, kinematics_for
from pkmcheck.validate import PARALLEL_THRESHOLD, SERIAL_THRESHOLD

FloatArray = npt.NDArray[np.float64]
Predicate = Callable[[FloatArray], npt.NDArray[np.bool_]]

SAMPLES = 1_000_000

__all__ = ["SAMPLES", "curve", "make_motions", "path_length", "predicates", "stretches", "subtract"]


def make_motions(rows: Sequence[dict[str, object]]) -> Motions:
    """Motions from dicts with keys kind, start, end and optionally center, plane,
    direction, turns, feed, inverse_time, work_offset, line."""
    n = len(rows)

    def col(key: str, default: object, dtype: type) -> npt.NDArray[np.generic]:
        return np.array([r.get(key, default) for r in rows], dtype=dtype)

    return Motions(
        kind=col("kind", MotionKind.LINE, np.int8),  # type: ignore[arg-type]
        start=np.array([r["start"] for r in rows], dtype=np.float64).reshape(n, 3),
        end=np.array([r["end"] for r in rows], dtype=np.float64).reshape(n, 3),
        center=np.array([r.get("center", (math.nan,) * 3) for r in rows], dtype=np.float64).reshape(
            n, 3
        ),
        plane=col("plane", 0, np.int8),  # type: ignore[arg-type]
        direction=col("direction", 0, np.int8),  # type: ignore[arg-type]
        turns=col("turns", 0, np.int64),  # type: ignore[arg-type]
        feed=col("feed", 1000.0, np.float64),  # type: ignore[arg-type]
        inverse_time=col("inverse_time", math.nan, np.float64),  # type: ignore[arg-type]
        work_offset=np.array(
            [r.get("work_offset", (0.0, 0.0, 0.0)) for r in rows], dtype=np.float64
        ).reshape(n, 3),
        line=np.arange(1, n + 1, dtype=np.int64),
    )


def curve(motions: Motions, i: int, s: FloatArray) -> FloatArray:
    """Machine coordinates of motion ``i`` at fractions ``s`` of its path, ``(n, 3)``."""
    st, en = motions.start[i], motions.end[i]
    if motions.kind[i] != MotionKind.ARC:
        return st[None, :] + s[:, None] * (en - st)[None, :]
    a, b, nrm = PLANE_AXES[int(motions.plane[i])]
    c = motions.center[i]
    t0 = math.atan2(st[b] - c[b], st[a] - c[a])
    t1 = math.atan2(en[b] - c[b], en[a] - c[a])
    if motions.direction[i] > 0:
        sweep = (t1 - t0) % (2 * math.pi) or 2 * math.pi
    else:
        sweep = -((t0 - t1) % (2 * math.pi) or 2 * math.pi)
    sweep += math.copysign(2 * math.pi * int(motions.turns[i]), sweep)
    r0 = math.hypot(st[a] - c[a], st[b] - c[b])
    r1 = math.hypot(en[a] - c[a], en[b] - c[b])
    phi = t0 + s * sweep
    r = r0 + s * (r1 - r0)
    out = np.empty((s.size, 3))
    out[:, a] = c[a] + r * np.cos(phi)
    out[:, b] = c[b] + r * np.sin(phi)
    out[:, nrm] = st[nrm] + s * (en[nrm] - st[nrm])
    return out


def path_length(motions: Motions, i: int) -> float:
    s = np.linspace(0.0, 1.0, 200_001)
    p = curve(motions, i, s)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def predicates(
    machine: MachineDescription,
    motions: Motions,
    i: int,
    feed: float,
    ell: float | None = None,
) -> dict[str, Predicate]:
    """For each kind, a function ``s -> violated`` (vectorized) on motion ``i``.

    ``ell`` is the motion's path length (measured by :func:`path_length` if omitted; a
    caller checking many straight moves passes their exact length)."""
    kin = kinematics_for(machine)
    assert machine.table_origin is not None and machine.joint_limits is not None
    t0 = np.asarray(machine.table_origin)
    sign = -1.0 if machine.carrier == "table" else 1.0
    if ell is None:
        ell = path_length(motions, i)
    lam_min, lam_max = machine.lambda_bounds
    lim = np.asarray(machine.joint_limits)
    z_lo, z_hi = machine.z_travel
    vmax = np.asarray(machine.max_joint_speed)

    def table(s: FloatArray) -> tuple[FloatArray, FloatArray]:
        m = curve(motions, i, s)
        return t0[None, :] + sign * m[:, 0:2], m[:, 2]

    def ndist(s: FloatArray) -> FloatArray:
        p, _ = table(s)
        if kin.is_serial:
            return np.zeros((s.size, 2))
        _, n = kin.rail_coordinates(p)  # type: ignore[union-attr]
        return np.abs(n) / kin.leg_lengths[None, :]  # type: ignore[union-attr]

    def post(s: FloatArray):  # type: ignore[no-untyped-def]
        p, z = table(s)
        return kin.postures(p), z

    def unreachable(s: FloatArray) -> npt.NDArray[np.bool_]:
        return (ndist(s) > 1.0).any(axis=1)

    def serial(s: FloatArray) -> npt.NDArray[np.bool_]:
        return (ndist(s) > math.sqrt(1 - SERIAL_THRESHOLD**2)).any(axis=1)

    def joint(s: FloatArray) -> npt.NDArray[np.bool_]:
        ps, _ = post(s)
        j = ps.joints
        return ((j < lim[None, :, 0]) | (j > lim[None, :, 1])).any(axis=1)

    def lmin(s: FloatArray) -> npt.NDArray[np.bool_]:
        ps, _ = post(s)
        return ~(ps.amplification_factors[:, 0] > lam_min)

    def lmax(s: FloatArray) -> npt.NDArray[np.bool_]:
        ps, _ = post(s)
        return ~(ps.amplification_factors[:, 1] < lam_max)

    def parallel(s: FloatArray) -> npt.NDArray[np.bool_]:
        ps, _ = post(s)
        return ~(machine.assembly_mode * ps.normalized_det_a >= PARALLEL_THRESHOLD)

    def zlim(s: FloatArray) -> npt.NDArray[np.bool_]:
        _, z = table(s)
        return (z < z_lo) | (z > z_hi)

    def speed(s: FloatArray) -> npt.NDArray[np.bool_]:
        h = 1e-7
        lo, hi = np.clip(s - h, 0, 1), np.clip(s + h, 0, 1)
        dm = (curve(motions, i, hi) - curve(motions, i, lo)) / (hi - lo)[:, None]
        rate = feed / ell if ell > 0 else 0.0  # a zero-length motion has no speed
        pdot = sign * dm[:, 0:2] * rate
        ps, _ = post(s)
        rho_dot = np.einsum("nij,nj->ni", ps.inverse_jacobian, pdot)
        zdot = dm[:, 2] * rate
        return (np.abs(rho_dot) > vmax[None, :2]).any(axis=1) | (np.abs(zdot) > vmax[2])

    return {
        "unreachable": unreachable,
        "serial_singularity": serial,
        "joint_limit": joint,
        "lambda_min": lmin,
        "lambda_max": lmax,
        "parallel_singularity": parallel,
        "z_limit": zlim,
        "joint_speed": speed,
    }


def stretches(pred: Predicate, n: int = SAMPLES) -> list[tuple[float, float]]:
    """Maximal violating stretches of ``pred`` on [0, 1]: dense samples, then bisection
    of every entry and exit to 1e-13."""
    s = np.linspace(0.0, 1.0, n)
    v = pred(s)
    if not v.any():
        return []
    edges = np.flatnonzero(np.diff(v.astype(np.int8)))
    # bisection of every change between samples s[e] and s[e + 1]
    lo, hi = s[edges], s[edges + 1]
    left_v = v[edges]
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        vm = pred(mid)
        same = vm == left_v
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    cuts = 0.5 * (lo + hi)
    out: list[tuple[float, float]] = []
    start = 0.0 if v[0] else None
    for c, lv in zip(cuts.tolist(), left_v.tolist(), strict=True):
        if not lv:
            start = c
        else:
            assert start is not None
            out.append((start, c))
            start = None
    if start is not None:
        out.append((start, 1.0))
    return out


def subtract(
    spans: list[tuple[float, float]], cuts: list[tuple[float, float]]
) -> list[tuple[float, float]]:
    """``spans`` minus the union of ``cuts`` (both sorted, disjoint), slivers dropped."""
    out: list[tuple[float, float]] = []
    for a, b in spans:
        lo = a
        for u0, u1 in cuts:
            if u1 <= lo or u0 >= b:
                continue
            if u0 > lo:
                out.append((lo, u0))
            lo = max(lo, u1)
        if lo < b:
            out.append((lo, b))
    return [(a, b) for a, b in out if b - a > 1e-12]

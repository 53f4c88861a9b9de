"""Brute-force oracle for the validation tests: dense samples and bisection.

Independent of the code under test: the curve is re-derived here from the motion's fields,
and the mechanism from the machine description's numbers (rail origins and angles, leg
lengths, working and assembly modes) by this module's own arithmetic: per leg
``t = u·(P − O)``, ``n = u × (P − O)``, ``ρ = t − σ√(L² − n²)``, ``v = P − O − ρu``;
``det A = v_1 × v_2``; ``J⁻¹`` with rows ``v_iᵀ/(u_i·v_i)``; ``λ`` the reciprocals of the
singular values of ``J⁻¹`` by the polar-decomposition formula (not the closed form the
kinematics module uses). Nothing is imported from :mod:`pkmcheck.kinematics`' numeric
code, :mod:`pkmcheck.curves` or :mod:`pkmcheck.validate`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pkmcheck.gcode.motions import PLANE_AXES, MotionKind, Motions
from pkmcheck.kinematics import MachineDescription

FloatArray = npt.NDArray[np.float64]
Predicate = Callable[[FloatArray], npt.NDArray[np.bool_]]

SAMPLES = 1_000_000

#: Smallest accepted ``τ det A / (L_1 L_2)``: legs at least 0.57° from aligned (the
#: validator's documented threshold, stated here as a number).
PARALLEL_THRESHOLD = 0.01
#: Smallest accepted ``|u_i·v_i| / L_i``: each leg at least 0.57° from perpendicular to its
#: rail (as above).
SERIAL_THRESHOLD = 0.01

#: A joint speed is over its maximum when the ratio exceeds 1 by more than this: the
#: validator's decision band (a margin ``1 − |ρ̇|/ρ̇_max`` above −1e-9 is accepted), so
#: that a move at exactly the maximum (a Z rapid at a Z speed equal to the rapid rate) is
#: not decided by rounding.
SPEED_EPS = 1e-9

__all__ = [
    "EDGE_TOL_MM", "PARALLEL_THRESHOLD", "SAMPLES", "SERIAL_THRESHOLD", "SPEED_EPS",
    "Mechanism", "curve", "curve_derivative",
    "joint_speeds", "make_motions", "mechanism", "path_length", "predicates", "reach_limit",
    "singular_values",
    "stretches", "subtract", "table_points",
]


def singular_values(m: FloatArray) -> FloatArray:
    """``[σ_min, σ_max]`` of a stack of 2×2 matrices ``(..., 2, 2)``.

    With ``M = [[a, b], [c, d]]``, ``p = ½√((a+d)² + (c−b)²)`` and
    ``q = ½√((a−d)² + (b+c)²)`` (the rotation and reflection parts of ``M``),
    ``σ_max = p + q`` and ``σ_min = |p − q|``."""
    a, b, c, d = m[..., 0, 0], m[..., 0, 1], m[..., 1, 0], m[..., 1, 1]
    with np.errstate(invalid="ignore", over="ignore"):
        p = 0.5 * np.hypot(a + d, c - b)
        q = 0.5 * np.hypot(a - d, b + c)
        return np.stack([np.abs(p - q), p + q], axis=-1)


@dataclass(frozen=True, eq=False)
class Mechanism:
    """The oracle's view of the mechanism at ``N`` table points (base frame, mm).

    Attributes
    ----------
    joints : (N, 2)
        ``ρ_i = t_i − σ_i √(L_i² − n_i²)``, mm; NaN where leg ``i`` cannot reach.
    reach : (N, 2)
        ``|n_i| / L_i``: > 1 where leg ``i`` cannot reach.
    cosines : (N, 2)
        ``u_i·v_i / L_i = σ_i √(1 − (n_i/L_i)²)``.
    det : (N,)
        ``det A / (L_1 L_2) = (v_1 × v_2) / (L_1 L_2)``.
    inverse_jacobian : (N, 2, 2)
        ``J⁻¹``, rows ``v_iᵀ / (u_i·v_i)``.
    lam : (N, 2)
        ``[λ_1, λ_2]`` ascending, the singular values of ``J``.
    """

    joints: FloatArray
    reach: FloatArray
    cosines: FloatArray
    det: FloatArray
    inverse_jacobian: FloatArray
    lam: FloatArray


def mechanism(machine: MachineDescription, points: npt.ArrayLike, *,
              closure: bool | Sequence[bool] = False) -> Mechanism:
    """The mechanism at table points ``(N, 2)`` (base frame, mm), from the description.

    ``closure``: legs in ``at_limit`` (a boolean per leg, or all legs if ``True``) are
    taken exactly at their reach limit (``√(L² − n²) = 0``): the values on the closure of
    the reachable set at a point bisected onto the limit (see :func:`reach_limit`)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n_pts = p.shape[0]
    if machine.morphology == "ppp":
        ones = np.ones((n_pts, 2))
        eye = np.broadcast_to(np.eye(2), (n_pts, 2, 2)).copy()
        return Mechanism(p.copy(), np.zeros((n_pts, 2)), ones, np.ones(n_pts), eye, ones)
    joints = np.empty((n_pts, 2))
    reach = np.empty((n_pts, 2))
    cosines = np.empty((n_pts, 2))
    legs = np.empty((n_pts, 2, 2))  # v_i
    inv_jac = np.empty((n_pts, 2, 2))
    for k, leg in enumerate(machine.legs):
        ang = math.radians(leg.rail_angle_deg)
        ux, uy = math.cos(ang), math.sin(ang)
        dx = p[:, 0] - leg.rail_origin[0]
        dy = p[:, 1] - leg.rail_origin[1]
        t = ux * dx + uy * dy
        n = ux * dy - uy * dx
        length = float(leg.length)
        radicand = length * length - n * n
        if closure is True or (not isinstance(closure, bool) and closure[k]):
            radicand = np.zeros_like(radicand)
        with np.errstate(invalid="ignore"):
            w = leg.working_mode * np.sqrt(radicand)  # u·v
        rho = t - w
        vx, vy = dx - rho * ux, dy - rho * uy
        joints[:, k] = rho
        reach[:, k] = np.abs(n) / length
        cosines[:, k] = w / length
        legs[:, k, 0], legs[:, k, 1] = vx, vy
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_jac[:, k, 0], inv_jac[:, k, 1] = vx / w, vy / w
    det = legs[:, 0, 0] * legs[:, 1, 1] - legs[:, 0, 1] * legs[:, 1, 0]
    det = det / (float(machine.legs[0].length) * float(machine.legs[1].length))
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = 1.0 / singular_values(inv_jac)[:, ::-1]
    return Mechanism(joints, reach, cosines, det, inv_jac, lam)


#: ρ at a reach limit is ill-conditioned: an error δn in ``n`` moves ``√(L² − n²)`` by
#: ``√(2 L δn)``; with ``n`` known to a few ulps (4 · 2⁻⁵² L) that is 1.3e-5 mm for L = 400
#: mm, for the oracle and for the code under test alike. Values there agree to this, mm.
EDGE_TOL_MM = math.sqrt(2 * 400.0 * 4 * 2.0**-52 * 400.0)


def reach_limit(machine: MachineDescription, motions: Motions, i: int,
                s_near: float) -> tuple[float, Mechanism]:
    """Where motion ``i`` meets a leg's reach limit near ``s_near`` (an edge found by
    :func:`stretches`): ``s`` refined by bisection of ``|n(s)| − L`` (a continuous
    function, to the last bit), and the mechanism there with that leg exactly at its limit
    (``ρ = t``)."""
    s0 = np.array([s_near])
    reach = mechanism(machine, table_points(machine, curve(motions, i, s0)[:, 0:2])).reach[0]
    leg = int(np.argmin(np.abs(reach - 1.0)))

    def excess(s: float) -> float:
        pt = table_points(machine, curve(motions, i, np.array([s]))[:, 0:2])
        return float(mechanism(machine, pt).reach[0, leg]) - 1.0

    lo, hi = max(0.0, s_near - 1e-9), min(1.0, s_near + 1e-9)
    f_lo = excess(lo)
    assert f_lo * excess(hi) < 0, "no reach limit of one leg near s_near"
    while True:
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if (excess(mid) < 0) == (f_lo < 0):
            lo = mid
        else:
            hi = mid
    s = lo if f_lo < 0 else hi  # the reachable side
    pt = table_points(machine, curve(motions, i, np.array([s]))[:, 0:2])
    return s, mechanism(machine, pt, closure=[k == leg for k in range(2)])


def table_points(machine: MachineDescription, machine_xy: FloatArray) -> FloatArray:
    """Table points (base frame) of machine XY coordinates ``(N, 2)``: the table origin
    plus the motion, or minus it when the table carries the work."""
    assert machine.table_origin is not None
    sign = -1.0 if machine.carrier == "table" else 1.0
    return np.asarray(machine.table_origin)[None, :] + sign * machine_xy


def make_motions(rows: Sequence[dict[str, object]]) -> Motions:
    """Motions from dicts with keys kind, start, end and optionally center, plane,
    direction, turns, feed, inverse_time, work_offset, line, control and weights (a
    rational spline's four)."""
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
        control=None if not any("control" in r for r in rows) else np.array(
            [r.get("control", (math.nan,) * 3) for r in rows], dtype=np.float64).reshape(n, 3),
        weights=None if not any("weights" in r for r in rows) else np.array(
            [r.get("weights", (math.nan,) * 4) for r in rows], dtype=np.float64).reshape(n, 4),
    )


def _arc(motions: Motions, i: int) -> tuple[tuple[int, int, int], FloatArray, float, float,
                                            float, float]:
    """(plane axes, centre, start angle, signed sweep, start and end radius) of arc ``i``."""
    st, en = motions.start[i], motions.end[i]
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
    return (a, b, nrm), c, t0, sweep, r0, r1


def _casteljau(points: Sequence[FloatArray], s: FloatArray) -> FloatArray:
    """A Bézier curve with control points ``points`` at parameters ``s``, ``(n, 3)``, by de
    Casteljau's repeated interpolation (not the Bernstein sums the validator uses)."""
    level = [np.broadcast_to(p[None, :], (s.size, 3)) for p in points]
    u = s[:, None]
    while len(level) > 1:
        level = [(1.0 - u) * a + u * b for a, b in itertools.pairwise(level)]
    return np.array(level[0])


def _spline_points(motions: Motions, i: int) -> list[FloatArray]:
    """The four control points of spline ``i``: start, centre, control, end."""
    assert motions.control is not None
    return [motions.start[i], motions.center[i], motions.control[i], motions.end[i]]


def _weights(motions: Motions, i: int) -> FloatArray | None:
    """The weights of spline ``i`` if it is rational."""
    if motions.weights is None or not np.isfinite(motions.weights[i, 0]):
        return None
    return motions.weights[i]


def _homogeneous(motions: Motions, i: int) -> list[FloatArray]:
    """The homogeneous control points ``(w P, w)`` of rational spline ``i``, each ``(4,)``."""
    w = _weights(motions, i)
    assert w is not None
    return [np.append(p * wk, wk) for p, wk in zip(_spline_points(motions, i), w, strict=True)]


def _casteljau4(points: Sequence[FloatArray], s: FloatArray) -> FloatArray:
    """De Casteljau's construction on 4-vectors (homogeneous points), ``(n, 4)``."""
    level = [np.broadcast_to(p[None, :], (s.size, 4)) for p in points]
    u = s[:, None]
    while len(level) > 1:
        level = [(1.0 - u) * a + u * b for a, b in itertools.pairwise(level)]
    return np.array(level[0])


def curve(motions: Motions, i: int, s: FloatArray) -> FloatArray:
    """Machine coordinates of motion ``i`` at fractions ``s`` of its path, ``(n, 3)``.

    An arc turns by its sweep at a constant rate in ``s``, its radius and its normal
    coordinate changing linearly from start to end; a spline is its cubic Bézier curve at
    Bézier parameter ``s``."""
    st, en = motions.start[i], motions.end[i]
    if motions.kind[i] == MotionKind.SPLINE:
        if _weights(motions, i) is not None:  # the projection of the homogeneous curve
            h = _casteljau4(_homogeneous(motions, i), s)
            return h[:, :3] / h[:, 3:]
        return _casteljau(_spline_points(motions, i), s)
    if motions.kind[i] != MotionKind.ARC:
        return st[None, :] + s[:, None] * (en - st)[None, :]
    (a, b, nrm), c, t0, sweep, r0, r1 = _arc(motions, i)
    phi = t0 + s * sweep
    r = r0 + s * (r1 - r0)
    out = np.empty((s.size, 3))
    out[:, a] = c[a] + r * np.cos(phi)
    out[:, b] = c[b] + r * np.sin(phi)
    out[:, nrm] = st[nrm] + s * (en[nrm] - st[nrm])
    return out


def curve_derivative(motions: Motions, i: int, s: FloatArray) -> FloatArray:
    """``d curve / ds`` of motion ``i`` at fractions ``s``, mm, ``(n, 3)`` (closed form)."""
    st, en = motions.start[i], motions.end[i]
    if motions.kind[i] == MotionKind.SPLINE and _weights(motions, i) is not None:
        # (h_xyz / h_w)' = (h_xyz' − M h_w') / h_w, h' 3 × the homogeneous hodograph
        q = _homogeneous(motions, i)
        h = _casteljau4(q, s)
        dh = 3.0 * _casteljau4([q[1] - q[0], q[2] - q[1], q[3] - q[2]], s)
        point = h[:, :3] / h[:, 3:]
        out: FloatArray = (dh[:, :3] - point * dh[:, 3:]) / h[:, 3:]
        return out
    if motions.kind[i] == MotionKind.SPLINE:  # 3 × the hodograph, a quadratic Bézier
        p = _spline_points(motions, i)
        return 3.0 * _casteljau([p[1] - p[0], p[2] - p[1], p[3] - p[2]], s)
    if motions.kind[i] != MotionKind.ARC:
        return np.broadcast_to((en - st)[None, :], (s.size, 3)).copy()
    (a, b, nrm), _, t0, sweep, r0, r1 = _arc(motions, i)
    phi = t0 + s * sweep
    r = r0 + s * (r1 - r0)
    out = np.empty((s.size, 3))
    out[:, a] = (r1 - r0) * np.cos(phi) - r * sweep * np.sin(phi)
    out[:, b] = (r1 - r0) * np.sin(phi) + r * sweep * np.cos(phi)
    out[:, nrm] = en[nrm] - st[nrm]
    return out


def path_length(motions: Motions, i: int) -> float:
    """Length of motion ``i``, mm: exact for straight motions, Gauss–Legendre (64 points
    on each of 256 pieces) of ``|curve'|`` for arcs and splines."""
    if motions.kind[i] not in (MotionKind.ARC, MotionKind.SPLINE):
        return math.dist(motions.start[i].tolist(), motions.end[i].tolist())
    x, w = np.polynomial.legendre.leggauss(64)
    edges = np.linspace(0.0, 1.0, 257)
    half = 0.5 * np.diff(edges)
    s = (edges[:-1, None] + half[:, None] * (x[None, :] + 1.0)).ravel()
    speed = np.linalg.norm(curve_derivative(motions, i, s), axis=1).reshape(256, 64)
    return float((speed * w[None, :]).sum(axis=1) @ half)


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
    assert machine.table_origin is not None and machine.joint_limits is not None
    if ell is None:
        ell = path_length(motions, i)
    lam_min, lam_max = machine.lambda_bounds
    lim = np.asarray(machine.joint_limits)
    z_lo, z_hi = machine.z_travel
    vmax = np.asarray(machine.max_joint_speed)

    def table(s: FloatArray) -> tuple[FloatArray, FloatArray]:
        m = curve(motions, i, s)
        return table_points(machine, m[:, 0:2]), m[:, 2]

    def ndist(s: FloatArray) -> FloatArray:
        return mechanism(machine, table(s)[0]).reach

    def post(s: FloatArray) -> tuple[Mechanism, FloatArray]:
        p, z = table(s)
        return mechanism(machine, p), z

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
        return ~(ps.lam[:, 0] > lam_min)

    def lmax(s: FloatArray) -> npt.NDArray[np.bool_]:
        ps, _ = post(s)
        return ~(ps.lam[:, 1] < lam_max)

    def parallel(s: FloatArray) -> npt.NDArray[np.bool_]:
        ps, _ = post(s)
        return ~(machine.assembly_mode * ps.det >= PARALLEL_THRESHOLD)

    def zlim(s: FloatArray) -> npt.NDArray[np.bool_]:
        _, z = table(s)
        return (z < z_lo) | (z > z_hi)

    def speed(s: FloatArray) -> npt.NDArray[np.bool_]:
        ratio = joint_speeds(machine, motions, i, feed, s, ell) / vmax[None, :]
        return (ratio > 1.0 + SPEED_EPS).any(axis=1)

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


def joint_speeds(machine: MachineDescription, motions: Motions, i: int, feed: float,
                 s: FloatArray, ell: float | None = None) -> FloatArray:
    """``|ρ̇_1|, |ρ̇_2|, |ż|`` (mm/min) at fractions ``s`` of motion ``i`` run at ``feed``
    mm/min along the path: ``J⁻¹ ṗ`` with ``ṗ = dM/ds · ds/dt`` from
    :func:`curve_derivative`, ``(n, 3)``. The tool runs at the feed along the path itself,
    so ``ds/dt = F / |dM/ds|``; on a spiral arc ``|dM/ds|`` changes with the radius
    (LinuxCNC's planner advances by arc length and turns it into an angle,
    ``pmCircleAngleFromProgress``). ``ell`` is the path length, for a zero-length motion's
    test (no speed); measured if omitted."""
    if ell is None:
        ell = path_length(motions, i)
    sign = -1.0 if machine.carrier == "table" else 1.0
    dm = curve_derivative(motions, i, s)
    norm = np.linalg.norm(dm, axis=1, keepdims=True)
    # a zero-length motion has no speed
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.where((norm > 0) & (ell > 0), feed / norm, 0.0)
    pdot = sign * dm[:, 0:2] * rate
    ps = mechanism(machine, table_points(machine, curve(motions, i, s)[:, 0:2]))
    rho_dot = np.einsum("nij,nj->ni", ps.inverse_jacobian, pdot)
    return np.column_stack([np.abs(rho_dot), np.abs(dm[:, 2] * rate[:, 0])])


def stretches(pred: Predicate, n: int = SAMPLES,
              extra: Sequence[float] = ()) -> list[tuple[float, float]]:
    """Maximal violating stretches of ``pred`` on [0, 1]: dense samples (``n`` evenly
    spaced, plus the points ``extra`` in [0, 1]), then bisection of every entry and exit
    to 1e-13."""
    s = np.linspace(0.0, 1.0, n)
    if len(extra):
        s = np.union1d(s, np.clip(np.asarray(extra, dtype=np.float64), 0.0, 1.0))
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

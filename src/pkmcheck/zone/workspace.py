"""Feasibility margins, the zone of each morphology, and what is derived from it: the
useful workspace's boundary and area, the inscribed square, the λ ranges and the
isotropic posture (paper §2.4-2.5)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import FloatArray
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.mechanisms.base import Mechanism
from pkmcheck.mechanisms.parsed import mechanism_for
from pkmcheck.zone.model import IsotropicPosture, Square, UsefulZone
from pkmcheck.zone.square import (
    _FINE_FRACTION,
    MarginFunction,
    _grid,
    _largest_square,
    _verify_box,
)

__all__ = ["feasibility_margin", "isotropic_least_squares"]

#: Samples per side of the useful workspace's boundary polyline (kept in results).
_BOUNDARY_PER_SIDE = 256


def feasibility_margin(machine: MachineDescription, joints: npt.ArrayLike) -> FloatArray:
    """A margin that is positive exactly on the feasible joint set.

    The mechanism's own (:meth:`pkmcheck.mechanisms.base.Mechanism.feasibility_margin`):
    for the 2-PRR ``min(σ_1 cos(θ_1 − α_1), σ_2 cos(θ_2 − α_2), λ_1/λ_min − 1,
    1 − λ_2/λ_max)`` on the posture assembled in mode τ; −1 where the mechanism does not
    assemble; 1 everywhere for a serial machine.

    Parameters
    ----------
    machine
        The machine.
    joints : (N, 2) array_like
        ``[ρ_1, ρ_2]``, mm.

    Returns
    -------
    (N,) ndarray, dimensionless
    """
    rho = np.asarray(joints, dtype=np.float64).reshape(-1, 2)
    lam = (float(machine.lambda_bounds[0]), float(machine.lambda_bounds[1]))
    return mechanism_for(machine).feasibility_margin(rho, lam)


def _limits_margin(
    kin: Mechanism, limits: tuple[tuple[float, float], tuple[float, float]]
) -> MarginFunction:
    """Cartesian margin: the joints' distance inside ``limits`` (mm), −1 if unreachable."""
    lo = np.array([limits[0][0], limits[1][0]])
    hi = np.array([limits[0][1], limits[1][1]])

    def margin(points: FloatArray) -> FloatArray:
        joints, reachable = kin.inverse_kinematics(points)
        m = np.min(np.concatenate([joints - lo, hi - joints], axis=1), axis=1)
        return np.where(reachable & np.isfinite(m), m, -1.0)

    return margin


def _ppp_zone(machine: MachineDescription) -> UsefulZone:
    assert machine.joint_limits is not None  # the model requires it for ppp
    (lo1, hi1), (lo2, hi2) = machine.joint_limits
    zone = Square(((lo1 + hi1) / 2, (lo2 + hi2) / 2), min(hi1 - lo1, hi2 - lo2))
    corners = np.array([[lo1, lo2], [hi1, lo2], [hi1, hi2], [lo1, hi2], [lo1, lo2]])
    inscribed = zone
    return UsefulZone(
        machine_name=machine.name,
        joint_limits=((lo1, hi1), (lo2, hi2)),
        z_travel=machine.z_travel,
        zone=zone,
        verified=True,
        explicit_limits=True,
        infeasible_joints=np.zeros((0, 2)),
        boundary=corners,
        workspace_area=(hi1 - lo1) * (hi2 - lo2),
        inscribed_square=inscribed,
        lambda_inscribed=(1.0, 1.0),
        lambda_workspace=(1.0, 1.0),
        isotropic_posture=IsotropicPosture(zone.center, zone.center, 1.0),
        tolerance=0.0,
    )


def _search_box(
    machine: MachineDescription, kin: Mechanism
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A joint-space box holding the feasible set (clipped for unbounded sets) and a
    reference point inside it (the best-conditioned sampled posture)."""
    reach = 2.0 * kin.length_scale
    lo_xy, hi_xy = kin.search_box()
    xs, ys, _ = _grid(lo_xy, hi_xy, 400)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    points = np.stack([gx.ravel(), gy.ravel()], axis=1)
    joints, reachable = kin.inverse_kinematics(points)
    margin = np.where(reachable, feasibility_margin(machine, np.nan_to_num(joints)), -1.0)
    ok = margin > 0
    if not ok.any():
        centre = np.nanmean(joints[reachable], axis=0) if reachable.any() else np.zeros(2)
        return centre - reach, centre + reach, centre
    feasible = joints[ok]
    lam = kin.postures(points[ok]).amplification_factors
    # Same preference as _isotropic_posture: best conditioned, λ near 1, joints near 0.
    score = (
        lam[:, 1] / lam[:, 0]
        + 1e-3 * np.log(lam[:, 0]) ** 2
        + 1e-6 * np.sum((feasible / reach) ** 2, axis=1)
    )
    reference = feasible[int(np.argmin(score))]
    lo = np.maximum(feasible.min(axis=0), reference - 2 * reach)
    hi = np.minimum(feasible.max(axis=0), reference + 2 * reach)
    pad = 0.02 * float(np.max(hi - lo))
    return lo - pad, hi + pad, reference


def _polygon_area(poly: FloatArray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return float(0.5 * abs(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1])))


def _lambda_range(kin: Mechanism, points: FloatArray) -> tuple[float, float]:
    lam = kin.postures(points).amplification_factors
    return float(np.nanmin(lam[:, 0])), float(np.nanmax(lam[:, 1]))


def _isotropic_posture(
    kin: Mechanism, limits: tuple[tuple[float, float], tuple[float, float]]
) -> IsotropicPosture | None:
    """A posture with ``κ(J) = 1`` inside the joint limits, if there is one.

    Isotropic postures are often a whole curve (the isotropic design: any posture with
    perpendicular legs; the biglide: any translation of the 45°/135° posture). The one
    reported is the most natural: ``J⁻¹`` isotropic, then ``λ`` closest to 1, then joints
    closest to zero (sliders at the rail origins): ``P* = (M, 0)``, ``ρ = (M − L, M − L)``
    for ``isotropic`` (paper §2.4). It is found by least squares on smooth residuals:
    with ``m_1, m_2`` the rows of ``J⁻¹`` and ``S = ‖J⁻¹‖_F²``, isotropy is
    ``|m_1|² = |m_2|²`` and ``m_1·m_2 = 0``, and ``S / 2 = 1/λ²`` there.
    """
    (lo1, hi1), (lo2, hi2) = limits
    scale = kin.length_scale

    def residuals(joints: FloatArray) -> FloatArray:
        rho = joints.reshape(-1, 2)
        points, assembled = kin.forward_kinematics(rho)
        m = kin.postures(np.nan_to_num(points)).inverse_jacobian
        m1, m2 = m[:, 0, :], m[:, 1, :]
        frob = np.sum(m1 * m1 + m2 * m2, axis=1)
        res = np.stack(
            [
                (np.sum(m1 * m1, axis=1) - np.sum(m2 * m2, axis=1)) / frob,
                2.0 * np.sum(m1 * m2, axis=1) / frob,
                0.03 * np.log(frob / 2.0),
                1e-3 * rho[:, 0] / scale,
                1e-3 * rho[:, 1] / scale,
            ],
            axis=1,
        )
        return np.where(assembled[:, None] & np.isfinite(res), res, 1e6)

    g1, g2 = np.meshgrid(np.linspace(lo1, hi1, 81), np.linspace(lo2, hi2, 81), indexing="ij")
    starts = np.stack([g1.ravel(), g2.ravel()], axis=1)
    costs = np.sum(residuals(starts) ** 2, axis=1)
    if costs.min() >= 1e12:
        return None

    def all_residuals(rho: FloatArray) -> FloatArray:
        return np.asarray(residuals(np.asarray(rho))[0], dtype=np.float64)

    def isotropy_residuals(rho: FloatArray) -> FloatArray:
        return np.asarray(residuals(np.asarray(rho))[0, :2], dtype=np.float64)

    result = isotropic_least_squares(
        all_residuals, isotropy_residuals, starts[int(np.argmin(costs))]
    )
    rho = result.reshape(1, 2)
    if not (lo1 <= rho[0, 0] <= hi1 and lo2 <= rho[0, 1] <= hi2):
        return None
    point, assembled = kin.forward_kinematics(rho)
    if not assembled[0]:
        return None
    lam = kin.postures(point).amplification_factors[0]
    if lam[1] / lam[0] > 1.0 + 1e-6:
        return None
    # Snap round-off (|x| < 1 nm) so that exact postures print as such.
    p = np.where(np.abs(point[0]) < 1e-6, 0.0, point[0])
    r = np.where(np.abs(rho[0]) < 1e-6, 0.0, rho[0])
    return IsotropicPosture((float(p[0]), float(p[1])), (float(r[0]), float(r[1])), float(lam[0]))


def isotropic_least_squares(
    with_ties: Callable[[FloatArray], FloatArray],
    isotropy: Callable[[FloatArray], FloatArray],
    start: FloatArray,
) -> FloatArray:
    """The joints of an isotropic posture from ``start``: Levenberg–Marquardt on the
    residuals ``with_ties`` (isotropy and the tie-breakers), then on ``isotropy`` alone
    from there (the tie-breakers may have traded a little isotropy for λ near 1 or small
    joints: the biglide's λ cannot reach 1)."""
    from scipy import optimize  # lazy: only zone computations need it

    x = np.asarray(start, dtype=np.float64)
    for residuals in (with_ties, isotropy):
        x = np.asarray(
            optimize.least_squares(
                residuals, x, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15
            ).x,
            dtype=np.float64,
        )
    return x


def _mechanism_zone(machine: MachineDescription, kin: Mechanism) -> UsefulZone:
    """The zone of a mechanism with singularities: searched (or the explicit limits
    checked) on the feasibility margin, the workspace its forward image."""
    def joint_margin(joints: FloatArray) -> FloatArray:
        return feasibility_margin(machine, joints)

    infeasible = np.zeros((0, 2))
    if machine.joint_limits is None:
        lo, hi, reference = _search_box(machine, kin)
        found = _largest_square(joint_margin, lo, hi, reference)
        zone, verified, tolerance = found.square, found.verified, found.tolerance
        limits = (
            (zone.lower[0], zone.upper[0]),
            (zone.lower[1], zone.upper[1]),
        )
        explicit = False
    else:
        (lo1, hi1), (lo2, hi2) = machine.joint_limits
        limits = ((lo1, hi1), (lo2, hi2))
        zone = Square(((lo1 + hi1) / 2, (lo2 + hi2) / 2), min(hi1 - lo1, hi2 - lo2))
        g1, g2 = np.meshgrid(np.linspace(lo1, hi1, 401), np.linspace(lo2, hi2, 401), indexing="ij")
        samples = np.stack([g1.ravel(), g2.ravel()], axis=1)
        values = joint_margin(samples)
        infeasible = samples[values <= 0]
        verified = infeasible.shape[0] == 0 and _verify_box(
            joint_margin,
            np.array([lo1, lo2]),
            np.array([hi1, hi2]),
            min(hi1 - lo1, hi2 - lo2) * _FINE_FRACTION * 2.0,
        )
        tolerance = 0.0
        explicit = True

    (lo1, hi1), (lo2, hi2) = limits
    ring = np.array([[lo1, lo2], [hi1, lo2], [hi1, hi2], [lo1, hi2]])
    t = np.linspace(0.0, 1.0, _BOUNDARY_PER_SIDE, endpoint=False)[:, None]
    joint_ring = np.concatenate([ring[k] + t * (ring[(k + 1) % 4] - ring[k]) for k in range(4)])
    boundary, assembled = kin.forward_kinematics(np.vstack([joint_ring, joint_ring[:1]]))
    boundary = boundary[assembled]
    area = _polygon_area(boundary) if boundary.shape[0] > 3 else 0.0

    # Inscribed square: Cartesian margin = distance of the joints inside the limits.
    cart_margin = _limits_margin(kin, limits)
    if boundary.shape[0] > 3:
        b_lo, b_hi = boundary.min(axis=0), boundary.max(axis=0)
        pad = 0.02 * float(np.max(b_hi - b_lo))
        centroid = boundary[:-1].mean(axis=0)
        inscribed = _largest_square(cart_margin, b_lo - pad, b_hi + pad, centroid).square
    else:
        inscribed = Square((0.0, 0.0), 0.0)

    h = inscribed.side / 2
    s = np.linspace(-h, h, 101)
    sx, sy = np.meshgrid(inscribed.center[0] + s, inscribed.center[1] + s, indexing="ij")
    lambda_inscribed = _lambda_range(kin, np.stack([sx.ravel(), sy.ravel()], axis=1))
    g1, g2 = np.meshgrid(np.linspace(lo1, hi1, 201), np.linspace(lo2, hi2, 201), indexing="ij")
    ws_points, ok = kin.forward_kinematics(np.stack([g1.ravel(), g2.ravel()], axis=1))
    lambda_workspace = _lambda_range(kin, ws_points[ok]) if ok.any() else (math.nan, math.nan)

    return UsefulZone(
        machine_name=machine.name,
        joint_limits=limits,
        z_travel=machine.z_travel,
        zone=zone,
        verified=verified,
        explicit_limits=explicit,
        infeasible_joints=infeasible,
        boundary=boundary,
        workspace_area=area,
        inscribed_square=inscribed,
        lambda_inscribed=lambda_inscribed,
        lambda_workspace=lambda_workspace,
        isotropic_posture=_isotropic_posture(kin, limits),
        tolerance=tolerance,
    )

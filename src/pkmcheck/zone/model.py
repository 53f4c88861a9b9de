"""The useful zone's result types and their exact JSON records (the shipped preset zones).

:class:`UsefulZone` is what :func:`pkmcheck.zone.useful_zone` returns; :func:`zone_to_record`
and :func:`zone_from_record` round-trip every field exactly (``kinematics/presets/NAME.zone.json``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pkmcheck.arrays import FloatArray

__all__ = ["IsotropicPosture", "Square", "UsefulZone", "zone_from_record", "zone_to_record"]


@dataclass(frozen=True)
class Square:
    """An axis-aligned square: ``center`` (2,) and ``side``, mm."""

    center: tuple[float, float]
    side: float

    @property
    def lower(self) -> tuple[float, float]:
        """Lower-left corner."""
        h = self.side / 2
        return (self.center[0] - h, self.center[1] - h)

    @property
    def upper(self) -> tuple[float, float]:
        """Upper-right corner."""
        h = self.side / 2
        return (self.center[0] + h, self.center[1] + h)

    @property
    def area(self) -> float:
        """Area, mm²."""
        return self.side * self.side


@dataclass(frozen=True)
class IsotropicPosture:
    """A posture where ``κ(J) = 1`` (``λ_1 = λ_2``): table point and joints, mm."""

    point: tuple[float, float]
    joints: tuple[float, float]
    amplification: float


@dataclass(frozen=True, eq=False)
class UsefulZone:
    """The useful zone and everything derived from it, in the mechanism's base frame (mm).

    Attributes
    ----------
    machine_name
        Name of the machine description.
    joint_limits : ((lo1, hi1), (lo2, hi2))
        The joint limits in force: the useful zone, or the machine's explicit limits.
    z_travel : (lo, hi)
        Z travel (ρ_3 limits).
    zone
        The joint-space square (for explicit rectangular limits: centre of the rectangle
        and its smaller width).
    verified
        The limits were checked to lie inside the feasible set, boundary included.
    explicit_limits
        The machine gave its own joint limits (then ``zone`` is not computed).
    infeasible_joints : (K, 2)
        Sampled joint values of the limits that violate a bound (empty when verified).
    boundary : (M, 2)
        Closed polyline (first point repeated last) of the useful workspace's boundary.
    workspace_area
        Area enclosed by ``boundary``, mm².
    inscribed_square
        Largest axis-aligned square inside the useful workspace.
    lambda_inscribed, lambda_workspace : (min λ_1, max λ_2)
        Amplification range over the inscribed square and over the useful workspace.
    isotropic_posture
        A posture with ``κ(J) = 1`` inside the useful zone, if one exists.
    tolerance
        Absolute tolerance on the zone's side, mm.
    """

    machine_name: str
    joint_limits: tuple[tuple[float, float], tuple[float, float]]
    z_travel: tuple[float, float]
    zone: Square
    verified: bool
    explicit_limits: bool
    infeasible_joints: FloatArray
    boundary: FloatArray
    workspace_area: float
    inscribed_square: Square
    lambda_inscribed: tuple[float, float]
    lambda_workspace: tuple[float, float]
    isotropic_posture: IsotropicPosture | None
    tolerance: float

    def to_json_dict(self) -> dict[str, object]:
        """The JSON object of ``pkmcheck zone --format json``, mm."""
        (lo1, hi1), (lo2, hi2) = self.joint_limits
        iso = self.isotropic_posture
        return {
            "machine": self.machine_name,
            "joint_limits": {
                "rho1": [lo1, hi1],
                "rho2": [lo2, hi2],
                "rho3": [self.z_travel[0], self.z_travel[1]],
            },
            "useful_zone": {
                "center": list(self.zone.center),
                "side": self.zone.side,
                "verified": self.verified,
            },
            "useful_workspace": {
                "boundary": self.boundary.tolist(),
                "area": self.workspace_area,
            },
            "inscribed_square": {
                "center": list(self.inscribed_square.center),
                "side": self.inscribed_square.side,
            },
            "lambda_range": {
                "inscribed_square": list(self.lambda_inscribed),
                "useful_workspace": list(self.lambda_workspace),
            },
            "isotropic_posture": None
            if iso is None
            else {"point": list(iso.point), "joints": list(iso.joints)},
        }


def zone_to_record(zone: UsefulZone) -> dict[str, object]:
    """Every field of ``zone`` as JSON values (floats kept exact: JSON numbers written by
    :func:`json.dumps` read back to the same double)."""
    iso = zone.isotropic_posture
    return {
        "machine_name": zone.machine_name,
        "joint_limits": [list(zone.joint_limits[0]), list(zone.joint_limits[1])],
        "z_travel": list(zone.z_travel),
        "zone": [list(zone.zone.center), zone.zone.side],
        "verified": zone.verified,
        "explicit_limits": zone.explicit_limits,
        "infeasible_joints": zone.infeasible_joints.tolist(),
        "boundary": zone.boundary.tolist(),
        "workspace_area": zone.workspace_area,
        "inscribed_square": [list(zone.inscribed_square.center), zone.inscribed_square.side],
        "lambda_inscribed": list(zone.lambda_inscribed),
        "lambda_workspace": list(zone.lambda_workspace),
        "isotropic_posture": None
        if iso is None
        else [list(iso.point), list(iso.joints), iso.amplification],
        "tolerance": zone.tolerance,
    }


def _pair(v: Any) -> tuple[float, float]:
    return (float(v[0]), float(v[1]))


def _square(v: Any) -> Square:
    return Square(_pair(v[0]), float(v[1]))


def zone_from_record(rec: dict[str, Any]) -> UsefulZone:
    """The inverse of :func:`zone_to_record`."""
    iso = rec["isotropic_posture"]
    return UsefulZone(
        machine_name=str(rec["machine_name"]),
        joint_limits=(_pair(rec["joint_limits"][0]), _pair(rec["joint_limits"][1])),
        z_travel=_pair(rec["z_travel"]),
        zone=_square(rec["zone"]),
        verified=bool(rec["verified"]),
        explicit_limits=bool(rec["explicit_limits"]),
        infeasible_joints=np.asarray(rec["infeasible_joints"], dtype=np.float64).reshape(-1, 2),
        boundary=np.asarray(rec["boundary"], dtype=np.float64).reshape(-1, 2),
        workspace_area=float(rec["workspace_area"]),
        inscribed_square=_square(rec["inscribed_square"]),
        lambda_inscribed=_pair(rec["lambda_inscribed"]),
        lambda_workspace=_pair(rec["lambda_workspace"]),
        isotropic_posture=None
        if iso is None
        else IsotropicPosture(_pair(iso[0]), _pair(iso[1]), float(iso[2])),
        tolerance=float(rec["tolerance"]),
    )

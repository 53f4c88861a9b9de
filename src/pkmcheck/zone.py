"""The useful zone and the useful workspace of a machine (paper §2.5; docs/design.md, Useful zone).

Definitions
-----------
- **Feasible joint set**: joint values ``rho = (ρ_1, ρ_2)`` where the mechanism
  assembles in its mode ``τ``, each leg is in its working mode ``σ_i`` and the velocity
  amplification factors satisfy ``λ_min < λ_1 ≤ λ_2 < λ_max`` (paper eq. 5).
- **Useful zone**: the largest axis-aligned square of joint space inside the feasible set.
  It becomes the machine's joint limits unless the machine gives explicit ones.
- **Useful workspace**: the image of the useful zone by forward kinematics. Inside the
  zone there is no singularity, so forward kinematics is a diffeomorphism there and the
  image of the square's boundary bounds it; a table point belongs to it exactly when its
  inverse kinematics (in the working modes) falls in the zone.
- **Inscribed square**: the largest axis-aligned square of the useful workspace, the
  "table" a machinist can count on.

Method
------
Both squares are found by the same routine, :func:`_largest_square`, applied to a
*margin* function that is positive exactly on the set (joint space: the smallest of the
leg/rail cosines in their working modes and the relative λ margins; Cartesian space: the
distance of the joints to the zone's limits):

1. the margin is sampled on a coarse grid over a box that holds the set; the chessboard
   distance transform of the positive cells gives, at every cell, the half-side of the
   largest square centred there; the best cell (ties broken towards a reference point)
   starts the search;
2. the set's boundary is sampled finely (spacing ``δ``) in a band around that square, and
   the centre maximising the chessboard distance to the boundary samples is searched on
   shrinking local grids;
3. the half-side is reduced by ``δ`` (what the sampled boundary may be off by) and the
   square is **verified**: the margin is evaluated on its boundary at spacing ``δ/2`` and
   on an interior grid, and every sample must be positive by more than a local Lipschitz
   bound times half the spacing, the bound estimated from the differences of neighbouring
   samples with a safety factor of 2. ``verified`` is false otherwise.

The sampled boundary is within ``δ`` of the true one and the half-side is then shrunk by
``δ``, so the side found is at most ``4δ`` short of the largest square; ``δ`` is
``side / 4400`` of the coarse estimate, which keeps the stated tolerance under 0.1 % of
the side.

Everything here is deterministic and pure; :func:`useful_zone` caches its result per
machine geometry.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from typing import Any

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import BoolArray, FloatArray
from pkmcheck.errors import MachineError
from pkmcheck.kinematics.linalg import singular_values_2x2
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.kinematics.morphology import PppKinematics, Prr2Kinematics, kinematics_for

__all__ = [
    "IsotropicPosture",
    "Square",
    "UsefulZone",
    "compute_useful_zone",
    "feasibility_margin",
    "geometry_key",
    "resolve_machine",
    "useful_zone",
    "zone_from_record",
    "zone_to_record",
]

MarginFunction = Callable[[FloatArray], FloatArray]

#: Samples per side of the coarse grids of step 1.
_COARSE_CELLS = 500
#: Boundary resolution δ relative to the coarse square's side (step 2).
_FINE_FRACTION = 1.0 / 4400.0
#: Samples per side of the boundary and interior checks of the verification (step 3).
_VERIFY_INTERIOR = 300
#: Samples per side of the useful workspace's boundary polyline (kept in results).
_BOUNDARY_PER_SIDE = 256
#: Fewest samples across the half-width of a fine boundary strip (step 2), which bounds
#: the strips' size whatever the square's size.
_BAND_SAMPLES = 128
#: Most cells a verification may hold at once (step 3): past it the set is not proven
#: (reported as unverified) rather than refined further. About 100 MB of temporaries.
_MAX_VERIFY_CELLS = 1 << 20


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


# --- margins ------------------------------------------------------------------------------


def _joint_space_state(
    kin: Prr2Kinematics, joints: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
    """Forward kinematics plus, at each joint value, leg cosines and λ of that posture.

    Returns points (N, 2), signed leg/rail cosines (N, 2), λ (N, 2), assembled (N,).
    The cosines are taken on the forward-kinematics posture itself, so a leg that has
    flipped to the other working mode shows a cosine of the wrong sign.
    """
    points, assembled = kin.forward_kinematics(joints)
    sliders = kin.slider_positions(joints)
    v = points[:, None, :] - sliders  # (N, leg, xy)
    b = np.einsum("nij,ij->ni", v, kin.rail_directions)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_jac = v / b[:, :, None]
        sv = singular_values_2x2(inv_jac)
        lam = 1.0 / sv[:, ::-1]
    return points, b / kin.leg_lengths[None, :], lam, assembled


def feasibility_margin(machine: MachineDescription, joints: npt.ArrayLike) -> FloatArray:
    """A margin that is positive exactly on the feasible joint set.

    ``min(σ_1 cos(θ_1 − α_1), σ_2 cos(θ_2 − α_2), λ_1/λ_min − 1, 1 − λ_2/λ_max)`` on the
    posture assembled in mode τ; −1 where the mechanism does not assemble.

    Parameters
    ----------
    machine
        A ``prr2`` machine (a ``ppp`` machine is feasible everywhere: margin 1).
    joints : (N, 2) array_like
        ``[ρ_1, ρ_2]``, mm.

    Returns
    -------
    (N,) ndarray, dimensionless
    """
    rho = np.asarray(joints, dtype=np.float64).reshape(-1, 2)
    kin = kinematics_for(machine)
    if isinstance(kin, PppKinematics):
        return np.ones(rho.shape[0])
    lam_min, lam_max = machine.lambda_bounds
    _, cosines, lam, assembled = _joint_space_state(kin, rho)
    terms = np.stack(
        [
            kin.working_modes[0] * cosines[:, 0],
            kin.working_modes[1] * cosines[:, 1],
            lam[:, 0] / lam_min - 1.0,
            1.0 - lam[:, 1] / lam_max,
        ],
        axis=1,
    )
    margin = np.min(terms, axis=1)
    return np.where(assembled & np.isfinite(margin), margin, -1.0)


def _limits_margin(
    kin: Prr2Kinematics, limits: tuple[tuple[float, float], tuple[float, float]]
) -> MarginFunction:
    """Cartesian margin: the joints' distance inside ``limits`` (mm), −1 if unreachable."""
    lo = np.array([limits[0][0], limits[1][0]])
    hi = np.array([limits[0][1], limits[1][1]])

    def margin(points: FloatArray) -> FloatArray:
        joints, reachable = kin.inverse_kinematics(points)
        m = np.min(np.concatenate([joints - lo, hi - joints], axis=1), axis=1)
        return np.where(reachable & np.isfinite(m), m, -1.0)

    return margin


# --- the largest square -------------------------------------------------------------------


def _grid(lo: FloatArray, hi: FloatArray, n: int) -> tuple[FloatArray, FloatArray, float]:
    step = float(max(hi[0] - lo[0], hi[1] - lo[1]) / (n - 1))
    if not (math.isfinite(step) and step > 0):
        # Descriptions are checked for this (finite, bounded, distinct rails, λ room);
        # a mechanism that still leaves nothing to search is said so, not a trace.
        raise MachineError("", "the mechanism leaves no region to search for a useful zone")
    xs = lo[0] + step * np.arange(math.ceil((hi[0] - lo[0]) / step) + 1)
    ys = lo[1] + step * np.arange(math.ceil((hi[1] - lo[1]) / step) + 1)
    return xs, ys, step


def _chebyshev_clearance(centers: FloatArray, obstacles: FloatArray) -> FloatArray:
    """For each centre (C, 2), the chessboard distance to the nearest obstacle (K, 2)."""
    out = np.full(centers.shape[0], np.inf)
    if obstacles.shape[0] == 0:
        return out
    chunk = max(1, 4_000_000 // obstacles.shape[0])
    for i in range(0, centers.shape[0], chunk):  # chunks bound memory, not a per-point loop
        c = centers[i : i + chunk]
        d = np.maximum(
            np.abs(c[:, None, 0] - obstacles[None, :, 0]),
            np.abs(c[:, None, 1] - obstacles[None, :, 1]),
        )
        out[i : i + chunk] = d.min(axis=1)
    return out


def _coarse_square(
    margin: MarginFunction, lo: FloatArray, hi: FloatArray, reference: FloatArray
) -> tuple[FloatArray, float, float] | None:
    """Step 1 on a grid over ``[lo, hi]``: (centre, half-side, grid step), or None."""
    xs, ys, step = _grid(lo, hi, _COARSE_CELLS)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    inside = (margin(np.stack([gx.ravel(), gy.ravel()], axis=1)) > 0).reshape(gx.shape)
    if not inside.any():
        return None
    # Chessboard distance to the nearest outside cell (the box edge counts as outside),
    # i.e. the half-side of the largest square centred at each cell.
    padded = np.pad(inside, 1, constant_values=False)
    from scipy import ndimage  # lazy: scipy costs ~0.4 s of import at every CLI start

    clearance = ndimage.distance_transform_cdt(padded, metric="chessboard")[1:-1, 1:-1]
    best = clearance.max()
    cand = np.argwhere(clearance == best)
    cand_xy = np.stack([xs[cand[:, 0]], ys[cand[:, 1]]], axis=1)
    pick = int(np.argmin(np.hypot(*(cand_xy - reference).T)))
    return cand_xy[pick], (float(best) - 0.5) * step, step  # edges lie between cells


def _band_boundary(
    margin: MarginFunction,
    center: FloatArray,
    half: float,
    band: float,
    delta: float,
    lo: FloatArray,
    hi: FloatArray,
) -> FloatArray:
    """Outside samples (spacing δ) next to an inside one, in four strips of half-width
    ``band`` along the sides of the square ``(center, half)``: the sampled boundary of
    the set where the largest square can touch it. Points outside ``[lo, hi]`` count as
    outside. Returns (K, 2)."""
    from scipy import ndimage  # lazy, as in _coarse_square

    cx, cy = float(center[0]), float(center[1])
    along = np.arange(-half - band, half + band + delta, delta)
    across = np.arange(-band, band + delta, delta)
    found = []
    for horizontal, offset in ((True, -half), (True, half), (False, -half), (False, half)):
        if horizontal:
            gx, gy = np.meshgrid(cx + along, cy + offset + across, indexing="ij")
        else:
            gx, gy = np.meshgrid(cx + offset + across, cy + along, indexing="ij")
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        inside = (margin(pts) > 0).reshape(gx.shape)
        inside &= (gx >= lo[0]) & (gx <= hi[0]) & (gy >= lo[1]) & (gy <= hi[1])
        # Outside samples with an inside neighbour in the strip (the padding adds none).
        padded = np.pad(inside, 1, constant_values=False)
        grown = ndimage.binary_dilation(padded, structure=np.ones((3, 3), dtype=bool))[1:-1, 1:-1]
        edge = grown & ~inside
        found.append(np.stack([gx[edge], gy[edge]], axis=1))
    return np.concatenate(found)


@dataclass(frozen=True)
class _SquareSearch:
    square: Square
    verified: bool
    tolerance: float


def _largest_square(
    margin: MarginFunction,
    lo: FloatArray,
    hi: FloatArray,
    reference: FloatArray,
) -> _SquareSearch:
    """Largest axis-aligned square where ``margin > 0`` inside the box ``[lo, hi]``."""
    coarse = _coarse_square(margin, lo, hi, reference)
    if coarse is None:
        return _SquareSearch(Square((float(reference[0]), float(reference[1])), 0.0), False, 0.0)
    center, half, step = coarse
    # A second coarse pass on a box just around the first square: the first box may be
    # much larger than the square (an unbounded strip of feasible joints, clipped).
    local_lo = np.maximum(lo, center - half - 3 * step)
    local_hi = np.minimum(hi, center + half + 3 * step)
    refined = _coarse_square(margin, local_lo, local_hi, reference)
    if refined is not None and refined[1] >= half - step:
        center, half, step = refined
    # Step 2: fine boundary samples in a band around the current square, and the centre
    # searched on shrinking local grids (chessboard clearance to those samples). Where
    # the best square reaches the band's outer edge, beyond which nothing was sampled,
    # the band is laid again around it.
    band = 2.0 * step  # the coarse half-side is within one step of the fine one
    # δ follows the square, but never so fine next to the band that the strips' sample
    # count runs away (a sliver of a set: a square far smaller than the grid's step). The
    # strips then hold at most about (4400 + 2·_BAND_SAMPLES) × _BAND_SAMPLES samples, and
    # the tolerance reported (4δ) says what this costs in accuracy.
    delta = max(2.0 * half * _FINE_FRACTION, band / _BAND_SAMPLES, 1e-6)
    for _ in range(4):
        center, half, capped = _fine_search(margin, center, half, band, delta, lo, hi, reference)
        if not capped:
            break
    # Step 3: shrink by what the sampled boundary may be off by, then verify.
    half = max(half - delta, 0.0)
    square = Square((float(center[0]), float(center[1])), 2.0 * half)
    verified = _verify_square(margin, square, delta)
    # Sampled boundary off by ≤ δ, then shrunk by δ: half-side ≤ 2δ short, side ≤ 4δ.
    return _SquareSearch(square, verified, 4.0 * delta)


def _fine_search(
    margin: MarginFunction,
    center: FloatArray,
    half: float,
    band: float,
    delta: float,
    lo: FloatArray,
    hi: FloatArray,
    reference: FloatArray,
) -> tuple[FloatArray, float, bool]:
    """One fine pass of step 2: (centre, half-side, whether the band edge capped it)."""
    obstacles = _band_boundary(margin, center, half, band, delta, lo, hi)
    center0, reach = center.copy(), half + band
    radius = band
    capped = False
    for _ in range(6):
        offs = np.linspace(-radius, radius, 21)
        ox, oy = np.meshgrid(offs, offs, indexing="ij")
        centers = center + np.stack([ox.ravel(), oy.ravel()], axis=1)
        known = reach - np.max(np.abs(centers - center0), axis=1)
        sampled = _chebyshev_clearance(centers, obstacles)
        clear = np.minimum(sampled, known)
        top = clear.max()
        ties = np.flatnonzero(clear >= top - 1e-12)
        pick = int(ties[np.argmin(np.hypot(*(centers[ties] - reference).T))])
        center, half = centers[pick], float(top)
        capped = bool(known[pick] <= sampled[pick])
        radius /= 5.0
    return center, half, capped


def _verify_square(margin: MarginFunction, square: Square, delta: float) -> bool:
    """Verify ``margin > 0`` on the whole closed square; see :func:`_verify_box`."""
    if square.side <= 0:
        return False
    return _verify_box(margin, np.array(square.lower), np.array(square.upper), delta)


def _verify_box(margin: MarginFunction, lo: FloatArray, hi: FloatArray, delta: float) -> bool:
    """Verify ``margin > 0`` on the whole closed box ``[lo, hi]``, by adaptive cells.

    A Lipschitz constant ``K`` of the margin over the square is estimated from the
    differences of a dense grid of samples (doubled for safety). A cell of side ``h`` is
    proven when the smallest of its corner values exceeds ``K h / √2`` (no point of the
    cell is farther than ``h / √2`` from its nearest corner); failing cells are split in
    four, down to a side of ``δ / 1024`` and at most ``_MAX_VERIFY_CELLS`` cells (past
    either the box is reported unverified). The cells tile the closed box, boundary
    included.
    """
    size = hi - lo
    if np.any(size <= 0):
        return False
    tx = np.linspace(lo[0], hi[0], _VERIFY_INTERIOR)
    ty = np.linspace(lo[1], hi[1], _VERIFY_INTERIOR)
    gx, gy = np.meshgrid(tx, ty, indexing="ij")
    values = margin(np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(gx.shape)
    if not np.all(np.isfinite(values)) or values.min() <= 0:
        return False
    slope = max(
        float(np.abs(np.diff(values, axis=0)).max()) / float(tx[1] - tx[0]),
        float(np.abs(np.diff(values, axis=1)).max()) / float(ty[1] - ty[0]),
    )
    lipschitz = 2.0 * slope
    # Start from a grid covering the box: 64 cells across its smaller width, near-square
    # cells (rectangles where the box is a sliver, at most
    # _MAX_VERIFY_CELLS of them). No point of a w × h cell is
    # farther than hypot(w, h) / 2 from its nearest corner.
    nx = min(math.ceil(64 * size[0] / size.min() - 1e-9), _MAX_VERIFY_CELLS // 64)
    ny = min(math.ceil(64 * size[1] / size.min() - 1e-9), _MAX_VERIFY_CELLS // 64)
    cell = np.array([size[0] / nx, size[1] / ny])
    ci, cj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    lower = np.stack([lo[0] + ci.ravel() * cell[0], lo[1] + cj.ravel() * cell[1]], axis=1)
    floor = delta / 1024.0
    while lower.shape[0]:
        w, h = float(cell[0]), float(cell[1])
        corners = np.concatenate([lower, lower + [w, 0.0], lower + [0.0, h], lower + [w, h]])
        values = margin(corners).reshape(4, -1)
        if not np.all(np.isfinite(values)) or values.min() <= 0:
            return False
        failing = values.min(axis=0) <= lipschitz * math.hypot(w, h) / 2.0
        if not failing.any():
            return True
        if max(w, h) / 2.0 < floor or 4 * int(failing.sum()) > _MAX_VERIFY_CELLS:
            return False
        lower = lower[failing]
        cell = cell / 2.0
        w, h = float(cell[0]), float(cell[1])
        lower = np.concatenate([lower, lower + [w, 0.0], lower + [0.0, h], lower + [w, h]])
    return True


# --- precomputed zones ---------------------------------------------------------------------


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


def _precomputed(key: str) -> UsefulZone | None:
    """The shipped zone of a preset whose geometry is exactly ``key``, else ``None``.

    The zone is a pure function of the geometry key, so a preset's zone is computed once
    (``scripts/gen_zone_presets.py``) and shipped as the data file
    ``kinematics/presets/NAME.zone.json`` (``{"geometry_key": ..., "zone": record}``); this
    saves ~0.8 s per process. Any other geometry (an edited preset, a custom machine)
    misses and is computed.
    """
    name = json.loads(key).get("name")
    if not isinstance(name, str) or not name.isidentifier():
        return None
    path = resources.files("pkmcheck.kinematics").joinpath("presets", f"{name}.zone.json")
    if not path.is_file():
        return None
    shipped = json.loads(path.read_text(encoding="utf-8"))
    if shipped.get("geometry_key") != key:
        return None
    return zone_from_record(shipped["zone"])


# --- the whole zone -----------------------------------------------------------------------


def geometry_key(machine: MachineDescription) -> str:
    """Everything the zone of ``machine`` depends on, as a canonical JSON string."""
    return machine.model_dump_json(
        include={
            "name",
            "morphology",
            "legs",
            "assembly_mode",
            "lambda_bounds",
            "joint_limits",
            "z_travel",
        }
    )


def useful_zone(machine: MachineDescription) -> UsefulZone:
    """The useful zone, useful workspace and inscribed square of a machine.

    For a machine with explicit ``joint_limits`` the limits are used as they are and
    checked against the feasible set (``verified`` and ``infeasible_joints`` say whether
    and where they leave it). Cached per machine geometry.

    Returns
    -------
    UsefulZone
    """
    return _useful_zone_cached(geometry_key(machine))


@functools.lru_cache(maxsize=64)
def _useful_zone_cached(key: str) -> UsefulZone:
    shipped = _precomputed(key)
    if shipped is not None:
        return shipped
    return compute_useful_zone(key)


def compute_useful_zone(key: str) -> UsefulZone:
    """Compute the zone of the machine whose :func:`geometry_key` is ``key`` (no cache,
    no shipped data: what ``kinematics/presets/NAME.zone.json`` is generated from and
    checked against)."""
    # The key holds every field the zone depends on (the model itself is not hashable:
    # it has dict fields), so the machine is rebuilt from it.
    machine = MachineDescription.model_validate_json(key)
    kin = kinematics_for(machine)
    if isinstance(kin, PppKinematics):
        return _ppp_zone(machine)
    return _prr2_zone(machine, kin)


def _ppp_zone(machine: MachineDescription) -> UsefulZone:
    assert machine.joint_limits is not None  # the model requires it for ppp
    (lo1, hi1), (lo2, hi2) = machine.joint_limits
    zone = Square(((lo1 + hi1) / 2, (lo2 + hi2) / 2), min(hi1 - lo1, hi2 - lo2))
    corners = np.array([[lo1, lo2], [hi1, lo2], [hi1, hi2], [lo1, hi2], [lo1, lo2]])
    inscribed = zone
    return UsefulZone(
        machine_name=machine.name,
        joint_limits=machine.joint_limits,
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
    machine: MachineDescription, kin: Prr2Kinematics
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A joint-space box holding the feasible set (clipped for unbounded sets) and a
    reference point inside it (the best-conditioned sampled posture)."""
    reach = float(kin.leg_lengths.sum())
    lo_xy = kin.rail_origins.min(axis=0) - reach
    hi_xy = kin.rail_origins.max(axis=0) + reach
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


def _lambda_range(kin: Prr2Kinematics, points: FloatArray) -> tuple[float, float]:
    lam = kin.postures(points).amplification_factors
    return float(np.nanmin(lam[:, 0])), float(np.nanmax(lam[:, 1]))


def _isotropic_posture(
    kin: Prr2Kinematics, limits: tuple[tuple[float, float], tuple[float, float]]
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
    from scipy import optimize  # lazy: only zone computations need it

    (lo1, hi1), (lo2, hi2) = limits
    scale = float(kin.leg_lengths.mean())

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

    result = optimize.least_squares(
        all_residuals,
        starts[int(np.argmin(costs))],
        method="lm",
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
    )
    # The tie-breakers may have traded a little isotropy for λ or small joints (the
    # biglide's λ cannot reach 1): project back onto the isotropic set, isotropy alone.
    result = optimize.least_squares(
        isotropy_residuals,
        result.x,
        method="lm",
        xtol=1e-15,
        ftol=1e-15,
        gtol=1e-15,
    )
    rho = np.asarray(result.x, dtype=np.float64).reshape(1, 2)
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


def _prr2_zone(machine: MachineDescription, kin: Prr2Kinematics) -> UsefulZone:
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
        limits = machine.joint_limits
        (lo1, hi1), (lo2, hi2) = limits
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


def resolve_machine(machine: MachineDescription) -> MachineDescription:
    """The machine with ``joint_limits`` and ``table_origin`` filled in.

    ``joint_limits: null`` becomes the useful zone; ``table_origin: null`` the centre of
    the inscribed square of the useful workspace.
    """
    if machine.joint_limits is not None and machine.table_origin is not None:
        return machine
    zone = useful_zone(machine)
    update: dict[str, object] = {}
    if machine.joint_limits is None:
        update["joint_limits"] = zone.joint_limits
    if machine.table_origin is None:
        update["table_origin"] = zone.inscribed_square.center
    return machine.model_copy(update=update)

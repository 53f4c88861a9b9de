"""The useful zone of a spatial machine (the paper's method, one dimension up).

Definitions
-----------
- **Feasible joint set**: joints ``ρ = (ρ_1, ρ_2, ρ_3)`` where the mechanism assembles in
  its mode ``τ``, every leg is in its working mode and ``λ_min < λ_1``, ``λ_3 < λ_max``.
- **Useful zone**: the largest axis-aligned cube of joint space inside it (its centre
  free); it becomes the joint limits unless the machine gives its own.
- **Useful workspace** ``W``: the points whose joints (in the working modes) lie in the
  zone, the zone's image by the forward kinematics.
- **Inscribed cube**: the largest axis-aligned cube of ``W``: the work volume a programmer
  can count on; by default its centre is the machine's origin ``T``.

Method
------
Both cubes are found by :func:`_largest_cube` on a margin positive exactly on their set
(joint space: :meth:`~pkmcheck.mechanisms.orthoglide.OrthoglideMechanism.feasibility_margin`;
Cartesian space: the joints' distance inside the zone): a 3-D chessboard distance
transform of a coarse grid of the margin's sign gives a first cube, then a pattern search
of its centre, each centre's half-side found by bisection on samples of the cube's
surface, refines it. The cube found is then **certified** by interval
bounds (:meth:`~pkmcheck.mechanisms.spatial.SpatialMechanism.box_bounds`) over sub-boxes
of Cartesian space, halved until every one is decided (:func:`_certify_zone`,
:func:`_certify_inscribed`); a cube that cannot be certified is shrunk (by 0.25 %, then
twice as much each time) and tried again, at most :data:`_CERTIFY_TRIES` times, after
which it is reported unverified.

What the certification proves for the joint cube ``Q``: every point ``P`` whose joints
lie in ``Q`` (every box of the paving whose joint enclosure meets ``Q``) reaches with
margin, is off both singularities with ``τ det A > 0``, and has its λ within the bounds.
So ``ρ`` is a local diffeomorphism on ``W = ρ⁻¹(Q)``, which is compact (away from the
reach limit); its image is open and closed in ``Q`` and holds the centre's (assembled)
posture, so it is all of ``Q``: every joint value of the zone assembles, in mode ``τ``
(the two intersections of the spheres have opposite ``det A``), into a feasible posture.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray
from pkmcheck.errors import MachineError
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.zone.workspace import isotropic_least_squares

__all__ = [
    "Cube",
    "SpatialIsotropicPosture",
    "SpatialZone",
    "compute_zone",
    "spatial_zone_from_record",
    "spatial_zone_to_record",
]

Margin = Callable[[FloatArray], FloatArray]
Vec3 = tuple[float, float, float]

#: Cells per axis of the coarse grids (:func:`_coarse_cube`): 48³ ≈ 110,000 margins.
_COARSE_CELLS = 48
#: Samples per edge of a cube's faces in the refining bisection.
_FACE_SAMPLES = 9
#: Bisection steps of a half-side (2⁻¹⁰ of its bracket, two compass steps wide).
_BISECTIONS = 10
#: Most moves of the centre's compass search, and its last step relative to the coarse
#: grid's.
_PATTERN_STEPS = 60
_PATTERN_FLOOR = 1.0 / 64.0
#: The cube found is shrunk by this fraction of its side before it is certified: what the
#: surface samples of the search may have missed between them (their spacing is an
#: eighth of the side; a joint's curvature 1/L makes that up to ~0.1 % of the side on
#: the Orthoglide).
_SHRINK = 1.0 / 400.0
#: Attempts at certifying a cube: each shrinks it by twice the fraction of the one
#: before, from 0.25 % (0.25, 0.5, 1, 2, 4 %).
_CERTIFY_TRIES = 5
_FIRST_RETRY_SHRINK = 0.0025
#: Boxes per axis of a paving's first grid, and the most boxes it may examine in all.
_PAVE_START = 12
_PAVE_BUDGET = 1_000_000
#: Smallest box edge of a paving, relative to the cube's side: below it the paving stops
#: (unverified) rather than refine further.
_PAVE_FLOOR = 1e-6


@dataclass(frozen=True)
class Cube:
    """An axis-aligned cube: ``center`` (3,) and ``side``, mm."""

    center: Vec3
    side: float

    @property
    def lower(self) -> Vec3:
        """The lowest corner."""
        h = self.side / 2
        return (self.center[0] - h, self.center[1] - h, self.center[2] - h)

    @property
    def upper(self) -> Vec3:
        """The highest corner."""
        h = self.side / 2
        return (self.center[0] + h, self.center[1] + h, self.center[2] + h)

    @property
    def volume(self) -> float:
        """Volume, mm³."""
        return self.side**3


@dataclass(frozen=True)
class SpatialIsotropicPosture:
    """A posture where ``κ(J) = 1`` (``λ_1 = λ_2 = λ_3``): point and joints, mm."""

    point: Vec3
    joints: Vec3
    amplification: float


@dataclass(frozen=True, eq=False)
class SpatialZone:
    """The useful zone of a spatial machine and what is derived from it (base frame, mm).

    Attributes
    ----------
    machine_name
        Name of the machine description.
    joint_limits : ((lo1, hi1), (lo2, hi2), (lo3, hi3))
        The joint limits in force: the useful zone's cube, or the machine's own limits.
    zone
        The joint-space cube (for explicit box limits: the box's centre, its least width).
    verified
        The joint limits are certified feasible (see the module's method).
    explicit_limits
        The machine gave its own joint limits.
    workspace_box : ((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi))
        The bounding box of the useful workspace (of the feasible samples, mm).
    workspace_volume
        The useful workspace's volume, mm³ (counted on a grid of 64³ cells).
    inscribed_cube
        The largest axis-aligned cube of the useful workspace.
    inscribed_verified
        The inscribed cube is certified to lie in the useful workspace.
    lambda_inscribed, lambda_workspace : (min λ_1, max λ_3)
        Amplification range sampled over the inscribed cube (21³ points) and the useful
        workspace's samples.
    lambda_inscribed_bounds : (lo, hi)
        Certified bounds of ``λ_1`` from below and ``λ_3`` from above over the whole
        inscribed cube (its certification's boxes).
    isotropic_posture
        A posture with ``κ(J) = 1`` inside the joint limits, if there is one.
    tolerance
        The search's resolution on the zone's side, mm (how finely the cube was refined;
        the certified cube is never larger than the feasible set allows).
    """

    machine_name: str
    joint_limits: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    zone: Cube
    verified: bool
    explicit_limits: bool
    workspace_box: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    workspace_volume: float
    inscribed_cube: Cube
    inscribed_verified: bool
    lambda_inscribed: tuple[float, float]
    lambda_workspace: tuple[float, float]
    lambda_inscribed_bounds: tuple[float, float]
    isotropic_posture: SpatialIsotropicPosture | None
    tolerance: float

    def to_json_dict(self) -> dict[str, object]:
        """The JSON object of ``pkmcheck zone --format json`` for a spatial machine, mm:
        the planar report's keys (``joint_limits`` rho1..rho3, ``useful_zone``,
        ``inscribed_cube`` in place of ``inscribed_square``, ``lambda_range``,
        ``isotropic_posture``), with the useful workspace as a box and a volume."""
        (lo1, hi1), (lo2, hi2), (lo3, hi3) = self.joint_limits
        iso = self.isotropic_posture
        return {
            "machine": self.machine_name,
            "morphology": "spatial",
            "joint_limits": {"rho1": [lo1, hi1], "rho2": [lo2, hi2], "rho3": [lo3, hi3]},
            "useful_zone": {
                "center": list(self.zone.center),
                "side": self.zone.side,
                "verified": self.verified,
            },
            "useful_workspace": {
                "box": [list(b) for b in self.workspace_box],
                "volume": self.workspace_volume,
            },
            "inscribed_cube": {
                "center": list(self.inscribed_cube.center),
                "side": self.inscribed_cube.side,
                "verified": self.inscribed_verified,
            },
            "lambda_range": {
                "inscribed_cube": list(self.lambda_inscribed),
                "inscribed_cube_bounds": list(self.lambda_inscribed_bounds),
                "useful_workspace": list(self.lambda_workspace),
            },
            "isotropic_posture": None
            if iso is None
            else {"point": list(iso.point), "joints": list(iso.joints),
                  "amplification": iso.amplification},
        }


def _vec3(v: FloatArray) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _grid3(lo: FloatArray, hi: FloatArray, n: int) -> tuple[list[FloatArray], float]:
    """Axes of a grid of cubic cells over ``[lo, hi]``, ``n`` samples along the longest."""
    step = float(np.max(hi - lo)) / (n - 1)
    if not (math.isfinite(step) and step > 0):
        raise MachineError("", "the mechanism leaves no region to search for a useful zone")
    axes = [lo[k] + step * np.arange(math.ceil((hi[k] - lo[k]) / step) + 1) for k in range(3)]
    return axes, step


def _coarse_cube(
    margin: Margin, lo: FloatArray, hi: FloatArray, reference: FloatArray
) -> tuple[FloatArray, float, float] | None:
    """The largest cube of the grid's inside cells: (centre, half-side, step), or None."""
    from scipy import ndimage  # lazy: scipy costs ~0.4 s of import at every CLI start

    axes, step = _grid3(lo, hi, _COARSE_CELLS)
    g = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([a.ravel() for a in g], axis=1)
    inside = (margin(pts) > 0).reshape(g[0].shape)
    if not inside.any():
        return None
    padded = np.pad(inside, 1, constant_values=False)
    clearance = ndimage.distance_transform_cdt(padded, metric="chessboard")[1:-1, 1:-1, 1:-1]
    best = clearance.max()
    cand = np.argwhere(clearance == best)
    cand_xyz = np.stack([axes[k][cand[:, k]] for k in range(3)], axis=1)
    pick = int(np.argmin(np.linalg.norm(cand_xyz - reference, axis=1)))
    return cand_xyz[pick], (float(best) - 0.5) * step, step


@functools.cache
def _face_unit(samples: int = _FACE_SAMPLES) -> FloatArray:
    """Samples of the surface of the cube ``[−1, 1]³``, ``(M, 3)``: a grid of ``samples``
    per edge on each face."""
    s = np.linspace(-1.0, 1.0, samples)
    a, b = (x.ravel() for x in np.meshgrid(s, s, indexing="ij"))
    faces = []
    for k in range(3):
        for side in (-1.0, 1.0):
            f = np.empty((a.size, 3))
            f[:, k] = side
            f[:, (k + 1) % 3] = a
            f[:, (k + 2) % 3] = b
            faces.append(f)
    return np.unique(np.concatenate(faces), axis=0)


def _half_sides(margin: Margin, centers: FloatArray, h_lo: float, h_hi: float) -> FloatArray:
    """For each centre ``(C, 3)``, the largest half-side in ``[h_lo, h_hi]`` whose cube's
    surface samples all have a positive margin (bisection, all centres at once); 0 where
    not even ``h_lo`` passes."""
    unit = _face_unit()
    lo = np.full(centers.shape[0], h_lo)
    hi = np.full(centers.shape[0], h_hi)

    def passes(h: FloatArray) -> BoolArray:
        pts = centers[:, None, :] + h[:, None, None] * unit[None]
        ok: BoolArray = np.all(margin(pts.reshape(-1, 3)).reshape(h.size, -1) > 0, axis=1)
        return ok

    base = passes(lo)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        ok = passes(mid)
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    out: FloatArray = np.where(base, lo, 0.0)
    return out


def _largest_cube(
    margin: Margin, lo: FloatArray, hi: FloatArray, reference: FloatArray
) -> tuple[FloatArray, float, float]:
    """The largest axis-aligned cube where ``margin > 0`` in ``[lo, hi]``: (centre,
    half-side, resolution), half-side 0 when the set is empty on the grid."""
    coarse = _coarse_cube(margin, lo, hi, reference)
    if coarse is None:
        return reference, 0.0, 0.0
    center, half, step = coarse
    local = _coarse_cube(
        margin,
        np.maximum(lo, center - half - 3 * step),
        np.minimum(hi, center + half + 3 * step),
        reference,
    )
    if local is not None and local[1] >= half - step:
        center, half, step = local
    # Compass search of the centre over the 26 directions of the cube's neighbours: move
    # while a neighbour's cube is larger, halve the step when none is. The half-side is
    # 1-Lipschitz in the centre (in the max norm), so each neighbour's lies within one
    # step of the current one: the bisection's bracket.
    offsets = np.stack(
        [a.ravel() for a in np.meshgrid(*([np.array([-1.0, 0.0, 1.0])] * 3), indexing="ij")],
        axis=1,
    )
    offsets = offsets[np.any(offsets != 0.0, axis=1)]
    radius = step
    bracket = (max(half - 2 * step, 0.0), half + 2 * step)
    half = float(_half_sides(margin, center[None, :], *bracket)[0])
    floor = step * _PATTERN_FLOOR
    for _ in range(_PATTERN_STEPS):
        if radius < floor:
            break
        centers = center + radius * offsets
        halves = _half_sides(margin, centers, max(half - radius, 0.0), half + radius)
        best = int(np.argmax(halves))
        if halves[best] > half + 1e-9 * max(half, 1.0):
            center, half = centers[best], float(halves[best])
        else:
            radius /= 2.0
    return center, half, 2.0 * max(radius, floor)


# --- certification ------------------------------------------------------------------------


@dataclass(frozen=True)
class _Paving:
    """The outcome of a paving: proven, and the boxes it decided as holding points of
    the set (their bounds of λ_1 from below and of λ_3 from above)."""

    proven: bool
    lam_lo: float
    lam_hi: float


def _pave(
    kin: OrthoglideMechanism,
    lo: FloatArray,
    hi: FloatArray,
    decide: Callable[[FloatArray, FloatArray], tuple[BoolArray, BoolArray, BoolArray]],
    floor: float,
) -> _Paving:
    """Halve the boxes of ``[lo, hi]`` until ``decide`` settles each: it returns, per box
    ``(K, 3)``, whether the box is out of the question (``drop``), proven (``good``) or
    proven to violate (``bad``: the paving fails at once); a box none of these is split in
    two along its widest axis. Fails also when a box narrower than ``floor`` or more than
    :data:`_PAVE_BUDGET` boxes are needed."""
    axes = [np.linspace(lo[k], hi[k], _PAVE_START + 1) for k in range(3)]
    idx = np.stack(
        [a.ravel() for a in np.meshgrid(*([np.arange(_PAVE_START)] * 3), indexing="ij")],
        axis=1,
    )
    b_lo = np.stack([axes[k][idx[:, k]] for k in range(3)], axis=1)
    b_hi = np.stack([axes[k][idx[:, k] + 1] for k in range(3)], axis=1)
    seen = 0
    lam_lo, lam_hi = math.inf, -math.inf
    while b_lo.shape[0]:
        seen += b_lo.shape[0]
        if seen > _PAVE_BUDGET:
            return _Paving(False, lam_lo, lam_hi)
        drop, good, bad = decide(b_lo, b_hi)
        if bad.any():
            return _Paving(False, lam_lo, lam_hi)
        if good.any():
            bounds = kin.box_bounds(b_lo[good], b_hi[good], (0.0, 0.0))
            lam_lo = min(lam_lo, float(bounds.lam_lo[:, 0].min()))
            lam_hi = max(lam_hi, float(bounds.lam_hi[:, 1].max()))
        rest = ~(drop | good)
        b_lo, b_hi = b_lo[rest], b_hi[rest]
        if not b_lo.shape[0]:
            break
        width = b_hi - b_lo
        axis = np.argmax(width, axis=1)
        if float(width.max()) < floor:
            return _Paving(False, lam_lo, lam_hi)
        rows = np.arange(b_lo.shape[0])
        mid = 0.5 * (b_lo[rows, axis] + b_hi[rows, axis])
        upper_lo, lower_hi = b_lo.copy(), b_hi.copy()
        upper_lo[rows, axis] = mid
        lower_hi[rows, axis] = mid
        b_lo = np.concatenate([b_lo, upper_lo])
        b_hi = np.concatenate([lower_hi, b_hi])
    return _Paving(True, lam_lo, lam_hi)


def _certify_zone(
    kin: OrthoglideMechanism, limits: FloatArray, lambda_bounds: tuple[float, float]
) -> bool:
    """Whether every point whose joints lie in ``limits`` ``(3, 2)`` is feasible, and the
    joints' centre assembles (see the module's method)."""
    centre = limits.mean(axis=1)
    if not kin.feasibility_margin(centre[None, :], lambda_bounds)[0] > 0:
        return False
    lam_min, lam_max = lambda_bounds
    lo, hi = kin.reach_box(limits)
    if np.any(hi <= lo):
        return False

    def decide(
        b_lo: FloatArray, b_hi: FloatArray
    ) -> tuple[BoolArray, BoolArray, BoolArray]:
        bb = kin.box_bounds(b_lo, b_hi, (0.0, 0.0))
        misses = np.any(
            (bb.joints_hi < limits[None, :, 0]) | (bb.joints_lo > limits[None, :, 1]), axis=1
        )
        out_of_reach = np.any(bb.reach_hi < 0.0, axis=1)
        # wholly in the other assembly mode: not the zone's image (a feasible zone keeps
        # the two modes' preimages apart, det A = 0 being infeasible)
        other_mode = bb.parallel_hi < 0.0
        good = (
            np.all(bb.serial_lo > 0.0, axis=1)
            & (bb.parallel_lo > 0.0)
            & (bb.lam_lo[:, 0] > lam_min)
            & (bb.lam_hi[:, 1] < lam_max)
        )
        drop = misses | out_of_reach | other_mode
        # a box reaching, in mode, its joints inside the cube, and proven infeasible
        within = np.all(
            (bb.joints_lo >= limits[None, :, 0]) & (bb.joints_hi <= limits[None, :, 1]), axis=1
        ) & np.all(bb.reach_lo > 0.0, axis=1) & (bb.parallel_lo > 0.0)
        bad = within & ((bb.lam_hi[:, 0] <= lam_min) | (bb.lam_lo[:, 1] >= lam_max))
        return drop, good & ~drop, bad

    floor = _PAVE_FLOOR * float(np.max(limits[:, 1] - limits[:, 0]))
    return _pave(kin, lo, hi, decide, floor).proven


def _certify_inscribed(
    kin: OrthoglideMechanism, limits: FloatArray, cube: Cube
) -> _Paving:
    """Whether the whole cube reaches and keeps its joints within ``limits`` ``(3, 2)``
    (and the certified λ bounds over it)."""
    lo, hi = np.array(cube.lower), np.array(cube.upper)

    def decide(
        b_lo: FloatArray, b_hi: FloatArray
    ) -> tuple[BoolArray, BoolArray, BoolArray]:
        bb = kin.box_bounds(b_lo, b_hi, (0.0, 0.0))
        good = (
            np.all(bb.reach_lo > 0.0, axis=1)
            & np.all(bb.joints_lo >= limits[None, :, 0], axis=1)
            & np.all(bb.joints_hi <= limits[None, :, 1], axis=1)
        )
        bad = (
            np.any(bb.reach_hi < 0.0, axis=1)
            | np.any(bb.joints_lo > limits[None, :, 1], axis=1)
            | np.any(bb.joints_hi < limits[None, :, 0], axis=1)
        )
        return np.zeros(b_lo.shape[0], dtype=bool), good, bad

    return _pave(kin, lo, hi, decide, _PAVE_FLOOR * max(cube.side, 1e-9))


# --- the zone -------------------------------------------------------------------------------


def _search_region(
    kin: OrthoglideMechanism, lambda_bounds: tuple[float, float]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """From feasible Cartesian samples: a joint-space box holding them (padded) and a
    reference joint value (the best-conditioned sample)."""
    # The point nearest the three rails (least squares): every reachable point is within
    # L_i of rail i, so within a few leg lengths of it.
    u, o = kin.rail_directions, kin.rail_origins
    proj = np.eye(3)[None] - u[:, :, None] * u[:, None, :]
    near = np.linalg.lstsq(proj.sum(axis=0), np.einsum("ijk,ik->j", proj, o), rcond=None)[0]
    reach = 2.0 * float(kin.leg_lengths.max())
    axes, _ = _grid3(near - reach, near + reach, 64)
    g = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([a.ravel() for a in g], axis=1)
    post = kin.postures(pts)
    lam = post.amplification_factors
    lam_min, lam_max = lambda_bounds
    with np.errstate(invalid="ignore"):
        ok = (
            post.reachable
            & np.all(post.serial_measures * kin.working_modes[None, :] > 0, axis=1)
            & (post.parallel_measure > 0)
            & (lam[:, 0] > lam_min)
            & (lam[:, 2] < lam_max)
        )
    if not ok.any():
        raise MachineError(
            "lambda_bounds",
            "no posture of this mechanism keeps its working and assembly modes with the "
            f"amplification factors within [{lam_min:g}, {lam_max:g}]: widen the bounds or "
            "change the legs",
        )
    joints = post.joints[ok]
    score = lam[ok, 2] / lam[ok, 0] + 1e-6 * np.sum((joints / reach) ** 2, axis=1)
    reference = joints[int(np.argmin(score))]
    j_lo, j_hi = joints.min(axis=0), joints.max(axis=0)
    pad = 0.05 * float(np.max(j_hi - j_lo))
    return j_lo - pad, j_hi + pad, reference


def _isotropic_posture(
    kin: OrthoglideMechanism, limits: FloatArray
) -> SpatialIsotropicPosture | None:
    """A posture with ``κ(J) = 1`` in the joint limits, if there is one: least squares on
    ``G = J⁻¹J⁻ᵀ``'s deviation from a multiple of ``I`` (its six entries over its mean
    eigenvalue), then ``λ`` near 1 and joints near 0 as tie-breakers, then isotropy alone.
    """
    scale = kin.length_scale
    iu = np.triu_indices(3)

    def residuals(rho: FloatArray, ties: bool) -> FloatArray:
        r = rho.reshape(-1, 3)
        points, assembled = kin.forward_kinematics(r)
        m = kin.postures(np.nan_to_num(points)).inverse_jacobian
        g = np.einsum("nij,nkj->nik", m, m)
        mean = np.trace(g, axis1=1, axis2=2) / 3.0
        dev = (g - mean[:, None, None] * np.eye(3)) / mean[:, None, None]
        parts = [dev[:, iu[0], iu[1]]]
        if ties:
            parts += [0.03 * np.log(mean)[:, None], 1e-3 * r / scale]
        res = np.concatenate(parts, axis=1)
        return np.where(assembled[:, None] & np.isfinite(res), res, 1e6)

    axes = [np.linspace(limits[k, 0], limits[k, 1], 15) for k in range(3)]
    starts = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
    costs = np.sum(residuals(starts, True) ** 2, axis=1)
    if costs.min() >= 1e12:
        return None
    def with_ties(x: FloatArray) -> FloatArray:
        return np.asarray(residuals(np.asarray(x), True)[0], dtype=np.float64)

    def isotropy(x: FloatArray) -> FloatArray:
        return np.asarray(residuals(np.asarray(x), False)[0], dtype=np.float64)

    result = isotropic_least_squares(with_ties, isotropy, starts[int(np.argmin(costs))])
    rho = result.reshape(1, 3)
    if np.any(rho[0] < limits[:, 0]) or np.any(rho[0] > limits[:, 1]):
        return None
    point, assembled = kin.forward_kinematics(rho)
    if not assembled[0]:
        return None
    lam = kin.postures(point).amplification_factors[0]
    if lam[2] / lam[0] > 1.0 + 1e-6:
        return None
    # Snap round-off (|x| < 1 nm) so that exact postures print as such.
    p = np.where(np.abs(point[0]) < 1e-6, 0.0, point[0])
    r = np.where(np.abs(rho[0]) < 1e-6, 0.0, rho[0])
    return SpatialIsotropicPosture(_vec3(p), _vec3(r), float(lam[0]))


def _limits_margin(kin: OrthoglideMechanism, limits: FloatArray) -> Margin:
    """Cartesian margin: the joints' distance inside ``limits`` (mm), −1 where a leg
    does not reach or the posture is in the other assembly mode."""

    def margin(points: FloatArray) -> FloatArray:
        post = kin.postures(points)
        joints = post.joints
        m = np.min(np.concatenate([joints - limits[:, 0], limits[:, 1] - joints], axis=1), axis=1)
        ok = post.reachable & np.isfinite(m) & (post.parallel_measure > 0)
        out: FloatArray = np.where(ok, m, -1.0)
        return out

    return margin


def _pairs(a: FloatArray) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    return (
        (float(a[0, 0]), float(a[0, 1])),
        (float(a[1, 0]), float(a[1, 1])),
        (float(a[2, 0]), float(a[2, 1])),
    )


def compute_zone(machine: MachineDescription) -> SpatialZone:
    """The useful zone, useful workspace, inscribed cube, λ ranges and isotropic posture
    of a spatial machine (the module's method).

    Raises
    ------
    MachineError
        ``lambda_bounds`` when no posture is feasible at all.
    """
    kin = OrthoglideMechanism.from_description(machine)
    lam_bounds = (float(machine.lambda_bounds[0]), float(machine.lambda_bounds[1]))
    j_lo, j_hi, reference = _search_region(kin, lam_bounds)

    def joint_margin(joints: FloatArray) -> FloatArray:
        return kin.feasibility_margin(joints, lam_bounds)

    if machine.joint_limits is None:
        center, half, resolution = _largest_cube(joint_margin, j_lo, j_hi, reference)
        half *= 1.0 - 2.0 * _SHRINK
        verified = False
        shrink = _FIRST_RETRY_SHRINK
        for _ in range(_CERTIFY_TRIES):
            limits = np.stack([center - half, center + half], axis=1)
            if half > 0 and _certify_zone(kin, limits, lam_bounds):
                verified = True
                break
            half *= 1.0 - shrink
            shrink *= 2.0
        limits = np.stack([center - half, center + half], axis=1)
        zone = Cube(_vec3(center), 2.0 * half)
        explicit = False
        tolerance = 2.0 * resolution + 4.0 * _SHRINK * half
    else:
        limits = np.array(machine.joint_limits, dtype=np.float64)
        widths = limits[:, 1] - limits[:, 0]
        zone = Cube(_vec3(limits.mean(axis=1)), float(widths.min()))
        verified = _certify_zone(kin, limits, lam_bounds)
        explicit = True
        tolerance = 0.0

    # The useful workspace: the points whose joints lie in the limits, on a grid.
    b_lo, b_hi = kin.reach_box(limits)
    axes, step = _grid3(b_lo, b_hi, 64)
    g = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([a.ravel() for a in g], axis=1)
    inside = _limits_margin(kin, limits)(pts) >= 0
    ws = pts[inside]
    volume = float(ws.shape[0]) * step**3
    if ws.shape[0]:
        box = (ws.min(axis=0), ws.max(axis=0))
        lam_ws = kin.postures(ws).amplification_factors
    else:
        box = (np.zeros(3), np.zeros(3))
        lam_ws = np.full((1, 3), np.nan)
    workspace_box = _pairs(np.stack(box, axis=1))

    cart_margin = _limits_margin(kin, limits)
    if ws.shape[0]:
        c, h, _ = _largest_cube(
            cart_margin, box[0] - 2 * step, box[1] + 2 * step, ws.mean(axis=0)
        )
        h *= 1.0 - 2.0 * _SHRINK
    else:
        c, h = np.zeros(3), 0.0
    inscribed_ok = False
    lam_bounds_cube = (math.nan, math.nan)
    shrink = _FIRST_RETRY_SHRINK
    for _ in range(_CERTIFY_TRIES):
        cube = Cube(_vec3(c), 2.0 * h)
        if h <= 0:
            break
        paving = _certify_inscribed(kin, limits, cube)
        if paving.proven:
            inscribed_ok = True
            lam_bounds_cube = (paving.lam_lo, paving.lam_hi)
            break
        h *= 1.0 - shrink
        shrink *= 2.0
    cube = Cube(_vec3(c), 2.0 * h)
    s = np.linspace(-h, h, 21)
    grid = np.stack([a.ravel() for a in np.meshgrid(s, s, s, indexing="ij")], axis=1) + c
    lam_cube = kin.postures(grid).amplification_factors

    return SpatialZone(
        machine_name=machine.name,
        joint_limits=_pairs(limits),
        zone=zone,
        verified=verified,
        explicit_limits=explicit,
        workspace_box=workspace_box,
        workspace_volume=volume,
        inscribed_cube=cube,
        inscribed_verified=inscribed_ok,
        lambda_inscribed=(float(np.nanmin(lam_cube[:, 0])), float(np.nanmax(lam_cube[:, 2]))),
        lambda_workspace=(float(np.nanmin(lam_ws[:, 0])), float(np.nanmax(lam_ws[:, 2]))),
        lambda_inscribed_bounds=lam_bounds_cube,
        isotropic_posture=_isotropic_posture(kin, limits),
        tolerance=tolerance,
    )


# --- exact records (the shipped preset zone) -----------------------------------------------


def spatial_zone_to_record(zone: SpatialZone) -> dict[str, object]:
    """Every field of ``zone`` as JSON values (floats kept exact: JSON numbers written by
    :func:`json.dumps` read back to the same double)."""
    iso = zone.isotropic_posture
    return {
        "kind": "spatial",
        "machine_name": zone.machine_name,
        "joint_limits": [list(p) for p in zone.joint_limits],
        "zone": [list(zone.zone.center), zone.zone.side],
        "verified": zone.verified,
        "explicit_limits": zone.explicit_limits,
        "workspace_box": [list(p) for p in zone.workspace_box],
        "workspace_volume": zone.workspace_volume,
        "inscribed_cube": [list(zone.inscribed_cube.center), zone.inscribed_cube.side],
        "inscribed_verified": zone.inscribed_verified,
        "lambda_inscribed": list(zone.lambda_inscribed),
        "lambda_workspace": list(zone.lambda_workspace),
        "lambda_inscribed_bounds": list(zone.lambda_inscribed_bounds),
        "isotropic_posture": None
        if iso is None
        else [list(iso.point), list(iso.joints), iso.amplification],
        "tolerance": zone.tolerance,
    }


def _triple(v: Any) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _pair(v: Any) -> tuple[float, float]:
    return (float(v[0]), float(v[1]))


def _box(v: Any) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    return (_pair(v[0]), _pair(v[1]), _pair(v[2]))


def spatial_zone_from_record(rec: dict[str, Any]) -> SpatialZone:
    """The inverse of :func:`spatial_zone_to_record`."""
    iso = rec["isotropic_posture"]
    return SpatialZone(
        machine_name=str(rec["machine_name"]),
        joint_limits=_box(rec["joint_limits"]),
        zone=Cube(_triple(rec["zone"][0]), float(rec["zone"][1])),
        verified=bool(rec["verified"]),
        explicit_limits=bool(rec["explicit_limits"]),
        workspace_box=_box(rec["workspace_box"]),
        workspace_volume=float(rec["workspace_volume"]),
        inscribed_cube=Cube(_triple(rec["inscribed_cube"][0]), float(rec["inscribed_cube"][1])),
        inscribed_verified=bool(rec["inscribed_verified"]),
        lambda_inscribed=_pair(rec["lambda_inscribed"]),
        lambda_workspace=_pair(rec["lambda_workspace"]),
        lambda_inscribed_bounds=_pair(rec["lambda_inscribed_bounds"]),
        isotropic_posture=None
        if iso is None
        else SpatialIsotropicPosture(_triple(iso[0]), _triple(iso[1]), float(iso[2])),
        tolerance=float(rec["tolerance"]),
    )

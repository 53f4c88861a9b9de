"""The spatial zone asks its mechanism only the protocol: a toy written in the tests
(:class:`~tests.support.spatial_toys.OrthoToy`, with none of the Orthoglide's code) runs
through :func:`pkmcheck.zone.spatial.mechanism_zone`, and its joint cube is checked
against a brute-force search on a grid of joints judged by the test's own rule."""

from __future__ import annotations

from functools import cache

import numpy as np
from scipy import ndimage

from pkmcheck.kinematics import preset
from pkmcheck.zone import spatial_zone
from pkmcheck.zone.spatial import SpatialZone, mechanism_zone
from tests.support.spatial_toys import OrthoToy

# The Orthoglide preset's geometry: rails along the axes through −L e_i, legs of length L,
# working modes +1, λ within [0.5, 2].
L = 310.5828541230249
TOY = OrthoToy(-L * np.eye(3), L, np.ones(3))
BOUNDS = (0.5, 2.0)


@cache
def toy_zone() -> SpatialZone:
    """The toy's zone, searched once, by the worker that runs these tests (some 5 s: at
    import, every worker paid it while collecting)."""
    return mechanism_zone(TOY, BOUNDS, None, "toy")


def _feasible(joints: np.ndarray) -> np.ndarray:
    """The test's own feasibility rule, ``(N,)``: the toy assembles the joints into a point
    whose inverse kinematics (working modes +1) gives them back, off the parallel
    singularity in the positive mode, with λ_1 > 0.5 and λ_3 < 2 (singular values of
    ``J⁻¹`` by numpy's SVD)."""
    points, assembled = TOY.forward_kinematics(joints)
    points = np.nan_to_num(points)
    back, reached = TOY.inverse_kinematics(points)
    same = np.all(np.abs(np.nan_to_num(back, nan=np.inf) - joints) < 1e-6, axis=1)
    post = TOY.postures(points)
    ok = assembled & reached & same & (post.parallel_measure > 0)
    sv = np.full((joints.shape[0], 3), np.nan)
    sv[ok] = np.linalg.svd(post.inverse_jacobian[ok], compute_uv=False)  # σ of J⁻¹
    with np.errstate(invalid="ignore"):
        result: np.ndarray = ok & (1.0 / sv[:, 0] > BOUNDS[0]) & (1.0 / sv[:, 2] < BOUNDS[1])
    return result


def test_the_toys_zone_is_verified_and_its_closed_form_points_hold() -> None:
    zone = toy_zone()
    assert zone.verified and zone.inscribed_verified
    # at P = 0 every leg lies along its rail (ρ = t − √L² = 0) and J = I: the isotropic
    # posture, λ = 1
    iso = zone.isotropic_posture
    assert iso is not None
    assert iso.point == (0.0, 0.0, 0.0) and iso.joints == (0.0, 0.0, 0.0)
    assert abs(iso.amplification - 1.0) < 1e-9
    # the toy is symmetric in its three legs: the cube's centre is on the diagonal
    assert np.ptp(zone.zone.center) < 0.01 * zone.zone.side


def test_the_toys_joint_cube_is_the_brute_force_largest() -> None:
    """Sound: 9³ joints of the cube are all feasible by the test's rule. Largest: on a
    41³ grid of joints around the cube (its side grown by 30 %), the largest cube of
    feasible nodes (repeated chessboard erosion) is the zone's within its tolerance and
    the grid's step; the faces of the cube 1 % larger hold infeasible joints."""
    zone = toy_zone()
    c, side = np.array(zone.zone.center), zone.zone.side
    s = np.linspace(-0.5, 0.5, 9) * side
    inner = np.stack([a.ravel() for a in np.meshgrid(s, s, s, indexing="ij")], axis=1) + c
    assert _feasible(inner).all()

    half = 0.65 * side
    axis = np.linspace(-half, half, 41)
    step = float(axis[1] - axis[0])
    grid = np.stack([a.ravel() for a in np.meshgrid(axis, axis, axis, indexing="ij")], axis=1)
    inside = _feasible(grid + c).reshape(41, 41, 41)
    assert not inside.all()  # the grid reaches past the feasible set
    k = 0
    eroded = inside
    while True:  # a node survives k erosions iff the cube of 2k steps around it is feasible
        nxt = ndimage.binary_erosion(eroded, structure=np.ones((3, 3, 3), bool))
        if not nxt.any():
            break
        eroded, k = nxt, k + 1
    brute = 2 * k * step
    assert brute <= side + zone.tolerance + 2 * step
    assert brute >= side - 2 * step
    # and finer where the grid is coarse: 1 % more about the same centre is not feasible
    t = np.linspace(-0.505, 0.505, 21) * side
    a, b = (x.ravel() for x in np.meshgrid(t, t, indexing="ij"))
    faces = [np.insert(np.stack([a, b], axis=1), j, sgn * 0.505 * side, axis=1)
             for j in range(3) for sgn in (-1.0, 1.0)]
    assert not _feasible(np.concatenate(faces) + c).all()


def test_the_toy_agrees_with_the_orthoglide_of_its_geometry() -> None:
    """Two independent mechanisms of one geometry (the toy's interval bounds are its own):
    the same cubes within the searches' tolerances."""
    zone = toy_zone()
    ortho = spatial_zone(preset("orthoglide"))
    tol = zone.tolerance + ortho.tolerance
    assert abs(zone.zone.side - ortho.zone.side) < tol
    assert np.abs(np.subtract(zone.zone.center, ortho.zone.center)).max() < tol
    assert abs(zone.inscribed_cube.side - ortho.inscribed_cube.side) < tol

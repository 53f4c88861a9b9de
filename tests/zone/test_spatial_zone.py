"""The Orthoglide's useful zone: the shipped cube is certified and 1 % more is not, the
inscribed cube likewise, the isotropic posture is the identity's, records round-trip."""

from __future__ import annotations

import numpy as np
import pytest

from pkmcheck.errors import MachineError
from pkmcheck.kinematics import preset
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.zone import _shipped_record, geometry_key, spatial_zone, useful_zone
from pkmcheck.zone.spatial import (
    Cube,
    _certify_inscribed,
    _certify_zone,
    _face_unit,
    _limits_margin,
    spatial_zone_from_record,
    spatial_zone_to_record,
)

MACHINE = preset("orthoglide")
KIN = OrthoglideMechanism.from_description(MACHINE)
BOUNDS = (0.5, 2.0)
ZONE = spatial_zone(MACHINE)


def _cube_limits(cube: Cube) -> np.ndarray:
    return np.stack([np.array(cube.lower), np.array(cube.upper)], axis=1)


def _surface(cube: Cube) -> np.ndarray:
    """41 × 41 samples of each face of the cube."""
    return np.array(cube.center) + 0.5 * cube.side * _face_unit(41)


def test_the_shipped_zone_is_the_presets() -> None:
    assert _shipped_record(geometry_key(MACHINE)) is not None, (
        "regenerate with python scripts/gen_zone_presets.py"
    )
    assert ZONE.verified and ZONE.inscribed_verified and not ZONE.explicit_limits
    assert spatial_zone_to_record(spatial_zone_from_record(spatial_zone_to_record(ZONE))) == (
        spatial_zone_to_record(ZONE)
    )


def test_the_joint_cube_is_certified_and_one_percent_more_is_not() -> None:
    """Certified: every point whose joints lie in the cube is feasible (interval bounds
    over a paving). Largest: the cube 1 % larger (same centre) holds infeasible joints."""
    assert _certify_zone(KIN, _cube_limits(ZONE.zone), BOUNDS)
    bigger = Cube(ZONE.zone.center, 1.01 * ZONE.zone.side)
    margins = KIN.feasibility_margin(_surface(bigger), BOUNDS)
    assert margins.min() < 0
    assert not _certify_zone(KIN, _cube_limits(bigger), BOUNDS)
    # the preset is symmetric in its three legs: the cube's centre is on the diagonal
    c = np.array(ZONE.zone.center)
    assert np.ptp(c) < 0.02 * ZONE.zone.side
    assert ZONE.tolerance < 0.01 * ZONE.zone.side


def test_the_inscribed_cube_is_certified_and_one_percent_more_is_not() -> None:
    limits = np.array(ZONE.joint_limits)
    paving = _certify_inscribed(KIN, limits, ZONE.inscribed_cube)
    assert paving.proven
    bigger = Cube(ZONE.inscribed_cube.center, 1.01 * ZONE.inscribed_cube.side)
    assert _limits_margin(KIN, limits)(_surface(bigger)).min() < 0
    # its λ range: sampled inside the certified bounds, which hold the bounds' λ
    lo, hi = ZONE.lambda_inscribed
    blo, bhi = ZONE.lambda_inscribed_bounds
    assert blo <= lo < hi <= bhi
    assert BOUNDS[0] < lo and hi < BOUNDS[1]
    # ... and it lies in the useful workspace's box
    box = np.array(ZONE.workspace_box)
    assert np.all(np.array(ZONE.inscribed_cube.lower) >= box[:, 0] - 1.0)
    assert np.all(np.array(ZONE.inscribed_cube.upper) <= box[:, 1] + 1.0)


def test_the_isotropic_posture_is_at_the_origin() -> None:
    iso = ZONE.isotropic_posture
    assert iso is not None
    np.testing.assert_allclose(iso.point, 0.0, atol=1e-6)
    np.testing.assert_allclose(iso.joints, 0.0, atol=1e-6)
    assert iso.amplification == pytest.approx(1.0, abs=1e-9)


def test_explicit_limits_are_certified_or_refused() -> None:
    """The joints' box of the prescribed 200 mm cube, [s1, ρ(Q2)]³, is not feasible as a
    joint box: its corner ρ = s1 (1, 1, 1) lies beyond the parallel singularity of the
    diagonal (ρ = L(1 − 1/√6 − √(2/3)) = −69.7 mm, the legs coplanar), where the
    machine does not assemble in its mode."""
    lo, top = -73.20508076, 183.78793488
    wide = np.array([[lo, top]] * 3)
    assert KIN.feasibility_margin(np.array([[lo, lo, lo]]), BOUNDS)[0] == -1.0
    assert KIN.feasibility_margin(np.array([[-69.0] * 3]), BOUNDS)[0] < 0  # λ_3 past 2
    assert not _certify_zone(KIN, wide, BOUNDS)


def test_the_papers_cube_is_the_workspace_of_its_joint_travel() -> None:
    """Given the design's joint travel [s1, ρ(Q2)]³ as limits, the prescribed cube (side
    200 mm, diagonal from Q1 = s1(1, 1, 1) to Q2 = s2(1, 1, 1)) lies in the points those
    joints reach in the machine's mode, and touches its edge: 1 % more does not."""
    length = float(KIN.leg_lengths[0])
    s1, s2 = -length / (3 * np.sqrt(2)), length / np.sqrt(6)
    top = s2 + length - np.sqrt(length**2 - 2 * s2**2)
    travel = np.array([[s1, top]] * 3)
    centre = (0.5 * (s1 + s2),) * 3
    assert _certify_inscribed(KIN, travel, Cube(centre, 0.998 * (s2 - s1))).proven
    bigger = Cube(centre, 1.01 * (s2 - s1))
    assert _limits_margin(KIN, travel)(_surface(bigger)).min() < 0


def test_the_planar_zone_refuses_a_spatial_machine() -> None:
    with pytest.raises(MachineError) as info:
        useful_zone(MACHINE)
    assert info.value.field == "morphology"
    assert "cube" in info.value.detail


def test_face_samples_cover_the_cube_surface() -> None:
    unit = _face_unit()
    assert np.all(np.max(np.abs(unit), axis=1) == 1.0)
    assert {tuple(p) for p in unit} >= {(1.0, 1.0, 1.0), (-1.0, -1.0, -1.0), (1.0, -1.0, 0.0)}

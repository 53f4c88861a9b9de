"""The shipped zones of the presets (kinematics/presets/NAME.zone.json) are what the
computation gives."""

from __future__ import annotations

import numpy as np
import pytest

from pkmcheck.kinematics import preset
from pkmcheck.zone import (
    _precomputed,
    compute_useful_zone,
    geometry_key,
    useful_zone,
    zone_from_record,
    zone_to_record,
)


@pytest.mark.parametrize("name", ["isotropic", "biglide", "ppp"])
def test_shipped_zone_matches_a_recomputation(name: str) -> None:
    key = geometry_key(preset(name))
    shipped = _precomputed(key)
    assert shipped is not None, "regenerate with python scripts/gen_zone_presets.py"
    fresh = compute_useful_zone(key)
    tol = max(fresh.tolerance, 1e-9)  # the stated tolerance on the zone's side, mm
    assert shipped.verified == fresh.verified and shipped.explicit_limits == fresh.explicit_limits
    np.testing.assert_allclose(shipped.joint_limits, fresh.joint_limits, rtol=0, atol=tol)
    assert shipped.zone.side == pytest.approx(fresh.zone.side, abs=tol)
    np.testing.assert_allclose(shipped.zone.center, fresh.zone.center, rtol=0, atol=tol)
    np.testing.assert_allclose(
        shipped.inscribed_square.center, fresh.inscribed_square.center, rtol=0, atol=1e-6
    )
    assert shipped.inscribed_square.side == pytest.approx(fresh.inscribed_square.side, abs=1e-6)
    assert shipped.workspace_area == pytest.approx(fresh.workspace_area, rel=1e-9)
    np.testing.assert_allclose(shipped.boundary, fresh.boundary, rtol=0, atol=1e-6)
    np.testing.assert_allclose(shipped.lambda_inscribed, fresh.lambda_inscribed, atol=1e-9)
    np.testing.assert_allclose(shipped.lambda_workspace, fresh.lambda_workspace, atol=1e-9)
    assert (shipped.isotropic_posture is None) == (fresh.isotropic_posture is None)
    if fresh.isotropic_posture is not None and shipped.isotropic_posture is not None:
        np.testing.assert_allclose(
            shipped.isotropic_posture.joints, fresh.isotropic_posture.joints, atol=1e-6
        )
    assert zone_to_record(zone_from_record(zone_to_record(fresh))) == zone_to_record(fresh)


def test_other_geometries_are_computed() -> None:
    """A changed geometry (or name) misses the table: its zone is computed, not shipped."""
    moved = preset("isotropic").model_copy(update={"lambda_bounds": (0.34, 3.0)})
    assert _precomputed(geometry_key(moved)) is None
    renamed = preset("biglide").model_copy(update={"name": "my-biglide"})
    assert _precomputed(geometry_key(renamed)) is None
    zone = useful_zone(moved)
    assert zone.verified
    assert zone.zone.side < useful_zone(preset("isotropic")).zone.side

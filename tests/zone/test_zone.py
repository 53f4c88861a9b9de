"""The useful zone: verified by dense sampling, its image contains the inscribed square."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.kinematics import machine_from_mapping, preset
from pkmcheck.mechanisms import kinematics_for
from pkmcheck.zone import feasibility_margin, resolve_machine, useful_zone


def _dense_square(lo: tuple[float, float], hi: tuple[float, float], n: int) -> np.ndarray:
    g1, g2 = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
    grid = np.stack([g1.ravel(), g2.ravel()], axis=1)
    t = np.linspace(0, 1, 20 * n)[:, None]
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    edges = [corners[k] + t * (corners[(k + 1) % 4] - corners[k]) for k in range(4)]
    return np.concatenate([grid, *edges])


@pytest.mark.parametrize("name", ["isotropic", "biglide"])
def test_zone_verified_by_dense_sampling(name: str) -> None:
    machine = preset(name)
    zone = useful_zone(machine)
    assert zone.verified
    (lo1, hi1), (lo2, hi2) = zone.joint_limits
    assert hi1 - lo1 == pytest.approx(hi2 - lo2)  # a square
    samples = _dense_square((lo1, lo2), (hi1, hi2), 700)  # 490k interior + boundary
    margin = feasibility_margin(machine, samples)
    assert margin.min() > 0


@pytest.mark.parametrize("name", ["isotropic", "biglide"])
def test_zone_is_as_large_as_the_feasible_set_allows(name: str) -> None:
    """Growing the square by 0.1 % of its side on every side leaves the feasible set
    for every centre near the found one (the zone is maximal to the stated tolerance)."""
    machine = preset(name)
    zone = useful_zone(machine)
    side = zone.zone.side
    assert zone.tolerance <= 0.001 * side
    grown = side * 1.002
    rng = np.random.default_rng(1)
    centres = np.asarray(zone.zone.center) + rng.uniform(-0.002 * side, 0.002 * side, (30, 2))
    for c in centres:
        lo = c - grown / 2
        hi = c + grown / 2
        assert feasibility_margin(machine, _dense_square(tuple(lo), tuple(hi), 200)).min() <= 0


@pytest.mark.parametrize("name", ["isotropic", "biglide"])
def test_inscribed_square_maps_into_the_zone(name: str) -> None:
    machine = preset(name)
    zone = useful_zone(machine)
    kin = kinematics_for(machine)
    sq = zone.inscribed_square
    pts = _dense_square(sq.lower, sq.upper, 400)
    joints, reachable = kin.inverse_kinematics(pts)
    assert reachable.all()
    (lo1, hi1), (lo2, hi2) = zone.joint_limits
    assert (joints[:, 0] >= lo1).all() and (joints[:, 0] <= hi1).all()
    assert (joints[:, 1] >= lo2).all() and (joints[:, 1] <= hi2).all()
    lam = kin.postures(pts).amplification_factors
    assert lam[:, 0].min() >= zone.lambda_inscribed[0] - 1e-3
    assert lam[:, 1].max() <= zone.lambda_inscribed[1] + 1e-3
    # the workspace boundary is the image of the zone's boundary: it closes and encloses
    # more than the inscribed square
    assert np.allclose(zone.boundary[0], zone.boundary[-1])
    assert zone.workspace_area > sq.area


def test_isotropic_design_figures() -> None:
    zone = useful_zone(preset("isotropic"))
    iso = zone.isotropic_posture
    assert iso is not None
    assert iso.point == pytest.approx((400.0, 0.0), abs=1e-6)  # P* = (M, 0)
    assert iso.joints == pytest.approx((0.0, 0.0), abs=1e-6)  # ρ = M − L
    assert iso.amplification == pytest.approx(1.0)
    # λ over the useful workspace reaches the bounds (the zone touches them) and stays in
    lo, hi = zone.lambda_workspace
    assert 1 / 3 < lo < 0.36 and 2.9 < hi < 3.0
    big = useful_zone(preset("biglide"))
    assert big.isotropic_posture is not None
    assert big.isotropic_posture.amplification == pytest.approx(1 / math.sqrt(2))
    # the comparison of the paper: the isotropic table is many times the biglide's
    ratio = zone.inscribed_square.area / big.inscribed_square.area
    assert 5 < ratio < 15


def test_ppp_zone_is_its_limits() -> None:
    zone = useful_zone(preset("ppp"))
    assert zone.joint_limits == ((-200.0, 200.0), (-200.0, 200.0))
    assert zone.inscribed_square.side == 400.0
    assert zone.workspace_area == 160000.0
    assert zone.lambda_workspace == (1.0, 1.0)


def test_explicit_limits_checked_against_the_feasible_set() -> None:
    data = preset("isotropic").model_dump(mode="json")
    inside = dict(data, name="inside", joint_limits=[[-100, 100], [0, 200]])
    outside = dict(data, name="outside", joint_limits=[[-350, 350], [-300, 500]])
    z_in = useful_zone(machine_from_mapping(inside))
    z_out = useful_zone(machine_from_mapping(outside))
    assert z_in.verified and z_in.explicit_limits and z_in.infeasible_joints.shape == (0, 2)
    assert not z_out.verified and z_out.infeasible_joints.shape[0] > 0
    # every reported infeasible sample really violates a bound
    assert feasibility_margin(machine_from_mapping(outside), z_out.infeasible_joints).max() <= 0


def test_resolve_machine_fills_limits_and_table_origin() -> None:
    resolved = resolve_machine(preset("isotropic"))
    zone = useful_zone(preset("isotropic"))
    assert resolved.joint_limits == zone.joint_limits
    assert resolved.table_origin == zone.inscribed_square.center


def test_zone_json_shape() -> None:
    d = useful_zone(preset("biglide")).to_json_dict()
    assert list(d) == [
        "machine",
        "joint_limits",
        "useful_zone",
        "useful_workspace",
        "inscribed_square",
        "lambda_range",
        "isotropic_posture",
    ]
    assert list(d["joint_limits"]) == ["rho1", "rho2", "rho3"]  # type: ignore[call-overload]
    json.dumps(d)


@pytest.mark.parametrize("width", [1e-3, 1e-2])
def test_narrow_joint_limits_need_little_memory(width: float) -> None:
    # The grids follow the mechanism, not the limits: a sliver of a workspace once asked
    # for a 22001 × 17601 grid (2.9 GiB).
    import tracemalloc

    data = json.loads(
        (Path(__file__).resolve().parents[2] / "samples" / "wide-limits.json").read_text()
    )
    data["joint_limits"] = [[-350, 350], [0, width]]
    machine = machine_from_mapping(data, name="narrow")
    tracemalloc.start()
    try:
        zone = useful_zone(machine)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert zone.joint_limits == ((-350, 350), (0, width))
    assert peak < 400 * 2**20

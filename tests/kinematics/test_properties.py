"""Properties of the 2-PRR kinematics on random custom machines (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.kinematics import machine_from_mapping
from pkmcheck.mechanisms import Prr2Mechanism, kinematics_for

coord = st.floats(-500, 500)
angle = st.floats(-180, 180)
length = st.floats(50, 800)
mode = st.sampled_from([-1, 1])


@st.composite
def machines(draw: st.DrawFn) -> Prr2Mechanism:
    legs = [
        {
            "rail_origin": [draw(coord), draw(coord)],
            "rail_angle_deg": draw(angle),
            "length": draw(length),
            "working_mode": draw(mode),
        }
        for _ in range(2)
    ]
    machine = machine_from_mapping({"name": "random", "legs": legs, "assembly_mode": draw(mode)})
    kin = kinematics_for(machine)
    assert isinstance(kin, Prr2Mechanism)
    return kin


@settings(max_examples=60, deadline=None)
@given(kin=machines(), seed=st.integers(0, 2**32 - 1))
def test_ik_fk_round_trip_in_the_machine_modes(kin: Prr2Mechanism, seed: int) -> None:
    rng = np.random.default_rng(seed)
    centre = kin.rail_origins.mean(axis=0)
    points = centre + rng.uniform(-800, 800, size=(4000, 2))
    post = kin.postures(points)
    # Points reachable by both legs, in the machine's assembly mode, away from singularities
    usable = (
        post.reachable
        & (np.sign(post.normalized_det_a) == kin.assembly_mode)
        & (np.abs(post.normalized_det_a) > 1e-3)
        & (np.abs(post.leg_rail_cosines).min(axis=1) > 1e-3)
    )
    # the working modes are the machine's by construction of IK
    signs = np.sign(post.leg_rail_cosines[usable])
    assert (signs == kin.working_modes).all()
    back, assembled = kin.forward_kinematics(post.joints[usable])
    assert assembled.all()
    np.testing.assert_allclose(back, points[usable], atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(kin=machines(), seed=st.integers(0, 2**32 - 1))
def test_lambda_are_reciprocal_singular_values_of_the_inverse_jacobian(
    kin: Prr2Mechanism, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    points = kin.rail_origins.mean(axis=0) + rng.uniform(-600, 600, size=(500, 2))
    post = kin.postures(points)
    ok = post.reachable & (np.abs(post.normalized_det_a) > 1e-3)
    ok &= np.abs(post.leg_rail_cosines).min(axis=1) > 1e-3
    if not ok.any():
        return
    sv = np.sort(np.linalg.svd(post.inverse_jacobian[ok], compute_uv=False), axis=1)
    np.testing.assert_allclose(post.amplification_factors[ok], 1.0 / sv[:, ::-1], rtol=1e-8)
    # unit joint speeds give tool speeds between λ1 and λ2
    j = np.linalg.inv(post.inverse_jacobian[ok])
    theta = rng.uniform(0, 2 * np.pi, size=ok.sum())
    rho_dot = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    speed = np.linalg.norm(np.einsum("nij,nj->ni", j, rho_dot), axis=1)
    lam = post.amplification_factors[ok]
    assert (speed >= lam[:, 0] * (1 - 1e-9)).all()
    assert (speed <= lam[:, 1] * (1 + 1e-9)).all()

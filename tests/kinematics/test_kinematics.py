"""Kinematics of the presets against the paper's closed forms, round trips and FD Jacobians."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.kinematics import condition_number, preset, singular_values_2x2
from pkmcheck.mechanisms import (
    PppMechanism,
    Prr2Mechanism,
    condition_numbers,
    jacobian,
    kinematics_for,
)
from pkmcheck.zone import useful_zone

M = L = 400.0


def _prr2(name: str) -> Prr2Mechanism:
    kin = kinematics_for(preset(name))
    assert isinstance(kin, Prr2Mechanism)
    return kin


def test_isotropic_posture_is_identity() -> None:
    kin = _prr2("isotropic")
    post = kin.postures([[M, 0.0]])
    np.testing.assert_allclose(post.joints, [[M - L, M - L]], atol=1e-12)
    np.testing.assert_allclose(jacobian(post)[0], np.eye(2), atol=1e-12)
    np.testing.assert_allclose(post.inverse_jacobian[0], np.eye(2), atol=1e-12)
    np.testing.assert_allclose(post.amplification_factors, [[1.0, 1.0]], atol=1e-12)
    kappas = condition_numbers(kin, [[M, 0.0]])
    for name in ("A", "B", "J"):
        assert kappas[name][0] == pytest.approx(1.0, abs=1e-12)
    assert post.normalized_det_a[0] == pytest.approx(1.0)  # legs perpendicular, τ = +1


def test_biglide_45_135_posture() -> None:
    kin = _prr2("biglide")
    # Legs at 45° and 135° meet above the middle of AB at height L/√2.
    p = np.array([[M * math.sqrt(2) / 2, L / math.sqrt(2)]])
    post = kin.postures(p)
    np.testing.assert_allclose(post.amplification_factors, [[1 / math.sqrt(2)] * 2], rtol=1e-12)
    # J⁻¹ rows v_i/(u_i·v_i) = (1, 1) and (1, −1) by hand.
    np.testing.assert_allclose(post.inverse_jacobian[0], [[1.0, 1.0], [1.0, -1.0]], atol=1e-12)
    np.testing.assert_allclose(post.leg_rail_cosines, [[math.sqrt(0.5), -math.sqrt(0.5)]])


def test_singular_values_closed_form_matches_svd() -> None:
    rng = np.random.default_rng(7)
    mats = rng.normal(size=(2000, 2, 2)) * rng.uniform(1e-3, 1e3, size=(2000, 1, 1))
    mats[0] = [[1.0, 2.0], [2.0, 4.0]]  # singular
    ours = singular_values_2x2(mats)
    ref = np.sort(np.linalg.svd(mats, compute_uv=False), axis=1)
    np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-12 * np.abs(mats).max())


def _random_feasible_points(kin: Prr2Mechanism, name: str, n: int, seed: int) -> np.ndarray:
    zone = useful_zone(preset(name))
    (lo1, hi1), (lo2, hi2) = zone.joint_limits
    rng = np.random.default_rng(seed)
    joints = np.stack([rng.uniform(lo1, hi1, n), rng.uniform(lo2, hi2, n)], axis=1)
    return joints


@pytest.mark.parametrize("name", ["isotropic", "biglide"])
def test_round_trips(name: str) -> None:
    kin = _prr2(name)
    joints = _random_feasible_points(kin, name, 5000, seed=11)
    points, assembled = kin.forward_kinematics(joints)
    assert assembled.all()
    back, reachable = kin.inverse_kinematics(points)
    assert reachable.all()
    np.testing.assert_allclose(back, joints, atol=1e-9)
    again, _ = kin.forward_kinematics(back)
    np.testing.assert_allclose(again, points, atol=1e-9)


@pytest.mark.parametrize("name", ["isotropic", "biglide"])
def test_inverse_jacobian_against_finite_differences(name: str) -> None:
    kin = _prr2(name)
    points, _ = kin.forward_kinematics(_random_feasible_points(kin, name, 500, seed=3))
    h = 1e-5
    fd = np.empty((points.shape[0], 2, 2))
    for axis in range(2):
        step = np.zeros(2)
        step[axis] = h
        plus, _ = kin.inverse_kinematics(points + step)
        minus, _ = kin.inverse_kinematics(points - step)
        fd[:, :, axis] = (plus - minus) / (2 * h)
    np.testing.assert_allclose(kin.postures(points).inverse_jacobian, fd, rtol=1e-6, atol=1e-6)


@settings(max_examples=200, deadline=None)
@given(
    theta1=st.floats(-math.pi, math.pi),
    delta=st.floats(0.05, 2 * math.pi - 0.05),
)
def test_kappa_a_closed_form(theta1: float, delta: float) -> None:
    """κ(A) = max(|tan(Δ/2)|, |cot(Δ/2)|) for legs at θ1 and θ2 = θ1 + Δ (DESIGN §1)."""
    theta2 = theta1 + delta
    a = L * np.array([[[math.cos(theta1), math.sin(theta1)], [math.cos(theta2), math.sin(theta2)]]])
    expected = max(abs(math.tan(delta / 2)), abs(1 / math.tan(delta / 2)))
    assert condition_number(a)[0] == pytest.approx(expected, rel=1e-8)


def test_kappa_a_through_the_machine() -> None:
    kin = _prr2("isotropic")
    points, _ = kin.forward_kinematics(_random_feasible_points(kin, "isotropic", 300, seed=5))
    v = kin.leg_vectors(points)
    theta = np.arctan2(v[:, :, 1], v[:, :, 0])
    delta = theta[:, 1] - theta[:, 0]
    expected = np.maximum(np.abs(np.tan(delta / 2)), np.abs(1 / np.tan(delta / 2)))
    np.testing.assert_allclose(condition_numbers(kin, points)["A"], expected, rtol=1e-9)


def test_parallel_singularity_detected() -> None:
    """Legs aligned (C1, C2, P collinear): det A → 0 and λ2 → ∞."""
    kin = _prr2("isotropic")
    # ρ1 = 0 puts C1 at the origin; choose P on the line C1-C2 at distance L from both.
    c1 = np.array([0.0, 0.0])
    # C2 = (M, −M + ρ2); |C2 − C1| = 2L makes P the midpoint, legs aligned.
    rho2 = M - math.sqrt((2 * L) ** 2 - M**2)
    c2 = np.array([M, -M + rho2])
    p_sing = (c1 + c2) / 2
    direction = np.array([-(c2 - c1)[1], (c2 - c1)[0]]) / np.linalg.norm(c2 - c1)
    dets = []
    lam2 = []
    for eps in (1e-1, 1e-3, 1e-5):
        post = kin.postures([p_sing + eps * direction])
        dets.append(abs(post.normalized_det_a[0]))
        lam2.append(post.amplification_factors[0, 1])
    assert dets[0] > dets[1] > dets[2]
    assert dets[2] < 1e-3
    assert lam2[2] > 100


def test_serial_singularity_detected() -> None:
    """Leg 1 perpendicular to its rail: u1·v1 → 0 and λ1 → 0."""
    kin = _prr2("isotropic")
    # n = L exactly: the leg stands perpendicular to rail 1 (the x axis).
    p = np.array([[300.0, L * (1 - 1e-10)]])
    post = kin.postures(p)
    assert abs(post.leg_rail_cosines[0, 0]) < 1e-4
    assert post.amplification_factors[0, 0] < 1e-3
    assert not kin.postures([[300.0, L * 1.001]]).reachable[0]


def test_ppp_is_trivial() -> None:
    kin = kinematics_for(preset("ppp"))
    assert isinstance(kin, PppMechanism)
    pts = np.array([[1.0, 2.0], [-150.0, 30.0]])
    joints, ok = kin.inverse_kinematics(pts)
    np.testing.assert_array_equal(joints, pts)
    assert ok.all()
    post = kin.postures(pts)
    np.testing.assert_array_equal(post.amplification_factors, np.ones((2, 2)))
    np.testing.assert_array_equal(post.inverse_jacobian, np.broadcast_to(np.eye(2), (2, 2, 2)))

"""The Orthoglide mechanism against the design paper's numbers, closed forms on its
diagonal, round trips, finite differences and brute-force sampling of its enclosures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.kinematics import machine_from_mapping, preset
from pkmcheck.mechanisms import orthoglide
from pkmcheck.mechanisms.orthoglide import (
    SV_SLACK,
    OrthoglideMechanism,
    singular_value_brackets,
    singular_values,
)
from pkmcheck.mechanisms.spatial import SpatialMechanism, is_spatial
from tests.support.references import require

PRESET = OrthoglideMechanism.from_description(preset("orthoglide"))
L = float(PRESET.leg_lengths[0])
#: The ends of the prescribed cube's diagonal (the paper's Q1 and Q2), where the design
#: reaches its bounds: on the diagonal P = s(1, 1, 1), J⁻¹ = I + q(11ᵀ − I) with
#: q = s / √(L² − 2s²), eigenvalues 1 + 2q and 1 − q (twice); λ_3 = 2 at q = −1/4
#: (s = −L/(3√2)) and λ_1 = 1/2, λ_3 = 2 at q = 1/2 (s = L/√6).
S1, S2 = -L / (3.0 * math.sqrt(2.0)), L / math.sqrt(6.0)

#: An oblique machine: rails neither along the axes nor orthogonal, mixed modes.
OBLIQUE = machine_from_mapping(
    {
        "name": "oblique",
        "morphology": "orthoglide",
        "legs": [
            {"rail_origin": [-300, 20, -10], "rail_direction": [1, 0.2, 0.1], "length": 320},
            {"rail_origin": [10, -280, 30], "rail_direction": [-0.1, 1, 0.3],
             "length": 300, "working_mode": 1},
            {"rail_origin": [25, 5, 330], "rail_direction": [0.2, -0.1, -1],
             "length": 340, "working_mode": 1},
        ],
        "lambda_bounds": [0.3, 3.0],
    }
)
OBLIQUE_MECH = OrthoglideMechanism.from_description(OBLIQUE)
SLACK = 1e-9


def test_it_is_a_spatial_mechanism() -> None:
    assert isinstance(PRESET, SpatialMechanism)
    assert is_spatial(PRESET) and PRESET.dof == 3 and PRESET.morphology == "orthoglide"


def test_the_design_papers_leg_length_and_cube() -> None:
    """Wenger & Chablat's prototype: a 200 mm cube whose diagonal ends Q1, Q2 reach the
    bounds 1/2 and 2 gives L = 200 / (1/√6 + 1/(3√2)) = 310.58 mm."""
    assert pytest.approx(310.58, abs=5e-3) == L
    assert pytest.approx(200.0, abs=1e-9) == S2 - S1
    lam = PRESET.postures(np.array([[S1] * 3, [S2] * 3])).amplification_factors
    np.testing.assert_allclose(lam[0], [0.8, 0.8, 2.0], rtol=1e-12)
    np.testing.assert_allclose(lam[1], [0.5, 2.0, 2.0], rtol=1e-12)
    # ... and the whole cube keeps them within the bounds, reached at those vertices only
    g = np.linspace(S1, S2, 21)
    pts = np.stack([a.ravel() for a in np.meshgrid(g, g, g, indexing="ij")], axis=1)
    lam = PRESET.postures(pts).amplification_factors
    assert lam[:, 0].min() >= 0.5 - 1e-12 and lam[:, 2].max() <= 2.0 + 1e-12
    # the joints' travel over the cube: ρ_1 = x + L − √(L² − y² − z²) ≥ x, so from s1
    # (at y = z = 0) to s2 + L − √(L² − 2 s2²) at Q2: 256.99 mm
    joints, ok = PRESET.inverse_kinematics(pts)
    assert ok.all()
    top = S2 + L - math.sqrt(L * L - 2 * S2 * S2)
    assert joints.min() >= S1 and joints.max() == pytest.approx(top, abs=1e-9)
    low = PRESET.inverse_kinematics(np.array([[S1, 0.0, 0.0]]))[0][0, 0]
    assert low == pytest.approx(S1, abs=1e-9)
    assert top - S1 == pytest.approx(256.99, abs=5e-3)


def test_isotropic_posture_is_the_identity() -> None:
    post = PRESET.postures(np.zeros((1, 3)))
    np.testing.assert_allclose(post.joints, 0.0, atol=1e-12)
    np.testing.assert_allclose(post.inverse_jacobian[0], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(post.amplification_factors, 1.0, rtol=1e-15)
    np.testing.assert_allclose(post.serial_measures, 1.0)
    assert post.parallel_measure[0] == pytest.approx(1.0)
    np.testing.assert_allclose(PRESET.parallel_jacobian(np.zeros((1, 3)))[0], L * np.eye(3))
    np.testing.assert_allclose(PRESET.serial_jacobian(np.zeros((1, 3)))[0], L * np.eye(3))


def test_singularities_where_the_legs_say() -> None:
    """Parallel: on the diagonal det A = (r − s)²(r + 2s), zero where the legs are
    parallel (r = s: s = L/√3) or coplanar (r = −2s: s = −L/√6). Serial: a leg
    perpendicular to its rail, at distance L from it (leg 1 where y² + z² = L²)."""
    par = PRESET.postures(np.array([[L / math.sqrt(3)] * 3, [-L / math.sqrt(6)] * 3]))
    np.testing.assert_allclose(par.parallel_measure, 0.0, atol=1e-12)
    assert np.all(par.amplification_factors[:, 2] > 1e6)
    edge = np.array([[0.0, 0.6 * L, 0.8 * L]]) * (1.0 - 1e-12)  # inside by rounding's width
    serial = PRESET.postures(edge)
    assert serial.reachable[0]
    assert serial.serial_measures[0, 0] == pytest.approx(0.0, abs=1e-5)
    np.testing.assert_allclose(serial.serial_measures[0, 1:], [0.6, 0.8], rtol=1e-9)
    assert not PRESET.postures(np.array([[0.0, 0.6 * L, 0.8 * L + 1e-6]])).reachable[0]


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-60.0, 150.0), y=st.floats(-60.0, 150.0), z=st.floats(-60.0, 150.0),
    oblique=st.booleans(),
)
def test_forward_inverts_inverse(x: float, y: float, z: float, oblique: bool) -> None:
    mech = OBLIQUE_MECH if oblique else PRESET
    p = np.array([[x, y, z]])
    post = mech.postures(p)
    if not (post.reachable[0] and post.parallel_measure[0] > 1e-3):
        return  # FK returns the point of the machine's assembly mode only
    back, ok = mech.forward_kinematics(post.joints)
    assert ok[0]
    np.testing.assert_allclose(back, p, atol=1e-8)
    joints, _ = mech.inverse_kinematics(back)
    np.testing.assert_allclose(joints, post.joints, atol=1e-8)
    # the velocity equation A Ṗ = B ρ̇: J⁻¹ = B⁻¹A
    a, b = mech.parallel_jacobian(p)[0], mech.serial_jacobian(p)[0]
    np.testing.assert_allclose(post.inverse_jacobian[0], np.linalg.solve(b, a), atol=1e-12)
    lam = np.sort(1.0 / np.linalg.svd(post.inverse_jacobian[0], compute_uv=False))
    np.testing.assert_allclose(post.amplification_factors[0], lam, rtol=1e-12)


def test_the_other_assembly_mode_is_the_mirror_in_the_sliders_plane() -> None:
    rho = np.array([[10.0, -20.0, 30.0]])
    mirrored = OrthoglideMechanism(
        PRESET.rail_origins, PRESET.rail_directions, PRESET.leg_lengths,
        PRESET.working_modes, -1,
    )
    p, _ = PRESET.forward_kinematics(rho)
    q, ok = mirrored.forward_kinematics(rho)
    assert ok[0]
    c = PRESET.slider_positions(rho)[0]
    normal = np.cross(c[1] - c[0], c[2] - c[0])
    normal /= np.linalg.norm(normal)
    assert np.dot(p[0] - c[0], normal) == pytest.approx(-np.dot(q[0] - c[0], normal))
    np.testing.assert_allclose(np.linalg.norm(q[0] - c, axis=1), L, rtol=1e-12)
    assert mirrored.postures(q).parallel_measure[0] > 0  # positive in its own mode


def test_joint_rates_are_the_derivatives_of_the_joints() -> None:
    """ρ̇ and ρ̈ of a point moving along P(t) = P0 + V t + A t²/2, by central differences."""
    p0 = np.array([[12.0, -30.0, 40.0], [60.0, 20.0, -25.0]])
    vel = np.array([[300.0, -100.0, 200.0], [-50.0, 80.0, 120.0]])
    acc = np.array([[50.0, 20.0, -100.0], [10.0, -30.0, 40.0]])
    for mech in (PRESET, OBLIQUE_MECH):
        rates, accels = mech.joint_rates(p0, vel, acc)
        h = 1e-4

        def rho(t: float, mech: OrthoglideMechanism = mech) -> np.ndarray:
            return mech.inverse_kinematics(p0 + vel * t + 0.5 * acc * t * t)[0]

        np.testing.assert_allclose(rates, (rho(h) - rho(-h)) / (2 * h), rtol=1e-7)
        np.testing.assert_allclose(
            accels, (rho(h) - 2 * rho(0.0) + rho(-h)) / (h * h), rtol=1e-4, atol=1e-3
        )


@pytest.fixture(params=["compiled", "lapack"])
def svd_path(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Each path of :func:`singular_values`: the compiled Jacobi iteration (where it is
    built: CI builds it) and LAPACK's SVD."""
    if request.param == "lapack":
        monkeypatch.setattr(orthoglide, "compiled", None)
    else:
        require(orthoglide.compiled is not None, "the compiled Orthoglide module",
                "built by pip install where a C compiler and Python's headers are")
    return str(request.param)


def test_singular_values_are_lapacks(svd_path: str) -> None:
    """Random matrices, the Orthoglide's J⁻¹ a hair from its isotropic posture (three equal
    singular values), a rank-deficient one, diag(3, 2, 1) rotated; NaN and ∞ rows; none."""
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    m = np.concatenate([
        rng.normal(size=(500, 3, 3)),
        _posture_matrices((0.0, 0.0, 0.0), 1e-6, False, 4),
        np.stack([np.diag([2.0, 1.0, 0.0]), q @ np.diag([3.0, 2.0, 1.0]) @ q.T]),
    ])
    m[0, 1, 2], m[1, 0, 0] = np.nan, -np.inf
    sv = singular_values(m)
    finite = m[2:]
    want = np.linalg.svd(finite, compute_uv=False)
    # a few units of 2⁻⁵³ of the Frobenius norm, either way (20 of them allowed)
    fro = np.linalg.norm(finite, axis=(1, 2))[:, None]
    assert np.all(np.abs(sv[2:] - want) <= 20 * 2.0**-53 * fro)
    assert np.all(np.diff(sv[2:], axis=1) <= 0.0)  # descending
    np.testing.assert_allclose(sv[-2:], [[2.0, 1.0, 0.0], [3.0, 2.0, 1.0]], atol=1e-15)
    assert np.isnan(sv[:2]).all()
    assert singular_values(np.empty((0, 3, 3))).shape == (0, 3)


def _posture_matrices(c: tuple[float, float, float], w: float, oblique: bool,
                      seed: int) -> np.ndarray:
    """``J⁻¹`` at random reachable points of a box, and at points a hair apart from
    the isotropic posture (three equal singular values: the closed form's worst case)."""
    mech = OBLIQUE_MECH if oblique else PRESET
    rng = np.random.default_rng(seed)
    p = np.array([c]) + (rng.random((300, 3)) - 0.5) * 2.0 * w
    iso = rng.normal(scale=1e-9, size=(20, 3))
    post = mech.postures(np.concatenate([p, iso]))
    inv = post.inverse_jacobian[post.reachable]
    return inv[np.isfinite(inv).all(axis=(1, 2))]


@settings(max_examples=30, deadline=None)
@given(
    c=st.tuples(*([st.floats(-80.0, 160.0)] * 3)),
    w=st.floats(1e-6, 60.0),
    oblique=st.booleans(),
    seed=st.integers(0, 2**31),
)
def test_singular_value_brackets_hold_lapacks_and_are_narrow(
    c: tuple[float, float, float], w: float, oblique: bool, seed: int
) -> None:
    m = _posture_matrices(c, w, oblique, seed)
    lo, hi = singular_value_brackets(m)
    sv = np.linalg.svd(m, compute_uv=False)
    assert np.all((lo <= sv) & (sv <= hi))
    # narrow: σ² within SV_SLACK of tr(MᵀM) = Σσ²; the closed form itself (the
    # midpoint) within a tenth of the slack (it loses half the digits, ~1e-9, where two
    # singular values meet, as here near the isotropic posture)
    trace = (sv**2).sum(axis=1, keepdims=True)
    assert np.all(hi**2 - lo**2 <= 2.0 * SV_SLACK * trace * (1 + 1e-9))
    mid = 0.5 * (hi**2 + lo**2)
    unclipped = lo > 0.0  # below the slack, the bracket starts at 0
    assert np.all((np.abs(mid - sv**2) <= 0.1 * SV_SLACK * trace) | ~unclipped)


def test_singular_value_brackets_by_hand() -> None:
    """diag(3, 2, 1) rotated, a rank-deficient matrix, a non-finite one and the identity
    a hair off."""
    q, _ = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))
    m = np.stack([q @ np.diag([3.0, 2.0, 1.0]) @ q.T, np.diag([2.0, 1.0, 0.0]),
                  np.full((3, 3), np.nan), np.eye(3) + 1e-300])
    lo, hi = singular_value_brackets(m)
    # the identity a hair off (the spread's cube underflows): three values of 1
    assert np.all((lo[3] <= 1.0) & (hi[3] >= 1.0) & (hi[3] - lo[3] < 1e-5))
    for k, want in enumerate(([3.0, 2.0, 1.0], [2.0, 1.0, 0.0])):
        assert np.all((lo[k] <= want) & (np.array(want) <= hi[k]))
    assert lo[1, 2] == 0.0 and hi[1, 2] == pytest.approx(np.sqrt(SV_SLACK * 5.0), rel=1e-6)
    assert np.isnan(lo[2]).all() and np.isnan(hi[2]).all()


@settings(max_examples=20, deadline=None)
@given(
    c=st.tuples(*([st.floats(-80.0, 160.0)] * 3)),
    w=st.floats(0.0, 40.0),
    oblique=st.booleans(),
)
def test_the_lean_enclosures_are_box_bounds_to_the_bit(
    c: tuple[float, float, float], w: float, oblique: bool
) -> None:
    mech = OBLIQUE_MECH if oblique else PRESET
    centre = np.array([c, [0.0, 0.0, 0.0], [S2, S2, S2]])
    lo, hi = centre - w, centre + w
    bb = mech.box_bounds(lo, hi, (0.01, 0.01))
    reach, j_lo, j_hi = mech.joint_bounds(lo, hi)
    np.testing.assert_array_equal(reach, bb.reach_lo)
    np.testing.assert_array_equal(j_lo, bb.joints_lo)
    np.testing.assert_array_equal(j_hi, bb.joints_hi)
    # λ alone, and the box bounds made with the rate bounds: the same bits
    reach_l, lam_lo, lam_hi = mech.lambda_bounds(lo, hi)
    np.testing.assert_array_equal(reach_l, bb.reach_lo)
    np.testing.assert_array_equal(lam_lo, bb.lam_lo)
    np.testing.assert_array_equal(lam_hi, bb.lam_hi)
    d_lo = np.array([[1.0, -2.0, 0.5], [0.0, 0.0, 0.0], [-3.0, 1.0, 2.0]])
    both, rate = mech.box_and_rate_bounds(lo, hi, d_lo, d_lo + w, (0.01, 0.01))
    for name in vars(bb):
        np.testing.assert_array_equal(getattr(both, name), getattr(bb, name))
    for x, y in zip(rate, mech.rate_bounds(lo, hi, d_lo, d_lo + w), strict=True):
        np.testing.assert_array_equal(x, y)
    pt = mech.box_bounds(centre, centre, (0.01, 0.01))
    reach_p, inv = mech.point_inverse_jacobians(centre)
    np.testing.assert_array_equal(reach_p, pt.reach_lo)
    with np.errstate(divide="ignore", invalid="ignore"):
        sv = singular_values(inv)
        np.testing.assert_array_equal(np.nan_to_num(1.0 / sv[:, 0], nan=0.0), pt.lam_lo[:, 0])
    # the inverse kinematics' own: equal up to rounding
    rho, ok, reach_s, inv_s = mech.solved_points(centre)
    np.testing.assert_allclose(reach_s[ok], reach_p[ok], rtol=0, atol=1e-13)
    np.testing.assert_allclose(inv_s[ok], inv[ok], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(rho, mech.inverse_kinematics(centre)[0])


def _within(v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    with np.errstate(over="ignore", invalid="ignore"):
        ok = (v >= lo - SLACK * (1 + np.abs(lo))) & (v <= hi + SLACK * (1 + np.abs(hi)))
    return bool(ok.all())


@settings(max_examples=40, deadline=None)
@given(
    c=st.tuples(*([st.floats(-80.0, 160.0)] * 3)),
    w=st.tuples(*([st.floats(1e-3, 40.0)] * 3)),
    oblique=st.booleans(),
    seed=st.integers(0, 2**31),
)
def test_every_point_of_a_box_lies_within_its_bounds(
    c: tuple[float, float, float], w: tuple[float, float, float], oblique: bool, seed: int
) -> None:
    mech = OBLIQUE_MECH if oblique else PRESET
    lo, hi = np.array([c]) - np.array([w]), np.array([c]) + np.array([w])
    thresholds = (0.01, 0.01)
    bb = mech.box_bounds(lo, hi, thresholds)
    rng = np.random.default_rng(seed)
    corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)
    p = lo + np.concatenate([rng.random((400, 3)), corners]) * (hi - lo)
    post = mech.postures(p)
    n2 = np.sum(mech.rail_coordinates(p)[1] ** 2, axis=2)
    assert _within(1.0 - n2 / mech.leg_lengths**2, bb.reach_lo, bb.reach_hi)
    if not post.reachable.all():
        return  # the posture bounds hold for reachable boxes (the paving decides there)
    assert _within(post.joints, bb.joints_lo, bb.joints_hi)
    assert _within(post.serial_measures**2 - 0.01**2, bb.serial_lo, bb.serial_hi)
    assert _within(post.parallel_measure - 0.01, bb.parallel_lo, bb.parallel_hi)
    lam = post.amplification_factors
    assert _within(lam[:, 0], bb.lam_lo[:, 0], bb.lam_hi[:, 0])
    assert _within(lam[:, 2], bb.lam_lo[:, 1], bb.lam_hi[:, 1])
    # the rates J⁻¹ d for velocities in a box
    d_lo = np.array([[-100.0, 20.0, -5.0]])
    d_hi = np.array([[50.0, 60.0, 5.0]])
    r_lo, r_hi = mech.rate_bounds(lo, hi, d_lo, d_hi)
    d = d_lo + rng.random((p.shape[0], 3)) * (d_hi - d_lo)
    rates = np.einsum("nij,nj->ni", post.inverse_jacobian, d)
    assert _within(rates, r_lo, r_hi)


def test_a_box_of_one_point_gives_the_points_values() -> None:
    p = np.array([[0.0, 0.0, 0.0], [S2, S2, S2], [30.0, -40.0, 90.0]])
    bb = PRESET.box_bounds(p, p, (0.0, 0.0))
    post = PRESET.postures(p)
    np.testing.assert_allclose(bb.joints_lo, post.joints, atol=1e-12)
    np.testing.assert_allclose(bb.joints_hi, post.joints, atol=1e-12)
    lam = post.amplification_factors[:, [0, 2]]
    np.testing.assert_allclose(bb.lam_lo, lam, rtol=1e-12)
    np.testing.assert_allclose(bb.lam_hi, lam, rtol=1e-12)
    np.testing.assert_allclose(bb.parallel_lo, post.parallel_measure, atol=1e-12)
    np.testing.assert_allclose(bb.parallel_hi, post.parallel_measure, atol=1e-12)


def test_enclosures_converge_as_boxes_shrink() -> None:
    """Halving the box about halves the λ and δ enclosures' widths (first order), so the
    paving decides every point kept off its bounds."""
    c = np.array([[40.0, -20.0, 60.0]])
    widths = []
    for w in (8.0, 4.0, 2.0, 1.0):
        bb = PRESET.box_bounds(c - w, c + w, (0.0, 0.0))
        widths.append(float(bb.lam_hi[0, 1] - bb.lam_lo[0, 1]))
    ratios = np.array(widths[:-1]) / np.array(widths[1:])
    assert np.all((ratios > 1.7) & (ratios < 2.5))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    c=st.tuples(*([st.floats(-60.0, 140.0)] * 3)),
    w=st.tuples(*([st.floats(0.0, 30.0)] * 3)),
    oblique=st.booleans(),
    seed=st.integers(0, 2**31),
)
def test_the_joints_accelerations_lie_within_their_bounds(
    c: tuple[float, float, float], w: tuple[float, float, float], oblique: bool, seed: int
) -> None:
    """``acceleration_bounds`` holds ``joint_rates``' ``ρ̈ = m_i·P̈ + ṖᵀH_iṖ`` at every
    sampled point, velocity and acceleration of its boxes (corners of all three
    included), on the preset and on an oblique machine with unequal legs."""
    mech = OBLIQUE_MECH if oblique else PRESET
    rng = np.random.default_rng(seed)
    lo, hi = np.array([c]) - np.array([w]), np.array([c]) + np.array([w])
    v_lo = rng.uniform(-400, 400, (1, 3))
    v_hi = v_lo + rng.uniform(0, 300, (1, 3))
    a_lo = rng.uniform(-4000, 4000, (1, 3))
    a_hi = a_lo + rng.uniform(0, 3000, (1, 3))
    b_lo, b_hi = mech.acceleration_bounds(lo, hi, v_lo, v_hi, a_lo, a_hi)
    corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)
    k = 600

    def sample(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        u = np.concatenate([rng.random((k - 8, 3)), corners[rng.permutation(8)]])
        out: np.ndarray = a + u * (b - a)
        return out

    p, vel, acc = sample(lo, hi), sample(v_lo, v_hi), sample(a_lo, a_hi)
    _, rho_ddot = mech.joint_rates(p, vel, acc)
    post = mech.postures(p)
    # off the reach limit's band, where the Hessian is unbounded
    ok = post.reachable & (np.min(post.serial_measures**2, axis=1) > 1e-6)
    assert _within(rho_ddot[ok], b_lo, b_hi)


def test_an_acceleration_box_of_one_point_gives_its_values_and_shrinks_to_them() -> None:
    p = np.array([[0.0, 0.0, 0.0], [S2, S2, S2], [30.0, -40.0, 90.0]])
    v = np.array([[100.0, -40.0, 30.0], [0.0, 250.0, 0.0], [-30.0, -30.0, 60.0]])
    a = np.array([[2000.0, 0.0, 10.0], [-500.0, 1500.0, 0.0], [0.0, 0.0, 0.0]])
    for mech in (PRESET, OBLIQUE_MECH):
        _, want = mech.joint_rates(p, v, a)
        lo, hi = mech.acceleration_bounds(p, p, v, v, a, a)
        np.testing.assert_allclose(lo, want, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(hi, want, rtol=1e-9, atol=1e-9)
    # at the isotropic point, moving along rail 1 at 100 mm/s: ρ̇ = (100, 0, 0) and the
    # Hessian's term is σ|Π_iṖ|²/r_i = 100²/L on legs 2 and 3 (Ṗ across their rails)
    _, acc = PRESET.joint_rates(p[:1], np.array([[100.0, 0.0, 0.0]]), np.zeros((1, 3)))
    np.testing.assert_allclose(acc[0], [0.0, 1e4 / L, 1e4 / L], rtol=1e-12)
    # boxes halving about a point: the width halves (first order), so bisection decides
    widths = []
    for h in (4.0, 2.0, 1.0, 0.5):
        lo, hi = PRESET.acceleration_bounds(p[2:] - h, p[2:] + h, v[2:] - h, v[2:] + h,
                                            a[2:] - h, a[2:] + h)
        widths.append(float((hi - lo).max()))
    ratios = np.array(widths[:-1]) / np.array(widths[1:])
    assert np.all((ratios > 1.7) & (ratios < 2.3))


@settings(max_examples=30, deadline=None)
@given(
    c=st.tuples(*([st.floats(-200.0, 250.0)] * 3)),
    w=st.floats(0.0, 80.0),
    oblique=st.booleans(),
    seed=st.integers(0, 2**31),
)
def test_the_compiled_legs_boxes_are_numpys_to_the_bit(
    c: tuple[float, float, float], w: float, oblique: bool, seed: int
) -> None:
    """``_orthoglide.c``'s legs and ``J⁻¹`` boxes against numpy's expressions, bit for bit
    (±0 too), on boxes of every size around points in reach, at its edge and past it
    (rows of ±∞ where a leg may be at full stretch), degenerate boxes among them."""
    require(orthoglide.compiled is not None, "the compiled Orthoglide module",
            "built by pip install where a C compiler and Python's headers are")
    mech = OBLIQUE_MECH if oblique else PRESET
    rng = np.random.default_rng(seed)
    lo = np.array([c]) + (rng.random((200, 3)) - 0.5) * 2.0 * w
    hi = lo + rng.random((200, 3)) * w * rng.integers(0, 2, (200, 1))
    got = mech._legs(lo, hi)
    legs = mech._leg_boxes(lo, hi)
    want = (*legs, *mech._inverse_jacobian_box(*legs[2:]))
    for g, e in zip(got, want, strict=True):
        assert g.shape == e.shape
        assert np.array_equal(g.view(np.int64), e.view(np.int64))

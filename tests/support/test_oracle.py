"""The brute-force oracle's mechanism against hand-derived postures and the kinematics.

Hand values: the isotropic preset at table point (400, 0) has both legs along their rails
(v_1 = (400, 0), v_2 = (0, 400)): ρ = (0, 0), J⁻¹ = I, λ = (1, 1), det A/(L_1 L_2) = 1.
The biglide preset (rails on the X axis, origins 400√2 apart, working modes +1/−1) at
(200√2, 200√2) has legs at ±45°: ρ = (0, 0), J⁻¹ = [[1, 1], [1, −1]], λ = (1/√2, 1/√2),
det A/(L_1 L_2) = 1.
"""

from __future__ import annotations

import math

import numpy as np

from pkmcheck.kinematics import preset
from pkmcheck.mechanisms import kinematics_for
from tests.support.bruteforce import mechanism, singular_values


def test_isotropic_posture_by_hand() -> None:
    got = mechanism(preset("isotropic"), [(400.0, 0.0)])
    np.testing.assert_allclose(got.joints, [[0.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(got.inverse_jacobian, [np.eye(2)], atol=1e-15)
    np.testing.assert_allclose(got.lam, [[1.0, 1.0]], rtol=1e-15)
    np.testing.assert_allclose(got.det, [1.0], rtol=1e-15)
    np.testing.assert_allclose(got.cosines, [[1.0, 1.0]], rtol=1e-15)
    np.testing.assert_allclose(got.reach, [[0.0, 0.0]], atol=1e-15)


def test_biglide_posture_by_hand() -> None:
    h = 200.0 * math.sqrt(2.0)
    got = mechanism(preset("biglide"), [(h, h)])
    np.testing.assert_allclose(got.joints, [[0.0, 0.0]], atol=1e-9)
    np.testing.assert_allclose(got.inverse_jacobian, [[[1.0, 1.0], [1.0, -1.0]]], atol=1e-12)
    np.testing.assert_allclose(got.lam, [[1 / math.sqrt(2.0)] * 2], rtol=1e-12)
    np.testing.assert_allclose(got.det, [1.0], rtol=1e-12)


def test_isotropic_off_axis_by_hand() -> None:
    """At (300, 100): leg 1 has t = 300, n = 100, ρ_1 = 300 − √(400² − 100²); leg 2 has
    d = P − O_2 = (−100, 500), t = 500, n = 100, ρ_2 = 500 − √(400² − 100²)."""
    got = mechanism(preset("isotropic"), [(300.0, 100.0)])
    w = math.sqrt(400.0**2 - 100.0**2)
    np.testing.assert_allclose(got.joints, [[300.0 - w, 500.0 - w]], rtol=1e-14)
    np.testing.assert_allclose(got.reach, [[0.25, 0.25]], rtol=1e-14)
    # v_1 = (w, 100), v_2 = (−100, w): det = w² + 100²  = 400²
    np.testing.assert_allclose(got.det, [1.0], rtol=1e-14)


def test_singular_values_by_hand() -> None:
    m = np.array([[[3.0, 0.0], [0.0, -2.0]], [[0.0, 1.0], [0.0, 0.0]], [[1.0, 1.0], [1.0, 1.0]],
                  [[2.0, 0.0], [0.0, 2.0]]])
    np.testing.assert_allclose(singular_values(m), [[2, 3], [0, 1], [0, 2], [2, 2]], atol=1e-15)


def test_unreachable_and_ppp() -> None:
    far = mechanism(preset("isotropic"), [(0.0, 500.0)])
    assert far.reach[0, 0] == 1.25 and math.isnan(far.joints[0, 0])
    ppp = mechanism(preset("ppp"), [(12.0, -3.0)])
    np.testing.assert_array_equal(ppp.joints, [[12.0, -3.0]])
    np.testing.assert_array_equal(ppp.lam, [[1.0, 1.0]])


def test_agrees_with_the_kinematics_on_random_points() -> None:
    """Two independent derivations of the same mechanism agree to rounding."""
    rng = np.random.default_rng(7)
    for name in ("isotropic", "biglide"):
        machine = preset(name)
        pts = rng.uniform(-100.0, 700.0, size=(20_000, 2))
        mine = mechanism(machine, pts)
        ref = kinematics_for(machine).postures(pts)
        ok = ref.reachable & (np.abs(mine.cosines) > 0.05).all(axis=1) & (np.abs(mine.det) > 0.05)
        assert ok.sum() > 5_000
        np.testing.assert_allclose(mine.joints[ok], ref.joints[ok], rtol=0, atol=1e-9)
        np.testing.assert_allclose(mine.det[ok], ref.normalized_det_a[ok], rtol=0, atol=1e-12)
        np.testing.assert_allclose(mine.lam[ok], ref.amplification_factors[ok], rtol=1e-9)
        np.testing.assert_array_equal(mine.reach.max(axis=1) <= 1.0, ref.reachable)

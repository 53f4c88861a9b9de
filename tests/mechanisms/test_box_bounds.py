"""The certification hooks of the built-in mechanisms hold what they promise: every value
at every point of a box lies within its bounds, and a box of one point gives that
point's values (the generic paving reads a stretch's worst value that way)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.checks import PARALLEL_THRESHOLD, SERIAL_THRESHOLD
from pkmcheck.errors import MachineError
from pkmcheck.kinematics import machine_from_mapping, preset
from pkmcheck.mechanisms import Mechanism, mechanism_for

THRESHOLDS = (SERIAL_THRESHOLD, PARALLEL_THRESHOLD)
#: The bounds' rounding (a few dozen operations on mm-sized numbers), far below ε.
SLACK = 1e-9
#: Boxes of table points: centre, half-widths (mm), and a seed for the points in them.
BOXES = {
    "cx": st.floats(-300.0, 700.0),
    "cy": st.floats(-400.0, 400.0),
    "w": st.floats(1e-3, 60.0),
    "h": st.floats(1e-3, 60.0),
    "seed": st.integers(0, 2**31),
}


def _values(mech: Mechanism, p: np.ndarray) -> dict[str, np.ndarray]:
    """The quantities the bounds enclose, at points ``p`` (N, 2), by the postures."""
    post = mech.postures(p)
    cos = post.leg_rail_cosines
    tau = np.sign(post.normalized_det_a[0]) if mech.is_serial else 1.0
    kin = mech.kernel
    assert kin is not None
    return {
        "joints": post.joints,
        "serial": cos * cos - SERIAL_THRESHOLD**2,
        "parallel": kin.tau * post.normalized_det_a * tau - PARALLEL_THRESHOLD,
        "lam": post.amplification_factors,
    }


def _within(v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Every value within its bounds, up to their rounding (infinite bounds allowed)."""
    with np.errstate(over="ignore", invalid="ignore"):
        ok = (v >= lo - SLACK * (1 + np.abs(lo))) & (v <= hi + SLACK * (1 + np.abs(hi)))
    return bool(ok.all())


@pytest.mark.parametrize("name", ["isotropic", "biglide", "ppp"])
@settings(max_examples=40, deadline=None)
@given(**BOXES)
def test_every_point_of_a_box_lies_within_its_bounds(
    name: str, cx: float, cy: float, w: float, h: float, seed: int
) -> None:
    mech = mechanism_for(preset(name))
    lo, hi = np.array([[cx - w, cy - h]]), np.array([[cx + w, cy + h]])
    bb = mech.box_bounds(lo, hi, THRESHOLDS)
    rng = np.random.default_rng(seed)
    p = lo + rng.random((200, 2)) * (hi - lo)
    p = np.vstack([p, lo, hi, [[lo[0, 0], hi[0, 1]]], [[hi[0, 0], lo[0, 1]]]])
    post = mech.postures(p)
    # points within reach, off the reach limit's band: there ρ has an infinite slope and
    # is known only to √(2 L² ulp) ≈ 1e-5 mm (the package docstring of pkmcheck.validate)
    band = np.min(post.leg_rail_cosines**2, axis=1) > 1e-6
    inside = post.reachable & band & bool((bb.reach_lo >= 0).all())
    if not inside.any():
        return
    v = _values(mech, p[inside])
    for key, (a, b) in {
        "joints": (bb.joints_lo, bb.joints_hi),
        "serial": (bb.serial_lo, bb.serial_hi),
        "parallel": (bb.parallel_lo, bb.parallel_hi),
        "lam": (bb.lam_lo, bb.lam_hi),
    }.items():
        assert _within(v[key], a, b), key
    # the joints' rates J⁻¹ d for velocities d in a box
    d_lo, d_hi = np.array([[-1.0, 0.5]]), np.array([[2.0, 3.0]])
    r_lo, r_hi = mech.rate_bounds(lo, hi, d_lo, d_hi)
    d = d_lo + rng.random((int(inside.sum()), 2)) * (d_hi - d_lo)
    rates = np.einsum("nij,nj->ni", post.inverse_jacobian[inside], d)
    assert _within(rates, r_lo, r_hi)


@pytest.mark.parametrize("name", ["isotropic", "biglide", "ppp", "random"])
@settings(max_examples=40, deadline=None, derandomize=True)
@given(**BOXES)
def test_the_joints_accelerations_lie_within_their_bounds(
    name: str, cx: float, cy: float, w: float, h: float, seed: int
) -> None:
    """``acceleration_bounds`` holds ``joint_rates``' ``ρ̈`` at every sampled point,
    velocity and acceleration of its boxes (the Hessian term and ``J⁻¹ P̈``), and the
    velocity's through ``rate_bounds``; a random custom 2-PRR (any rails, legs, modes)
    among the machines."""
    rng = np.random.default_rng(seed)
    if name == "random":  # around the random machine's table origin, a reachable posture
        from tests.validate.test_random_machines import random_machine

        machine = random_machine(np.random.default_rng(seed % 64))
        assert machine.table_origin is not None
        cx, cy = machine.table_origin[0] + 0.1 * cx, machine.table_origin[1] + 0.1 * cy
        mech = mechanism_for(machine)
    else:
        mech = mechanism_for(preset(name))
    lo, hi = np.array([[cx - w, cy - h]]), np.array([[cx + w, cy + h]])
    v_lo = rng.uniform(-300, 300, (1, 2))
    v_hi = v_lo + rng.uniform(0, 200, (1, 2))
    a_lo = rng.uniform(-3000, 3000, (1, 2))
    a_hi = a_lo + rng.uniform(0, 2000, (1, 2))
    r_lo, r_hi = mech.rate_bounds(lo, hi, v_lo, v_hi)
    b_lo, b_hi = mech.acceleration_bounds(lo, hi, v_lo, v_hi, a_lo, a_hi)
    k = 400
    p = lo + rng.random((k, 2)) * (hi - lo)
    p[:4] = [lo[0], hi[0], [lo[0, 0], hi[0, 1]], [hi[0, 0], lo[0, 1]]]
    vel = v_lo + rng.random((k, 2)) * (v_hi - v_lo)
    acc = a_lo + rng.random((k, 2)) * (a_hi - a_lo)
    rho_dot, rho_ddot = mech.joint_rates(p, vel, acc)
    post = mech.postures(p)
    # off the reach limit's band, where the Hessian is infinite
    ok = post.reachable & (np.min(post.leg_rail_cosines**2, axis=1) > 1e-6)
    if not ok.any():
        return
    assert _within(rho_dot[ok], r_lo, r_hi)
    assert _within(rho_ddot[ok], b_lo, b_hi)


@pytest.mark.parametrize("name", ["isotropic", "biglide", "ppp"])
def test_an_acceleration_box_of_one_point_gives_its_values(name: str) -> None:
    mech = mechanism_for(preset(name))
    p = np.array([[380.0, 160.0], [350.0, 120.0], [420.0, -90.0]])
    v = np.array([[100.0, -40.0], [0.0, 250.0], [-30.0, -30.0]])
    a = np.array([[2000.0, 0.0], [-500.0, 1500.0], [0.0, 0.0]])
    lo, hi = mech.acceleration_bounds(p, p, v, v, a, a)
    _, want = mech.joint_rates(p, v, a)
    np.testing.assert_allclose(lo, want, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(hi, want, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", ["isotropic", "biglide"])
def test_a_box_of_one_point_gives_its_values(name: str) -> None:
    mech = mechanism_for(preset(name))
    p = np.array([[380.0, 160.0], [350.0, 120.0], [420.0, -90.0]])
    bb = mech.box_bounds(p, p, THRESHOLDS)
    v = _values(mech, p)
    np.testing.assert_allclose(bb.joints_lo, v["joints"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(bb.joints_hi, v["joints"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(bb.lam_lo, v["lam"], rtol=1e-9)
    np.testing.assert_allclose(bb.lam_hi, v["lam"], rtol=1e-9)
    np.testing.assert_allclose(bb.parallel_lo, v["parallel"], atol=1e-12)


def test_a_description_names_a_registered_morphology() -> None:
    base = preset("ppp").model_dump()
    with pytest.raises(MachineError, match="unknown morphology 'hexapod'; expected one of"):
        machine_from_mapping({**base, "morphology": "hexapod"})
    with pytest.raises(MachineError, match="'prr2' machine needs exactly 2 legs, got 0"):
        machine_from_mapping({**base, "morphology": "prr2"})

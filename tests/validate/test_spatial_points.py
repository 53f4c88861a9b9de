"""The summary's screened point values (least_point_objectives) against the full ones
(point_objectives): the same least value, bit for bit, at the same first point."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.kinematics import preset
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.validate.spatial_enclose import numbers
from pkmcheck.validate.spatial_fast import least_point_objectives, point_objectives
from tests.support.spatial_toys import spatial_machine

MACHINE = spatial_machine(OrthoglideMechanism.from_description(preset("orthoglide")),
                          [[-200.0, 200.0]] * 3, lambda_bounds=(0.5, 2.0))
NUMBERS = numbers(MACHINE)


def _same_least(pts: np.ndarray) -> np.ndarray:
    full = point_objectives(MACHINE, NUMBERS, pts)
    lean = least_point_objectives(MACHINE, NUMBERS, pts)
    np.testing.assert_array_equal(lean.argmin(axis=1), full.argmin(axis=1))
    np.testing.assert_array_equal(lean.min(axis=1), full.min(axis=1))
    # everywhere else at most the full value (a lower bound), the joints' rows exact
    assert np.all(lean <= full)
    np.testing.assert_array_equal(lean[[0, 1, 2, 3, 4, 5, 8]], full[[0, 1, 2, 3, 4, 5, 8]])
    return full


@settings(max_examples=25, deadline=None)
@given(
    c=st.tuples(*([st.floats(-250.0, 250.0)] * 3)),
    w=st.floats(0.0, 300.0),
    seed=st.integers(0, 2**31),
)
def test_the_screen_keeps_the_least_values_and_their_points(
    c: tuple[float, float, float], w: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    pts = np.array([c]) + (rng.random((400, 3)) - 0.5) * 2.0 * w
    # repeated points: the first of equal least values is the one kept
    _same_least(np.concatenate([pts, pts[:50]]))


def test_the_screen_on_a_line_through_the_zone_and_out_of_reach() -> None:
    """λ_1 and λ_3 have their extremes inside a line's sample and the line leaves the
    reach (those points are +∞ in both)."""
    s = np.linspace(-1.0, 1.0, 2001)[:, None]
    full = _same_least(s * np.array([[400.0, 150.0, -90.0]]))
    assert np.isinf(full[:, 0]).all() and np.isinf(full[:, -1]).all()
    assert np.isfinite(full[:, 1000]).all()


def test_the_screen_at_the_isotropic_posture_a_hair_off() -> None:
    """Three equal singular values, the closed form's spread underflowing."""
    for c in (0.0, 5e-324, 1e-300, 1e-160):
        full = _same_least(np.full((5, 3), c))
        np.testing.assert_allclose(full[6:8, 0], [1.0, -1.0], rtol=1e-15)


def test_shared_ends_are_valued_once_to_the_same_summary() -> None:
    """The summary's first round values a motion's end once where it is, to the bit, the
    next motion's start (``_shared_ends``; an end whose next motion is not among the
    candidates keeps its own): on a serpentine raster that leaves the preset's zone,
    its rows joined by semicircles, the summary is the one that values every end, bit
    for bit."""
    import pytest

    from pkmcheck.curves import Paths
    from pkmcheck.gcode import interpret
    from pkmcheck.validate import spatial_search, validate_program
    from pkmcheck.zone import resolve_machine

    m = resolve_machine(preset("orthoglide"))
    rows = []
    for r in range(30):
        y = -60.0 + 2.5 * r
        xs = [-60.0 + 4.0 * k for k in range(60)][:: 1 if r % 2 == 0 else -1]
        rows += [f"G1 X{x:.3f} Y{y:.3f} Z{0.1 * (k % 7):.3f}" for k, x in enumerate(xs)]
        rows.append(f"G3 X{xs[-1]:.3f} Y{y + 2.5:.3f} I0 J1.25 Z0.6")
    program = interpret("\n".join(["G21 G90 G17 F2000", *rows, "M2", ""]), m)
    k = len(program.motions)
    todo = np.delete(np.arange(k), [5, 6, 7])  # some motions not among the candidates
    curves = Paths.of(program.motions).curves(todo)
    mo = np.concatenate([np.arange(todo.size)] * 2)
    s = np.repeat([0.0, 1.0], todo.size)
    twin = spatial_search._shared_ends(todo, mo, s, curves.points(mo, s))
    paired = np.flatnonzero(twin >= 0)
    assert np.all(s[paired] == 1.0) and np.all(s[twin[paired]] == 0.0)
    assert np.all(todo[mo[twin[paired]]] == todo[mo[paired]] + 1)
    assert paired.size > todo.size // 2
    got = validate_program(program, m).summary
    mp = pytest.MonkeyPatch()
    mp.setattr(spatial_search, "_shared_ends",
               lambda todo, mo, s, pts: np.full(mo.size, -1, np.int64))
    try:
        ref = validate_program(program, m).summary
    finally:
        mp.undo()
    assert got == ref

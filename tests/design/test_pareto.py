"""The Pareto front against a brute-force filter of non-dominated points."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.arrays import BoolArray
from pkmcheck.design import pareto_front


def brute_force_front(side: npt.ArrayLike, ratio: npt.ArrayLike) -> BoolArray:
    """Point i is on the front iff no j has side_j ≥ side_i and ratio_j ≤ ratio_i with
    one strict; points with a NaN are off it and dominate none (every pair compared)."""
    s = np.asarray(side, dtype=np.float64)
    r = np.asarray(ratio, dtype=np.float64)
    ok = np.isfinite(s) & np.isfinite(r)
    out = np.zeros(s.shape, dtype=bool)
    for i in np.flatnonzero(ok):
        dominated = False
        for j in np.flatnonzero(ok):
            if s[j] >= s[i] and r[j] <= r[i] and (s[j] > s[i] or r[j] < r[i]):
                dominated = True
                break
        out[i] = not dominated
    return out


def test_hand_made_front() -> None:
    # (side, ratio): A is best on side, B on ratio, C between them, D dominated by C,
    # E equal to C, F without a zone
    side = [400.0, 100.0, 300.0, 250.0, 300.0, np.nan]
    ratio = [4.6, 2.2, 3.0, 3.5, 3.0, np.nan]
    assert pareto_front(side, ratio).tolist() == [True, True, True, False, True, False]


def test_nothing_finite_is_no_front() -> None:
    assert pareto_front([np.nan, 1.0], [1.0, np.nan]).tolist() == [False, False]
    assert pareto_front([], []).tolist() == []


# small integers: many ties in side, in ratio and in both
_values = st.one_of(st.integers(0, 6).map(float), st.just(float("nan")))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(_values, _values), max_size=40))
def test_front_is_the_brute_force_front(points: list[tuple[float, float]]) -> None:
    side = np.array([p[0] for p in points])
    ratio = np.array([p[1] for p in points])
    np.testing.assert_array_equal(pareto_front(side, ratio), brute_force_front(side, ratio))


def test_an_unverified_design_is_never_on_the_front() -> None:
    from dataclasses import replace

    from pkmcheck.design import Sweep, build_designs, evaluate_design
    from pkmcheck.kinematics.machine import preset

    ok = evaluate_design(build_designs([preset("isotropic")], [])[0])
    unverified = replace(ok, status="unverified", square_side=ok.square_side + 1.0)
    sweep = Sweep.of([ok, unverified])
    # larger and as even, but not proven: the verified design stays the front
    assert sweep.front.tolist() == [True, False]
    assert Sweep.of([ok, replace(unverified, status="ok")]).front.tolist() == [False, True]

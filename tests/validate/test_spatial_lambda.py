"""The Orthoglide's λ worst values at the ends of stretches along which λ is proven
monotone (:mod:`pkmcheck.validate.spatial_lambda`) held to the branch and bound they
replace (its worst values, compiled and numpy's) and to dense samples of the mechanism's
own λ (the value is the least, its bound below every sample), and the monotonicity
proofs to the samples (never claimed where the samples turn)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.validate import spatial_kernel, spatial_search
from pkmcheck.validate.pave import Records
from pkmcheck.validate.spatial_enclose import LAYOUT, SpatialRun
from pkmcheck.validate.spatial_lambda import lambda_ends, monotone_ends
from pkmcheck.validate.spatial_lines import LineWorsts, line_frame
from pkmcheck.validate.spatial_search import worsts
from tests.validate.test_spatial_kernel import _machine, _mechanism
from tests.validate.test_spatial_lines import _lambda_stretches, _run

FloatArray = npt.NDArray[np.float64]
SAMPLES = 401


def _sampled(run: SpatialRun, rec: Records) -> tuple[FloatArray, FloatArray]:
    """The mechanism's own σ_max of ``J⁻¹`` (λ_1's rows) or σ_min (λ_3's) at
    :data:`SAMPLES` points of each stretch ``(k, SAMPLES)``, and the row's margin there."""
    m = run.m
    s = np.linspace(0.0, 1.0, SAMPLES)
    ss = rec.s0[:, None] + s[None, :] * (rec.s1 - rec.s0)[:, None]
    mo = rec.motion
    pts = (m.table_origin + run.curves.base[mo][:, None, :]
           + ss[..., None] * run.curves.lin[mo][:, None, :]).reshape(-1, 3)
    lam = np.sort(run.mech.postures(pts).amplification_factors, axis=1)
    lam = lam.reshape(rec.kind.size, SAMPLES, 3)
    least = np.array([LAYOUT.margins[r].name == "lambda_min" for r in rec.kind])
    sigma = np.where(least[:, None], 1.0 / lam[..., 0], 1.0 / lam[..., 2])
    margin = np.where(least[:, None], lam[..., 0] / m.lambda_bounds[0] - 1.0,
                      1.0 - lam[..., 2] / m.lambda_bounds[1])
    return sigma, margin


def _case(seed: int, reach: float, piece: float) -> tuple[SpatialRun, Records]:
    """A random Orthoglide, 20 random lines within ``±reach`` mm of its origin and λ's
    rows on a random piece of each, shortened to ``piece`` of it (λ's bounds their
    medians, so some are violated)."""
    rng = np.random.default_rng(seed)
    mech = _mechanism(seed)
    ends = rng.uniform(-reach, reach, (21, 3))
    lam = np.sort(mech.postures(ends).amplification_factors, axis=1)
    m = replace(_machine(mech, seed), lambda_bounds=(float(np.quantile(lam[:, 0], 0.5)),
                                                     float(np.quantile(lam[:, 2], 0.5))))
    run = _run(m, ends)
    rec = _lambda_stretches(run, seed)
    return run, Records(rec.kind, rec.motion, rec.s0, rec.s0 + piece * (rec.s1 - rec.s0))


@settings(max_examples=6, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1))
def test_monotone_where_the_samples_are(seed: int) -> None:
    """On random Orthoglides, pieces of 20 random lines (some short, some across much of
    the workspace): where σ is proven monotone the samples go the way it says (to their
    rounding), and where the samples turn (an extreme inside, beyond rounding) it is
    never proven; most short pieces are proven (those left lie near a turn)."""
    for reach, piece in ((40.0, 1.0), (40.0, 0.01)):
        run, rec = _case(seed, reach, piece)
        mech = run.mech
        assert isinstance(mech, OrthoglideMechanism)
        w, v = line_frame(run, rec.motion)
        greatest = np.array([LAYOUT.margins[r].name == "lambda_min" for r in rec.kind])
        mono, up = monotone_ends(mech, w, v, rec.s0, rec.s1, greatest)
        sigma, _ = _sampled(run, rec)
        step = np.diff(sigma, axis=1)
        noise = 1e-12 * np.abs(sigma).max(axis=1)
        rising = np.all(step >= -noise[:, None], axis=1)
        falling = np.all(step <= noise[:, None], axis=1)
        assert np.all(rising[mono & up]) and np.all(falling[mono & ~up])
        turns = ~rising & ~falling
        assert not np.any(mono & turns)
        if piece < 1.0:
            assert mono.mean() >= 0.7


@settings(max_examples=4, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1))
def test_ends_are_the_search_and_below_the_samples(seed: int) -> None:
    """On random Orthoglides and 20 random lines, λ's rows on a piece of each (a few mm
    long, so most are proven monotone, not all): the stretches proven monotone get the
    branch and bound's worst values (the same bits, with the compiled search and with
    numpy's), at most the least of 401 samples of the mechanism's own λ margin, their
    bound the value; and the whole worst values are the same with or without the
    ends."""
    run, rec = _case(seed, 40.0, 0.05)
    k = rec.kind.size
    ends = lambda_ends(run, rec, np.arange(k))
    assert k // 2 < ends.done.size < k
    got = worsts(run, rec)
    empty = LineWorsts(np.zeros(0, np.int64), np.zeros(0), np.zeros(0), np.zeros(0))
    mp = pytest.MonkeyPatch()
    mp.setattr(spatial_search, "lambda_ends", lambda *_: empty)
    try:
        searched = worsts(run, rec)
        mp.setattr(spatial_kernel, "compiled", None)
        numpy_searched = worsts(run, rec)
    finally:
        mp.undo()
    assert np.array_equal(got[1], searched[1])
    assert np.array_equal(got[1], numpy_searched[1])
    _, margin = _sampled(run, rec)
    sampled = margin.min(axis=1)[ends.done]
    assert np.all(ends.value <= sampled + 1e-12)
    assert np.all(ends.lower <= sampled + 1e-12)
    assert np.array_equal(ends.lower, ends.value)

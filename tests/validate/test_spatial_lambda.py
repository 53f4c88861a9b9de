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

from pkmcheck.curves import Family, Paths, family_ranges
from pkmcheck.gcode import interpret
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.timing import effective_feeds
from pkmcheck.validate import spatial_kernel, spatial_search
from pkmcheck.validate.pave import Records
from pkmcheck.validate.spatial_enclose import (
    LAYOUT,
    SpatialRun,
    enclose_joints,
    enclose_lambda,
    enclose_lean,
    enclose_reach_joints,
    numbers,
    to_base,
)
from pkmcheck.validate.spatial_lambda import lambda_ends, monotone_ends, monotone_pieces
from pkmcheck.validate.spatial_lines import LineWorsts, line_frame
from pkmcheck.validate.spatial_search import TOL_ABS, worsts
from tests.support.spatial_toys import spatial_machine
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
        rising, falling = _directions(sigma)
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
    long, so many are proven monotone, not all): the stretches proven monotone get the
    branch and bound's worst values (the same bits, with the compiled search and with
    numpy's), at most the least of 401 samples of the mechanism's own λ margin, their
    bound the value; and the whole worst values are the same with or without the
    ends."""
    run, rec = _case(seed, 40.0, 0.05)
    k = rec.kind.size
    ends = lambda_ends(run, rec, np.arange(k))
    assert k // 4 <= ends.done.size < k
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


def _arc_case(seed: int) -> tuple[SpatialRun, Records]:
    """A random Orthoglide, a program of 24 semicircles in G17, G18 and G19 (radii 2 to
    15 mm, some helical) joined by G1 moves within ±35 mm of its origin, and λ's rows and
    the joint rows on random pieces of every motion (λ's bounds and the joint limits the
    medians of their values at the motions' ends, so some are violated)."""
    rng = np.random.default_rng(seed + 11)
    mech = _mechanism(seed)
    out = ["G0 X0 Y0 Z0", "G1 F1000"]
    pts = []
    for k in range(24):
        x, y, z = rng.uniform(-20.0, 20.0, 3)
        r = float(rng.uniform(2.0, 15.0))
        plane = ("G17", "G18", "G19")[k % 3]
        out.append(f"{plane} G1 X{x:.4f} Y{y:.4f} Z{z:.4f}")
        dz = float(rng.uniform(-3.0, 3.0)) * (k % 2)
        word = ("G2", "G3")[int(rng.integers(2))]
        if plane == "G17":
            out.append(f"{word} X{x + 2 * r:.4f} Y{y:.4f} Z{z + dz:.4f} I{r:.4f} J0")
        elif plane == "G18":
            out.append(f"{word} X{x + 2 * r:.4f} Z{z:.4f} Y{y + dz:.4f} I{r:.4f} K0")
        else:
            out.append(f"{word} Y{y + 2 * r:.4f} Z{z:.4f} X{x + dz:.4f} J{r:.4f} K0")
        pts.append((x, y, z))
    program = interpret("\n".join([*out, "M2", ""]), spatial_machine(
        mech, ((-400.0, 400.0),) * 3).description)
    ends = np.array(pts)
    lam = np.sort(mech.postures(ends).amplification_factors, axis=1)
    rho, _ = mech.inverse_kinematics(ends)
    limits = np.stack([np.full(3, -1e3), np.nanmedian(rho, axis=0)], axis=1)
    m = spatial_machine(mech, limits, lambda_bounds=(float(np.quantile(lam[:, 0], 0.5)),
                                                      float(np.quantile(lam[:, 2], 0.5))))
    paths = Paths.of(program.motions)
    feeds = effective_feeds(program.motions, m.description.rapid_rate, paths.length)
    idx = np.arange(len(paths))
    curves = paths.curves(idx)
    run = SpatialRun(m, Family.of(curves, np.eye(3), np.zeros(3)), curves, feeds,
                     numbers(m), idx)
    rows = [r for r, mg in enumerate(LAYOUT.margins)
            if mg.name in ("lambda_min", "lambda_max", "rho_hi_0", "rho_hi_1", "rho_hi_2")]
    moves = np.flatnonzero(curves.length > 0)
    kind = np.repeat(rows, moves.size)
    a = rng.uniform(0.0, 0.5, kind.size) * (rng.random(kind.size) < 0.5)
    b = 1.0 - rng.uniform(0.0, 0.5, kind.size) * (rng.random(kind.size) < 0.5)
    return run, Records(kind, np.tile(moves, len(rows)), a, b)


def _curve_sampled(run: SpatialRun, rec: Records) -> FloatArray:
    """Each stretch's margin row at :data:`SAMPLES` points of it ``(k, SAMPLES)``, by the
    mechanism's own λ and joints at the curve's points."""
    m = run.m
    s = np.linspace(0.0, 1.0, SAMPLES)
    ss = (rec.s0[:, None] + s[None, :] * (rec.s1 - rec.s0)[:, None]).ravel()
    mo = np.repeat(rec.motion, SAMPLES)
    pts = m.table_origin + m.carrier * run.curves.points(mo, ss)
    post = run.mech.postures(pts)
    lam = np.sort(post.amplification_factors, axis=1).reshape(rec.kind.size, SAMPLES, 3)
    rho = post.joints.reshape(rec.kind.size, SAMPLES, 3)
    out = np.empty((rec.kind.size, SAMPLES))
    for r in np.unique(rec.kind).tolist():
        sel = rec.kind == r
        mg = LAYOUT.margins[r]
        if mg.name == "lambda_min":
            out[sel] = lam[sel, :, 0] / m.lambda_bounds[0] - 1.0
        elif mg.name == "lambda_max":
            out[sel] = 1.0 - lam[sel, :, 2] / m.lambda_bounds[1]
        else:
            assert mg.index is not None
            out[sel] = m.limits[mg.index, 1] - rho[sel, :, mg.index]
    return out


@settings(max_examples=3, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1))
def test_monotone_pieces_on_arcs_where_the_samples_are(seed: int) -> None:
    """On random Orthoglides, pieces of arcs in every plane (and of lines) of a tenth of
    their motion or less: where σ is proven monotone from the boxes of the piece's points
    and derivatives, the samples of the mechanism's own σ go the way it says; where they
    turn it is never proven; many are proven."""
    run, rec = _arc_case(seed)
    lam = np.array([LAYOUT.margins[r].name.startswith("lambda") for r in rec.kind])
    rng = np.random.default_rng(seed)
    a = rec.s0[lam]
    piece = Records(rec.kind[lam], rec.motion[lam], a,
                    a + rng.uniform(0.001, 0.1, a.size) * (rec.s1[lam] - a))
    rg = family_ranges(run.fam, run.curves, piece.motion, piece.s0, piece.s1, second=False)
    p_lo, p_hi = to_base(run.m, rg.lo, rg.hi, True)
    d_lo, d_hi = to_base(run.m, rg.d_lo, rg.d_hi, False)
    mech = run.mech
    assert isinstance(mech, OrthoglideMechanism)
    greatest = np.array([LAYOUT.margins[r].name == "lambda_min" for r in piece.kind])
    mono, up = monotone_pieces(mech, p_lo, p_hi, d_lo, d_hi, greatest)
    sigma, _ = _sampled_curve_sigma(run, piece)
    rising, falling = _directions(sigma)
    assert np.all(rising[mono & up]) and np.all(falling[mono & ~up])
    assert not np.any(mono & ~rising & ~falling)
    assert mono.mean() > 0.3


def _directions(sigma: FloatArray) -> tuple[np.ndarray, np.ndarray]:
    """Whether each row of samples ``(K, S)`` never falls, and never rises, beyond the
    rounding of its largest value."""
    step = np.diff(sigma, axis=1)
    noise = 1e-12 * np.abs(sigma).max(axis=1)
    return (np.all(step >= -noise[:, None], axis=1),
            np.all(step <= noise[:, None], axis=1))


def _sampled_curve_sigma(run: SpatialRun, rec: Records) -> tuple[FloatArray, FloatArray]:
    """σ_max (λ_1's rows) or σ_min (λ_3's) of the mechanism's own ``J⁻¹`` at
    :data:`SAMPLES` points of each stretch of any curve ``(k, SAMPLES)``, and λ there."""
    m = run.m
    s = np.linspace(0.0, 1.0, SAMPLES)
    ss = (rec.s0[:, None] + s[None, :] * (rec.s1 - rec.s0)[:, None]).ravel()
    pts = m.table_origin + m.carrier * run.curves.points(np.repeat(rec.motion, SAMPLES), ss)
    lam = np.sort(run.mech.postures(pts).amplification_factors, axis=1)
    lam = lam.reshape(rec.kind.size, SAMPLES, 3)
    least = np.array([LAYOUT.margins[r].name == "lambda_min" for r in rec.kind])
    return np.where(least[:, None], 1.0 / lam[..., 0], 1.0 / lam[..., 2]), lam


@settings(max_examples=3, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1))
def test_the_search_on_arcs_drops_monotone_pieces_alone(seed: int) -> None:
    """On random Orthoglides, λ's and the joints' rows on pieces of arcs and lines: the
    worst values with λ's monotone pieces dropped and the joint rows enclosed from the
    reach and joints alone are the full search's, bit for bit, with the kernel and with
    numpy's; within the search's tolerance (1e-6 of a joint, 1e-7 of λ's margins) above
    the least of 401 samples of the mechanism's own margin, and attained (not below it
    by more than the samples' spacing can hide)."""
    run, rec = _arc_case(seed)
    got = worsts(run, rec)
    mp = pytest.MonkeyPatch()
    for name in ("monotone_pieces", "monotone_ends"):  # no piece dropped
        mp.setattr(spatial_search, name,
                   lambda *a: (np.zeros(a[1].shape[0], dtype=bool),) * 2)
    mp.setattr(spatial_search, "enclose_reach_joints", _full_reach_joints)
    try:
        full = worsts(run, rec)
        mp.setattr(spatial_kernel, "compiled", None)
        numpy_full = worsts(run, rec)
    finally:
        mp.undo()
    assert np.array_equal(got[1], full[1]) and np.array_equal(got[0], full[0])
    assert np.array_equal(got[1], numpy_full[1])
    sampled = _curve_sampled(run, rec).min(axis=1)
    limit = got[2]
    margin = np.empty(rec.kind.size)
    for r in np.unique(rec.kind).tolist():
        sel = rec.kind == r
        name = LAYOUT.margins[r].name
        margin[sel] = (got[1][sel] / limit[sel] - 1.0 if name == "lambda_min"
                       else 1.0 - got[1][sel] / limit[sel] if name == "lambda_max"
                       else limit[sel] - got[1][sel])
    assert np.all(margin >= sampled - 1e-3 * np.maximum(1.0, np.abs(sampled)))
    assert np.all(margin <= sampled + TOL_ABS["rho"])


def _full_reach_joints(sp: SpatialRun, mech: object, idx: npt.NDArray[np.int64],
                       s0: FloatArray, s1: FloatArray
                       ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`enclose_reach_joints` read of the full enclosures."""
    *_, j_lo, j_hi, bb = enclose_joints(sp, idx, s0, s1)
    return bb.reach_lo, j_lo, j_hi


@settings(max_examples=3, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1))
def test_reach_joints_and_lambda_alone_are_the_full_enclosures(seed: int) -> None:
    """On random Orthoglides, pieces of arcs and lines and points of them: the reach
    margins and the joints enclosed alone, and the reach margins and λ's two margin rows
    enclosed alone, are the full enclosures' to the bit."""
    run, rec = _arc_case(seed)
    mech = run.mech
    assert isinstance(mech, OrthoglideMechanism)
    rows = [r for r, mg in enumerate(LAYOUT.margins) if mg.name in ("lambda_min", "lambda_max")]
    for a, b in ((rec.s0, rec.s1), (rec.s0, rec.s0)):
        got = enclose_reach_joints(run, mech, rec.motion, a, b)
        ref = _full_reach_joints(run, mech, rec.motion, a, b)
        for x, y in zip(got, ref, strict=True):
            assert np.array_equal(x, y, equal_nan=True)
        reach, lam = enclose_lambda(run, mech, rec.motion, a, b)
        lo, _ = run.enclose(rec.motion, a, b)
        assert np.array_equal(reach, ref[0], equal_nan=True)
        assert np.array_equal(lam, lo[rows])


@settings(max_examples=3, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1))
def test_the_open_rows_alone_are_the_full_enclosures_and_pave_alike(seed: int) -> None:
    """On random Orthoglides, pieces of arcs and lines: the rows a paving round still
    reads (the joints', λ's, or any, with the reach) enclosed alone are the full
    enclosures' to the bit, the others deciding nothing (the least and greatest
    doubles; every row where another is read, the speeds); and the paving of the
    program finds the same stretches as with every row enclosed."""
    from pkmcheck.validate.generic_pave import pave_pieces

    run, rec = _arc_case(seed)
    lo, hi = run.enclose(rec.motion, rec.s0, rec.s1)
    names = [mg.name for mg in LAYOUT.margins]
    groups = {"joints": [n.startswith("rho_") for n in names],
              "lambda": [n.startswith("lambda") for n in names],
              "both": [n.startswith(("rho_", "lambda")) for n in names],
              "speed": [n.startswith("speed") for n in names]}
    for need in groups.values():
        mask = np.array(need) | run.reach_rows
        got_lo, got_hi = enclose_lean(run, rec.motion, rec.s0, rec.s1, np.array(need))
        assert np.array_equal(got_lo[mask], lo[mask]) and np.array_equal(got_hi[mask], hi[mask])
        decide_nothing = np.all(got_lo[~mask] < -1e300) and np.all(got_hi[~mask] > 1e300)
        assert decide_nothing or (np.array_equal(got_lo, lo) and np.array_equal(got_hi, hi))
    got, _ = pave_pieces(run)
    mp = pytest.MonkeyPatch()
    mp.delattr(SpatialRun, "enclose_rows")
    try:
        ref, _ = pave_pieces(run)
    finally:
        mp.undo()
    assert got.kind.size > 0
    for x, y in ((got.kind, ref.kind), (got.motion, ref.motion), (got.s0, ref.s0),
                 (got.s1, ref.s1)):
        assert np.array_equal(x, y)

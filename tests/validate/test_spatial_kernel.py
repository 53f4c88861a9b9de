"""The Orthoglide's compiled fast pass (``_spatial.c``, :mod:`pkmcheck.validate.spatial_kernel`)
held to the numpy fast pass it replaces (the reference: the same accepted motions, the
same enclosures, the same reports to the byte) and to the brute-force oracle
(tests/support/spatial_oracle.py: a motion the kernel accepts violates nothing at dense
samples)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pkmcheck.curves import Paths
from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import MotionKind
from pkmcheck.kinematics import preset
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.mechanisms.parsed import Machine
from pkmcheck.timing import effective_feeds
from pkmcheck.validate import spatial_fast, spatial_kernel, validate_program
from pkmcheck.validate.machine_numbers import parse_machine
from pkmcheck.validate.spatial_enclose import numbers
from tests.support.spatial_oracle import PARALLEL_THRESHOLD, SERIAL_THRESHOLD, kinematics
from tests.support.spatial_toys import OrthoToy, spatial_machine

pytestmark = pytest.mark.skipif(spatial_kernel.compiled is None,
                                reason="the compiled kernel is not built")

FloatArray = npt.NDArray[np.float64]
L = 100.0


def _rotation(a: float, b: float, c: float) -> FloatArray:
    """A rotation by the angles ``a``, ``b``, ``c`` (rad) about X, Y and Z."""
    ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), \
        math.cos(c), math.sin(c)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    out: FloatArray = rz @ ry @ rx
    return out


def _mechanism(seed: int) -> OrthoglideMechanism:
    """An Orthoglide of random geometry: rails turned by up to 0.3 rad, origins moved,
    legs of 250–350 mm, any working modes (the assembly mode theirs at the origin)."""
    rng = np.random.default_rng(seed)
    dirs = (_rotation(*rng.uniform(-0.3, 0.3, 3)) @ np.eye(3)).T
    mech = OrthoglideMechanism(
        rail_origins=rng.uniform(-40.0, 40.0, (3, 3)) - 300.0 * np.eye(3),
        rail_directions=dirs, leg_lengths=rng.uniform(250.0, 350.0, 3),
        working_modes=rng.choice([-1.0, 1.0], 3), assembly_mode=1)
    # the assembly mode the legs have at the origin (both occur)
    tau = 1 if mech.postures(np.zeros((1, 3))).parallel_measure[0] > 0 else -1
    return replace(mech, assembly_mode=tau)


def _machine(mech: OrthoglideMechanism, seed: int, around: FloatArray | None = None
             ) -> Machine:
    """A machine on ``mech``: random joint limits, or those of the middle 80 % of the
    joints at the points ``around`` ``(n, 3)``; random λ bounds and joint speeds."""
    rng = np.random.default_rng(seed + 1)
    lo = rng.uniform(-380.0, -250.0, 3)
    limits = np.stack([lo, lo + rng.uniform(60.0, 200.0, 3)], axis=1)
    if around is not None:
        rho, _ = mech.inverse_kinematics(around)
        limits = np.nanquantile(rho, [0.1, 0.9], axis=0).T
    return spatial_machine(mech, limits, lambda_bounds=(float(rng.uniform(0.2, 0.4)),
                                                        float(rng.uniform(2.0, 3.0))),
                           max_joint_speed=rng.uniform(1e4, 5e4, 3))


def _boxes(seed: int, k: int) -> tuple[FloatArray, FloatArray]:
    rng = np.random.default_rng(seed + 2)
    lo = rng.uniform(-40.0, 40.0, (k, 3))
    wide = rng.random((k, 1)) < 0.9  # a tenth of points (degenerate boxes)
    return lo, lo + rng.uniform(0.0, 12.0, (k, 3)) * wide


def _close(a: FloatArray, b: FloatArray, rtol: float, scale: float = 1.0) -> bool:
    """The same infinities and NaNs, and the finite values within ``rtol`` of the
    greater of ``|a|`` and ``scale`` (the joints' rows are differences of values of
    the order of the rails' offsets, 1000 mm: their rounding is of that order)."""
    fin = np.isfinite(a)
    if not (np.array_equal(fin, np.isfinite(b)) and np.array_equal(np.isnan(a), np.isnan(b))):
        return False
    return bool(np.all(np.abs(a[fin] - b[fin]) <= rtol * np.maximum(scale, np.abs(a[fin]))))


@settings(max_examples=12, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1))
def test_tiles_are_the_numpy_enclosures(seed: int) -> None:
    """On random Orthoglides and 3,000 random boxes (a tenth of them points): the same
    decisions, ``J⁻¹``'s entries and the joints' bounds to the bit (the same
    expressions), λ within 1e-9 relative and never inside numpy's (the kernel's Jacobi
    singular values have a wider Weyl radius, 1e-13 of the norm)."""
    lo, hi = _boxes(seed, 3000)
    m = _machine(_mechanism(seed), seed, around=lo)
    nums = numbers(m)
    ref = spatial_fast._tile_enclosures(m.mechanism, nums, lo, hi)  # type: ignore[arg-type]
    got = spatial_kernel.tile_enclosures(m.mechanism, nums, lo, hi)  # type: ignore[arg-type]
    assert np.array_equal(got.ok, ref.ok)
    assert 0 < ref.ok.sum() < 3000  # decisions both ways
    fin = np.isfinite(ref.inv_lo)
    assert np.array_equal(np.isfinite(got.inv_lo), fin)
    assert _close(got.inv_lo, ref.inv_lo, 1e-13)
    assert _close(got.inv_hi, ref.inv_hi, 1e-13)
    for r in (0, 1, 2, 3, 4, 5, 8):  # joints and their least margin
        assert _close(got.objectives[r], ref.objectives[r], 1e-13, 1e3), r
    _lambda_rows(got.objectives, ref.objectives)


def _lambda_rows(got: FloatArray, ref: FloatArray) -> None:
    """The λ rows (6: λ_1, 7: −λ_3, lower bounds) of the kernel's objectives ``got``
    ``(9, k)``: never above numpy's ``ref``, and within 1e-9 of them wherever λ_3's
    bound is below 10 (where a bound λ_max decides; beyond, 1/(σ_min − r) for σ_min
    near the Weyl radius r amplifies the kernel's 1e-13 wider radius without limit)."""
    for r in (6, 7):
        x, y = ref[r], got[r]
        with np.errstate(invalid="ignore"):
            assert not np.any(y > x + 1e-15 * np.abs(x)), r
        near = np.isfinite(x) & (np.abs(x) < 10.0)
        assert np.all(np.abs(y[near] - x[near]) <= 1e-9 * np.maximum(1.0, np.abs(x[near]))), r

@settings(max_examples=12, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1))
def test_lambda_line_bounds_are_the_tiles_lambda_rows(seed: int) -> None:
    """λ's worst-value search's bound over 3,000 pieces of 300 random lines (a tenth of
    them points, ``s0 = s1``, and pieces either way along their line): to the bit the
    tiles' λ rows over the box of each piece's ends, read as the search reads them
    (``λ_1/λ_min − 1`` or ``1 − λ_3/λ_max``, NaN as ``−∞``, ``±∞`` as the largest finite
    float), rows of both kinds and boxes where a leg's reach is not proven (``J⁻¹``
    unbounded: λ_1's bound 0, so −1, and λ_3's +∞, so −DBL_MAX) among them."""
    rng = np.random.default_rng(seed + 3)
    m = _machine(_mechanism(seed), seed)
    nums = numbers(m)
    w = rng.uniform(-40.0, 40.0, (300, 3))
    # a fifth of the lines run 600 mm and more: out of some leg's reach along them
    v = rng.uniform(-60.0, 60.0, (300, 3)) * np.where(rng.random((300, 1)) < 0.2, 10.0, 1.0)
    least = rng.random(300) < 0.5
    line = rng.integers(0, 300, 3000)
    s0 = rng.uniform(0.0, 1.0, 3000)
    s1 = np.where(rng.random(3000) < 0.1, s0, rng.uniform(0.0, 1.0, 3000))
    p0, p1 = w[line] + s0[:, None] * v[line], w[line] + s1[:, None] * v[line]
    obj = spatial_kernel.tile_enclosures(m.mechanism, nums, np.minimum(p0, p1),
                                         np.maximum(p0, p1)).objectives
    lam_min, lam_max = nums.lam_bounds
    with np.errstate(invalid="ignore"):
        ref = np.nan_to_num(np.where(least[line], obj[6] / lam_min - 1.0,
                                     1.0 + obj[7] / lam_max), nan=-np.inf)
    got = spatial_kernel.lambda_line_bounds(m.mechanism, nums, w, v, least, line, s0, s1)
    assert np.array_equal(got.view(np.int64), ref.view(np.int64))  # the bits, ±0 too
    on_least = least[line]
    assert np.any(on_least & np.isfinite(obj[6]) & (obj[6] > 0.0))
    assert np.any(~on_least & np.isfinite(obj[7]))
    unbounded = np.isneginf(obj[7]) & ~on_least
    assert np.any(unbounded) and np.all(got[unbounded] == -np.finfo(np.float64).max)
    with pytest.raises(IndexError):
        spatial_kernel.lambda_line_bounds(m.mechanism, nums, w, v, least,
                                          np.array([0, 300]), s0[:2], s1[:2])


@settings(max_examples=12, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1))
def test_line_boxes_are_the_box_pass(seed: int) -> None:
    """Straight motions (3,000, some of no length, feeds up to 2e4 mm/min) decided by
    their own boxes: the same accepted motions and the same summary bounds as the numpy
    box pass (λ rows within 1e-9), and the tiled motions' bounds from their block's
    ``J⁻¹`` as numpy's."""
    rng = np.random.default_rng(seed + 3)
    a = rng.uniform(-30.0, 30.0, (3000, 3))
    m = replace(_machine(_mechanism(seed), seed, around=a),
                carrier=float(rng.choice([-1.0, 1.0])))  # a ↦ −a: the same joints' spread
    nums = numbers(m)
    e = a + rng.normal(0.0, 4.0, (3000, 3)) * (rng.random((3000, 1)) < 0.95)
    length = np.linalg.norm(e - a, axis=1)
    feed = rng.uniform(100.0, 2e4, 3000)

    class Ends:
        start, end = a, e

    ok, obj = spatial_kernel.line_boxes(m, nums, a, e, length, feed)
    blk_lo, blk_hi = _boxes(seed, 50)
    enc = spatial_fast._tile_enclosures(m.mechanism, nums, blk_lo, blk_hi)  # type: ignore[arg-type]
    cell = rng.integers(0, 50, 3000)
    tiles = spatial_fast._Tiles(np.ones(3000, bool), cell,
                                np.nan_to_num(enc.objectives, nan=-np.inf),
                                enc.inv_lo.reshape(-1, 3, 3), enc.inv_hi.reshape(-1, 3, 3))
    tiled = spatial_kernel.tiled_objectives(m, nums, a, e, cell, tiles.inv_lo, tiles.inv_hi,
                                            tiles.lower[6:8, cell])
    kernel, spatial_kernel.compiled = spatial_kernel.compiled, None  # numpy's alone
    try:
        ref_ok, ref_obj = spatial_fast._box_pass(m, nums, Ends, np.arange(3000),  # type: ignore[arg-type]
                                                 length, feed)
        ref_tiled = spatial_fast._tiled_objectives(m, nums, Ends, np.arange(3000),  # type: ignore[arg-type]
                                                   cell, tiles)
    finally:
        spatial_kernel.compiled = kernel
    assert 0 < ok.sum() < 3000  # decisions both ways
    assert np.array_equal(ok, ref_ok)
    for r in range(9):
        if r not in (6, 7):
            assert _close(obj[r], ref_obj[r], 1e-13, 1e3), r
        assert _close(tiled[r], ref_tiled[r], 1e-13, 1e3), r
    _lambda_rows(obj, ref_obj)


def _raster(rows: int, per_row: int, x0: float, y0: float, step: float, dx: float,
            z: float, feeds: tuple[float, float]) -> str:
    """A surfacing raster of ``rows × per_row`` short G1 moves of ``dx`` mm, rows
    ``step`` mm apart, at ``feeds[0]`` but every third row at ``feeds[1]``, an arc
    between rows."""
    out = [f"G0 X{x0} Y{y0} Z{z}", f"G1 F{feeds[0]}"]
    for r in range(rows):
        y = y0 + r * step
        out.append(f"F{feeds[1] if r % 3 == 2 else feeds[0]}")
        out.extend(f"X{x0 + dx * k:.3f} Y{y:.3f} Z{z + 0.3 * math.sin(k / 9):.4f}"
                   for k in range(per_row))
        out.append(f"G2 X{x0 + dx * (per_row - 1):.3f} Y{y + step / 2:.3f} J{step / 4:.3f}")
        out.append(f"G1 X{x0:.3f}")
    return "\n".join([*out, "M2", ""])


def _both(m: Machine, text: str) -> tuple[str, str, int]:
    """The report of ``text`` on ``m`` with the kernel and with numpy's fast pass alone
    (JSON), and how many motions the kernel's fast pass accepts."""
    program = interpret(text, m.description)
    paths = Paths.of(program.motions)
    feeds = effective_feeds(program.motions, m.description.rapid_rate, paths.length)
    fast = spatial_fast.fast_pass(m, numbers(m), program.motions, paths.length, feeds)
    with_kernel = validate_program(program, m).model_dump_json()
    kernel, spatial_kernel.compiled = spatial_kernel.compiled, None
    try:
        without = validate_program(program, m).model_dump_json()
    finally:
        spatial_kernel.compiled = kernel
    return with_kernel, without, int(fast.accepted.sum())


@pytest.mark.parametrize("carrier", [1.0, -1.0])
def test_reports_are_the_numpy_fast_passes_on_the_preset(carrier: float) -> None:
    """The preset ``orthoglide`` (joint speeds lowered to 3,000 mm/min), carrying the
    tool or the part: a raster of 6,000 short moves that leaves the joint cube (on +X,
    or −X when the part moves) and runs every third row at 3,200 mm/min gives the same
    report with the kernel as with numpy's fast pass, to the byte (violations, worst
    values, summary), the kernel accepting most moves."""
    m = replace(parse_machine(preset("orthoglide")), max_joint_speed=np.full(3, 3000.0),
                carrier=carrier)
    text = _raster(12, 500, -40.0, -50.0, 8.0, 0.4, 5.0, (2500.0, 3200.0))
    with_kernel, without, accepted = _both(m, text)
    assert accepted > 2000
    assert '"joint_limit"' in with_kernel and '"joint_speed"' in with_kernel
    assert with_kernel == without


def test_what_the_kernel_accepts_the_oracle_finds_valid() -> None:
    """An Orthoglide of the oracle's toy geometry (three legs of 100 mm on rails along
    X, Y, Z through the origin), a raster crossing ρ_2's upper limit and ρ_1's speed
    every third row: every straight motion the kernel's fast pass accepts holds every
    check at 33 samples by the oracle's own kinematics, the oracle finds violations
    among the others, and the report is numpy's."""
    geometry = dict(rail_origins=np.zeros((3, 3)), rail_directions=np.eye(3),
                    leg_lengths=np.full(3, L), working_modes=np.ones(3), assembly_mode=1)
    m = spatial_machine(OrthoglideMechanism(**geometry),  # type: ignore[arg-type]
                        ((-150.0, 50.0), (-130.0, -88.0), (-150.0, 50.0)),
                        lambda_bounds=(0.3, 3.0), max_joint_speed=(1600.0, 1e5, 1e5))
    toy = OrthoToy(np.zeros((3, 3)), L, np.ones(3))
    text = _raster(12, 500, -25.0, -10.0, 3.0, 0.05, 1.0, (1500.0, 1700.0))
    program = interpret(text, m.description)
    motions = program.motions
    paths = Paths.of(motions)
    feeds = effective_feeds(motions, m.description.rapid_rate, paths.length)
    fast = spatial_fast.fast_pass(m, numbers(m), motions, paths.length, feeds)
    lines = np.flatnonzero(motions.kind < MotionKind.ARC)
    s = np.linspace(0.0, 1.0, 33)
    a, e = motions.start[lines], motions.end[lines]
    pts = m.table_origin + a[:, None, :] + s[None, :, None] * (e - a)[:, None, :]
    k = kinematics(toy, pts.reshape(-1, 3))
    length = np.linalg.norm(e - a, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        pdot = np.where(length[:, None] > 0, (e - a) / length[:, None], 0.0) * feeds[lines, None]
        rate = np.abs(np.linalg.solve(k.jac, np.repeat(pdot, s.size, axis=0)[:, :, None]))[..., 0]
        bad = (~k.reach | np.any((k.rho < m.limits[:, 0]) | (k.rho > m.limits[:, 1]), axis=1)
               | (k.lam[:, 0] <= m.lambda_bounds[0]) | (k.lam[:, 2] >= m.lambda_bounds[1])
               | (k.parallel < PARALLEL_THRESHOLD) | np.any(k.serial < SERIAL_THRESHOLD, axis=1)
               | np.any(rate > m.max_joint_speed * (1 + 1e-9), axis=1))
    violating = bad.reshape(lines.size, s.size).any(axis=1)
    accepted = fast.accepted[lines]
    assert accepted.sum() > 2000 and violating.sum() > 500
    assert not np.any(accepted & violating)
    with_kernel, without, _ = _both(m, text)
    assert with_kernel == without

"""Placement search on programs with known answers, against an independent brute force."""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.fit import FitResult, fit_program, xy_margin
from pkmcheck.fit.region import inside
from pkmcheck.gcode import interpret
from pkmcheck.kinematics import MachineDescription, load_machine, preset
from pkmcheck.pipeline import machine_for_request
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine, useful_zone
from tests.fit.oracle import Oracle, dense_points

PROGRAMS = Path(__file__).parent / "programs"
REPO = Path(__file__).resolve().parents[2]
CORPUS = REPO.parent / "shared" / "gcode-corpus"

ISOTROPIC = preset("isotropic")
#: the isotropic useful zone's side (``pkmcheck zone``): both joints travel this much
ZONE_SIDE = 467.571


@cache
def fitted(name: str, machine: str = "isotropic", rotate: bool = False) -> FitResult:
    m = ISOTROPIC if machine == "isotropic" else load_machine(REPO / "samples" / machine)
    return fit_program((PROGRAMS / name).read_bytes(), m, name=name, rotate=rotate)


def oracle_for(name: str, machine: MachineDescription) -> tuple[Oracle, np.ndarray, np.ndarray]:
    """The oracle at zero offset and the box of shifts that keep the program's extent
    inside the box of the useful workspace (machine coordinates)."""
    resolved = resolve_machine(machine)
    text = (PROGRAMS / name).read_bytes()
    program = interpret(text, resolved, name=name)
    moved = interpret(text, machine_for_request(resolved, offset=(100, 100, 0)), name=name)
    pts, wts = dense_points(program.motions, moved.motions)
    boundary = useful_zone(resolved).boundary  # table points
    sign = -1.0 if resolved.carrier == "table" else 1.0
    ws = sign * (boundary - np.asarray(resolved.table_origin))
    moving = pts[wts == 1.0]
    lo = ws.min(axis=0) - moving.min(axis=0)
    hi = ws.max(axis=0) - moving.max(axis=0)
    return Oracle(resolved, pts, wts), lo, hi


def check_fit(name: str, result: FitResult, machine: MachineDescription, step: float) -> None:
    assert result.fits, result.reason
    assert result.report.ok
    assert result.offset is not None and result.region is not None
    # the report is the certified validator's at that offset, and agrees with a new run
    again = machine_for_request(machine, offset=result.offset)
    report = validate_program(interpret((PROGRAMS / name).read_bytes(), again, name=name), again)
    assert report.ok
    assert xy_margin(report) == pytest.approx(result.margin_mm, abs=1e-6)
    z = f" Z{result.offset[2]:.3f}" if result.offset[2] else ""
    assert result.gcode == (
        f"G21 G10 L2 P1 X{result.offset[0]:.3f} Y{result.offset[1]:.3f}{z}"
    )
    # the margin is the best one within 0.5 mm or 1 %, by brute force over shifts
    oracle, lo, hi = oracle_for(name, machine)
    _, best = oracle.best(lo, hi, step)
    assert result.margin_mm is not None
    tolerance = max(0.5, 0.01 * best)
    assert result.margin_mm >= best - tolerance
    assert result.margin_mm <= best + tolerance
    # the oracle's margin at the offset found is the certified one (dense sampling)
    at = oracle.margins(np.array([result.offset[:2]]))[0]
    assert at == pytest.approx(result.margin_mm, abs=0.05)
    # the region holds the offset; its boundary is where the margin crosses zero
    poly = np.asarray(result.region.polygon)
    assert inside(poly, np.asarray(result.offset[:2]))
    assert poly[0].tolist() == poly[-1].tolist()
    vertices = poly[:: max(1, poly.shape[0] // 24)]
    values = oracle.margins(vertices)
    lipschitz = 3.0  # |grad rho| < 1/lambda_min on the useful zone
    assert np.all(np.isfinite(values))
    assert np.all(np.abs(values) <= lipschitz * 0.5)


def test_far_pocket_fits_after_a_large_shift() -> None:
    at_zero = validate_program(
        interpret((PROGRAMS / "far-pocket.ngc").read_bytes(), ISOTROPIC), ISOTROPIC
    )
    assert not at_zero.ok
    result = fitted("far-pocket.ngc")
    check_fit("far-pocket.ngc", result, ISOTROPIC, step=16.0)
    assert result.offset is not None
    assert np.hypot(result.offset[0], result.offset[1]) > 400.0


def test_ring_of_holes_around_a_far_centre() -> None:
    result = fitted("far-ring.ngc")
    check_fit("far-ring.ngc", result, ISOTROPIC, step=16.0)
    assert result.offset is not None
    # the ring's centre (500, -300) is moved near the table's middle
    assert abs(result.offset[0] + 500.0) < 150.0 and abs(result.offset[1] - 300.0) < 150.0


def test_diagonal_slot_longer_than_the_inscribed_square_fits() -> None:
    zone = useful_zone(resolve_machine(ISOTROPIC))
    assert 297.0 * np.sqrt(2.0) > zone.inscribed_square.side
    check_fit("diagonal-slot.ngc", fitted("diagonal-slot.ngc"), ISOTROPIC, step=4.0)


def test_semicircle() -> None:
    check_fit("semicircle.ngc", fitted("semicircle.ngc"), ISOTROPIC, step=16.0)


def test_square_larger_than_the_zone_does_not_fit() -> None:
    result = fitted("big-square.ngc")
    assert not result.fits
    assert result.region is None
    assert not result.report.ok
    assert result.offset is not None and result.margin_mm is not None
    assert result.margin_mm < 0.0
    match = re.fullmatch(
        r"the part needs ρ([₁₂]) to travel (\d+\.\d) mm; the useful zone gives (\d+\.\d) mm, "
        r"(\d+\.\d) mm too little \(it would take a smaller part, the program split in pieces, "
        r"or a machine with longer joint travel\)",
        result.reason or "",
    )
    assert match, result.reason
    axis = "rho1" if match.group(1) == "₁" else "rho2"
    joints = result.report.summary.joints
    assert joints is not None
    assert float(match.group(2)) == pytest.approx(joints[axis][1] - joints[axis][0], abs=0.05)
    assert float(match.group(2)) > 500.0
    assert float(match.group(4)) == pytest.approx(
        float(match.group(2)) - float(match.group(3)), abs=0.11)
    assert float(match.group(3)) == pytest.approx(ZONE_SIDE, abs=0.05)
    # the brute force finds no valid shift either
    oracle, lo, hi = oracle_for("big-square.ngc", ISOTROPIC)
    xs = np.linspace(lo[0] - 100, hi[0] + 100, 25)
    ys = np.linspace(lo[1] - 100, hi[1] + 100, 25)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    assert np.max(oracle.margins(grid)) < 0.0


def test_long_slot_fits_only_turned() -> None:
    plain = fitted("long-slot.ngc")
    assert not plain.fits
    assert plain.reason == (
        "the part needs ρ₁ to travel 480.0 mm; the useful zone gives 467.6 mm, 12.4 mm too "
        "little (it would take a smaller part, the program split in pieces, or a machine "
        "with longer joint travel)")
    turned = fitted("long-slot.ngc", rotate=True)
    assert turned.fits and turned.report.ok
    assert turned.gcode is not None and turned.gcode.endswith(f" R{turned.rotation_deg:.3f}")
    # a slot along X turned by about ±40° or ±140° (the slot is symmetric)
    assert 25.0 < abs(turned.rotation_deg) % 180.0 < 155.0
    assert turned.margin_mm is not None and turned.margin_mm > 50.0


def test_wide_limits_region_is_cut_by_the_lambda_bounds() -> None:
    """With joint limits wider than the useful zone, λ decides where the part may go."""
    machine = load_machine(REPO / "samples" / "wide-limits.json")
    result = fitted("far-pocket.ngc", "wide-limits.json")
    assert result.fits and result.report.ok
    assert result.offset is not None and result.region is not None
    oracle, _, _ = oracle_for("far-pocket.ngc", machine)
    poly = np.asarray(result.region.polygon)
    values = oracle.margins(poly[:: max(1, poly.shape[0] // 24)])
    # on the boundary the program is just valid or just invalid; where the oracle says
    # "invalid" (-inf) it is λ or a singularity, not a joint limit: a step inward is valid
    centre = np.asarray(result.offset[:2])
    cut = ~np.isfinite(values)
    assert cut.any(), "the joint limits alone bound this region"
    inward = poly[:: max(1, poly.shape[0] // 24)][cut]
    inward = inward + 1.5 * (centre - inward) / np.hypot(*(centre - inward).T)[:, None]
    assert np.all(np.isfinite(oracle.margins(inward)))
    zone = fitted("far-pocket.ngc")
    assert zone.region is not None
    assert result.region.area_mm2 != pytest.approx(zone.region.area_mm2, rel=0.01)


@pytest.mark.skipif(not CORPUS.is_dir(), reason="the shared G-code corpus is not here")
def test_corpus_program_that_does_not_fit() -> None:
    path = CORPUS / "gsender__KB-17_test.gcode"
    result = fit_program(path.read_bytes(), ISOTROPIC, name=path.name)
    assert not result.fits
    assert result.reason is not None
    assert result.reason.startswith("the part needs ρ₂ to travel ")
    assert "; the useful zone gives 467.6 mm, " in result.reason
    assert len(result.report.events) < 20


@pytest.mark.skipif(not CORPUS.is_dir(), reason="the shared G-code corpus is not here")
def test_corpus_program_that_fails_at_zero_fits_moved() -> None:
    path = CORPUS / "mattvenn-cad__drill.ngc"
    data = path.read_bytes()
    at_zero = validate_program(interpret(data, ISOTROPIC, name=path.name), ISOTROPIC)
    assert not at_zero.ok
    result = fit_program(data, ISOTROPIC, name=path.name)
    assert result.fits and result.report.ok
    assert result.margin_mm is not None and result.margin_mm > 0.0
    assert result.region is not None and result.offset is not None
    assert inside(np.asarray(result.region.polygon), np.asarray(result.offset[:2]))


def test_tool_change_by_g53_stays_where_the_machine_puts_it() -> None:
    result = fitted("tool-change.ngc")
    check_fit("tool-change.ngc", result, ISOTROPIC, step=16.0)
    # the G53 moves end at machine (-150, -150) whatever the offset
    motions = interpret(
        (PROGRAMS / "tool-change.ngc").read_bytes(),
        machine_for_request(ISOTROPIC, offset=result.offset),
    ).motions
    assert motions.end[0, :2].tolist() == [-150.0, -150.0]
    assert motions.line[8] == 12 and motions.end[8, :2].tolist() == [-150.0, -150.0]


def test_fixed_move_off_the_table_fits_nowhere() -> None:
    result = fitted("far-tool-change.ngc")
    assert not result.fits and result.region is None
    assert result.reason is not None
    assert result.reason.startswith(
        "the motion at line 4 does not move with the work offset (a G53 move, a move between "
        "stored positions or from the initial position) and is invalid wherever the part is: "
        "leg 1 cannot reach"
    )


@pytest.mark.slow
@pytest.mark.skipif(not CORPUS.is_dir(), reason="the shared G-code corpus is not here")
def test_every_corpus_program_failing_at_zero(request: pytest.FixtureRequest) -> None:
    """Each corpus program invalid at zero offset either fits, certified, with its offset in
    its region, or fits nowhere with a reason and an invalid report at the least bad one.
    (With ``--slow`` only: the two corpus tests above are its CI-sized run.)"""
    from pkmcheck.errors import GcodeError

    if not request.config.getoption("--slow"):
        pytest.skip("the whole corpus runs with --slow")

    resolved = resolve_machine(ISOTROPIC)
    outcomes = {}
    for path in sorted(p for p in CORPUS.glob("*") if p.suffix in {".nc", ".ngc", ".gcode"}):
        data = path.read_bytes()
        try:
            at_zero = validate_program(interpret(data, resolved, name=path.name), resolved)
        except GcodeError:
            continue
        if at_zero.ok:
            continue
        result = fit_program(data, ISOTROPIC, name=path.name)
        outcomes[path.name] = result.fits
        if result.fits:
            assert result.report.ok and result.region is not None and result.offset is not None
            assert inside(np.asarray(result.region.polygon), np.asarray(result.offset[:2]))
        else:
            assert not result.report.ok and result.reason and result.region is None
    assert len(outcomes) >= 5
    assert any(outcomes.values()) and not all(outcomes.values())


def _certified_margin(source: str, offset: tuple[float, float, float]) -> tuple[bool, float]:
    at = machine_for_request(ISOTROPIC, offset=offset)
    report = validate_program(interpret(source, at), resolve_machine(at))
    margin = xy_margin(report)
    assert margin is not None
    return report.ok, margin


@pytest.mark.parametrize(("name", "wanted"), [("far-pocket.ngc", 1.0), ("far-pocket.ngc", 20.0),
                                               ("line-dips-out.ngc", 1.0)])
def test_nearest_is_the_smallest_move_with_the_margin_asked_for(name: str, wanted: float) -> None:
    source = (REPO / "samples" / name).read_text()
    best = fit_program(source, ISOTROPIC)
    near = fit_program(source, ISOTROPIC, nearest=True, margin_wanted=wanted)
    assert near.fits and near.nearest and near.offset is not None and near.shift is not None
    assert near.margin_mm is not None and near.margin_mm >= wanted
    assert near.shift == pytest.approx(near.offset[:2])  # from offset zero
    assert near.report == validate_program(
        interpret(source, machine_for_request(ISOTROPIC, offset=near.offset)),
        resolve_machine(machine_for_request(ISOTROPIC, offset=near.offset)))
    dist = float(np.hypot(*near.shift))
    assert best.shift is not None and dist < float(np.hypot(*best.shift))
    # nearly the nearest: 3 mm less of the same move no longer keeps the margin
    short = np.asarray(near.shift) * max(0.0, 1.0 - 3.0 / dist)
    ok, margin = _certified_margin(source, (float(short[0]), float(short[1]), 0.0))
    assert not ok or margin < wanted


def test_nearest_of_a_program_that_fits_already_is_no_move() -> None:
    source = (REPO / "samples" / "pocket-mm.ngc").read_text()
    near = fit_program(source, ISOTROPIC, nearest=True)
    assert near.fits and near.shift == (0.0, 0.0) and near.offset == (0.0, 0.0, 0.0)


def test_the_least_bad_placement_is_never_worse_than_where_the_part_is(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import pkmcheck.fit.place as fit
    from pkmcheck.fit.search import SearchResult

    source = (REPO / "samples" / "big-square.ngc").read_text()
    _, here = _certified_margin(source, (0.0, 0.0, 0.0))
    honest = fit_program(source, ISOTROPIC)
    assert not honest.fits and honest.margin_mm is not None and honest.margin_mm >= here
    # a search whose least bad shift is far worse than no shift at all
    monkeypatch.setattr(fit, "search", lambda model, smp: SearchResult(
        False, np.array([900.0, -900.0]), -1e3, None, None, None))
    worse = fit_program(source, ISOTROPIC)
    assert worse.offset == (0.0, 0.0, 0.0) and worse.shift == (0.0, 0.0)
    assert worse.margin_mm == pytest.approx(here)
    assert worse.gcode == "G21 G10 L2 P1 X0.000 Y0.000"


@pytest.mark.skipif(not CORPUS.is_dir(), reason="the shared G-code corpus is not here")
def test_a_corpus_program_that_fits_nowhere_keeps_its_own_offset_when_that_is_less_bad() -> None:
    # ugs__square.nc fits nowhere; the search's least bad shift had a certified margin of
    # −471 mm against −304 mm where the part already was: the answer is that offset now
    path = CORPUS / "ugs__square.nc"
    source = path.read_bytes()
    result = fit_program(source, ISOTROPIC, name=path.name)
    ok, here = _certified_margin(source.decode(), (0.0, 0.0, 0.0))
    assert not ok and not result.fits
    assert result.margin_mm is not None and result.margin_mm >= here - 1e-9
    assert here == pytest.approx(-304.1, abs=0.1)


def test_z_beyond_its_travel_is_the_reason_no_placement_fits() -> None:
    # 10 mm below the isotropic machine's Z travel [-150, 150]: the check's declaration
    # says it leaves the Z travel, which no XY placement changes
    from pkmcheck.pipeline import fit
    from pkmcheck.request import PlacementRequest

    result = fit(PlacementRequest(program=b"G1 X10 F600\nG1 Z-160\n",
                                  machine=load_machine("isotropic"), name="z.ngc")).result
    assert not result.fits
    assert result.reason == (
        "Z leaves its travel: the program goes from z = -160.000 to 0.000 mm (machine) and "
        "the Z travel is [-150, 150] mm; no XY placement changes that (change the Z offset "
        "or the tool length)")

"""Ranges of parameters, the designs they make, and impossible ranges refused with the
parameter named (exit status 2, before any cluster starts)."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.cli.main import main
from pkmcheck.design import build_designs, evaluate_design, parse_range
from pkmcheck.errors import ClusterError, OptionError
from pkmcheck.kinematics.machine import preset
from pkmcheck.zone import useful_zone


def test_range_values() -> None:
    r = parse_range("length", "200:400:5")
    np.testing.assert_array_equal(r.values, [200.0, 250.0, 300.0, 350.0, 400.0])
    assert parse_range("rail_angle_deg", "-45").values.tolist() == [-45.0]
    assert parse_range("lambda_max", "3:3:1").values.tolist() == [3.0]


@pytest.mark.parametrize(
    ("argv", "named", "says"),
    [
        (["--length", "-5:10:3"], "--length", "must be > 0"),
        (["--length", "0"], "--length", "must be > 0"),
        (["--rail-distance", "0:100:2"], "--rail-distance", "must be > 0"),
        (["--rail-bearing-deg", "10:-10:3"], "--rail-bearing-deg", "bounds reversed"),
        (["--length", "400:300:2"], "--length", "bounds reversed"),
        (["--rail-angle-deg", "90:0:3"], "--rail-angle-deg", "bounds reversed"),
        (["--length", "300:400:0"], "--length", "COUNT must be at least 1"),
        (["--length", "300:400:1"], "--length", "COUNT 1 takes one value"),
        (["--length", "300:400"], "--length", "expected START:STOP:COUNT"),
        (["--length", "a:b:2"], "--length", "expected numbers"),
        (["--length", "300:400:2.5"], "--length", "expected a whole number"),
        (["--length", "300:inf:2"], "--length", "expected finite values"),
        (["--lambda-min", "0.5", "--lambda-max", "0.4"], "--lambda-min",
         "must stay below lambda_max"),
        (["--lambda-max", "0.2:3:2"], "--lambda-max", "must stay below lambda_max"),
        (["--lambda-min", "-1:0.3:2"], "--lambda-min", "must be > 0"),
        (["--machine", "ppp"], "--machine", "'prr2'"),
        (["--machine", "samples/wide-limits.json"], "--machine", "own joint limits"),
        (["--length", "300", "--length", "400"], "--length", "given twice"),
        (["--scheduler", "tcp://127.0.0.1:9", "--workers", "2"], "--workers",
         "sizes the LocalCluster"),
    ],
)
def test_impossible_ranges_name_the_parameter(
    argv: list[str], named: str, says: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["design", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"pkmcheck: error: option '{named}': ")
    assert says in err and "Traceback" not in err


def test_too_many_designs_are_refused_before_any_is_built() -> None:
    ranges = [parse_range("length", "100:400:200"), parse_range("lambda_max", "2:4:100")]
    with pytest.raises(OptionError, match="20,000 designs"):
        build_designs([preset("isotropic")], ranges)


def test_varied_design_geometry() -> None:
    """Rail 2 moved along the base's direction from O_1, its angle and the bounds set."""
    designs = build_designs([preset("isotropic")], [
        parse_range("rail_distance", "200:400:2"), parse_range("rail_angle_deg", "60"),
        parse_range("lambda_max", "2.5"),
    ])
    assert [d.machine.name for d in designs] == ["isotropic-0", "isotropic-1"]
    # O_2 = (400, -400) in the base: the direction (1, -1)/√2 scaled to 200 and 400 mm
    s = 1 / math.sqrt(2)
    for d, dist in zip(designs, (200.0, 400.0), strict=True):
        np.testing.assert_allclose(d.machine.legs[1].rail_origin, (dist * s, -dist * s),
                                   rtol=1e-15)
        assert d.machine.legs[1].rail_angle_deg == 60.0
        assert d.machine.legs[0].rail_angle_deg == 0.0
        assert d.machine.lambda_bounds == (1 / 3, 2.5)
        assert d.rail_distance == pytest.approx(dist, rel=1e-15)


def test_rail_turned_about_the_first() -> None:
    """The isotropic preset's O_2 bears −45° from O_1; turned to 0° at its own distance
    it lies on the x axis, 400·√2 mm out, where the biglide has it."""
    (base,) = build_designs([preset("isotropic")], [])
    assert base.rail_bearing_deg == pytest.approx(-45.0, abs=1e-12)
    designs = build_designs([preset("isotropic")], [parse_range("rail_bearing_deg", "-90:0:3")])
    assert [d.rail_bearing_deg for d in designs] == [-90.0, -45.0, 0.0]
    np.testing.assert_allclose(designs[0].machine.legs[1].rail_origin,
                               (0.0, -400 * math.sqrt(2)), atol=1e-9)
    np.testing.assert_allclose(designs[2].machine.legs[1].rail_origin,
                               preset("biglide").legs[1].rail_origin, atol=1e-9)
    assert designs[1].machine == preset("isotropic")  # −45°: the preset, unchanged
    for d in designs:
        assert d.rail_distance == pytest.approx(400 * math.sqrt(2), rel=1e-15)
        assert d.machine.legs[1].rail_angle_deg == 90.0


def test_a_scaled_preset_has_the_scaled_table() -> None:
    """Legs and rails both ¾ of the isotropic preset's: the same mechanism at ¾ scale, so
    the inscribed square is ¾ as wide and λ (dimensionless) is unchanged, within the
    zone's stated tolerance (0.1 % of the side)."""
    design = build_designs([preset("isotropic")], [
        parse_range("length", "300"), parse_range("rail_distance", str(300 * math.sqrt(2))),
    ])[0]
    result = evaluate_design(design)
    reference = useful_zone(preset("isotropic"))
    assert result.status == "ok"
    assert result.square_side == pytest.approx(0.75 * reference.inscribed_square.side,
                                               rel=1e-3)
    assert result.zone_side == pytest.approx(0.75 * reference.zone.side, rel=1e-3)
    np.testing.assert_allclose(result.square_center,
                               0.75 * np.array(reference.inscribed_square.center), rtol=2e-3)
    np.testing.assert_allclose(result.lambda_inscribed, reference.lambda_inscribed, rtol=2e-3)


def test_a_design_without_useful_zone_is_a_row() -> None:
    """λ_1 > 5 holds nowhere on the isotropic mechanism: a row saying so, not a crash."""
    design = build_designs([preset("isotropic")], [
        parse_range("lambda_min", "5"), parse_range("lambda_max", "6"),
    ])[0]
    result = evaluate_design(design)
    assert result.status.startswith("no useful zone")
    assert not result.has_zone and result.square_side == 0.0
    assert math.isnan(result.lambda_ratio)


def test_unreachable_scheduler_is_named(capsys: pytest.CaptureFixture[str]) -> None:
    from pkmcheck.batch.cluster import open_client

    with pytest.raises(ClusterError, match=r"tcp://127\.0\.0\.1:9") as info, \
            open_client("tcp://127.0.0.1:9", timeout_s=0.5):
        pass
    assert info.value.address == "tcp://127.0.0.1:9"
    back = pickle.loads(pickle.dumps(info.value))  # errors cross process boundaries whole
    assert type(back) is ClusterError and back.__dict__ == info.value.__dict__


def test_the_table_says_which_design_has_no_zone() -> None:
    from pkmcheck.cli.design import format_sweep_text
    from pkmcheck.design import Sweep

    (design,) = build_designs([preset("isotropic")], [parse_range("lambda_min", "5"),
                                                       parse_range("lambda_max", "6")])
    empty = evaluate_design(design)
    ok = evaluate_design(build_designs([preset("isotropic")], [])[0])
    text = format_sweep_text(Sweep.of([ok, empty]))
    lines = text.splitlines()
    assert lines[2].startswith("* isotropic ") and "467.6" in lines[2]
    assert lines[3].startswith("  isotropic-0 ") and lines[3].endswith(
        "no useful zone: the mechanism leaves no region to search for a useful zone")
    assert lines[-1].startswith("2 designs, 1 with a useful zone, 1 on the Pareto front")


def test_a_program_that_does_not_interpret_is_refused_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.ngc"
    bad.write_text("G21 G90\nG1 X1 Q2 F100\nM2\n", encoding="utf-8")
    assert main(["design", "--length", "300:400:2", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{bad}:2:") and ": error: " in err and "Traceback" not in err

"""Machine descriptions: presets, JSON and TOML files, named errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from pkmcheck.errors import MachineError
from pkmcheck.kinematics import (
    PRESET_NAMES,
    load_machine,
    machine_from_mapping,
    parse_machine_text,
    preset,
)
from pkmcheck.kinematics.machine import MIN_LAMBDA_ROOM


def test_presets_carry_design_defaults() -> None:
    iso = preset("isotropic")
    assert [leg.rail_origin for leg in iso.legs] == [(0.0, 0.0), (400.0, -400.0)]
    assert [leg.rail_angle_deg for leg in iso.legs] == [0.0, 90.0]
    assert iso.lambda_bounds == pytest.approx((1 / 3, 3.0))
    assert iso.z_travel == (-150.0, 150.0)
    big = preset("biglide")
    ab = math.dist(big.legs[0].rail_origin, big.legs[1].rail_origin)
    assert ab == pytest.approx(400 * math.sqrt(2))  # |AB| = M√2, as the isotropic design
    assert [leg.working_mode for leg in big.legs] == [1, -1]
    assert preset("ppp").joint_limits == ((-200.0, 200.0), (-200.0, 200.0))
    assert set(PRESET_NAMES) == {"isotropic", "biglide", "ppp", "orthoglide"}


def test_json_and_toml_files(tmp_path: Path) -> None:
    data = preset("isotropic").model_dump(mode="json")
    data["name"] = "custom"
    data["joint_limits"] = [[-100, 100], [-50, 60]]
    jpath = tmp_path / "m.json"
    jpath.write_text(json.dumps(data))
    assert load_machine(jpath).joint_limits == ((-100.0, 100.0), (-50.0, 60.0))
    tpath = tmp_path / "m.toml"
    tpath.write_text(
        'name = "t"\nmorphology = "ppp"\njoint_limits = [[-10, 10], [-20, 20]]\n'
        "z_travel = [-5, 5]\n"
    )
    m = load_machine(str(tpath))
    assert m.morphology == "ppp" and m.z_travel == (-5.0, 5.0)


@pytest.mark.parametrize(
    ("patch", "field", "words"),
    [
        (
            {"legs": [{"rail_origin": [0, 0], "rail_angle_deg": 0, "length": -1}]},
            "legs.0.length",
            "greater than or equal to 0.001",
        ),
        (
            {"legs": [{"rail_origin": [0, 0], "rail_angle_deg": 0, "length": 1e308}] * 2},
            "legs.0.length",
            "less than or equal to 1000000",
        ),
        (
            {"legs": [{"rail_origin": [1e308, 0], "rail_angle_deg": 0, "length": 400}] * 2},
            "legs.0.rail_origin.0",
            "less than or equal to 1000000",
        ),
        ({"lambda_bounds": [1, 1.0000001]}, "lambda_bounds", "must leave room for a zone"),
        ({"lambda_bounds": [1, 1.0009]}, "lambda_bounds", "must leave room for a zone"),
        ({"joint_limits": [[-1e300, 1e300], [0, 1]]}, "joint_limits.0.0", "greater than or"),
        ({"table_origin": [0, 1e7]}, "table_origin.1", "less than or equal to 1000000"),
        ({"lambda_bounds": [3, 1]}, "lambda_bounds", "low < high"),
        ({"colour": "red"}, "colour", "unknown field"),
        ({"carrier": "spindle"}, "carrier", "'table' or 'tool'"),
        ({"work_offsets": {"G99": [0, 0, 0]}}, "work_offsets", "unknown work offset"),
        ({"legs": []}, "", "exactly 2 legs"),
        ({"z_travel": [0, "a"]}, "z_travel.1", "valid number"),
        # numbers only (pydantic's lax mode would read these as 1 and 150)
        ({"rapid_rate": True}, "rapid_rate", "valid number"),
        ({"z_travel": [0, "150"]}, "z_travel.1", "valid number"),
        ({"legs": [{"rail_origin": [0, 0], "rail_angle_deg": 0, "length": True}] * 2},
         "legs.0.length", "valid number"),
    ],
)
def test_bad_machine_names_the_field(
    tmp_path: Path, patch: dict[str, object], field: str, words: str
) -> None:
    data = preset("isotropic").model_dump(mode="json")
    data.update(patch)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(MachineError) as info:
        load_machine(path)
    assert info.value.field == field
    assert words in str(info.value)
    assert str(path) in str(info.value)


def test_bad_syntax_and_unknown_names(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text('{"name": "x",\n "legs": [}')
    with pytest.raises(MachineError, match="line 2, column"):
        load_machine(path)
    with pytest.raises(MachineError, match="unknown machine 'nope'"):
        load_machine("nope")
    with pytest.raises(MachineError, match="no such machine file"):
        load_machine(tmp_path / "missing.json")
    with pytest.raises(MachineError, match="ppp' machine needs explicit 'joint_limits'"):
        machine_from_mapping({"name": "p", "morphology": "ppp"})


def test_lambda_room_exactly_at_its_limit_is_accepted() -> None:
    data = preset("isotropic").model_dump(mode="json")
    data["lambda_bounds"] = [2.0, 2.0 * (1.0 + MIN_LAMBDA_ROOM)]
    assert machine_from_mapping(data).lambda_bounds == (2.0, 2.002)
    data["lambda_bounds"] = [2.0, math.nextafter(2.0 * (1.0 + MIN_LAMBDA_ROOM), 0.0)]
    with pytest.raises(MachineError, match="room"):
        machine_from_mapping(data)


def test_deeply_nested_text_is_a_machine_error() -> None:
    deep = '{"name": ' + "[" * 100_000 + "]" * 100_000 + "}"
    with pytest.raises(MachineError, match="nested too deeply"):
        parse_machine_text(deep, fmt="json", name="m")


@pytest.mark.parametrize(
    ("legs", "verified"),
    [
        # parallel rails on distinct lines (a zone), the same rail twice and two tiny legs
        # a kilometre apart (no zone): never a ValueError from the grids
        (
            [{"rail_origin": [0, 0], "rail_angle_deg": 0, "length": 400},
             {"rail_origin": [0, -300], "rail_angle_deg": 0, "length": 400, "working_mode": -1}],
            True,
        ),
        ([{"rail_origin": [0, 0], "rail_angle_deg": 0, "length": 400}] * 2, False),
        (
            [{"rail_origin": [0, 0], "rail_angle_deg": 0, "length": 1e-3},
             {"rail_origin": [1e6, 0], "rail_angle_deg": 180, "length": 1e-3}],
            False,
        ),
    ],
)
def test_degenerate_mechanisms_give_a_zone_or_none(
    legs: list[dict[str, object]], verified: bool
) -> None:
    from pkmcheck.zone import useful_zone

    data = preset("isotropic").model_dump(mode="json")
    data["legs"] = legs
    zone = useful_zone(machine_from_mapping(data, name="m"))
    assert zone.verified is verified
    assert (zone.zone.side > 50) is verified

"""Machine descriptions: presets, JSON and TOML files, named errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from pkmcheck.errors import MachineError
from pkmcheck.kinematics import PRESET_NAMES, load_machine, machine_from_mapping, preset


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
    assert set(PRESET_NAMES) == {"isotropic", "biglide", "ppp"}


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
            "greater than 0",
        ),
        ({"lambda_bounds": [3, 1]}, "lambda_bounds", "low < high"),
        ({"colour": "red"}, "colour", "unknown field"),
        ({"carrier": "spindle"}, "carrier", "'table' or 'tool'"),
        ({"work_offsets": {"G99": [0, 0, 0]}}, "work_offsets", "unknown work offset"),
        ({"legs": []}, "", "exactly 2 legs"),
        ({"z_travel": [0, "a"]}, "z_travel.1", "valid number"),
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

"""A spatial machine's description: its legs, limits and frame, and the bad ones named by
their field."""

from __future__ import annotations

import copy
import json
from typing import Any

import numpy as np
import pytest

from pkmcheck.errors import MachineError
from pkmcheck.kinematics import machine_from_mapping, preset
from pkmcheck.kinematics.interpreter_view import PRESETS_DIR
from pkmcheck.mechanisms import machine_of
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.zone import resolve_machine, spatial_zone

BASE: dict[str, Any] = json.loads((PRESETS_DIR / "orthoglide.json").read_text())


def _with(path: tuple[str | int, ...], value: object) -> dict[str, Any]:
    data = copy.deepcopy(BASE)
    target: Any = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "field", "words"),
    [
        (("legs", 0, "rail_direction"), [0, 0, 0], "legs.0.rail_direction", "non-zero"),
        (("legs", 1, "rail_direction"), [2, 0, 0], "legs.1.rail_direction", "parallel to rail 1"),
        (("legs", 2, "length"), 0, "legs.2.length", "greater than or equal"),
        (("legs", 0, "length"), -5, "legs.0.length", "greater than or equal"),
        (("legs", 1, "rail_origin"), [0, -300], "legs.1.rail_origin", "[x, y, z]"),
        (("legs", 0, "rail_origin"), [0, 1, 2, 3], "legs.0.rail_origin", "got 4 numbers"),
        (("joint_limits",), [[-50, 150], [-50, 150]], "joint_limits", "3 [low, high] pairs"),
        (("joint_limits",), [[-50, 150], [150, -50], [0, 1]], "joint_limits", "low < high"),
        (("table_origin",), [0, 0], "table_origin", "[x, y, z]"),
        (("legs", 2, "rail_angle_deg"), 90, "legs.2.rail_angle_deg", "rail_direction"),
    ],
)
def test_bad_geometry_names_its_field(
    path: tuple[str | int, ...], value: object, field: str, words: str
) -> None:
    with pytest.raises(MachineError) as info:
        machine_from_mapping(_with(path, value), name="m.json")
    assert info.value.field == field
    assert words in info.value.detail


def test_a_missing_direction_is_required() -> None:
    data = copy.deepcopy(BASE)
    del data["legs"][1]["rail_direction"]
    with pytest.raises(MachineError) as info:
        machine_from_mapping(data)
    assert info.value.field == "legs.1.rail_direction"
    assert "required" in info.value.detail


def test_planar_legs_refuse_a_3d_direction_and_keep_their_dump() -> None:
    iso = json.loads((PRESETS_DIR / "isotropic.json").read_text())
    iso["legs"][0]["rail_direction"] = [1, 0, 0]
    with pytest.raises(MachineError) as info:
        machine_from_mapping(iso)
    assert info.value.field == "legs.0.rail_direction"
    dumped = preset("isotropic").model_dump(mode="json")["legs"][0]
    assert set(dumped) == {"rail_origin", "rail_angle_deg", "length", "working_mode"}


def test_directions_are_normalised_and_the_tool_is_carried() -> None:
    data = copy.deepcopy(BASE)
    data["legs"][0]["rail_direction"] = [3, 0, 4]
    data["legs"][0]["rail_origin"] = [0, 0, 0]
    del data["carrier"]
    m = machine_from_mapping(data)
    assert m.legs[0].rail_direction == pytest.approx((0.6, 0.0, 0.8))
    assert m.carrier == "tool"  # a spatial machine's default: it moves the tool


def test_no_posture_within_the_bounds_names_them() -> None:
    m = machine_from_mapping(_with(("lambda_bounds",), [2.5, 2.6]))
    with pytest.raises(MachineError) as info:
        spatial_zone(m)
    assert info.value.field == "lambda_bounds"


def test_the_parsed_machine_has_the_spatial_shapes() -> None:
    machine = machine_of(resolve_machine(preset("orthoglide")))
    assert isinstance(machine.mechanism, OrthoglideMechanism)
    assert machine.spatial is machine.mechanism
    assert machine.carrier == 1.0
    assert machine.limits.shape == (3, 2) and machine.table_origin.shape == (3,)
    zone = spatial_zone(preset("orthoglide"))
    np.testing.assert_array_equal(machine.limits, np.array(zone.joint_limits))
    np.testing.assert_array_equal(machine.table_origin, zone.inscribed_cube.center)
    assert machine.lambda_bounds == (0.5, 2.0)
    assert machine.max_joint_speed.shape == (3,)
    # P = T + M: machine XYZ 0 is the inscribed cube's centre
    np.testing.assert_allclose(machine.to_table(np.array([[1.0, 2.0, 3.0]]))[0],
                               np.array(zone.inscribed_cube.center) + [1.0, 2.0, 3.0])
    planar = machine_of(resolve_machine(preset("isotropic")))
    assert planar.spatial is None and planar.limits.shape == (3, 2)

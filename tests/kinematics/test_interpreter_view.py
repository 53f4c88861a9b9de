"""A built-in machine's setup read straight from its JSON is the checked description's."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.gcode.program import interpret
from pkmcheck.kinematics import interpreter_view as setup
from pkmcheck.kinematics.interpreter_view import PRESET_NAMES, WORK_OFFSET_NAMES, preset_setup
from pkmcheck.kinematics.machine import machine_from_mapping, preset
from tests.support.references import CORPUS


def _same_setup(light: setup.PresetSetup, name: str, data: dict[str, object]) -> None:
    checked = machine_from_mapping(data, name=name)
    assert light.name == checked.name
    assert light.initial_position == checked.initial_position
    for n in (*WORK_OFFSET_NAMES, "G53", "G92"):
        assert light.offset(n) == checked.offset(n), n
    for n in ("G28", "G30", "G31"):
        assert light.stored_position(n) == checked.stored_position(n), n
    assert tuple(light.tools) == tuple(checked.tools) == ()


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_each_preset_setup_is_the_checked_description_s(name: str) -> None:
    light = preset_setup(name)
    assert light is not None
    data = json.loads((setup.PRESETS_DIR / f"{name}.json").read_text())
    _same_setup(light, name, data)
    assert preset(name).initial_position == light.initial_position


def test_the_reader_keeps_what_a_preset_sets_and_the_description_s_defaults(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # a preset file with offsets and positions set (the built-in ones are all zero), and
    # one that leaves them out: the reader and the checked model agree on both
    base = json.loads((setup.PRESETS_DIR / "isotropic.json").read_text())
    full = dict(base, work_offsets={"G54": [10, -20.5, 3], "G59.3": [1e-3, 2, -7]},
                stored_positions={"G28": [5, 6, 7], "G30": [-1, -2, -3.25]},
                initial_position=[100, 50.5, -2])
    sparse = {k: v for k, v in base.items()
              if k not in ("work_offsets", "stored_positions", "initial_position")}
    monkeypatch.setattr(setup, "PRESETS_DIR", tmp_path)
    for data in (full, sparse):
        (tmp_path / "isotropic.json").write_text(json.dumps(data))
        light = preset_setup("isotropic")
        assert light is not None
        _same_setup(light, "isotropic", data)
    (tmp_path / "isotropic.json").write_text(json.dumps(full))
    light = preset_setup("isotropic")
    assert light is not None
    assert light.offset("G54") == (10.0, -20.5, 3.0)
    assert light.offset("G55") == (0.0, 0.0, 0.0)
    assert light.stored_position("G30") == (-1.0, -2.0, -3.25)
    assert light.initial_position == (100.0, 50.5, -2.0)


def test_names_that_are_not_presets_are_left_to_the_checked_loader() -> None:
    for spec in ("machine.json", "isotropic.json", "Isotropic", "", "./isotropic"):
        assert preset_setup(spec) is None


@pytest.mark.parametrize("program", ["linuxcnc-g10-with-g92__test.ngc", "linuxcnc__tort.ngc",
                                     "ugs__arc_rword_test.gcode"])
def test_a_program_interprets_the_same_on_either(program: str) -> None:
    data = (CORPUS / program).read_bytes()
    light = preset_setup("isotropic")
    assert light is not None
    a = interpret(data, light, name=program).motions
    b = interpret(data, preset("isotropic"), name=program).motions
    assert len(a) == len(b) > 0
    for field in ("kind", "line", "start", "end", "center", "feed", "work_offset"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)

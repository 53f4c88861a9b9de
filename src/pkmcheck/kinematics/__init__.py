"""Machine descriptions, presets, the morphologies' names and the 2x2 linear algebra; the
kinematics of the morphologies are :mod:`pkmcheck.mechanisms`, above this package.

Each name is imported from its module on first use (the interpreter reads
:mod:`pkmcheck.kinematics.interpreter_view` without loading numpy's kinematics or
pydantic's models).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pkmcheck._lazy import lazy_names

#: Every public name and the module it is defined in.
_HOME: dict[str, str] = {
    "condition_number": "pkmcheck.kinematics.linalg",
    "inverse_2x2": "pkmcheck.kinematics.linalg",
    "singular_values_2x2": "pkmcheck.kinematics.linalg",
    "PRESET_NAMES": "pkmcheck.kinematics.interpreter_view",
    "WORK_OFFSET_NAMES": "pkmcheck.kinematics.interpreter_view",
    "Leg": "pkmcheck.kinematics.machine",
    "MachineDescription": "pkmcheck.kinematics.machine",
    "load_machine": "pkmcheck.kinematics.machine",
    "machine_from_mapping": "pkmcheck.kinematics.machine",
    "parse_machine_text": "pkmcheck.kinematics.machine",
    "preset": "pkmcheck.kinematics.machine",
}

__all__ = [
    "PRESET_NAMES",
    "WORK_OFFSET_NAMES",
    "Leg",
    "MachineDescription",
    "condition_number",
    "inverse_2x2",
    "load_machine",
    "machine_from_mapping",
    "parse_machine_text",
    "preset",
    "singular_values_2x2",
]

if TYPE_CHECKING:  # what type checkers and editors see; at run time __getattr__ imports
    from pkmcheck.kinematics.interpreter_view import PRESET_NAMES, WORK_OFFSET_NAMES
    from pkmcheck.kinematics.linalg import condition_number, inverse_2x2, singular_values_2x2
    from pkmcheck.kinematics.machine import (
        Leg,
        MachineDescription,
        load_machine,
        machine_from_mapping,
        parse_machine_text,
        preset,
    )


__getattr__, __dir__ = lazy_names(__name__, _HOME, globals())

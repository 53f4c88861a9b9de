"""Machine descriptions, presets and the vectorized kinematics of the morphologies."""

from pkmcheck.kinematics.linalg import condition_number, inverse_2x2, singular_values_2x2
from pkmcheck.kinematics.machine import (
    PRESET_NAMES,
    WORK_OFFSET_NAMES,
    Leg,
    MachineDescription,
    load_machine,
    machine_from_mapping,
    parse_machine_text,
    preset,
)
from pkmcheck.kinematics.morphology import (
    Kinematics,
    Postures,
    PppKinematics,
    Prr2Kinematics,
    condition_numbers,
    jacobian,
    kinematics_for,
)

__all__ = [
    "PRESET_NAMES",
    "WORK_OFFSET_NAMES",
    "Kinematics",
    "Leg",
    "MachineDescription",
    "Postures",
    "PppKinematics",
    "Prr2Kinematics",
    "condition_number",
    "condition_numbers",
    "inverse_2x2",
    "jacobian",
    "kinematics_for",
    "load_machine",
    "machine_from_mapping",
    "parse_machine_text",
    "preset",
    "singular_values_2x2",
]

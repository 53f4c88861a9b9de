"""LinuxCNC's parameter file (``[RS274NGC]PARAMETER_FILE``) as the program filter reads it.

LinuxCNC keeps the work offsets and stored positions the operator sets (G10, G28.1...) in
this file and restores them at start-up; the filter reads the same figures so that it
checks a program where the machine will run it. Rows are ``NUMBER VALUE`` (LinuxCNC
writes a tab between them, mm in a metric configuration).
"""

from __future__ import annotations

from pathlib import Path

from pkmcheck.errors import OptionError
from pkmcheck.kinematics.machine import WORK_OFFSET_NAMES, MachineDescription

__all__ = ["apply_parameter_file", "read_parameter_file"]

#: LinuxCNC's numbers: G28 and G30 positions, G92 flag and offsets, the coordinate
#: system in use, G54's first parameter (each next system 20 further; rotation at +9).
_G28, _G30, _G92_ON, _G92, _SYSTEM, _G54 = 5161, 5181, 5210, 5211, 5220, 5221


def read_parameter_file(path: str, option: str = "--var") -> dict[int, float]:
    """The numbered parameters of a LinuxCNC parameter file.

    Raises
    ------
    OptionError
        Naming ``option`` when the file cannot be read or a row is not
        ``NUMBER VALUE``.
    """
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise OptionError(option, f"cannot read {path}: {exc.strerror}") from None
    values: dict[int, float] = {}
    for n, line in enumerate(text.splitlines(), start=1):
        words = line.split()
        if not words:
            continue
        try:
            values[int(words[0])] = float(words[1])
        except (ValueError, IndexError):
            raise OptionError(
                option, f"{path}:{n}: expected 'NUMBER VALUE', got {line.strip()!r}"
            ) from None
    return values


def apply_parameter_file(
    machine: MachineDescription, values: dict[int, float], path: str, option: str = "--var"
) -> MachineDescription:
    """``machine`` with the work offsets and stored positions of a parameter file.

    Raises
    ------
    OptionError
        When the file sets what a machine description cannot hold: a coordinate system
        other than G54 in use at start-up, a G92 offset, or a rotated system.
    """

    def vec(base: int) -> tuple[float, float, float]:
        return (values.get(base, 0.0), values.get(base + 1, 0.0), values.get(base + 2, 0.0))

    system = values.get(_SYSTEM, 1.0)
    if system != 1.0:
        raise OptionError(option, f"{path}: parameter {_SYSTEM} = {system:g}: LinuxCNC "
                          "starts in another coordinate system than G54, which the check "
                          "does not follow; select G54 (and save) first")
    if values.get(_G92_ON, 0.0) != 0.0 and any(vec(_G92)):
        raise OptionError(option, f"{path}: a G92 offset {list(vec(_G92))} is in force; "
                          "clear it (G92.1) first")
    offsets: dict[str, tuple[float, float, float]] = {}
    for n, name in enumerate(WORK_OFFSET_NAMES):
        base = _G54 + 20 * n
        if values.get(base + 9, 0.0) != 0.0:
            raise OptionError(option, f"{path}: {name} is rotated (parameter {base + 9}"
                              f" = {values[base + 9]:g}), which the check does not follow")
        offsets[name] = vec(base)
    update = {
        "work_offsets": offsets,
        "stored_positions": {"G28": vec(_G28), "G30": vec(_G30)},
    }
    return machine.model_copy(update=update)

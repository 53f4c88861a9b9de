"""What the interpreter reads from a machine: its work offsets, stored positions, initial
position and own tool table (machine coordinates, mm).

:class:`MachineSetup` is that part of a machine as a protocol:
:class:`~pkmcheck.kinematics.machine.MachineDescription` satisfies it, and so does
:class:`PresetSetup`, the same part of a built-in machine read straight from its JSON by
:func:`preset_setup`. A command that only interprets (``pkmcheck motions``) then loads
neither pydantic nor the description's models: ``motions --summary`` of the 10⁶-line
benchmark program takes 0.27 s with the preset's name against 0.32 s with the same
preset's file, read through the description (medians of 11 alternated runs, re-measured
after the machine became one parsed :class:`~pkmcheck.mechanisms.parsed.Machine`: the
gain, now about a sixth, is why this second, light view of a built-in machine stays).
The built-in files are the package's own, and the tests hold each :class:`PresetSetup`
to the checked description of the same preset.

This module imports no third-party package.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

__all__ = [
    "PRESET_NAMES",
    "WORK_OFFSET_NAMES",
    "MachineSetup",
    "MachineToolEntry",
    "PresetSetup",
    "preset_setup",
]

Vec3 = tuple[float, float, float]

PRESET_NAMES: tuple[str, ...] = ("isotropic", "biglide", "ppp", "orthoglide")

#: LinuxCNC's nine work coordinate systems, in P-number order (G10 L2 P1 is G54).
WORK_OFFSET_NAMES: tuple[str, ...] = (
    "G54",
    "G55",
    "G56",
    "G57",
    "G58",
    "G59",
    "G59.1",
    "G59.2",
    "G59.3",
)

#: The folder of the built-in machines' JSON files.
PRESETS_DIR = Path(__file__).resolve().with_name("presets")

_ZERO: Vec3 = (0.0, 0.0, 0.0)


class MachineToolEntry(Protocol):
    """One tool of a machine's own table: number, pocket, offset (mm), diameter (mm)."""

    @property
    def number(self) -> int: ...

    @property
    def pocket(self) -> int | None: ...

    @property
    def offset(self) -> Vec3: ...

    @property
    def diameter(self) -> float: ...


class MachineSetup(Protocol):
    """The part of a machine the interpreter reads."""

    @property
    def name(self) -> str: ...

    @property
    def initial_position(self) -> Vec3: ...

    @property
    def tools(self) -> Sequence[MachineToolEntry]: ...

    def offset(self, name: str) -> Vec3:
        """Work offset ``name`` (``"G54"``...), zero when the machine does not set it."""
        ...

    def stored_position(self, name: str) -> Vec3:
        """Stored position ``"G28"`` or ``"G30"``, zero when not set."""
        ...


@dataclass(frozen=True)
class PresetSetup:
    """:class:`MachineSetup` of a built-in machine (its fields as the description's).

    The built-in machines carry no tool table, so ``tools`` is empty.
    """

    name: str
    work_offsets: Mapping[str, Vec3]
    stored_positions: Mapping[str, Vec3]
    initial_position: Vec3
    tools: tuple[()] = ()

    def offset(self, name: str) -> Vec3:
        """Work offset ``name``, zero when the preset does not set it."""
        return self.work_offsets.get(name, _ZERO)

    def stored_position(self, name: str) -> Vec3:
        """Stored position ``"G28"`` or ``"G30"``, zero when not set."""
        return self.stored_positions.get(name, _ZERO)


def _vec3(value: Sequence[float]) -> Vec3:
    x, y, z = value
    return (float(x), float(y), float(z))


def preset_setup(spec: str) -> PresetSetup | None:
    """The :class:`PresetSetup` of the built-in machine named ``spec``, or ``None`` when
    ``spec`` is not a preset's name (a file, or a name
    :func:`~pkmcheck.kinematics.machine.load_machine` refuses with its own message).

    A preset's name wins over a file of the same name, as in ``load_machine``. The
    defaults of fields a preset leaves out are the description's.
    """
    if spec not in PRESET_NAMES:
        return None
    data = json.loads((PRESETS_DIR / f"{spec}.json").read_text(encoding="utf-8"))
    if data.get("tools"):  # not a built-in machine's: the checked description reads it
        return None
    offsets = data.get("work_offsets", {"G54": _ZERO})
    stored = data.get("stored_positions", {"G28": _ZERO, "G30": _ZERO})
    return PresetSetup(
        name=str(data["name"]),
        work_offsets={k: _vec3(v) for k, v in offsets.items()},
        stored_positions={k: _vec3(v) for k, v in stored.items()},
        initial_position=_vec3(data.get("initial_position", _ZERO)),
    )

"""A machine description as one request sets it: the part zero (G54) and the initial
position it gives, each checked as a machine description checks its coordinates.

Below the pipeline and the placement search, which both build the machine of a request
with :func:`machine_for_request`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from pkmcheck.errors import OptionError

if TYPE_CHECKING:
    from pkmcheck.kinematics.machine import MachineDescription

__all__ = ["check_coordinates", "machine_for_request"]


def check_coordinates(option: str, values: Sequence[float], given: object) -> None:
    """Refuse a coordinate beyond what a machine description may hold (±1,000,000 mm):
    the position or offset becomes part of the machine the report describes."""
    from pkmcheck.kinematics.machine import MAX_COORDINATE_MM

    if any(abs(v) > MAX_COORDINATE_MM for v in values):
        raise OptionError(
            option,
            f"expected coordinates within ±{MAX_COORDINATE_MM:,.0f} mm (machine coordinates), "
            f"got {given!r}",
        )


def machine_for_request(
    machine: MachineDescription,
    *,
    offset: Sequence[float] | None = None,
    initial_position: Sequence[float] | None = None,
) -> MachineDescription:
    """The machine description a request validates on.

    Parameters
    ----------
    machine
        The chosen machine.
    offset : (3,), optional
        Where the part zero is, machine coordinates, mm: it **replaces the G54 work
        offset** (the default coordinate system of LinuxCNC), so a program that selects
        no coordinate system runs at ``machine = program + offset`` (+ G92 and tool
        length). Other systems (G55...) and G53 moves are unaffected.
    initial_position : (3,), optional
        Where the machine is when the program starts, machine coordinates, mm; replaces
        the description's ``initial_position``.

    Raises
    ------
    OptionError
        For a non-finite or mis-shaped vector, or a coordinate beyond ±1,000,000 mm.
    """
    update: dict[str, object] = {}
    for name, vec in (("offset", offset), ("initial_position", initial_position)):
        if vec is None:
            continue
        vals = tuple(float(v) for v in vec)
        if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
            raise OptionError(name, f"expected three finite numbers (mm), got {list(vec)!r}")
        check_coordinates(name, vals, list(vals))
        if name == "offset":
            offsets = dict(machine.work_offsets)
            offsets["G54"] = vals
            update["work_offsets"] = offsets
        else:
            update["initial_position"] = vals
    return machine.model_copy(update=update) if update else machine

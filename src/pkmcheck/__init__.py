"""pkmcheck: certified toolpath validation for planar parallel XY tables.

The public API, importable from here (each name lives in the module it is listed with)::

    from pkmcheck import check_program, preset

    checked = check_program(open("part.ngc", "rb").read(), preset("isotropic"))
    print(checked.report.ok, checked.report.summary.errors)

- :func:`check` (:mod:`pkmcheck.pipeline`) of a :class:`CheckRequest`
  (:mod:`pkmcheck.request`): interpret, validate and export in one call, as the command
  line and the service do; :func:`check_program`, the same with the request's fields as
  keywords; :func:`machine_for_request`, :func:`parse_vector`, :func:`check_tolerance`
  for the request's options, :class:`PlacementRequest` for ``pkmcheck fit``'s.
- :func:`interpret`, :func:`parse_tool_table` (:mod:`pkmcheck.gcode`): G-code to motions.
- :class:`MachineDescription`, :func:`load_machine`, :func:`preset`, :func:`kinematics_for`
  (:mod:`pkmcheck.kinematics`): machines and their kinematics.
- :func:`useful_zone`, :func:`resolve_machine` (:mod:`pkmcheck.zone`): the useful zone.
- :func:`validate_program` (:mod:`pkmcheck.validate`) and the :class:`Report` model
  (:mod:`pkmcheck.report`): the certified validation.
- :func:`joint_trajectory` (:mod:`pkmcheck.trajectory`) and :mod:`pkmcheck.formats`.
- The errors (:mod:`pkmcheck.errors`).

Importing :mod:`pkmcheck` itself loads none of them: each name is imported on first use,
so that the command line starts fast (``pkmcheck --help`` loads neither numpy nor pydantic).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pkmcheck._lazy import lazy_names

__version__ = "0.1.0"

#: Every public name and the module it is defined in.
_HOME: dict[str, str] = {
    # errors
    "Diagnostic": "pkmcheck.errors",
    "GcodeError": "pkmcheck.errors",
    "MachineError": "pkmcheck.errors",
    "OptionError": "pkmcheck.errors",
    "PkmcheckError": "pkmcheck.errors",
    "SourceError": "pkmcheck.errors",
    "ToolTableError": "pkmcheck.errors",
    # interpreter
    "InterpretedProgram": "pkmcheck.gcode.motions",
    "MotionKind": "pkmcheck.gcode.motions",
    "Motions": "pkmcheck.gcode.motions",
    "Notice": "pkmcheck.gcode.motions",
    "ToolTable": "pkmcheck.gcode.tools",
    "interpret": "pkmcheck.gcode.program",
    "parse_tool_table": "pkmcheck.gcode.tools",
    # machines and kinematics
    "MachineDescription": "pkmcheck.kinematics.machine",
    "PRESET_NAMES": "pkmcheck.kinematics.machine",
    "kinematics_for": "pkmcheck.mechanisms.parsed",
    "load_machine": "pkmcheck.kinematics.machine",
    "machine_from_mapping": "pkmcheck.kinematics.machine",
    "preset": "pkmcheck.kinematics.machine",
    # zone, validation, report, trajectory
    "UsefulZone": "pkmcheck.zone",
    "resolve_machine": "pkmcheck.zone",
    "useful_zone": "pkmcheck.zone",
    "validate_program": "pkmcheck.validate",
    "Report": "pkmcheck.report",
    "Violation": "pkmcheck.report",
    "JointTrajectory": "pkmcheck.trajectory",
    "joint_trajectory": "pkmcheck.trajectory",
    # the one orchestration and its options, the formats
    "Budgets": "pkmcheck.request",
    "CheckRequest": "pkmcheck.request",
    "PlacementRequest": "pkmcheck.request",
    "CheckedProgram": "pkmcheck.pipeline",
    "check": "pkmcheck.pipeline",
    "check_program": "pkmcheck.pipeline",
    "check_tolerance": "pkmcheck.pipeline",
    "machine_for_request": "pkmcheck.offsets",
    "parse_vector": "pkmcheck.request",
    "FORMATS": "pkmcheck.formats",
    "export_trajectory": "pkmcheck.formats",
}

__all__ = [
    "FORMATS",
    "PRESET_NAMES",
    "Budgets",
    "CheckRequest",
    "CheckedProgram",
    "Diagnostic",
    "GcodeError",
    "InterpretedProgram",
    "JointTrajectory",
    "MachineDescription",
    "MachineError",
    "MotionKind",
    "Motions",
    "Notice",
    "OptionError",
    "PkmcheckError",
    "PlacementRequest",
    "Report",
    "SourceError",
    "ToolTable",
    "ToolTableError",
    "UsefulZone",
    "Violation",
    "__version__",
    "check",
    "check_program",
    "check_tolerance",
    "export_trajectory",
    "interpret",
    "joint_trajectory",
    "kinematics_for",
    "load_machine",
    "machine_for_request",
    "machine_from_mapping",
    "parse_tool_table",
    "parse_vector",
    "preset",
    "resolve_machine",
    "useful_zone",
    "validate_program",
]

if TYPE_CHECKING:  # what type checkers and editors see; at run time __getattr__ imports
    from pkmcheck.errors import (
        Diagnostic,
        GcodeError,
        MachineError,
        OptionError,
        PkmcheckError,
        SourceError,
        ToolTableError,
    )
    from pkmcheck.formats import FORMATS, export_trajectory
    from pkmcheck.gcode.motions import InterpretedProgram, MotionKind, Motions, Notice
    from pkmcheck.gcode.program import interpret
    from pkmcheck.gcode.tools import ToolTable, parse_tool_table
    from pkmcheck.kinematics.machine import (
        PRESET_NAMES,
        MachineDescription,
        load_machine,
        machine_from_mapping,
        preset,
    )
    from pkmcheck.mechanisms.parsed import kinematics_for
    from pkmcheck.offsets import machine_for_request
    from pkmcheck.pipeline import CheckedProgram, check, check_program, check_tolerance
    from pkmcheck.report import Report, Violation
    from pkmcheck.request import (
        Budgets,
        CheckRequest,
        PlacementRequest,
        parse_vector,
    )
    from pkmcheck.trajectory import JointTrajectory, joint_trajectory
    from pkmcheck.validate import validate_program
    from pkmcheck.zone import UsefulZone, resolve_machine, useful_zone


__getattr__, __dir__ = lazy_names(__name__, _HOME, globals())

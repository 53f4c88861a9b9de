"""The one orchestration of a check: tool table → machine for the request → interpret →
validate → joint trajectory → exports.

``pkmcheck validate`` and the service's ``/v1/validate``, ``/v1/trajectory`` and
``/v1/plot`` all run :func:`check_program`; they differ only in where the inputs come from
(files and options, a JSON body or a form) and where the outputs go.
"""

from __future__ import annotations

import math
import sys
import threading
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, NamedTuple

from pkmcheck.errors import OptionError
from pkmcheck.offsets import check_coordinates as _check_coordinates
from pkmcheck.offsets import machine_for_request
from pkmcheck.tolerance import (
    DEFAULT_TOLERANCE_MM,
    MAX_TOLERANCE_MM,
    MIN_TOLERANCE_MM,
    check_tolerance,
)

if TYPE_CHECKING:
    from pkmcheck.gcode.motions import InterpretedProgram
    from pkmcheck.gcode.tools import ToolTable
    from pkmcheck.kinematics.machine import MachineDescription
    from pkmcheck.kinematics.setup import MachineSetup
    from pkmcheck.report import Report
    from pkmcheck.trajectory import JointTrajectory

__all__ = [
    "DEFAULT_TOLERANCE_MM",
    "MAX_TOLERANCE_MM",
    "MIN_TOLERANCE_MM",
    "CheckedProgram",
    "check_margin",
    "check_program",
    "check_tolerance",
    "machine_for_request",
    "parse_vector",
]

def check_margin(value: float | str, option: str = "--margin") -> float:
    """The XY margin a nearest placement keeps, mm: a finite number from 0 to 1000.

    Raises
    ------
    OptionError
        Naming ``option`` otherwise.
    """
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not (math.isfinite(number) and 0.0 <= number <= 1000.0):
        raise OptionError(option, f"expected a margin from 0 to 1000 mm, got {value!r}")
    return number


def parse_vector(text: str, option: str) -> tuple[float, float, float]:
    """``"X,Y,Z"`` → three finite floats (mm).

    Raises
    ------
    OptionError
        Naming ``option`` when ``text`` is not three finite comma-separated numbers, or
        one is beyond ±1,000,000 mm.
    """
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise OptionError(option, f"expected three numbers X,Y,Z in mm, got {text!r}")
    _check_coordinates(option, values, text)
    return values[0], values[1], values[2]


class CheckedProgram(NamedTuple):
    """What :func:`check_program` computed (a named tuple: importing the pipeline stays
    cheap for the command line).

    Attributes
    ----------
    program
        The interpreted program (motions in machine coordinates of ``report.machine``).
    report
        The validation report (``report.machine`` is the resolved machine).
    trajectory
        The joint trajectory, when an export or the report asked for it.
    exported
        The trajectory as the text of the requested export format.
    picture
        The validation picture in the requested picture format.
    """

    program: InterpretedProgram
    report: Report
    trajectory: JointTrajectory | None = None
    exported: str | None = None
    picture: bytes | None = None


#: Programs of this many bytes or more, on a built-in machine named by the caller, are
#: interpreted while the machine's description loads (below it the interpretation is
#: shorter than loading pydantic and the models, 0.1-0.15 s, and nothing is gained).
OVERLAP_BYTES = 1 << 20
#: The interpreter's threads and the loading thread take the GIL in turn this often while
#: both run, s. With CPython's default, 5 ms, the import holds it so long that the
#: interpreter's numpy calls barely advance: on the 10⁶-line program, 4 runs each, 0.89-1.04
#: s with the default and 0.84-0.95 s with 0.5 ms, against 0.97 s one after the other.
OVERLAP_SWITCH_INTERVAL_S = 5e-4


def _load_for_validation(spec: str) -> MachineDescription:
    """The description of machine ``spec``, and the validation's modules imported."""
    from pkmcheck.kinematics.machine import load_machine

    machine = load_machine(spec)
    import pkmcheck.validate  # noqa: F401  (its import is part of what is overlapped)

    return machine


def _interpret_on(
    machine: MachineDescription | str,
    offset: Sequence[float] | None,
    initial_position: Sequence[float] | None,
    source_bytes: int,
    run: Callable[[MachineSetup], InterpretedProgram],
) -> tuple[InterpretedProgram, MachineDescription]:
    """``run`` (the interpretation of a program of ``source_bytes``) on the machine for
    the request, and that machine (``machine`` may be a preset's name or a machine file's
    path, which is loaded)."""
    if isinstance(machine, str):
        from pkmcheck.kinematics.setup import preset_setup

        if source_bytes >= OVERLAP_BYTES and offset is None and initial_position is None:
            setup = preset_setup(machine)
            if setup is not None:
                return _interpret_while_loading(machine, setup, run)
        machine = _load_for_validation(machine)
    described = machine_for_request(machine, offset=offset, initial_position=initial_position)
    return run(described), described


def _interpret_while_loading(
    name: str, setup: MachineSetup, run: Callable[[MachineSetup], InterpretedProgram]
) -> tuple[InterpretedProgram, MachineDescription]:
    """``run`` on a built-in machine's setup (read from its JSON, held to the description
    by the tests) while pydantic, the description and the validation's modules load on a
    thread."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(1, thread_name_prefix="pkmcheck-load") as pool:
        loading = pool.submit(_load_for_validation, name)
        with _SHORT_SWITCH_INTERVAL:
            program = run(setup)
        return program, loading.result()


class _SwitchInterval:
    """The process's GIL switch interval lowered to :data:`OVERLAP_SWITCH_INTERVAL_S`
    while at least one overlapped interpretation runs (they may run on several threads
    at once: the last to end puts the interval back)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._running = 0
        self._saved = 0.0

    def __enter__(self) -> None:
        with self._lock:
            if self._running == 0:
                self._saved = sys.getswitchinterval()
                sys.setswitchinterval(min(self._saved, OVERLAP_SWITCH_INTERVAL_S))
            self._running += 1

    def __exit__(self, *exc: object) -> None:
        with self._lock:
            self._running -= 1
            if self._running == 0:
                sys.setswitchinterval(self._saved)


#: The one switch-interval holder of the process (the interval is the process's).
_SHORT_SWITCH_INTERVAL = _SwitchInterval()


def check_program(
    source: bytes | str,
    machine: MachineDescription | str,
    *,
    name: str = "<program>",
    tools: ToolTable | None = None,
    offset: Sequence[float] | None = None,
    initial_position: Sequence[float] | None = None,
    initial_position_from: str = "the request",
    tolerance: float = DEFAULT_TOLERANCE_MM,
    report_trajectory: bool = False,
    trajectory: bool = False,
    export: str | None = None,
    picture: str | None = None,
    subroutine_dirs: Sequence[str] = (),
    subroutine_sources: Mapping[str, str | bytes] | None = None,
    max_motions: int | None = None,
    max_lines: int | None = None,
    max_trajectory_points: int | None = None,
    workers: int = 1,
    bound_settings: Mapping[str, str] | None = None,
    partial: bool = False,
) -> CheckedProgram:
    """Interpret and validate a program, and produce what the request asks for.

    Parameters
    ----------
    source
        The G-code program (bytes are decoded as the interpreter does).
    machine
        The chosen machine, before the request's offset and initial position: its
        description, or a preset's name or a machine file's path
        (:func:`~pkmcheck.kinematics.machine.load_machine`). A program of 1 MiB or more
        on a preset named so, without ``offset`` or ``initial_position``, is interpreted
        while the description loads.
    name
        The program's name in diagnostics (``FILE:LINE:COL``).
    tools
        The tool table (``None``: no tools).
    offset : (3,), optional
        Replaces the G54 work offset, machine coordinates, mm
        (:func:`machine_for_request`).
    initial_position : (3,), optional
        Replaces the machine's initial position, machine coordinates, mm.
    initial_position_from
        How the report names where ``initial_position`` came from (``"the --initial
        option"``); without one, the report says "the machine description".
    tolerance
        Trajectory tolerance, mm (:func:`check_tolerance`).
    report_trajectory
        Put the joint trajectory in the report.
    trajectory
        Compute the joint trajectory (``CheckedProgram.trajectory``) for the caller to
        export itself (the service streams it).
    export
        Also write the joint trajectory in this trajectory format
        (:mod:`pkmcheck.formats`: ``json``, ``csv``, ``gcode``); not for a program with
        refused lines (``partial``): ``CheckedProgram.exported`` is then ``None``.
    picture
        Also draw the validation picture in this picture format (``svg``, ``png``).
    subroutine_dirs, subroutine_sources
        Where ``o<name> call`` finds ``NAME.ngc`` when the program does not define it:
        folders, and extra files by name (searched first); see
        :func:`pkmcheck.gcode.interpret`.
    max_motions
        Bound on the motions the program may make (``None``: the interpreter's default,
        50,000,000); a program beyond it is an error at the loop that runs on.
    max_lines
        Bound on the lines executed, every pass through a loop counted (``None``: the
        interpreter's default, 20,000,000); beyond it, the same kind of error.
    max_trajectory_points
        Most points of the joint trajectory, estimated before it is built
        (``None``: no limit; :func:`pkmcheck.trajectory.joint_trajectory`).
    workers
        Threads the validation may use for a large program (see
        :func:`pkmcheck.validate.validate_program`).
    bound_settings
        What sets ``max_motions`` and ``max_lines`` for the user (an option, a
        ``PKMCHECK_*`` variable), named by the refusal of a program beyond them.
    partial
        A program with erroneous lines still gets a report when a motion could be checked:
        each such line is refused, an error of the report (``report.refused``), and the
        program is checked as far as the state after it is known
        (:func:`pkmcheck.gcode.interpret`, ``partial``). Without it, any error raises.

    Raises
    ------
    PkmcheckError
        For unusable input (options, machine, program: with ``partial``, a program only
        when no motion could be checked); a failed validation is a report.
    """
    tolerance = check_tolerance(tolerance)
    export_fmt = picture_fmt = None
    if export is not None or picture is not None:
        from pkmcheck.formats import format_named

        export_fmt = format_named(export, "trajectory") if export is not None else None
        picture_fmt = format_named(picture, "plot") if picture is not None else None
    bounds = {
        name: value
        for name, value in (("max_motions", max_motions), ("max_lines", max_lines))
        if value is not None
    }

    def run(on: MachineSetup) -> InterpretedProgram:
        from pkmcheck.gcode.program import interpret

        return interpret(source, on, tools, name=name, subroutine_dirs=subroutine_dirs,
                         subroutine_sources=subroutine_sources,
                         bound_settings=bound_settings, partial=partial, **bounds)

    program, described = _interpret_on(machine, offset, initial_position, len(source), run)

    from pkmcheck.validate import validate_program

    report = validate_program(
        program,
        described,
        tolerance=tolerance,
        initial_position_source=(
            initial_position_from if initial_position is not None else "the machine description"
        ),
        workers=workers,
    )
    traj = exported = image = None
    if program.refused:
        # a trajectory to run is never written for a program with refused lines: it would
        # not be the program's (the report still has the one it asks for)
        export_fmt = None
    if report_trajectory or trajectory or export_fmt is not None:
        from pkmcheck.trajectory import joint_trajectory, to_model

        # report.machine is the resolved machine (joint limits and table origin filled in)
        traj = joint_trajectory(
            program.motions,
            report.machine,
            tolerance=tolerance,
            max_points=max_trajectory_points,
        )
        if report_trajectory:
            report = report.model_copy(update={"trajectory": to_model(traj)})
        if export_fmt is not None:
            from pkmcheck.formats import export_trajectory

            exported = export_trajectory(traj, export_fmt.name)
    if picture_fmt is not None:
        from pkmcheck.formats import render_figure
        from pkmcheck.plot.program import program_figure

        image = render_figure(program_figure(report, program), picture_fmt.name)
    return CheckedProgram(program, report, traj, exported, image)

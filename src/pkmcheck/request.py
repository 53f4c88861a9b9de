"""The one declaration of what a check is asked: :class:`CheckRequest` (validate, and the
trajectory, export and picture of a validated program) and :class:`PlacementRequest` (the
placement search of ``pkmcheck fit``).

Every front end reads the same inputs, declared once in :data:`INPUTS` (name, kind,
default, the command line's option, the routes that take it, help), and builds one of
these requests from them:

- the command line (``pkmcheck validate``, ``pkmcheck fit``) registers the options of
  :data:`INPUTS` that have a flag (:mod:`pkmcheck.cli.common`) and reads them with
  :func:`read_args`;
- the service reads a multipart form with :func:`read_form` (every field is text there),
  a JSON body through its pydantic models (whose fields the tests hold to
  :data:`INPUTS`), and a worker's job from either;
- :func:`pkmcheck.pipeline.check` and :func:`pkmcheck.pipeline.fit` take the request.

Values are checked where they are read, each by the one parser of its kind, and errors
name the input as the front end called it (``--offset``, ``offset``).

Importing this module is cheap (no numpy, no pydantic, not even :mod:`dataclasses`, whose
import costs ``pkmcheck --help`` 14 ms: the records are named tuples, immutable as
frozen dataclasses are): the command line registers its options from it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

from pkmcheck.errors import OptionError
from pkmcheck.offsets import check_coordinates as _check_coordinates
from pkmcheck.offsets import machine_for_request
from pkmcheck.tolerance import DEFAULT_TOLERANCE_MM, check_tolerance

if TYPE_CHECKING:
    from pkmcheck.gcode.tools import ToolTable
    from pkmcheck.kinematics.machine import MachineDescription

__all__ = [
    "INPUTS",
    "Budgets",
    "CheckRequest",
    "Input",
    "InputKind",
    "PlacementRequest",
    "Route",
    "check_margin",
    "inputs_of",
    "machine_for_request",
    "parse_vector",
    "read_args",
    "read_form",
]

Vec3 = tuple[float, float, float]
#: Which request an input belongs to: ``check`` (validate, trajectory, plot) or ``fit``.
Route = Literal["check", "fit"]
#: How an input's text is read (:data:`_PARSERS`).
InputKind = Literal["machine", "vector", "tools", "ini", "tolerance", "flag", "format", "margin"]

#: The XY margin a nearest placement keeps by default, mm.
DEFAULT_MARGIN_MM = 1.0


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


def parse_vector(text: str, option: str) -> Vec3:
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


# --- the declaration ----------------------------------------------------------------------


class Input(NamedTuple):
    """One input of a request, as every front end reads it.

    Attributes
    ----------
    name
        Its name in the request, in JSON bodies and in forms (``initial_position``).
    kind
        How its text is read (:data:`InputKind`): the one parser of that kind.
    default
        Its value when it is not given.
    flag
        The command line's option (``--initial``), or ``None`` where it has none.
    routes
        The requests that take it.

    What each says to a user is its front end's: the schemas' descriptions (the service,
    OpenAPI) and the options' help (:mod:`pkmcheck.cli.common`).
    """

    name: str
    kind: InputKind
    default: object
    flag: str | None
    routes: tuple[Route, ...]


_BOTH: tuple[Route, ...] = ("check", "fit")

#: Every input a front end reads, in the order forms and help list them. The program
#: itself (a file, a body's ``program`` field, a form's part) is not among them: each
#: front end has its own way to send it.
INPUTS: tuple[Input, ...] = (
    Input("machine", "machine", "isotropic", "--machine", _BOTH),
    # where the part zero is, machine coordinates, mm: replaces G54
    Input("offset", "vector", None, "--offset", _BOTH),
    # where the machine is when the program starts, machine coordinates, mm
    Input("initial_position", "vector", None, "--initial", _BOTH),
    Input("tools", "tools", None, "--tools", _BOTH),
    Input("tolerance", "tolerance", DEFAULT_TOLERANCE_MM, "--tolerance", _BOTH),
    # the controller's limits that time the program: a LinuxCNC INI (a file on the command
    # line, its text in a form or a body)
    Input("ini", "ini", None, "--ini", ("check",)),
    # the command line's --trajectory and --format name an output file and the text
    # format: other things than these fields
    Input("trajectory", "flag", False, None, _BOTH),
    Input("format", "format", None, None, _BOTH),
    Input("rotate", "flag", False, "--rotate", ("fit",)),
    Input("nearest", "flag", False, "--nearest", ("fit",)),
    Input("margin", "margin", DEFAULT_MARGIN_MM, "--margin", ("fit",)),
)


def inputs_of(route: Route) -> tuple[Input, ...]:
    """The inputs a request of ``route`` takes."""
    return tuple(i for i in INPUTS if route in i.routes)


def _vector(text: str, label: str) -> Vec3 | None:
    if not text.strip():
        return None
    # a form may write the JSON array's brackets
    return parse_vector(text.strip().removeprefix("[").removesuffix("]"), label)


def _flag(text: str, label: str) -> bool:
    word = text.strip().lower()
    if word in ("1", "true", "yes", "on"):
        return True
    if word in ("", "0", "false", "no", "off"):
        return False
    raise OptionError(label, f"expected true or false, got {text!r}")


def _tolerance(text: str, label: str) -> float:
    return check_tolerance(text, label) if text.strip() else DEFAULT_TOLERANCE_MM


def _format(text: str, label: str) -> str | None:
    from pkmcheck.formats import format_named

    text = text.strip()
    return format_named(text, option=label).name if text else None


def _margin(text: str, label: str) -> float:
    return check_margin((text or str(DEFAULT_MARGIN_MM)).strip(), label)


def _text(default: str | None) -> Callable[[str, str], str | None]:
    return lambda text, label: text or default


#: The one parser of each kind: ``(text, how the front end names the input) → value``.
_PARSERS: dict[InputKind, Callable[[str, str], Any]] = {
    "machine": _text("isotropic"),
    "vector": _vector,
    "tools": _text(None),
    "ini": _text(None),
    "tolerance": _tolerance,
    "flag": _flag,
    "format": _format,
    "margin": _margin,
}


def read_form(fields: Mapping[str, str], route: Route) -> dict[str, Any]:
    """The inputs of ``route`` from a form's text fields (each absent one its default).

    Raises
    ------
    OptionError
        Naming the first unknown field, or a field whose text its kind refuses.
    """
    declared = inputs_of(route)
    unknown = sorted(set(fields) - {i.name for i in declared})
    if unknown:
        raise OptionError(unknown[0], "unknown field")
    return {
        i.name: _PARSERS[i.kind](fields[i.name], i.name) if i.name in fields else i.default
        for i in declared
    }


def read_args(args: object, route: Route) -> dict[str, Any]:
    """The inputs of ``route`` that the command line has (an :mod:`argparse` namespace
    whose options :func:`pkmcheck.cli.common.add_input_options` registered): text read
    by the parser of its kind, naming the option; an option not given is its default."""
    out: dict[str, Any] = {}
    for i in inputs_of(route):
        if i.flag is None:
            continue
        attr = i.flag.removeprefix("--").replace("-", "_")
        if not hasattr(args, attr):
            continue  # an input this command does not take (fit has no --tolerance)
        given = getattr(args, attr)
        if given is None:
            out[i.name] = i.default
        elif isinstance(given, bool) or i.kind == "margin":
            out[i.name] = given  # a switch, or a margin argparse checked already
        elif i.kind == "tolerance":
            # argparse read the number: the range is checked here, naming the option
            out[i.name] = check_tolerance(given, i.flag)
        elif i.kind == "vector":
            # X,Y,Z only: the brackets of a JSON array are a form's convenience
            out[i.name] = parse_vector(given, i.flag) if given else None
        else:
            out[i.name] = _PARSERS[i.kind](given, i.flag)
    return out


# --- the requests -------------------------------------------------------------------------


class Budgets(NamedTuple):
    """What a request may cost: bounds on the interpretation and the trajectory.

    Attributes
    ----------
    max_motions
        Motions the program may make (``None``: the interpreter's default, 50,000,000).
    max_lines
        Lines executed, every pass through a loop counted (``None``: 20,000,000).
    max_trajectory_points
        Points of the joint trajectory, estimated before it is built (``None``: no limit).
    settings
        What sets ``max_motions``, ``max_lines`` and ``max_violations`` for the user (an
        option, a ``PKMCHECK_*`` variable), named by the refusal of a program beyond them.
    max_violations
        Violations a report validated in chunks may hold (``None``: no bound); beyond it,
        a :class:`~pkmcheck.errors.LimitError` naming ``settings["max_violations"]``.
    """

    max_motions: int | None = None
    max_lines: int | None = None
    max_trajectory_points: int | None = None
    settings: Mapping[str, str] | None = None
    max_violations: int | None = None


class CheckRequest(NamedTuple):
    """A validation, and what to return with its report.

    Attributes
    ----------
    program
        The G-code program (bytes are decoded as the interpreter does).
    machine
        The chosen machine before ``offset`` and ``initial_position``: its description,
        or a preset's name or a machine file's path (loaded by the pipeline; a program of
        1 MiB or more on a preset named so is interpreted while the description loads).
    name
        The program's name in diagnostics (``FILE:LINE:COL``).
    offset : (3,), optional
        Replaces the G54 work offset, machine coordinates, mm (:func:`machine_for_request`).
    initial_position : (3,), optional
        Replaces the machine's initial position, machine coordinates, mm.
    initial_position_from
        How the report names where ``initial_position`` came from (``"the --initial
        option"``); without one, the report says "the machine description".
    tools
        The tool table (``None``: no tools).
    tolerance
        Trajectory tolerance, mm (:func:`~pkmcheck.tolerance.check_tolerance`).
    ini, ini_name
        A LinuxCNC INI file's text and its name in diagnostics: its dynamics
        (:func:`pkmcheck.dynamics.dynamics_from_ini`) time the program
        (``report.timing``). Without it, a machine that gives ``dynamics`` is timed with
        them; otherwise the report has no ``timing``.
    chunk
        Validate a program of more than this many motions in chunks of about that many
        (:mod:`pkmcheck.validate.stream`: memory bounded whatever its length, the same
        report; the program is interpreted twice) when nothing asks for all its motions
        at once (a trajectory, a picture, the timing); ``None``: never.
    subroutine_dirs, subroutine_sources
        Where ``o<name> call`` finds ``NAME.ngc`` when the program does not define it:
        folders, and extra files by name (searched first).
    budgets
        Bounds on the interpretation and the trajectory (:class:`Budgets`).
    workers
        Threads the validation may use for a large program.
    partial
        A program with erroneous lines still gets a report when a motion could be
        checked (each such line refused, an error of the report); without it, any error
        raises.
    report_trajectory
        Return the joint trajectory in the report.
    trajectory
        Return the joint trajectory itself (``CheckedProgram.trajectory``), for the caller
        to export (the service streams it).
    export
        Return the joint trajectory as the text of this trajectory format (``json``,
        ``csv``, ``gcode``); never for a program with refused lines.
    picture
        Return the validation picture in this picture format (``svg``, ``png``).
    """

    program: bytes | str
    machine: MachineDescription | str = "isotropic"
    name: str = "<program>"
    offset: Sequence[float] | None = None
    initial_position: Sequence[float] | None = None
    initial_position_from: str = "the request"
    tools: ToolTable | None = None
    tolerance: float = DEFAULT_TOLERANCE_MM
    ini: str | None = None
    ini_name: str = "<ini>"
    chunk: int | None = None
    subroutine_dirs: Sequence[str] = ()
    subroutine_sources: Mapping[str, str | bytes] | None = None
    budgets: Budgets = Budgets()
    workers: int = 1
    partial: bool = False
    report_trajectory: bool = False
    trajectory: bool = False
    export: str | None = None
    picture: str | None = None


class PlacementRequest(NamedTuple):
    """A placement search (``pkmcheck fit``, ``POST /v1/fit``).

    Attributes
    ----------
    program, name, tools, subroutine_dirs, budgets
        As in :class:`CheckRequest` (the trajectory budget aside).
    machine
        The chosen machine, its description (its initial position replaced by
        ``initial_position`` if given).
    offset : (3,), optional
        The G54 offset the search starts from, machine coordinates, mm; its Z is kept.
        Default: the machine's.
    initial_position : (3,), optional
        Where the machine is when the program starts; it stays there while the part moves.
    rotate
        Also search the rotation about Z (G10 L2 R).
    nearest
        The smallest move from ``offset`` that makes the program valid with ``margin``
        mm to spare, instead of the largest margin.
    margin
        With ``nearest``: the XY margin the path keeps from the limits, mm.
    picture
        Also draw the placement in this picture format (``svg``, ``png``).
    """

    program: bytes | str
    machine: MachineDescription
    name: str = "<program>"
    offset: Sequence[float] | None = None
    initial_position: Sequence[float] | None = None
    tools: ToolTable | None = None
    subroutine_dirs: Sequence[str] = ()
    budgets: Budgets = Budgets()
    rotate: bool = False
    nearest: bool = False
    margin: float = DEFAULT_MARGIN_MM
    picture: str | None = None

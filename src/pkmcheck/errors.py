"""The one error hierarchy of pkmcheck.

Every error the library raises on purpose derives from :class:`PkmcheckError`. Each one
carries *where* the problem is (a field path, a line and a column) and *what was
expected there*, in one sentence, so that the CLI and the service can show it without
guessing::

    PkmcheckError                  anything pkmcheck rejects on purpose
    ├── MachineError               a machine description that is not usable
    │                              (.field: dotted path such as "legs.0.length")
    ├── ClusterError               a Dask scheduler that cannot be reached
    │                              (.address: the scheduler's address)
    ├── OptionError                a request option that is not usable
    │   │                          (.option: its name, e.g. "offset", "tolerance")
    │   ├── LimitError             a request that would need more than a limit allows
    │   │                          (.limit: the limit, .setting: what sets it)
    │   └── InputFileError         a file named on the command line that cannot be read
    │                              as one (.path: the file as the user named it)
    └── SourceError                text with a position: .diagnostics, each with
        │                          (source, line, column, message)
        ├── ToolTableError         a LinuxCNC tool table that cannot be read
        ├── IniError               a LinuxCNC INI file whose dynamics cannot be used
        └── GcodeError             a G-code program that cannot be interpreted
            ├── BudgetError        one that does not end within a bound on its work
            │                      (.bound: "max_motions" or "max_lines", .limit)
            └── NotTextError       a file that is not text at all (binary)

A failed *validation* is not an error: it is a report with ``ok == False``. Only input
that cannot be used at all raises.

Lines and columns are 1-based, as compilers and editors show them.

Every error pickles (the service computes in worker processes and re-raises there what a
worker raised), and :func:`from_validation_error` is the one translation of a pydantic
validation error into one of these.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:
    from pydantic import ValidationError

__all__ = [
    "BudgetError",
    "ClusterError",
    "Diagnostic",
    "GcodeError",
    "IniError",
    "InputFileError",
    "LimitError",
    "MachineError",
    "NotTextError",
    "OptionError",
    "PkmcheckError",
    "SourceError",
    "ToolTableError",
    "dotted_path",
    "from_validation_error",
]


class PkmcheckError(Exception):
    """Base of every error pkmcheck raises on purpose.

    Parameters
    ----------
    message
        One sentence saying what is wrong and what was expected instead.
    """

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message

    def __str__(self) -> str:
        return self.message

    def __reduce__(self) -> tuple[Any, ...]:
        # The subclasses' constructors take other arguments than ``args`` (keyword-only,
        # diagnostics...), so the default ``cls(*args)`` cannot rebuild them: restore the
        # attributes instead.
        return (_restore, (type(self), self.args, dict(self.__dict__)))


def _restore(
    cls: type[PkmcheckError], args: tuple[Any, ...], state: dict[str, Any]
) -> PkmcheckError:
    exc = cls.__new__(cls, *args)
    exc.__dict__.update(state)
    return exc


class MachineError(PkmcheckError):
    """A machine description that cannot be used.

    Parameters
    ----------
    field
        Dotted path of the offending field (``"legs.1.rail_angle_deg"``), or ``""`` when the
        document as a whole is wrong (not JSON, unknown preset name...).
    message
        What is wrong with it and what was expected.
    source
        Where the description came from (preset name or file path), for messages.
    """

    def __init__(self, field: str, message: str, *, source: str = "") -> None:
        self.field = field
        self.source = source
        where = f"{source}: " if source else ""
        at = f"field '{field}': " if field else ""
        super().__init__(f"{where}{at}{message}")
        self.detail = message


class ClusterError(PkmcheckError):
    """A Dask scheduler that cannot be reached (or a cluster that cannot be started).

    Parameters
    ----------
    address
        The scheduler's address as the user gave it (``"tcp://host:8786"``), or
        ``"LocalCluster"`` for a local cluster that did not start.
    message
        What went wrong and what was expected.
    """

    def __init__(self, address: str, message: str) -> None:
        self.address = address
        super().__init__(f"scheduler {address}: {message}")
        self.detail = message


class OptionError(PkmcheckError):
    """A request option (offset, tolerance, format...) that cannot be used.

    Parameters
    ----------
    option
        Name of the option as the user spelled it (``"offset"``, ``"--tolerance"``).
    message
        What is wrong with it and what was expected.
    """

    def __init__(self, option: str, message: str) -> None:
        self.option = option
        super().__init__(f"option '{option}': {message}")
        self.detail = message


class LimitError(OptionError):
    """A request whose work or answer would exceed a limit (points, motions, memory).

    Raised *before* the memory is spent, from what the request says (lengths, tolerance,
    repeat counts), so that a small request cannot make a large job.

    Parameters
    ----------
    option
        The field of the request that asks for too much (``"tolerance"``, ``"program"``).
    message
        What would exceed the limit, and by how much.
    limit
        The limit (a count, or bytes).
    setting
        What sets the limit: a keyword argument or a ``PKMCHECK_*`` setting.
    """

    def __init__(self, option: str, message: str, *, limit: int, setting: str) -> None:
        super().__init__(option, message)
        self.limit = limit
        self.setting = setting


class InputFileError(OptionError):
    """A file named by an option that cannot be read as an input: missing, unreadable,
    not a regular file (a device, a FIFO, a directory: no end to read), or too large.

    Parameters
    ----------
    option
        The option or argument that names it (``"FILE"``, ``"--tools"``).
    path
        The file as the user named it.
    message
        What is wrong with it and what was expected.
    """

    def __init__(self, option: str, path: str, message: str) -> None:
        super().__init__(option, message)
        self.path = path

    def __str__(self) -> str:
        return f"{self.path}: {self.detail}"


class Diagnostic(NamedTuple):
    """One positioned problem in a text input (a named tuple: no dataclass machinery to
    import when the command line starts).

    Attributes
    ----------
    line, column
        1-based position of the offending word (column counts characters of the line as
        it was read, after decoding).
    message
        One sentence: what is wrong and what was expected.
    source
        File name (or ``"<program>"``) for ``FILE:LINE:COL: error: MESSAGE`` output.
    """

    line: int
    column: int
    message: str
    source: str = "<program>"

    def format(self, source: str | None = None) -> str:
        """Render as ``FILE:LINE:COL: error: MESSAGE``."""
        return f"{source or self.source}:{self.line}:{self.column}: error: {self.message}"


class SourceError(PkmcheckError):
    """Text input with one or more positioned problems.

    Parameters
    ----------
    diagnostics
        Every problem found, in source order (at least one).
    """

    def __init__(self, diagnostics: Iterable[Diagnostic]) -> None:
        self.diagnostics: Sequence[Diagnostic] = tuple(diagnostics)
        if not self.diagnostics:
            raise ValueError("a SourceError needs at least one diagnostic")
        first = self.diagnostics[0]
        more = len(self.diagnostics) - 1
        tail = f" (and {more} more)" if more else ""
        super().__init__(first.format() + tail)

    @property
    def line(self) -> int:
        """Line of the first problem."""
        return self.diagnostics[0].line

    @property
    def column(self) -> int:
        """Column of the first problem."""
        return self.diagnostics[0].column


class ToolTableError(SourceError):
    """A LinuxCNC tool table that cannot be read."""


class IniError(SourceError):
    """A LinuxCNC INI file whose dynamics (velocities, accelerations, servo period)
    cannot be used: each diagnostic names the INI line and the section and key."""


class GcodeError(SourceError):
    """A G-code program that cannot be interpreted (all its errors, capped)."""


class BudgetError(GcodeError):
    """A program that does not end within a bound on its work: more motions or more
    executed lines than allowed (an endless loop, or a canned cycle repeated millions of
    times). One of its diagnostics (``index``) points at the loop that runs on, or at the
    word that asks for the motions.

    Parameters
    ----------
    diagnostics
        The problems found (the bound's among them).
    bound
        Which bound: ``"max_motions"`` or ``"max_lines"`` (the keyword of
        :func:`pkmcheck.gcode.interpret`).
    limit
        Its value.
    index
        Which diagnostic is the bound's.
    """

    def __init__(self, diagnostics: Iterable[Diagnostic], *, bound: str, limit: int,
                 index: int = 0) -> None:
        super().__init__(diagnostics)
        self.bound = bound
        self.limit = limit
        self.index = index


class NotTextError(GcodeError):
    """A program file that is not text (an executable, an image, UTF-16): one error at
    its first binary byte, instead of one per bad character."""


def dotted_path(loc: tuple[str | int, ...]) -> str:
    """A pydantic error location as a dotted field path: ``("legs", 0, "length")`` →
    ``"legs.0.length"``."""
    return ".".join(str(p) for p in loc)


def from_validation_error(
    exc: ValidationError,
    *,
    field: Callable[[tuple[str | int, ...]], str] = dotted_path,
    whole: str = "",
    machine_source: str | None = None,
    unknown_field: str = "unknown field",
) -> MachineError | OptionError:
    """The error of pkmcheck that says what pydantic found first.

    Parameters
    ----------
    exc
        The validation error (of a request body, a machine description, the settings).
    field
        How a location is named for the user (default :func:`dotted_path`).
    whole
        The name used when the location is empty (the document as a whole: ``"body"``).
    machine_source
        Given, the document is a machine description from this source and the result is a
        :class:`MachineError`; otherwise an :class:`OptionError` naming the field.
    unknown_field
        The message for a field the model does not have.

    Returns
    -------
    MachineError or OptionError
        To be raised ``from None`` (the pydantic trace says nothing more to a user).
    """
    first = exc.errors(include_url=False)[0]
    path = field(tuple(first["loc"])) or whole
    kind = first["type"]
    if kind == "json_invalid":
        message = f"not valid JSON: {first['msg']}"
    elif kind == "extra_forbidden":
        message = unknown_field
    elif kind == "missing":
        message = "this field is required"
    else:
        # A validator's own sentence, without pydantic's "Value error, " in front.
        message = str(first["msg"]).removeprefix("Value error, ")
    if machine_source is not None:
        return MachineError(path, message, source=machine_source)
    return OptionError(path, message)

"""What the commands share: the options of a request's inputs (``--machine``,
``--offset``, ``--tools`` ...), ``X,Y,Z`` vectors, reading files.

The options of a request's inputs are registered from their one declaration,
:data:`pkmcheck.request.INPUTS` (:func:`add_input_options`), and read back with
:func:`pkmcheck.request.read_args`.

Importing this module is cheap (argparse, :mod:`pkmcheck.errors` and
:mod:`pkmcheck.request`): the library is imported by the functions that need it, when a
command runs.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from pkmcheck.errors import OptionError
from pkmcheck.inputs import read_input
from pkmcheck.request import INPUTS, check_margin, parse_vector

if TYPE_CHECKING:
    from pkmcheck.gcode.tools import ToolTable
    from pkmcheck.kinematics.machine import MachineDescription

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_OK",
    "EXIT_VIOLATION",
    "MAX_MOTIONS_SETTING",
    "Subparsers",
    "add_input_options",
    "add_machine_option",
    "add_max_motions_option",
    "add_tools_option",
    "add_vector_option",
    "join_vector_values",
    "keep_freed_memory",
    "load_machine_option",
    "parse_vector",
    "read_input",
    "read_tool_table",
    "write_output",
]

Subparsers = argparse._SubParsersAction  # the type argparse's add_subparsers returns

EXIT_OK = 0
EXIT_VIOLATION = 1
EXIT_BAD_INPUT = 2

VECTOR_METAVAR = "X,Y,Z"

#: Options registered by :func:`add_vector_option`; their value may start with ``-``.
_VECTOR_FLAGS: set[str] = set()

# A value such as "-10,0,0" or "-.5,1,2": argparse would take it for an option.
_NEGATIVE_VECTOR = re.compile(r"^-(\d|\.\d)")


#: What each input's option says on the command line, and its metavar (the help of a
#: request's input for a command that has words of its own: ``help`` of
#: :func:`add_input_options`).
_OPTION_HELP: dict[str, tuple[str | None, str]] = {
    "machine": ("NAME|FILE", "preset name or machine file, .json or .toml (default: isotropic)"),
    "offset": (VECTOR_METAVAR, "G54 work offset: the part zero in machine coordinates, mm"),
    "initial_position": (VECTOR_METAVAR, "initial machine position, machine coordinates, "
                         "mm (default: the machine description's)"),
    "tools": ("FILE", "LinuxCNC tool table (lengths in mm)"),
    "tolerance": ("MM", "trajectory tolerance, mm (default 0.001)"),
    "ini": ("FILE", "LinuxCNC INI file: time the program under its limits and check the "
            "joints' velocities and accelerations (docs/timing.md)"),
    "rotate": (None, "also search the rotation about Z (G10 L2 R)"),
    "nearest": (None, "the smallest move from the offset that makes the program valid "
                "(instead of the largest margin)"),
    "margin": ("MM", "with --nearest: the XY margin the path keeps from the limits, mm "
               "(default 1)"),
}


def _margin(text: str) -> float:
    try:
        return check_margin(text)
    except OptionError as exc:  # argparse's own error: usage and exit status 2
        raise argparse.ArgumentTypeError(exc.detail) from None


def add_input_options(parser: argparse.ArgumentParser, names: Sequence[str],
                      help: Mapping[str, str] | None = None) -> None:
    """The options of the request inputs ``names`` (:data:`pkmcheck.request.INPUTS`), by
    their declared flag, default and kind; ``help`` replaces what an option says.

    Values stay text (a switch a bool, ``--tolerance`` and ``--margin`` numbers argparse
    reads): each is read by its kind's parser (:func:`pkmcheck.request.read_args`), which
    names the option.
    """
    declared = {i.name: i for i in INPUTS}
    for name in names:
        spec = declared[name]
        assert spec.flag is not None, f"{name} has no command-line option"
        metavar, text = _OPTION_HELP[name]
        text = (help or {}).get(name, text)
        if spec.kind == "vector":
            add_vector_option(parser, spec.flag, text)
        elif spec.kind == "flag":
            parser.add_argument(spec.flag, action="store_true", help=text)
        elif spec.kind == "margin":
            parser.add_argument(spec.flag, type=_margin, default=spec.default,
                                metavar=metavar, help=text)
        elif spec.kind == "tolerance":
            # a number first, as argparse reads one; its range is the tolerance's parser's
            parser.add_argument(spec.flag, type=float, default=None, metavar=metavar,
                                help=text)
        else:
            parser.add_argument(spec.flag, default=spec.default, metavar=metavar, help=text)


def add_machine_option(parser: argparse.ArgumentParser) -> None:
    """``--machine NAME|FILE`` (default ``isotropic``): read by :func:`load_machine_option`."""
    add_input_options(parser, ("machine",))


def add_tools_option(parser: argparse.ArgumentParser) -> None:
    """``--tools FILE``: a LinuxCNC tool table, read by :func:`read_tool_table`."""
    add_input_options(parser, ("tools",))


def add_subroutines_option(parser: argparse.ArgumentParser) -> None:
    """``--subroutines DIR`` (repeatable): where ``o<name> call`` finds ``NAME.ngc``."""
    parser.add_argument("--subroutines", metavar="DIR", action="append", default=[],
                        help="folder of subroutine files NAME.ngc for o<name> call "
                        "(repeatable; searched in order)")


def add_max_motions_option(parser: argparse.ArgumentParser) -> None:
    """``--max-motions N``: the bound on the motions a program may make."""
    from pkmcheck.bounds import DEFAULT_MAX_MOTIONS  # constants only: cheap

    parser.add_argument(
        "--max-motions", type=_positive_count, metavar="N", default=DEFAULT_MAX_MOTIONS,
        help=f"refuse a program that makes more than N motions, an endless loop's guard "
        f"(default {DEFAULT_MAX_MOTIONS:,})",
    )


#: How the refusal of a program past ``--max-motions`` names the bound.
MAX_MOTIONS_SETTING = {"max_motions": "--max-motions"}


def _positive_count(text: str) -> int:
    try:
        value = int(text.replace(",", "").replace("_", ""))
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number ≥ 1, got {text!r}")
    return value


def add_vector_option(parser: argparse.ArgumentParser, flag: str, help: str, *,
                      repeatable: bool = False) -> None:
    """An ``X,Y,Z`` option, parsed by :func:`parse_vector` (``repeatable``: a list of
    every value given, empty by default).

    Its value may start with a minus sign (``--offset -10,0,0``): :func:`join_vector_values`
    joins it to the flag before argparse sees it.
    """
    _VECTOR_FLAGS.add(flag)
    if repeatable:
        parser.add_argument(flag, metavar=VECTOR_METAVAR, help=help, action="append",
                            default=[])
    else:
        parser.add_argument(flag, metavar=VECTOR_METAVAR, help=help)


def join_vector_values(argv: Sequence[str]) -> list[str]:
    """``[..., "--offset", "-10,0,0", ...]`` → ``[..., "--offset=-10,0,0", ...]``.

    argparse takes any word starting with ``-`` that is not a plain negative number for an
    option, so ``--offset -10,0,0`` would be "expected one argument"; joined with ``=`` it
    is the option's value.
    """
    out: list[str] = []
    args = list(argv)
    i = 0
    while i < len(args):
        word = args[i]
        if (
            word in _VECTOR_FLAGS
            and i + 1 < len(args)
            and _NEGATIVE_VECTOR.match(args[i + 1])
        ):
            out.append(f"{word}={args[i + 1]}")
            i += 2
            continue
        if word == "--":
            out.extend(args[i:])
            break
        out.append(word)
        i += 1
    return out


def load_machine_option(args: argparse.Namespace) -> MachineDescription:
    """The machine of ``--machine`` (a preset name or a file)."""
    from pkmcheck.kinematics.machine import load_machine

    return load_machine(args.machine)


def read_tool_table(path: str) -> ToolTable:
    """Read and parse the ``--tools`` file; its errors are positioned in that file.

    Raises
    ------
    OptionError
        If the file cannot be read.
    ToolTableError
        If it is not a LinuxCNC tool table (diagnostics carry ``path`` as their source).
    """
    from pkmcheck.errors import Diagnostic, ToolTableError
    from pkmcheck.gcode.tools import parse_tool_table

    text = read_input(path, "--tools").decode("utf-8", errors="replace")
    try:
        return parse_tool_table(text, name=path)
    except ToolTableError as exc:
        raise ToolTableError(
            [Diagnostic(d.line, d.column, d.message, path) for d in exc.diagnostics]
        ) from None


def write_output(path: str, data: bytes | str, option: str) -> None:
    """Write an output file (text as UTF-8).

    Raises
    ------
    OptionError
        Naming ``option`` if the file cannot be written.
    """
    try:
        if isinstance(data, str):
            Path(path).write_text(data, encoding="utf-8")
        else:
            Path(path).write_bytes(data)
    except OSError as exc:
        raise OptionError(option, f"cannot write {path}: {exc.strerror}") from None


def keep_freed_memory() -> None:
    """Let glibc's malloc reuse freed blocks instead of returning them to the system.

    The interpreter and the validation allocate and free many arrays of megabytes; by
    default glibc maps each afresh (``mmap``) and unmaps it on free, and touching fresh
    pages costs more than the arithmetic on them (~0.4 s on 10⁶ lines). A one-shot CLI
    process loses nothing by keeping its freed memory until it exits. Elsewhere (no
    glibc) this does nothing.
    """
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return
    m_trim_threshold, m_mmap_threshold, m_arena_max = -1, -3, -8  # <malloc.h>
    mallopt(m_mmap_threshold, 32 * 1024 * 1024)  # glibc's maximum on 64-bit
    mallopt(m_trim_threshold, 1 << 30)
    # one arena for every thread: the blocks a reader or loading thread frees are then
    # reused by the others instead of held in its own arena (peak 232 MiB instead of 271
    # on the 10⁶-line program; its time unchanged, medians of 8 alternated runs)
    mallopt(m_arena_max, 1)

"""The ``pkmcheck`` command line: ``zone``, ``compare``, ``motions``, ``validate``, ``serve``.

Every command turns library errors into ``FILE:LINE:COL: error: MESSAGE`` (or
``pkmcheck: error: MESSAGE`` for errors without a position) on stderr and exit status 2;
it never shows a traceback for bad input.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from pkmcheck.errors import PkmcheckError, SourceError

__all__ = ["main"]

Handler = Callable[[argparse.Namespace], int]

EXIT_OK = 0
EXIT_VIOLATION = 1
EXIT_BAD_INPUT = 2


def _report_error(exc: PkmcheckError, source: str | None) -> None:
    if isinstance(exc, SourceError):
        for diag in exc.diagnostics:
            print(diag.format(source), file=sys.stderr)
    else:
        print(f"pkmcheck: error: {exc}", file=sys.stderr)


# --- zone / compare ---------------------------------------------------------------------


def _add_zone_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from pkmcheck import zone_cli

    zone_cli.add_commands(sub)


# --- motions ----------------------------------------------------------------------------


def _add_motions_command(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    try:
        from pkmcheck.gcode import cli as gcode_cli
    except ImportError:  # the interpreter's command is registered once it exists
        return
    gcode_cli.add_commands(sub)


# --- validate ---------------------------------------------------------------------------


def _add_validate_command(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    try:
        from pkmcheck import validate_cli
    except ImportError:
        return
    validate_cli.add_commands(sub)


# --- serve ------------------------------------------------------------------------------


def _add_serve_command(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    try:
        from pkmcheck import serve_cli
    except ImportError:
        return
    serve_cli.add_commands(sub)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available sub-command."""
    parser = argparse.ArgumentParser(
        prog="pkmcheck",
        description="Certified toolpath validation for planar parallel XY tables.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_zone_commands(sub)
    _add_motions_command(sub)
    _add_validate_command(sub)
    _add_serve_command(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pkmcheck`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    handler: Handler = args.handler
    try:
        return handler(args)
    except PkmcheckError as exc:
        _report_error(exc, getattr(args, "error_source", None))
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # `pkmcheck motions big.nc | head`
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

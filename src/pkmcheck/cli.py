"""The ``pkmcheck`` command line: ``zone``, ``compare``, ``motions``, ``validate``, ``serve``.

Every command turns library errors into ``FILE:LINE:COL: error: MESSAGE`` (or
``pkmcheck: error: MESSAGE`` for errors without a position) on stderr and exit status 2;
it never shows a traceback for bad input.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from pkmcheck import serve_cli, validate_cli, zone_cli
from pkmcheck.errors import PkmcheckError, SourceError
from pkmcheck.gcode import cli as gcode_cli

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


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available sub-command."""
    parser = argparse.ArgumentParser(
        prog="pkmcheck",
        description="Certified toolpath validation for planar parallel XY tables.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    # Each module registers its own sub-commands with a handler returning the exit status.
    for module in (zone_cli, gcode_cli, validate_cli, serve_cli):
        module.add_commands(sub)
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

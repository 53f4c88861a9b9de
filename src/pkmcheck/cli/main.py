"""The ``pkmcheck`` console script: ``zone``, ``compare``, ``motions``, ``validate``, ``fit``,
``optimize``, ``batch``, ``design``, ``linuxcnc``, ``filter``, ``serve``.

Every command turns library errors into ``FILE:LINE:COL: error: MESSAGE`` (``FILE: error:
MESSAGE`` for an input file that cannot be read, ``pkmcheck: error: MESSAGE`` for errors
without a file) on stderr and exit status 2;
it never shows a traceback for bad input.

Only argparse and the command modules' registrations are imported here; a command imports
the library it runs when it runs (``pkmcheck --help`` loads neither numpy nor pydantic).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from pkmcheck.cli import (
    batch,
    design,
    fit,
    linuxcnc,
    motions,
    optimize,
    serve,
    validate,
    zone,
)
from pkmcheck.cli.common import EXIT_BAD_INPUT, EXIT_OK, join_vector_values
from pkmcheck.errors import InputFileError, PkmcheckError, SourceError

__all__ = ["build_parser", "main", "run"]

Handler = Callable[[argparse.Namespace], int]


def _report_error(exc: PkmcheckError) -> None:
    if isinstance(exc, SourceError):
        for diag in exc.diagnostics:
            print(diag.format(), file=sys.stderr)
    elif isinstance(exc, InputFileError):
        print(f"{exc.path}: error: {exc.detail}", file=sys.stderr)
    else:
        print(f"pkmcheck: error: {exc}", file=sys.stderr)


class StrictParser(argparse.ArgumentParser):
    """An argument parser that takes no abbreviation of an option.

    argparse's default completes a prefix (``--ini`` for ``--initial``): a mistyped or
    guessed option (``--ini FILE`` meant as a settings file) would be silently taken for
    another. Sub-commands are built by the parser's own class, so every one is strict.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    from pkmcheck import __version__  # a constant: the package's lazy names load nothing

    parser = StrictParser(
        prog="pkmcheck",
        description="Certified toolpath validation for planar parallel XY tables.",
    )
    parser.add_argument("--version", action="version", version=f"pkmcheck {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    # Each module registers its own sub-commands with a handler returning the exit status.
    for module in (zone, motions, validate, fit, optimize, batch, design, linuxcnc, serve):
        module.add_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pkmcheck`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(join_vector_values(sys.argv[1:] if argv is None else argv))
    handler: Handler = args.handler
    if args.command != "serve":
        # Pydantic reads the entry points of every installed distribution for its plugins
        # when it builds its first model (~30 ms with the test tools installed); a
        # command that runs once and exits uses none. The service keeps them; so does a
        # user who sets the variable (pydantic's documented switch).
        os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
    if args.command not in ("serve", "fit"):
        # OpenBLAS (numpy's BLAS) starts a thread per core when numpy is imported, and
        # they spin for a while: ~50 ms of CPU taken from the command's own threads on
        # two cores. Only `fit` makes products large enough for them (the validation's
        # are rows of three, written out: arrays.linear_rows); numpy reads the variable
        # when it is first imported, which is after this. A user's setting wins.
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    # numpy's huge-page advice makes a long program's arrays compact memory on their
    # first touch (pkmcheck.process); numpy reads the variable at its import, after this,
    # and `serve`'s workers inherit it. A user's setting wins.
    os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")
    try:
        return handler(args)
    except PkmcheckError as exc:
        _report_error(exc)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # `pkmcheck motions big.nc | head`
        return EXIT_OK


def run() -> NoReturn:
    """The ``pkmcheck`` console script (and ``python -m pkmcheck.cli``): :func:`main`, then
    exit without tearing the interpreter down.

    After a large program, freeing every array and module object one by one takes 70–100
    ms (measured on 10⁶ lines, a third of a ``motions --summary``); the operating system
    releases the memory at once. Output is flushed first; every file a command writes is
    closed when it returns. ``serve`` exits the ordinary way (its server has shut down,
    and its worker processes are joined by their own handlers).
    """
    argv = sys.argv[1:]
    status = main(argv)
    if argv[:1] == ["serve"]:
        sys.exit(status)
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except BrokenPipeError:  # `pkmcheck motions big.nc | head` closed the pipe
        pass
    os._exit(status)


if __name__ == "__main__":  # pragma: no cover
    run()

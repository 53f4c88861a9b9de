"""``pkmcheck batch PROGRAM...``: every program on every machine, on Dask workers.

::

    pkmcheck batch PROGRAM... --out DIR [--machine NAME|FILE ...] [--offset X,Y,Z ...]
                   [--scheduler ADDRESS] [--workers N]

One task a program × machine (× offset) pair, as ``pkmcheck validate PROGRAM --machine M
[--offset X,Y,Z] --format json`` runs it: ``DIR/results.csv`` has a row a pair and
``DIR/reports/`` the JSON reports (:mod:`pkmcheck.batch.run`). A rerun skips the pairs
done. Without ``--scheduler`` the tasks run on ``--workers`` processes of this host
(default: one per usable CPU); with it, on the cluster of that scheduler.

A progress bar is drawn on stderr when it is a terminal; the last line on stdout sums
the batch up.

Exit status: 0 when every pair is valid, 1 when one is not (not valid, no motion,
refused, unreadable, failed), 2 for unusable input (a machine, an option, a scheduler
that cannot be reached: ``pkmcheck: error: MESSAGE``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from pkmcheck.cli.common import (
    EXIT_OK,
    EXIT_VIOLATION,
    Subparsers,
    _positive_count,
    add_vector_option,
    parse_vector,
)

if TYPE_CHECKING:
    from pkmcheck.batch.run import BatchSummary

__all__ = ["ProgressBar", "add_commands", "summary_text"]


class ProgressBar:
    """``[#####.....] 12/40 pairs`` redrawn in place on a terminal.

    Parameters
    ----------
    stream
        Where to draw (a terminal: the caller checks).
    width
        Characters of the bar.
    """

    def __init__(self, stream: TextIO, width: int = 30) -> None:
        self.stream = stream
        self.width = width

    def __call__(self, done: int, total: int) -> None:
        filled = self.width * done // total if total else self.width
        bar = "#" * filled + "." * (self.width - filled)
        self.stream.write(f"\r[{bar}] {done}/{total} pairs")
        if done == total:
            self.stream.write("\n")
        self.stream.flush()


def summary_text(summary: BatchSummary, table: Path) -> str:
    """One line: the pairs, how many were done before, and the count of each status."""
    statuses = ("valid", "not_valid", "no_motion", "refused", "unreadable", "failed")
    counts = ", ".join(f"{summary.count(s)} {s.replace('_', ' ')}" for s in statuses
                       if summary.count(s))
    pairs = len(summary.rows)
    return (f"{table}: {pairs} pair{'' if pairs == 1 else 's'} ({summary.ran} checked, "
            f"{summary.skipped} done before): {counts or 'none'}\n")


def _run_batch(args: argparse.Namespace) -> int:
    from pkmcheck.batch.cluster import open_client
    from pkmcheck.batch.run import machines_of, pairs_of, run_batch

    machines = machines_of(args.machine or ["isotropic"])
    offsets: list[tuple[float, float, float] | None] = [
        parse_vector(text, "--offset") for text in args.offset]
    pairs = pairs_of(args.programs, machines, offsets or [None])
    out = Path(args.out)
    progress = ProgressBar(sys.stderr) if sys.stderr.isatty() else None
    with open_client(args.scheduler, workers=args.workers) as client:
        summary = run_batch(client, pairs, out, progress=progress)
    sys.stdout.write(summary_text(summary, out / "results.csv"))
    return EXIT_OK if summary.ok else EXIT_VIOLATION


def add_commands(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """Register ``batch``."""
    p = sub.add_parser(
        "batch",
        help="validate every program on every machine, on Dask workers",
        description="Validate each PROGRAM on each --machine (and at each --offset) as "
        "'pkmcheck validate --format json' does, one Dask task a pair: DIR/results.csv "
        "gets a row a pair, DIR/reports/ the JSON reports. A rerun skips the pairs done "
        "(same program text, machine and offset). Exit 0 when every pair is valid, 1 when "
        "one is not, 2 for unusable input.",
    )
    p.add_argument("programs", metavar="PROGRAM", nargs="+", help="G-code programs")
    p.add_argument("--machine", action="append", default=[], metavar="NAME|FILE",
                   help="preset name or machine file, .json or .toml (repeatable; "
                   "default: isotropic)")
    add_vector_option(p, "--offset", "G54 work offset: the part zero in machine "
                      "coordinates, mm (repeatable: every program at each)", repeatable=True)
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder of results.csv and reports/ (made if missing)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler, tcp://HOST:PORT (default: worker "
                   "processes on this host)")
    p.add_argument("--workers", type=_positive_count, metavar="N",
                   help="worker processes on this host without --scheduler (default: one "
                   "per usable CPU)")
    p.set_defaults(handler=_run_batch)

"""``pkmcheck design [PROGRAM...]``: a sweep over machine designs, on Dask.

::

    pkmcheck design [PROGRAM...] [--machine NAME|FILE]... [--length R] [--rail-distance R]
                    [--rail-bearing-deg R] [--rail-angle-deg R] [--lambda-min R] [--lambda-max R]
                    [--scheduler tcp://HOST:PORT | --workers N] [--out DIR]
                    [--plot-format svg|png]

Each range ``R`` is ``START:STOP:COUNT`` or one value; the designs are every combination
of the base machines and the ranges (:mod:`pkmcheck.design.grid`). Prints a table, and
with ``--out`` writes ``DIR/designs.csv`` and ``DIR/pareto.svg`` (or ``.png``).

Exit status: 0 when the sweep ran, 2 for unusable input (a bad range names its option)
or a scheduler that cannot be reached.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from pkmcheck.cli.common import (
    _VECTOR_FLAGS,
    EXIT_OK,
    Subparsers,
    _positive_count,
    keep_freed_memory,
    read_input,
    write_output,
)
from pkmcheck.errors import OptionError

if TYPE_CHECKING:
    from pkmcheck.design import DesignResult, Sweep

__all__ = ["add_commands", "format_sweep_text"]

#: Every option of a range, with its parameter (the order of the table's columns).
_RANGE_OPTIONS = (
    ("--length", "length", "both legs' length L1 = L2, mm"),
    ("--rail-distance", "rail_distance", "distance between the rails' origins |O1O2|, mm "
     "(rail 2 moved along the base's direction from O1)"),
    ("--rail-bearing-deg", "rail_bearing_deg", "direction of O1O2 from the x axis, degrees "
     "(rail 2's origin turned about O1)"),
    ("--rail-angle-deg", "rail_angle_deg", "direction of rail 2, degrees (rail 1 keeps its)"),
    ("--lambda-min", "lambda_min", "lower velocity-amplification bound"),
    ("--lambda-max", "lambda_max", "upper velocity-amplification bound"),
)


def _pair(lo: float, hi: float, digits: int = 3) -> str:
    if math.isnan(lo):
        return "-"
    return f"{lo:.{digits}f}-{hi:.{digits}f}"


def _row(r: DesignResult, on_front: bool, programs: int) -> str:
    d = r.design
    length = f"{d.length[0]:.1f}" if d.length[0] == d.length[1] else f"{d.length[0]:.1f}/" \
        f"{d.length[1]:.1f}"
    head = (f"{'*' if on_front else ' '} {d.machine.name:<16} {length:>7} {d.rail_distance:>8.1f}"
            f" {d.rail_bearing_deg:>6.1f} {d.rail_angle_deg:>6.1f} {_pair(*d.lambda_bounds):>11}")
    if not r.has_zone:
        return f"{head}  {r.status}"
    fits = f"{len(r.programs_fit)}/{programs}" if programs else "-"
    tail = "" if r.status == "ok" else f"  ({r.status})"
    return (f"{head} {r.zone_side:>9.1f} {r.square_side:>8.1f} {r.square_side ** 2:>9.0f}"
            f" {_pair(*r.lambda_inscribed):>11} {r.lambda_ratio:>6.2f}"
            f" {_pair(*r.lambda_workspace):>11} {fits:>5}{tail}")


def format_sweep_text(sweep: Sweep) -> str:
    """The readable table: one line per design, ``*`` before the non-dominated ones."""
    head = (f"  {'design':<16} {'L mm':>7} {'|O1O2|':>8} {'O1O2 °':>6} {'α2 °':>6} {'λ bounds':>11}"
            f" {'zone mm':>9} {'square':>8} {'area mm²':>9} {'λ inscribed':>11} {'ratio':>6}"
            f" {'λ workspace':>11} {'fits':>5}")
    n = len(sweep.programs)
    lines = [head, "-" * len(head)]
    lines += [_row(r, bool(f), n) for r, f in zip(sweep.results, sweep.front, strict=True)]
    zoned = sum(r.has_zone for r in sweep.results)
    lines.append("")
    count = f"{len(sweep.results)} design{'' if len(sweep.results) == 1 else 's'}"
    lines.append(f"{count}, {zoned} with a useful zone, "
                 f"{int(sweep.front.sum())} on the Pareto front (*): no other design has "
                 "a larger inscribed square and a smaller λ ratio (max λ2 / min λ1 over it).")
    return "\n".join(lines)


def _out_dir(path: str) -> Path:
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OptionError("--out", f"cannot make the folder {path}: {exc.strerror}") from None
    return out


def _run_design(args: argparse.Namespace) -> int:
    from pkmcheck.batch.cluster import open_client
    from pkmcheck.design import ProgramSet, build_designs, parse_range, run_sweep
    from pkmcheck.gcode import interpret
    from pkmcheck.kinematics.machine import load_machine

    if args.scheduler is not None and args.workers is not None:
        raise OptionError("--workers", "sizes the LocalCluster; a --scheduler's cluster "
                          "has the workers it was started with")
    ranges = []
    for flag, param, _ in _RANGE_OPTIONS:
        given: list[str] = getattr(args, param) or []
        if len(given) > 1:  # argparse would keep the last one silently
            raise OptionError(flag, f"given twice ({', '.join(given)}); one range each")
        ranges += [parse_range(param, text) for text in given]
    bases = [load_machine(spec) for spec in (args.machine or ["isotropic"])]
    designs = build_designs(bases, ranges)
    sources = tuple((path, read_input(path, "PROGRAM")) for path in args.programs)
    for path, source in sources:
        # a program that does not interpret is the user's error, said here with its line
        # and column, not a worker's traceback halfway through the sweep
        interpret(source, bases[0], name=path)
    out = _out_dir(args.out) if args.out else None
    with open_client(args.scheduler, workers=args.workers) as client:
        # Dask starts its workers with MALLOC_TRIM_THRESHOLD_=65536, which also has glibc
        # map every array over 128 KiB afresh: a zone then spends most of its time
        # touching new pages (1.4 s of CPU a design instead of 0.5 s, measured). The
        # workers keep their freed memory for reuse, as a one-shot command does.
        client.run(keep_freed_memory)
        sweep = run_sweep(designs, client, ProgramSet(sources))
    sys.stdout.write(format_sweep_text(sweep) + "\n")
    if out is not None:
        from pkmcheck.design.plot import pareto_figure
        from pkmcheck.formats import render_figure

        write_output(str(out / "designs.csv"), sweep.to_csv(), "--out")
        picture = out / f"pareto.{args.plot_format}"
        write_output(str(picture), render_figure(pareto_figure(sweep), args.plot_format),
                     "--out")
    return EXIT_OK


def add_commands(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """Register ``design``."""
    p = sub.add_parser(
        "design",
        help="a sweep over machine designs (leg length, rails, lambda bounds) on Dask",
        description="Vary base machines over ranges of design parameters and give, for "
        "each design, its useful zone, the inscribed square of its useful workspace "
        "(side, centre), the lambda range over it and how many of PROGRAM... fit; mark the "
        "Pareto front of square side against lambda ratio. A range is START:STOP:COUNT "
        "(COUNT values, both ends included) or one value; a parameter not given keeps each "
        "base's. Runs on a LocalCluster, or on --scheduler. Exit 0, or 2 for unusable input.",
    )
    p.add_argument("programs", nargs="*", metavar="PROGRAM",
                   help="G-code programs placed on every design (pkmcheck fit)")
    p.add_argument("--machine", action="append", metavar="NAME|FILE",
                   help="a base machine the ranges vary (repeatable; default: isotropic)")
    for flag, param, text in _RANGE_OPTIONS:
        # a range may start with a minus sign (--rail-angle-deg -45:45:7)
        _VECTOR_FLAGS.add(flag)
        p.add_argument(flag, dest=param, action="append", metavar="START:STOP:COUNT",
                       help=text)
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="a running Dask scheduler (default: a LocalCluster on this machine)")
    p.add_argument("--workers", type=_positive_count, metavar="N",
                   help="worker processes of the LocalCluster (default: Dask's, one per core)")
    p.add_argument("--out", metavar="DIR", help="write DIR/designs.csv and DIR/pareto.svg")
    p.add_argument("--plot-format", choices=("svg", "png"), default="svg",
                   help="the picture's format in --out (default: svg)")
    p.set_defaults(handler=_run_design)

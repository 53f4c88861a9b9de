"""``pkmcheck motions FILE [--machine NAME|FILE] [--tools FILE] [--summary]``."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING, Any

from pkmcheck.cli.common import (
    Subparsers,
    add_machine_option,
    add_subroutines_option,
    add_tools_option,
    load_machine_option,
    read_input,
    read_tool_table,
)

if TYPE_CHECKING:
    from pkmcheck.arrays import IntArray
    from pkmcheck.gcode.motions import InterpretedProgram, Motions

__all__ = ["add_commands", "motion_records", "path_length", "summary"]

def motion_records(motions: Motions) -> list[dict[str, Any]]:
    """One JSON-ready dict per motion (the ``pkmcheck motions`` output format)."""
    import numpy as np

    from pkmcheck.gcode.motions import ArcPlane, MotionKind

    kind_name = {int(k): k.name.lower() for k in MotionKind}
    plane_name = {int(p): p.name for p in ArcPlane}
    out: list[dict[str, Any]] = []
    kinds = motions.kind.tolist()
    lines = motions.line.tolist()
    start = np.round(motions.start, 6).tolist()
    end = np.round(motions.end, 6).tolist()
    feeds = motions.feed.tolist()
    inverse = np.flatnonzero(~np.isnan(motions.inverse_time))
    if inverse.shape[0]:
        # G93: the feed each move runs at, mm/min, from its length and its time (1/F min)
        from pkmcheck.curves import curves_from_motions

        length = curves_from_motions(motions).length
        rates = np.round(length[inverse] * motions.inverse_time[inverse], 6).tolist()
        for k, rate in zip(inverse.tolist(), rates, strict=True):
            feeds[k] = rate
    center = np.round(motions.center, 6).tolist()
    for i, k in enumerate(kinds):
        f = feeds[i]
        rec: dict[str, Any] = {"kind": kind_name[k], "line": lines[i], "start": start[i],
                               "end": end[i], "feed": None if math.isnan(f) else f}
        calls = motions.called_from(i)
        if calls:
            rec["called_from"] = list(calls)
        if k == MotionKind.ARC:
            rec["plane"] = plane_name[int(motions.plane[i])]
            rec["center"] = center[i]
            rec["direction"] = "ccw" if motions.direction[i] > 0 else "cw"
            rec["turns"] = int(motions.turns[i])
        out.append(rec)
    return out


def path_length(motions: Motions) -> float:
    """Length of the whole path in mm: the exact curves' (arcs and helices, full turns
    included), as the validation measures it (:func:`pkmcheck.curves.curves_from_motions`).

    The same per-motion lengths, summed in the same order: the straight motions' in
    blocks (no curve coefficients for them), the arcs' from their curves.
    """
    import numpy as np

    from pkmcheck.curves import curves_from_motions
    from pkmcheck.gcode.motions import MotionKind

    n = len(motions)
    if n == 0:
        return 0.0
    length = np.empty(n)
    block = 1 << 16
    with np.errstate(over="ignore"):  # an overflow gives an infinite length
        for k in range(0, n, block):
            lin = motions.end[k : k + block] - motions.start[k : k + block]
            np.sqrt(np.einsum("ij,ij->i", lin, lin), out=length[k : k + block])
    arcs = np.flatnonzero(motions.kind == MotionKind.ARC)
    if arcs.shape[0]:
        length[arcs] = curves_from_motions(_subset(motions, arcs)).length
    return float(length.sum())


def _subset(motions: Motions, idx: IntArray) -> Motions:
    """Motions ``idx`` alone."""
    from dataclasses import fields, replace

    taken = {f.name: getattr(motions, f.name)[idx] for f in fields(motions)
             if f.name != "call_stacks" and getattr(motions, f.name) is not None}
    return replace(motions, **taken)


def summary(program: InterpretedProgram) -> dict[str, Any]:
    """The ``--summary`` object: lines, motions, extent of all end points, length (mm)."""
    import numpy as np

    m = program.motions
    if len(m):
        lo = np.round(np.minimum(m.start[0], m.end.min(axis=0)), 6).tolist()
        hi = np.round(np.maximum(m.start[0], m.end.max(axis=0)), 6).tolist()
    else:
        lo = hi = None
    return {"lines": program.lines, "motions": len(m), "extent": {"min": lo, "max": hi},
            "length_mm": round(path_length(m), 6)}


def _run_motions(args: argparse.Namespace) -> int:
    from pkmcheck.cli.validate import keep_freed_memory
    from pkmcheck.gcode.program import interpret

    keep_freed_memory()

    machine = load_machine_option(args)
    tools = read_tool_table(args.tools) if args.tools else None
    program = interpret(read_input(args.file), machine, tools, name=args.file,
                        subroutine_dirs=args.subroutines)
    out = sys.stdout
    if args.summary:
        out.write(json.dumps(summary(program)) + "\n")
    else:
        write = out.write
        for rec in motion_records(program.motions):
            write(json.dumps(rec) + "\n")
    for notice in program.notices:
        print(f"{args.file}:{notice.line}: notice: {notice.message}", file=sys.stderr)
    return 0


def add_commands(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """Register ``motions``."""
    p = sub.add_parser("motions", help="print the motions a G-code program makes (JSON lines)",
                       description="Interpret FILE with LinuxCNC's semantics and print one "
                       "JSON object per motion (machine coordinates, mm, mm/min).")
    p.add_argument("file", metavar="FILE", help="G-code program")
    add_machine_option(p)
    add_tools_option(p)
    add_subroutines_option(p)
    p.add_argument("--summary", action="store_true",
                   help="print one summary object instead of the motions")
    p.set_defaults(handler=_run_motions)

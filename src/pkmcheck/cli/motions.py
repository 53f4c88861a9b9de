"""``pkmcheck motions FILE [--machine NAME|FILE] [--tools FILE] [--summary]``."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING, Any

from pkmcheck.cli.common import (
    MAX_MOTIONS_SETTING,
    Subparsers,
    add_machine_option,
    add_max_motions_option,
    add_subroutines_option,
    add_tools_option,
    load_machine_option,
    read_input,
    read_tool_table,
)

if TYPE_CHECKING:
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
        from pkmcheck.curves import path_lengths

        length = path_lengths(motions)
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
        elif k == MotionKind.SPLINE and motions.control is not None:
            # the cubic Bézier's inner control points (G5.1's raised to a cubic)
            rec["controls"] = [center[i], np.round(motions.control[i], 6).tolist()]
            if motions.weights is not None and not math.isnan(motions.weights[i, 0]):
                # a piece of a G5.2/G5.3 NURBS: the rational cubic's four weights
                rec["weights"] = np.round(motions.weights[i], 12).tolist()
        out.append(rec)
    return out


def path_length(motions: Motions) -> float:
    """Length of the whole path in mm: the exact curves' (arcs and helices, full turns
    included), as the validation measures it (:func:`pkmcheck.curves.path_lengths`: no
    curve coefficients for the straight motions)."""
    from pkmcheck.curves import path_lengths

    return float(path_lengths(motions).sum())


def summary(program: InterpretedProgram) -> dict[str, Any]:
    """The ``--summary`` object: lines, motions, extent of all end points, length (mm)."""
    import numpy as np

    m = program.motions
    if len(m):
        # column by column: a reduction along axis 0 of an (N, 3) array runs an inner
        # loop of 3 and costs 15 times more (76 against 5 ms on 10⁶ motions)
        end = m.end
        lo = np.round([np.minimum(m.start[0, c], end[:, c].min()) for c in range(3)], 6).tolist()
        hi = np.round([np.maximum(m.start[0, c], end[:, c].max()) for c in range(3)], 6).tolist()
    else:
        lo = hi = None
    return {"lines": program.lines, "motions": len(m), "extent": {"min": lo, "max": hi},
            "length_mm": round(path_length(m), 6)}


def _run_motions(args: argparse.Namespace) -> int:
    from pkmcheck.cli.common import keep_freed_memory
    from pkmcheck.gcode.program import interpret
    from pkmcheck.kinematics.interpreter_view import preset_setup

    keep_freed_memory()

    # a built-in machine's offsets and positions straight from its JSON: interpreting
    # needs no more of it, and so neither pydantic nor the description's models
    machine = preset_setup(args.machine) or load_machine_option(args)
    tools = read_tool_table(args.tools) if args.tools else None
    program = interpret(read_input(args.file), machine, tools, name=args.file,
                        subroutine_dirs=args.subroutines, max_motions=args.max_motions,
                        bound_settings=MAX_MOTIONS_SETTING)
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
    add_max_motions_option(p)
    p.add_argument("--summary", action="store_true",
                   help="print one summary object instead of the motions")
    p.set_defaults(handler=_run_motions)

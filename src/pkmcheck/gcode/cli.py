"""``pkmcheck motions FILE [--machine NAME|FILE] [--tools FILE] [--summary]``."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from pkmcheck.errors import Diagnostic, GcodeError, OptionError, ToolTableError
from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import PLANE_AXES, InterpretedProgram, MotionKind, Motions
from pkmcheck.gcode.tools import ToolTable, parse_tool_table
from pkmcheck.kinematics.machine import load_machine

__all__ = ["add_commands", "motion_records", "path_length", "read_tool_table", "summary"]

_KIND = {int(MotionKind.RAPID): "rapid", int(MotionKind.LINE): "line", int(MotionKind.ARC): "arc"}
_PLANE = ("XY", "XZ", "YZ")


def _r(v: float) -> float | None:
    return None if math.isnan(v) else float(round(v, 6))


def motion_records(motions: Motions) -> list[dict[str, Any]]:
    """One JSON-ready dict per motion (the ``pkmcheck motions`` output format)."""
    out: list[dict[str, Any]] = []
    kinds = motions.kind.tolist()
    lines = motions.line.tolist()
    start = np.round(motions.start, 6).tolist()
    end = np.round(motions.end, 6).tolist()
    feed = motions.feed.tolist()
    center = np.round(motions.center, 6).tolist()
    for i, k in enumerate(kinds):
        f = feed[i]
        rec: dict[str, Any] = {"kind": _KIND[k], "line": lines[i], "start": start[i],
                               "end": end[i], "feed": None if math.isnan(f) else f}
        if k == MotionKind.ARC:
            rec["plane"] = _PLANE[int(motions.plane[i])]
            rec["center"] = center[i]
            rec["direction"] = "ccw" if motions.direction[i] > 0 else "cw"
            rec["turns"] = int(motions.turns[i])
        out.append(rec)
    return out


def path_length(motions: Motions) -> float:
    """Length of the whole path in mm (arcs and helices exactly, full turns included)."""
    if len(motions) == 0:
        return 0.0
    d = motions.end - motions.start
    length = np.sqrt(np.einsum("ij,ij->i", d, d))
    arcs = np.flatnonzero(motions.kind == MotionKind.ARC)
    for i in arcs.tolist():
        a, b, n = PLANE_AXES[int(motions.plane[i])]
        c = motions.center[i]
        s = motions.start[i]
        e = motions.end[i]
        r = math.hypot(s[a] - c[a], s[b] - c[b])
        t0 = math.atan2(s[b] - c[b], s[a] - c[a])
        t1 = math.atan2(e[b] - c[b], e[a] - c[a])
        sweep = (t1 - t0) * int(motions.direction[i])
        sweep %= 2 * math.pi
        if sweep <= 1e-12:
            sweep = 2 * math.pi
        sweep += 2 * math.pi * int(motions.turns[i])
        length[i] = math.hypot(r * sweep, e[n] - s[n])
    return float(length.sum())


def summary(program: InterpretedProgram) -> dict[str, Any]:
    """The ``--summary`` object: lines, motions, extent of all end points, length (mm)."""
    m = program.motions
    if len(m):
        pts = np.concatenate([m.start[:1], m.end])
        lo = np.round(pts.min(axis=0), 6).tolist()
        hi = np.round(pts.max(axis=0), 6).tolist()
    else:
        lo = hi = None
    return {"lines": program.lines, "motions": len(m), "extent": {"min": lo, "max": hi},
            "length_mm": round(path_length(m), 6)}


def read_tool_table(path: str) -> ToolTable:
    """Read and parse the ``--tools`` file; its errors are positioned in that file.

    Raises
    ------
    OptionError
        If the file cannot be read.
    ToolTableError
        If it is not a LinuxCNC tool table (diagnostics carry ``path`` as their source).
    """
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise OptionError("--tools", f"cannot read {path}: {exc.strerror}") from None
    try:
        return parse_tool_table(text, source=path)
    except ToolTableError as exc:
        raise ToolTableError([Diagnostic(d.line, d.column, d.message, path)
                              for d in exc.diagnostics]) from None


def _handle(args: argparse.Namespace) -> int:
    machine = load_machine(args.machine)
    tools = read_tool_table(args.tools) if args.tools else None
    try:
        data = Path(args.file).read_bytes()
    except OSError as exc:
        raise OptionError("FILE", f"cannot read {args.file}: {exc.strerror}") from None
    try:
        program = interpret(data, machine, tools, name=args.file)
    except GcodeError:
        raise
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


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``motions`` on the ``pkmcheck`` parser."""
    p = sub.add_parser("motions", help="print the motions a G-code program makes (JSON lines)",
                       description="Interpret FILE with LinuxCNC's semantics and print one "
                       "JSON object per motion (machine coordinates, mm, mm/min).")
    p.add_argument("file", metavar="FILE", help="G-code program")
    p.add_argument("--machine", default="isotropic", metavar="NAME|FILE",
                   help="preset name or machine file (default: isotropic)")
    p.add_argument("--tools", metavar="FILE", help="LinuxCNC tool table (lengths in mm)")
    p.add_argument("--summary", action="store_true",
                   help="print one summary object instead of the motions")
    p.set_defaults(handler=_handle, error_source=None)

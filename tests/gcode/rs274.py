"""Run LinuxCNC's standalone interpreter ``rs274`` and rebuild its motions in machine mm.

``rs274 -g -n 2 -t TOOLS -v VARS PROGRAM OUT`` prints canonical commands in the program's
current units with four decimals, in work coordinates, and reports N words instead of
line numbers. This module numbers every line of a copy with N words (replacing the
program's own), writes the tool table and the parameter file in inches (rs274 has no
machine configuration and reads both in inches), and rebuilds machine coordinates from
the offset commands it prints: ``machine = R(rot) (p + G92) + G5x + tool``
(``emccanon.cc``).
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pkmcheck.gcode.tools import ToolTable

__all__ = ["Rs274Result", "ToolTable", "available", "number_lines", "parse_output", "run_rs274"]
from pkmcheck.kinematics.machine import WORK_OFFSET_NAMES, MachineDescription

RS274 = shutil.which("rs274") or "/usr/bin/rs274"
MM = 25.4

_N_WORD = re.compile(r"^([ \t]*/?)[ \t]*[nN][ \t]*[0-9]+(\.[0-9]*)?")
_CALL = re.compile(r"^\s*\d+\s+N(\S+)\s+([A-Z_0-9]+)\((.*)\)\s*$")


def available() -> bool:
    """Whether rs274 can be run here."""
    return os.path.exists(RS274)


def number_lines(data: bytes) -> bytes:
    """The program with every line starting with ``N<line number>``."""
    text = data.decode("latin-1")
    if "\n" in text:
        lines = text.split("\n")
        sep = "\n"
    else:
        lines = text.split("\r")
        sep = "\n"
    out = []
    for k, line in enumerate(lines, start=1):
        body = line.rstrip("\r")
        if not body.strip() or body.strip() == "%":
            out.append(body)
            continue
        m = _N_WORD.match(body)
        if m:
            body = m.group(1) + body[m.end():]
        lead = re.match(r"^[ \t]*/?", body)
        assert lead is not None
        # LinuxCNC line numbers stop at 99999: wrap, and unwrap when reading the output
        out.append(f"{lead.group(0)}N{k % 100000} {body[lead.end():]}")
    return sep.join(out).encode("latin-1")


def tool_table_inches(tools: ToolTable | None) -> str:
    if tools is None:
        return ""
    rows = []
    for t in tools.tools.values():
        x, y, z = (v / MM for v in t.offset)
        rows.append(f"T{t.number} P{t.pocket} X{x:.9f} Y{y:.9f} Z{z:.9f} D{t.diameter / MM:.9f}")
    return "\n".join(rows) + "\n"


def var_file_inches(machine: MachineDescription) -> str:
    rows = []
    for k, name in enumerate(WORK_OFFSET_NAMES):
        for a, v in enumerate(machine.offset(name)):
            rows.append(f"{5221 + 20 * k + a}\t{v / MM:.9f}")
    for base, name in ((5161, "G28"), (5181, "G30")):
        for a, v in enumerate(machine.stored_position(name)):
            rows.append(f"{base + a}\t{v / MM:.9f}")
    rows.append("5220\t1.000000")
    return "\n".join(sorted(rows, key=lambda r: int(r.split()[0]))) + "\n"


@dataclass
class Rs274Result:
    """What rs274 made of a program, in machine mm."""

    kind: list[int] = field(default_factory=list)  # 0 rapid, 1 line, 2 arc
    end: list[tuple[float, float, float]] = field(default_factory=list)
    center: list[tuple[float, float, float]] = field(default_factory=list)
    direction: list[int] = field(default_factory=list)
    turns: list[int] = field(default_factory=list)
    plane: list[int] = field(default_factory=list)
    feed: list[float] = field(default_factory=list)
    line: list[int] = field(default_factory=list)
    error_line: int | None = None
    error_message: str = ""
    inch: bool = False

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "kind": np.array(self.kind, dtype=np.int64),
            "end": np.array(self.end, dtype=np.float64).reshape(-1, 3),
            "center": np.array(self.center, dtype=np.float64).reshape(-1, 3),
            "line": np.array(self.line, dtype=np.int64),
            "feed": np.array(self.feed, dtype=np.float64),
        }


def _nums(args: str) -> list[float]:
    return [float(v) for v in re.split(r"[,\s]+", args.strip()) if v]


def parse_output(out: str) -> Rs274Result:
    """Rebuild motions from rs274's canonical-command listing."""
    res = Rs274Result()
    scale = 1.0
    g5x = [0.0, 0.0, 0.0]
    g92 = [0.0, 0.0, 0.0]
    tool = [0.0, 0.0, 0.0]
    rot = 0.0
    plane = 0
    feed = 0.0
    inverse = False
    base = 0
    prev = 0

    def machine(p: list[float]) -> tuple[float, float, float]:
        x, y, z = p[0] * scale + g92[0], p[1] * scale + g92[1], p[2] * scale + g92[2]
        if rot:
            c, s = math.cos(math.radians(rot)), math.sin(math.radians(rot))
            x, y = c * x - s * y, s * x + c * y
        return (x + g5x[0] + tool[0], y + g5x[1] + tool[1], z + g5x[2] + tool[2])

    for raw in out.splitlines():
        m = _CALL.match(raw)
        if not m:
            continue
        nword, name, args = m.groups()
        if nword.isdigit():
            n = int(nword)
            if n < prev - 50000:
                base += 100000
            prev = n
            line = base + n
        else:
            line = 0
        if name == "USE_LENGTH_UNITS":
            scale = MM if "INCHES" in args else 1.0
            if "INCHES" in args and res.kind == []:
                res.inch = True
        elif name == "SET_G5X_OFFSET":
            v = _nums(args)
            g5x = [v[1] * scale, v[2] * scale, v[3] * scale]
        elif name == "SET_G92_OFFSET":
            v = _nums(args)
            g92 = [v[0] * scale, v[1] * scale, v[2] * scale]
        elif name == "SET_XY_ROTATION":
            rot = _nums(args)[0]
        elif name == "USE_TOOL_LENGTH_OFFSET":
            v = _nums(args)
            tool = [v[0] * scale, v[1] * scale, v[2] * scale]
        elif name == "SELECT_PLANE":
            plane = {"CANON_PLANE_XY": 0, "CANON_PLANE_XZ": 1, "CANON_PLANE_YZ": 2}.get(
                args.strip(), 0)
        elif name == "SET_FEED_RATE":
            f = _nums(args)[0]
            feed = f if inverse else f * scale
        elif name == "SET_FEED_MODE":
            v = _nums(args)
            inverse = len(v) > 1 and int(v[1]) == 1
        elif name in ("STRAIGHT_TRAVERSE", "STRAIGHT_FEED"):
            v = _nums(args)
            res.kind.append(0 if name == "STRAIGHT_TRAVERSE" else 1)
            res.end.append(machine(v[:3]))
            res.center.append((math.nan, math.nan, math.nan))
            res.direction.append(0)
            res.turns.append(0)
            res.plane.append(0)
            res.feed.append(math.nan if name == "STRAIGHT_TRAVERSE" else feed)
            res.line.append(line)
        elif name == "ARC_FEED":
            v = _nums(args)
            e1, e2, c1, c2, turn, axis_end = v[:6]
            a, b, n = ((0, 1, 2), (2, 0, 1), (1, 2, 0))[plane]
            end = [0.0, 0.0, 0.0]
            end[a], end[b], end[n] = e1, e2, axis_end
            res.kind.append(2)
            res.end.append(machine(end))
            # centre: normal coordinate is the start's, filled in by the comparison
            cen = [0.0, 0.0, 0.0]
            cen[a], cen[b], cen[n] = c1, c2, math.nan
            cm = list(machine([c if not math.isnan(c) else 0.0 for c in cen]))
            cm[n] = math.nan
            res.center.append((cm[0], cm[1], cm[2]))
            res.direction.append(1 if turn > 0 else -1)
            res.turns.append(int(abs(turn)) - 1)
            res.plane.append(plane)
            res.feed.append(feed)
            res.line.append(line)
    return res


def run_rs274(data: bytes, machine: MachineDescription, tools: ToolTable | None = None, *,
              timeout: float = 300.0) -> Rs274Result:
    """Interpret ``data`` with rs274 (lines numbered with N words) and rebuild its motions."""
    with tempfile.TemporaryDirectory(prefix="rs274-") as tmp:
        d = Path(tmp)
        (d / "p.ngc").write_bytes(number_lines(data))
        (d / "t.tbl").write_text(tool_table_inches(tools))
        (d / "e.var").write_text(var_file_inches(machine))
        env = dict(os.environ, HOME=tmp)
        proc = subprocess.run(
            [RS274, "-g", "-n", "2", "-t", "t.tbl", "-v", "e.var", "p.ngc", "out.txt"],
            cwd=tmp, env=env, stdin=subprocess.DEVNULL, capture_output=True, timeout=timeout,
            check=False,
        )
        out = (d / "out.txt").read_text(errors="replace") if (d / "out.txt").exists() else ""
    res = parse_output(out)
    if proc.returncode != 0:
        msgs = (proc.stdout + proc.stderr).decode(errors="replace").splitlines()
        msgs = [m for m in msgs if m.strip() and m.strip() != "executing"]
        # rs274 prints the message, then the offending block text
        if msgs:
            block = msgs[-1]
            m = re.match(r"^\s*/?\s*N(\d+)", block)
            message = msgs[-2] if len(msgs) >= 2 else ""
            if "File ended with no percent sign or program end" in (block + message):
                return res  # the one intended difference: pkmcheck accepts it
            res.error_message = message
            if m:
                n = int(m.group(1))
                last = res.line[-1] if res.line else 0
                line = (last // 100000) * 100000 + n
                if line < last - 50000:
                    line += 100000
                res.error_line = line
            else:
                res.error_line = -1
    return res

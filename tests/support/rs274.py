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
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret, parse_tool_table
from pkmcheck.gcode.cli import path_length
from pkmcheck.gcode.motions import Motions
from pkmcheck.gcode.tools import ToolTable
from pkmcheck.kinematics.machine import WORK_OFFSET_NAMES, MachineDescription, load_machine

__all__ = [
    "CORPUS", "PROGRAMS", "UNSUPPORTED_BY_DESIGN", "Rs274Result", "ToolTable", "available",
    "check_against_rs274", "corpus_files", "corpus_tools", "feature_machine", "feature_tools",
    "number_lines", "parse_output", "require_rs274", "run_rs274",
]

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


PROGRAMS = Path(__file__).parents[1] / "gcode" / "programs"
CORPUS = (Path(__file__).parents[2] / ".." / "shared" / "gcode-corpus").resolve()

#: Corpus files rs274 runs but pkmcheck rejects by design (DESIGN §7), with the reason.
UNSUPPORTED_BY_DESIGN = {
    "cluck2sesame__Enclosure.nc": "O-word",
    "linuxcnc__3D_Chips.ngc": "'#' parameters",
    "linuxcnc__flowsnake.ngc": "O-word",
    "linuxcnc__lathe_pawn.ngc": "G8 lathe",
    "linuxcnc__mmount.ngc": "'#' parameters",
    "linuxcnc__systems.ngc": "'#' parameters",
    "pcb2gcode__back.ngc": "O-word",
}


def require_rs274() -> None:
    if not available():
        if os.environ.get("CI") == "true":
            pytest.fail("rs274 (linuxcnc-uspace) is not installed; the differential tests "
                        "must run in CI")
        pytest.skip("rs274 not installed (apt-get install linuxcnc-uspace)")


def corpus_files() -> list[Path]:
    if not CORPUS.is_dir():
        return []
    return sorted(p for p in CORPUS.iterdir() if p.is_file() and p.name != "MANIFEST.md")


@cache
def corpus_tools() -> ToolTable:
    return parse_tool_table((PROGRAMS / "corpus.tbl").read_text())


@cache
def feature_machine() -> MachineDescription:
    return load_machine(PROGRAMS / "machine.json")


@cache
def feature_tools() -> ToolTable:
    return parse_tool_table((PROGRAMS / "tools.tbl").read_text())


def _expected_feed(m: Motions) -> np.ndarray:
    """mm/min of every motion as rs274 states it: G93 moves are converted by length."""
    feed = m.feed.copy()
    inv = ~np.isnan(m.inverse_time)
    if np.any(inv):
        for i in np.flatnonzero(inv).tolist():
            one = Motions(**{k: (getattr(m, k)[i : i + 1] if getattr(m, k) is not None
                                 else None) for k in m.__dataclass_fields__})
            feed[i] = path_length(one) * m.inverse_time[i]
    return feed


def check_against_rs274(data: bytes, machine: MachineDescription, tools: ToolTable,
                        name: str) -> str:
    """Compare; returns "accepted" / "rejected" for the caller's bookkeeping."""
    ref = run_rs274(data, machine, tools)
    try:
        mine = interpret(data, machine, tools, name=name)
    except GcodeError as exc:
        first = exc.diagnostics[0]
        if ref.error_line is None:
            reason = UNSUPPORTED_BY_DESIGN.get(name)
            assert reason is not None, f"rs274 accepts {name}, pkmcheck says {first.format()}"
            assert "not supported" in first.message and reason.split()[0] in first.message, \
                first.format()
            return "unsupported"
        assert first.line == ref.error_line, (
            f"rs274 rejects line {ref.error_line} ({ref.error_message}); pkmcheck's first "
            f"error is {first.format()}")
        return "rejected"
    assert ref.error_line is None, (
        f"rs274 rejects line {ref.error_line} ({ref.error_message}), pkmcheck accepts")
    r = ref.arrays()
    m = mine.motions
    inch = b"g20" in data.lower().replace(b" ", b"")
    tol = 2.6e-3 if inch else 1e-4
    assert len(m) == r["kind"].shape[0], f"{len(m)} motions, rs274 {r['kind'].shape[0]}"
    if len(m) == 0:
        return "accepted"
    np.testing.assert_array_equal(m.kind, r["kind"])
    np.testing.assert_array_equal(m.line, r["line"])
    err = np.abs(m.end - r["end"]).max(axis=1)
    worst = int(np.argmax(err))
    assert err[worst] <= tol, f"end of motion {worst} (line {m.line[worst]}): " \
        f"{m.end[worst]} vs rs274 {r['end'][worst]}"
    arcs = m.kind == 2
    if np.any(arcs):
        mine_c = m.center[arcs]
        ref_c = r["center"][arcs]
        known = ~np.isnan(ref_c)
        cerr = np.where(known, np.abs(mine_c - np.where(known, ref_c, 0.0)), 0.0).max(axis=1)
        assert cerr.max() <= tol, f"arc centre off by {cerr.max():.3g} mm"
        # the centre's normal coordinate is the start's (Motions contract)
        for plane in range(3):
            sel = m.plane[arcs] == plane
            n = (2, 1, 0)[plane]
            assert np.allclose(mine_c[sel, n], m.start[arcs][sel, n])
    feed = _expected_feed(m)
    rf = r["feed"]
    both = ~np.isnan(feed) & ~np.isnan(rf)
    np.testing.assert_array_equal(np.isnan(feed), np.isnan(rf))
    rel = np.abs(feed[both] - rf[both]) / np.maximum(np.abs(rf[both]), 1.0)
    assert rel.size == 0 or rel.max() <= 2e-3, f"feed off by {rel.max():.3g}"
    assert math.isfinite(float(np.abs(m.start).max()))
    return "accepted"

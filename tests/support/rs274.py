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
import numpy.typing as npt

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret, parse_tool_table
from pkmcheck.gcode.motions import Motions
from pkmcheck.gcode.tools import ToolTable
from pkmcheck.kinematics.machine import WORK_OFFSET_NAMES, MachineDescription, load_machine
from tests.support.references import CORPUS, corpus_files, corpus_params, require

__all__ = [
    "CORPUS", "PROGRAMS", "RS274_ARTIFACTS", "STOP_DEPENDENT", "UNSUPPORTED_BY_DESIGN",
    "Rs274Result",
    "ToolTable", "available",
    "check_against_rs274", "corpus_files", "corpus_params", "corpus_tools", "feature_machine",
    "feature_tools", "g93_feed", "number_lines", "parse_output", "require_rs274", "run_rs274",
]

FloatArray = npt.NDArray[np.float64]

RS274 = shutil.which("rs274") or "/usr/bin/rs274"
MM = 25.4
#: rs274 prints every coordinate and feed with four decimals in the units in effect.
PRINT_STEP = 1e-4
#: Feeds agree within 0.1 % (beyond rs274's printed step).
FEED_RTOL = 1e-3
#: LinuxCNC's smallest inverse-time feed rate, in program units per minute
#: (``MAX(0.1, length * F)`` in ``inverse_time_rate_straight``/``_arc``, interp_inverse.cc).
G93_MIN_RATE = 0.1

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

    kind: list[int] = field(default_factory=list)  # 0 rapid, 1 line, 2 arc, 3 spline
    end: list[tuple[float, float, float]] = field(default_factory=list)
    center: list[tuple[float, float, float]] = field(default_factory=list)
    direction: list[int] = field(default_factory=list)
    turns: list[int] = field(default_factory=list)
    plane: list[int] = field(default_factory=list)
    feed: list[float] = field(default_factory=list)
    line: list[int] = field(default_factory=list)
    unit_mm: list[float] = field(default_factory=list)  # mm per program unit at the motion
    tolerance: list[float] = field(default_factory=list)  # mm: rounding of end and centre
    #: index of the first probe move (STRAIGHT_PROBE), if any
    first_probe: int | None = None
    error_line: int | None = None
    error_message: str = ""
    inch: bool = False
    #: (line, text) of every MESSAGE rs274 printed (a DEBUG comment's expanded text)
    messages: list[tuple[int, str]] = field(default_factory=list)
    #: per motion the path control mode in force (canon's CANON_MOTION_MODE: 1 exact stop,
    #: 2 exact path, 3 continuous; NaN before rs274 printed any: its own start-up mode is
    #: not the controller's) and G64's P and Q in mm
    path: list[tuple[float, float, float]] = field(default_factory=list)
    #: per motion the DWELL seconds printed since the motion before it
    dwell: list[float] = field(default_factory=list)
    #: the DWELL seconds printed after the last motion
    final_dwell: float = 0.0

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "kind": np.array(self.kind, dtype=np.int64),
            "end": np.array(self.end, dtype=np.float64).reshape(-1, 3),
            "center": np.array(self.center, dtype=np.float64).reshape(-1, 3),
            "line": np.array(self.line, dtype=np.int64),
            "feed": np.array(self.feed, dtype=np.float64),
            "direction": np.array(self.direction, dtype=np.int64),
            "turns": np.array(self.turns, dtype=np.int64),
            "plane": np.array(self.plane, dtype=np.int64),
            "unit_mm": np.array(self.unit_mm, dtype=np.float64),
            "tolerance": np.array(self.tolerance, dtype=np.float64),
            "path": np.array(self.path, dtype=np.float64).reshape(-1, 3),
            "dwell": np.array(self.dwell, dtype=np.float64),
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
    # the printed step (mm) of each offset as rs274 last printed it; 0 while it is zero
    step = {"g5x": 0.0, "g92": 0.0, "tool": 0.0}
    plane = 0
    feed = 0.0
    inverse = False
    speed = 0.0  # spindle rpm (SET_SPINDLE_SPEED)
    sync = 0.0  # mm per revolution while a move is synchronised with the spindle
    base = 0
    prev = 0
    path = [math.nan, math.nan, math.nan]
    dwell = 0.0
    saved: tuple[int, list[float]] | None = None  # (line, mode) before a G61 on that line
    modes = {"CANON_EXACT_STOP": 1.0, "CANON_EXACT_PATH": 2.0, "CANON_CONTINUOUS": 3.0}

    def machine(p: list[float]) -> tuple[float, float, float]:
        x, y, z = p[0] * scale + g92[0], p[1] * scale + g92[1], p[2] * scale + g92[2]
        if rot:
            c, s = math.cos(math.radians(rot)), math.sin(math.radians(rot))
            x, y = c * x - s * y, s * x + c * y
        return (x + g5x[0] + tool[0], y + g5x[1] + tool[1], z + g5x[2] + tool[2])

    def rounding(p: list[float]) -> float:
        """How far (mm, per axis) the rebuilt point may be from the exact one: half a
        printed step of every printed term, the rotation's mixing of X and Y, and of its
        angle (printed in degrees, four decimals)."""
        mixed = (scale + step["g92"]) * (math.sqrt(2.0) if rot else 1.0)
        out = 0.5 * PRINT_STEP * (mixed + step["g5x"] + step["tool"])
        if rot:
            arm = math.hypot(p[0] * scale + g92[0], p[1] * scale + g92[1])
            out += math.radians(0.5 * PRINT_STEP) * arm
        return out + 1e-9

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
            step["g5x"] = scale if any(v[1:4]) else 0.0
        elif name == "SET_G92_OFFSET":
            v = _nums(args)
            g92 = [v[0] * scale, v[1] * scale, v[2] * scale]
            step["g92"] = scale if any(v[0:3]) else 0.0
        elif name == "SET_XY_ROTATION":
            rot = _nums(args)[0]
        elif name == "USE_TOOL_LENGTH_OFFSET":
            v = _nums(args)
            tool = [v[0] * scale, v[1] * scale, v[2] * scale]
            step["tool"] = scale if any(v[0:3]) else 0.0
        elif name == "SELECT_PLANE":
            plane = {"CANON_PLANE_XY": 0, "CANON_PLANE_XZ": 1, "CANON_PLANE_YZ": 2}.get(
                args.strip(), 0)
        elif name == "SET_FEED_RATE":
            f = _nums(args)[0]
            feed = f if inverse else f * scale
        elif name == "SET_FEED_MODE":
            v = _nums(args)
            inverse = len(v) > 1 and int(v[1]) == 1
        elif name == "SET_MOTION_CONTROL_MODE":
            mode, _, rest = args.partition(",")
            if saved is not None and saved[0] == line:
                # a canned cycle's restore of the mode before its G61: rs274's own
                # start-up mode if the program had set none
                path, saved = saved[1], None
                continue
            if mode.strip() == "CANON_EXACT_PATH":
                saved = (line, list(path))
            path = [modes[mode.strip()], _nums(rest)[0] * scale if rest else 0.0, path[2]]
        elif name == "SET_NAIVECAM_TOLERANCE":
            path[2] = _nums(args)[0] * scale
        elif name == "DWELL":
            dwell += _nums(args)[0]
        elif name == "SET_SPINDLE_SPEED":
            speed = _nums(args)[1]
        elif name == "START_SPEED_FEED_SYNC":
            sync = _nums(args)[0] * scale  # mm per revolution
        elif name == "STOP_SPEED_FEED_SYNCH":
            sync = 0.0
        elif name in ("STRAIGHT_TRAVERSE", "STRAIGHT_FEED", "STRAIGHT_PROBE", "RIGID_TAP"):
            # a probe move is a feed move to its target (where pkmcheck checks it to); a
            # feed synchronised with the spindle goes at K times S; a rigid tap goes to
            # its end and back (LinuxCNC's motion reverses the spindle there)
            v = _nums(args)
            back = res.end[-1] if name == "RIGID_TAP" and res.end else None
            ends = [machine(v[:3])] + ([back] if back is not None else [])
            tols = [rounding(v[:3]), max(res.tolerance[-1:] + [rounding(v[:3])])]
            for k, end in enumerate(ends):
                res.kind.append(0 if name == "STRAIGHT_TRAVERSE" else 1)
                res.end.append(end)
                res.center.append((math.nan, math.nan, math.nan))
                res.direction.append(0)
                res.turns.append(0)
                res.plane.append(0)
                res.feed.append(math.nan if name == "STRAIGHT_TRAVERSE" else
                                sync * speed if sync else feed)
                res.line.append(line)
                res.unit_mm.append(scale)
                res.tolerance.append(tols[k])
                res.path.append((path[0], path[1], path[2]))
                res.dwell.append(dwell)
                dwell = 0.0
            if name == "STRAIGHT_PROBE" and res.first_probe is None:
                res.first_probe = len(res.kind) - 1
        elif name == "NURBS_FEED":
            # rs274 prints the number of control points only (3: G5.1, 4: G5, that of a
            # G5.2 block at its G5.3), not the points: the end is unknown here (NaN, not
            # compared); a DEBUG of #5420-#5422 after it prints where it ended
            # (res.messages); the count is kept in ``turns``
            res.kind.append(3)
            res.end.append((math.nan, math.nan, math.nan))
            res.center.append((math.nan, math.nan, math.nan))
            res.direction.append(0)
            res.turns.append(int(_nums(args.split(",")[0])[0]))
            res.plane.append(plane)
            res.feed.append(feed)
            res.line.append(line)
            res.unit_mm.append(scale)
            res.tolerance.append(0.0)
            res.path.append((path[0], path[1], path[2]))
            res.dwell.append(dwell)
            dwell = 0.0
        elif name == "MESSAGE":
            res.messages.append((line, args.strip().strip('"')))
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
            res.unit_mm.append(scale)
            res.tolerance.append(max(rounding(end), rounding([c1, c2, 0.0])))
            res.path.append((path[0], path[1], path[2]))
            res.dwell.append(dwell)
            dwell = 0.0
    res.final_dwell = dwell
    return res


def run_rs274(data: bytes, machine: MachineDescription, tools: ToolTable | None = None, *,
              timeout: float = 300.0, numbered: bool = True) -> Rs274Result:
    """Interpret ``data`` with rs274 (lines numbered with N words) and rebuild its motions.

    ``numbered=False`` runs the bytes as they are (numbering lengthens the lines: the
    length tests need them unchanged); an error's line is then the first line that
    begins as the block rs274 prints."""
    with tempfile.TemporaryDirectory(prefix="rs274-") as tmp:
        d = Path(tmp)
        (d / "p.ngc").write_bytes(number_lines(data) if numbered else data)
        (d / "t.tbl").write_text(_rs274_tools(tools))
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
        # lines at LF only: splitlines() would also cut a block rs274 prints at its
        # vertical tab or form feed
        msgs = (proc.stdout + proc.stderr).decode(errors="replace").split("\n")
        msgs = [m for m in msgs if m.strip() and m.strip() != "executing"]
        # rs274 prints the message, then the offending block text
        if msgs:
            block = msgs[-1]
            m = re.match(r"^\s*/?\s*N(\d+)", block)
            message = msgs[-2] if len(msgs) >= 2 else ""
            if "File ended with no percent sign or program end" in (block + message):
                return res  # the one intended difference: pkmcheck accepts it
            res.error_message = message
            if not numbered:
                lines = data.decode("utf-8", errors="replace").split("\n")
                res.error_line = next((k + 1 for k, text in enumerate(lines)
                                       if text.startswith(block[:40])), -1)
            elif m:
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

#: Corpus files rs274 runs but pkmcheck rejects by design (lathe modes, splines, probing
#: and rigid tapping are outside the supported dialect), with what the first error says.
#: Corpus files whose motions after a probe depend on where it stopped (a G10 L20 or G92
#: there, a move relative to it): rs274's standalone canon stops 0.254 mm (0.01 in) short
#: of the target, pkmcheck at it (the worst case it checks). Their points are compared up
#: to the first probe move, their motion count, kinds and lines all through.
STOP_DEPENDENT = {
    "pcb2gcode__back.ngc": "G10 L20 P0 Z0 makes the probe's stop point the Z origin",
}

#: Corpus files where rs274's standalone canon moves where LinuxCNC's controller does not,
#: from the motion of the line given on: points are compared before it, the motion count,
#: kinds and lines all through.
RS274_ARTIFACTS = {
    # "T1 M6 G43" in one block (its first tool change, before its first motion): after M6
    # rs274 reads the position back from its canon, which did not apply the offsets since
    # its last move, so G43 moves Z by the tool length; the controller reads the real
    # position and keeps it, as pkmcheck does. (G33.1 is compared on a feature program.)
    "linuxcnc__mmount.ngc": 64,
}

UNSUPPORTED_BY_DESIGN = {
    "linuxcnc__lathe_pawn.ngc": "G8 lathe radius mode: this machine is a mill",
}


def require_rs274() -> None:
    """Skip (locally) or fail (in CI) when rs274 is not installed."""
    require(available(), "LinuxCNC's rs274", "apt-get install linuxcnc-uspace")


@cache
def corpus_tools() -> ToolTable:
    return tool_table_from_file(PROGRAMS / "corpus.tbl")


@cache
def feature_machine() -> MachineDescription:
    return load_machine(PROGRAMS / "machine.json")


@cache
def feature_tools() -> ToolTable:
    return tool_table_from_file(PROGRAMS / "tools.tbl")


#: The text of every tool table read by :func:`tool_table_from_file`, keyed by the id of
#: the table pkmcheck made of it: rs274 gets the file, converted by this module's own code.
_TOOL_TEXT: dict[int, tuple[ToolTable, str]] = {}


def tool_table_from_file(path: Path) -> ToolTable:
    """pkmcheck's table of a mm tool table file; rs274 will get the file itself."""
    text = path.read_text()
    table = parse_tool_table(text)
    _TOOL_TEXT[id(table)] = (table, text)
    return table


_TOOL_WORD = re.compile(r"([A-Za-z])\s*([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+))")


def tool_text_inches(text: str) -> str:
    """A LinuxCNC tool table in mm rewritten in inches, by this module's own reading:
    ``T P`` kept, the lengths ``X Y Z D`` divided by 25.4, comments dropped."""
    rows = []
    for raw in text.splitlines():
        body = raw.split(";", 1)[0]
        words = {k.upper(): v for k, v in _TOOL_WORD.findall(body)}
        if "T" not in words:
            continue
        row = [f"T{int(float(words['T']))}", f"P{int(float(words.get('P', words['T'])))}"]
        row += [f"{k}{float(words[k]) / MM:.9f}" for k in "XYZD" if k in words]
        rows.append(" ".join(row))
    return "\n".join(rows) + "\n"


def _rs274_tools(tools: ToolTable | None) -> str:
    if tools is None:
        return ""
    known = _TOOL_TEXT.get(id(tools))
    if known is not None and known[0] is tools:
        return tool_text_inches(known[1])
    # a table built in code by a test: written from its entries
    return tool_table_inches(tools)


def g93_feed(m: Motions) -> FloatArray:
    """mm/min of every motion as rs274 states it, from this module's own arithmetic.

    A G93 move's rate is its length times F (LinuxCNC ``find_straight_length``,
    ``find_arc_length``: the radius from the start, the turn from ``find_turn``, the
    helix as the hypotenuse), at least :data:`G93_MIN_RATE` in the program's units."""
    feed = m.feed.astype(np.float64, copy=True)
    for i in np.flatnonzero(~np.isnan(m.inverse_time)).tolist():
        st, en = m.start[i], m.end[i]
        if m.kind[i] == 2:
            a, b, nrm = ((0, 1, 2), (2, 0, 1), (1, 2, 0))[int(m.plane[i])]
            c = m.center[i]
            radius = math.hypot(c[a] - st[a], c[b] - st[b])
            alpha = math.atan2(st[b] - c[b], st[a] - c[a])
            beta = math.atan2(en[b] - c[b], en[a] - c[a])
            turn = int(m.direction[i]) * (int(m.turns[i]) + 1)
            if turn > 0:
                if beta <= alpha:
                    beta += 2 * math.pi
                theta = beta - alpha + (turn - 1) * 2 * math.pi
            else:
                if alpha <= beta:
                    alpha += 2 * math.pi
                theta = beta - alpha + (turn + 1) * 2 * math.pi
            dz = en[nrm] - st[nrm]
            length = radius * abs(theta) if dz == 0 else math.hypot(radius * theta, dz)
        else:
            length = math.dist(st.tolist(), en.tolist())
        feed[i] = length * float(m.inverse_time[i])
    return feed


def _up_to(m: Motions, r: dict[str, np.ndarray], n: int) -> tuple[Motions, dict[str,
                                                                          np.ndarray]]:
    """The first ``n`` motions of both."""
    cut = Motions(**{k: (v[:n] if isinstance(v, np.ndarray) else v)
                     for k, v in ((k, getattr(m, k)) for k in m.__dataclass_fields__)})
    return cut, {k: v[:n] for k, v in r.items()}


def check_against_rs274(data: bytes, machine: MachineDescription, tools: ToolTable,
                        name: str, *, held_back: bool = False) -> str:
    """Compare; returns "accepted" / "rejected" for the caller's bookkeeping.

    Accepted by both: the same motion count, kinds and source lines; for arcs the same
    plane, direction and number of turns; end points and arc centres within the rounding
    of rs274's four printed decimals, per motion from the units in effect when it printed
    the point and each offset (see :func:`parse_output`); feeds
    within 0.1 % (G93 moves converted to mm/min by :func:`g93_feed`).

    ``held_back``: the program uses cutter compensation, whose motions wait for the next
    block. A motion carries the line of the block that made it, as LinuxCNC's canonical
    calls do; rs274's listing prints the block being read when it is let go, so the
    listing's line may be later (never earlier). And rs274 stops at the end of a file
    without M2 with motions still held back, which pkmcheck lets go as M2 would."""
    ref = run_rs274(data, machine, tools)
    try:
        mine = interpret(data, machine, tools, name=name)
    except GcodeError as exc:
        first = exc.diagnostics[0]
        if ref.error_line is None:
            reason = UNSUPPORTED_BY_DESIGN.get(name)
            assert reason is not None, f"rs274 accepts {name}, pkmcheck says {first.format()}"
            assert reason in first.message, first.format()
            return "unsupported"
        assert first.line == ref.error_line, (
            f"rs274 rejects line {ref.error_line} ({ref.error_message}); pkmcheck's first "
            f"error is {first.format()}")
        return "rejected"
    assert ref.error_line is None, (
        f"rs274 rejects line {ref.error_line} ({ref.error_message}), pkmcheck accepts")
    r = ref.arrays()
    m = mine.motions
    n = r["kind"].shape[0]
    if held_back and len(m) > n and any("no M2" in t.message for t in mine.notices):
        m = _up_to(m, r, n)[0]
    assert len(m) == n, f"{len(m)} motions, rs274 {n}"
    if len(m) == 0:
        return "accepted"
    np.testing.assert_array_equal(m.kind, r["kind"], err_msg="motion kinds")
    if held_back:
        assert np.all(m.line <= r["line"]) and np.all(np.diff(m.line) >= 0), \
            f"source lines {m.line.tolist()}, rs274 {r['line'].tolist()}"
    else:
        np.testing.assert_array_equal(m.line, r["line"], err_msg="source lines")
    if name in STOP_DEPENDENT:
        assert ref.first_probe is not None, f"{name} has no probe move"
        m, r = _up_to(m, r, ref.first_probe + 1)
    if name in RS274_ARTIFACTS:
        m, r = _up_to(m, r, int(np.argmax(m.line == RS274_ARTIFACTS[name])))
        if len(m) == 0:
            return "accepted"
    tol = r["tolerance"]
    known_end = ~np.isnan(r["end"])  # a spline's end is not printed (NURBS_FEED)
    err = np.where(known_end, np.abs(m.end - np.where(known_end, r["end"], 0.0)),
                   0.0).max(axis=1)
    worst = int(np.argmax(err - tol))
    assert err[worst] <= tol[worst], f"end of motion {worst} (line {m.line[worst]}): " \
        f"{m.end[worst]} vs rs274 {r['end'][worst]}"
    arcs = np.flatnonzero(m.kind == 2)
    if arcs.size:
        for field_name in ("plane", "direction", "turns"):
            mine_v, ref_v = getattr(m, field_name)[arcs], r[field_name][arcs]
            bad = np.flatnonzero(mine_v != ref_v)
            assert bad.size == 0, (
                f"arc {field_name} of motion {arcs[bad[0]]} (line {m.line[arcs[bad[0]]]}): "
                f"{mine_v[bad[0]]} vs rs274 {ref_v[bad[0]]}")
        mine_c = m.center[arcs]
        ref_c = r["center"][arcs]
        known = ~np.isnan(ref_c)
        cerr = np.where(known, np.abs(mine_c - np.where(known, ref_c, 0.0)), 0.0).max(axis=1)
        worst = int(np.argmax(cerr - tol[arcs]))
        assert cerr[worst] <= tol[arcs][worst], \
            f"arc centre of line {m.line[arcs[worst]]} off by {cerr[worst]:.3g} mm"
        # the centre's normal coordinate is the start's (Motions contract)
        normal = np.array([2, 1, 0])[m.plane[arcs]]
        np.testing.assert_array_equal(mine_c[np.arange(arcs.size), normal],
                                      m.start[arcs, normal])
    feed = g93_feed(m)
    inverse = ~np.isnan(m.inverse_time)
    feed[inverse] = np.maximum(feed[inverse], G93_MIN_RATE * r["unit_mm"][inverse])
    rf = r["feed"]
    np.testing.assert_array_equal(np.isnan(feed), np.isnan(rf), err_msg="which motions feed")
    both = ~np.isnan(feed)
    allowed = FEED_RTOL * np.abs(rf[both]) + 0.5 * PRINT_STEP * r["unit_mm"][both]
    off = np.abs(feed[both] - rf[both]) - allowed
    assert off.size == 0 or off.max() <= 0, (
        f"feed of line {m.line[both][np.argmax(off)]}: {feed[both][np.argmax(off)]} vs "
        f"rs274 {rf[both][np.argmax(off)]}")
    _compare_path_and_dwells(m, r)
    assert math.isfinite(float(np.abs(m.start).max()))
    return "accepted"


def _compare_path_and_dwells(m: Motions, r: dict[str, np.ndarray]) -> None:
    """Each motion's path control mode, G64 P and Q (to rs274's printed decimals: six for
    P, four for Q, in the units in force) where rs274 printed one, and the dwells before
    it (four decimals)."""
    mode, p, q = m.path_control()
    ref = r["path"]
    known = ~np.isnan(ref[:, 0])
    bad = np.flatnonzero(known & (mode != np.nan_to_num(ref[:, 0])))
    assert bad.size == 0, (f"path mode of line {m.line[bad[0]]}: {mode[bad[0]]} vs rs274 "
                           f"{ref[bad[0], 0]}")
    unit = r["unit_mm"]
    known &= mode == 3  # P and Q mean something in G64 only
    for k, (mine, step) in enumerate(((p, 1e-6), (q, 1e-4)), start=1):
        off = np.where(known, np.abs(mine - np.nan_to_num(ref[:, k])) - step * unit, 0.0)
        assert off.max(initial=0.0) <= 1e-9, (
            f"G64 {'PQ'[k - 1]} of line {m.line[int(np.argmax(off))]}: "
            f"{mine[int(np.argmax(off))]} vs rs274 {ref[int(np.argmax(off)), k]}")
    dwell = np.zeros(len(m)) if m.dwell is None else np.nan_to_num(m.dwell)
    np.testing.assert_allclose(dwell, r["dwell"], atol=1e-4, err_msg="dwells before motions")

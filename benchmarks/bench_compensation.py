"""What cutter radius compensation costs the interpreter.

Generates a contour of ``--lines`` short G1 segments (a wavy closed outline, every corner
a small convex or concave one) and interprets it three times: with ``G42 D1`` (a 6 mm
tool: the compensator runs), with ``G42 D0`` (zero radius: the general path without the
compensator) and with ``G40`` (plain: the fast path). Prints lines/s, best of
``--repeat`` runs.

    python benchmarks/bench_compensation.py [--lines N] [--repeat K]
"""

from __future__ import annotations

import argparse
import math
import time

from pkmcheck.gcode import interpret, parse_tool_table
from pkmcheck.kinematics.machine import load_machine


def generate(lines: int) -> bytes:
    """A closed wavy outline of ``lines`` segments, tool right of it, and the way out."""
    out = ["G21 G90 G17 F500 T1 M6", "G0 X0 Y-60", "G42 D1", "G1 X0 Y-50"]
    for k in range(1, lines):
        a = 2 * math.pi * k / lines
        r = 50 + 5 * math.sin(40 * a)
        out.append(f"G1 X{r * math.sin(a):.4f} Y{-r * math.cos(a):.4f}")
    out += ["G1 X0 Y-50", "G40", "G0 X0 Y-60", "M2", ""]
    return "\n".join(out).encode()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lines", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    machine = load_machine("isotropic")
    tools = parse_tool_table("T1 P1 D6\n")
    data = generate(args.lines)
    for label, program in (("G42 D1 (compensated)", data),
                           ("G42 D0 (general path)", data.replace(b"G42 D1", b"G42 D0")),
                           ("G40 (fast path)", data.replace(b"G42 D1", b"G40"))):
        best = math.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            motions = interpret(program, machine, tools).motions
            best = min(best, time.perf_counter() - t0)
        print(f"{label:24s} {len(motions):8d} motions  {best:7.3f} s  "
              f"{args.lines / best:12,.0f} lines/s")


if __name__ == "__main__":
    main()

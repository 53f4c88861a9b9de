"""The validation picture of the 1,000,000-line benchmark program: time and size.

Target: at most 2 s and 2 MB for the SVG. Uses the interpreter benchmark's
generator, validates once (not timed), then times the figure and its rendering: first in
a cold process (matplotlib's first figure loads its fonts), then warm, as in the service.
``--machine orthoglide`` draws a spatial machine's three projections instead.

    python benchmarks/bench_plot.py [--lines N] [--machine NAME]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from bench_interpreter import generate

from pkmcheck.formats import render_figure as render
from pkmcheck.gcode import interpret
from pkmcheck.kinematics.machine import load_machine
from pkmcheck.plot.pictures import program_figure
from pkmcheck.validate import validate_program


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=1_000_000)
    ap.add_argument("--machine", default="isotropic")
    args = ap.parse_args()
    machine = load_machine(args.machine)
    program = interpret(generate(args.lines), machine, name="bench.nc")
    report = validate_program(program, machine)
    for when, fmt in (("cold", "svg"), ("warm", "svg"), ("warm", "png")):
        t0 = time.perf_counter()
        data = render(program_figure(report, program), fmt)  # type: ignore[arg-type]
        dt = time.perf_counter() - t0
        print(
            f"{fmt} ({when}): {len(program.motions):,} motions, {len(report.violations)}"
            f" violations, {dt:.2f} s, {len(data) / 1e6:.2f} MB"
        )


if __name__ == "__main__":
    main()

"""The validation picture of the 1,000,000-line benchmark program: time and size.

Target (issue 6): at most 2 s and 2 MB for the SVG. Uses the interpreter benchmark's
generator, validates once (not timed), then times the figure and its rendering.

    python benchmarks/bench_plot.py [--lines N]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from bench_interpreter import generate  # noqa: E402

from pkmcheck.gcode import interpret  # noqa: E402
from pkmcheck.kinematics.machine import load_machine  # noqa: E402
from pkmcheck.plotting import render  # noqa: E402
from pkmcheck.validate import validate_program  # noqa: E402
from pkmcheck.validation_plot import program_figure  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=1_000_000)
    args = ap.parse_args()
    machine = load_machine("isotropic")
    program = interpret(generate(args.lines), machine, name="bench.nc")
    report = validate_program(program, machine)
    for fmt in ("svg", "png"):
        t0 = time.perf_counter()
        data = render(program_figure(report, program), fmt)  # type: ignore[arg-type]
        dt = time.perf_counter() - t0
        print(
            f"{fmt}: {len(program.motions):,} motions, {len(report.violations)} violations,"
            f" {dt:.2f} s, {len(data) / 1e6:.2f} MB"
        )


if __name__ == "__main__":
    main()

"""NURBS: interpreting and validating one long G5.2/G5.3 block, rational or not.

A block of ``--points`` control points (order 4) along a figure well inside the
isotropic preset's table, once with every weight 1 (polynomial pieces, the G5 path) and
once with weights from 0.5 to 2 (rational pieces). Prints the seconds of the
interpretation and of the validation, best of ``--repeat``.

    python benchmarks/bench_nurbs.py [--points N] [--repeat K]

Measured on the loaded 2-core development machine (2,000 points, 1,998 pieces):
interpretation 0.15–0.20 s either way, validation 0.25–0.5 s polynomial and 0.6–1.0 s
rational.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.validate import validate_program


def program(points: int, weighted: bool) -> str:
    """The G5.2 block: a looping figure of radius 40 mm around the program origin."""
    t = np.linspace(0.0, 6.0 * np.pi, points)
    x, y = 40.0 * np.cos(t), 40.0 * np.sin(t) * np.cos(t / 7.0)
    w = np.random.default_rng(0).uniform(0.5, 2.0, points) if weighted else np.ones(points)
    lines = ["G21 G90 F2000", f"G0 X{x[0]:.4f} Y{y[0]:.4f}",
             f"G5.2 X{x[1]:.4f} Y{y[1]:.4f} P{w[1]:.4f} L4"]
    lines += [f"X{a:.4f} Y{b:.4f} P{c:.4f}" for a, b, c in zip(x[2:], y[2:], w[2:], strict=True)]
    return "\n".join([*lines, "G5.3", "M2"]) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    machine = preset("isotropic")
    for weighted in (False, True):
        src = program(args.points, weighted)
        best_i = best_v = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            prog = interpret(src, machine)
            t1 = time.perf_counter()
            report = validate_program(prog, machine)
            t2 = time.perf_counter()
            best_i, best_v = min(best_i, t1 - t0), min(best_v, t2 - t1)
        kind = "rational" if weighted else "polynomial"
        print(f"{kind:10s} {len(prog.motions):6d} motions  interpret {best_i:.3f} s  "
              f"validate {best_v:.3f} s  ok={report.ok}")


if __name__ == "__main__":
    main()

"""Validation of the 1,000,000-line surfacing program on a spatial mechanism, beside the
planar isotropic preset: ``validate_program`` in process, best of ``--repeat``.

The spatial machine is the tests' nonlinear toy (tests/support/spatial_toys.py: three
legs of 200 mm on orthogonal rails, the Orthoglide's morphology, with interval
enclosures written for the tests), its isotropic point at the program's centre.
Prints the interpretation time (the same for both), each validation's time, the ratio
(target: the spatial validation at most 1.5 × the planar one) and what each found.

    python benchmarks/bench_spatial.py [--lines N] [--repeat K]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests' toy

from bench_interpreter import generate
from tests.support.spatial_toys import OrthoToy, spatial_machine

from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine


def _best(run: object, repeat: int) -> tuple[float, float, object]:
    """The best wall-clock and CPU times (s) of ``repeat`` calls, and the last result."""
    best, cpu, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = run()  # type: ignore[operator]
        best = min(best, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return best, cpu, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    data = generate(args.lines)
    planar = resolve_machine(preset("isotropic"))
    # the program spans X 0..100, Y 0..125 mm: its centre on the toy's isotropic point
    spatial = spatial_machine(OrthoToy(np.zeros((3, 3)), 200.0, np.ones(3)),
                              [[-300.0, -100.0]] * 3, lambda_bounds=(0.5, 2.0),
                              max_joint_speed=(6e4, 6e4, 6e4), origin=(-50.0, -62.5, -2.0))
    t0 = time.perf_counter()
    program = interpret(data, planar, name="bench.ngc")
    t_interp = time.perf_counter() - t0
    # one thread each: the spatial path has no threaded fast pass, and on a shared
    # machine the CPU times compare what each costs
    # alternated, so that a change of the machine's load falls on both alike
    t_planar = c_planar = t_spatial = c_spatial = float("inf")
    r_planar = r_spatial = None
    for _ in range(args.repeat):
        t, c, r_planar = _best(lambda: validate_program(program, planar), 1)
        t_planar, c_planar = min(t_planar, t), min(c_planar, c)
        t, c, r_spatial = _best(lambda: validate_program(program, spatial), 1)
        t_spatial, c_spatial = min(t_spatial, t), min(c_spatial, c)
    n = len(program.motions)
    print(f"lines: {args.lines:,}  motions: {n:,}  interpret: {t_interp:.3f} s")
    for name, t, c, r in (("planar isotropic", t_planar, c_planar, r_planar),
                          ("spatial toy (orthogonal rails)", t_spatial, c_spatial, r_spatial)):
        print(f"validate on {name}: {t:.3f} s wall, {c:.3f} s CPU ({n / t:,.0f} motions/s), "
              f"{len(r.violations)} violations, ok={r.ok}")  # type: ignore[attr-defined]
    print(f"ratio spatial / planar: {t_spatial / t_planar:.2f} wall, "
          f"{c_spatial / c_planar:.2f} CPU (target 1.5)")
    print(f"end to end (interpret + validate): planar {t_interp + t_planar:.3f} s, "
          f"spatial {t_interp + t_spatial:.3f} s, ratio "
          f"{(t_interp + t_spatial) / (t_interp + t_planar):.2f}")


if __name__ == "__main__":
    main()

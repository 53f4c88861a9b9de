"""Placement search against one validation: ``fit`` of a corpus program, in process.

Runs, best of ``--repeat`` each, on the same program and machine:

- ``validate``: interpretation and certified validation at the given offset (what one
  ``pkmcheck validate`` does after start-up);
- ``fit``: :func:`pkmcheck.fit.fit_program` (two interpretations, the raster search, the
  refinement, the certified report at the offset found);

and prints both times, their ratio and the answer. The target: ``fit`` of
``gsender__MB-3.1_test.nc`` (150,000 lines) in at most 5 times one ``validate``.

    python benchmarks/bench_fit.py [FILE] [--machine NAME|FILE] [--repeat K] [--rotate]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from pkmcheck.fit import fit_program
from pkmcheck.gcode import interpret
from pkmcheck.kinematics.machine import load_machine
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "gcode-corpus"


def best_of(repeat: int, fn: object) -> tuple[float, float]:
    """Best wall-clock and best CPU time (s) of ``repeat`` runs: on a shared machine the
    CPU time is the steadier figure."""
    wall = cpu = math.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()  # type: ignore[operator]
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file", nargs="?", default=str(CORPUS / "gsender__MB-3.1_test.nc"))
    ap.add_argument("--machine", default="isotropic")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rotate", action="store_true")
    args = ap.parse_args()
    data = Path(args.file).read_bytes()
    machine = load_machine(args.machine)
    resolved = resolve_machine(machine)  # the zone once, outside both timings

    def validate() -> None:
        validate_program(interpret(data, resolved, name=args.file), resolved)

    def fit() -> None:
        fit_program(data, resolved, name=args.file, rotate=args.rotate)

    validate()  # warm imports and caches
    t_validate = best_of(args.repeat, validate)
    t_fit = best_of(args.repeat, fit)
    result = fit_program(data, resolved, name=args.file, rotate=args.rotate)
    lines = data.count(b"\n")
    print(f"{Path(args.file).name}: {lines} lines, {result.report.program.motions} motions")
    (w_v, c_v), (w_f, c_f) = t_validate, t_fit
    print(f"  validate  {w_v:7.3f} s wall  {c_v:7.3f} s CPU")
    print(f"  fit       {w_f:7.3f} s wall  {c_f:7.3f} s CPU   ({w_f / w_v:.2f} x validate "
          f"wall, {c_f / c_v:.2f} x CPU; target <= 5)")
    where = result.offset
    print(f"  fits {result.fits} at {where}, rotation {result.rotation_deg} deg, margin "
          f"{result.margin_mm:.3f} mm" if result.margin_mm is not None else "  no motion")
    if result.reason:
        print(f"  reason: {result.reason}")


if __name__ == "__main__":
    main()

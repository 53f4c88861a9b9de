"""End-to-end validation throughput: ``pkmcheck validate FILE --format json``.

Generates the interpreter benchmark's 1,000,000-line surfacing program
(:func:`bench_interpreter.generate`), runs the CLI on it in a subprocess (one process,
no trajectory) and prints lines/s, best of ``--repeat``; then the in-process breakdown
(machine resolution, interpretation, validation, JSON) so a regression can be placed.

    python benchmarks/bench_validate.py [--lines N] [--repeat K] [--machine NAME|FILE]

The issue's target is ≥ 500,000 lines/s on one core.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_interpreter import generate

from pkmcheck.gcode import interpret
from pkmcheck.kinematics.machine import load_machine
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--machine", default="isotropic")
    args = ap.parse_args()
    data = generate(args.lines)
    nlines = data.count(b"\n")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.ngc"
        path.write_bytes(data)
        best = math.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            proc = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "pkmcheck.cli",
                    "validate",
                    str(path),
                    "--machine",
                    args.machine,
                    "--format",
                    "json",
                ],
                capture_output=True,
                check=False,
            )
            best = min(best, time.perf_counter() - t0)
            if proc.returncode not in (0, 1):
                sys.exit(f"pkmcheck validate failed: {proc.stderr.decode()[:500]}")
    print(f"lines: {nlines}  machine: {args.machine}  report: {len(proc.stdout)} bytes")
    print(f"end to end: {best:.3f} s  ->  {nlines / best:,.0f} lines/s  (target 500,000)")
    t0 = time.perf_counter()
    machine = resolve_machine(load_machine(args.machine))
    t1 = time.perf_counter()
    program = interpret(data, machine, name="bench.ngc")
    t2 = time.perf_counter()
    report = validate_program(program, machine)
    t3 = time.perf_counter()
    report.to_json()
    t4 = time.perf_counter()
    print(
        f"in process: resolve machine {t1 - t0:.3f} s, interpret {t2 - t1:.3f} s, "
        f"validate {t3 - t2:.3f} s ({len(program.motions) / (t3 - t2):,.0f} motions/s), "
        f"json {t4 - t3:.3f} s; {len(report.violations)} violations"
    )


if __name__ == "__main__":
    main()

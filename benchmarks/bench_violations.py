"""Many violations: ``validate_program`` on a program shifted off the table.

``gsender__MB-3.1_test.nc`` of the shared corpus (150,497 motions) validated on the
isotropic preset with the part zero moved by ``--offset`` (default X = 150 mm): tens of
thousands of motions leave the useful zone. Prints the violations per second of the
validation in process (interpretation excluded), best of ``--repeat``.

    python benchmarks/bench_violations.py [--offset X,Y,Z] [--repeat K]

The target is ≥ 50,000 violations/s end to end.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.pipeline import machine_for_request, parse_vector
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "gcode-corpus"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--offset", default="150,0,0")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--file", default=str(CORPUS / "gsender__MB-3.1_test.nc"))
    args = ap.parse_args()
    path = Path(args.file)
    if not path.exists():
        sys.exit(f"{path}: not found (the shared corpus is beside the repository)")
    machine = machine_for_request(
        resolve_machine(preset("isotropic")), offset=parse_vector(args.offset, "--offset")
    )
    program = interpret(path.read_bytes(), machine, name=path.name)
    best = math.inf
    count = 0
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        report = validate_program(program, machine)
        best = min(best, time.perf_counter() - t0)
        count = len(report.violations)
    print(
        f"{path.name} at offset {args.offset}: {len(program.motions)} motions, {count} "
        f"violations in {best:.2f} s -> {count / best:,.0f} violations/s (target 50,000)"
    )


if __name__ == "__main__":
    main()

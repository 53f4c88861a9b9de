"""The certified validation of the 1,000,000-line surfacing program on the ``orthoglide``
preset beside the planar ``isotropic`` one, side by side.

Two programs: (a) the program as generated (X 0..100, Y 0..125 mm from the machine's
origin: it leaves the Orthoglide's zone, some 42,000 violations each with its worst
value) and (b) the same program placed inside the zone, ``G10 L2 P1 X-50 Y-62.5 Z-2``
first (its centre on the inscribed cube's, where it validates with no violation).
Two measures, each alternated run by run (isotropic, orthoglide (a), orthoglide (b))
so that a change of the shared machine's load falls on all alike, medians printed; and,
beside (a), ``isotropic`` on the program moved out of its zone (``G10 L2 P1 Y70``: 43,107
violations, as many as (a)'s), the planar validation with as much to report:

- in process, the validation alone (``validate_program`` on the interpreted program,
  interpretation excluded), CPU and wall-clock seconds, with the compiled Orthoglide
  kernel (the fast pass and λ's worst-value search where λ is not proven monotone along
  a stretch) and, for comparison, without it (numpy's fast pass and search; the joint
  limits' closed form and λ's monotone ends are numpy's in both, the mechanism's
  compiled singular values and legs' boxes, ``mechanisms/_orthoglide.c``, used in both);
- ``pkmcheck validate FILE --machine M --format json`` in fresh processes (bytecode
  written first, :mod:`fresh`): CPU and wall-clock seconds of the whole command.

The in-process runs turn numpy's huge-page advice off as the CLI does
(:func:`pkmcheck.process.prefer_small_pages`; ``--hugepages`` keeps it).

    python benchmarks/bench_orthoglide_validate.py [--lines N] [--repeat K] [--no-cli]
                                                   [--hugepages]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_interpreter import generate
from fresh import fresh_process

from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.process import prefer_small_pages
from pkmcheck.validate import spatial_kernel, validate_program
from pkmcheck.zone import resolve_machine

#: The offset that centres the generated program (X 0..100, Y 0..125, Z about −1.5..5)
#: on the machine's origin, the centre of the Orthoglide's inscribed cube.
PLACE = b"G10 L2 P1 X-50 Y-62.5 Z-2\n"
#: The offset that moves the generated program out of ``isotropic``'s zone by about as
#: many stretches as (a) leaves the Orthoglide's (43,107 against 41,999): the planar
#: validation's cost with as much to report, beside (a).
LEAVE_PLANAR = b"G10 L2 P1 Y70\n"


def _timed(run: Callable[[], object]) -> tuple[float, float, object]:
    t0, c0 = time.perf_counter(), time.process_time()
    out = run()
    return time.perf_counter() - t0, time.process_time() - c0, out


def _median(xs: list[float]) -> float:
    return statistics.median(xs)


def in_process(data: bytes, repeat: int) -> None:
    iso, orth = resolve_machine(preset("isotropic")), resolve_machine(preset("orthoglide"))
    programs = {
        "isotropic": (interpret(data, iso, name="bench.ngc"), iso, True),
        "orthoglide (a) as generated": (interpret(data, orth, name="bench.ngc"), orth, True),
        "orthoglide (a) as generated, numpy fast pass": (
            interpret(data, orth, name="bench.ngc"), orth, False),
        "orthoglide (b) placed": (interpret(PLACE + data, orth, name="bench.ngc"), orth, True),
        "orthoglide (b) placed, numpy fast pass": (
            interpret(PLACE + data, orth, name="bench.ngc"), orth, False),
        "isotropic, leaving its zone (beside (a))": (
            interpret(LEAVE_PLANAR + data, iso, name="bench.ngc"), iso, True),
    }
    kernel = spatial_kernel.compiled
    wall: dict[str, list[float]] = {k: [] for k in programs}
    cpu: dict[str, list[float]] = {k: [] for k in programs}
    found: dict[str, str] = {}
    for _ in range(repeat):
        for name, (program, machine, compiled) in programs.items():
            spatial_kernel.compiled = kernel if compiled else None
            try:
                w, c, r = _timed(lambda p=program, m=machine: validate_program(p, m))
            finally:
                spatial_kernel.compiled = kernel
            wall[name].append(w)
            cpu[name].append(c)
            found[name] = (f"{len(r.violations)} violations, "  # type: ignore[attr-defined]
                           f"ok={r.ok}")  # type: ignore[attr-defined]
    base_w, base_c = _median(wall["isotropic"]), _median(cpu["isotropic"])
    print(f"in process, validation alone (medians of {repeat} alternated runs):")
    for name in programs:
        w, c = _median(wall[name]), _median(cpu[name])
        print(f"  {name:45s} {c:6.3f} s CPU ({c / base_c:5.2f} x)  {w:6.3f} s wall "
              f"({w / base_w:5.2f} x)  {found[name]}")
    leaving = "isotropic, leaving its zone (beside (a))"
    a_c, l_c = _median(cpu["orthoglide (a) as generated"]), _median(cpu[leaving])
    a_w, l_w = _median(wall["orthoglide (a) as generated"]), _median(wall[leaving])
    print(f"  (a) beside the planar machine with as much to report: {a_c / l_c:.2f} x CPU, "
          f"{a_w / l_w:.2f} x wall")


def cli(data: bytes, repeat: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        gen, placed = Path(tmp) / "bench.ngc", Path(tmp) / "placed.ngc"
        gen.write_bytes(data)
        placed.write_bytes(PLACE + data)
        runs = {"isotropic": (gen, "isotropic"), "orthoglide (a) as generated": (gen, "orthoglide"),
                "orthoglide (b) placed": (placed, "orthoglide")}
        wall: dict[str, list[float]] = {k: [] for k in runs}
        cpu: dict[str, list[float]] = {k: [] for k in runs}
        for _ in range(repeat):
            for name, (path, machine) in runs.items():
                w, c, _ = fresh_process([sys.executable, "-m", "pkmcheck.cli", "validate",
                                         str(path), "--machine", machine, "--format", "json"])
                wall[name].append(w)
                cpu[name].append(c)
    base_w, base_c = _median(wall["isotropic"]), _median(cpu["isotropic"])
    print(f"pkmcheck validate --format json in fresh processes (medians of {repeat} "
          "alternated runs):")
    for name in runs:
        w, c = _median(wall[name]), _median(cpu[name])
        print(f"  {name:45s} {c:6.3f} s CPU ({c / base_c:5.2f} x)  {w:6.3f} s wall "
              f"({w / base_w:5.2f} x)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-cli", action="store_true", help="the in-process figures only")
    ap.add_argument("--hugepages", action="store_true",
                    help="keep numpy's huge-page advice in process (the CLI turns it off)")
    args = ap.parse_args()
    if not args.hugepages:
        prefer_small_pages()  # as the CLI and the service's workers run
    data = generate(args.lines)
    print(f"lines: {args.lines:,}  orthoglide kernel built: {spatial_kernel.compiled is not None}")
    in_process(data, args.repeat)
    if not args.no_cli:
        cli(data, args.repeat)


if __name__ == "__main__":
    main()

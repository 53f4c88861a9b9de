"""End-to-end validation throughput: ``pkmcheck validate FILE --format json``.

Generates the interpreter benchmark's 1,000,000-line surfacing program
(:func:`bench_interpreter.generate`), runs the CLI on it in a subprocess (one process,
no trajectory) and prints lines/s, best of ``--repeat``, beside the time LinuxCNC's
``rs274`` takes to interpret the same file (when installed); then the in-process
breakdown (machine resolution, interpretation, validation, JSON) so a regression can be
placed; then the in-process latency of ``validate_program`` on the 28-line
``samples/pocket-mm.ngc`` (median of 50, machine resolved once: the small-program path).

    python benchmarks/bench_validate.py [--lines N] [--repeat K] [--machine NAME|FILE]
                                        [--no-rs274] [--small-only]

Targets: ≥ 4 × faster than rs274 interprets the file, ≤ 300 bytes/line of peak memory;
the small program in ≤ 5 ms.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_interpreter import generate
from bench_language import rs274_seconds
from fresh import fresh_process

from pkmcheck.cli.common import read_tool_table
from pkmcheck.cli.validate import usable_cpus
from pkmcheck.gcode import interpret
from pkmcheck.kinematics.machine import load_machine
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--machine", default="isotropic")
    ap.add_argument("--no-rs274", action="store_true", help="do not time rs274")
    ap.add_argument("--small-only", action="store_true", help="only the small-program latency")
    args = ap.parse_args()
    if args.small_only:
        small_program(args.machine)
        return
    data = generate(args.lines)
    nlines = data.count(b"\n")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.ngc"
        path.write_bytes(data)
        best = best_cpu = math.inf
        peak = 0
        cmd = [sys.executable, "-m", "pkmcheck.cli", "validate", str(path), "--machine",
               args.machine, "--format", "json"]
        for _ in range(args.repeat):
            wall, cpu, rss = fresh_process(cmd)
            best, best_cpu, peak = min(best, wall), min(best_cpu, cpu), max(peak, rss)
    print(f"lines: {nlines}  machine: {args.machine}")
    print(f"end to end: {best:.3f} s  ->  {nlines / best:,.0f} lines/s")
    print(
        f"  CPU time of the process {best_cpu:.3f} s (all its threads); peak RSS "
        f"{peak / 2**20:.0f} MiB = {peak / nlines:.0f} B/line (target 300)"
    )
    if not args.no_rs274:
        timed = rs274_seconds(data)
        if timed is not None:
            ref = timed[0]  # wall-clock seconds, as ``best``
            print(
                f"rs274 interpretation alone: {ref:.3f} s  ->  pkmcheck {ref / best:.2f}x faster "
                "(target 4x)"
            )
    t0 = time.perf_counter()
    machine = resolve_machine(load_machine(args.machine))
    t1 = time.perf_counter()
    program = interpret(data, machine, name="bench.ngc")
    t2 = time.perf_counter()
    report = validate_program(program, machine, workers=usable_cpus())
    t3 = time.perf_counter()
    report.to_json()
    t4 = time.perf_counter()
    print(
        f"in process: resolve machine {t1 - t0:.3f} s, interpret {t2 - t1:.3f} s, "
        f"validate {t3 - t2:.3f} s ({len(program.motions) / (t3 - t2):,.0f} motions/s), "
        f"json {t4 - t3:.3f} s; {len(report.violations)} violations"
    )
    small_program(args.machine)


def pocket_ms(machine_name: str = "isotropic") -> tuple[float, float, int]:
    """Median and best in-process time (ms) of ``validate_program`` on
    ``samples/pocket-mm.ngc`` (50 runs after 5, the machine resolved once), and its
    number of motions."""
    root = Path(__file__).resolve().parents[1]
    machine = resolve_machine(load_machine(machine_name))
    tools = read_tool_table(str(root / "samples" / "tools.tbl"))
    program = interpret((root / "samples" / "pocket-mm.ngc").read_bytes(), machine, tools)
    for _ in range(5):
        validate_program(program, machine)
    times = []
    for _ in range(50):
        t0 = time.perf_counter()
        validate_program(program, machine)
        times.append(time.perf_counter() - t0)
    times.sort()
    return 1e3 * times[len(times) // 2], 1e3 * times[0], len(program.motions)


def small_program(machine_name: str) -> None:
    """The small-program latencies: :func:`pocket_ms`, and a small program out of reach."""
    median, best, motions = pocket_ms(machine_name)
    print(
        f"small program (pocket-mm.ngc, {motions} motions): validate {median:.2f} ms "
        f"median, {best:.2f} ms best (target 5 ms)"
    )
    machine = resolve_machine(load_machine(machine_name))
    # twenty lines between points 400 mm from the program zero: most leave the reach, and
    # the worst values and summary extremes sit on reach limits (the slowest small case)
    far = "G21 G90\n" + "".join(
        f"G1 X{400 * math.cos(math.tau * k / 20):.3f} Y{400 * math.sin(math.tau * k / 20):.3f} "
        "F1000\n"
        for k in range(21)
    )
    program = interpret(far.encode(), machine)
    times = []
    for _ in range(10):
        t0 = time.perf_counter()
        report = validate_program(program, machine)
        times.append(time.perf_counter() - t0)
    times.sort()
    print(
        f"small program out of reach ({len(program.motions)} motions, "
        f"{len(report.violations)} violations): validate {1e3 * times[5]:.1f} ms median"
    )


if __name__ == "__main__":
    main()

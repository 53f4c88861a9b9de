"""``pkmcheck motions --summary`` of the 1,000,000-line program in a fresh process, beside rs274.

Generates the interpreter benchmark's surfacing program (:func:`bench_interpreter.generate`),
runs ``pkmcheck motions FILE --summary`` in a subprocess (start-up, imports, reading,
interpretation, the path length and the output: what a user waits for), best of
``--repeat`` by wall time, with its CPU time and peak memory, and the time LinuxCNC's
``rs274`` takes to interpret the same file (when installed).

    python benchmarks/bench_motions.py [--lines N] [--repeat K] [--no-rs274]

Target: ≥ 6 × rs274's speed (wall time).
"""

from __future__ import annotations

import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_interpreter import generate
from bench_language import program_arguments, rs274_seconds
from fresh import user_env

#: The command in the child: ``pkmcheck motions FILE --summary``, then its own peak RSS in
#: KiB on stderr: VmHWM, the peak of this program's memory map (``ru_maxrss`` carries the
#: forked parent's pages over the exec)
CHILD = """import resource, sys
from pkmcheck.cli.main import main
code = main(["motions", sys.argv[1], "--summary"])
try:
    with open("/proc/self/status") as f:
        peak = next(int(s.split()[1]) for s in f if s.startswith("VmHWM:"))
except (OSError, StopIteration):
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
sys.stderr.write(f"maxrss {peak}\\n")
sys.exit(code)
"""


def timed_child(path: Path) -> tuple[float, float, int, bytes]:
    """Wall and CPU seconds, peak RSS (bytes) and output of the command on ``path``."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", CHILD, str(path)], capture_output=True,
                          check=False, env=user_env())
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"pkmcheck motions failed: {proc.stderr.decode()[:500]}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    peak = int(proc.stderr.decode().rsplit("maxrss ", 1)[1]) * 1024
    return wall, cpu, peak, proc.stdout


def main() -> None:
    args = program_arguments(__doc__)
    data = generate(args.lines)
    nlines = data.count(b"\n")
    with tempfile.TemporaryDirectory(prefix="bench-motions-") as tmp:
        path = Path(tmp) / "bench.ngc"
        path.write_bytes(data)
        best = best_cpu = math.inf
        peak = 0
        out = b""
        timed_child(path)  # once untimed: the bytecode is written (see fresh.py)
        for _ in range(args.repeat):
            wall, cpu, peak, out = timed_child(path)
            best = min(best, wall)
            best_cpu = min(best_cpu, cpu)
    print(f"lines: {nlines}  bytes: {len(data)}  summary: {out.decode().strip()}")
    print(f"pkmcheck motions --summary: {best:.3f} s wall ({nlines / best:,.0f} lines/s), "
          f"CPU {best_cpu:.3f} s, peak RSS {peak / 2**20:.0f} MiB ({peak / nlines:.0f} bytes/line)"
          f"  [{os.cpu_count()} cores]")
    if args.no_rs274:
        return
    ref = rs274_seconds(data)
    if ref is None:
        print("rs274: not installed")
        return
    wall, cpu = ref
    print(f"rs274 (LinuxCNC): {wall:.3f} s wall, CPU {cpu:.3f} s; pkmcheck is "
          f"{wall / best:.1f}x its speed by wall time, {cpu / best_cpu:.1f}x by CPU "
          "(target 6x)")


if __name__ == "__main__":
    main()

"""Throughput of the general path on a program that uses the language.

A loop-driven pocket macro (a subroutine with named parameters, a ``while`` loop and
computed coordinates) executes ``--lines`` lines (default 1,000,000: five lines per pass,
two motions). Prints executed lines/s of :func:`pkmcheck.gcode.interpret` in process
(best of ``--repeat``), and the time LinuxCNC's ``rs274`` takes on the same file when it
is installed (a separate process writing its canonical commands to a file). Wall time and
CPU time are both printed: on a shared machine the wall time also counts other
processes, the CPU time only the interpreter's own work.

    python benchmarks/bench_language.py [--lines N] [--repeat K]
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from pkmcheck.gcode import interpret
from pkmcheck.kinematics.machine import MachineDescription, load_machine

#: Lines executed per pass of the loop (while, two moves, the counter, endwhile).
LINES_PER_PASS = 5


def generate(lines: int) -> bytes:
    """The pocket macro, called once with as many passes as ``lines`` needs."""
    passes = max(1, lines // LINES_PER_PASS)
    return f"""(pocket macro: raster passes computed in a loop)
G21 G90 G17
G0 Z5
o<pocket> sub
  #<i> = 0
  #<step> = [#4 / #1]
  o1 while [#<i> LT #1]
    G1 X[#2 + #<i> * #<step>] Y#3 F1200
    G1 Y[#3 + #5 - [#<i> MOD 2] * #5]
    #<i> = [#<i> + 1]
  o1 endwhile
o<pocket> endsub
G1 Z-1 F300
o<pocket> call [{passes}] [0] [0] [80] [40]
G0 Z5
M2
""".encode()


def program_arguments(doc: str, repeat: int = 3) -> argparse.Namespace:
    """``--lines``, ``--repeat`` and ``--no-rs274`` of the benchmarks on :func:`generate`."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--lines", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=repeat)
    ap.add_argument("--no-rs274", action="store_true", help="do not time rs274")
    return ap.parse_args()


def time_interpret(
    data: bytes, machine: MachineDescription, repeat: int
) -> tuple[float, float, int]:
    """Best wall and CPU seconds of ``interpret(data, machine)`` over ``repeat`` runs, and
    the number of motions it makes."""
    best = best_cpu = math.inf
    motions = 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        c0 = time.process_time()
        program = interpret(data, machine, name="bench.nc")
        best_cpu = min(best_cpu, time.process_time() - c0)
        best = min(best, time.perf_counter() - t0)
        motions = len(program.motions)
        del program
    return best, best_cpu, motions


def rs274_seconds(data: bytes) -> tuple[float, float] | None:
    """Wall and CPU time of ``rs274`` on ``data`` (``None`` when it is not installed)."""
    exe = shutil.which("rs274")
    if exe is None:
        return None
    with tempfile.TemporaryDirectory(prefix="bench-rs274-") as tmp:
        d = Path(tmp)
        (d / "p.ngc").write_bytes(data)
        (d / "t.tbl").write_text("")
        (d / "e.var").write_text("5220\t1.0\n")
        t0 = time.perf_counter()
        c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([exe, "-g", "-n", "2", "-t", "t.tbl", "-v", "e.var", "p.ngc", "out.txt"],
                       cwd=tmp, env=dict(os.environ, HOME=tmp), stdin=subprocess.DEVNULL,
                       capture_output=True, check=False, timeout=3600)
        wall = time.perf_counter() - t0
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        return wall, (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)


def main() -> None:
    args = program_arguments(__doc__, repeat=2)
    data = generate(args.lines)
    machine = load_machine("isotropic")
    executed = (args.lines // LINES_PER_PASS) * LINES_PER_PASS
    best, best_cpu, motions = time_interpret(data, machine, args.repeat)
    source_lines = data.count(b"\n")
    print(f"executed lines: {executed:,}  motions: {motions:,}  source lines: {source_lines}")
    print(f"pkmcheck interpret: wall {best:.3f} s -> {executed / best:,.0f} executed lines/s; "
          f"CPU {best_cpu:.3f} s -> {executed / best_cpu:,.0f} lines/s")
    if not args.no_rs274:
        ref = rs274_seconds(data)
        if ref is None:
            print("rs274: not installed")
        else:
            wall, cpu = ref
            print(f"rs274 (LinuxCNC):   wall {wall:.3f} s -> {executed / wall:,.0f} executed "
                  f"lines/s; CPU {cpu:.3f} s -> {executed / cpu:,.0f} lines/s (pkmcheck: "
                  f"{wall / best:.2f}x its speed by wall time, {cpu / best_cpu:.2f}x by CPU)")


if __name__ == "__main__":
    main()

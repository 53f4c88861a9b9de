"""Interpreter throughput on a generated 3-D surfacing program.

Generates ``--lines`` lines (default 1,000,000) of ``G1 X Y Z F`` with 4-decimal
coordinates, an occasional ``G0`` and ``G2``/``G3``, runs :func:`pkmcheck.gcode.interpret`
on the bytes and prints lines/s (best of ``--repeat`` runs; wall and CPU time: on a
shared machine the wall time also counts other processes), the peak memory the
interpretation allocates per source line (tracemalloc, a separate run), and the time
LinuxCNC's ``rs274`` takes on the same file when it is installed.

    python benchmarks/bench_interpreter.py [--lines N] [--repeat K]
"""

from __future__ import annotations

import tracemalloc

import numpy as np
from bench_language import program_arguments, rs274_seconds, time_interpret

from pkmcheck.gcode import interpret
from pkmcheck.kinematics.machine import load_machine


def generate(lines: int, seed: int = 1) -> bytes:
    """A raster surfacing program of ``lines`` lines.

    Mostly ``G1 X Y Z`` (modal, 4 decimals), ``F`` every 50th line, a ``G0`` every 500th
    and a ``G2``/``G3`` semicircle every 97th.
    """
    rng = np.random.default_rng(seed)
    n = lines - 4
    k = np.arange(n)
    x = (k % 2000) * 0.05
    y = (k // 2000) * 0.25
    z = -1.0 + 0.5 * np.sin(x / 7.0) * np.cos(y / 5.0) + rng.normal(0, 0.001, n)
    out = ["G21 G90 G17", "G0 Z5", "G1 F1200 X0 Y0 Z-1"]
    px, py = 0.0, 0.0
    for i in range(n):
        xs, ys, zs = f"{x[i]:.4f}", f"{y[i]:.4f}", f"{z[i]:.4f}"
        if i % 500 == 250:
            out.append(f"G0 X{xs} Y{ys}")
        elif i % 97 == 0 and i:
            # semicircle to this point, centre half-way (I, J incremental)
            ci, cj = (float(xs) - px) / 2, (float(ys) - py) / 2
            out.append(f"G{2 + i % 2} X{xs} Y{ys} I{ci:.4f} J{cj:.4f}")
        elif i % 500 == 251 or i % 97 == 1:
            out.append(f"G1 X{xs} Y{ys} Z{zs}")
        elif i % 50 == 0:
            out.append(f"X{xs} Y{ys} Z{zs} F1200")
        else:
            out.append(f"X{xs} Y{ys} Z{zs}")
        px, py = float(xs), float(ys)
    out.append("M2")
    return ("\n".join(out) + "\n").encode()


def main() -> None:
    args = program_arguments(__doc__)
    machine = load_machine("isotropic")
    data = generate(args.lines)
    nlines = data.count(b"\n")
    best, best_cpu, motions = time_interpret(data, machine, args.repeat)
    tracemalloc.start()
    program = interpret(data, machine, name="bench.nc")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del program
    arcs = data.count(b"G2 ") + data.count(b"G3 ")
    print(f"lines: {nlines}  bytes: {len(data)}  motions: {motions}  arcs: {arcs}")
    print(f"interpretation: {best:.3f} s  ->  {nlines / best:,.0f} lines/s (CPU {best_cpu:.3f} s "
          f"->  {nlines / best_cpu:,.0f} lines/s)")
    print(f"peak memory allocated by interpret(): {peak / nlines:.0f} bytes/line "
          f"(source text itself: {len(data) / nlines:.0f} bytes/line, not counted)")
    if not args.no_rs274:
        ref = rs274_seconds(data)
        if ref is None:
            print("rs274: not installed")
        else:
            wall, cpu = ref
            print(f"rs274 (LinuxCNC): {wall:.3f} s  ->  {nlines / wall:,.0f} lines/s (CPU "
                  f"{cpu:.3f} s); pkmcheck is {wall / best:.1f}x its speed by wall time, "
                  f"{cpu / best_cpu:.1f}x by CPU")


if __name__ == "__main__":
    main()

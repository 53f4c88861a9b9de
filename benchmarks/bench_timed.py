"""The cost of timing a program with the planner model (``--ini``), printed.

- ``samples/pocket-mm.ngc`` in process: median of 50 :func:`pkmcheck.timed.timing_of`
  calls on the interpreted program (target ≤ 10 ms), beside the untimed validation;
- the 1,000,000-line program of ``bench_interpreter.generate``: ``check_program`` with and
  without dynamics, in process, median of ``--repeat`` alternated runs (target: timed ≤
  2 × untimed), and the report's JSON size with and without ``timing``; with
  ``--numpy`` also timed on the numpy bisection alone (``_bisect.c`` set aside, as
  without a C compiler), alternated with the others, its report checked identical;
- with ``--chain``, also timed with the chain's planning in numpy (``_chain.c`` set
  aside), its report checked identical; and the planning alone (``plan_timeline``,
  target about the untimed validation's cost), compiled and numpy chain alternated (CPU
  time of this process beside the wall time), the timelines checked identical.

The process runs as the CLI and the service's workers do, numpy's huge-page advice off
(:func:`pkmcheck.process.prefer_small_pages`; ``--hugepages`` keeps it).

    python benchmarks/bench_timed.py [--lines N] [--repeat K] [--numpy] [--chain]
                                     [--hugepages]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_interpreter import generate

from pkmcheck.curves import curves_from_motions
from pkmcheck.dynamics import default_dynamics
from pkmcheck.gcode import parse_tool_table
from pkmcheck.pipeline import check_program
from pkmcheck.planner import chain_kernel, joints
from pkmcheck.planner.model import plan_timeline
from pkmcheck.planner.timeline import Timeline
from pkmcheck.process import prefer_small_pages
from pkmcheck.timed import timing_of
from pkmcheck.timing import effective_feeds
from pkmcheck.validate import validate_program

REPO = Path(__file__).resolve().parents[1]
SAMPLES = REPO / "samples"


def _ms(f: object, n: int) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()  # type: ignore[operator]
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--lines", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--numpy", action="store_true",
                    help="also time the numpy bisection alone (the compiled one set aside)")
    ap.add_argument("--chain", action="store_true",
                    help="also time the planning alone, compiled and numpy chain")
    ap.add_argument("--hugepages", action="store_true",
                    help="keep numpy's huge-page advice (the CLI and the service turn it off)")
    args = ap.parse_args()
    if not args.hugepages:
        prefer_small_pages()
    print(f"numpy's huge-page advice: {'kept' if args.hugepages else 'off, as the CLI runs'}")

    tools = parse_tool_table((SAMPLES / "tools.tbl").read_text())
    checked = check_program((SAMPLES / "pocket-mm.ngc").read_bytes(), "isotropic", tools=tools)
    machine, motions = checked.report.machine, checked.program.motions
    dyn = default_dynamics(machine)
    timed = _ms(lambda: timing_of(motions, machine, dyn, 0.0), 50)
    untimed = _ms(lambda: validate_program(checked.program, machine), 50)
    print(f"pocket-mm.ngc ({len(motions)} motions): timing {timed:.2f} ms (target ≤ 10), "
          f"validation {untimed:.2f} ms")

    source = generate(args.lines)
    ini = f"[TRAJ]\nMAX_LINEAR_VELOCITY = {dyn.max_linear_velocity}\n"
    compiled = joints.compiled_bisection
    runs: dict[str, list[float]] = {"untimed": [], "timed": [], "timed, numpy bisection": [],
                                    "timed, numpy chain": []}
    kernel = chain_kernel.compiled_chain
    reports: dict[str, str] = {}
    for _ in range(args.repeat):
        for label in runs:
            if label.endswith("numpy bisection") and not args.numpy:
                continue
            if label.endswith("numpy chain") and not args.chain:
                continue
            joints.compiled_bisection = None if label.endswith("numpy bisection") else compiled
            chain_kernel.compiled_chain = None if label.endswith("numpy chain") else kernel
            t0 = time.perf_counter()
            report = check_program(source, "isotropic",
                                   ini=None if label == "untimed" else ini).report
            runs[label].append(time.perf_counter() - t0)
            reports[label] = report.to_json()
    joints.compiled_bisection = compiled
    chain_kernel.compiled_chain = kernel
    p = statistics.median(runs["untimed"])
    for label, times in runs.items():
        if times:
            w = statistics.median(times)
            print(f"{args.lines:,} lines {label}: {w:.2f} s (median of {len(times)}), "
                  f"{w / p:.2f} × untimed, JSON {len(reports[label]):,} B")
    print("target: timed ≤ 2 × untimed")
    if args.numpy:
        same = reports["timed"] == reports["timed, numpy bisection"]
        print(f"timed reports, compiled and numpy bisection: {'identical' if same else 'DIFFER'}")
    if args.chain:
        same = reports["timed"] == reports["timed, numpy chain"]
        print(f"timed reports, compiled and numpy chain: {'identical' if same else 'DIFFER'}")
        _planning(source, args.repeat, p)


def _same_timelines(a: Timeline, b: Timeline) -> bool:
    pieces = ("curve", "motion", "d0", "d1", "t0", "duration", "v0", "a")
    curves = ("base", "lin", "ea", "eb", "r0", "dr", "phi0", "sweep", "length", "is_arc")
    return (a.total == b.total and np.array_equal(a.duration, b.duration)
            and all(np.array_equal(getattr(a.pieces, f), getattr(b.pieces, f))
                    for f in pieces)
            and all(np.array_equal(getattr(a.curves, f), getattr(b.curves, f))
                    for f in curves))


def _planning(source: bytes, repeat: int, untimed_s: float) -> None:
    """``plan_timeline`` of ``source`` alone, compiled and numpy chain alternated."""
    checked = check_program(source, "isotropic")
    motions, machine = checked.program.motions, checked.report.machine
    dyn = default_dynamics(machine)
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, machine.rapid_rate, curves.length)
    compiled = chain_kernel.compiled_chain
    wall: dict[str, list[float]] = {"compiled chain": [], "numpy chain": []}
    cpu: dict[str, list[float]] = {"compiled chain": [], "numpy chain": []}
    reference: Timeline | None = None
    same = True
    for _ in range(repeat):
        for label in wall:
            chain_kernel.compiled_chain = compiled if label == "compiled chain" else None
            t0, c0 = time.perf_counter(), time.process_time()
            timeline = plan_timeline(motions, curves, dyn, feeds)
            wall[label].append(time.perf_counter() - t0)
            cpu[label].append(time.process_time() - c0)
            if reference is None:
                reference = timeline
            else:
                same &= _same_timelines(reference, timeline)
            del timeline
    chain_kernel.compiled_chain = compiled
    for label in wall:
        w, c = statistics.median(wall[label]), statistics.median(cpu[label])
        print(f"planning alone, {label}: {w:.3f} s wall, {c:.3f} s CPU (median of "
              f"{len(wall[label])}), {w / untimed_s:.2f} × the untimed validation")
    print(f"timelines, compiled and numpy chain: {'identical' if same else 'DIFFER'}")


if __name__ == "__main__":
    main()

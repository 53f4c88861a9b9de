"""The cost of G64 Q's merging (pkmcheck.planner.naivecam) and of validating the chords
it makes (pkmcheck.validate.chords), printed.

On the 1,000,000-line program of ``bench_interpreter.generate`` (no G64 of its own: it
runs in the generated configuration's start-up G64 P0.001 Q0.001, and merges): the
merged segments alone, compiled scan and numpy's (``--numpy``), medians of ``--repeat``;
then ``check_program`` untimed with the chords validated and without (the step set
aside), alternated, medians.

    python benchmarks/bench_naivecam.py [--lines N] [--repeat K] [--numpy]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_interpreter import generate

from pkmcheck import pipeline
from pkmcheck.curves import curves_from_motions
from pkmcheck.dynamics import default_dynamics
from pkmcheck.planner import naivecam
from pkmcheck.timing import effective_feeds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--lines", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--numpy", action="store_true", help="also time numpy's scan")
    args = ap.parse_args()

    source = generate(args.lines)
    checked = pipeline.check_program(source, "isotropic")
    motions, machine = checked.program.motions, checked.report.machine
    run_in = naivecam.in_startup_mode(motions, default_dynamics(machine))
    length = curves_from_motions(motions).length
    feeds = effective_feeds(motions, machine.rapid_rate, length)
    compiled = naivecam.compiled_chain_segments
    scans = {"compiled": compiled} | ({"numpy": None} if args.numpy else {})
    for label, scan in scans.items():
        naivecam.compiled_chain_segments = scan
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            queued = naivecam.naive_cam_segments(run_in, length, feeds)
            times.append(time.perf_counter() - t0)
        rows = len(motions) if queued is None else len(queued.motions)
        print(f"{len(motions):,} motions → {rows:,} segments, {label} scan: "
              f"{statistics.median(times):.3f} s")
    naivecam.compiled_chain_segments = compiled

    with_chords = pipeline._with_chords
    runs: dict[str, list[float]] = {"chords validated": [], "chords set aside": []}
    for _ in range(args.repeat):
        for label, times in runs.items():
            pipeline._with_chords = (with_chords if label == "chords validated"  # type: ignore[assignment]
                                     else lambda report, *_: report)
            t0 = time.perf_counter()
            pipeline.check_program(source, "isotropic")
            times.append(time.perf_counter() - t0)
    pipeline._with_chords = with_chords
    for label, times in runs.items():
        print(f"{args.lines:,} lines untimed, {label}: {statistics.median(times):.2f} s "
              f"(median of {len(times)})")


if __name__ == "__main__":
    main()

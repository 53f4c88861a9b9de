"""Batch throughput: the same batch on a local cluster of one worker process, then two.

The batch is the corpus programs under ``--max-kib`` KiB (sorted by name, at most
``--programs``) on each of ``--machine`` (default ``isotropic`` and ``biglide``): at
least 40 pairs. Each cluster is started, every worker warmed up (imports, the presets'
zones: one tiny validation on each machine), then the batch is timed from its first
task to its last row, into a fresh folder (nothing to resume); one worker and two are
alternated ``--repeat`` times and the best of each kept. Printed: pairs, seconds,
pairs/s and the workers' CPU time of each run (its ratio to the wall-clock time is the
cores the host gave them), and the speed-up of two workers over one (the target:
≥ 1.7×, on a host whose two cores nothing else uses), with the load average beside.

    python benchmarks/bench_batch.py [--programs N] [--max-kib K] [--machine M ...]
                                     [--repeat K]
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

from pkmcheck.batch.cluster import open_client
from pkmcheck.batch.run import machines_of, pairs_of, run_batch
from pkmcheck.batch.task import check_pair

if TYPE_CHECKING:
    import distributed

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "gcode-corpus"
TARGET = 1.7


def _warm(machines: list[str]) -> None:
    for machine in machines:
        check_pair(b"G0 X1\nM2\n", "warm-up", machine, None)


def _cpu_seconds(client: distributed.Client) -> float:
    """CPU time the worker processes have used so far, s (summed)."""
    times: dict[str, float] = client.run(time.process_time)  # type: ignore[no-untyped-call]
    return sum(times.values())


def timed_batch(workers: int, programs: list[str], machines: list[str],
                ) -> tuple[int, float, float]:
    """Pairs, seconds and the workers' CPU seconds of the batch on ``workers`` local
    worker processes."""
    pairs = pairs_of(programs, machines_of(machines))
    with open_client(workers=workers) as client, tempfile.TemporaryDirectory() as out:
        client.run(_warm, machines)
        cpu = _cpu_seconds(client)
        start = time.perf_counter()
        summary = run_batch(client, pairs, Path(out))
        seconds = time.perf_counter() - start
        cpu = _cpu_seconds(client) - cpu
    assert summary.ran == len(pairs) and summary.count("failed") == 0
    return len(pairs), seconds, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--programs", type=int, default=24)
    ap.add_argument("--max-kib", type=int, default=200)
    ap.add_argument("--machine", action="append", default=[])
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    machines = args.machine or ["isotropic", "biglide"]
    programs = sorted(str(p) for p in CORPUS.iterdir()
                      if p.name != "MANIFEST.md" and p.stat().st_size <= args.max_kib * 1024)
    programs = programs[:args.programs]
    # the machine's load beside the figures: on a shared host the speed-up is bounded by
    # the cores the others leave
    print(f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    results = {1: math.inf, 2: math.inf}
    # alternated, best of each: the others' load on a shared host comes and goes
    for _ in range(args.repeat):
        for workers in (1, 2):
            pairs, seconds, cpu = timed_batch(workers, programs, machines)
            results[workers] = min(results[workers], seconds)
            # the cores the host gave the workers on average: 1 and 2 on an idle host
            print(f"{workers} worker(s): {pairs} pairs in {seconds:.2f} s, "
                  f"{pairs / seconds:.2f} pairs/s; the workers' CPU time {cpu:.2f} s, "
                  f"{cpu / seconds:.2f} cores on average", flush=True)
    speedup = results[1] / results[2]
    print(f"best: 1 worker {results[1]:.2f} s, 2 workers {results[2]:.2f} s")
    verdict = "met" if speedup >= TARGET else "NOT met"
    print(f"speed-up of 2 workers over 1: {speedup:.2f}x (target >= {TARGET}x: {verdict}); "
          f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()

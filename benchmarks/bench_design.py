"""Benchmark: a design sweep, one design after another in this process and on a
LocalCluster of two worker processes.

Run by hand: ``python benchmarks/bench_design.py [--designs N]``. Prints its figures: the
time per design in process (the zone computation, every design a new geometry), the
sweep's wall time on the cluster (its start and the workers' imports apart), and the
speed-up. On a machine other work loads, the figures say more about that work.
"""

from __future__ import annotations

import argparse
import os
import time

from pkmcheck.batch.cluster import open_client
from pkmcheck.cli.common import keep_freed_memory
from pkmcheck.design import build_designs, evaluate_design, parse_range, run_sweep
from pkmcheck.kinematics import preset


def _warm() -> None:
    """What a worker imports for its first design, done before the timing."""
    import importlib

    for name in ("scipy.ndimage", "scipy.optimize", "pkmcheck.zone", "pkmcheck.fit"):
        importlib.import_module(name)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--designs", type=int, default=8, help="designs (default 8)")
    parser.add_argument("--trim", action="store_true",
                        help="leave the workers' malloc as Dask sets it (what pkmcheck design "
                        "changes)")
    args = parser.parse_args()
    n = args.designs
    # lengths no preset has: every zone is computed, none is shipped
    ranges = [parse_range("length", f"301:499:{n}")]
    designs = build_designs([preset("isotropic")], ranges)
    t0 = time.perf_counter()
    for d in designs:
        evaluate_design(d)
    serial = time.perf_counter() - t0
    print(f"in process: {n} designs in {serial:.2f} s ({serial / n:.2f} s per design)")
    # other lengths: the process's zone cache must not answer for the cluster's run
    designs = build_designs([preset("isotropic")], [parse_range("length", f"302:498:{n}")])
    t0 = time.perf_counter()
    with open_client(workers=2) as client:
        client.run(_warm)  # type: ignore[no-untyped-call]
        if not args.trim:
            client.run(keep_freed_memory)  # type: ignore[no-untyped-call]
        t1 = time.perf_counter()
        sweep = run_sweep(designs, client)
        t2 = time.perf_counter()
    assert all(r.status == "ok" for r in sweep.results)
    print(f"LocalCluster of 2 workers: started and warm in {t1 - t0:.2f} s, {n} designs in "
          f"{t2 - t1:.2f} s ({(t2 - t1) / n:.2f} s per design), speed-up "
          f"{serial / (t2 - t1):.2f} x over one process (cores: {os.cpu_count()})")


if __name__ == "__main__":
    main()

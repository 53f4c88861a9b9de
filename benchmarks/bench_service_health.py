"""The service under load: twelve 50,000-line validations at once on a real server while
a thread probes ``/healthz`` and ``/metrics``.

Starts ``pkmcheck serve`` (two worker processes) on a free loopback port, runs the load of
``tests/service/test_concurrency.py`` and prints the wall time, how many uploads were told
to come back (503), and the health check's latency (median, 99th percentile, maximum).

    python benchmarks/bench_service_health.py
"""

from __future__ import annotations

import asyncio
import sys
import tempfile
from pathlib import Path

import numpy as np

# The load and the server are the tests' own: run from anywhere, import them from the
# repository's root.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.service.conftest import start_server, stop_server
from tests.service.test_concurrency import CLIENTS, run_load


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="bench-service-") as tmp:
        server = start_server({"PKMCHECK_MAX_CONCURRENT": "2"}, Path(tmp) / "server.log")
        try:
            results, latencies, _, start = asyncio.run(run_load(server.url))
        finally:
            stop_server(server)
    wall = max(t for _, _, t in results) - start
    refused = sum(r for _, r, _ in results)
    lat = np.array(latencies) * 1e3
    print(f"{CLIENTS} validations of 50,002 motions: {wall:.2f} s wall, {refused} answers 503")
    print(f"/healthz under load ({lat.size} probes): median {np.median(lat):.1f} ms, "
          f"p99 {np.percentile(lat, 99):.1f} ms, max {lat.max():.1f} ms")


if __name__ == "__main__":
    main()

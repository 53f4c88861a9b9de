"""Many simultaneous validations while the health and metrics endpoints keep answering."""

from __future__ import annotations

import asyncio
import json
import threading
import time

import httpx
import numpy as np

from tests.service.conftest import Server

CLIENTS = 12
#: A generous bound on any /healthz answer under this load (a loaded CI machine is slow):
#: a held-up event loop shows as answers waiting for whole batches of validations. The
#: figures themselves are printed by ``benchmarks/bench_service.py``.
HEALTH_LATENCY_S = 2.0


def _program(seed: int, lines: int = 50_000) -> str:
    """A large valid program: random cuts inside the isotropic machine's table."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-150, 150, (lines, 2))
    body = "\n".join(f"G1 X{x:.3f} Y{y:.3f}" for x, y in pts)
    return f"G21 G90 G94\nG0 X0 Y0 Z5\nG1 Z-1 F3000\n{body}\nM30\n"


async def _validate(client: httpx.AsyncClient, body: bytes) -> tuple[dict, int]:
    """Validate, retrying after ``Retry-After`` on 503, as a well-behaved client does."""
    refused = 0
    while True:
        r = await client.post(
            "/v1/validate", content=body, headers={"content-type": "application/json"}
        )
        if r.status_code != 503:
            assert r.status_code == 200, r.text
            return r.json(), refused
        refused += 1
        assert int(r.headers["retry-after"]) >= 1
        await asyncio.sleep(0.2)  # shorter than advised: the test has no time to lose


def _probe(url: str, stop: threading.Event, latencies: list[float],
           answered_at: list[float]) -> None:
    # A thread of its own with a blocking client: what it measures is the server's
    # delay, not the uploads' turn on the test's event loop.
    with httpx.Client(base_url=url, timeout=10) as client:
        while not stop.is_set():
            start = time.perf_counter()
            health = client.get("/healthz")
            answered_at.append(time.perf_counter())
            latencies.append(answered_at[-1] - start)
            assert health.status_code == 200
            assert client.get("/metrics").status_code == 200
            time.sleep(0.02)


async def _timed(client: httpx.AsyncClient, body: bytes) -> tuple[dict, int, float]:
    report, refused = await _validate(client, body)
    return report, refused, time.perf_counter()


async def run_load(url: str) -> tuple[list[tuple[dict, int, float]], list[float], list[float],
                                      float]:
    """Twelve large validations at once while a thread probes /healthz and /metrics: the
    results with the time each ended, the probes' latencies and end times, the start."""
    bodies = [json.dumps({"program": _program(i % 3)}).encode() for i in range(CLIENTS)]
    limits = httpx.Limits(max_connections=CLIENTS)
    latencies: list[float] = []
    answered_at: list[float] = []
    stop = threading.Event()
    prober = threading.Thread(target=_probe, args=(url, stop, latencies, answered_at))
    async with httpx.AsyncClient(base_url=url, timeout=120, limits=limits) as client:
        prober.start()
        start = time.perf_counter()
        try:
            results = await asyncio.gather(*(_timed(client, b) for b in bodies))
        finally:
            stop.set()
            prober.join()
    return results, latencies, answered_at, start


def test_many_simultaneous_validations_while_health_answers(server: Server) -> None:
    results, latencies, answered_at, start = asyncio.run(run_load(server.url))
    reports = [r for r, _, _ in results]
    # Same program, same report, whichever worker process ran it.
    for i, report in enumerate(reports):
        assert report == reports[i % 3]
        assert report["ok"] is True
        assert report["program"]["motions"] == 50_002
    # Two worker processes, twelve clients: the others waited in the queue, none was
    # told to come back.
    assert sum(refused for _, refused, _ in results) == 0
    # the health check kept answering while validations were still running
    last = max(t for _, _, t in results)
    during = [t for t in answered_at if start < t < last]
    assert len(during) >= 10, f"only {len(during)} probes answered in {last - start:.1f} s"
    assert max(latencies) < HEALTH_LATENCY_S, sorted(latencies)[-5:]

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
#: Below this, an answer of /healthz says the event loop was not held up (the
#: validations themselves take about half a second each, 0.6 s of CPU).
HEALTH_LATENCY_S = 0.3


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


def _probe(url: str, stop: threading.Event, latencies: list[float]) -> None:
    # A thread of its own with a blocking client: what it measures is the server's
    # delay, not the uploads' turn on the test's event loop.
    with httpx.Client(base_url=url, timeout=10) as client:
        while not stop.is_set():
            start = time.perf_counter()
            health = client.get("/healthz")
            latencies.append(time.perf_counter() - start)
            assert health.status_code == 200
            assert client.get("/metrics").status_code == 200
            time.sleep(0.02)


async def _run(server: Server) -> tuple[list[tuple[dict, int]], list[float], float]:
    bodies = [json.dumps({"program": _program(i % 3)}).encode() for i in range(CLIENTS)]
    limits = httpx.Limits(max_connections=CLIENTS)
    latencies: list[float] = []
    stop = threading.Event()
    prober = threading.Thread(target=_probe, args=(server.url, stop, latencies))
    async with httpx.AsyncClient(base_url=server.url, timeout=120, limits=limits) as client:
        prober.start()
        start = time.perf_counter()
        try:
            results = await asyncio.gather(*(_validate(client, b) for b in bodies))
        finally:
            elapsed = time.perf_counter() - start
            stop.set()
            prober.join()
    return results, latencies, elapsed


def test_many_simultaneous_validations_while_health_answers(server: Server) -> None:
    results, latencies, elapsed = asyncio.run(_run(server))
    reports = [r for r, _ in results]
    # Same program, same report, whichever worker process ran it.
    for i, report in enumerate(reports):
        assert report == reports[i % 3]
        assert report["ok"] is True
        assert report["program"]["motions"] == 50_002
    # Two worker processes, twelve clients: the others waited in the queue, none was
    # told to come back.
    assert sum(refused for _, refused in results) == 0
    assert len(latencies) >= 10, f"only {len(latencies)} probes in {elapsed:.1f} s"
    assert max(latencies) < HEALTH_LATENCY_S, sorted(latencies)[-5:]

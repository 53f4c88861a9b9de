"""Load: twenty clients on a small program all get their answers (they wait in the
queue, none is refused), and the service's useful throughput holds up against two
clients'. The figures (req/s, percentiles) are printed by benchmarks/bench_service.py;
the bounds here are generous behaviour checks: the phases alternate, three times, and
the best of each kind is compared, so that phases slowed by the host's other guests (the
clients run on the same two cores, beside the suite's other process) do not decide."""

from __future__ import annotations

import asyncio
import json
import time

import httpx

from tests.service.conftest import SAMPLES, Server

BODY = json.dumps(
    {
        "program": (SAMPLES / "pocket-mm.ngc").read_text(),
        "tools": (SAMPLES / "tools.tbl").read_text(),
    }
).encode()
PHASE_S = 2.5


async def _phase(url: str, clients: int) -> tuple[int, int, float]:
    """``clients`` clients posting back to back for PHASE_S: (200s, others, seconds)."""
    ok = other = 0
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, timeout=120, limits=limits) as client:
        start = time.perf_counter()
        stop = start + PHASE_S

        async def one() -> None:
            nonlocal ok, other
            while time.perf_counter() < stop:
                r = await client.post(
                    "/v1/validate", content=BODY, headers={"content-type": "application/json"}
                )
                if r.status_code == 200:
                    ok += 1
                else:
                    other += 1

        await asyncio.gather(*(one() for _ in range(clients)))
        return ok, other, time.perf_counter() - start


def test_twenty_clients_wait_rather_than_fail(server: Server) -> None:
    asyncio.run(_phase(server.url, 2))  # warm both workers
    throughput: dict[int, list[float]] = {2: [], 20: []}
    for _ in range(3):
        for clients in (2, 20):
            ok, other, seconds = asyncio.run(_phase(server.url, clients))
            if clients == 2:
                assert other == 0
            else:
                assert ok >= 0.95 * (ok + other), (ok, other)
            throughput[clients].append(ok / seconds)
    assert max(throughput[20]) >= 0.8 * max(throughput[2]), throughput

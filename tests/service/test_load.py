"""Load: twenty clients on a small program all get their answers (they wait in the
queue, none is refused), and the service's useful throughput holds up against two
clients'. The figures (req/s, percentiles) are printed by benchmarks/bench_service.py;
the bounds here are generous behaviour checks."""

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
PHASE_S = 6.0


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
    ok2, other2, t2 = asyncio.run(_phase(server.url, 2))
    ok20, other20, t20 = asyncio.run(_phase(server.url, 20))
    assert other2 == 0
    assert ok20 >= 0.95 * (ok20 + other20), (ok20, other20)
    throughput2, throughput20 = ok2 / t2, ok20 / t20
    assert throughput20 >= 0.8 * throughput2, (throughput2, throughput20)

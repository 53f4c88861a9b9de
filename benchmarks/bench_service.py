"""The service under load: ``POST /v1/validate`` of the 28-line ``samples/pocket-mm.ngc``.

Starts ``pkmcheck serve`` on a free loopback port (two worker processes unless told),
then for each number of clients posts the sample back to back for ``--seconds`` and
prints requests/s (200s only), the share of other answers, p50/p95/p99 latency and the
peak resident memory of the server's process tree (from /proc). Also the in-process
time of the same validation, so that the service's own overhead can be read off.

    python benchmarks/bench_service.py [--clients 1,2,8,20] [--seconds 8] [--workers 2]

Targets: one client p50 ≤ 10 ms; 8 clients ≥ 150 validations/s (on 2 cores).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
SAMPLES = REPO / "samples"


def tree_rss(pid: int) -> int:
    """Resident bytes of ``pid`` and its descendants."""
    kids: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            status = (entry / "status").read_text()
        except OSError:
            continue
        kids.setdefault(ppid, []).append(int(entry.name))
        for line in status.splitlines():
            if line.startswith("VmRSS:"):
                rss[int(entry.name)] = int(line.split()[1]) * 1024
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        total += rss.get(p, 0)
        todo.extend(kids.get(p, []))
    return total


async def phase(url: str, body: bytes, clients: int, seconds: float) -> dict[str, float]:
    latencies: list[float] = []
    others = 0
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, timeout=120, limits=limits) as client:
        start = time.perf_counter()
        stop = start + seconds

        async def one() -> None:
            nonlocal others
            while time.perf_counter() < stop:
                t = time.perf_counter()
                r = await client.post(
                    "/v1/validate", content=body, headers={"content-type": "application/json"}
                )
                if r.status_code == 200:
                    latencies.append(time.perf_counter() - t)
                else:
                    others += 1

        await asyncio.gather(*(one() for _ in range(clients)))
        elapsed = time.perf_counter() - start
    q = statistics.quantiles(latencies, n=100) if len(latencies) > 1 else [0.0] * 99
    return {
        "rps": len(latencies) / elapsed,
        "other": others / max(1, others + len(latencies)),
        "p50": statistics.median(latencies) if latencies else 0.0,
        "p95": q[94],
        "p99": q[98],
    }


def in_process_ms(program: str, tools: str) -> float:
    from pkmcheck.gcode import parse_tool_table
    from pkmcheck.kinematics import preset
    from pkmcheck.pipeline import check_program

    machine = preset("isotropic")
    table = parse_tool_table(tools, name="tools")
    check_program(program, machine, tools=table)
    times = []
    for _ in range(30):
        t = time.perf_counter()
        check_program(program, machine, tools=table).report.to_json()
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", default="1,2,8,20")
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    program = (SAMPLES / "pocket-mm.ngc").read_text()
    tools = (SAMPLES / "tools.tbl").read_text()
    body = json.dumps({"program": program, "tools": tools}).encode()

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {k: v for k, v in os.environ.items() if not k.startswith("PKMCHECK_")}
    env.update({"PKMCHECK_MAX_CONCURRENT": str(args.workers), "PKMCHECK_LOG_LEVEL": "warning"})
    server = subprocess.Popen(
        [sys.executable, "-m", "pkmcheck.cli", "serve", "--port", str(port)], env=env, cwd=REPO
    )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{url}/readyz", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            time.sleep(0.2)
        asyncio.run(phase(url, body, args.workers, 2.0))  # warm every worker
        print(f"in process (check_program + JSON): {in_process_ms(program, tools):.1f} ms")
        print(f"{'clients':>7} {'req/s':>8} {'non-200':>8} {'p50 ms':>8} {'p95 ms':>8} "
              f"{'p99 ms':>8} {'peak MiB':>9}")
        for clients in (int(c) for c in args.clients.split(",")):
            peak = [tree_rss(server.pid)]
            stop = threading.Event()

            def sample(stop: threading.Event = stop, peak: list[int] = peak) -> None:
                while not stop.is_set():
                    peak[0] = max(peak[0], tree_rss(server.pid))
                    time.sleep(0.1)

            sampler = threading.Thread(target=sample)
            sampler.start()
            res = asyncio.run(phase(url, body, clients, args.seconds))
            stop.set()
            sampler.join()
            print(f"{clients:>7} {res['rps']:>8.1f} {res['other']:>8.1%} {res['p50'] * 1e3:>8.1f} "
                  f"{res['p95'] * 1e3:>8.1f} {res['p99'] * 1e3:>8.1f} {peak[0] / 2**20:>9.0f}")
    finally:
        server.terminate()
        server.wait(timeout=30)


if __name__ == "__main__":
    main()

"""The service under load: ``POST /v1/validate`` of the 28-line ``samples/pocket-mm.ngc``.

Starts ``pkmcheck serve`` on a free loopback port (two worker processes unless told),
then for each number of clients posts the sample back to back for ``--seconds`` and
prints requests/s (200s only), the share of other answers, p50/p95/p99 latency, the
server's CPU time per request (its process tree, from /proc) and the peak resident
memory of that tree, then the clients' own CPU time per request (they share the cores).
Also the in-process time of the same validation, so that the service's own overhead can
be read off. Each row ends with its target and whether it is met, in one run.

    python benchmarks/bench_service.py [--clients 1,2,8,20] [--seconds 8] [--workers 2]
                                       [--inline-max-bytes N] [--client raw|httpx]

The load generator is a few lines of asyncio streams (``--client raw``, the default) or
httpx (``--client httpx``); it runs on the same cores as the server, and httpx costs ten
times more CPU a request. ``steal`` is the share of the machine's CPU time the
hypervisor gave to other guests meanwhile (``/proc/stat``): on a busy host the cores run
that much slower.

``--inline-max-bytes`` sets ``PKMCHECK_INLINE_MAX_BYTES`` (0: every validation in a
worker process), to compare the service with and without its in-process path.

Targets: in process ≤ 5 ms; one client p50 ≤ 10 ms; 8 clients ≥ 150 validations/s (on
2 cores); 20 clients: no 503 and at least 80 % of two clients' throughput.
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
TICK_S = 1.0 / os.sysconf("SC_CLK_TCK")

#: Targets: (row, text, test on the row's figures).
IN_PROCESS_TARGET_MS = 5.0
P50_TARGET_MS = 10.0
RPS_8_TARGET = 150.0
RPS_20_SHARE_OF_2 = 0.8


def tree_usage(pid: int) -> tuple[int, float]:
    """Resident bytes and CPU seconds (user + system) of ``pid`` and its descendants."""
    kids: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    cpu: dict[int, float] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            status = (entry / "status").read_text()
        except OSError:
            continue
        child = int(entry.name)
        kids.setdefault(int(fields[1]), []).append(child)
        # utime and stime: fields 14 and 15 of /proc/PID/stat, counted after the ')'.
        cpu[child] = (int(fields[11]) + int(fields[12])) * TICK_S
        for line in status.splitlines():
            if line.startswith("VmRSS:"):
                rss[child] = int(line.split()[1]) * 1024
    total_rss, total_cpu, todo = 0, 0.0, [pid]
    while todo:
        p = todo.pop()
        total_rss += rss.get(p, 0)
        total_cpu += cpu.get(p, 0.0)
        todo.extend(kids.get(p, []))
    return total_rss, total_cpu


def _summary(latencies: list[float], others: int, elapsed: float) -> dict[str, float]:
    q = statistics.quantiles(latencies, n=100) if len(latencies) > 1 else [0.0] * 99
    return {
        "ok": len(latencies),
        "rps": len(latencies) / elapsed,
        "others": others,
        "other": others / max(1, others + len(latencies)),
        "p50": statistics.median(latencies) if latencies else 0.0,
        "p95": q[94],
        "p99": q[98],
    }


def cpu_ticks() -> tuple[int, int] | None:
    """The machine's CPU time so far, all of it and the part the hypervisor gave to
    other guests (``steal``), in clock ticks (Linux ``/proc/stat``; ``None`` elsewhere)."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]
    except OSError:
        return None
    ticks = [int(f) for f in fields[:8]]
    return sum(ticks), ticks[7]


def steal_share(before: tuple[int, int] | None, after: tuple[int, int] | None) -> str:
    """The share of all CPU time (idle included) stolen between two :func:`cpu_ticks`
    readings, as text. On a virtual machine whose host is busy, a core that wants to run
    gets that much less; with a core idle (one client, a start-up) the share understates
    what the busy core lost."""
    if before is None or after is None or after[0] <= before[0]:
        return "-"
    return f"{(after[1] - before[1]) / (after[0] - before[0]):.0%}"


async def raw_phase(url: str, body: bytes, clients: int, seconds: float) -> dict[str, float]:
    """:func:`phase` with a load generator of a few lines of asyncio streams instead of
    httpx: one kept-alive HTTP/1.1 connection per client, the answer read by its
    ``Content-Length`` (a connection the server closes, as after a 503 of a full queue,
    is opened again). The client runs on the server's cores: httpx spends about 1 ms of
    CPU per request here, this a tenth of that, so the figures are the service's."""
    host, port = url.removeprefix("http://").split(":")
    head = (
        f"POST /v1/validate HTTP/1.1\r\nHost: {host}:{port}\r\n"
        f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n"
    ).encode()
    request = head + body
    latencies: list[float] = []
    others = 0
    stop = time.perf_counter() + seconds

    async def exchange(
        reader: asyncio.StreamReader, writer: asyncio.StreamWriter
    ) -> tuple[bool, bool]:
        """One request and its answer: whether it was a 200, and whether the server
        keeps the connection (a 503 of a full queue comes with ``Connection: close``)."""
        writer.write(request)
        answer = await reader.readuntil(b"\r\n\r\n")
        size, keep = None, True
        for line in answer.split(b"\r\n")[1:]:
            name, _, value = line.partition(b":")
            if name.strip().lower() == b"content-length":
                size = int(value)
            elif name.strip().lower() == b"connection" and value.strip().lower() == b"close":
                keep = False
        if size is None:
            raise RuntimeError(f"an answer without Content-Length: {answer[:200]!r}")
        await reader.readexactly(size)
        return answer.startswith(b"HTTP/1.1 200 "), keep

    async def one() -> None:
        nonlocal others
        connection: tuple[asyncio.StreamReader, asyncio.StreamWriter] | None = None
        try:
            while time.perf_counter() < stop:
                if connection is None:
                    connection = await asyncio.open_connection(host, int(port))
                t = time.perf_counter()
                try:
                    ok, keep = await exchange(*connection)
                except (asyncio.IncompleteReadError, ConnectionError):
                    ok, keep = False, False  # closed under us: counted, and reconnect
                if ok:
                    latencies.append(time.perf_counter() - t)
                else:
                    others += 1
                if not keep:
                    connection[1].close()
                    connection = None
        finally:
            if connection is not None:
                connection[1].close()

    start = time.perf_counter()
    await asyncio.gather(*(one() for _ in range(clients)))
    return _summary(latencies, others, time.perf_counter() - start)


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
    return _summary(latencies, others, elapsed)


def in_process_ms(program: str, tools: str) -> tuple[float, float]:
    """Median wall and CPU time of check_program + the report's JSON, ms."""
    from pkmcheck.gcode import parse_tool_table
    from pkmcheck.kinematics import preset
    from pkmcheck.pipeline import check_program

    machine = preset("isotropic")
    table = parse_tool_table(tools, name="tools")
    check_program(program, machine, tools=table)
    wall, cpu = [], []
    for _ in range(30):
        t, c = time.perf_counter(), time.process_time()
        check_program(program, machine, tools=table).report.to_json()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return statistics.median(wall) * 1e3, statistics.median(cpu) * 1e3


def verdict(met: bool) -> str:
    return "met" if met else "NOT met"


def target_of(clients: int, res: dict[str, float], rows: dict[int, dict[str, float]]) -> str:
    """The target of a row and whether it is met ('' for a row without one)."""
    if clients == 1:
        return f"p50 ≤ {P50_TARGET_MS:g} ms: {verdict(res['p50'] * 1e3 <= P50_TARGET_MS)}"
    if clients == 8:
        return f"≥ {RPS_8_TARGET:g}/s: {verdict(res['rps'] >= RPS_8_TARGET)}"
    if clients == 20 and 2 in rows:
        share = res["rps"] / rows[2]["rps"] if rows[2]["rps"] else 0.0
        met = res["others"] == 0 and share >= RPS_20_SHARE_OF_2
        return f"no 503, ≥ 80 % of 2 clients' ({share:.0%}): {verdict(met)}"
    return ""


def start_server(port: int, workers: int, inline_max_bytes: int | None) -> subprocess.Popen[bytes]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PKMCHECK_")}
    env.update({"PKMCHECK_MAX_CONCURRENT": str(workers), "PKMCHECK_LOG_LEVEL": "warning"})
    if inline_max_bytes is not None:
        env["PKMCHECK_INLINE_MAX_BYTES"] = str(inline_max_bytes)
    server = subprocess.Popen(
        [sys.executable, "-m", "pkmcheck.cli", "serve", "--port", str(port)], env=env, cwd=REPO
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/readyz", timeout=2).status_code == 200:
                return server
        except httpx.TransportError:
            pass
        time.sleep(0.2)
    server.kill()
    raise SystemExit("the server did not become ready")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", default="1,2,8,20")
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--inline-max-bytes", type=int, default=None)
    ap.add_argument("--client", choices=("raw", "httpx"), default="raw",
                    help="the load generator: asyncio streams (default) or httpx")
    args = ap.parse_args()
    load = raw_phase if args.client == "raw" else phase
    program = (SAMPLES / "pocket-mm.ngc").read_text()
    tools = (SAMPLES / "tools.tbl").read_text()
    body = json.dumps({"program": program, "tools": tools}).encode()

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = start_server(port, args.workers, args.inline_max_bytes)
    url = f"http://127.0.0.1:{port}"
    try:
        asyncio.run(load(url, body, args.workers, 2.0))  # warm every worker
        wall, cpu = in_process_ms(program, tools)
        print(f"in process (check_program + JSON): {wall:.1f} ms wall, {cpu:.1f} ms CPU   "
              f"target ≤ {IN_PROCESS_TARGET_MS:g} ms: {verdict(wall <= IN_PROCESS_TARGET_MS)}")
        print(f"{'clients':>7} {'req/s':>8} {'non-200':>8} {'p50 ms':>8} {'p95 ms':>8} "
              f"{'p99 ms':>8} {'CPU ms/req':>10} {'peak MiB':>9} {'steal':>6}  target")
        rows: dict[int, dict[str, float]] = {}
        client_cpu, client_requests = 0.0, 0
        for clients in (int(c) for c in args.clients.split(",")):
            peak = [tree_usage(server.pid)[0]]
            stop = threading.Event()

            def sample(stop: threading.Event = stop, peak: list[int] = peak) -> None:
                while not stop.is_set():
                    peak[0] = max(peak[0], tree_usage(server.pid)[0])
                    time.sleep(0.1)

            sampler = threading.Thread(target=sample)
            sampler.start()
            cpu_before, client_before = tree_usage(server.pid)[1], time.process_time()
            steal_before = cpu_ticks()
            res = asyncio.run(load(url, body, clients, args.seconds))
            steal = steal_share(steal_before, cpu_ticks())
            cpu_per_req = (tree_usage(server.pid)[1] - cpu_before) / max(1, res["ok"])
            client_cpu += time.process_time() - client_before
            client_requests += res["ok"] + res["others"]
            stop.set()
            sampler.join()
            rows[clients] = res
            print(f"{clients:>7} {res['rps']:>8.1f} {res['other']:>8.1%} {res['p50'] * 1e3:>8.1f} "
                  f"{res['p95'] * 1e3:>8.1f} {res['p99'] * 1e3:>8.1f} {cpu_per_req * 1e3:>10.1f} "
                  f"{peak[0] / 2**20:>9.0f} {steal:>6}  {target_of(clients, res, rows)}")
        # The clients share the machine's cores with the server: what they cost is what
        # the server could not use.
        print(f"the clients' own CPU time: {client_cpu / max(1, client_requests) * 1e3:.1f} ms "
              "a request")
    finally:
        server.terminate()
        server.wait(timeout=30)


if __name__ == "__main__":
    main()

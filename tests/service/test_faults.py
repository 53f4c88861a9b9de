"""Faults against a real server: workers that die (idle or mid-request), clients that
leave, connections that trickle, SIGTERM, a setting that holds no key."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx

from tests.service.conftest import (
    BODY_TIMEOUT_S,
    HEADER_TIMEOUT_S,
    REPO,
    Server,
    start_server,
    stop_server,
)
from tests.service.test_errors import SLOW_PROGRAM, _children, _wait_ready, problem


def _metric(text: str, name: str, **labels: str) -> float:
    want = ",".join(f'{k}="{v}"' for k, v in sorted(labels.items()))
    for line in text.splitlines():
        if line.startswith(name) and not line.startswith("#"):
            series, _, value = line.rpartition(" ")
            found = series[series.find("{") + 1 : series.rfind("}")] if "{" in series else ""
            if ",".join(sorted(found.split(","))) == want or found == want:
                return float(value)
    return 0.0


def _wait_busy(client: httpx.Client, deadline_s: float = 20.0) -> None:
    deadline = time.monotonic() + deadline_s
    while client.get("/readyz").json()["busy"] == 0:
        assert time.monotonic() < deadline, "the slow job never started"
        time.sleep(0.02)


def test_worker_killed_while_idle_is_replaced(server: Server) -> None:
    with server.client() as client:
        _wait_ready(client)
        victim = min(_children(server.process.pid))
        os.kill(victim, signal.SIGKILL)
        time.sleep(0.2)
        # /readyz looks at the processes: it says so at once, then the replacement is up
        assert client.get("/readyz").status_code == 503
        ready = _wait_ready(client)
        after = client.post("/v1/validate", json={"program": "G0 X1\nM2\n"})
    assert ready["status"] == "ready"
    assert after.status_code == 200 and after.json()["ok"] is True
    assert victim not in _children(server.process.pid)
    assert "died while idle" in server.log.read_text()


def test_worker_killed_mid_request_is_503_with_retry_after(server: Server) -> None:
    answer: dict[str, httpx.Response] = {}

    def slow() -> None:
        with server.client() as client:
            answer["r"] = client.post("/v1/validate", json={"program": SLOW_PROGRAM})

    with server.client() as client:
        _wait_ready(client)
        thread = threading.Thread(target=slow)
        thread.start()
        _wait_busy(client)
        for pid in _children(server.process.pid):
            os.kill(pid, signal.SIGKILL)
        thread.join(timeout=30)
        _wait_ready(client)
    body = problem(answer["r"], 503)
    assert body["type"] == "urn:pkmcheck:problem:worker-lost"
    assert int(answer["r"].headers["retry-after"]) >= 1
    assert "died during a request" in server.log.read_text()


def test_client_that_leaves_stops_its_job(server: Server) -> None:
    with server.client() as client:
        _wait_ready(client)
        before = client.get("/metrics").text
        workers = _children(server.process.pid)
        try:
            with server.client(timeout=1.0) as impatient:
                impatient.post("/v1/validate", json={"program": SLOW_PROGRAM})
        except httpx.TimeoutException:
            pass
        # the job's process is killed at once and replaced
        deadline = time.monotonic() + 5.0
        while _children(server.process.pid) >= workers and time.monotonic() < deadline:
            time.sleep(0.05)
        replaced = workers - _children(server.process.pid)
        _wait_ready(client)
        after = client.get("/metrics").text
    assert len(replaced) == 1
    gone = 'pkmcheck_jobs_rejected_total{reason="client_gone"}'
    assert _metric(after, gone.split("{")[0], reason="client_gone") == (
        _metric(before, gone.split("{")[0], reason="client_gone") + 1
    )
    route = {"route": "/v1/validate", "method": "POST"}
    name = "pkmcheck_http_requests_total"
    assert _metric(after, name, status="499", **route) == _metric(
        before, name, status="499", **route
    ) + 1
    assert _metric(after, name, status="400", **route) == _metric(
        before, name, status="400", **route
    )


def test_trickled_headers_are_cut_and_a_slow_body_is_408(limited: Server) -> None:
    with socket.create_connection(("127.0.0.1", limited.port), timeout=10) as sock:
        start = time.monotonic()
        closed_after = None
        try:
            for byte in b"POST /v1/validate HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: 1234567890":
                sock.sendall(bytes([byte]))
                time.sleep(0.2)
        except OSError:
            closed_after = time.monotonic() - start
        if closed_after is None:
            closed_after = time.monotonic() - start if sock.recv(1) == b"" else None
    assert closed_after is not None and closed_after < HEADER_TIMEOUT_S + 2.0

    with socket.create_connection(("127.0.0.1", limited.port), timeout=10) as sock:
        sock.sendall(
            b"POST /v1/validate HTTP/1.1\r\nHost: 127.0.0.1\r\nX-API-Key: key-one\r\n"
            b"Content-Type: application/json\r\nContent-Length: 1000\r\n\r\n{"
        )
        start = time.monotonic()
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = sock.recv(4096)
            if not chunk:
                break
            data += chunk
        elapsed = time.monotonic() - start
    assert data.startswith(b"HTTP/1.1 408"), data[:200]
    assert BODY_TIMEOUT_S - 0.5 < elapsed < BODY_TIMEOUT_S + 3.0


def test_sigterm_finishes_quickly(tmp_path: Path) -> None:
    srv = start_server(
        {"PKMCHECK_MAX_CONCURRENT": "1", "PKMCHECK_SHUTDOWN_TIMEOUT_S": "1"},
        tmp_path / "server.log",
    )
    outcome: list[object] = []

    def post() -> None:
        try:
            outcome.append(
                httpx.post(f"{srv.url}/v1/validate", json={"program": SLOW_PROGRAM}, timeout=60)
            )
        except httpx.TransportError as exc:
            outcome.append(exc)

    client_thread = threading.Thread(target=post, daemon=True)
    try:
        client_thread.start()
        with srv.client() as client:
            _wait_busy(client)
        workers = _children(srv.process.pid)
        start = time.monotonic()
        srv.process.send_signal(signal.SIGTERM)
        srv.process.wait(timeout=30)
        elapsed = time.monotonic() - start
    finally:
        if srv.process.poll() is None:
            stop_server(srv)
    assert elapsed < 6.0, f"{elapsed:.1f} s"
    # the request in flight is answered 503 with Retry-After before the shutdown timeout
    # would cut it (it was cut without an answer)
    client_thread.join(timeout=10)
    assert len(outcome) == 1
    answer = outcome[0]
    assert isinstance(answer, httpx.Response), answer
    body = problem(answer, 503)
    assert body["type"] == "urn:pkmcheck:problem:shutting-down"
    assert int(answer.headers["retry-after"]) >= 1
    # logged as a shutdown, not as a worker that died or failed to start
    log = srv.log.read_text()
    assert "died during a request" not in log and "failed to start" not in log, log
    for pid in workers:
        assert not Path(f"/proc/{pid}").exists() or ") Z " in Path(f"/proc/{pid}/stat").read_text()


def test_api_keys_setting_with_no_key_refuses_to_start() -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PKMCHECK_")}
    env["PKMCHECK_API_KEYS"] = " , "
    proc = subprocess.run(
        [sys.executable, "-m", "pkmcheck.cli", "serve", "--port", "0"],
        env=env, cwd=REPO, capture_output=True, text=True, timeout=60, check=False,
    )
    assert proc.returncode == 2
    assert re.fullmatch(
        r"pkmcheck: error: option 'PKMCHECK_API_KEYS': holds no key; unset it to run "
        r"without authentication\n",
        proc.stderr,
    ), proc.stderr

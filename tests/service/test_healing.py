"""A pool that heals: worker processes killed while they start are started again, and
``/healthz`` fails only when the pool cannot recover."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

from tests.service.conftest import start_server, stop_server
from tests.service.test_errors import _children, _wait_ready


def _new_child(pid: int, known: set[int], deadline_s: float = 10.0) -> int:
    """The pid of a worker process of ``pid`` started after ``known`` were."""
    deadline = time.monotonic() + deadline_s
    while time.monotonic() < deadline:
        fresh = _children(pid) - known
        if fresh:
            return min(fresh)
        time.sleep(0.01)
    raise AssertionError("no worker process was started")


def test_workers_killed_while_starting_are_replaced(tmp_path: Path) -> None:
    # One worker: two replacements killed in their start-up used to leave none, for good.
    srv = start_server({"PKMCHECK_MAX_CONCURRENT": "1", "PKMCHECK_WORKER_RESTART_BACKOFF_S": "0.1"},
                       tmp_path / "server.log")
    try:
        with srv.client() as client:
            known = _children(srv.process.pid)
            victim = min(known)
            for _ in range(4):
                os.kill(victim, signal.SIGKILL)
                known.add(victim)
                # the replacement is importing the library (about 1 s): kill it 0.3 s in
                victim = _new_child(srv.process.pid, known)
                time.sleep(0.3)
            os.kill(victim, signal.SIGKILL)
            starting = client.get("/readyz")
            ready = _wait_ready(client, deadline_s=60.0)
            health = client.get("/healthz")
            after = client.post("/v1/validate", json={"program": "G0 X1\nM2\n"})
    finally:
        stop_server(srv)
    assert starting.status_code == 503
    assert starting.json()["status"] == "starting"
    assert ready["ready"] == 1 and ready["starting"] == 0
    assert health.status_code == 200
    assert after.status_code == 200 and after.json()["ok"] is True
    log = srv.log.read_text()
    assert log.count("failed to start") >= 4, log
    assert "starting another" in log


def test_healthz_fails_while_no_worker_can_start_then_recovers(tmp_path: Path) -> None:
    srv = start_server(
        {
            "PKMCHECK_MAX_CONCURRENT": "1",
            "PKMCHECK_WORKER_RESTART_BACKOFF_S": "0.1",
            "PKMCHECK_WORKER_START_ATTEMPTS": "3",
        },
        tmp_path / "server.log",
    )
    try:
        with srv.client() as client:
            assert client.get("/healthz").status_code == 200
            known: set[int] = set()
            failing = None
            deadline = time.monotonic() + 30.0
            # every process killed as soon as it appears: as the OOM killer would
            while failing is None and time.monotonic() < deadline:
                for pid in _children(srv.process.pid) - known:
                    os.kill(pid, signal.SIGKILL)
                    known.add(pid)
                r = client.get("/healthz")
                if r.status_code != 200:
                    failing = r
                time.sleep(0.01)
            assert failing is not None, "/healthz never failed"
            # left alone, the pool starts a process again (the back-off is at most 30 s)
            ready = _wait_ready(client, deadline_s=60.0)
            healthy = client.get("/healthz")
            after = client.post("/v1/validate", json={"program": "G0 X1\nM2\n"})
    finally:
        stop_server(srv)
    assert failing.status_code == 503
    body = failing.json()
    assert body["status"] == "failing"
    assert "PKMCHECK_WORKER_START_ATTEMPTS" in body["detail"]
    assert len(known) >= 3
    assert ready["ready"] == 1 and ready["start_failures"] == 0
    assert healthy.status_code == 200 and healthy.json() == {
        "status": "ok", "version": healthy.json()["version"]}
    assert after.status_code == 200 and after.json()["ok"] is True

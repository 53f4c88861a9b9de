"""Real servers for the API tests: ``pkmcheck serve`` in a subprocess on a free loopback port.

Every test talks HTTP to a running uvicorn, never to the app in-process: what is tested
is what a CAM tool would meet (the worker processes, the body-size middleware, the
timeouts). Two servers are shared by the whole session:

- ``server``: the default settings (no API key), two worker processes of two
  validation threads each, small validations in the server process when it is idle;
- ``guarded``: API keys, a 4 KiB upload limit, one worker process and a 1.5 s timeout,
  for the 401, 413, 503 and 504 answers, with ``PKMCHECK_MACHINES_DIR`` holding
  ``samples/wide-limits.json``;
- ``limited``: API keys and small budgets (motions, trajectory points, worker memory,
  header and body deadlines, an allowed foreign origin), two worker processes and the
  default timeout, for the limits at their boundaries and the generated requests.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "samples"
API_KEYS = ("key-one", "key-two")
#: ``PKMCHECK_INLINE_MAX_BYTES`` of the ``server``.
INLINE_MAX_BYTES = 16 * 1024
UPLOAD_LIMIT = 4096
GUARDED_TIMEOUT_S = 1.5


def free_port() -> int:
    """A port nobody listens on now (loopback only)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


@dataclass
class Server:
    """A running ``pkmcheck serve`` and how to reach it."""

    url: str
    port: int
    process: subprocess.Popen[bytes]
    log: Path

    def client(self, **kwargs: object) -> httpx.Client:
        """An httpx client on this server (30 s timeout unless told)."""
        kwargs.setdefault("timeout", 30.0)
        return httpx.Client(base_url=self.url, **kwargs)  # type: ignore[arg-type]


def start_server(env: Mapping[str, str], log: Path) -> Server:
    """Start ``pkmcheck serve`` with ``env`` added and wait until ``/readyz`` says ready."""
    port = free_port()
    full_env = {k: v for k, v in os.environ.items() if not k.startswith("PKMCHECK_")}
    full_env.update(env)
    full_env.setdefault("PKMCHECK_LOG_LEVEL", "warning")
    # each server's own batch store (the default, in the system's temporary folder,
    # would be shared by the servers of a session), one worker process for batches
    full_env.setdefault("PKMCHECK_BATCH_STORE", str(log.with_suffix(".batches.sqlite3")))
    full_env.setdefault("PKMCHECK_BATCH_WORKERS", "1")
    out = log.open("wb")
    process = subprocess.Popen(
        [sys.executable, "-m", "pkmcheck.cli", "serve", "--port", str(port)],
        env=full_env,
        stdout=out,
        stderr=subprocess.STDOUT,
        cwd=REPO,
    )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"the server exited: {log.read_text()}")
        try:
            if httpx.get(f"{url}/readyz", timeout=2).status_code == 200:
                return Server(url, port, process, log)
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    process.kill()
    raise RuntimeError(f"the server did not become ready: {log.read_text()}")


def stop_server(server: Server) -> None:
    """Stop the server and its worker processes."""
    server.process.terminate()
    try:
        server.process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        server.process.kill()
        server.process.wait()


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The service with its default settings but two worker processes of two validation
    threads each, and small validations in the server process."""
    log = tmp_path_factory.mktemp("server") / "server.log"
    env = {
        "PKMCHECK_MAX_CONCURRENT": "2",
        "PKMCHECK_VALIDATION_THREADS": "2",
        "PKMCHECK_INLINE_MAX_BYTES": str(INLINE_MAX_BYTES),
    }
    srv = start_server(env, log)
    yield srv
    stop_server(srv)


@pytest.fixture(scope="session")
def guarded(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The service with API keys, tight limits, one worker and a machines folder."""
    root = tmp_path_factory.mktemp("guarded")
    machines = root / "machines"
    machines.mkdir()
    shutil.copy(SAMPLES / "wide-limits.json", machines / "wide-limits.json")
    env = {
        "PKMCHECK_API_KEYS": ",".join(API_KEYS),
        "PKMCHECK_MAX_UPLOAD_BYTES": str(UPLOAD_LIMIT),
        "PKMCHECK_MAX_CONCURRENT": "1",
        "PKMCHECK_REQUEST_TIMEOUT_S": str(GUARDED_TIMEOUT_S),
        "PKMCHECK_MACHINES_DIR": str(machines),
        "PKMCHECK_RETRY_AFTER_S": "3",
        # No queue: a second simultaneous computation gets 503 at once.
        "PKMCHECK_QUEUE_SIZE": "0",
    }
    srv = start_server(env, root / "server.log")
    yield srv
    stop_server(srv)


#: Budgets of the ``limited`` server.
MAX_MOTIONS = 1000
#: the bound of a report (validated in chunks of CHUNK_MOTIONS), far above MAX_MOTIONS
MAX_REPORT_MOTIONS = 5000
CHUNK_MOTIONS = 300
MAX_VIOLATIONS = 500
MAX_LINES = 5000
MAX_TRAJECTORY_POINTS = 500
WORKER_MEMORY_MB = 1024
HEADER_TIMEOUT_S = 1.0
BODY_TIMEOUT_S = 2.0
ALLOWED_ORIGIN = "https://cam.example"


@pytest.fixture(scope="session")
def limited(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The service with API keys and small budgets (see the module docstring)."""
    root = tmp_path_factory.mktemp("limited")
    env = {
        "PKMCHECK_API_KEYS": ",".join(API_KEYS),
        "PKMCHECK_MAX_CONCURRENT": "2",
        "PKMCHECK_QUEUE_SIZE": "64",
        "PKMCHECK_MAX_MOTIONS": str(MAX_MOTIONS),
        "PKMCHECK_MAX_REPORT_MOTIONS": str(MAX_REPORT_MOTIONS),
        "PKMCHECK_CHUNK_MOTIONS": str(CHUNK_MOTIONS),
        "PKMCHECK_MAX_VIOLATIONS": str(MAX_VIOLATIONS),
        "PKMCHECK_MAX_LINES": str(MAX_LINES),
        "PKMCHECK_MAX_TRAJECTORY_POINTS": str(MAX_TRAJECTORY_POINTS),
        "PKMCHECK_WORKER_MEMORY_MB": str(WORKER_MEMORY_MB),
        "PKMCHECK_HEADER_TIMEOUT_S": str(HEADER_TIMEOUT_S),
        "PKMCHECK_BODY_TIMEOUT_S": str(BODY_TIMEOUT_S),
        "PKMCHECK_ALLOWED_ORIGINS": ALLOWED_ORIGIN,
        "PKMCHECK_LOG_LEVEL": "info",
    }
    srv = start_server(env, root / "server.log")
    yield srv
    stop_server(srv)


def auth(key: str = API_KEYS[0]) -> dict[str, str]:
    """Headers carrying an API key of the guarded server."""
    return {"Authorization": f"Bearer {key}"}

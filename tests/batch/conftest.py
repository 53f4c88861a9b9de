"""A real Dask cluster on loopback for the batch tests: ``dask scheduler`` and two ``dask
worker`` processes (one thread each, under their nannies), started as separate processes
as an operator starts them (docs/batch.md), on ports the system picks, torn down after
the tests."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DASK = str(Path(sys.executable).with_name("dask"))


def _stop(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGINT)  # the nanny stops its worker on SIGINT
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@pytest.fixture(scope="session")
def scheduler(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The address of a scheduler with two workers joined."""
    folder = tmp_path_factory.mktemp("dask")
    info = folder / "scheduler.json"
    env = dict(os.environ)
    # as docs/batch.md starts a scheduler: a task whose worker dies is the batch's to retry
    env["DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES"] = "0"
    # the workers import the tests' task functions (tests.batch.crash) by name
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    common = ["--no-dashboard", "--scheduler-file", str(info)]
    processes = [subprocess.Popen(
        [DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", *common],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=folder,
    )]
    try:
        deadline = time.monotonic() + 30
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        for _ in range(2):
            processes.append(subprocess.Popen(
                [DASK, "worker", "--host", "127.0.0.1", "--nthreads", "1", *common],
                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=folder,
            ))
        yield address
    finally:
        for process in reversed(processes):
            _stop(process)

"""The worker pool on its own, with real processes: the memory limit, the queue's order
and deadline, cancellation."""

from __future__ import annotations

import asyncio
import gc
import os
import time
from typing import Any

import numpy as np
import pytest

from pkmcheck_service import jobs
from pkmcheck_service.catalog import MachineCatalog
from pkmcheck_service.pool import WorkerPool
from pkmcheck_service.problems import BusyError, MemoryLimitError


def allocate(mib: int) -> int:
    """Touch ``mib`` MiB (in a worker process)."""
    return int(np.ones(mib * 2**20 // 8).sum())


def sleep(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def collector_counts() -> tuple[int, int]:
    """Objects the cyclic collector no longer walks, and those it still tracks (in a
    worker process)."""
    return gc.get_freeze_count(), len(gc.get_objects())


def test_a_worker_freezes_what_its_warm_up_allocated_and_still_validates() -> None:
    """The service's initializer ends by freezing the imports, zones and warm-up objects
    (a full collection would otherwise walk them all); validations run as before."""
    body = (
        b'{"program": "G0 X0 Y0\\nG1 X50 F600\\nG2 X0 Y0 I-25 J0\\nM2\\n"}'
    )

    async def run() -> tuple[tuple[int, int], bytes]:
        config = {"machines": MachineCatalog().worker_config(), "limits": {}}
        pool = WorkerPool(size=1, timeout_s=120, initializer=jobs.init_worker, init_arg=config)
        await pool.start()
        try:
            counts = await pool.run(collector_counts)
            answer = await pool.run_job(jobs.validate_job, jobs.RawProgramInput("json", body))
            return counts, answer.content
        finally:
            await pool.close()

    (frozen, tracked), content = asyncio.run(run())
    assert frozen > 10 * tracked  # numpy, pydantic, scipy, matplotlib and the zones
    assert b'"ok":true' in content and b'"motions":3' in content


def echo(data: bytes) -> bytes:
    return data


def hugepage_advice() -> bool:
    """numpy's huge-page switch (in a worker process; its setter answers the value it
    replaces, which is put back)."""
    from numpy._core import multiarray

    was = bool(multiarray._set_madvise_hugepage(True))
    multiarray._set_madvise_hugepage(was)
    return was


def test_a_worker_checks_without_numpys_huge_page_advice() -> None:
    # a long program's arrays would compact memory on their first touch
    # (pkmcheck.process); the parent process keeps numpy's default
    async def run() -> bool:
        pool = WorkerPool(size=1, timeout_s=60)
        await pool.start()
        try:
            return await pool.run(hugepage_advice)
        finally:
            await pool.close()

    env = os.environ.pop("NUMPY_MADVISE_HUGEPAGE", None)
    try:
        assert asyncio.run(run()) is False
    finally:
        if env is not None:
            os.environ["NUMPY_MADVISE_HUGEPAGE"] = env


class _NonBlockingReaders(asyncio.SelectorEventLoop):
    """An event loop whose ``add_reader`` makes the descriptor non-blocking, as uvloop's
    does (asyncio's leaves it as it is)."""

    def add_reader(self, fd: Any, callback: Any, *args: Any) -> None:
        os.set_blocking(fd, False)
        super().add_reader(fd, callback, *args)


def test_large_messages_cross_under_a_loop_that_makes_pipes_non_blocking() -> None:
    # 8 MB each way, five times: far beyond a socket pair's buffer, so the thread that
    # reads (or writes) catches up with the other side and must wait for it, not fail
    # with EAGAIN (which the pool took for a dead worker)
    payload = os.urandom(8 * 2**20)

    async def run() -> list[bool]:
        pool = WorkerPool(size=1, timeout_s=60)
        await pool.start()
        try:
            return [await pool.run(echo, payload) == payload for _ in range(5)]
        finally:
            await pool.close()

    with asyncio.Runner(loop_factory=_NonBlockingReaders) as runner:
        assert runner.run(run()) == [True] * 5


def test_memory_limit_is_413_and_the_process_replaced() -> None:
    async def run() -> tuple[int, type[Exception], int, int]:
        pool = WorkerPool(size=1, timeout_s=60, memory_limit_mb=600)
        await pool.start()
        try:
            small = await pool.run(allocate, 50)
            with pytest.raises(MemoryLimitError) as info:
                await pool.run(allocate, 2000)
            while pool.idle == 0:  # the replacement starts
                await asyncio.sleep(0.05)
            again = await pool.run(allocate, 50)
            return small, type(info.value), info.value.status, again
        finally:
            await pool.close()

    small, cls, status, again = asyncio.run(run())
    assert small == again == 50 * 2**20 // 8
    assert cls is MemoryLimitError and status == 413


def test_queue_waits_in_order_then_refuses_when_full_or_late() -> None:
    async def run() -> tuple[list[float], BusyError, BusyError, float]:
        pool = WorkerPool(size=1, timeout_s=60, queue_size=2, queue_timeout_s=3.0)
        await pool.start()
        try:
            first = asyncio.ensure_future(pool.run(sleep, 1.0))
            await asyncio.sleep(0.2)
            queued = [asyncio.ensure_future(pool.run(sleep, s)) for s in (0.1, 0.2)]
            await asyncio.sleep(0.1)
            with pytest.raises(BusyError) as full:
                await pool.run(sleep, 0.0)  # a third would wait: the queue holds two
            done = [await first, *[await q for q in queued]]
            blocker = asyncio.ensure_future(pool.run(sleep, 5.0))
            await asyncio.sleep(0.2)
            start = time.monotonic()
            with pytest.raises(BusyError) as late:
                await pool.run(sleep, 0.0)
            waited = time.monotonic() - start
            blocker.cancel()  # kills the process at once
            return done, full.value, late.value, waited
        finally:
            await pool.close()

    done, full, late, waited = asyncio.run(run())
    assert done == [1.0, 0.1, 0.2]
    assert "2 requests are waiting" in full.detail and full.status == 503
    assert "within 3 s" in late.detail
    assert 2.9 < waited < 4.5

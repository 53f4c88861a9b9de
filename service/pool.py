"""A pool of worker processes for the CPU-bound computations, with a hard timeout.

Why not :class:`concurrent.futures.ProcessPoolExecutor`: a timed-out task there keeps
its process busy until it ends by itself, so a 504 would free nothing. Here each
computation owns one process for its duration; past the timeout that process is killed
and replaced, and the slot is free again. A request that finds every process busy is
refused at once (503) instead of queueing behind work it cannot see.

Processes are started with ``spawn`` (never ``fork``: the parent runs an event loop and
threads), and import pkmcheck and warm its caches before they are counted as ready.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing
import multiprocessing.connection
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from multiprocessing.process import BaseProcess
from typing import Any, TypeVar

import anyio
import anyio.to_thread

from pkmcheck.errors import PkmcheckError

from .problems import BusyError, JobTimeoutError

__all__ = ["WorkerCrashedError", "WorkerPool"]

T = TypeVar("T")
log = logging.getLogger("pkmcheck.service")

Initializer = Callable[[Mapping[str, Any]], None]


class WorkerCrashedError(RuntimeError):
    """A worker process died or failed in an unexpected way (a bug, answered 500)."""


def _worker_main(
    conn: multiprocessing.connection.Connection,
    initializer: Initializer | None,
    init_arg: Mapping[str, Any],
) -> None:
    """Body of a worker process: run the jobs it is sent, one at a time, until EOF."""
    if initializer is not None:
        initializer(init_arg)
    conn.send(("ready", None))
    while True:
        try:
            fn, args = conn.recv()
        except (EOFError, OSError, KeyboardInterrupt):
            return
        try:
            reply: tuple[str, Any] = ("ok", fn(*args))
        except PkmcheckError as exc:
            reply = ("error", exc)  # pkmcheck's errors pickle whole
        except Exception as exc:
            reply = ("crash", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}")
        conn.send(reply)


@dataclass(eq=False)
class _Worker:
    process: BaseProcess
    conn: multiprocessing.connection.Connection
    ready: bool = False

    def kill(self) -> None:
        # The pipe is not closed here: a thread may still be blocked reading it, and a
        # closed descriptor number could be reused by the replacement's pipe. The
        # thread gets EOF once the process is dead, and the connection is then freed.
        self.process.kill()

    def join(self) -> None:
        self.process.join(timeout=5)


@dataclass(eq=False)
class WorkerPool:
    """``size`` worker processes, each running one computation at a time.

    Parameters
    ----------
    size
        Number of processes: at most that many computations run at once.
    timeout_s
        Longest a computation may run before its process is killed (504).
    retry_after_s
        ``Retry-After`` advised when every process is busy (503).
    initializer
        Called once in each new process with ``init_arg`` (loads machines, warms caches).
    """

    size: int
    timeout_s: float
    retry_after_s: int = 2
    initializer: Initializer | None = None
    init_arg: Mapping[str, Any] = field(default_factory=dict)
    _idle: list[_Worker] = field(default_factory=list, init=False)
    _all: set[_Worker] = field(default_factory=set, init=False)
    _closed: bool = field(default=False, init=False)
    _tasks: set[asyncio.Task[None]] = field(default_factory=set, init=False)

    @property
    def busy(self) -> int:
        """Computations running now."""
        return sum(1 for w in self._all if w.ready) - len(self._idle)

    @property
    def starting(self) -> int:
        """Processes started but not ready yet (at start-up, or replacing a killed one)."""
        return sum(1 for w in self._all if not w.ready)

    @property
    def idle(self) -> int:
        """Processes ready for a computation now."""
        return len(self._idle)

    def _spawn(self) -> _Worker:
        ctx = multiprocessing.get_context("spawn")
        parent, child = ctx.Pipe(duplex=True)
        process = ctx.Process(
            target=_worker_main,
            args=(child, self.initializer, self.init_arg),
            name="pkmcheck-worker",
            daemon=True,
        )
        process.start()
        child.close()
        worker = _Worker(process, parent)
        self._all.add(worker)
        return worker

    async def _await_ready(self, worker: _Worker) -> None:
        try:
            tag, _ = await anyio.to_thread.run_sync(worker.conn.recv, abandon_on_cancel=True)
        except (EOFError, OSError):
            log.error("a worker process failed to start")
            self._all.discard(worker)
            return
        if tag == "ready" and not self._closed:
            worker.ready = True
            self._idle.append(worker)

    async def start(self) -> None:
        """Start every process and wait until each has imported pkmcheck."""
        workers = [self._spawn() for _ in range(self.size)]
        async with anyio.create_task_group() as tg:
            for worker in workers:
                tg.start_soon(self._await_ready, worker)

    async def _replace(self, worker: _Worker) -> None:
        """Kill ``worker`` and start another in its place (in the background)."""
        self._all.discard(worker)
        worker.kill()
        await anyio.to_thread.run_sync(worker.join)
        if not self._closed:
            await self._await_ready(self._spawn())

    async def run(self, fn: Callable[..., T], *args: Any) -> T:
        """Run ``fn(*args)`` in a worker process and return its result.

        Raises
        ------
        BusyError
            Every process is running a computation (503).
        JobTimeoutError
            The computation ran past ``timeout_s``; its process was killed (504).
        PkmcheckError
            Whatever the library raised, rebuilt in this process.
        WorkerCrashedError
            The process died or raised something unexpected.
        """
        if not self._idle:
            raise BusyError(self.busy, self.retry_after_s)
        worker = self._idle.pop()
        healthy = False
        try:
            with anyio.fail_after(self.timeout_s):
                # Both ends run in threads: a big program takes time to go through the
                # pipe, and the event loop must stay free meanwhile.
                await anyio.to_thread.run_sync(worker.conn.send, (fn, args), abandon_on_cancel=True)
                tag, payload = await anyio.to_thread.run_sync(
                    worker.conn.recv, abandon_on_cancel=True
                )
            healthy = True
        except TimeoutError:
            raise JobTimeoutError(self.timeout_s) from None
        except (EOFError, OSError) as exc:
            raise WorkerCrashedError(f"the worker process died: {exc!r}") from None
        finally:
            if healthy and not self._closed:
                self._idle.append(worker)
            elif not self._closed:
                # Killed on timeout or dead: replace it without holding up the answer.
                task = asyncio.get_running_loop().create_task(self._replace(worker))
                self._tasks.add(task)  # a reference, so the task is not collected
                task.add_done_callback(self._tasks.discard)
        if tag == "ok":
            result: T = payload
            return result
        if tag == "error":
            raise payload
        raise WorkerCrashedError(str(payload))

    async def close(self) -> None:
        """Stop every process."""
        self._closed = True
        workers = list(self._all)
        self._all.clear()
        self._idle.clear()
        for worker in workers:
            worker.kill()
            worker.conn.close()
        for worker in workers:
            await anyio.to_thread.run_sync(worker.join)

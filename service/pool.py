"""A pool of worker processes for the CPU-bound computations: a queue, a hard timeout,
cancellation, a memory limit and dead workers replaced.

Why not :class:`concurrent.futures.ProcessPoolExecutor`: a timed-out or abandoned task
there keeps its process busy until it ends by itself, so neither a 504 nor a client that
hangs up would free anything. Here each computation owns one process for its duration;
past the timeout, or as soon as the caller is cancelled (its client left), that process
is killed and replaced, and the slot is free again.

A request that finds every process busy waits in a first-come first-served queue of at
most ``queue_size`` requests, for at most ``queue_timeout_s``; only a full queue or that
deadline gives 503. A worker process that dies while idle is noticed (at the latest
``check_interval_s`` later, and always before a computation is given to it) and
replaced; one that dies during a computation makes that request a 503 with
``Retry-After``. Each process may use at most ``memory_limit_mb`` of address space
(``RLIMIT_AS``): a computation that needs more gets :class:`MemoryError` there, answered
413, and its process is replaced.

A process that dies before it is ready (the OOM killer picks the newest processes, which
are the replacements, just when memory is short) is started again, after a back-off that
doubles from ``restart_backoff_s`` up to ``MAX_RESTART_BACKOFF_S``: the pool never stays
short of a process. After ``start_attempts`` failed starts in a row with no process
ready, :attr:`WorkerPool.healthy` is false (``/healthz`` then fails, so that an
orchestrator restarts the whole service); it keeps trying meanwhile, and is healthy again
as soon as a process is ready.

At shutdown (:meth:`WorkerPool.stop`), the computations still running are stopped and
their requests answered 503 with ``Retry-After`` (:class:`ShuttingDownError`) rather than
cut without an answer.

Processes are started with ``spawn`` (never ``fork``: the parent runs an event loop and
threads), and import pkmcheck and warm its caches before they are counted as ready.

A request and its answer go through the process's pipe on the event loop itself when
they are small (at most ``SMALL_MESSAGE_BYTES`` pickled: a write that fits in the pipe's
buffer, a read that is complete once the pipe is readable), and through a thread when
they are large, so that the loop never waits on a big transfer. For a small program the
round trip through a worker then costs a few hundred microseconds rather than the two
thread hand-offs it would otherwise take.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import logging
import multiprocessing
import multiprocessing.connection
import os
import pickle
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from multiprocessing.process import BaseProcess
from typing import Any, TypeVar

import anyio
import anyio.to_thread

from pkmcheck.errors import PkmcheckError

from .problems import (
    BusyError,
    JobTimeoutError,
    MemoryLimitError,
    ShuttingDownError,
    WorkerLostError,
)

__all__ = ["MAX_RESTART_BACKOFF_S", "SMALL_MESSAGE_BYTES", "WorkerCrashedError", "WorkerPool"]

T = TypeVar("T")
log = logging.getLogger("pkmcheck.service")

#: Called once in a new process with the pool's ``init_arg``; what it returns is the
#: process's state, handed to every job sent with :meth:`WorkerPool.run_job`.
Initializer = Callable[[Mapping[str, Any]], object]


class WorkerCrashedError(RuntimeError):
    """A computation raised something unexpected in its worker (a bug, answered 500)."""


def _limit_memory(limit_mb: int | None) -> None:
    if limit_mb is None:
        return
    import resource

    limit = limit_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


#: Largest pickled message moved on the event loop itself; a larger one goes through a
#: thread. Linux's socket pairs buffer about 200 KiB, so a write of this size to an idle
#: worker never blocks.
SMALL_MESSAGE_BYTES = 64 * 1024
#: Longest wait before a process that failed to start is started again, s.
MAX_RESTART_BACKOFF_S = 30.0
#: The first byte of a worker's frame: the answer follows in the same frame, or in the
#: next one (large answers, read in a thread).
_INLINE, _FOLLOWS = b"\x00", b"\x01"


def _send_reply(conn: multiprocessing.connection.Connection, reply: tuple[str, Any]) -> None:
    """Send ``reply`` to the server in the framing :func:`_receive` reads."""
    data = pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)
    if len(data) <= SMALL_MESSAGE_BYTES:
        conn.send_bytes(_INLINE + data)
    else:
        conn.send_bytes(_FOLLOWS)
        conn.send_bytes(data)


async def _readable(conn: multiprocessing.connection.Connection) -> None:
    """Wait until ``conn`` has data (or its other end is closed), on the event loop."""
    loop = asyncio.get_running_loop()
    ready: asyncio.Future[None] = loop.create_future()
    fd = conn.fileno()

    def wake() -> None:
        if not ready.done():
            ready.set_result(None)

    loop.add_reader(fd, wake)
    try:
        await ready
    finally:
        loop.remove_reader(fd)
        # uvloop's add_reader makes the descriptor non-blocking (asyncio's does not), and
        # the large transfers in threads read and write it as a blocking pipe: with
        # O_NONBLOCK left set, a large answer fails with EAGAIN as soon as the reader
        # catches up with the writer (seen as a "worker lost" on half the large answers)
        os.set_blocking(fd, True)


async def _receive(conn: multiprocessing.connection.Connection) -> Any:
    """A worker's reply: read on the loop when small, in a thread when large.

    Raises ``EOFError`` or ``OSError`` when the worker is gone.
    """
    await _readable(conn)
    # The worker wrote the whole small frame at once: it is there to read.
    head = conn.recv_bytes()
    if head[:1] == _INLINE:
        return pickle.loads(memoryview(head)[1:])
    return await anyio.to_thread.run_sync(conn.recv, abandon_on_cancel=True)


async def _send(conn: multiprocessing.connection.Connection, message: Any, size: int) -> None:
    """Send ``message`` (about ``size`` bytes of data) to an idle worker."""
    if size <= SMALL_MESSAGE_BYTES:
        data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        if len(data) <= SMALL_MESSAGE_BYTES:
            conn.send_bytes(data)
            return
    # Pickling and writing megabytes takes milliseconds: not on the loop.
    await anyio.to_thread.run_sync(conn.send, message, abandon_on_cancel=True)


def _data_size(args: tuple[Any, ...]) -> int:
    """Bytes of data in a job's arguments: text and bytes, and anything with ``nbytes``."""
    total = 0
    for arg in args:
        if isinstance(arg, str | bytes):
            total += len(arg)
        else:
            total += int(getattr(arg, "nbytes", 0))
    return total


def _worker_main(
    conn: multiprocessing.connection.Connection,
    initializer: Initializer | None,
    init_arg: Mapping[str, Any],
    memory_limit_mb: int | None,
) -> None:
    """Body of a worker process: run the jobs it is sent, one at a time, until EOF."""
    from pkmcheck.process import prefer_small_pages

    prefer_small_pages()  # before the first check's arrays (a user's setting wins)
    # the process's state lives here, in its main function, for its whole life
    state = initializer(init_arg) if initializer is not None else None
    # After the imports: their address space (libraries, thread stacks) is not the job's.
    _limit_memory(memory_limit_mb)
    _send_reply(conn, ("ready", None))
    while True:
        try:
            fn, args, with_state = conn.recv()
        except (EOFError, OSError, KeyboardInterrupt):
            return
        try:
            reply: tuple[str, Any] = ("ok", fn(state, *args) if with_state else fn(*args))
        except PkmcheckError as exc:
            reply = ("error", exc)  # pkmcheck's errors pickle whole
        except MemoryError:
            reply = ("memory", None)
        except Exception as exc:
            reply = ("crash", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}")
        try:
            _send_reply(conn, reply)
        except MemoryError:
            reply = ("memory", None)
            _send_reply(conn, reply)
        if reply[0] == "memory":
            return  # a fresh process rather than a fragmented heap


@dataclass(eq=False)
class _Worker:
    process: BaseProcess
    conn: multiprocessing.connection.Connection
    ready: bool = False

    def alive(self) -> bool:
        return self.process.is_alive()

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
        ``Retry-After`` advised with a 503.
    queue_size
        Most requests waiting for a process; one more gets 503 at once.
    queue_timeout_s
        Longest a request waits for a process before it gets 503.
    memory_limit_mb
        Address space a process may use once started, MiB (``None``: no limit).
    check_interval_s
        How often idle processes are checked for life.
    restart_backoff_s
        Wait before starting again a process that died before it was ready; it doubles
        with each failure in a row, up to ``MAX_RESTART_BACKOFF_S``.
    start_attempts
        Failed starts in a row, with no process ready, after which the pool is not
        :attr:`healthy`.
    initializer
        Called once in each new process with ``init_arg`` (loads machines, warms caches);
        what it returns is the process's state, which :meth:`run_job` hands to its jobs.
    """

    size: int
    timeout_s: float
    retry_after_s: int = 2
    queue_size: int = 64
    queue_timeout_s: float = 30.0
    memory_limit_mb: int | None = None
    check_interval_s: float = 1.0
    restart_backoff_s: float = 0.5
    start_attempts: int = 5
    initializer: Initializer | None = None
    init_arg: Mapping[str, Any] = field(default_factory=dict)
    #: Worker processes found dead (idle or during a computation) and replaced.
    lost: int = field(default=0, init=False)
    #: Starts that failed since a process was last ready.
    start_failures: int = field(default=0, init=False)
    #: Starts waiting out their back-off before their process is spawned.
    _pending_starts: int = field(default=0, init=False)
    _idle: list[_Worker] = field(default_factory=list, init=False)
    _all: set[_Worker] = field(default_factory=set, init=False)
    _waiters: collections.deque[asyncio.Future[_Worker]] = field(
        default_factory=collections.deque, init=False
    )
    _closed: bool = field(default=False, init=False)
    #: Set by :meth:`stop`: a computation ending now ends because of the shutdown.
    _stopping: bool = field(default=False, init=False)
    _tasks: set[asyncio.Task[None]] = field(default_factory=set, init=False)

    @property
    def busy(self) -> int:
        """Computations running now."""
        return sum(1 for w in self._all if w.ready) - len(self._idle)

    @property
    def starting(self) -> int:
        """Processes started but not ready yet (at start-up, or replacing a lost one),
        and those about to be started again after a failed start."""
        return sum(1 for w in self._all if not w.ready) + self._pending_starts

    @property
    def ready(self) -> int:
        """Processes ready, idle or busy."""
        return sum(1 for w in self._all if w.ready)

    @property
    def healthy(self) -> bool:
        """False when the pool cannot recover by itself: no process is ready and the last
        ``start_attempts`` starts all failed (``/healthz`` then fails)."""
        return self.ready > 0 or self.start_failures < self.start_attempts

    @property
    def idle(self) -> int:
        """Processes ready for a computation now."""
        return len(self._idle)

    @property
    def waiting(self) -> int:
        """Requests waiting in the queue for a process."""
        return sum(1 for f in self._waiters if not f.done())

    def has_room(self) -> bool:
        """Whether a request arriving now would run or wait rather than get 503.

        A process being started (at start-up, or replacing one killed) will take one
        waiting request beyond the queue's ``queue_size``.
        """
        return bool(self._idle) or self.waiting < self.queue_size + self.starting

    def check(self) -> None:
        """Replace the idle processes that died (``/readyz`` calls it before answering)."""
        for worker in [w for w in self._idle if not w.alive()]:
            self._idle.remove(worker)
            self._lose(worker, "while idle")

    def _lose(self, worker: _Worker, when: str) -> None:
        self._all.discard(worker)  # now: /readyz must not count it while it is replaced
        self.lost += 1
        log.error(
            "worker process %s died %s (exit code %s); starting another",
            worker.process.pid,
            when,
            worker.process.exitcode,
        )
        self._in_background(self._replace(worker))

    def _in_background(self, coro: Any) -> None:
        task = asyncio.get_running_loop().create_task(coro)
        self._tasks.add(task)  # a reference, so the task is not collected
        task.add_done_callback(self._tasks.discard)

    def _spawn(self) -> _Worker:
        ctx = multiprocessing.get_context("spawn")
        parent, child = ctx.Pipe(duplex=True)
        process = ctx.Process(
            target=_worker_main,
            args=(child, self.initializer, self.init_arg, self.memory_limit_mb),
            name="pkmcheck-worker",
            daemon=True,
        )
        process.start()
        child.close()
        worker = _Worker(process, parent)
        self._all.add(worker)
        return worker

    async def _await_ready(self, worker: _Worker) -> None:
        """Wait until ``worker`` is ready; if it dies first, start another after the
        back-off (a pool that only discarded it stayed one process short for good)."""
        try:
            tag, _ = await _receive(worker.conn)
        except (EOFError, OSError):
            tag = "dead"
        if self._closed:
            return
        if tag == "ready":
            worker.ready = True
            self.start_failures = 0
            self._release(worker)
            return
        self._all.discard(worker)
        await anyio.to_thread.run_sync(worker.join)
        self.start_failures += 1
        delay = min(MAX_RESTART_BACKOFF_S, self.restart_backoff_s * 2 ** (self.start_failures - 1))
        log.error(
            "worker process %s failed to start (exit code %s, %d failure(s) in a row); "
            "starting another in %.1f s",
            worker.process.pid,
            worker.process.exitcode,
            self.start_failures,
            delay,
        )
        self._pending_starts += 1
        try:
            await asyncio.sleep(delay)
        finally:
            self._pending_starts -= 1
        if not self._closed:
            await self._await_ready(self._spawn())

    async def _watch(self) -> None:
        while not self._closed:
            await asyncio.sleep(self.check_interval_s)
            self.check()

    async def start(self) -> None:
        """Start every process and wait until each has imported pkmcheck."""
        workers = [self._spawn() for _ in range(self.size)]
        async with anyio.create_task_group() as tg:
            for worker in workers:
                tg.start_soon(self._await_ready, worker)
        self._in_background(self._watch())

    async def _replace(self, worker: _Worker) -> None:
        """Kill ``worker`` and start another in its place (in the background)."""
        self._all.discard(worker)
        worker.kill()
        self._pending_starts += 1  # counted as starting while the old one is reaped
        try:
            await anyio.to_thread.run_sync(worker.join)
        finally:
            self._pending_starts -= 1
        if not (self._closed or self._stopping):
            await self._await_ready(self._spawn())

    def _release(self, worker: _Worker) -> None:
        """Give ``worker`` to the first request waiting, else mark it idle."""
        while self._waiters:
            waiter = self._waiters.popleft()
            if not waiter.done():
                waiter.set_result(worker)
                return
        self._idle.append(worker)

    async def _acquire(self) -> _Worker:
        if self._stopping:
            raise ShuttingDownError(self.retry_after_s)
        while self._idle:
            worker = self._idle.pop()
            if worker.alive():
                return worker
            self._lose(worker, "while idle")
        if not self.has_room():
            raise BusyError.queue_full(self.waiting, self.retry_after_s)
        waiter: asyncio.Future[_Worker] = asyncio.get_running_loop().create_future()
        self._waiters.append(waiter)
        try:
            with anyio.fail_after(self.queue_timeout_s):
                worker = await waiter
        except BaseException as exc:
            if waiter.done() and not waiter.cancelled() and waiter.exception() is None:
                self._release(waiter.result())  # given a process just as the wait ended
            else:
                waiter.cancel()
            if isinstance(exc, TimeoutError):
                raise BusyError.queue_timeout(self.queue_timeout_s, self.retry_after_s) from None
            raise
        return worker

    async def run(self, fn: Callable[..., T], *args: Any) -> T:
        """Run ``fn(*args)`` in a worker process and return its result (as
        :meth:`run_job`, without the process's state)."""
        return await self._run(fn, args, with_state=False)

    async def run_job(self, fn: Callable[..., T], *args: Any) -> T:
        """Run ``fn(state, *args)`` in a worker process, ``state`` what the
        ``initializer`` returned there, and return its result.

        If the caller is cancelled meanwhile (its client left), the process is killed at
        once and replaced.

        Raises
        ------
        BusyError
            The queue is full, or no process was free within ``queue_timeout_s`` (503).
        JobTimeoutError
            The computation ran past ``timeout_s``; its process was killed (504).
        WorkerLostError
            The process died during the computation (503, the request can be retried).
        MemoryLimitError
            The computation needed more than ``memory_limit_mb`` (413).
        PkmcheckError
            Whatever the library raised, rebuilt in this process.
        WorkerCrashedError
            The computation raised something unexpected (a bug).
        """
        return await self._run(fn, args, with_state=True)

    async def _run(self, fn: Callable[..., T], args: tuple[Any, ...], *, with_state: bool) -> T:
        worker = await self._acquire()
        healthy = False
        tag: str = "crash"
        payload: Any = None
        try:
            with anyio.fail_after(self.timeout_s):
                await _send(worker.conn, (fn, args, with_state), _data_size(args))
                tag, payload = await _receive(worker.conn)
            healthy = tag != "memory"
        except TimeoutError:
            raise JobTimeoutError(self.timeout_s) from None
        except (EOFError, OSError):
            await anyio.to_thread.run_sync(worker.join)
            if self._stopping or self._closed:
                log.info("a request in progress was stopped by the shutdown (answered 503)")
                raise ShuttingDownError(self.retry_after_s) from None
            self.lost += 1
            log.error(
                "worker process %s died during a request (exit code %s)",
                worker.process.pid,
                worker.process.exitcode,
            )
            raise WorkerLostError(self.retry_after_s) from None
        finally:
            if healthy and not self._closed:
                self._release(worker)
            elif not self._closed:
                # Killed on timeout or cancellation, or dead: replace it without holding
                # up the answer.
                self._in_background(self._replace(worker))
        if tag == "ok":
            result: T = payload
            return result
        if tag == "error":
            raise payload
        if tag == "memory":
            raise MemoryLimitError(self.memory_limit_mb or 0)
        raise WorkerCrashedError(str(payload))

    def stop(self) -> None:
        """Begin the shutdown: the requests waiting for a process and those whose
        computation is running are answered 503 (:class:`ShuttingDownError`) at once;
        new ones get the same. :meth:`close` then stops every process."""
        self._stopping = True
        while self._waiters:
            waiter = self._waiters.popleft()
            if not waiter.done():
                waiter.set_exception(ShuttingDownError(self.retry_after_s))
        busy = [w for w in self._all if w.ready and w not in self._idle]
        for worker in busy:
            worker.kill()  # its run() reads EOF and answers 503

    async def close(self) -> None:
        """Stop every process."""
        self._stopping = True
        self._closed = True
        for task in list(self._tasks):
            task.cancel()
        workers = list(self._all)
        self._all.clear()
        self._idle.clear()
        for waiter in self._waiters:
            waiter.cancel()
        for worker in workers:
            worker.kill()
            with contextlib.suppress(OSError):
                worker.conn.close()
        for worker in workers:
            await anyio.to_thread.run_sync(worker.join)


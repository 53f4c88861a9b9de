"""Where a batch computes: a Dask client on a scheduler started by hand, or on worker
processes of this host.

Dask's distributed scheduler is the engine; pkmcheck has no scheduler of its own. A
cluster started by hand (``dask scheduler``, then ``dask worker tcp://HOST:8786`` on each
machine) is reached by its address; without one, a ``LocalCluster`` of worker processes
is started on this host for the time of the ``with`` block and stopped after it.
"""

from __future__ import annotations

import logging
import os
import re
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from typing import TYPE_CHECKING

from pkmcheck.errors import ClusterError

if TYPE_CHECKING:
    import distributed

__all__ = ["ALLOWED_FAILURES", "LOCAL", "open_client"]

#: How a local cluster is named in errors.
LOCAL = "local cluster"

#: Worker deaths a task may be part of and still be run again by the scheduler itself:
#: its ``distributed.scheduler.allowed-failures``. With 0, a task whose worker dies
#: comes back at once as ``KilledWorker``, and the batch decides what to do (it runs the
#: task again alone, :func:`pkmcheck.batch.run.compute`): the scheduler counts a death
#: against every task the worker held, and would run a crashing program on four
#: workers with its default, 3.
ALLOWED_FAILURES = 0


#: A scheduler's address: ``[PROTOCOL://]HOST:PORT`` (the protocols Dask's ``dask
#: scheduler --protocol`` offers over a network; HOST may be a bracketed IPv6 address).
_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss)://)?(?:\[[0-9A-Fa-f:.]+\]|[^\s:/\[\]]+):\d{1,5}/?$")


def _usable_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@contextmanager
def open_client(scheduler: str | None = None, *, workers: int | None = None,
                timeout_s: float = 10.0) -> Iterator[distributed.Client]:
    """A Dask client: on `scheduler` ("tcp://host:port") if given, else on a LocalCluster
    of `workers` worker processes (default: the CPU count) on this host. Raises
    pkmcheck.errors.ClusterError (a subclass of the library's base error, message naming
    the address) if the scheduler cannot be reached within timeout_s.

    Parameters
    ----------
    scheduler
        The address of a running scheduler (``tcp://host:port``), or ``None`` for a local
        cluster.
    workers
        Worker processes of the local cluster, each with one thread: the validation of a
        program is CPU-bound and holds the GIL most of the time, so processes, not
        threads, use the cores. Ignored with ``scheduler``.
    timeout_s
        Longest wait for the scheduler to answer (or the local cluster to start), s.

    Yields
    ------
    distributed.Client
        Closed (and the local cluster stopped) when the block ends.

    Raises
    ------
    ClusterError
        Naming the address when the scheduler does not answer within ``timeout_s``, or
        the local cluster cannot start.
    """
    import dask
    import distributed

    if workers is not None and workers < 1:
        raise ClusterError(LOCAL, f"expected at least one worker process, got {workers}")
    # Dask logs connection attempts and worker starts, a worker's death and the tasks it
    # took along (up to ERROR, with tracebacks of closed connections when a cluster
    # stops) on stderr; a batch's output is its own: what matters comes back as
    # exceptions and rows.
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    with ExitStack() as stack:
        if scheduler is not None:
            if not _ADDRESS.match(scheduler):
                # checked here: the client takes such an address apart only after it has
                # started its own event loop, and is then slow to let go of it
                raise ClusterError(scheduler, "expected an address tcp://HOST:PORT")
            # After its connect timeout the client takes up to a second more to give up
            # (measured: 4.0 s for a timeout of 3): ask it for a second less.
            connect_s = max(timeout_s - 1.0, timeout_s / 2)
            try:
                client = distributed.Client(  # type: ignore[no-untyped-call]
                    scheduler, timeout=connect_s, set_as_default=False)
            except (OSError, TimeoutError, ValueError) as exc:
                why = str(exc).split("\n")[0] or type(exc).__name__
                raise ClusterError(
                    scheduler, f"cannot be reached within {timeout_s:g} s ({why}); start "
                    "one with 'dask scheduler' and its workers with 'dask worker ADDRESS'"
                ) from None
        else:
            # The scheduler runs in this process, so the configuration set here is its own.
            stack.enter_context(dask.config.set({
                "distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
            }))
            try:
                # (distributed's constructors have no annotations: the ignores below)
                cluster = stack.enter_context(distributed.LocalCluster(  # type: ignore[no-untyped-call]
                    n_workers=workers or _usable_cpus(), threads_per_worker=1,
                    processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL,
                    scheduler_port=0,
                ))
                client = distributed.Client(  # type: ignore[no-untyped-call]
                    cluster, timeout=timeout_s, set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise ClusterError(LOCAL, f"cannot start: {exc}") from None
        stack.enter_context(client)
        yield client

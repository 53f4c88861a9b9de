"""The Dask client the sweeps and batches run on: a given scheduler, or a LocalCluster.

Provisional copy: ``pkmcheck batch`` owns this module; ``pkmcheck design`` uses it with
this exact signature.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager

import distributed

from pkmcheck.errors import ClusterError

__all__ = ["open_client"]


@contextmanager
def open_client(
    scheduler: str | None = None, *, workers: int | None = None, timeout_s: float = 10.0
) -> Iterator[distributed.Client]:
    """A Dask client on `scheduler` if given, else on a LocalCluster of `workers`
    processes; raises pkmcheck.errors.ClusterError naming the address if the scheduler
    cannot be reached within timeout_s.

    Parameters
    ----------
    scheduler
        ``tcp://host:port`` of a running scheduler, or ``None`` for a LocalCluster.
    workers
        Worker processes of the LocalCluster (one thread each: the computations are
        numpy-bound and hold the GIL between calls); ``None``: Dask's default.
    timeout_s
        Longest wait for the scheduler, s.

    Yields
    ------
    distributed.Client
        Closed (with its LocalCluster) when the block exits.
    """
    if scheduler is not None:
        try:
            client = distributed.Client(scheduler, timeout=timeout_s)  # type: ignore[no-untyped-call]
        except (OSError, TimeoutError, ValueError) as exc:
            raise ClusterError(
                scheduler, f"cannot be reached within {timeout_s:g} s ({exc})"
            ) from None
        try:
            yield client
        finally:
            client.close()  # type: ignore[no-untyped-call]
        return
    try:
        # Any free port for its HTTP server: a fixed one (8787) collides with another cluster.
        cluster = distributed.LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            # the workers' own warnings (a slow shutdown on a busy machine) are not the
            # command's output
            silence_logs=logging.ERROR,
        )
    except (OSError, TimeoutError) as exc:
        raise ClusterError("LocalCluster", f"did not start ({exc})") from None
    try:
        client = distributed.Client(cluster, timeout=timeout_s)  # type: ignore[no-untyped-call]
        try:
            yield client
        finally:
            client.close()  # type: ignore[no-untyped-call]
    finally:
        cluster.close()

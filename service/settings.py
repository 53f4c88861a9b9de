"""Service settings, read from ``PKMCHECK_*`` environment variables (pydantic-settings).

Every setting has a default that makes ``pkmcheck serve`` work on a fresh machine; a
table lists them (docs/api.md, Settings), which a test holds to this class. They are read
once per process through :func:`get_settings` (cached), so a test or a deployment
changes them through the environment of the process, never at run time.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Annotated

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

__all__ = ["Settings", "get_settings"]

MIB = 1024 * 1024


def _default_concurrency() -> int:
    # One worker process per core: validations are CPU-bound, more would only queue.
    return max(1, os.cpu_count() or 1)


class Settings(BaseSettings):
    """What an operator can tune, each as ``PKMCHECK_<NAME>``.

    Attributes
    ----------
    host, port
        Where ``pkmcheck serve`` listens (the command line overrides them).
    workers
        uvicorn worker processes (each has its own pool of validation processes).
    max_upload_bytes
        Largest request body accepted; beyond it the answer is 413, decided while the
        body is read.
    max_concurrent
        Validation processes per worker: at most that many computations run at once.
    queue_size
        Requests that may wait for a validation process; one more gets 503 at once
        (before its body is read).
    queue_timeout_s
        Longest a request waits in the queue; past it the answer is 503.
    request_timeout_s
        Longest a validation may run; past it the answer is 504 and its process is killed.
    worker_memory_mb
        Address space each validation process may use once started, MiB; a computation
        that needs more gets 413 and its process is replaced.
    max_motions
        Most motions one program may expand to (canned-cycle repeats and arc turns
        counted) on the routes that hold every motion at once (a trajectory, a picture,
        a placement, a report with its trajectory); one more gets 422.
    max_report_motions
        The same bound for a report without its trajectory (``/v1/validate``, the
        job route): its program is validated in chunks of ``chunk_motions``, in memory
        bounded whatever its length, so the bound is far above real programs.
    chunk_motions
        A report's program of more motions than this is interpreted twice and validated
        in chunks of about that many (the same report): what a worker holds at once.
    max_violations
        Most violations the report of a program validated in chunks may hold (about a
        kilobyte each); one more gets 413.
    max_lines
        Most lines one program may execute beyond its own (every pass through a loop and
        every line of a called subroutine counted; a program without loops executes its
        own lines once, whatever its length); one more gets 422, on every route that
        interprets a program. The default is about 2 s of an endless loop of motion lines
        (the interpreter's general path runs about 150,000 such lines a second, and about
        1,200,000 a second of an empty loop); the corpus programs that loop execute at
        most 100,000 lines beyond their own.
    max_trajectory_points
        Most points of a joint trajectory (estimated from lengths and tolerance before it
        is built); one more gets 413.
    allowed_hosts
        Host names the service answers (the ``Host`` header); empty: loopback names when
        listening on loopback, any name otherwise. Requests for another name get 403.
    allowed_origins
        Origins (``scheme://host:port``) from which browsers may POST besides the
        service's own; a POST from another origin gets 403.
    keep_alive_timeout_s, header_timeout_s, body_timeout_s
        Idle time before a kept-alive connection is closed; longest time to send a
        request's headers (then the connection is closed) and its body (then 408).
    max_connections
        Open connections accepted at once (uvicorn's ``limit_concurrency``); more get 503.
    shutdown_timeout_s
        On SIGTERM, longest wait for the requests in progress before they are cut.
    api_keys
        Comma-separated keys; when any is set, ``/v1`` requires ``Authorization: Bearer
        KEY`` or ``X-API-Key: KEY``.
    machines_dir
        A folder of extra ``.json``/``.toml`` machine descriptions, served by file stem.
    max_points
        Most points (or joint pairs) one kinematics request may carry.
    validation_threads
        Threads one validation in a worker process may check a large program's motions
        on (``workers`` of :func:`pkmcheck.validate.validate_program`); with the default
        1, the service computes on at most ``max_concurrent`` cores.
    inline_max_bytes
        A ``/v1/validate`` request body up to this size is validated in the server
        process itself, without the hop to a worker process, when the service is idle
        (0, the default: never); see :meth:`~pkmcheck_service.deps.Services.validate`.
    send_timeout_s
        Longest time a client may read nothing of an answer whose sending waits on it;
        then its connection is dropped, s.
    max_streams
        Large answers (trajectories, reports with one: over 1 MiB) being sent at once,
        per uvicorn worker; each is streamed from a file in ``spool_dir``, never held in
        memory. One more gets 503.
    spool_dir
        Where those files are written (a folder of the service's own is made inside it
        and removed at shutdown); empty: the system's temporary folder. Disk needed: at
        most ``max_streams`` answers of ``max_trajectory_points`` points, about 100 bytes
        a point.
    retry_after_s
        The ``Retry-After`` a 503 advises, seconds.
    worker_restart_backoff_s
        Wait before a worker process that died before it was ready is started again, s;
        it doubles with each failure in a row, up to 30 s.
    worker_start_attempts
        Failed starts in a row, with no worker process ready, after which ``/healthz``
        answers 503 (the pool cannot recover by itself: restart the service).
    batch_store
        Where accepted batches (``POST /v1/batch``) are kept: ``sqlite:///PATH`` (or a
        plain path) for an SQLite file; empty: ``batches.sqlite3`` in ``spool_dir`` (the
        system's temporary folder when that is empty). Kept across restarts.
    batch_scheduler
        The Dask scheduler batches run on (``tcp://HOST:PORT``); empty: worker processes
        of this host, started with the first batch.
    batch_workers
        Those worker processes (without ``batch_scheduler``); empty: one per CPU.
    log_level
        uvicorn's log level.
    """

    model_config = SettingsConfigDict(env_prefix="PKMCHECK_", extra="ignore")

    host: str = "127.0.0.1"
    port: Annotated[int, Field(ge=0, le=65535)] = 8000
    workers: Annotated[int, Field(ge=1, le=64)] = 1
    max_upload_bytes: Annotated[int, Field(ge=1)] = 64 * MIB
    max_concurrent: Annotated[int, Field(ge=1, le=256)] = Field(
        default_factory=_default_concurrency
    )
    queue_size: Annotated[int, Field(ge=0, le=100_000)] = 256
    queue_timeout_s: Annotated[float, Field(gt=0)] = 60.0
    request_timeout_s: Annotated[float, Field(gt=0)] = 120.0
    worker_memory_mb: Annotated[int, Field(ge=512)] = 2048
    max_motions: Annotated[int, Field(ge=1)] = 2_000_000
    max_report_motions: Annotated[int, Field(ge=1)] = 50_000_000
    chunk_motions: Annotated[int, Field(ge=1)] = 250_000
    max_violations: Annotated[int, Field(ge=1)] = 1_000_000
    max_lines: Annotated[int, Field(ge=1)] = 300_000
    max_trajectory_points: Annotated[int, Field(ge=1)] = 2_000_000
    allowed_hosts: Annotated[tuple[str, ...], NoDecode] = ()
    allowed_origins: Annotated[tuple[str, ...], NoDecode] = ()
    keep_alive_timeout_s: Annotated[float, Field(gt=0)] = 5.0
    header_timeout_s: Annotated[float, Field(gt=0)] = 10.0
    body_timeout_s: Annotated[float, Field(gt=0)] = 60.0
    max_connections: Annotated[int, Field(ge=1)] = 512
    shutdown_timeout_s: Annotated[float, Field(ge=0)] = 10.0
    api_keys: Annotated[tuple[str, ...], NoDecode, Field(repr=False)] = ()
    machines_dir: Path | None = None
    max_points: Annotated[int, Field(ge=1)] = 1_000_000
    validation_threads: Annotated[int, Field(ge=1, le=256)] = 1
    inline_max_bytes: Annotated[int, Field(ge=0)] = 0
    send_timeout_s: Annotated[float, Field(gt=0)] = 30.0
    max_streams: Annotated[int, Field(ge=1)] = 8
    spool_dir: Path | None = None
    retry_after_s: Annotated[int, Field(ge=1)] = 2
    worker_restart_backoff_s: Annotated[float, Field(gt=0, le=30)] = 0.5
    worker_start_attempts: Annotated[int, Field(ge=1)] = 5
    batch_store: str = ""
    batch_scheduler: str = ""
    batch_workers: Annotated[int, Field(ge=1, le=256)] | None = None
    log_level: str = "info"

    @field_validator("api_keys", mode="before")
    @classmethod
    def _split_keys(cls, value: object) -> object:
        # A comma-separated list is what an operator types in an environment variable;
        # JSON lists would be easy to get wrong in a shell.
        if isinstance(value, str):
            keys = tuple(key.strip() for key in value.split(",") if key.strip())
            if value and not keys:
                # Given but empty (" , "): a typo would otherwise turn authentication off.
                raise ValueError("holds no key; unset it to run without authentication")
            return keys
        return value

    @field_validator("allowed_hosts", "allowed_origins", mode="before")
    @classmethod
    def _split_names(cls, value: object) -> object:
        if isinstance(value, str):
            return tuple(name.strip().lower() for name in value.split(",") if name.strip())
        return value

    @field_validator("machines_dir", "spool_dir", mode="before")
    @classmethod
    def _empty_dir_is_none(cls, value: object) -> object:
        if isinstance(value, str) and not value.strip():
            return None
        return value


@functools.lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process's settings, read from the environment once."""
    return Settings()

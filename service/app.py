"""The FastAPI application: :func:`create_app` wires settings, services, routes, errors.

``pkmcheck serve`` runs ``uvicorn pkmcheck_service.app:create_app --factory``. The lifespan
builds the machine catalog and starts the worker processes; it stops them at shutdown.
"""

from __future__ import annotations

import asyncio
import logging
import shutil
import signal
import tempfile
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from types import FrameType

import anyio
import anyio.to_thread
from fastapi import APIRouter, FastAPI
from fastapi.staticfiles import StaticFiles

import pkmcheck

from . import jobs, openapi, problems
from .batches import BatchRunner, open_store
from .catalog import MachineCatalog
from .deps import ApiKeyDep, Services
from .guard import SiteGuardMiddleware
from .metrics import Metrics
from .middleware import (
    BodyLimitMiddleware,
    HeadAsGetMiddleware,
    MetricsMiddleware,
    RouteTemplates,
)
from .pool import WorkerPool
from .routes import batch, health, kinematics, machines, programs, web
from .settings import Settings, get_settings

__all__ = ["create_app"]

log = logging.getLogger("pkmcheck.service")

DESCRIPTION = """\
Certified validation of G-code toolpaths for machine tools whose XY table is a planar
parallel mechanism (2-PRR). Send a program; get a line-by-line report of every place
where the path leaves the useful zone or the velocity-amplification bounds, and the
joint trajectory. Every error is `application/problem+json` (RFC 9457).
"""


def stop_before_cut(pool: WorkerPool, shutdown_timeout_s: float) -> None:
    """On SIGTERM or SIGINT, stop the pool's running computations shortly before uvicorn's
    graceful shutdown (``PKMCHECK_SHUTDOWN_TIMEOUT_S``) would cut their connections, so
    that their clients get a 503 with ``Retry-After`` instead of no answer at all.

    uvicorn's own handler is kept (called first): it stops accepting connections and
    waits for the requests in progress. The pool is stopped ``grace`` seconds later,
    leaving the rest of the timeout (at most 1 s) for the 503s to be written. Only in
    the main thread, where signal handlers can be set (not under a test client).
    """
    if threading.current_thread() is not threading.main_thread():
        return
    loop = asyncio.get_running_loop()
    grace = shutdown_timeout_s - min(1.0, shutdown_timeout_s / 2)

    def on_signal(signum: int, frame: FrameType | None) -> None:
        handler = previous[signum]
        if callable(handler):
            handler(signum, frame)
        loop.call_soon_threadsafe(loop.call_later, grace, pool.stop)

    previous = {int(sig): signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)}
    for sig in previous:
        signal.signal(sig, on_signal)


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the application (``settings`` default to the environment's ``PKMCHECK_*``)."""
    settings = settings or get_settings()
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        catalog = MachineCatalog(settings.machines_dir)
        # The large answers' files: a folder of this process, gone with it.
        spool = tempfile.mkdtemp(prefix="pkmcheck-answers-", dir=settings.spool_dir)
        config = {"machines": catalog.worker_config(), "limits": jobs.limits(settings),
                  "spool_dir": spool}
        pool = WorkerPool(
            size=settings.max_concurrent,
            timeout_s=settings.request_timeout_s,
            retry_after_s=settings.retry_after_s,
            queue_size=settings.queue_size,
            queue_timeout_s=settings.queue_timeout_s,
            memory_limit_mb=settings.worker_memory_mb,
            restart_backoff_s=settings.worker_restart_backoff_s,
            start_attempts=settings.worker_start_attempts,
            initializer=jobs.init_worker,
            init_arg=config,
        )
        # the batches accepted before a restart resume (a thread of this process)
        store = open_store(settings.batch_store,
                           Path(settings.spool_dir or tempfile.gettempdir()))
        batches = BatchRunner(store, settings.batch_scheduler or None, settings.batch_workers,
                              max_motions=settings.max_motions, max_lines=settings.max_lines)
        batches.start()
        services = Services(settings=settings, catalog=catalog, metrics=metrics, pool=pool,
                            batches=batches)
        app.state.services = services

        async def prepare_inline() -> None:
            services.inline = await anyio.to_thread.run_sync(jobs.init_inline, config)

        async with anyio.create_task_group() as tg:
            tg.start_soon(pool.start)
            if settings.inline_max_bytes:
                # Small validations may run here: the same machines and zones as the
                # workers, prepared while they start.
                tg.start_soon(prepare_inline)
        log.info("pkmcheck service ready: %d worker processes", pool.size)
        stop_before_cut(pool, settings.shutdown_timeout_s)
        try:
            yield
        finally:
            log.info("pkmcheck service shutting down: stopping %d worker processes", pool.size)
            await anyio.to_thread.run_sync(batches.stop)
            await pool.close()
            shutil.rmtree(spool, ignore_errors=True)

    app = FastAPI(
        title="pkmcheck",
        version=pkmcheck.__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
        # Swagger UI from the swagger-ui-bundle package (served below), never a CDN: the
        # docs work offline. ReDoc has no such package: off.
        docs_url=None,
        redoc_url=None,
    )
    # The dependencies read these (explicit settings of a test or an embedding
    # application win over the environment everywhere, not only for what is built here).
    app.state.settings = settings
    problems.install(app)
    openapi.install(app)

    app.include_router(health.router)
    app.include_router(web.router)
    app.mount("/static", StaticFiles(directory=web.STATIC_DIR), name="static")
    app.mount("/docs-assets", StaticFiles(directory=web.SWAGGER_UI_DIR), name="docs-assets")
    v1 = APIRouter(prefix="/v1", dependencies=[ApiKeyDep])
    v1.include_router(programs.router)
    v1.include_router(machines.router)
    v1.include_router(kinematics.router)
    v1.include_router(batch.router)
    app.include_router(v1)

    # add_middleware wraps what is already there: the metrics, added last, see the 413s
    # and the guard's 403s and 503s.
    app.add_middleware(HeadAsGetMiddleware)
    app.add_middleware(
        SiteGuardMiddleware,
        allowed_hosts=settings.allowed_hosts,
        allowed_origins=settings.allowed_origins,
        retry_after_s=settings.retry_after_s,
    )
    # Outside the guard: a declared length over the limit is 413 whatever the load.
    app.add_middleware(
        BodyLimitMiddleware, limit=settings.max_upload_bytes, timeout_s=settings.body_timeout_s
    )
    templates = RouteTemplates(
        [path for route in app.routes if isinstance(path := getattr(route, "path", None), str)]
        + list(app.openapi()["paths"])
    )
    app.add_middleware(MetricsMiddleware, metrics=metrics, templates=templates)
    return app

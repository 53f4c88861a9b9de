"""The FastAPI application: :func:`create_app` wires settings, services, routes, errors.

``pkmcheck serve`` runs ``uvicorn pkmcheck_service.app:create_app --factory``. The lifespan
builds the machine catalog and starts the worker processes; it stops them at shutdown.
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import anyio
import anyio.to_thread
from fastapi import APIRouter, FastAPI
from fastapi.staticfiles import StaticFiles

import pkmcheck

from . import jobs, openapi, problems
from .catalog import MachineCatalog
from .deps import ApiKeyDep, Services
from .guard import SiteGuardMiddleware
from .metrics import Metrics
from .middleware import BodyLimitMiddleware, MetricsMiddleware, RouteTemplates
from .pool import WorkerPool
from .routes import health, kinematics, machines, programs, web
from .settings import Settings, get_settings

__all__ = ["create_app"]

log = logging.getLogger("pkmcheck.service")

DESCRIPTION = """\
Certified validation of G-code toolpaths for machine tools whose XY table is a planar
parallel mechanism (2-PRR). Send a program; get a line-by-line report of every place
where the path leaves the useful zone or the velocity-amplification bounds, and the
joint trajectory. Every error is `application/problem+json` (RFC 9457).
"""


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the application (``settings`` default to the environment's ``PKMCHECK_*``)."""
    settings = settings or get_settings()
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        catalog = MachineCatalog(settings.machines_dir)
        config = {"machines": catalog.worker_config(), "limits": jobs.limits(settings)}
        pool = WorkerPool(
            size=settings.max_concurrent,
            timeout_s=settings.request_timeout_s,
            retry_after_s=settings.retry_after_s,
            queue_size=settings.queue_size,
            queue_timeout_s=settings.queue_timeout_s,
            memory_limit_mb=settings.worker_memory_mb,
            initializer=jobs.init_worker,
            init_arg=config,
        )
        app.state.services = Services(
            settings=settings, catalog=catalog, metrics=metrics, pool=pool
        )
        async with anyio.create_task_group() as tg:
            tg.start_soon(pool.start)
            if settings.inline_max_bytes:
                # Small validations may run here: the same machines and zones as the
                # workers, prepared while they start.
                tg.start_soon(anyio.to_thread.run_sync, jobs.init_inline, config)
        log.info("pkmcheck service ready: %d worker processes", pool.size)
        try:
            yield
        finally:
            await pool.close()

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
    app.include_router(v1)

    # add_middleware wraps what is already there: the metrics, added last, see the 413s
    # and the guard's 403s and 503s.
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

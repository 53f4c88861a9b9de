"""``/healthz``, ``/readyz`` and ``/metrics``: answered on the event loop, never queued."""

from __future__ import annotations

from fastapi import APIRouter
from starlette.responses import JSONResponse, Response

import pkmcheck

from ..deps import ServicesDep
from ..metrics import CONTENT_TYPE
from ..schemas import Health, Readiness

router = APIRouter(tags=["operations"])


@router.get(
    "/healthz",
    response_model=Health,
    summary="Liveness: the process answers and its worker pool can recover",
    responses={503: {"model": Health, "description": "the worker pool cannot recover"}},
)
async def healthz(services: ServicesDep) -> Response:
    """200 while the process runs, even when every worker is busy or some are being
    replaced; 503 when no worker process is ready and the last
    ``PKMCHECK_WORKER_START_ATTEMPTS`` starts in a row failed, so that an orchestrator
    restarts the service (the pool keeps trying meanwhile)."""
    pool = services.pool
    pool.check()
    if pool.healthy:
        body = Health(status="ok", version=pkmcheck.__version__)
        return JSONResponse(body.model_dump(exclude_none=True))
    detail = (
        f"no worker process is ready and the last {pool.start_failures} starts failed "
        "(PKMCHECK_WORKER_START_ATTEMPTS); restart the service"
    )
    body = Health(status="failing", version=pkmcheck.__version__, detail=detail)
    return JSONResponse(body.model_dump(), status_code=503)


@router.get(
    "/readyz",
    response_model=Readiness,
    summary="Readiness: every worker process is up",
    responses={503: {"model": Readiness, "description": "worker processes still starting"}},
)
async def readyz(services: ServicesDep) -> Response:
    """200 once every worker process has started; 503 while some are (re)starting
    (a process found dead, or dead before it was ready, is replaced, so the answer is
    503 until its successor is up)."""
    pool = services.pool
    pool.check()
    ready = pool.starting == 0 and pool.ready >= pool.size
    body = Readiness(
        status="ready" if ready else "starting",
        workers=pool.size,
        busy=pool.busy,
        ready=pool.ready,
        starting=pool.starting,
        start_failures=pool.start_failures,
    )
    return JSONResponse(body.model_dump(), status_code=200 if ready else 503)


@router.get(
    "/metrics",
    summary="Prometheus metrics",
    response_class=Response,
    responses={200: {"content": {"text/plain": {"schema": {"type": "string"}}}}},
)
async def metrics(services: ServicesDep) -> Response:
    """Requests and latencies by route and status, programs and lines validated,
    violations by kind, jobs running and refused (Prometheus text format)."""
    return Response(services.metrics.exposition(), media_type=CONTENT_TYPE)

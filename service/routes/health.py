"""``/healthz``, ``/readyz`` and ``/metrics``: answered on the event loop, never queued."""

from __future__ import annotations

from fastapi import APIRouter
from starlette.responses import JSONResponse, Response

import pkmcheck

from ..deps import ServicesDep
from ..metrics import CONTENT_TYPE
from ..schemas import Health, Readiness

router = APIRouter(tags=["operations"])


@router.get("/healthz", response_model=Health, summary="Liveness: the process answers")
async def healthz() -> Health:
    """Always 200 while the process runs, even when every worker is busy."""
    return Health(status="ok", version=pkmcheck.__version__)


@router.get(
    "/readyz",
    response_model=Readiness,
    summary="Readiness: every worker process is up",
    responses={503: {"model": Readiness, "description": "worker processes still starting"}},
)
async def readyz(services: ServicesDep) -> Response:
    """200 once every worker process has started; 503 while some are (re)starting
    (a process found dead is replaced, so the answer is 503 until its successor is up)."""
    pool = services.pool
    pool.check()
    ready = pool.starting == 0 and pool.idle + pool.busy >= pool.size
    body = Readiness(status="ready" if ready else "starting", workers=pool.size, busy=pool.busy)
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

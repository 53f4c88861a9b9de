"""``/v1/kinematics``: inverse and forward kinematics of a machine, vectorized."""

from __future__ import annotations

from fastapi import APIRouter
from starlette.responses import Response

from .. import jobs
from ..deps import JsonBodyDep, RunnerDep
from ..openapi import request_body
from ..problems import problem_responses
from ..schemas import ForwardRequest, ForwardResponse, InverseRequest, InverseResponse

router = APIRouter(prefix="/kinematics", tags=["kinematics"])

_ERRORS = problem_responses(400, 401, 413, 415, 503, 504)


@router.post(
    "/inverse",
    summary="Joints of table points",
    response_class=Response,
    responses={200: {"model": InverseResponse, "description": "joints and λ"}, **_ERRORS},
    openapi_extra=request_body(InverseRequest),
)
async def inverse(body: JsonBodyDep, run: RunnerDep) -> Response:
    """``{"machine", "points": [[x, y], ...]}`` (base frame, mm) → joints, reachability,
    λ and ``det A / (L1 L2)`` at each point (``null`` where unreachable)."""
    return run.response(await run(jobs.inverse_job, body))


@router.post(
    "/forward",
    summary="Table points of joint values",
    response_class=Response,
    responses={200: {"model": ForwardResponse, "description": "points and λ"}, **_ERRORS},
    openapi_extra=request_body(ForwardRequest),
)
async def forward(body: JsonBodyDep, run: RunnerDep) -> Response:
    """``{"machine", "joints": [[rho1, rho2], ...]}`` (mm) → table points in the machine's
    assembly mode, whether it assembles, λ and ``det A / (L1 L2)`` there."""
    return run.response(await run(jobs.forward_job, body))

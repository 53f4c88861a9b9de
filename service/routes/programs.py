"""``/v1/validate``, ``/v1/trajectory`` and ``/v1/plot``: a G-code program in; a report, a
trajectory or a picture out."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header
from starlette.responses import Response

from pkmcheck.report import Report

from .. import jobs
from ..deps import ProgramInputDep, RunnerDep, answer_response
from ..negotiation import plot_formats, trajectory_formats
from ..openapi import request_body
from ..problems import problem_responses
from ..schemas import ValidateForm, ValidateRequest

router = APIRouter(tags=["programs"])

_ERRORS = problem_responses(400, 401, 413, 415, 422, 503, 504)
_BODY = request_body(ValidateRequest, ValidateForm)


@router.post(
    "/validate",
    summary="Validate a program on a machine",
    response_class=Response,
    responses={
        200: {"model": Report, "description": "the report; `ok` says whether it is valid"},
        **_ERRORS,
    },
    openapi_extra=_BODY,
)
async def validate(raw: ProgramInputDep, run: RunnerDep) -> Response:
    """Interpret the program as LinuxCNC would and prove every motion valid on the machine,
    or report where it is not. 200 whether or not the program is valid."""
    return answer_response(await run(jobs.validate_job, raw))


@router.post(
    "/trajectory",
    summary="The joint trajectory of a program",
    response_class=Response,
    responses={
        200: {
            "description": "the joint trajectory (DESIGN §6)",
            "content": {
                "application/json": {"schema": {"type": "object"}},
                "text/csv": {"schema": {"type": "string"}},
                "text/x-gcode": {"schema": {"type": "string"}},
            },
        },
        **_ERRORS,
    },
    openapi_extra=_BODY,
)
async def trajectory(
    raw: ProgramInputDep,
    run: RunnerDep,
    accept: Annotated[str | None, Header(include_in_schema=False)] = None,
) -> Response:
    """The joint trajectory as JSON, CSV or a joint-space G-code program, chosen by the
    ``format`` field, else the Accept header (``application/json``, ``text/csv``,
    ``text/x-gcode``), else JSON."""
    formats = trajectory_formats(accept)
    return answer_response(await run(jobs.trajectory_job, raw, formats))


@router.post(
    "/plot",
    summary="The picture of a validated program",
    response_class=Response,
    responses={
        200: {
            "description": (
                "the toolpath on the machinable region (program coordinates) with the λ "
                "field, every violating stretch in red with its line number, and the path "
                "in joint space (as `pkmcheck validate --plot`)"
            ),
            "content": {
                "image/svg+xml": {"schema": {"type": "string"}},
                "image/png": {"schema": {"type": "string", "format": "binary"}},
            },
        },
        **_ERRORS,
    },
    openapi_extra=_BODY,
)
async def plot(
    raw: ProgramInputDep,
    run: RunnerDep,
    accept: Annotated[str | None, Header(include_in_schema=False)] = None,
) -> Response:
    """SVG or PNG, chosen by the ``format`` field, else the Accept header
    (``image/svg+xml``, ``image/png``), else SVG. Each violating stretch of the SVG is a
    group with the id ``violation-K`` (toolpath) and ``violation-K-joint`` (joint space),
    ``K`` its index in the report's violations."""
    return answer_response(await run(jobs.plot_job, raw, plot_formats(accept)))

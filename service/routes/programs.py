"""``/v1/validate``, ``/v1/trajectory``, ``/v1/plot``, ``/v1/fit`` and ``/v1/optimize``: a
G-code program in; a report, a trajectory, a picture, a placement or the program with
its feeds lowered out."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header
from starlette.responses import Response

from pkmcheck.fit import FitResult
from pkmcheck.formats import openapi_content
from pkmcheck.optimize.result import OptimizeResult
from pkmcheck.report import Report

from .. import jobs
from ..deps import ProgramInputDep, RunnerDep
from ..negotiation import plot_formats, trajectory_formats, wants_parts
from ..openapi import request_body
from ..problems import problem_responses
from ..schemas import FitForm, FitRequest, ValidateForm, ValidateRequest

router = APIRouter(tags=["programs"])

_ERRORS = problem_responses(400, 401, 413, 415, 422, 503, 504)
_BODY = request_body(ValidateRequest, ValidateForm)
#: ``Accept: multipart/mixed``: the JSON answer and the picture of one request.
_PARTS = {"multipart/mixed": {"schema": {
    "type": "string",
    "description": "two parts, each with its Content-Type and Content-Length: the JSON "
                   "answer (the report, or the placement), then the picture (SVG unless "
                   "`format` is png), or the application/problem+json that says why "
                   "there is none",
}}}


@router.post(
    "/validate",
    summary="Validate a program on a machine",
    response_class=Response,
    responses={
        200: {"model": Report, "description": "the report; `ok` says whether it is valid "
              "(a program with refused lines is reported too: `refused`, `unchecked`)"},
        **_ERRORS,
    },
    openapi_extra=_BODY,
)
async def validate(raw: ProgramInputDep, run: RunnerDep) -> Response:
    """Interpret the program as LinuxCNC would and prove every motion valid on the machine,
    or report where it is not. 200 whether or not the program is valid, and for a program
    with lines that cannot be interpreted when a motion of it can be checked: each such
    line is an error of kind ``gcode`` in ``refused``, and ``unchecked`` names the lines
    not checked after one whose effect is not known. 422 only when no motion can be
    checked. The other routes answer 422 for a program with any such line."""
    return run.response(await run.validate(raw))


@router.post(
    "/trajectory",
    summary="The joint trajectory of a program",
    response_class=Response,
    responses={
        200: {
            "description": "the joint trajectory",
            "content": openapi_content("trajectory"),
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
    return run.response(await run.streamed(jobs.trajectory_job, raw, formats))


@router.post(
    "/plot",
    summary="The picture of a validated program",
    response_class=Response,
    responses={
        200: {
            "description": (
                "the toolpath on the machinable region (program coordinates) with the λ "
                "field, every violating stretch in red (labelled with its line number where "
                "labels stay 40 px apart), the legends under the panels, and the path "
                "in joint space (as `pkmcheck validate --plot`); on a spatial machine the "
                "path's XY, XZ and YZ projections over the useful workspace's slices"
            ),
            "content": {**openapi_content("plot"), **_PARTS},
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
    ``K`` its index in the report's violations. With ``Accept: multipart/mixed``, the
    report (as ``/v1/validate`` answers it) and the picture of one validation, in two
    parts; where the program is too long to draw, a problem stands for the picture."""
    return run.response(await run(jobs.plot_job, raw, plot_formats(accept),
                                  wants_parts(accept)))


@router.post(
    "/fit",
    summary="Where to put the part so that the program runs",
    response_class=Response,
    responses={
        200: {
            "model": FitResult,
            "description": (
                "the G54 offset (and rotation) with the largest XY margin, the region of "
                "valid offsets and the certified report there; `fits` false with the least "
                "bad offset and a `reason` when nothing fits (or, with `format`, the picture)"
            ),
            "content": {**openapi_content("plot"), **_PARTS},
        },
        **_ERRORS,
    },
    openapi_extra=request_body(FitRequest, FitForm),
)
async def fit(
    raw: ProgramInputDep,
    run: RunnerDep,
    accept: Annotated[str | None, Header(include_in_schema=False)] = None,
) -> Response:
    """Search the G54 XY work offset (Z as ``offset`` gives it) that makes the program
    valid with the largest margin of ρ1, ρ2 to their limits; with ``rotate`` also the
    rotation about Z. 200 whether or not it fits. With ``Accept: multipart/mixed``, the
    result and its picture from one search, in two parts."""
    return run.response(await run(jobs.fit_job, raw, wants_parts(accept)))


@router.post(
    "/optimize",
    summary="The program with its feeds lowered where the joints cannot follow",
    response_class=Response,
    responses={
        200: {
            "model": OptimizeResult,
            "description": (
                "`holds` true: `program` is the program with F words lowered (only where "
                "a joint is over its limit under LinuxCNC's planner, on few lines, every "
                "other byte kept), with the cycle time before and after, the lines "
                "changed and the worst joint use after; `holds` false: `cannot_hold` "
                "lists the motions over a limit at any feed (a rapid, a ramp), and no "
                "program is given"
            ),
        },
        **_ERRORS,
    },
    openapi_extra=_BODY,
)
async def optimize(raw: ProgramInputDep, run: RunnerDep) -> Response:
    """Lower the program's F words so that every joint stays within its ``[JOINT_n]``
    velocity and acceleration limits (the ``ini`` field's, else the machine's
    ``dynamics``, else its defaults). 200 whether or not it can be made to hold."""
    return run.response(await run(jobs.optimize_job, raw))

"""``POST /v1/batch`` and ``GET /v1/batch/{id}``: every program on every machine, computed
on Dask after the answer (202), its status and results read from the batch store."""

from __future__ import annotations

from typing import Any

import anyio.to_thread
from fastapi import APIRouter, Request
from pydantic import ValidationError
from starlette.datastructures import UploadFile
from starlette.formparsers import MultiPartException
from starlette.requests import ClientDisconnect
from starlette.responses import JSONResponse

from pkmcheck.errors import LimitError, MachineError, from_validation_error
from pkmcheck.kinematics import MachineDescription, machine_from_mapping, parse_machine_text
from pkmcheck.pipeline import parse_vector

from ..batches import BatchRunner, StoredBatch, new_batch
from ..catalog import MachineCatalog
from ..deps import FORM_TYPE, JSON_TYPES, ServicesDep, _body, _is_json, _media_type
from ..openapi import request_body
from ..problems import (
    BadRequestError,
    BatchNotFoundError,
    ClientGoneError,
    ShuttingDownError,
    UnsupportedMediaTypeError,
    problem_responses,
)
from ..schemas import (
    BatchAccepted,
    BatchForm,
    BatchProgram,
    BatchRequest,
    BatchResult,
    BatchStatus,
)

router = APIRouter(tags=["batch"])

#: Most pairs one batch may hold: its status answer carries a report per pair.
MAX_PAIRS = 100_000

Machines = list[tuple[str, MachineDescription | str, MachineDescription]]


def _machine(spec: str | dict[str, Any], catalog: MachineCatalog, field: str,
             ) -> tuple[str, MachineDescription | str, MachineDescription]:
    """(name, what a task checks on, description) of a machine of the request: a
    built-in machine by its name (as ``pkmcheck validate`` loads it), any other as its
    description."""
    if isinstance(spec, dict):
        description = machine_from_mapping(spec, name=field)
        return description.name, description, description
    text = spec.strip()
    if text.startswith("{"):  # a description as JSON text (a form's field)
        description = parse_machine_text(text, fmt="json", name=field)
        return description.name, description, description
    entry = catalog.get(text)
    if entry is None:
        known = ", ".join(sorted(catalog.entries))
        raise MachineError("", f"unknown machine {text!r}; expected one of {known}",
                           source=field)
    return text, text if entry.source == "builtin" else entry.description, entry.description


def _from_json(body: bytes, catalog: MachineCatalog) -> tuple[BatchRequest, Machines]:
    try:
        request = BatchRequest.model_validate_json(body)
    except ValidationError as exc:
        raise from_validation_error(exc, whole="body") from None
    machines = [_machine(m, catalog, f"machines.{i}") for i, m in enumerate(request.machines)]
    return request, machines


async def _from_form(request: Request, limit: int) -> tuple[list[BatchProgram], list[str],
                                                            list[str]]:
    try:
        form = await request.form(max_part_size=limit)
    except MultiPartException as exc:
        raise BadRequestError("body", f"not a valid multipart form: {exc.message}") from None
    except ClientDisconnect:
        raise ClientGoneError() from None
    programs: list[BatchProgram] = []
    machines: list[str] = []
    offsets: list[str] = []
    try:
        for name, value in form.multi_items():
            if name == "program":
                if isinstance(value, UploadFile):
                    text = (await value.read()).decode("utf-8", errors="surrogateescape")
                    label = value.filename or f"program-{len(programs) + 1}"
                else:
                    text, label = value, f"program-{len(programs) + 1}"
                programs.append(BatchProgram(name=label, text=text))
            elif name in ("machine", "offset"):
                data = await value.read() if isinstance(value, UploadFile) else value
                text = data.decode("utf-8", errors="replace") if isinstance(data, bytes) else data
                (machines if name == "machine" else offsets).append(text)
            else:
                raise BadRequestError(name, f"unknown field '{name}'; expected program, "
                                      "machine, offset")
    finally:
        await form.close()
    if not programs:
        raise BadRequestError("program", "the form has no 'program' field (a G-code file)")
    return programs, machines or ["isotropic"], offsets


def _runner(services: ServicesDep) -> BatchRunner:
    if services.batches is None:
        raise ShuttingDownError(services.settings.retry_after_s)
    return services.batches


@router.post(
    "/batch",
    summary="Validate every program on every machine, after the answer",
    status_code=202,
    response_model=BatchAccepted,
    responses={202: {"description": "accepted and stored; `Location` is its status"},
               **problem_responses(400, 401, 413, 415, 503)},
    openapi_extra=request_body(BatchRequest, BatchForm),
)
async def post_batch(request: Request, services: ServicesDep) -> JSONResponse:
    """Store the batch (its programs' text, its machines' descriptions) and compute it on
    Dask, one task a program × machine (× offset) pair, as ``pkmcheck batch`` does; a
    restarted service resumes it. Each pair's report is that of ``POST /v1/validate``."""
    runner = _runner(services)
    media_type = _media_type(request)
    catalog = services.catalog
    if _is_json(media_type):
        body = await _body(request)
        parsed, machines = await anyio.to_thread.run_sync(_from_json, body, catalog)
        programs = parsed.programs
        offsets: list[tuple[float, float, float] | None] = list(parsed.offsets)
    elif media_type == FORM_TYPE:
        programs, machine_specs, offset_texts = await _from_form(
            request, services.settings.max_upload_bytes)
        machines = [_machine(m, catalog, f"machine.{i}") for i, m in enumerate(machine_specs)]
        offsets = [parse_vector(t.strip().removeprefix("[").removesuffix("]"), "offset")
                   for t in offset_texts]
    else:
        raise UnsupportedMediaTypeError(media_type, (*JSON_TYPES, FORM_TYPE))
    pairs = len(programs) * len(machines) * max(1, len(offsets))
    if pairs > MAX_PAIRS:
        raise LimitError("programs", f"{len(programs)} programs × {len(machines)} machines × "
                         f"{max(1, len(offsets))} offsets make {pairs:,} pairs, more than the "
                         f"{MAX_PAIRS:,} of one batch; send it as several",
                         limit=MAX_PAIRS, setting="the service's batch size")
    batch_id = await anyio.to_thread.run_sync(
        new_batch, runner.store, [(p.name, p.text) for p in programs], machines,
        offsets or [None])
    runner.submit(batch_id)
    location = f"/v1/batch/{batch_id}"
    answer = BatchAccepted(id=batch_id, status="queued", pairs=pairs, location=location)
    return JSONResponse(answer.model_dump(mode="json"), status_code=202,
                        headers={"Location": location})


def _status(batch: StoredBatch) -> BatchStatus:
    results = None
    if batch.status == "done":
        r = batch.request
        results = []
        index = 0
        for program in r["programs"]:
            for machine in r["machines"]:
                for offset in r["offsets"]:
                    row = batch.results.get(index, {"status": "failed", "ok": False,
                                                    "message": "not computed", "report": None})
                    results.append(BatchResult(program=program["name"], machine=machine["name"],
                                               offset=offset, **row))
                    index += 1
    done = len(batch.results)
    return BatchStatus(id=batch.id, status=batch.status, pairs=batch.total, done=done,
                       progress=done / batch.total if batch.total else 1.0, results=results)


@router.get(
    "/batch/{batch_id}",
    summary="The status of a batch, and its results once done",
    response_model=BatchStatus,
    responses=problem_responses(401, 404),
)
async def get_batch(batch_id: str, services: ServicesDep) -> BatchStatus:
    """Its status (``queued``, ``running``, ``done``), the pairs done so far and, once
    done, every pair's result with its report."""
    runner = _runner(services)
    batch = await anyio.to_thread.run_sync(runner.store.get, batch_id)
    if batch is None:
        raise BatchNotFoundError(batch_id)
    return await anyio.to_thread.run_sync(_status, batch)

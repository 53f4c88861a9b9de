"""Every error answer of the service, as ``application/problem+json`` (RFC 9457).

This module is the one place where errors become HTTP: :func:`install` registers the
exception handlers that turn

- :class:`~pkmcheck.errors.GcodeError` into 422 with ``errors: [{line, column, message}]``
  (a file that is not text, :class:`~pkmcheck.errors.NotTextError`, is the type
  ``not-text`` with its one error);
- :class:`~pkmcheck.errors.ToolTableError` into 400 naming the field ``tools``, with the
  same ``errors`` list;
- :class:`~pkmcheck.errors.MachineError` into 400 naming ``machine`` or ``machine.<field>``;
- :class:`~pkmcheck.errors.LimitError` into 413 naming the field and the limit;
- :class:`~pkmcheck.errors.OptionError` into 400 naming the option;
- FastAPI's request validation errors into 400 naming the first offending field;
- :class:`ServiceError` (limits, auth, busy, timeout, media types, a lost worker) into its
  status; a client that left (:class:`ClientGoneError`) gets nothing, recorded as 499;
- HTTP errors of the router (404, 405) into problems too;
- anything else into a bare 500 problem without a trace (the trace goes to the log).

The only problem built outside a handler is the 413 of the body-size middleware, which
answers before the application sees the request; it uses :func:`problem_bytes` too.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping, Sequence
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ConfigDict, Field
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import Response

from pkmcheck.errors import (
    GcodeError,
    IniError,
    LimitError,
    MachineError,
    NotTextError,
    OptionError,
    PkmcheckError,
    SourceError,
)

__all__ = [
    "PROBLEM_MEDIA_TYPE",
    "BadRequestError",
    "BatchNotFoundError",
    "BusyError",
    "ClientGoneError",
    "JobTimeoutError",
    "MemoryLimitError",
    "Problem",
    "ProblemError",
    "ServiceError",
    "ShuttingDownError",
    "UnauthorizedError",
    "UnsupportedMediaTypeError",
    "WorkerLostError",
    "install",
    "problem_bytes",
    "problem_responses",
    "problem_title",
    "status_title",
]

PROBLEM_MEDIA_TYPE = "application/problem+json"
_TYPE_BASE = "urn:pkmcheck:problem:"

log = logging.getLogger("pkmcheck.service")


class ProblemError(BaseModel):
    """One positioned error of a text input (a program or a tool table), 1-based."""

    line: int
    column: int
    message: str


class Problem(BaseModel):
    """An RFC 9457 problem details object, with pkmcheck's extension members."""

    model_config = ConfigDict(extra="allow")

    type: str = Field(description="URI naming the kind of problem")
    title: str
    status: int
    detail: str
    instance: str | None = Field(default=None, description="the request path")
    field: str | None = Field(
        default=None, description="the request field at fault (dotted path), when one is"
    )
    errors: list[ProblemError] | None = Field(
        default=None, description="every positioned error of a program or tool table"
    )


class ServiceError(Exception):
    """An error of the HTTP layer itself (limits, auth, media types, load).

    Parameters
    ----------
    status
        HTTP status.
    slug
        Last part of the problem type URI.
    detail
        One sentence for the client.
    headers
        Extra response headers (``Retry-After``, ``WWW-Authenticate``).
    extra
        Extension members of the problem.
    """

    def __init__(
        self,
        status: int,
        slug: str,
        detail: str,
        *,
        headers: Mapping[str, str] | None = None,
        extra: Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__(detail)
        self.status = status
        self.slug = slug
        self.detail = detail
        self.headers = dict(headers or {})
        self.extra = dict(extra or {})


class BadRequestError(ServiceError):
    """400 naming the request field at fault."""

    def __init__(self, field: str, detail: str) -> None:
        super().__init__(400, "bad-request", detail, extra={"field": field})


class UnauthorizedError(ServiceError):
    """401: no valid API key."""

    def __init__(self) -> None:
        super().__init__(
            401,
            "unauthorized",
            "a valid API key is required: send 'Authorization: Bearer KEY' or 'X-API-Key: KEY'",
            headers={"WWW-Authenticate": 'Bearer realm="pkmcheck"'},
        )


class UnsupportedMediaTypeError(ServiceError):
    """415: a body in a media type the endpoint does not read."""

    def __init__(self, got: str, expected: Sequence[str]) -> None:
        super().__init__(
            415,
            "unsupported-media-type",
            f"cannot read a body of type {got or '(none)'!r}; send " + " or ".join(expected),
        )


class BusyError(ServiceError):
    """503: the queue of waiting computations is full, or a request waited too long in it."""

    def __init__(self, detail: str, retry_after_s: int) -> None:
        super().__init__(503, "busy", detail, headers={"Retry-After": str(retry_after_s)})

    @classmethod
    def queue_full(cls, waiting: int, retry_after_s: int) -> BusyError:
        """Every process is busy and ``waiting`` requests already wait."""
        why = f"every worker process is busy and {waiting} requests are waiting"
        return cls(f"{why} (PKMCHECK_QUEUE_SIZE); retry later", retry_after_s)

    @classmethod
    def queue_timeout(cls, seconds: float, retry_after_s: int) -> BusyError:
        """The request waited ``seconds`` for a worker process without getting one."""
        why = f"no worker process was free within {seconds:g} s"
        return cls(f"{why} (PKMCHECK_QUEUE_TIMEOUT_S); retry later", retry_after_s)


class WorkerLostError(ServiceError):
    """503: the worker process running the computation died; the request can be retried."""

    def __init__(self, retry_after_s: int) -> None:
        super().__init__(
            503,
            "worker-lost",
            "the worker process running this request stopped unexpectedly; it is being "
            "replaced, retry the request",
            headers={"Retry-After": str(retry_after_s)},
        )


class ShuttingDownError(ServiceError):
    """503: the service is shutting down; the request was stopped or not started, and can
    be sent again (to this service once restarted, or to another replica)."""

    def __init__(self, retry_after_s: int) -> None:
        super().__init__(
            503,
            "shutting-down",
            "the service is shutting down and stopped this request; send it again",
            headers={"Retry-After": str(retry_after_s)},
        )


class MemoryLimitError(ServiceError):
    """413: the computation needed more memory than a worker process may use."""

    def __init__(self, limit_mb: int) -> None:
        super().__init__(
            413,
            "memory-limit",
            f"the computation needs more memory than the limit of {limit_mb} MiB per "
            "worker process (PKMCHECK_WORKER_MEMORY_MB); send a smaller program (for a "
            "trajectory, a larger tolerance gives fewer points)",
            extra={"field": "program", "limit": limit_mb},
        )


class BatchNotFoundError(ServiceError):
    """404: no batch has this identifier (or the store it was in is not this one)."""

    def __init__(self, batch_id: str) -> None:
        super().__init__(404, "batch-not-found", f"no batch {batch_id!r}: POST /v1/batch "
                         "answers with the Location of the one it accepts",
                         extra={"field": "batch_id"})


class ClientGoneError(ServiceError):
    """The client closed the connection before its answer: nothing is sent, the metrics
    record status 499 (as nginx does) and the computation is stopped."""

    def __init__(self) -> None:
        super().__init__(499, "client-closed-request", "the client closed the connection")


class JobTimeoutError(ServiceError):
    """504: the computation ran past ``PKMCHECK_REQUEST_TIMEOUT_S`` and was stopped."""

    def __init__(self, seconds: float) -> None:
        super().__init__(
            504,
            "timeout",
            f"the computation ran longer than {seconds:g} s (PKMCHECK_REQUEST_TIMEOUT_S) "
            "and was stopped",
        )


def _visible(value: Any) -> Any:
    """``value`` with the lone surrogates of its strings written out: a byte of the
    program that is not UTF-8 (read as U+DC80..U+DCFF) becomes ``\\xNN``, any other lone
    surrogate ``\\uNNNN``. JSON cannot carry them as text (a strict parser, this
    service's own, refuses the escape)."""
    if isinstance(value, str):
        try:
            value.encode("utf-8")
            return value
        except UnicodeEncodeError:
            try:
                return value.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
            except UnicodeEncodeError:
                return value.encode("utf-8", "backslashreplace").decode("utf-8")
    if isinstance(value, dict):
        return {k: _visible(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_visible(v) for v in value]
    return value


#: The two statuses RFC 9110 renamed, by their RFC 9110 names: Python's ``HTTPStatus``
#: gives the old ones before 3.13 ("Request Entity Too Large", "Unprocessable Entity"),
#: and a problem's ``title`` must not depend on the Python the service runs on.
_RENAMED_IN_RFC_9110 = {413: "Content Too Large", 422: "Unprocessable Content"}


def status_title(status: int) -> str:
    """The phrase of ``status`` (RFC 9110), the same on every Python version."""
    return _RENAMED_IN_RFC_9110.get(status) or HTTPStatus(status).phrase


#: The ``title`` of each problem type, in the words of the person who reads it (a
#: machinist at the page, a CAM developer at a log) rather than HTTP's reason phrases:
#: "Unprocessable Content" says nothing of a program. One title per type, as RFC 9457
#: asks; the ``detail`` says what this occurrence is.
_TITLES = {
    "gcode": "The program cannot be interpreted",
    "not-text": "Not a G-code text file",
    "tool-table": "The tool table cannot be read",
    "ini": "The INI file's dynamics cannot be used",
    "machine": "The machine description is not usable",
    "option": "An option of the request is not usable",
    "bad-request": "The request is not usable",
    "limit": "The request asks for more than the service allows",
    "payload-too-large": "The request is too large",
    "memory-limit": "The computation needs too much memory",
    "body-timeout": "The request body arrived too slowly",
    "unauthorized": "An API key is needed",
    "host": "This service does not answer for that host name",
    "origin": "Requests from that web page are not accepted",
    "unsupported-media-type": "The body is neither JSON nor a form",
    "busy": "The service is busy: retry later",
    "worker-lost": "The computation stopped unexpectedly: retry",
    "shutting-down": "The service is shutting down: retry",
    "timeout": "The computation took too long",
    "batch-not-found": "No batch has this identifier",
    "internal": "Something went wrong in the service",
}

#: Titles of the router's own answers (no pkmcheck type: ``about:blank``).
_STATUS_TITLES = {
    404: "Nothing here",
    405: "This method is not allowed here",
}


def problem_title(status: int, slug: str) -> str:
    """The ``title`` of a problem: its type's, else plain words for the status, else the
    status's phrase."""
    return _TITLES.get(slug) or _STATUS_TITLES.get(status) or status_title(status)


def problem_bytes(
    status: int,
    slug: str,
    detail: str,
    *,
    instance: str | None = None,
    **extra: Any,
) -> bytes:
    """The JSON text of a problem (also used by the ASGI middleware, before FastAPI)."""
    title = problem_title(status, slug)
    body: dict[str, Any] = {
        "type": "about:blank" if slug == "" else _TYPE_BASE + slug,
        "title": title,
        "status": status,
        "detail": detail,
    }
    if instance is not None:
        body["instance"] = instance
    body.update({k: v for k, v in extra.items() if v is not None})
    return json.dumps(_visible(body), allow_nan=False, separators=(",", ":")).encode()


def _response(
    request: Request,
    status: int,
    slug: str,
    detail: str,
    *,
    headers: Mapping[str, str] | None = None,
    **extra: Any,
) -> Response:
    return Response(
        content=problem_bytes(status, slug, detail, instance=request.url.path, **extra),
        status_code=status,
        media_type=PROBLEM_MEDIA_TYPE,
        headers=dict(headers or {}),
    )


def _diagnostics(exc: SourceError) -> list[dict[str, Any]]:
    return [{"line": d.line, "column": d.column, "message": d.message} for d in exc.diagnostics]


def _field_path(loc: Sequence[int | str]) -> str:
    # FastAPI prefixes the location with where it looked ("body", "query", "path").
    parts = [str(p) for p in loc]
    if parts and parts[0] in ("body", "query", "path", "header", "cookie"):
        parts = parts[1:]
    return ".".join(parts) or "body"


def library_problem(request: Request, exc: PkmcheckError) -> Response:
    """The problem answer of a library error (see the module docstring for the mapping)."""
    if isinstance(exc, NotTextError):
        return _response(
            request, 422, "not-text", exc.diagnostics[0].message, field="program",
            errors=_diagnostics(exc),
        )
    if isinstance(exc, GcodeError):
        n = len(exc.diagnostics)
        return _response(
            request,
            422,
            "gcode",
            f"the program cannot be interpreted: {n} error{'s' if n > 1 else ''}, "
            f"the first at line {exc.line}, column {exc.column}: {exc.diagnostics[0].message}",
            field="program",
            errors=_diagnostics(exc),
        )
    if isinstance(exc, IniError):  # the INI's dynamics: readable, but not usable
        return _response(
            request,
            422,
            "ini",
            f"the INI's dynamics cannot be used: line {exc.line}, column {exc.column}: "
            f"{exc.diagnostics[0].message}",
            field="ini",
            errors=_diagnostics(exc),
        )
    if isinstance(exc, SourceError):  # a tool table: an option of the request
        return _response(
            request,
            400,
            "tool-table",
            f"the tool table cannot be read: line {exc.line}, column {exc.column}: "
            f"{exc.diagnostics[0].message}",
            field="tools",
            errors=_diagnostics(exc),
        )
    if isinstance(exc, MachineError):
        field = "machine" + (f".{exc.field}" if exc.field else "")
        return _response(request, 400, "machine", f"bad machine: {exc.detail}", field=field)
    if isinstance(exc, LimitError):
        return _response(
            request, 413, "limit", str(exc), field=exc.option, limit=exc.limit,
            setting=exc.setting,
        )
    if isinstance(exc, OptionError):
        return _response(request, 400, "option", str(exc), field=exc.option)
    return _response(request, 400, "bad-request", str(exc))


def install(app: FastAPI) -> None:
    """Register the exception handlers that turn every error into a problem."""

    async def on_library_error(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, PkmcheckError)
        return library_problem(request, exc)

    async def on_service_error(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, ServiceError)
        if isinstance(exc, ClientGoneError):
            return Response(status_code=exc.status)  # for the metrics: nobody reads it
        return _response(
            request, exc.status, exc.slug, exc.detail, headers=exc.headers, **exc.extra
        )

    async def on_validation_error(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, RequestValidationError)
        errors = exc.errors()
        first = errors[0] if errors else {"loc": (), "msg": "invalid request"}
        field = _field_path(tuple(first.get("loc", ())))
        message = str(first.get("msg", "invalid value"))
        return _response(request, 400, "bad-request", f"{field}: {message}", field=field)

    async def on_http_error(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, StarletteHTTPException)
        detail = exc.detail if isinstance(exc.detail, str) else status_title(exc.status_code)
        return _response(request, exc.status_code, "", detail, headers=exc.headers)

    async def on_unexpected(request: Request, exc: Exception) -> Response:
        # A bug, never the client's input: log the trace, tell the client nothing of it.
        log.exception("unexpected error on %s %s", request.method, request.url.path)
        return _response(request, 500, "internal", "internal error; it has been logged")

    app.add_exception_handler(PkmcheckError, on_library_error)
    app.add_exception_handler(ServiceError, on_service_error)
    app.add_exception_handler(RequestValidationError, on_validation_error)
    app.add_exception_handler(StarletteHTTPException, on_http_error)
    app.add_exception_handler(Exception, on_unexpected)


def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` entries documenting problem answers of the given statuses."""
    out: dict[int | str, dict[str, Any]] = {}
    for status in statuses:
        entry: dict[str, Any] = {
            "description": status_title(status),
            "content": {PROBLEM_MEDIA_TYPE: {"schema": {"$ref": "#/components/schemas/Problem"}}},
        }
        if status == 503:
            entry["headers"] = {
                "Retry-After": {
                    "description": "seconds to wait before trying again",
                    "schema": {"type": "integer"},
                }
            }
        out[status] = entry
    return out

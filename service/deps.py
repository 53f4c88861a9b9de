"""FastAPI dependencies: settings, the application's services, API keys, request bodies.

Routes declare what they need with the ``Annotated`` aliases here (``SettingsDep``,
``ServicesDep``, ``ProgramInputDep``, ``JsonBodyDep``) and stay thin.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import hmac
import math
import os
import time
from collections.abc import Callable, Coroutine
from dataclasses import dataclass, field
from typing import Annotated, Any, TypeVar

import anyio
import anyio.to_thread
from fastapi import Depends, Request
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer
from starlette.datastructures import UploadFile
from starlette.formparsers import MultiPartException
from starlette.requests import ClientDisconnect
from starlette.responses import Response

from .batches import BatchRunner
from .catalog import MachineCatalog
from .jobs import Answer, JobContext, NotInline, RawProgramInput, validate_job
from .metrics import Metrics
from .pool import WorkerPool
from .problems import (
    BadRequestError,
    BusyError,
    ClientGoneError,
    JobTimeoutError,
    MemoryLimitError,
    ShuttingDownError,
    UnauthorizedError,
    UnsupportedMediaTypeError,
    WorkerLostError,
)
from .settings import Settings

__all__ = [
    "ApiKeyDep",
    "JsonBodyDep",
    "ProgramInputDep",
    "Runner",
    "RunnerDep",
    "Services",
    "ServicesDep",
    "SettingsDep",
    "answer_response",
]

T = TypeVar("T")



async def app_settings(request: Request) -> Settings:
    """The settings the application was built with (:func:`~.app.create_app`).

    A coroutine, as every dependency here: FastAPI runs a plain function in a thread,
    which costs more than the dependency itself on every request.
    """
    settings: Settings = request.app.state.settings
    return settings


SettingsDep = Annotated[Settings, Depends(app_settings)]


#: How long the service must have run no validation before a small one is answered in
#: the server process (:meth:`Services.validate`), s: longer than the gap between a
#: client's answer and its next request when it posts back to back.
INLINE_AFTER_IDLE_S = 0.02

#: The ``reason`` label of ``pkmcheck_jobs_rejected_total`` for each way a job is refused
#: or stopped.
_REJECTION_REASONS: dict[type[Exception], str] = {
    BusyError: "busy",
    JobTimeoutError: "timeout",
    WorkerLostError: "worker_lost",
    ShuttingDownError: "shutting_down",
    MemoryLimitError: "memory",
    ClientGoneError: "client_gone",
}


@dataclass
class Services:
    """What the application holds for its whole life (built by the lifespan)."""

    settings: Settings
    catalog: MachineCatalog
    metrics: Metrics
    pool: WorkerPool
    #: The thread that computes the accepted batches (``POST /v1/batch``).
    batches: BatchRunner | None = None
    #: Zone JSON and SVG of named machines, computed once each (machines do not change).
    zone_cache: dict[tuple[str, str], Any] = field(default_factory=dict)
    #: What small validations run on in this process (``PKMCHECK_INLINE_MAX_BYTES``): set
    #: by the lifespan once :func:`~.jobs.init_inline` has prepared it, ``None`` before.
    inline: JobContext | None = None
    #: When the last validation ended (monotonic clock, s).
    _last_validation_end: float = field(default=-math.inf, init=False)
    #: Whether a validation runs in this process now.
    _inline_running: bool = field(default=False, init=False)
    #: Spooled answers being sent now (:class:`SpooledResponse`).
    streams: int = field(default=0, init=False)

    def stream_room(self) -> None:
        """Raise 503 (:class:`BusyError`) when ``PKMCHECK_MAX_STREAMS`` spooled answers
        are being sent: before a trajectory is computed, so that it is not made for
        nothing."""
        if self.streams >= self.settings.max_streams:
            raise BusyError(
                f"{self.streams} large answers are being sent (PKMCHECK_MAX_STREAMS); "
                "retry later",
                self.settings.retry_after_s,
            )

    def open_stream(self) -> Callable[[], None]:
        """Count one more spooled answer being sent; returns what ends it (once)."""
        self.stream_room()
        self.streams += 1
        done = False

        def release() -> None:
            nonlocal done
            if not done:
                done = True
                self.streams -= 1

        return release

    async def compute(self, fn: Callable[..., T], *args: Any, request: Request | None = None) -> T:
        """Run the job ``fn(context, *args)`` in a worker process (``context`` its
        :class:`~.jobs.JobContext`), counting it in the metrics.

        With ``request``, a client that disconnects meanwhile stops the computation at
        once (its process is killed) and :class:`ClientGoneError` is raised.

        Raises what :meth:`WorkerPool.run` raises (503, 504, 413, library errors).
        """
        try:
            self.metrics.in_progress.inc()
            try:
                if request is None:
                    result = await self.pool.run_job(fn, *args)
                else:
                    result = await _unless_gone(request, self.pool.run_job(fn, *args))
            finally:
                self.metrics.in_progress.dec()
        except (
            BusyError,
            JobTimeoutError,
            WorkerLostError,
            MemoryLimitError,
            ClientGoneError,
            ShuttingDownError,
        ) as exc:
            self.metrics.rejected.labels(_REJECTION_REASONS[type(exc)]).inc()
            raise
        self._observe(result)
        return result

    def _observe(self, result: object) -> None:
        if isinstance(result, Answer) and result.stats is not None:
            st = result.stats
            self.metrics.observe_program(st.ok, st.lines, st.by_kind, motions=st.motions)

    def _may_inline(self, raw: RawProgramInput) -> bool:
        # 0 turns inline validation off: an empty form (0 bytes) must not pass for small,
        # this process has no machines then (jobs.init_inline never ran)
        return (
            self.inline is not None
            and self.settings.inline_max_bytes > 0
            and raw.nbytes <= self.settings.inline_max_bytes
            and not self._inline_running
            and self.pool.busy == 0
            and self.pool.waiting == 0
            and time.monotonic() - self._last_validation_end >= INLINE_AFTER_IDLE_S
        )

    async def validate(self, raw: RawProgramInput, request: Request | None = None) -> Answer:
        """``/v1/validate``: in a worker process, or in this one when it is small and the
        service idle (``PKMCHECK_INLINE_MAX_BYTES``, default 0: never).

        A body of at most that many bytes that arrives when no computation runs and
        none ended within ``INLINE_AFTER_IDLE_S`` is validated in a thread of this
        process, within the inline budgets of :func:`~.jobs.validate_job`. Anything
        else, or anything that validation declines (a trajectory, a machine sent whole,
        a program past those budgets or with errors), runs in a worker process with the
        service's own budgets, memory limit and timeout.

        A thread, not the event loop: a validation's time is not bounded by the
        program's size (20 motions far out of reach take most of a second to report),
        and the loop must keep answering. Only after idleness: the thread runs on the
        server's one core, and clients that post back to back or at once would
        otherwise be served one core's worth instead of one core per worker. Off by
        default: it saves only the hop to a worker (0.5-0.7 ms measured), and such a
        validation has no timeout, memory limit or cancellation.
        """
        try:
            if self.inline is not None and self._may_inline(raw):
                self.metrics.in_progress.inc()
                self._inline_running = True
                try:
                    answer = await anyio.to_thread.run_sync(
                        functools.partial(validate_job, self.inline, raw, inline=True)
                    )
                except NotInline:
                    pass
                else:
                    self.metrics.inline.inc()
                    self._observe(answer)
                    return answer
                finally:
                    self._inline_running = False
                    self.metrics.in_progress.dec()
            return await self.compute(validate_job, raw, request=request)
        finally:
            self._last_validation_end = time.monotonic()


async def _unless_gone(request: Request, work: Coroutine[Any, Any, T]) -> T:
    """``await work``, cancelled as soon as the client of ``request`` disconnects.

    Called once the body has been read: the next ASGI message is the disconnect.
    """

    async def disconnected() -> None:
        while (await request.receive())["type"] != "http.disconnect":
            pass

    job = asyncio.ensure_future(work)
    watcher = asyncio.ensure_future(disconnected())
    try:
        await asyncio.wait({job, watcher}, return_when=asyncio.FIRST_COMPLETED)
    finally:
        watcher.cancel()
        if not job.done():
            job.cancel()  # the pool kills the job's process
            with contextlib.suppress(asyncio.CancelledError):
                await job
    if job.cancelled():
        raise ClientGoneError()
    return job.result()


#: Bytes read from a spooled answer's file and sent at a time.
STREAM_CHUNK_BYTES = 256 * 1024


class SpooledResponse(Response):
    """An answer streamed from the file a worker wrote (:class:`~.jobs.Answer` ``file``),
    deleted once sent, or once the client is gone, or if the sending fails.

    The server holds one chunk of it at a time: a client that reads slowly or not at all
    costs a file on disk, not memory, and is dropped after ``PKMCHECK_SEND_TIMEOUT_S``
    without progress (:class:`~.protocol.GuardedH11Protocol`). ``release`` is called once
    the answer is over, to free its place among ``PKMCHECK_MAX_STREAMS``.
    """

    def __init__(self, answer: Answer, release: Callable[[], None]) -> None:
        assert answer.file is not None
        super().__init__(media_type=answer.media_type, headers=answer.headers)
        self.headers["content-length"] = str(answer.size)
        self.path = answer.file
        self.release = release

    async def _send_file(self, send: Any) -> None:
        await send({"type": "http.response.start", "status": self.status_code,
                    "headers": self.raw_headers})
        with open(self.path, "rb") as file:  # read in threads below
            while chunk := await anyio.to_thread.run_sync(file.read, STREAM_CHUNK_BYTES):
                await send({"type": "http.response.body", "body": chunk, "more_body": True})
        await send({"type": "http.response.body", "body": b"", "more_body": False})

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        try:
            async with anyio.create_task_group() as tg:

                async def until_gone() -> None:
                    # the body was read: the next message is the disconnect (or the end)
                    while (await receive())["type"] != "http.disconnect":
                        pass
                    tg.cancel_scope.cancel()  # a client gone: nothing more to read

                tg.start_soon(until_gone)
                await self._send_file(send)
                tg.cancel_scope.cancel()
        except OSError:
            pass  # the client left while it was sent
        finally:
            with contextlib.suppress(OSError):
                os.unlink(self.path)
            self.release()


def answer_response(answer: Answer, services: Services | None = None) -> Response:
    """The HTTP response of a job's answer (Starlette adds ``charset=utf-8`` to text).

    A large answer comes as a file and is streamed from it (:class:`SpooledResponse`),
    counted among the ``services``' streams in progress; past ``PKMCHECK_MAX_STREAMS`` of
    them it is refused with 503 and its file deleted.
    """
    if answer.file is None:
        return Response(
            content=answer.content, media_type=answer.media_type, headers=answer.headers
        )
    if services is None:  # pragma: no cover - every route that may spool passes them
        raise RuntimeError("a spooled answer needs the services to count its stream")
    try:
        release = services.open_stream()
    except BusyError:
        with contextlib.suppress(OSError):
            os.unlink(answer.file)
        raise
    return SpooledResponse(answer, release)


async def get_services(request: Request) -> Services:
    """The application's :class:`Services`."""
    services: Services = request.app.state.services
    return services


ServicesDep = Annotated[Services, Depends(get_services)]


@dataclass(frozen=True)
class Runner:
    """Runs a job for one request: stopped when its client leaves (see :meth:`Services.compute`)."""

    services: Services
    request: Request

    async def __call__(self, fn: Callable[..., T], *args: Any) -> T:
        """The job ``fn(context, *args)`` in a worker process."""
        return await self.services.compute(fn, *args, request=self.request)

    async def validate(self, raw: RawProgramInput) -> Answer:
        """The validation of ``raw`` (:meth:`Services.validate`)."""
        return await self.services.validate(raw, request=self.request)

    async def streamed(self, fn: Callable[..., Answer], *args: Any) -> Answer:
        """``fn(*args)``, whose answer is spooled (a trajectory): refused with 503 before
        it is computed when ``PKMCHECK_MAX_STREAMS`` answers are being sent."""
        self.services.stream_room()
        return await self(fn, *args)

    def response(self, answer: Answer) -> Response:
        """The HTTP response of ``answer`` (:func:`answer_response`)."""
        return answer_response(answer, self.services)


async def get_runner(request: Request, services: ServicesDep) -> Runner:
    """The :class:`Runner` of this request."""
    return Runner(services, request)


RunnerDep = Annotated[Runner, Depends(get_runner)]

# auto_error=False: a missing key is ours to answer (401 problem), not FastAPI's 403.
_bearer = HTTPBearer(auto_error=False, description="Authorization: Bearer KEY")
_api_key = APIKeyHeader(name="X-API-Key", auto_error=False, description="X-API-Key: KEY")


async def require_api_key(
    settings: SettingsDep,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
    api_key: Annotated[str | None, Depends(_api_key)],
) -> None:
    """401 unless ``PKMCHECK_API_KEYS`` is empty or the request carries one of its keys."""
    if not settings.api_keys:
        return
    offered = [k for k in (bearer.credentials if bearer else None, api_key) if k]
    for key in offered:
        # compare_digest on every configured key: the time taken says nothing of the keys.
        if any(hmac.compare_digest(key.encode(), k.encode()) for k in settings.api_keys):
            return
    raise UnauthorizedError()


ApiKeyDep = Depends(require_api_key)

JSON_TYPES = ("application/json",)
FORM_TYPE = "multipart/form-data"


def _media_type(request: Request) -> str:
    return request.headers.get("content-type", "").split(";")[0].strip().lower()


def _is_json(media_type: str) -> bool:
    return media_type in JSON_TYPES or (
        media_type.startswith("application/") and media_type.endswith("+json")
    )


async def _body(request: Request) -> bytes:
    try:
        return await request.body()
    except ClientDisconnect:
        # The client left, or the body-size limit already answered 413: nobody reads this.
        raise ClientGoneError() from None


async def read_json_body(request: Request) -> bytes:
    """The raw JSON body (parsed later, in a worker process); 415 for another media type."""
    media_type = _media_type(request)
    if not _is_json(media_type):
        raise UnsupportedMediaTypeError(media_type, JSON_TYPES)
    return await _body(request)


async def read_program_input(request: Request, settings: SettingsDep) -> RawProgramInput:
    """A validation request as JSON or as a multipart form; 415 for anything else."""
    media_type = _media_type(request)
    if _is_json(media_type):
        return RawProgramInput(kind="json", body=await _body(request))
    if media_type != FORM_TYPE:
        raise UnsupportedMediaTypeError(media_type, (*JSON_TYPES, FORM_TYPE))
    try:
        # Form fields may be as large as the body (a tool table, a program sent as text).
        form = await request.form(max_part_size=settings.max_upload_bytes)
    except MultiPartException as exc:
        raise BadRequestError("body", f"not a valid multipart form: {exc.message}") from None
    except ClientDisconnect:
        raise ClientGoneError() from None
    program: bytes | None = None
    fields: dict[str, str] = {}
    try:
        for name, value in form.multi_items():
            if name in fields or (name == "program" and program is not None):
                # one value each: which of two would be the user's intent is a guess
                raise BadRequestError(name, f"the form has the field '{name}' more than "
                                      "once; send it once")
            if isinstance(value, UploadFile):
                data = await value.read()
                if name == "program":
                    program = data
                else:
                    fields[name] = data.decode("utf-8", errors="replace")
            elif name == "program":
                program = value.encode("utf-8", errors="surrogatepass")
            else:
                fields[name] = value
    finally:
        await form.close()
    if program is None:
        raise BadRequestError("program", "the form has no 'program' field (the G-code file)")
    return RawProgramInput(kind="form", program=program, fields=fields)


ProgramInputDep = Annotated[RawProgramInput, Depends(read_program_input)]
JsonBodyDep = Annotated[bytes, Depends(read_json_body)]

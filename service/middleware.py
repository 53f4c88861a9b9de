"""Pure ASGI middlewares: the body-size limit (413), the request metrics, and HEAD
answered as GET.

They are ASGI rather than ``BaseHTTPMiddleware`` because both must see the raw message
flow: the limit counts body bytes *as they arrive* (a client cannot make the server read
64 MiB before being told no), and the metrics must record the status actually sent.
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterable

import anyio
from starlette.routing import compile_path
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .metrics import Metrics
from .problems import PROBLEM_MEDIA_TYPE, problem_bytes

__all__ = ["BodyLimitMiddleware", "HeadAsGetMiddleware", "MetricsMiddleware", "RouteTemplates"]


class HeadAsGetMiddleware:
    """Answer ``HEAD`` wherever ``GET`` is answered, with the same status and headers.

    FastAPI's routes declared with ``get`` take no ``HEAD`` (405), although RFC 9110
    (section 9.3.2) asks for it and monitors and caches use it. The request is passed on
    as ``GET``; uvicorn sends no body in answer to a ``HEAD`` request whatever the
    application sends. The metrics, outside this middleware, still see ``HEAD``.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and scope["method"] == "HEAD":
            scope = {**scope, "method": "GET"}
        await self.app(scope, receive, send)


class BodyLimitMiddleware:
    """Answer 413 as soon as a request body is known to exceed ``limit`` bytes, and 408
    when it is not complete ``timeout_s`` after the request's headers.

    Known means: a ``Content-Length`` above the limit (answered before any byte of the
    body is read), or a running count of the received chunks that passes it (chunked
    uploads). The application then sees the client as gone, and whatever it tries to
    send is dropped: the 413 (or 408) is the whole answer.
    """

    def __init__(self, app: ASGIApp, limit: int, timeout_s: float = 60.0) -> None:
        self.app = app
        self.limit = limit
        self.timeout_s = timeout_s

    async def _reject(self, scope: Scope, send: Send, status: int = 413) -> None:
        if status == 413:
            body = problem_bytes(
                413,
                "payload-too-large",
                f"the request body exceeds the limit of {self.limit} bytes "
                "(PKMCHECK_MAX_UPLOAD_BYTES)",
                instance=scope.get("path"),
                limit=self.limit,
            )
        else:
            body = problem_bytes(
                408,
                "body-timeout",
                f"the request body did not arrive within {self.timeout_s:g} s "
                "(PKMCHECK_BODY_TIMEOUT_S)",
                instance=scope.get("path"),
                limit=self.timeout_s,
            )
        await send(
            {
                "type": "http.response.start",
                "status": status,
                "headers": [
                    (b"content-type", PROBLEM_MEDIA_TYPE.encode()),
                    (b"content-length", str(len(body)).encode()),
                    # The rest of the body will not be read: the connection cannot be reused.
                    (b"connection", b"close"),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        rejected = False
        started = False

        async def guarded_send(message: Message) -> None:
            nonlocal started
            if rejected:
                return  # the 413 was the answer; the app's late reply goes nowhere
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        async def reject(status: int = 413) -> None:
            nonlocal rejected
            if not started:
                await self._reject(scope, send, status)
            rejected = True

        declared = _content_length(scope)
        if declared is not None and declared > self.limit:
            await reject()

            async def gone() -> Message:
                return {"type": "http.disconnect"}

            # Let the router run (metrics want the route), as if the client had left.
            await self.app(scope, gone, guarded_send)
            return

        received = 0
        complete = False
        deadline = time.monotonic() + self.timeout_s

        async def counting_receive() -> Message:
            nonlocal received, complete
            if rejected:
                return {"type": "http.disconnect"}
            if complete:  # only the disconnect can come now: no deadline
                return await receive()
            with anyio.move_on_after(deadline - time.monotonic()):
                message = await receive()
                if message["type"] == "http.request":
                    received += len(message.get("body", b""))
                    complete = not message.get("more_body", False)
                    if received > self.limit:
                        await reject()
                        return {"type": "http.disconnect"}
                return message
            await reject(408)
            return {"type": "http.disconnect"}

        await self.app(scope, counting_receive, guarded_send)


def _content_length(scope: Scope) -> int | None:
    for name, value in scope.get("headers", ()):
        if name == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None
    return None


class RouteTemplates:
    """Maps a request path to the route template it matches (``/v1/machines/{name}``).

    The metrics label requests by template, not by path, so that one series stands for
    every machine name. Matching is done here from the templates the application
    declares rather than read back from the router's scope entries, whose shape is an
    implementation detail of the framework.
    """

    def __init__(self, templates: Iterable[str]) -> None:
        self._compiled: list[tuple[re.Pattern[str], str]] = [
            (compile_path(t)[0], t) for t in dict.fromkeys(templates)
        ]

    def __call__(self, path: str) -> str:
        """The template of ``path``, or ``"unmatched"``."""
        for regex, template in self._compiled:
            if regex.match(path):
                return template
        return "unmatched"


class MetricsMiddleware:
    """Count requests and time them, by route template, method and status."""

    def __init__(self, app: ASGIApp, metrics: Metrics, templates: RouteTemplates) -> None:
        self.app = app
        self.metrics = metrics
        self.templates = templates

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        status = 500  # what the client sees if the app fails before answering
        start = time.perf_counter()

        async def recording_send(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = int(message["status"])
            await send(message)

        try:
            await self.app(scope, receive, recording_send)
        finally:
            self.metrics.observe_request(
                self.templates(scope.get("path", "")),
                scope.get("method", ""),
                status,
                time.perf_counter() - start,
            )

"""Cross-site protection and admission, decided from the headers before any body is read.

- ``Host`` must be an allowed name (``PKMCHECK_ALLOWED_HOSTS``; by default, on a
  connection that arrived on a loopback address, only loopback names): a web page the
  user opens cannot reach a service on localhost through DNS rebinding. Else 403.
- A POST (or any unsafe method) whose ``Origin`` is neither the service's own nor in
  ``PKMCHECK_ALLOWED_ORIGINS`` gets 403: multipart forms are CORS-simple, so without this
  any page could start jobs on a key-less service. Clients that send no ``Origin``
  (curl, CAM tools) are not browsers and pass.
- Every answer carries ``X-Content-Type-Options: nosniff`` and a frame policy; the page
  (``/``) also a Content-Security-Policy that allows only its own scripts.
- A computation request that would find the queue of the worker pool full gets 503 with
  ``Retry-After`` before its body is read (the connection is then closed).
"""

from __future__ import annotations

import ipaddress
from collections.abc import Iterable
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .problems import PROBLEM_MEDIA_TYPE, BusyError, problem_bytes

__all__ = ["SiteGuardMiddleware"]

#: Names a loopback service answers by default.
LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "[::1]", "::1", "localhost.localdomain"})
_SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
#: The page's own scripts and styles only; SVG pictures are inlined (their style
#: attributes need 'unsafe-inline' styles, never scripts); downloads are blob: URLs.
PAGE_CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; connect-src 'self'; object-src 'none'; base-uri 'none'; "
    "form-action 'self'; frame-ancestors 'none'"
)
_COMMON_HEADERS = [
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
]
#: Routes whose POST runs a computation in the worker pool.
_COMPUTE_PREFIX = "/v1/"


def _header(scope: Scope, name: bytes) -> str | None:
    for key, value in scope.get("headers", ()):
        if key == name:
            return str(value.decode("latin-1"))
    return None


def _host_name(host: str) -> str:
    host = host.strip().lower()
    if host.startswith("["):  # [::1]:8000
        return host[: host.find("]") + 1] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


def _is_loopback(address: str) -> bool:
    try:
        return ipaddress.ip_address(address).is_loopback
    except ValueError:
        return False


class SiteGuardMiddleware:
    """See the module docstring. ``allowed_hosts`` may hold ``*`` (any name)."""

    def __init__(
        self,
        app: ASGIApp,
        allowed_hosts: Iterable[str],
        allowed_origins: Iterable[str],
        retry_after_s: int,
    ) -> None:
        self.app = app
        self.allowed_hosts = frozenset(_host_name(h) if h != "*" else h for h in allowed_hosts)
        self.allowed_origins = frozenset(o.rstrip("/").lower() for o in allowed_origins)
        self.retry_after_s = retry_after_s

    def _host_allowed(self, scope: Scope, host: str) -> bool:
        name = _host_name(host)
        if self.allowed_hosts:
            return "*" in self.allowed_hosts or name in self.allowed_hosts
        server = scope.get("server")
        if server and _is_loopback(str(server[0])):
            return name in LOOPBACK_NAMES
        return True

    def _origin_allowed(self, host: str, origin: str) -> bool:
        origin = origin.strip().rstrip("/").lower()
        if origin in self.allowed_origins:
            return True
        _, sep, netloc = origin.partition("://")
        return bool(sep) and netloc == host.strip().lower()

    def _cross_site(self, scope: Scope, host: str) -> tuple[str, str, str] | None:
        """``(slug, detail, field)`` of a 403 for a foreign Host or Origin, else None."""
        if not self._host_allowed(scope, host):
            name = _host_name(host)
            detail = f"this service does not answer for the host {name!r}"
            return "host", detail + " (PKMCHECK_ALLOWED_HOSTS)", "Host"
        origin = _header(scope, b"origin")
        if scope.get("method", "GET") in _SAFE_METHODS or origin is None:
            return None
        if self._origin_allowed(host, origin):
            return None
        detail = f"requests from the web origin {origin!r} are not accepted"
        return "origin", detail + " (PKMCHECK_ALLOWED_ORIGINS)", "Origin"

    async def _refuse(
        self, scope: Scope, send: Send, status: int, slug: str, detail: str, **extra: Any
    ) -> None:
        headers = dict(extra.pop("headers", {}))
        body = problem_bytes(status, slug, detail, instance=scope.get("path"), **extra)
        raw = [
            (b"content-type", PROBLEM_MEDIA_TYPE.encode()),
            (b"content-length", str(len(body)).encode()),
            (b"connection", b"close"),
            *[(k.lower().encode(), v.encode()) for k, v in headers.items()],
            *_COMMON_HEADERS,
        ]
        await send({"type": "http.response.start", "status": status, "headers": raw})
        await send({"type": "http.response.body", "body": body})

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        host = _header(scope, b"host") or ""
        refusal = self._cross_site(scope, host)
        if refusal is not None:
            slug, detail, field = refusal
            await self._refuse(scope, send, 403, slug, detail, field=field)
            return
        method = scope.get("method", "GET")
        path = scope.get("path", "")
        if method == "POST" and path.startswith(_COMPUTE_PREFIX):
            services = getattr(scope["app"].state, "services", None) if "app" in scope else None
            if services is not None and not services.pool.has_room():
                busy = BusyError.queue_full(services.pool.waiting, self.retry_after_s)
                services.metrics.rejected.labels("busy").inc()
                await self._refuse(
                    scope, send, 503, busy.slug, busy.detail, headers=busy.headers
                )
                return
        page = path == "/" or path.startswith("/static/")

        async def secured_send(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", ()))
                headers += _COMMON_HEADERS
                if page:
                    headers.append((b"content-security-policy", PAGE_CSP.encode()))
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, secured_send)

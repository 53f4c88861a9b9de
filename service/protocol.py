"""uvicorn's HTTP/1.1 protocol with a deadline on a request's headers.

uvicorn closes a kept-alive connection that stays idle, but a client that sends a byte of
its headers every second keeps a connection (and a file descriptor) forever. Here every
connection must deliver the complete headers of each request within ``header_timeout_s``
of the connection being made or of the previous answer being sent; otherwise it is
closed. (The body has its own deadline, in :class:`~.middleware.BodyLimitMiddleware`.)
"""

from __future__ import annotations

import asyncio

from uvicorn.protocols.http.h11_impl import H11Protocol

from .settings import get_settings

__all__ = ["GuardedH11Protocol"]


class GuardedH11Protocol(H11Protocol):
    """:class:`H11Protocol` that closes a connection whose request headers are late.

    The deadline is ``PKMCHECK_HEADER_TIMEOUT_S``, read from the settings of the process
    (a plain class, so that uvicorn's worker processes can import it by name).
    """

    _header_timer: asyncio.TimerHandle | None = None

    def _arm(self) -> None:
        self._disarm()
        timeout = get_settings().header_timeout_s
        self._header_timer = self.loop.call_later(timeout, self._too_slow)

    def _disarm(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _too_slow(self) -> None:
        self._header_timer = None
        if not self.transport.is_closing():
            self.transport.close()

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        before = self.cycle
        super().data_received(data)
        if self.cycle is not before:  # the headers of a new request are complete
            self._disarm()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if not self.transport.is_closing():
            self._arm()


"""uvicorn's HTTP/1.1 protocol with a deadline on a request's headers, and one on an
answer's progress.

uvicorn closes a kept-alive connection that stays idle, but a client that sends a byte of
its headers every second keeps a connection (and a file descriptor) forever. Here every
connection must deliver the complete headers of each request within ``header_timeout_s``
of the connection being made or of the previous answer being sent; otherwise it is
closed. (The body has its own deadline, in :class:`~.middleware.BodyLimitMiddleware`.)

A client that stops reading an answer (its socket buffers full) for
``send_timeout_s`` is dropped: its connection is aborted, and the answer's file deleted.

A request that is not valid HTTP/1.1 (a bad request line, a header without a colon, a
``Content-Length`` that is not a number) gets its 400 as ``application/problem+json``
like every other error of the service, with h11's sentence naming what was wrong,
instead of uvicorn's ``text/plain`` "Invalid HTTP request received.".

A response's head and body leave in one write (:class:`_WritesOfOneTurn`).
"""

from __future__ import annotations

import asyncio
import socket
import struct
from typing import Any

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

from .problems import PROBLEM_MEDIA_TYPE, problem_bytes, status_title
from .settings import get_settings

__all__ = ["GuardedH11Protocol"]


class _WritesOfOneTurn:
    """A connection's transport whose writes made in one turn of the event loop leave as
    one ``write``, at the end of the turn.

    uvicorn writes a response's head and its body separately: a second ``send`` system
    call for every answer, and a second wake-up of the client, which reads the head
    before the body is there (11 of 40 first reads held a whole small answer). The time
    saved is small: on the one-client benchmark, alternated runs gave medians of 2.67
    against 2.72 ms for a small answer and 6.68 against 6.96 ms for pocket-mm, within
    this host's noise. A streamed answer's pieces come in separate turns and leave as
    they came. Closing sends what is held first; everything else is the transport's.
    """

    def __init__(self, transport: asyncio.Transport, loop: asyncio.AbstractEventLoop) -> None:
        self._transport = transport
        self._loop = loop
        self._held: list[bytes] = []

    def write(self, data: bytes) -> None:
        if not data:
            return
        if not self._held:
            self._loop.call_soon(self.flush)
        self._held.append(data)

    def flush(self) -> None:
        if self._held:
            data = b"".join(self._held)
            self._held.clear()
            self._transport.write(data)

    def close(self) -> None:
        self.flush()
        self._transport.close()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._transport, name)


class GuardedH11Protocol(H11Protocol):
    """:class:`H11Protocol` that closes a connection whose request headers are late, and
    answers a request that is not valid HTTP/1.1 with a problem.

    The deadline is ``PKMCHECK_HEADER_TIMEOUT_S``, read from the settings of the process
    (a plain class, so that uvicorn's worker processes can import it by name).
    """

    _header_timer: asyncio.TimerHandle | None = None
    _stall_timer: asyncio.TimerHandle | None = None
    _bad_request: h11.RemoteProtocolError | None = None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._h11_next_event = self.conn.next_event
        self.conn.next_event = self._next_event  # type: ignore[method-assign]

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
        # after uvicorn's own set-up, which reads and pauses through the transport itself
        self.transport = _WritesOfOneTurn(transport, self.loop)  # type: ignore[assignment]
        self._arm()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        self._stall_clear()
        super().connection_lost(exc)

    def pause_writing(self) -> None:
        """The client's socket is full: it must take something within
        ``PKMCHECK_SEND_TIMEOUT_S``, or it is dropped (a client that stops reading
        would otherwise hold its answer, its file and its connection for ever)."""
        super().pause_writing()
        self._stall_clear()
        self._stall_timer = self.loop.call_later(get_settings().send_timeout_s, self._stalled)

    def resume_writing(self) -> None:
        self._stall_clear()
        super().resume_writing()

    def _stall_clear(self) -> None:
        if self._stall_timer is not None:
            self._stall_timer.cancel()
            self._stall_timer = None

    def _stalled(self) -> None:
        self._stall_timer = None
        if not self.transport.is_closing():
            sock = self.transport.get_extra_info("socket")
            if sock is not None:
                # A reset, not a FIN behind the megabytes the kernel still holds for a
                # client that does not read them: the memory is freed at once.
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            self.transport.abort()

    def data_received(self, data: bytes) -> None:
        before = self.cycle
        super().data_received(data)
        if self.cycle is not before:  # the headers of a new request are complete
            self._disarm()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if not self.transport.is_closing():
            self._arm()

    def _next_event(self) -> h11.Event | type[h11.NEED_DATA] | type[h11.PAUSED]:
        try:
            return self._h11_next_event()
        except h11.RemoteProtocolError as exc:
            # uvicorn's handler answers with a fixed sentence: keep h11's for the answer
            self._bad_request = exc
            raise

    def send_400_response(self, msg: str) -> None:
        exc = self._bad_request
        status = exc.error_status_hint if exc is not None else 400
        if not 400 <= status < 500:  # 501: a Transfer-Encoding h11 does not implement
            status = 400
        sentence = str(exc) if exc is not None and str(exc) else msg.rstrip(".")
        body = problem_bytes(
            status,
            "bad-request",
            f"the request is not valid HTTP/1.1 ({sentence}); expected a request line, "
            "headers of the form 'Name: value' and a Content-Length that is a number",
        )
        headers = [
            (b"content-type", PROBLEM_MEDIA_TYPE.encode()),
            (b"content-length", str(len(body)).encode()),
            (b"connection", b"close"),
        ]
        for event in (
            h11.Response(status_code=status, headers=headers, reason=status_title(status)),
            h11.Data(data=body),
            h11.EndOfMessage(),
        ):
            output = self.conn.send(event)
            if output is not None:
                self.transport.write(output)
        self.transport.close()

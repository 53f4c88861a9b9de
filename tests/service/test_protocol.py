"""The HTTP/1.1 protocol's writes: a response's head and body leave in one write."""

from __future__ import annotations

import asyncio
import socket
from typing import Any

from pkmcheck_service.protocol import _WritesOfOneTurn

from .conftest import Server


class _Recorder:
    """A transport that records what is written and closed."""

    def __init__(self) -> None:
        self.calls: list[Any] = []

    def write(self, data: bytes) -> None:
        self.calls.append(data)

    def close(self) -> None:
        self.calls.append("close")

    def is_closing(self) -> bool:
        return False


def test_the_writes_of_one_turn_leave_as_one_and_closing_sends_them_first() -> None:
    async def scenario() -> list[Any]:
        sent = _Recorder()
        transport = _WritesOfOneTurn(sent, asyncio.get_running_loop())  # type: ignore[arg-type]
        transport.write(b"HTTP/1.1 200 OK\r\n\r\n")
        transport.write(b"")
        transport.write(b"body")
        assert sent.calls == []  # held until the end of the turn
        await asyncio.sleep(0)
        assert sent.calls == [b"HTTP/1.1 200 OK\r\n\r\nbody"]
        await asyncio.sleep(0)  # nothing more: the turn's writes left once
        assert len(sent.calls) == 1
        transport.write(b"next")  # a later turn's write is its own
        await asyncio.sleep(0)
        transport.write(b"last")
        transport.close()  # what is held goes before the close
        assert transport.is_closing() is False  # the rest is the transport's
        await asyncio.sleep(0)
        return sent.calls

    assert asyncio.run(scenario()) == [
        b"HTTP/1.1 200 OK\r\n\r\nbody",
        b"next",
        b"last",
        "close",
    ]


def test_an_answer_arrives_whole_in_the_first_read(server: Server) -> None:
    # On loopback one write is one segment: the client's first read after it becomes
    # readable holds the head and the whole body. With the head and the body written
    # separately (uvicorn's way), 11 of 40 first reads held the whole answer.
    body = b'{"program": "G0 X1\\nM2\\n"}'
    request = (
        f"POST /v1/validate HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\n"
        f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n"
    ).encode() + body
    whole = 0
    with socket.create_connection(("127.0.0.1", server.port), timeout=30) as sock:
        for _ in range(40):
            sock.sendall(request)
            first = sock.recv(1 << 20)
            head, _, rest = first.partition(b"\r\n\r\n")
            assert head.startswith(b"HTTP/1.1 200 "), head
            size = next(
                int(line.split(b":")[1])
                for line in head.split(b"\r\n")
                if line.lower().startswith(b"content-length:")
            )
            whole += len(rest) == size
            while len(rest) < size:
                rest += sock.recv(1 << 20)
            assert b'"ok":true' in rest
    assert whole == 40

"""The upload limit at its boundary: a body of exactly ``PKMCHECK_MAX_UPLOAD_BYTES`` is
accepted, one byte more is 413, whether the length is declared or the body is chunked."""

from __future__ import annotations

import json
import socket

import pytest

from tests.service.conftest import API_KEYS, UPLOAD_LIMIT, Server

PROGRAM = b'{"program": "G21 G90\\nG0 X1 Y1\\nM30\\n"}'


def body_of(size: int) -> bytes:
    """A valid JSON request of exactly ``size`` bytes (padded with trailing spaces)."""
    assert size >= len(PROGRAM)
    body = PROGRAM + b" " * (size - len(PROGRAM))
    assert len(body) == size
    return body


def exchange(port: int, head: bytes, body: bytes) -> tuple[int, dict]:
    """Send one request on a raw socket; the status and the JSON body of the answer."""
    with socket.create_connection(("127.0.0.1", port), timeout=30.0) as sock:
        sock.sendall(head + body)
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = sock.recv(65536)
            assert chunk, data
            data += chunk
        raw_head, rest = data.split(b"\r\n\r\n", 1)
        lines = raw_head.decode("latin-1").split("\r\n")
        status = int(lines[0].split()[1])
        headers = {k.strip().lower(): v.strip() for k, v in (x.split(":", 1) for x in lines[1:])}
        if "content-length" in headers:
            while len(rest) < int(headers["content-length"]):
                chunk = sock.recv(65536)
                assert chunk
                rest += chunk
        else:  # chunked answer: read to the terminating chunk
            while not rest.endswith(b"0\r\n\r\n"):
                chunk = sock.recv(65536)
                assert chunk
                rest += chunk
            decoded, tail = b"", rest
            while True:
                size_line, tail = tail.split(b"\r\n", 1)
                n = int(size_line, 16)
                if n == 0:
                    break
                decoded, tail = decoded + tail[:n], tail[n + 2:]
            rest = decoded
    return status, json.loads(rest)


HEAD = (
    b"POST /v1/validate HTTP/1.1\r\nHost: 127.0.0.1\r\n"
    b"Authorization: Bearer " + API_KEYS[0].encode() + b"\r\n"
    b"Content-Type: application/json\r\nConnection: close\r\n"
)


def declared(body: bytes) -> tuple[bytes, bytes]:
    return HEAD + f"Content-Length: {len(body)}\r\n\r\n".encode(), body


def chunked(body: bytes, pieces: int = 3) -> tuple[bytes, bytes]:
    """The body in ``pieces`` chunks of about equal size: the limit is crossed by the
    running count, not by one chunk."""
    step = -(-len(body) // pieces)
    out = b""
    for k in range(0, len(body), step):
        part = body[k : k + step]
        out += f"{len(part):x}\r\n".encode() + part + b"\r\n"
    return HEAD + b"Transfer-Encoding: chunked\r\n\r\n", out + b"0\r\n\r\n"


@pytest.mark.parametrize("framing", [declared, chunked], ids=["content-length", "chunked"])
def test_exactly_the_limit_is_accepted(guarded: Server, framing) -> None:  # type: ignore[no-untyped-def]
    status, answer = exchange(guarded.port, *framing(body_of(UPLOAD_LIMIT)))
    assert status == 200, answer
    assert answer["ok"] is True and answer["program"]["motions"] == 1


@pytest.mark.parametrize("framing", [declared, chunked], ids=["content-length", "chunked"])
def test_one_byte_over_the_limit_is_413(guarded: Server, framing) -> None:  # type: ignore[no-untyped-def]
    status, answer = exchange(guarded.port, *framing(body_of(UPLOAD_LIMIT + 1)))
    assert status == 413, answer
    assert answer["status"] == 413 and answer["limit"] == UPLOAD_LIMIT
    assert answer["type"] == "urn:pkmcheck:problem:payload-too-large"

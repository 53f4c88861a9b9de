"""What the service sends about itself and how GET routes answer HEAD."""

from __future__ import annotations

import socket

from tests.service.conftest import Server


def test_head_is_answered_where_get_is(server: Server) -> None:
    with server.client() as client:
        for path in ("/healthz", "/readyz", "/v1/machines", "/", "/openapi.json"):
            get = client.get(path)
            head = client.head(path)
            assert get.status_code == 200, path
            assert head.status_code == 200, (path, head.text)
            assert head.content == b""
            assert head.headers["content-type"] == get.headers["content-type"]
        # a POST-only route still says which method it takes
        assert client.head("/v1/validate").status_code == 405


def test_no_server_banner(server: Server) -> None:
    with server.client() as client:
        answers = [client.get("/healthz"), client.post("/v1/validate", json={"program": "G0 X1"}),
                   client.get("/nowhere")]
    for answer in answers:
        assert "server" not in answer.headers, answer.headers
        assert answer.headers["date"]


def test_problem_on_bad_http_has_no_banner(server: Server) -> None:
    with socket.create_connection(("127.0.0.1", server.port), timeout=10) as sock:
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: x\r\n\r\n")
        data = b""
        while b"\r\n\r\n" not in data and (chunk := sock.recv(4096)):
            data += chunk
    head = data.split(b"\r\n\r\n")[0].lower()
    assert head.startswith(b"http/1.1 400")
    assert b"\r\nserver:" not in head

"""Cross-site use: foreign Host names and web origins are refused, the page carries its
security headers, and /docs works with no internet."""

from __future__ import annotations

import re

import pytest

from tests.service.conftest import ALLOWED_ORIGIN, Server, auth
from tests.service.test_errors import problem

PROGRAM = {"program": "G0 X1\nM2\n"}


@pytest.mark.parametrize("host", ["evil.example", "evil.example:8000", "192.168.1.9", ""])
def test_foreign_host_is_403(server: Server, host: str) -> None:
    # DNS rebinding: a page of evil.example resolved to 127.0.0.1 sends its own name
    with server.client() as client:
        r = client.post("/v1/validate", json=PROGRAM, headers={"host": host})
        page = client.get("/", headers={"host": host})
    assert problem(r, 403)["field"] == "Host"
    assert page.status_code == 403


@pytest.mark.parametrize("host", ["localhost", "127.0.0.1", "[::1]"])
def test_loopback_names_are_answered(server: Server, host: str) -> None:
    with server.client() as client:
        r = client.post("/v1/validate", json=PROGRAM, headers={"host": f"{host}:{server.port}"})
    assert r.status_code == 200


def test_foreign_origin_cannot_post(server: Server, limited: Server) -> None:
    with server.client() as client:
        foreign = client.post(
            "/v1/validate", files={"program": ("p.ngc", "G0 X1\n")},
            headers={"origin": "https://evil.example"},
        )
        null = client.post("/v1/validate", json=PROGRAM, headers={"origin": "null"})
        own = client.post(
            "/v1/validate", json=PROGRAM, headers={"origin": f"http://127.0.0.1:{server.port}"}
        )
        reading = client.get("/v1/machines", headers={"origin": "https://evil.example"})
    with limited.client(headers=auth()) as client:
        allowed = client.post("/v1/validate", json=PROGRAM, headers={"origin": ALLOWED_ORIGIN})
        other = client.post(
            "/v1/validate", json=PROGRAM, headers={"origin": "https://cam.example.evil"}
        )
    assert problem(foreign, 403)["field"] == "Origin"
    assert problem(null, 403)["field"] == "Origin"
    assert own.status_code == 200 and allowed.status_code == 200
    assert reading.status_code == 200
    assert problem(other, 403)["field"] == "Origin"


def test_page_security_headers(server: Server) -> None:
    with server.client() as client:
        page = client.get("/")
        api = client.post("/v1/validate", json=PROGRAM)
    csp = page.headers["content-security-policy"]
    assert "script-src 'self'" in csp and "frame-ancestors 'none'" in csp
    assert "default-src 'self'" in csp and "unsafe-eval" not in csp
    for r in (page, api):
        assert r.headers["x-content-type-options"] == "nosniff"
        assert r.headers["x-frame-options"] == "DENY"


def test_docs_need_no_internet(server: Server) -> None:
    with server.client() as client:
        docs = client.get("/docs")
        urls = re.findall(r"""(?:src|href)=["']([^"']+)["']|url: ?["']([^"']+)["']""", docs.text)
        assets = [client.get(u) for pair in urls for u in pair if u]
        redoc = client.get("/redoc")
    assert docs.status_code == 200
    flat = [u for pair in urls for u in pair if u]
    assert flat and all(u.startswith("/") for u in flat), flat
    assert "/docs-assets/swagger-ui-bundle.js" in flat
    assert all(a.status_code == 200 for a in assets)
    assert redoc.status_code == 404

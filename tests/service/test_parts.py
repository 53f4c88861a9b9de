"""``Accept: multipart/mixed`` on ``/v1/plot`` and ``/v1/fit``: the answer and its picture
of one request (what the page asks for, so that a program is uploaded and checked once),
against the real servers."""

from __future__ import annotations

import json
import re
from xml.etree import ElementTree

import httpx

from tests.service.conftest import MAX_MOTIONS, SAMPLES, Server, auth

PARTS = {"Accept": "multipart/mixed"}


def parts(r: httpx.Response) -> list[tuple[str, bytes]]:
    """The parts of a ``multipart/mixed`` answer (:func:`parts_of`)."""
    return parts_of(r.headers["content-type"], r.content)


def parts_of(content_type: str, body: bytes) -> list[tuple[str, bytes]]:
    """The parts of a ``multipart/mixed`` body, ``(Content-Type, body)`` each, read by
    their Content-Length and checked against the boundary around them."""
    media, _, params = content_type.partition(";")
    assert media.strip() == "multipart/mixed"
    boundary = re.fullmatch(r'\s*boundary="([^"]+)"\s*', params)
    assert boundary is not None, params
    delimiter = b"--" + boundary.group(1).encode()
    out = []
    while True:
        assert body.startswith(delimiter), body[:80]
        body = body[len(delimiter):]
        if body == b"--\r\n":
            return out
        head, _, rest = body.partition(b"\r\n\r\n")
        fields = dict(line.split(": ", 1) for line in head.decode().split("\r\n")[1:])
        size = int(fields["Content-Length"])
        out.append((fields["Content-Type"], rest[:size]))
        assert rest[size:size + 2] == b"\r\n"
        body = rest[size + 2:]


def drawn(svg: bytes) -> list[tuple[str, str | None, str | None]]:
    """What an SVG draws: each element's tag, path and id, in order (matplotlib's date,
    clip-path names and embedded rasters' encoding change from one drawing to the
    next)."""
    return [(e.tag, e.get("d"), e.get("id") if (e.get("id") or "").startswith("violation")
             else None) for e in ElementTree.fromstring(svg).iter()]


def test_the_report_and_the_picture_of_one_validation(server: Server) -> None:
    """The report is /v1/validate's, the picture /v1/plot's, each violation marked."""
    body = {"program": (SAMPLES / "lambda-crossing.ngc").read_text(),
            "machine": json.loads((SAMPLES / "wide-limits.json").read_text())}
    with server.client() as client:
        both = client.post("/v1/plot", json=body, headers=PARTS)
        report = client.post("/v1/validate", json=body).json()
        picture = client.post("/v1/plot", json=body)
    assert both.status_code == 200, both.text
    assert both.headers["x-pkmcheck-ok"] == "false"
    (report_type, report_bytes), (picture_type, svg) = parts(both)
    assert report_type == "application/json" and picture_type == "image/svg+xml"
    assert json.loads(report_bytes) == report
    n = len(report["violations"])
    assert n >= 2
    assert drawn(svg) == drawn(picture.content)
    ids = set(re.findall(r'id="(violation-\d+(?:-joint)?)"', svg.decode()))
    assert ids == {f"violation-{k}" for k in range(n)} | {f"violation-{k}-joint" for k in range(n)}


def test_a_png_and_a_program_with_a_refused_line(server: Server) -> None:
    """``format`` png; a line that cannot be interpreted is in the report's ``refused``
    (as /v1/validate has it), and the checked motions are drawn."""
    program = "G21 G90\nG0 X0 Y0\nG1 X10 Y10 F600\nG1 X20 Q5 Y7 W3\nG1 X30 Y0\nM2\n"
    with server.client() as client:
        both = client.post("/v1/plot", json={"program": program, "format": "png"},
                           headers=PARTS)
        alone = client.post("/v1/validate", json={"program": program}).json()
    (_, report_bytes), (picture_type, png) = parts(both)
    report = json.loads(report_bytes)
    assert report == alone
    assert [r["line"] for r in report["refused"]] == [4]
    assert picture_type == "image/png" and png.startswith(b"\x89PNG")


def test_a_program_too_long_to_draw_gets_its_report(limited: Server) -> None:
    """Over PKMCHECK_MAX_MOTIONS (1000) but within the report's bound (5000): the report,
    validated in chunks, and a 413 problem where the picture would be."""
    moves = "".join(f"G1 X{k % 50} Y{(k // 50) % 40} F3000\n" for k in range(MAX_MOTIONS + 200))
    program = f"G21 G90\nG0 X0 Y0\n{moves}M2\n"
    with limited.client(headers=auth()) as client:
        both = client.post("/v1/plot", json={"program": program}, headers=PARTS)
        alone = client.post("/v1/validate", json={"program": program}).json()
        refused = client.post("/v1/plot", json={"program": program})
    assert both.status_code == 200, both.text
    (_, report_bytes), (problem_type, problem_bytes) = parts(both)
    assert json.loads(report_bytes) == alone
    assert alone["program"]["motions"] == MAX_MOTIONS + 201
    assert problem_type == "application/problem+json"
    problem = json.loads(problem_bytes)
    assert problem["status"] == 413 and problem["setting"] == "PKMCHECK_MAX_MOTIONS"
    assert problem["detail"].startswith("the picture holds every motion at once: the "
                                        "program does not end within its bounds: more "
                                        f"than {MAX_MOTIONS:,} motions by line")
    assert refused.status_code == 422  # the picture alone is refused whole, as before


def test_the_placement_and_its_picture_of_one_search(server: Server) -> None:
    body = {"program": (SAMPLES / "line-dips-out.ngc").read_text()}
    with server.client() as client:
        both = client.post("/v1/fit", json=body, headers=PARTS)
        alone = client.post("/v1/fit", json=body).json()
        picture = client.post("/v1/fit", json={**body, "format": "svg"})
    assert both.status_code == 200, both.text
    assert both.headers["x-pkmcheck-fits"] == "true"
    (result_type, result), (picture_type, svg) = parts(both)
    assert result_type == "application/json" and json.loads(result) == alone
    assert alone["fits"] is True
    assert picture_type == "image/svg+xml" and drawn(svg) == drawn(picture.content)


def test_without_multipart_in_accept_the_answers_are_as_before(server: Server) -> None:
    body = {"program": (SAMPLES / "line-dips-out.ngc").read_text()}
    with server.client() as client:
        zero = client.post("/v1/plot", json=body, headers={"Accept": "multipart/mixed;q=0"})
        fit = client.post("/v1/fit", json=body, headers={"Accept": "application/json"})
    assert zero.headers["content-type"].startswith("image/svg+xml")
    assert fit.headers["content-type"].startswith("application/json")

"""Every error status of the service, as application/problem+json, against real servers."""

from __future__ import annotations

import json
import os
import re
import socket
import threading
import time
from pathlib import Path

import httpx
import pytest

from tests.service.conftest import (
    API_KEYS,
    GUARDED_TIMEOUT_S,
    SAMPLES,
    UPLOAD_LIMIT,
    Server,
    auth,
)

PROBLEM = "application/problem+json"

#: A tiny body, a minute of work: 810 000 drilling motions (three blocks of 90 000
#: repeats, the most one block may ask), most of them off the table.
SLOW_PROGRAM = (
    "G21 G90 G0 X-170 Y-170 Z5\n"
    "G91 G99 G81 X0.002 Y0.002 Z-6 R-4 L90000 F6000\n"
    "X0.002 Y0.002 L90000\n"
    "X0.002 Y0.002 L90000\n"
    "M30\n"
)


def problem(r: httpx.Response, status: int) -> dict:
    """The problem body of ``r``, after checking the status and the media type."""
    assert r.status_code == status, r.text[:2000]
    assert r.headers["content-type"] == PROBLEM
    body = r.json()
    assert body["status"] == status
    assert body["title"] and body["detail"]
    assert body["type"].startswith(("urn:pkmcheck:problem:", "about:blank"))
    assert "Traceback" not in r.text
    return body


# --- 422: G-code ---------------------------------------------------------------------------


def test_gcode_error_is_422_with_every_positioned_error(server: Server) -> None:
    # the error comes before any motion: nothing can be checked, no report
    program = "G21 G90\nG1 X10 Y F600\nG1 X20 Y10\nM30\n"
    with server.client() as client:
        body = problem(client.post("/v1/validate", json={"program": program}), 422)
        form = problem(
            client.post("/v1/validate", files={"program": ("s.ngc", program.encode())}), 422
        )
    assert body["errors"] == [{"line": 2, "column": 8, "message": "Y word without a number"}]
    assert body["field"] == "program"
    # plain words for the reader, not HTTP's "Unprocessable Content" (nor, before
    # Python 3.13, "Unprocessable Entity")
    assert body["title"] == "The program cannot be interpreted"
    assert body["instance"] == "/v1/validate"
    assert form["errors"] == body["errors"]


def test_a_refused_line_is_in_the_report_and_the_other_routes_refuse_it(
    server: Server,
) -> None:
    """``/v1/validate`` answers 200 with the report of the motions before the refused
    line, the line an error of kind gcode; trajectory, plot and fit stay 422."""
    program = (SAMPLES / "syntax-error.ngc").read_text()
    middle = "G21 G90\nG0 X0 Y0 Z5\nG1 X10 F600\nG13\nG1 Y10\nM30\n"
    with server.client() as client:
        r = client.post("/v1/validate", json={"program": program})
        form = client.post("/v1/validate", files={"program": ("s.ngc", program.encode())})
        after = client.post("/v1/validate", json={"program": middle})
        others = {route: client.post(route, json={"program": program})
                  for route in ("/v1/trajectory", "/v1/plot", "/v1/fit")}
    assert r.status_code == 200 and r.headers["content-type"] == "application/json"
    report = r.json()
    assert form.json() == report
    assert (report["ok"], report["verdict"]) == (False, "not_valid")
    assert r.headers["X-Pkmcheck-Ok"] == "false" and r.headers["X-Pkmcheck-Errors"] == "1"
    assert report["refused"] == [{"kind": "gcode", "severity": "error", "line": 5,
                                  "column": 8, "message": "Y word without a number"}]
    assert report["unchecked"]["from_line"] == 5 and report["unchecked"]["to_line"] == 7
    assert report["program"]["motions"] == 2  # lines 3 and 4
    assert report["summary"]["by_kind"] == {"gcode": 1}
    assert after.status_code == 200
    checked = after.json()
    assert [(v["line"], v["message"]) for v in checked["refused"]] == [
        (4, "unknown G code G13")]
    assert "unchecked" not in checked
    assert checked["program"]["motions"] == 3  # before and after the refused line
    for route, answer in others.items():
        body = problem(answer, 422)
        assert body["errors"] == [
            {"line": 5, "column": 8, "message": "Y word without a number"}], route


def test_a_binary_file_is_one_not_text_problem(server: Server) -> None:
    elf = b"\x7fELF\x02\x01\x01" + b"\x00" * 9 + b"G0 X1\n" * 20
    with server.client() as client:
        form = problem(client.post("/v1/validate", files={"program": ("a.out", elf)}), 422)
        # the page reads the file as text and sends it in JSON: the same answer
        body = problem(client.post("/v1/validate", json={"program": elf.decode("latin-1")}),
                       422)
    message = ("not a G-code text file: binary data from byte 0 (code 127); 13 of its "
               "first 136 bytes are control characters no program holds")
    assert form["type"] == "urn:pkmcheck:problem:not-text"
    assert form["title"] == "Not a G-code text file"
    assert form["detail"] == message
    assert form["field"] == "program"
    assert form["errors"] == [{"line": 1, "column": 1, "message": message}]
    assert body["type"] == form["type"]
    assert len(body["errors"]) == 1
    assert body["errors"][0]["message"].startswith("not a G-code text file: binary data "
                                                   "from byte 0 (code 127)")


def test_bytes_that_are_not_utf8_come_back_as_visible_text(server: Server) -> None:
    # found by an independent check: a byte 0xFF in a parameter name came back as the
    # lone surrogate escape "\\udcff", which strict JSON parsers (this service's own)
    # refuse; it is written out as \\xff, and deep or long lines are 422s too
    program = b"G21\nG0 X#<a\xffb>\nM2\n"
    deep = "G21\nG0 X[" + "-" * 240 + "1]\n#1=1\nG0 X" + "#" * 240 + "1\nG0 X" + "[" * 130 \
        + "1" + "]" * 130 + "\nM2\n"
    with server.client() as client:
        r = client.post("/v1/validate", files={"program": ("u.ngc", program)})
        body = problem(r, 422)
        # motions before the long line: /v1/validate has a report; trajectory refuses
        long = problem(client.post("/v1/trajectory", json={"program": deep}), 422)
        reported = client.post("/v1/validate", json={"program": deep}).json()
    assert "\\u" not in r.text
    assert json.loads(r.text, strict=True) == body
    assert body["errors"] == [{"line": 2, "column": 5,
                               "message": "named parameter #<a\\xffb> not defined"}]
    assert [(e["line"], e["column"]) for e in long["errors"]] == [(5, 253)]
    assert "Command too long" in long["errors"][0]["message"]
    assert [(e["line"], e["column"]) for e in reported["refused"]] == [(5, 253)]


def test_several_gcode_errors_are_all_listed(server: Server) -> None:
    program = "G21 G90\nG1 X1 Y F100\nG1 X#1\nG41 D3 X5\nM30\n"
    with server.client() as client:
        body = problem(client.post("/v1/trajectory", json={"program": program}), 422)
    lines = [e["line"] for e in body["errors"]]
    assert lines == sorted(lines) and len(lines) >= 3
    assert {2, 3, 4} <= set(lines)
    assert all(e["column"] >= 1 and e["message"] for e in body["errors"])


# --- 400: machine, options, body -------------------------------------------------------------


@pytest.mark.parametrize(
    ("machine", "field"),
    [
        ("no-such-machine", "machine"),
        ({"name": "m", "legs": []}, "machine"),
        (
            {
                "name": "m",
                "legs": [
                    {"rail_origin": [0, 0], "rail_angle_deg": 0, "length": -4},
                    {"rail_origin": [400, -400], "rail_angle_deg": 90, "length": 400},
                ],
            },
            "machine.legs.0.length",
        ),
        ({"name": "m", "legz": []}, "machine.legz"),
        ("{not json", "machine"),
    ],
)
def test_bad_machine_is_400_naming_the_field(server: Server, machine: object, field: str) -> None:
    with server.client() as client:
        body = problem(
            client.post("/v1/validate", json={"program": "G0 X0\nM30\n", "machine": machine}), 400
        )
    assert body["field"] == field


def test_bad_machine_in_kinematics_and_form(server: Server) -> None:
    with server.client() as client:
        inv = problem(
            client.post("/v1/kinematics/inverse", json={"machine": "x", "points": [[0, 0]]}), 400
        )
        form = problem(
            client.post(
                "/v1/validate",
                files={"program": ("p.ngc", b"G0 X0\nM30\n")},
                data={"machine": json.dumps({"name": "m", "z_travel": [5, 1]})},
            ),
            400,
        )
    assert inv["field"] == "machine"
    assert "unknown machine 'x'" in inv["detail"]
    assert form["field"] == "machine.z_travel"


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"program": "G0 X0\nM30\n", "tolerance": -1}, "tolerance"),
        ({"program": "G0 X0\nM30\n", "tolerance": "fine"}, "tolerance"),
        ({"program": "G0 X0\nM30\n", "offset": [1, 2]}, "offset.2"),  # Z is missing
        ({"program": "G0 X0\nM30\n", "offset": [1, 2, "z"]}, "offset.2"),
        # numbers only: lax conversions would make these 1 mm, 3 mm and 1 mm
        ({"program": "G0 X0\nM30\n", "offset": [True, 0, 0]}, "offset.0"),
        ({"program": "G0 X0\nM30\n", "initial_position": [0, "3", 0]}, "initial_position.1"),
        ({"program": "G0 X0\nM30\n", "tolerance": True}, "tolerance"),
        # within what a machine description holds (±1,000,000 mm)
        ({"program": "G0 X0\nM30\n", "offset": [0, 2e6, 0]}, "offset.1"),
        ({"program": "", "initial_position": [0.0, 1.1256439980885837e146, 0.0]},
         "initial_position.1"),
        ({"program": "G0 X0\nM30\n", "format": "xml"}, "format"),
        ({"program": "G0 X0\nM30\n", "colour": "red"}, "colour"),
        ({"programme": "G0 X0\nM30\n"}, "program"),
        ({"program": 42}, "program"),
        ([1, 2], "body"),
    ],
)
def test_bad_option_is_400_naming_the_field(server: Server, body: object, field: str) -> None:
    with server.client() as client:
        answer = problem(client.post("/v1/validate", json=body), 400)
    assert answer["field"] == field


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"offset": "1,2"}, "offset"),
        ({"offset": "0,2e6,0"}, "offset"),
        ({"initial_position": "[0, 0, -1000000.5]"}, "initial_position"),
        ({"tolerance": "-3"}, "tolerance"),
        ({"trajectory": "maybe"}, "trajectory"),
        ({"format": "pdf"}, "format"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_bad_form_field_is_400(server: Server, data: dict[str, str], field: str) -> None:
    with server.client() as client:
        r = client.post("/v1/trajectory", files={"program": ("p.ngc", b"G0 X1\nM30\n")}, data=data)
    assert problem(r, 400)["field"] == field


@pytest.mark.parametrize(
    ("path", "fmt", "detail"),
    [
        ("/v1/plot", "bmp",
         "option 'format': expected json, csv, gcode (trajectory), svg or png (plot), got 'bmp'"),
        ("/v1/trajectory", "bmp",
         "option 'format': expected json, csv, gcode (trajectory), svg or png (plot), got 'bmp'"),
        ("/v1/plot", "csv", "option 'format': expected svg or png for a plot, got 'csv'"),
        ("/v1/trajectory", "svg",
         "option 'format': expected json, csv or gcode for a trajectory, got 'svg'"),
        ("/v1/validate", "csv",
         "option 'format': expected json (or no format) for a report, got 'csv': "
         "POST /v1/trajectory answers csv or gcode, POST /v1/plot svg or png"),
        ("/v1/validate", "svg",
         "option 'format': expected json (or no format) for a report, got 'svg': "
         "POST /v1/trajectory answers csv or gcode, POST /v1/plot svg or png"),
    ],
)
@pytest.mark.parametrize("as_form", [False, True], ids=["json", "form"])
def test_a_format_the_endpoint_does_not_answer_is_400_saying_which_it_does(
    server: Server, path: str, fmt: str, detail: str, as_form: bool
) -> None:
    # the same sentence from a JSON body and from a form (the model once named the
    # field "format.literal['json','csv','gcode']"; /v1/validate ignored the format)
    with server.client() as client:
        if as_form:
            r = client.post(path, files={"program": ("p.ngc", b"G0 X1\nM30\n")},
                            data={"format": fmt})
        else:
            r = client.post(path, json={"program": "G0 X1\nM30\n", "format": fmt})
    answer = problem(r, 400)
    assert answer["field"] == "format"
    assert answer["detail"] == detail


@pytest.mark.parametrize(
    ("files", "data", "field"),
    [
        ([("program", ("a.ngc", b"G0 X1\nM30\n")), ("program", ("b.ngc", b"G0 X2\nM30\n"))],
         {}, "program"),
        ([("program", ("a.ngc", b"G0 X1\nM30\n"))], {"machine": ["isotropic", "biglide"]},
         "machine"),
    ],
)
def test_a_form_field_sent_twice_is_400(
    server: Server, files: list[tuple[str, tuple[str, bytes]]], data: dict[str, object],
    field: str,
) -> None:
    # nothing the user sent is dropped: of two programs (or machines), neither is guessed
    with server.client() as client:
        r = client.post("/v1/validate", files=files, data=data)
    answer = problem(r, 400)
    assert answer["field"] == field
    assert f"'{field}' more than once" in answer["detail"]


def test_form_without_program_and_bad_tool_table(server: Server) -> None:
    with server.client() as client:
        missing = problem(
            client.post(
                "/v1/validate",
                data={"machine": "isotropic"},
                files={"tools": ("t.tbl", b"T1 Z1\n")},
            ),
            400,
        )
        tools = problem(
            client.post(
                "/v1/validate",
                json={"program": "G0 X0\nM30\n", "tools": "T1 P1 Z1\nT2 P2 Zfoo\n"},
            ),
            400,
        )
    assert missing["field"] == "program"
    assert tools["field"] == "tools"
    assert tools["errors"][0]["line"] == 2


def test_malformed_json_and_bad_points(server: Server) -> None:
    with server.client() as client:
        broken = problem(
            client.post(
                "/v1/validate",
                content=b'{"program": "G0',
                headers={"content-type": "application/json"},
            ),
            400,
        )
        points = problem(client.post("/v1/kinematics/inverse", json={"points": [[1, 2, 3]]}), 400)
        assert "planar machine: give 2" in points["detail"]
        nan = problem(
            client.post(
                "/v1/kinematics/forward",
                content=b'{"joints": [[NaN, 0]]}',
                headers={"content-type": "application/json"},
            ),
            400,
        )
        spatial = problem(
            client.post(
                "/v1/kinematics/inverse", json={"machine": "orthoglide", "points": [[1, 2]]}
            ),
            400,
        )
    assert broken["field"] == "body"
    assert points["field"].startswith("points.0")
    assert spatial["field"] == "points.0" and "spatial machine: give 3" in spatial["detail"]
    assert nan["field"] in ("body", "joints.0.0")


def test_unknown_machine_and_route_are_404_problems(server: Server) -> None:
    with server.client() as client:
        machine = problem(client.get("/v1/machines/nope"), 404)
        svg = problem(client.get("/v1/machines/nope/zone.svg"), 404)
        route = problem(client.get("/v2/anything"), 404)
        method = problem(client.delete("/v1/validate"), 405)
    assert "isotropic" in machine["detail"]
    assert svg["instance"] == "/v1/machines/nope/zone.svg"
    assert route["status"] == 404
    assert method["status"] == 405


# --- 415 ------------------------------------------------------------------------------------


@pytest.mark.parametrize("media_type", ["text/plain", "application/xml", ""])
def test_wrong_media_type_is_415(server: Server, media_type: str) -> None:
    headers = {"content-type": media_type} if media_type else {}
    with server.client() as client:
        body = problem(client.post("/v1/validate", content=b"G0 X0\nM30\n", headers=headers), 415)
        kin = problem(
            client.post("/v1/kinematics/inverse", content=b"points", headers=headers), 415
        )
    assert "multipart/form-data" in body["detail"]
    assert "application/json" in kin["detail"]


# --- 401 ------------------------------------------------------------------------------------


def test_api_keys(guarded: Server) -> None:
    program = {"program": "G0 X1\nM30\n"}
    with guarded.client() as client:
        none = client.post("/v1/validate", json=program)
        wrong = client.post("/v1/validate", json=program, headers=auth("nope"))
        wrong_x = client.get("/v1/machines", headers={"X-API-Key": "nope"})
        bearer = client.post("/v1/validate", json=program, headers=auth(API_KEYS[1]))
        x_key = client.get("/v1/machines", headers={"X-API-Key": API_KEYS[0]})
        # Operations endpoints stay open to probes and scrapers.
        health = client.get("/healthz")
        metrics = client.get("/metrics")
    for r in (none, wrong, wrong_x):
        assert problem(r, 401)["type"] == "urn:pkmcheck:problem:unauthorized"
        assert r.headers["www-authenticate"].startswith("Bearer")
    assert bearer.status_code == 200 and bearer.json()["ok"] is True
    assert x_key.status_code == 200
    assert health.status_code == 200 and metrics.status_code == 200


# --- 413 ------------------------------------------------------------------------------------


def test_declared_length_over_the_limit_is_413(guarded: Server) -> None:
    big = "G1 X1 Y1 F100\n" * (UPLOAD_LIMIT // 10)
    with guarded.client(headers=auth()) as client:
        body = problem(client.post("/v1/validate", json={"program": big}), 413)
        form = problem(client.post("/v1/validate", files={"program": ("p.ngc", big.encode())}), 413)
    assert body["limit"] == UPLOAD_LIMIT
    assert form["limit"] == UPLOAD_LIMIT
    with guarded.client(headers=auth()) as client:
        fine = client.post("/v1/validate", json={"program": "G0 X1\nM30\n"})
    assert fine.status_code == 200


def _raw_request(port: int, head: bytes, body: bytes, timeout: float = 5.0) -> bytes:
    """Send ``head`` and ``body`` on a raw socket, then read until the server closes."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as sock:
        sock.sendall(head + body)
        chunks = []
        while True:
            try:
                data = sock.recv(65536)
            except TimeoutError:
                break
            if not data:
                break
            chunks.append(data)
    return b"".join(chunks)


def test_413_is_decided_before_the_body_arrives(guarded: Server) -> None:
    # A declared 1 GB body of which not one byte is sent: the answer must come anyway
    # (a server waiting for the body would leave the socket silent until its timeout).
    head = (
        b"POST /v1/validate HTTP/1.1\r\nHost: 127.0.0.1\r\n"
        b"Authorization: Bearer " + API_KEYS[0].encode() + b"\r\n"
        b"Content-Type: application/json\r\nContent-Length: 1000000000\r\n\r\n"
    )
    answer = _raw_request(guarded.port, head, b"", timeout=30.0)
    assert answer.startswith(b"HTTP/1.1 413 ")
    assert b"application/problem+json" in answer
    assert json.loads(answer.split(b"\r\n\r\n", 1)[1])["title"] == "The request is too large"


@pytest.mark.parametrize(
    ("head", "sentence"),
    [
        (b"POST /v1/validate HTTP/1.1\r\nHost: x\r\nContent-Length: ten\r\n\r\n",
         "bad Content-Length"),
        (b"POST /v1/validate HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\n"
         b"Content-Length: 6\r\n\r\n", "conflicting Content-Length headers"),
        (b"POST /v1/validate HTTP/1.1\r\nHost x\r\n\r\n", "illegal header line"),
        (b"GARBAGE\r\n\r\n", "illegal request line"),
    ],
    ids=["content-length-not-a-number", "two-content-lengths", "no-colon", "request-line"],
)
def test_invalid_http_gets_a_problem_naming_what_is_wrong(
    server: Server, head: bytes, sentence: str
) -> None:
    # h11 refuses these before any ASGI code runs; the answer is still a problem, with
    # h11's own sentence, and the connection is closed
    answer = _raw_request(server.port, head, b"")
    status_line, rest = answer.split(b"\r\n", 1)
    assert status_line == b"HTTP/1.1 400 Bad Request"
    headers, body = rest.split(b"\r\n\r\n", 1)
    assert b"content-type: application/problem+json" in headers.lower()
    assert b"connection: close" in headers.lower()
    problem_body = json.loads(body)
    assert problem_body["status"] == 400
    assert problem_body["type"] == "urn:pkmcheck:problem:bad-request"
    assert problem_body["detail"].startswith("the request is not valid HTTP/1.1 (")
    assert sentence in problem_body["detail"]


def test_413_counts_a_chunked_body_while_it_streams(guarded: Server) -> None:
    # No Content-Length: the limit is found by counting. Only a little more than the limit
    # is sent and the connection is left open: the server must answer without the rest.
    head = (
        b"POST /v1/validate HTTP/1.1\r\nHost: 127.0.0.1\r\n"
        b"Authorization: Bearer " + API_KEYS[0].encode() + b"\r\n"
        b"Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n"
    )
    payload = b'{"program": "' + b"G1 X1\\n" * (UPLOAD_LIMIT // 6)
    chunk = f"{len(payload):x}\r\n".encode() + payload + b"\r\n"
    answer = _raw_request(guarded.port, head, chunk)
    assert answer.startswith(b"HTTP/1.1 413 ")
    body = json.loads(answer.split(b"\r\n\r\n", 1)[1])
    assert body["status"] == 413 and body["limit"] == UPLOAD_LIMIT


# --- 503 and 504 ----------------------------------------------------------------------------


def _children(pid: int) -> set[int]:
    """Pids of the direct children of ``pid`` (from /proc)."""
    out = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        # The command may hold spaces and parentheses: the ppid follows the last ')'.
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[1]) != pid or fields[0] == "Z":
            continue
        # Worker processes are started by multiprocessing's spawn (not its resource tracker).
        cmdline = (entry / "cmdline").read_bytes()
        if b"spawn_main" in cmdline:
            out.add(int(entry.name))
    return out


def _wait_ready(client: httpx.Client, deadline_s: float = 30.0) -> dict:
    deadline = time.monotonic() + deadline_s
    while time.monotonic() < deadline:
        r = client.get("/readyz")
        if r.status_code == 200:
            return r.json()
        time.sleep(0.1)
    raise AssertionError("the server did not become ready again")


def test_busy_is_503_with_retry_after_then_timeout_is_504(guarded: Server) -> None:
    results: dict[str, httpx.Response] = {}
    workers_before = _children(guarded.process.pid)
    assert len(workers_before) == 1

    def slow() -> None:
        with guarded.client(headers=auth()) as client:
            results["slow"] = client.post("/v1/validate", json={"program": SLOW_PROGRAM})

    thread = threading.Thread(target=slow)
    start = time.monotonic()
    thread.start()
    with guarded.client(headers=auth()) as client:
        # Wait until the slow validation holds the only worker.
        while client.get("/readyz").json()["busy"] == 0:
            assert time.monotonic() - start < 30.0, "the slow job never started"
            time.sleep(0.02)
        busy = client.post("/v1/validate", json={"program": "G0 X1\nM30\n"})
        health = client.get("/healthz")
        thread.join()
        elapsed = time.monotonic() - start
        # Right after the 504 the replacement process is still importing the library.
        starting = client.get("/readyz")
        ready = _wait_ready(client)
        after = client.post("/v1/validate", json={"program": "G0 X1\nM30\n"})
        metrics = client.get("/metrics").text
    assert problem(busy, 503)["type"] == "urn:pkmcheck:problem:busy"
    assert busy.headers["retry-after"] == "3"
    assert health.status_code == 200
    timed_out = problem(results["slow"], 504)
    assert "1.5 s" in timed_out["detail"]
    # The timeout fired, not before it was due and long before the computation's minute
    # would have ended (a generous bound: a loaded machine is slow to kill and answer).
    assert GUARDED_TIMEOUT_S <= elapsed < 30.0
    assert starting.status_code == 503
    assert starting.json() == {
        "status": "starting", "workers": 1, "busy": 0, "ready": 0, "starting": 1,
        "start_failures": 0,
    }
    # Its process was killed and replaced: the slot serves again.
    assert ready == {
        "status": "ready", "workers": 1, "busy": 0, "ready": 1, "starting": 0,
        "start_failures": 0,
    }
    workers_after = _children(guarded.process.pid)
    assert len(workers_after) == 1 and workers_after.isdisjoint(workers_before)
    for pid in workers_before:  # gone, or a zombie its parent has not reaped yet
        assert not os.path.exists(f"/proc/{pid}") or ") Z " in Path(f"/proc/{pid}/stat").read_text()
    assert after.status_code == 200 and after.json()["ok"] is True
    assert 'pkmcheck_jobs_rejected_total{reason="busy"} 1.0' in metrics
    assert 'pkmcheck_jobs_rejected_total{reason="timeout"} 1.0' in metrics


# --- never a 500 --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "content",
    [
        b"\xff\xfe\x00garbage",
        b'{"program": "G1 X1e999 F1\\nM30\\n"}',
        b'{"program": "\\u0000\\u0001 G0 X0"}',
        b'{"program": "G0 X0", "machine": {"name": "ppp", "morphology": "ppp"}}',
        b'{"program": "G0 X0", "machine": 12}',
        b"null",
        b"",
    ],
)
def test_odd_input_never_yields_a_500(server: Server, content: bytes) -> None:
    with server.client() as client:
        r = client.post(
            "/v1/validate", content=content, headers={"content-type": "application/json"}
        )
    assert r.status_code < 500, r.text
    assert "Traceback" not in r.text


def test_every_problem_type_has_a_title_in_plain_words(guarded: Server) -> None:
    from http import HTTPStatus

    from pkmcheck_service.problems import problem_title

    phrases = {s.phrase for s in HTTPStatus} | {"Content Too Large", "Unprocessable Content"}
    service = Path(__file__).resolve().parents[2] / "service"
    # every problem type the service sends, from its code: a quoted slug after a status
    text = "\n".join(p.read_text() for p in service.glob("*.py"))
    slugs = set(re.findall(r"\b[45]\d\d,\s+\"([a-z-]+)\"", text))
    assert {"gcode", "not-text", "busy", "timeout", "unauthorized", "memory-limit"} <= slugs
    for slug in slugs - {"client-closed-request"}:  # 499: nobody reads it
        title = problem_title(400, slug)
        assert title not in phrases, slug
    with guarded.client() as client:
        r = client.post("/v1/validate", json={"program": "G0 X1\n"})
    assert problem(r, 401)["title"] == "An API key is needed"

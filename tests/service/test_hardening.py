"""What the service sends about itself and how GET routes answer HEAD."""

from __future__ import annotations

import json
import socket
import time

from pkmcheck.pipeline import check_program
from tests.service.conftest import (
    CHUNK_MOTIONS,
    MAX_LINES,
    MAX_MOTIONS,
    MAX_REPORT_MOTIONS,
    MAX_VIOLATIONS,
    Server,
    auth,
)
from tests.service.test_errors import _wait_ready, problem


def test_head_is_answered_where_get_is(server: Server) -> None:
    with server.client() as client:
        _wait_ready(client)  # an earlier test may have killed a worker of this server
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


# --- one budget for every route that interprets --------------------------------------------

#: 40 bytes that never end.
ENDLESS = "o100 while [1]\no100 endwhile\nM2\n"
#: A canned cycle of 300,000 holes in 60 bytes.
HOLES = "G21 G90 G0 X0 Y0 Z5\nG91 G81 X0.001 Z-1 R1 L100000 F500\nM2\n"
ROUTES = ("/v1/validate", "/v1/trajectory", "/v1/plot", "/v1/fit", "/v1/optimize")


def test_every_route_stops_an_endless_loop_at_the_lines_budget(limited: Server) -> None:
    answers = {}
    with limited.client(headers=auth()) as client:
        for route in ROUTES:
            start = time.monotonic()
            answers[route] = (client.post(route, json={"program": ENDLESS}),
                              time.monotonic() - start)
    for route, (answer, elapsed) in answers.items():
        body = problem(answer, 422)
        assert body["errors"][0]["line"] == 1, (route, body)
        assert f"more than {3 + MAX_LINES:,} executed lines" in body["detail"], body
        assert f"PKMCHECK_MAX_LINES = {MAX_LINES:,} lines beyond the program's own" in (
            body["detail"]), body
        assert elapsed < 10.0, (route, elapsed)


def test_every_route_stops_a_huge_cycle_at_the_motions_budget(limited: Server) -> None:
    with limited.client(headers=auth()) as client:
        answers = {route: client.post(route, json={"program": HOLES}) for route in ROUTES}
    for route, answer in answers.items():
        body = problem(answer, 422)
        # a report is validated in chunks: its bound is its own, far above the others'
        bound, setting = ((MAX_REPORT_MOTIONS, "PKMCHECK_MAX_REPORT_MOTIONS")
                          if route == "/v1/validate" else (MAX_MOTIONS, "PKMCHECK_MAX_MOTIONS"))
        assert f"more than {bound:,} motions" in body["detail"], (route, body)
        assert f"set by {setting}" in body["detail"], (route, body)


def test_a_report_is_not_held_to_the_bound_of_the_routes_that_hold_every_motion(
    limited: Server,
) -> None:
    """Four times PKMCHECK_MAX_MOTIONS: the report (validated in chunks of
    PKMCHECK_CHUNK_MOTIONS) is the one of the whole program; the trajectory, which holds
    every motion, is refused naming the setting."""
    moves = "".join(f"G1 X{(i % 50) - 25} Y{(i // 50) - 40}\n" for i in range(4 * MAX_MOTIONS))
    program = f"G21 G90 G0 X0 Y0 Z5\nG1 Z-1 F2000\n{moves}M2\n"
    assert CHUNK_MOTIONS < 4 * MAX_MOTIONS < MAX_REPORT_MOTIONS
    with limited.client(headers=auth()) as client:
        report = client.post("/v1/validate", json={"program": program})
        trajectory = client.post("/v1/trajectory", json={"program": program})
    assert report.status_code == 200, report.text
    assert report.json()["program"]["motions"] == 4 * MAX_MOTIONS + 2
    whole = check_program(program, "isotropic", name="program", partial=True).report
    assert report.json() == json.loads(whole.to_json())
    body = problem(trajectory, 422)
    assert "set by PKMCHECK_MAX_MOTIONS" in body["detail"], body


def test_a_long_program_without_loops_is_within_the_lines_budget(limited: Server) -> None:
    # twice the budget of lines, each executed once: the budget is on what comes on top
    program = "(a comment)\n" * (2 * MAX_LINES) + "G21 G0 X10 Y10\nM2\n"
    looped = "#1 = 0\no100 while [#1 LT 1000]\n#1 = [#1 + 1]\no100 endwhile\nM2\n"
    with limited.client(headers=auth()) as client:
        long = client.post("/v1/validate", json={"program": program})
        fit = client.post("/v1/fit", json={"program": program})
        loop = client.post("/v1/validate", json={"program": looped})
    assert long.status_code == 200 and long.json()["ok"] is True, long.text
    assert fit.status_code == 200 and fit.json()["fits"] is True, fit.text
    # 1,000 passes of 3 lines: 3,000 executed lines beyond the 5 of the text
    assert loop.status_code == 200, loop.text


def test_a_report_of_too_many_violations_is_refused_naming_the_setting(limited: Server) -> None:
    """Every motion off the table, in chunks: the report would hold a violation each."""
    moves = "".join(f"G1 X{250 if i % 2 else -250} Y{(i % 80) - 40}\n"
                    for i in range(2 * MAX_VIOLATIONS))
    program = f"G21 G90 G0 X0 Y0 Z5\nG1 F2000\n{moves}M2\n"
    assert 2 * MAX_VIOLATIONS > CHUNK_MOTIONS
    with limited.client(headers=auth()) as client:
        answer = client.post("/v1/validate", json={"program": program})
    body = problem(answer, 413)
    assert f"more than {MAX_VIOLATIONS:,} violations" in body["detail"], body
    assert "PKMCHECK_MAX_VIOLATIONS" in body["detail"], body

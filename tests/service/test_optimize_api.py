"""``POST /v1/optimize`` against a real server: the library's answer, a form, what cannot
hold, and bad input as problems."""

from __future__ import annotations

import json

from pkmcheck.optimize import optimize
from pkmcheck.request import CheckRequest
from tests.service.conftest import Server
from tests.service.test_errors import problem

PROGRAM = "G21 G90 G61.1\nG1 X50 F3000\nG1 X51\nM2\n"
#: joints held to 40 mm/s: the 50 mm/s cut is slowed to 0.98 · 2400 = 2352, three digits
#: down 2350 mm/min; the 1 mm move (√(2000 · 1) = 44.7 mm/s at 3000) carries it
INI = "[TRAJ]\nMAX_LINEAR_VELOCITY = 250\n[JOINT_0]\nMAX_VELOCITY = 40\n"


def test_optimize_is_the_library_answer(server: Server) -> None:
    with server.client() as client:
        r = client.post("/v1/optimize", json={"program": PROGRAM, "ini": INI})
        form = client.post("/v1/optimize", files={"program": ("p.ngc", PROGRAM.encode())},
                           data={"ini": INI})
    assert r.status_code == 200 and r.headers["x-pkmcheck-holds"] == "true"
    out = r.json()
    assert out["holds"] is True and out["program"] == PROGRAM.replace("F3000", "F2350")
    assert [c["line"] for c in out["changes"]] == [2] and out["lines_changed"] == 1
    assert out["worst_after"]["velocity"] <= 1.0 < out["worst_before"]["velocity"]
    library = optimize(CheckRequest(program=PROGRAM, ini=INI, ini_name="ini"))
    assert out == json.loads(library.to_json())
    assert form.status_code == 200 and form.json() == out


def test_what_cannot_hold_is_a_result(server: Server) -> None:
    # a rapid across the table at the axes' 250 mm/s on joints held to 40 mm/s
    with server.client() as client:
        r = client.post("/v1/optimize", json={"program": "G21 G0 X50\nM2\n", "ini": INI})
    assert r.status_code == 200 and r.headers["x-pkmcheck-holds"] == "false"
    out = r.json()
    assert out["holds"] is False and out["program"] is None
    assert [(c["line"], c["column"], c["reason"], c["axis"]) for c in out["cannot_hold"]] == [
        (1, 1, "rapid", "rho1")]


def test_bad_input_is_a_problem(server: Server) -> None:
    with server.client() as client:
        bad_program = problem(client.post("/v1/optimize", json={
            "program": "G1 X1 F100\nG1 X2 Q\n", "ini": INI}), 422)
        bad_ini = problem(client.post("/v1/optimize", json={
            "program": PROGRAM, "ini": "[AXIS_X]\nMAX_VELOCITY = 0\n"}), 422)
        fmt = problem(client.post("/v1/optimize", json={"program": PROGRAM, "format": "csv"}),
                      400)
    assert bad_program["field"] == "program" and bad_program["errors"][0]["line"] == 2
    assert bad_ini["field"] == "ini" and bad_ini["errors"][0]["line"] == 2
    assert fmt["field"] == "format"

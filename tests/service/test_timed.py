"""The ``ini`` field of ``/v1/validate``: the report's timing, and an INI whose
dynamics cannot be used as a 422 problem naming its line."""

from __future__ import annotations

import json

import pytest

from pkmcheck.pipeline import check_program
from tests.service.conftest import Server
from tests.service.test_errors import problem

PROGRAM = "G21 G90 G61.1\nG1 X50 F3000\nG1 X51\nM2\n"
#: the isotropic machine's INI, joints held to 40 mm/s: the 50 mm/s cut and the 1 mm
#: move (which peaks at √(2000 · 1) = 44.7 mm/s) both drive rho1 beyond it
INI = "[TRAJ]\nMAX_LINEAR_VELOCITY = 250\n[JOINT_0]\nMAX_VELOCITY = 40\n"


def test_validate_with_ini_is_timed_as_the_library_times_it(server: Server) -> None:
    with server.client() as client:
        r = client.post("/v1/validate", json={"program": PROGRAM, "ini": INI})
    assert r.status_code == 200
    timing = r.json()["timing"]
    # 50 mm at 50 mm/s with ramps of 25 ms, then 1 mm in 2√(1/2000) s
    assert timing["cycle_time_s"] == pytest.approx(1.025 + 2 * (1 / 2000) ** 0.5)
    # one violation over the two consecutive motions, at its worst on the 50 mm/s cut
    assert [(v["line"], v["last_line"], v["worst_line"], v["axis"], v["kind"])
            for v in timing["violations"]] == [(2, 3, 2, "rho1", "joint_velocity")]
    library = check_program(PROGRAM, "isotropic", ini=INI, ini_name="ini").report
    assert r.json() == json.loads(library.to_json())
    # without an INI the report has no timing at all
    with server.client() as client:
        plain = client.post("/v1/validate", json={"program": PROGRAM}).json()
    assert "timing" not in plain and "dynamics" not in plain["machine"]


def test_bad_ini_is_422_naming_its_line(server: Server) -> None:
    with server.client() as client:
        body = problem(client.post("/v1/validate", json={
            "program": PROGRAM, "ini": "[AXIS_X]\nMAX_VELOCITY = 0\n"}), 422)
    assert body["field"] == "ini"
    assert body["type"].endswith(":ini")
    assert body["title"] == "The INI file's dynamics cannot be used"
    assert body["errors"][0]["line"] == 2
    assert "[AXIS_X]MAX_VELOCITY must be a positive number" in body["detail"]


def test_fit_refuses_an_ini(server: Server) -> None:
    """The placement search does not time the program: an ``ini`` there is refused, not
    ignored."""
    with server.client() as client:
        body = problem(client.post("/v1/fit", json={"program": PROGRAM, "ini": INI}), 400)
    assert body["field"] == "ini"

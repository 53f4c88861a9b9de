"""``POST /v1/fit`` against a real server: the library's answer, forms, pictures, errors."""

from __future__ import annotations

import json
import math

import pytest

from pkmcheck.fit import fit_program
from pkmcheck.kinematics import load_machine, preset
from tests.service.conftest import SAMPLES, Server

KEYS = {"fits", "offset", "rotation_deg", "margin_mm", "region", "gcode", "reason", "report",
        "shift", "nearest"}


def sample(name: str) -> str:
    return (SAMPLES / name).read_text()


def test_fit_json_is_the_library_answer(server: Server) -> None:
    program = sample("far-pocket.ngc")
    with server.client(timeout=120) as client:
        r = client.post("/v1/fit", json={"program": program})
    assert r.status_code == 200
    assert r.headers["content-type"] == "application/json"
    assert r.headers["x-pkmcheck-fits"] == "true"
    out = r.json()
    assert set(out) == KEYS
    assert out["fits"] is True and out["report"]["ok"] is True and out["reason"] is None
    assert out == json.loads(fit_program(program, preset("isotropic")).to_json())
    x, y, z = out["offset"]
    assert z == 0.0
    assert out["gcode"] == f"G21 G10 L2 P1 X{x:.3f} Y{y:.3f}"
    # the offset found makes /v1/validate say valid, with the same margin
    with server.client() as client:
        v = client.post("/v1/validate", json={"program": program, "offset": out["offset"]})
    report = v.json()
    assert report["ok"] is True
    assert report["summary"]["joints"] == out["report"]["summary"]["joints"]


def test_fit_form_with_a_custom_machine_and_a_start_offset(server: Server) -> None:
    machine_text = (SAMPLES / "wide-limits.json").read_text()
    with server.client(timeout=120) as client:
        r = client.post(
            "/v1/fit",
            files={"program": ("far-pocket.ngc", sample("far-pocket.ngc").encode())},
            data={"machine": machine_text, "offset": "10,20,-3", "rotate": "false"},
        )
    assert r.status_code == 200
    out = r.json()
    assert out["fits"] is True
    assert out["offset"][2] == -3.0
    assert out["report"]["machine"]["name"] == "wide-limits"
    expected = fit_program(
        sample("far-pocket.ngc"), load_machine(SAMPLES / "wide-limits.json"), offset=(10, 20, -3)
    )
    assert out["offset"] == list(expected.offset or ())
    assert out["margin_mm"] == pytest.approx(expected.margin_mm)


def test_fit_that_does_not_fit_says_why(server: Server) -> None:
    with server.client(timeout=120) as client:
        r = client.post("/v1/fit", json={"program": sample("big-square.ngc")})
    assert r.status_code == 200
    assert r.headers["x-pkmcheck-fits"] == "false"
    out = r.json()
    assert out["fits"] is False and out["region"] is None and out["report"]["ok"] is False
    assert out["reason"] == (
        "the part needs ρ₁ to travel 651.2 mm; the useful zone gives 467.6 mm, 183.6 mm too "
        "little (it would take a smaller part, the program split in pieces, or a machine "
        "with longer joint travel)"
    )
    assert out["offset"] is not None and out["margin_mm"] < 0


def test_fit_picture(server: Server) -> None:
    with server.client(timeout=120) as client:
        r = client.post("/v1/fit", json={"program": sample("far-pocket.ngc"), "format": "svg"})
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("image/svg+xml")
    assert b'id="fit-region"' in r.content


def test_fit_errors_are_problems(server: Server) -> None:
    with server.client() as client:
        bad = client.post("/v1/fit", json={"program": sample("syntax-error.ngc")})
        unknown = client.post("/v1/fit", json={"program": "G0 X1\n", "rotation": True})
        form = client.post("/v1/fit", files={"program": ("p.ngc", b"G0 X1\n")},
                           data={"rotate": "maybe"})
        fmt = client.post("/v1/fit", json={"program": "G0 X1\n", "format": "csv"})
    assert bad.status_code == 422
    assert bad.headers["content-type"] == "application/problem+json"
    assert bad.json()["errors"] == [{"line": 5, "column": 8, "message": "Y word without a number"}]
    for r in (unknown, form, fmt):
        assert r.status_code in (400, 422), r.text
        assert r.headers["content-type"] == "application/problem+json"
    assert form.json()["field"] == "rotate"
    assert unknown.json()["field"] == "rotation"


def test_fit_nearest_as_json_and_form(server: Server) -> None:
    program = sample("line-dips-out.ngc")
    expected = json.loads(fit_program(program, preset("isotropic"), nearest=True,
                                      margin_wanted=2.0).to_json())
    with server.client(timeout=120) as client:
        body = client.post("/v1/fit", json={"program": program, "nearest": True, "margin": 2})
        form = client.post("/v1/fit", files={"program": ("p.ngc", program.encode())},
                           data={"nearest": "true", "margin": "2"})
        bad = client.post("/v1/fit", files={"program": ("p.ngc", program.encode())},
                          data={"nearest": "true", "margin": "-3"})
    assert body.status_code == 200 and form.status_code == 200
    assert body.json() == form.json() == expected
    out = body.json()
    assert out["nearest"] is True and out["fits"] is True and out["margin_mm"] >= 2.0
    # a 20 mm move, where the largest margin's placement is much farther
    assert 0 < math.hypot(*out["shift"]) < 40
    assert bad.status_code == 400 and bad.json()["field"] == "margin"

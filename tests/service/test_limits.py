"""Every budget of a job at its boundary, and the memory of the whole service under a
bound while hostile requests run (read from /proc of the server's process tree).

Exactly at a limit is accepted, one over is refused with a problem naming the field and
the limit, decided before the memory is spent.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest

from tests.service.conftest import (
    MAX_REPORT_MOTIONS,
    MAX_TRAJECTORY_POINTS,
    SAMPLES,
    Server,
    auth,
)
from tests.service.test_errors import problem

#: The bound on the resident memory of the server and its workers, whatever comes in.
MEMORY_BOUND = 3 * 2**30


def tree_rss(pid: int) -> int:
    """Resident bytes of process ``pid`` and all its descendants (from /proc)."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            status = (entry / "status").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry.name))
        for line in status.splitlines():
            if line.startswith("VmRSS:"):
                rss[int(entry.name)] = int(line.split()[1]) * 1024
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        total += rss.get(p, 0)
        todo.extend(children.get(p, []))
    return total


@contextmanager
def peak_memory(pid: int) -> Iterator[list[int]]:
    """Sample :func:`tree_rss` every 50 ms; the list holds the peak when the block ends."""
    peak = [tree_rss(pid)]
    stop = threading.Event()

    def sample() -> None:
        while not stop.is_set():
            peak[0] = max(peak[0], tree_rss(pid))
            time.sleep(0.05)

    thread = threading.Thread(target=sample)
    thread.start()
    try:
        yield peak
    finally:
        stop.set()
        thread.join()


def zigzag(motions: int, amplitude: float = 1.0) -> str:
    """A program of exactly ``motions`` straight feed moves (X between 0 and ``amplitude``)."""
    body = "\n".join(f"G1 X{amplitude if i % 2 == 0 else 0} F1000" for i in range(motions))
    return f"G21 G90 G94\n{body}\nM2\n"


def test_tolerance_floor(limited: Server) -> None:
    program = "G21 G90 G0 X0 Y0\nG1 X20 F1000\nM2\n"
    with limited.client(headers=auth()) as client:
        at = client.post(
            "/v1/validate", json={"program": program, "tolerance": 1e-4, "trajectory": True}
        )
        below = client.post(
            "/v1/validate", json={"program": program, "tolerance": math.nextafter(1e-4, 0)}
        )
        form = client.post(
            "/v1/trajectory", files={"program": ("p.ngc", program)}, data={"tolerance": "1e-9"}
        )
    assert at.status_code == 200, at.text
    assert at.json()["trajectory"]["tolerance_mm"] == 1e-4
    assert problem(below, 400)["field"] == "tolerance"
    assert "0.0001" in below.json()["detail"]
    body = problem(form, 400)
    assert body["field"] == "tolerance" and "at least 0.0001 mm" in body["detail"]


def test_motions_limit(limited: Server) -> None:
    """A report's bound (its program validated in chunks): PKMCHECK_MAX_REPORT_MOTIONS."""
    bound = MAX_REPORT_MOTIONS
    with limited.client(headers=auth()) as client:
        at = client.post("/v1/validate", json={"program": zigzag(bound)})
        over = client.post("/v1/validate", json={"program": zigzag(bound + 1)})
        # canned-cycle repeats are counted before they are made
        cycles = client.post(
            "/v1/validate",
            json={"program": "G21 G90 G0 X0 Y0 Z5\nG91 G81 X0.01 Z-1 R1 L100000 F500\nM2\n"},
        )
    assert at.status_code == 200 and at.json()["program"]["motions"] == bound
    body = problem(over, 422)
    assert body["field"] == "program" and f"{bound:,}" in body["detail"]
    # the refusal names the setting to raise and the line where the bound was crossed:
    # the last G1 (line bound + 2), not line 1
    assert body["errors"] == [{
        "line": bound + 2, "column": 1,
        "message": f"the program does not end within its bounds: more than {bound:,} "
        f"motions by line {bound + 2} (the bound is set by PKMCHECK_MAX_REPORT_MOTIONS: "
        "raise it for a program this long; else an endless loop?)"}]
    cycle = problem(cycles, 422)["errors"][0]
    assert (cycle["line"], cycle["column"]) == (2, 22)  # the L word
    assert f"{bound:,} motions" in cycle["message"]
    assert "PKMCHECK_MAX_REPORT_MOTIONS" in cycle["message"]


def test_trajectory_points_limit(limited: Server) -> None:
    # On the ppp machine joint-linear is Cartesian-linear: one segment a motion, so a
    # program of n moves has exactly n + 1 points.
    n = MAX_TRAJECTORY_POINTS - 1
    with limited.client(headers=auth()) as client:
        at = client.post("/v1/trajectory", json={"program": zigzag(n), "machine": "ppp"})
        over = client.post("/v1/trajectory", json={"program": zigzag(n + 1), "machine": "ppp"})
        csv = client.post(
            "/v1/trajectory", json={"program": zigzag(n), "machine": "ppp", "format": "csv"}
        )
    assert at.status_code == 200, at.text
    assert at.json()["points"] == MAX_TRAJECTORY_POINTS
    assert len(csv.text.splitlines()) == MAX_TRAJECTORY_POINTS + 1
    body = problem(over, 413)
    assert body["field"] == "tolerance" and body["limit"] == MAX_TRAJECTORY_POINTS
    assert "PKMCHECK_MAX_TRAJECTORY_POINTS" in body["detail"]


def test_trajectory_json_is_strict_json(server: Server) -> None:
    # Unreachable stretches give NaN joints: written as null, never NaN or Infinity.
    program = "G21 G90 G0 X0 Y0\nG1 Y900 F1000\nM2\n"
    with server.client() as client:
        r = client.post("/v1/trajectory", json={"program": program})
    assert r.status_code == 200
    assert "NaN" not in r.text and "Infinity" not in r.text
    data = json.loads(r.text)
    assert None in data["rho1"]


def _hostile_requests(url: str) -> list[tuple[str, httpx.Response]]:
    narrow = json.loads((SAMPLES / "wide-limits.json").read_text())
    narrow["joint_limits"] = [[-350, 350], [0, 0.001]]
    lines = [f"G1 X{(i * 37) % 300 - 150} Y{(i * 53) % 300 - 150}" for i in range(200_000)]
    big = "G21 G90 G94 F3000\nG0 X0 Y0\n" + "\n".join(lines) + "\nM2\n"
    cycles = "G21 G90 G0 X0 Y0 Z5\n" + "G91 G81 X0.01 Z-1 R1 L100000 F500\n" * 20 + "M2\n"
    requests: list[tuple[str, str, dict[str, object]]] = [
        ("tolerance 1e-9", "/v1/trajectory",
         {"program": (SAMPLES / "pocket-mm.ngc").read_text(), "tolerance": 1e-9,
          "tools": (SAMPLES / "tools.tbl").read_text()}),
        ("L100000 cycles", "/v1/trajectory", {"program": cycles}),
        ("P1000000000 arc", "/v1/trajectory",
         {"program": "G21 G90 G17 G0 X10 Y0\nG2 X10 Y0 I-10 J0 P1000000000 F100\nM2\n"}),
        ("narrow joint limits", "/v1/plot", {"program": "G0 X0\nM2\n", "machine": narrow}),
        ("narrow zone", "/v1/kinematics/inverse", {"points": [[400, 0]], "machine": narrow}),
        ("200k-line CSV", "/v1/trajectory", {"program": big, "format": "csv"}),
    ]
    with httpx.Client(base_url=url, timeout=300) as client:
        return [(name, client.post(path, json=body)) for name, path, body in requests]


def test_memory_stays_bounded_under_hostile_requests(server: Server) -> None:
    with peak_memory(server.process.pid) as peak:
        answers = _hostile_requests(server.url)
        # two of the biggest at once
        results: list[list[tuple[str, httpx.Response]]] = []
        threads = [
            threading.Thread(target=lambda: results.append(_hostile_requests(server.url)[-1:]))
            for _ in range(2)
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    statuses = {name: r.status_code for name, r in answers + [x for xs in results for x in xs]}
    assert statuses == {
        "tolerance 1e-9": 400,
        "L100000 cycles": 422,
        "P1000000000 arc": 422,
        "narrow joint limits": 200,
        "narrow zone": 200,
        "200k-line CSV": statuses["200k-line CSV"],
    }
    assert statuses["200k-line CSV"] in (200, 413)
    assert peak[0] < MEMORY_BOUND, f"peak {peak[0] / 2**20:.0f} MiB"


@pytest.mark.parametrize("framing", ["json", "form"])
def test_deeply_nested_machine_is_400(server: Server, framing: str) -> None:
    deep = '{"name": ' + "[" * 50_000 + "]" * 50_000 + "}"
    with server.client() as client:
        if framing == "json":
            r = client.post(
                "/v1/validate",
                content=b'{"program": "G0 X1", "machine": ' + deep.encode() + b"}",
                headers={"content-type": "application/json"},
            )
        else:
            r = client.post(
                "/v1/validate", files={"program": ("p.ngc", "G0 X1\n")}, data={"machine": deep}
            )
    body = problem(r, 400)
    assert body["field"] in ("body", "machine")


@pytest.mark.parametrize(
    ("patch", "field"),
    [
        ({"legs": [{"rail_origin": [0, 0], "rail_angle_deg": 0, "length": 1e308},
                   {"rail_origin": [400, -400], "rail_angle_deg": 90, "length": 400}]},
         "machine.legs.0.length"),
        ({"lambda_bounds": [1, 1.0000001]}, "machine.lambda_bounds"),
    ],
)
def test_hostile_machines_are_400_naming_the_field(
    server: Server, patch: dict[str, object], field: str
) -> None:
    machine = json.loads((SAMPLES / "wide-limits.json").read_text()) | patch
    with server.client() as client:
        r = client.post("/v1/plot", json={"program": "G0 X1\nM2\n", "machine": machine})
    assert problem(r, 400)["field"] == field


def test_machine_name_is_drawn_as_text(server: Server) -> None:
    machine = json.loads((SAMPLES / "wide-limits.json").read_text())
    machine["name"] = r"$\undefinedmacro$"
    with server.client() as client:
        r = client.post("/v1/plot", json={"program": "G0 X1\nM2\n", "machine": machine})
    assert r.status_code == 200 and r.content.lstrip().startswith(b"<?xml")

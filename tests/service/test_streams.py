"""Large answers are streamed from files: clients that never read cost no memory in the
server, are dropped after the send timeout, and at most PKMCHECK_MAX_STREAMS are sent
at once."""

from __future__ import annotations

import json
import socket
import time
from pathlib import Path

import httpx

from tests.service.conftest import start_server, stop_server
from tests.service.test_errors import problem

SEND_TIMEOUT_S = 3.0
#: 300 full turns of a 50 mm circle: about 175,000 points, 12 MB of CSV, 17 MB of arrays.
TURNS = "G21 F1000\nG2 X0 Y0 I50 J0 P300\nM2\n"
#: 3 turns: about 1,750 points.
SMALL = "G21 F1000\nG2 X0 Y0 I50 J0 P3\nM2\n"
BODY = json.dumps({"program": TURNS, "format": "csv"}).encode()


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def _stalled_client(port: int) -> socket.socket:
    """A client that sends the request (and will read the head of the answer only)."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=120)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.sendall(b"POST /v1/trajectory HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                 b"Content-Type: application/json\r\nContent-Length: %d\r\n\r\n" % len(BODY)
                 + BODY)
    return sock


def _read_until_cut(sock: socket.socket) -> tuple[int, str]:
    got = 0
    try:
        while chunk := sock.recv(1 << 20):
            got += len(chunk)
    except ConnectionResetError:
        return got, "reset"
    return got, "eof"


def test_clients_that_never_read_are_dropped_and_cost_no_memory(tmp_path: Path) -> None:
    spool = tmp_path / "spool"
    spool.mkdir()
    srv = start_server(
        {
            "PKMCHECK_MAX_CONCURRENT": "2",
            "PKMCHECK_SEND_TIMEOUT_S": str(SEND_TIMEOUT_S),
            "PKMCHECK_MAX_STREAMS": "2",
            "PKMCHECK_SPOOL_DIR": str(spool),
        },
        tmp_path / "server.log",
    )
    try:
        before = _rss_mb(srv.process.pid)
        # both computed at once, by the two workers
        socks = [_stalled_client(srv.port) for _ in range(2)]
        stalled = [(sock, sock.recv(64)) for sock in socks]
        heads_at = time.monotonic()
        during = _rss_mb(srv.process.pid)
        with srv.client() as client:
            # both places are taken: refused before anything is computed
            start = time.monotonic()
            third = client.post("/v1/trajectory", content=BODY,
                                headers={"content-type": "application/json"})
            refused_in = time.monotonic() - start
            cuts = [_read_until_cut(sock) for sock, _ in stalled]
            cut_after = time.monotonic() - heads_at
            deadline = time.monotonic() + 10.0
            while (files_after_cut := [p for p in spool.rglob("*") if p.is_file()]) and (
                    time.monotonic() < deadline):
                time.sleep(0.05)
            # the places are free again: an answer read whole
            whole = client.post("/v1/trajectory", json={"program": SMALL, "format": "csv"})
        # deleted as the answer ends: at once, but possibly just after its last byte left
        deadline = time.monotonic() + 10.0
        while (files_after := [p for p in spool.rglob("*") if p.is_file()]) and (
                time.monotonic() < deadline):
            time.sleep(0.05)
        after = _rss_mb(srv.process.pid)
    finally:
        for sock in socks:
            sock.close()
        stop_server(srv)
    for _, head in stalled:
        assert head.startswith(b"HTTP/1.1 200 OK"), head
    # the arrays (about 100 bytes a point, 17 MB each) stay in the worker that made them
    assert during - before < 12.0, (before, during)
    assert after - before < 12.0, (before, after)
    body = problem(third, 503)
    assert "PKMCHECK_MAX_STREAMS" in body["detail"]
    assert int(third.headers["retry-after"]) >= 1
    assert refused_in < 2.0
    for got, how in cuts:
        assert how == "reset" and got < 5_000_000, (got, how)  # of the 12 MB
    assert SEND_TIMEOUT_S - 3.0 < cut_after < SEND_TIMEOUT_S + 15.0
    assert whole.status_code == 200
    assert int(whole.headers["content-length"]) == len(whole.content)
    rows = whole.text.count("\n")
    assert whole.text.startswith("t_s,line,x,y,z,rho1,rho2,rho3\n")
    assert 1_000 < rows < 4_000, rows
    # every answer's file is deleted once it is over, cut or sent
    assert files_after_cut == [] and files_after == []


def test_a_trajectory_read_whole_is_the_library_s(tmp_path: Path) -> None:
    from pkmcheck.pipeline import check_program
    from pkmcheck.trajectory import iter_csv

    program = "G21 F600\nG1 X10 Y5\nG2 X20 Y5 I5 J0\nM2\n"
    srv = start_server({"PKMCHECK_MAX_CONCURRENT": "1"}, tmp_path / "server.log")
    try:
        answer = httpx.post(f"{srv.url}/v1/trajectory", timeout=30,
                            json={"program": program, "format": "csv"})
        head = httpx.head(f"{srv.url}/healthz", timeout=30)
    finally:
        stop_server(srv)
    checked = check_program(program, "isotropic", trajectory=True)
    assert checked.trajectory is not None
    assert answer.status_code == 200 and head.status_code == 200
    assert answer.text == "".join(iter_csv(checked.trajectory))

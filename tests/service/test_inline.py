"""Small validations answered in the server process, everything else in a worker process.

On the shared ``server`` (``PKMCHECK_INLINE_MAX_BYTES`` 16 KiB): a small program
sent to an idle service is validated in the server process, the same program in a body
past the threshold in a worker, and both reports are the same bytes; while a computation
runs, or when the program goes past the inline budgets or has errors, a worker answers.
Which path answered is read from ``pkmcheck_inline_validations_total`` beside
``pkmcheck_programs_validated_total``. (Overload still answers 503 problem+json before the
body is read, small programs included: ``test_errors.py``.) A large program validated on
the server's two validation threads gives the report of one thread in process.
"""

from __future__ import annotations

import json
import threading
import time

import httpx

from pkmcheck_service.jobs import INLINE_MAX_LINES, INLINE_MAX_MOTIONS
from tests.service.conftest import INLINE_MAX_BYTES, SAMPLES, Server
from tests.service.test_concurrency import _program

POCKET = {
    "program": (SAMPLES / "pocket-mm.ngc").read_text(),
    "tools": (SAMPLES / "tools.tbl").read_text(),
}
#: 2 + 2 × 1500 motions and 6 + 4 × 1500 executed lines: beyond both inline budgets,
#: far within the service's.
LOOP_PROGRAM = """G21 G90 G0 X0 Y0 Z5
G1 Z-1 F3000
#1 = 0
o100 while [#1 lt 1500]
  G1 X10 Y0
  G1 X0 Y0
  #1 = [#1 + 1]
o100 endwhile
M30
"""


def _counts(client: httpx.Client) -> tuple[float, float]:
    """(validations answered in the server process, validations in all)."""
    inline = total = 0.0
    for line in client.get("/metrics").text.splitlines():
        if line.startswith("pkmcheck_inline_validations_total "):
            inline = float(line.split()[-1])
        elif line.startswith("pkmcheck_programs_validated_total{"):
            total += float(line.split()[-1])
    return inline, total


def _post(client: httpx.Client, body: bytes) -> httpx.Response:
    return client.post("/v1/validate", content=body, headers={"content-type": "application/json"})


def _idle() -> None:
    # Longer than INLINE_AFTER_IDLE_S: the service counts as idle again.
    time.sleep(0.1)


def test_small_program_in_process_and_large_body_in_worker_give_the_same_report(
    server: Server,
) -> None:
    small = json.dumps(POCKET).encode()
    # The same JSON document, padded past the threshold with whitespace.
    large = small + b" " * INLINE_MAX_BYTES
    assert len(small) <= INLINE_MAX_BYTES < len(large)
    with server.client() as client:
        _idle()
        inline0, total0 = _counts(client)
        in_process = _post(client, small)
        inline1, total1 = _counts(client)
        _idle()
        in_worker = _post(client, large)
        inline2, total2 = _counts(client)
    assert in_process.status_code == in_worker.status_code == 200
    assert (inline1 - inline0, total1 - total0) == (1, 1)
    assert (inline2 - inline1, total2 - total1) == (0, 1)
    assert in_process.content == in_worker.content
    report = in_process.json()
    assert report["ok"] is True and report["program"]["lines"] == 28
    for name in ("x-pkmcheck-ok", "x-pkmcheck-errors", "x-pkmcheck-warnings", "content-type"):
        assert in_process.headers[name] == in_worker.headers[name]


def test_small_program_goes_to_a_worker_while_a_computation_runs(server: Server) -> None:
    slow = json.dumps({"program": _program(5, lines=50_000)}).encode()
    done: dict[str, httpx.Response] = {}

    def post_slow() -> None:
        with server.client(timeout=120) as c:
            done["slow"] = _post(c, slow)

    with server.client() as client:
        _idle()
        inline0, total0 = _counts(client)
        thread = threading.Thread(target=post_slow)
        thread.start()
        deadline = time.monotonic() + 30
        while client.get("/readyz").json()["busy"] == 0:
            assert time.monotonic() < deadline, "the large validation never started"
            time.sleep(0.01)
        small = _post(client, json.dumps(POCKET).encode())
        thread.join(timeout=120)
        inline1, total1 = _counts(client)
    assert small.status_code == 200 and small.json()["ok"] is True
    assert done["slow"].status_code == 200 and done["slow"].json()["program"]["motions"] == 50_002
    assert (inline1 - inline0, total1 - total0) == (0, 2)


def test_small_program_past_the_inline_budgets_is_answered_in_full_by_a_worker(
    server: Server,
) -> None:
    assert INLINE_MAX_MOTIONS < 3002 and INLINE_MAX_LINES < 6006
    with server.client() as client:
        _idle()
        inline0, total0 = _counts(client)
        looped = _post(client, json.dumps({"program": LOOP_PROGRAM}).encode())
        _idle()
        wrong = _post(client, json.dumps({"program": "G21\nG1 Q\nG1 X1 F100\nM2\n"}).encode())
        inline1, total1 = _counts(client)
    assert looped.status_code == 200
    report = looped.json()
    assert report["ok"] is True
    assert (report["program"]["lines"], report["program"]["motions"]) == (9, 3002)
    assert wrong.status_code == 422
    assert [(e["line"], e["column"]) for e in wrong.json()["errors"]] == [(2, 4)]
    # Both were tried in the server process, declined, and answered by a worker.
    assert (inline1 - inline0, total1 - total0) == (0, 1)


def test_large_program_on_validation_threads_gives_the_in_process_report(
    server: Server,
) -> None:
    # 140,002 motions: large enough for the validation to use the two threads the
    # server's PKMCHECK_VALIDATION_THREADS allows (see `pkmcheck validate --jobs`); the
    # reference runs on one thread here.
    from pkmcheck.kinematics import preset
    from pkmcheck.pipeline import check_program

    program = _program(11, lines=140_000)
    with server.client(timeout=120) as client:
        answer = _post(client, json.dumps({"program": program}).encode())
    reference = check_program(program, preset("isotropic"), name="program", workers=1).report
    assert answer.status_code == 200
    assert reference.program.motions == 140_002
    assert answer.content == reference.to_json().encode()

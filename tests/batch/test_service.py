"""``POST /v1/batch`` and ``GET /v1/batch/{id}`` end to end on the real cluster, the
SQLite store surviving a restart of the application (built twice on the same file)."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from pkmcheck.cli.main import main
from pkmcheck.errors import OptionError
from pkmcheck.kinematics import preset
from pkmcheck_service.app import create_app
from pkmcheck_service.batches import SQLiteStore, new_batch, open_store
from pkmcheck_service.settings import Settings
from tests.batch.test_batch import PROGRAMS
from tests.cli.test_validate import MACHINE
from tests.support.references import CORPUS, corpus_files

#: The bound on the lines a program executes, for the endless loop below.
MAX_LINES = 1000
ENDLESS = "o1 while [1]\nG0 X1\nG0 X2\no1 endwhile\nM2\n"


def _app(store: Path, scheduler: str) -> TestClient:
    settings = Settings(max_concurrent=1, batch_store=f"sqlite://{store}",
                        batch_scheduler=scheduler, max_lines=MAX_LINES)
    return TestClient(create_app(settings))


def _wait_done(client: TestClient, location: str) -> dict[str, Any]:
    deadline = time.monotonic() + 60
    while True:
        answer = client.get(location)
        assert answer.status_code == 200
        status: dict[str, Any] = answer.json()
        assert 0 <= status["done"] <= status["pairs"]
        if status["status"] == "done" or time.monotonic() > deadline:
            return status
        assert status["results"] is None
        time.sleep(0.2)


def test_a_batch_is_validate_s_reports_and_outlives_a_restart(
    scheduler: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    corpus_files()
    store = tmp_path / "batches.sqlite3"
    names = [str(CORPUS / name) for name in PROGRAMS[:2]]
    body = {"programs": [{"name": n, "text": Path(n).read_text()} for n in names],
            "machines": [MACHINE]}
    with _app(store, scheduler) as client:
        accepted = client.post("/v1/batch", json=body)
        assert accepted.status_code == 202
        location = accepted.headers["location"]
        assert accepted.json() == {"id": location.rsplit("/", 1)[1], "status": "queued",
                                   "pairs": 2, "location": location}
        first = _wait_done(client, location)
    assert first["status"] == "done" and first["progress"] == 1.0
    machine_file = tmp_path / "m.json"
    machine_file.write_text(json.dumps(MACHINE))
    expected = []
    for name in names:
        main(["validate", name, "--machine", str(machine_file), "--format", "json"])
        expected.append(json.loads(capsys.readouterr().out))
    assert [r["report"] for r in first["results"]] == expected
    assert [(r["program"], r["machine"], r["status"]) for r in first["results"]] == [
        (names[0], "iso-explicit", "valid"), (names[1], "iso-explicit", "not_valid")]
    # the application built again on the same store: the batch is there, done
    with _app(store, scheduler) as client:
        again = client.get(location)
        assert again.json() == first
        missing = client.get("/v1/batch/nope")
        assert missing.status_code == 404
        assert missing.headers["content-type"] == "application/problem+json"
        bad = client.post("/v1/batch", json={"programs": body["programs"],
                                             "machines": ["no-such-machine"]})
        assert bad.status_code == 400
        assert bad.headers["content-type"] == "application/problem+json"
        assert "no-such-machine" in bad.json()["detail"]
        # 1,001 programs on 100 machines: one pair more than a batch may hold
        many = client.post("/v1/batch", json={
            "programs": [{"name": f"p{i}", "text": "M2\n"} for i in range(1001)],
            "machines": ["isotropic"] * 100})
        assert many.status_code == 413
        assert (many.json()["field"], many.json()["limit"]) == ("programs", 100_000)


def test_an_unfinished_batch_resumes_at_start(scheduler: str, tmp_path: Path) -> None:
    """A batch accepted and one pair done when the service stopped: the next start
    computes the other pairs only; a form posts programs as files."""
    corpus_files()
    store_path = tmp_path / "batches.sqlite3"
    store = open_store(f"sqlite://{store_path}", tmp_path)
    assert isinstance(store, SQLiteStore) and store.path == store_path
    text = (CORPUS / PROGRAMS[2]).read_text()
    batch_id = new_batch(store, [("a.ngc", text), ("b.ngc", text)],
                         [("isotropic", "isotropic", preset("isotropic"))], [None])
    done_before = {"status": "valid", "ok": True, "message": "done before the restart",
                   "report": None}
    store.record(batch_id, 0, done_before)
    assert store.unfinished() == [batch_id]
    with _app(store_path, scheduler) as client:
        status = _wait_done(client, f"/v1/batch/{batch_id}")
        assert status["status"] == "done" and status["done"] == 2
        kept, computed = status["results"]
        assert (kept["message"], kept["report"]) == ("done before the restart", None)
        assert computed["status"] == "valid" and computed["report"]["ok"] is True
        form = client.post("/v1/batch", files=[("program", ("c.ngc", text.encode())),
                                                ("program", ("loop.ngc", ENDLESS.encode()))],
                           data={"machine": "biglide"})
        assert form.status_code == 202, form.text
        result = _wait_done(client, form.headers["location"])["results"]
        assert [(r["program"], r["machine"], r["status"]) for r in result] == [
            ("c.ngc", "biglide", "valid"), ("loop.ngc", "biglide", "refused")]
        # the service's bound on a program's work holds for batches too
        assert "PKMCHECK_MAX_LINES" in result[1]["message"], result[1]["message"]
    assert store.unfinished() == []


def test_the_store_setting(tmp_path: Path) -> None:
    plain = open_store(str(tmp_path / "a.sqlite3"), tmp_path)
    default = open_store("", tmp_path / "spool")
    assert isinstance(plain, SQLiteStore) and plain.path == tmp_path / "a.sqlite3"
    assert isinstance(default, SQLiteStore)
    assert default.path == tmp_path / "spool" / "batches.sqlite3"
    with pytest.raises(OptionError) as refused:
        open_store("redis://cache:6379/0", tmp_path)
    assert str(refused.value) == ("option 'PKMCHECK_BATCH_STORE': no store for 'redis'; "
                                  "expected sqlite:///PATH")

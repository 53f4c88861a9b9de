"""``pkmcheck batch`` on a real cluster (tests/batch/conftest.py): the same reports as
``pkmcheck validate`` one by one, a row a pair, resuming, dead workers, a scheduler out
of reach."""

from __future__ import annotations

import csv
import json
import os
import pty
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pkmcheck.batch.cluster import open_client
from pkmcheck.batch.run import COLUMNS, machines_of, pairs_of, run_batch
from pkmcheck.cli.main import main
from tests.batch.crash import crashing_check
from tests.cli.test_validate import MACHINE  # the isotropic geometry, limits of its own
from tests.support.references import CORPUS, corpus_files

ROOT = Path(__file__).resolve().parents[2]

#: Small corpus programs (a fraction of a second each): valid on both presets (the
#: thread milling, a helix; join), off the table (square).
PROGRAMS = ("cncjs__helical-thread-milling.gcode", "ugs__square.nc", "mattvenn-cad__join.ngc")


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open(newline="", encoding="utf-8") as file:
        reader = csv.DictReader(file)
        assert tuple(reader.fieldnames or ()) == COLUMNS
        return list(reader)


def _validate_json(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    main(["validate", *args, "--format", "json"])
    return capsys.readouterr().out


def test_reports_are_validate_s_and_bad_programs_are_rows(
    scheduler: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    corpus_files()
    machine_file = tmp_path / "m.json"
    machine_file.write_text(json.dumps(MACHINE))
    broken = tmp_path / "broken.ngc"
    broken.write_text("G21\nG1 X1 Q\n")  # nothing checkable before the bad word
    missing = tmp_path / "missing.ngc"
    programs = [str(CORPUS / name) for name in PROGRAMS[:2]] + [str(broken), str(missing)]
    machines = machines_of(["isotropic", str(machine_file)])
    out = tmp_path / "out"
    with open_client(scheduler) as client:
        summary = run_batch(client, pairs_of(programs, machines), out)
    rows = _rows(out)
    assert [(r["program"], r["machine"]) for r in rows] == [
        (p, m) for p in programs for m in ("isotropic", str(machine_file))]
    assert summary.ran == 6 and summary.skipped == 0
    for row in rows[:4]:
        report = (out / row["report"]).read_text(encoding="utf-8")
        assert report == _validate_json(capsys, row["program"], "--machine", row["machine"])
        data = json.loads(report)
        assert row["status"] == data["verdict"]
        assert row["ok"] == ("true" if data["ok"] else "false")
        assert int(row["errors"]) == data["summary"]["errors"]
        assert int(row["warnings"]) == data["summary"]["warnings"]
        assert float(row["cycle_time_s"]) == pytest.approx(data["program"]["duration_s"],
                                                           abs=5e-4)
        assert float(row["margin_mm"]) == pytest.approx(data["summary"]["margin_mm"],
                                                        abs=5e-5)
    assert rows[0]["status"] == "valid" and rows[2]["status"] == "not_valid"
    for row in rows[4:6]:
        assert (row["status"], row["report"]) == ("refused", "")
        assert row["message"].startswith(f"{broken}:2:")
    for row in rows[6:]:
        assert row["status"] == "unreadable"
        assert row["message"] == f"{missing}: cannot read it: No such file or directory"
    assert not summary.ok


def test_rerun_skips_the_pairs_done(scheduler: str, tmp_path: Path) -> None:
    """The command line, piped: one summary line, nothing on stderr; a changed program and
    a new offset are checked again, the rest skipped."""
    corpus_files()
    programs = []
    for name in PROGRAMS[1:]:
        copy = tmp_path / name
        copy.write_bytes((CORPUS / name).read_bytes())
        programs.append(copy)
    out = tmp_path / "out"

    def batch(*extra: str, stderr: int = subprocess.PIPE) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "pkmcheck.cli", "batch", *map(str, programs), "--machine",
             "isotropic", "--machine", "biglide", "--out", str(out), "--scheduler",
             scheduler, *extra], stdout=subprocess.PIPE, stderr=stderr, text=True, cwd=ROOT,
            check=False)

    first = batch()
    assert (first.returncode, first.stderr) == (1, "")
    assert first.stdout == (f"{out / 'results.csv'}: 4 pairs (4 checked, 0 done before): "
                            "2 valid, 2 not valid\n")
    keys = {r["key"] for r in _rows(out)}
    programs[1].write_text(programs[1].read_text() + "(changed)\n")
    second = batch("--offset", "0,0,0", "--offset=-10,0,0")
    # 2 programs x 2 machines x 2 offsets; the G54 of both presets is 0,0,0, so the
    # unchanged program's pairs at 0,0,0 resolve to the same machine: done before
    assert second.stdout.startswith(f"{out / 'results.csv'}: 8 pairs (6 checked, 2 done "
                                    "before): ")
    rows = _rows(out)
    assert len(rows) == 8
    assert [r["offset"] for r in rows[:4]] == ["0,0,0", "-10,0,0"] * 2
    assert {r["key"] for r in rows} & keys == {rows[0]["key"], rows[2]["key"]}
    # on a terminal, the progress bar on stderr
    terminal, tty = pty.openpty()
    try:
        third = batch("--offset", "0,0,0", "--offset=-10,0,0", stderr=tty)
        drawn = os.read(terminal, 4096).decode()
    finally:
        os.close(tty)
        os.close(terminal)
    assert "(0 checked, 8 done before)" in third.stdout
    assert drawn == f"\r[{'#' * 30}] 8/8 pairs\r\n"  # the terminal's newline: CR LF


def test_a_worker_killed_is_retried_twice_is_a_row(scheduler: str, tmp_path: Path) -> None:
    corpus_files()
    text = (CORPUS / PROGRAMS[2]).read_bytes()
    names = ("crash-always.ngc", "crash-once.ngc", "fine.ngc")
    for name in names:
        (tmp_path / name).write_bytes(text)
    pairs = pairs_of([str(tmp_path / n) for n in names], machines_of(["isotropic"]))
    out = tmp_path / "out"
    with open_client(scheduler) as client:
        summary = run_batch(client, pairs, out, task=crashing_check)
    rows = _rows(out)
    assert [(r["status"], r["message"]) for r in rows] == [
        ("failed", "worker died twice while checking it"), ("valid", ""), ("valid", "")]
    deaths = [len(set((tmp_path / f"{n}.deaths").read_text().split()))
              for n in names[:2]]
    assert deaths == [2, 1]  # two workers killed by the first pair, one by the second
    assert not (tmp_path / "fine.ngc.deaths").exists()
    assert summary.ran == 3
    # the dead pair is not final: a rerun (without the crashing task) checks it alone
    with open_client(scheduler) as client:
        again = run_batch(client, pairs, out)
    assert (again.ran, again.skipped) == (1, 2)
    assert [r["status"] for r in _rows(out)] == ["valid"] * 3


def _closed_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def test_a_scheduler_out_of_reach_is_an_error_within_10_s(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    program = tmp_path / "p.ngc"
    program.write_text("G0 X1\nM2\n")
    address = f"tcp://127.0.0.1:{_closed_port()}"
    start = time.monotonic()
    status = main(["batch", str(program), "--out", str(tmp_path / "out"),
                   "--scheduler", address])
    elapsed = time.monotonic() - start
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith(f"pkmcheck: error: scheduler {address}: cannot be reached within "
                          "10 s")
    assert "Traceback" not in err
    assert elapsed < 10.0  # the bound the command promises, not a speed figure


def test_without_a_scheduler_a_local_cluster(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The default: worker processes of this host, started for the batch, no set-up."""
    corpus_files()
    program = str(CORPUS / PROGRAMS[2])
    out = tmp_path / "out"
    status = main(["batch", program, "--out", str(out), "--workers", "1"])
    captured = capsys.readouterr()
    assert (status, captured.err) == (0, "")
    assert captured.out == f"{out / 'results.csv'}: 1 pair (1 checked, 0 done before): 1 valid\n"
    (row,) = _rows(out)
    assert (out / row["report"]).read_text() == _validate_json(capsys, program)

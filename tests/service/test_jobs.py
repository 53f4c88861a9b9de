"""A job's state is the context it is handed, not its module's: two contexts in one
process answer by their own machines and budgets."""

from __future__ import annotations

import json

import pytest

from pkmcheck.errors import GcodeError, MachineError
from pkmcheck_service import jobs
from pkmcheck_service.catalog import MachineCatalog

BODY = json.dumps({"program": "G0 X0 Y0\nG1 X20 F600\nG1 Y20\nG1 X0\nM2\n"}).encode()


def _context(**limits: int) -> jobs.JobContext:
    machines = {k: v for k, v in MachineCatalog().worker_config().items() if k == "isotropic"}
    return jobs._load({"machines": machines, "limits": limits})


def test_two_contexts_in_one_process_keep_their_own_budgets_and_machines() -> None:
    # a report (no trajectory) is validated in chunks, under the report's motion budget
    tight, roomy = _context(max_report_motions=2), _context()
    assert tight.limits["max_report_motions"] == 2
    assert roomy.limits["max_report_motions"] == 50_000_000
    with pytest.raises(GcodeError, match=r"more than 2 motions.*PKMCHECK_MAX_REPORT_MOTIONS"):
        jobs.validate_job(tight, jobs.RawProgramInput("json", BODY))
    answer = jobs.validate_job(roomy, jobs.RawProgramInput("json", BODY))
    report = json.loads(answer.content)
    assert report["ok"] is True and report["program"]["motions"] == 4
    # a context knows only its machines
    empty = jobs._load({"machines": {}})
    with pytest.raises(MachineError, match="unknown machine 'isotropic'"):
        jobs.validate_job(empty, jobs.RawProgramInput("json", BODY))


def test_a_form_and_a_json_body_are_the_same_request() -> None:
    ctx = _context()
    fields = {"offset": "[-10, 5, 0]", "tolerance": "0.01"}
    program = b"G0 X0 Y0\nG1 X20 F600\nM2\n"
    form = jobs.validate_job(ctx, jobs.RawProgramInput("form", program=program, fields=fields))
    body = json.dumps({"program": program.decode(), "offset": [-10, 5, 0],
                       "tolerance": 0.01}).encode()
    as_json = jobs.validate_job(ctx, jobs.RawProgramInput("json", body))
    assert form.content == as_json.content
    assert json.loads(form.content)["machine"]["work_offsets"]["G54"] == [-10.0, 5.0, 0.0]

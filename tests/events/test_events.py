"""Events group the violations of consecutive motions (same check, same joint, same limit)."""

from __future__ import annotations

from pathlib import Path

import pytest

from pkmcheck.events import group_events
from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.report import Violation
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine

CORPUS = Path(__file__).resolve().parents[3] / "shared" / "gcode-corpus"


def violation(
    kind: str, motion: int, worst: float, limit: float, axis: str | None = "rho1"
) -> Violation:
    return Violation.model_validate(
        {
            "kind": kind,
            "severity": "warning" if kind == "joint_speed" else "error",
            "line": 10 + motion,
            "motion": motion,
            "s": (0.0, 1.0),
            "from": (0.0, 0.0, 0.0),
            "to": (1.0, 0.0, 0.0),
            "worst": worst,
            "limit": limit,
            "axis": axis,
            "message": "m",
        }
    )


def test_hand_made_runs() -> None:
    vs = [
        # motions 3, 4, 5 over rho1's upper limit, worst on motion 4
        violation("joint_limit", 3, 101.0, 100.0),
        violation("joint_limit", 4, 107.5, 100.0),
        violation("joint_limit", 5, 102.0, 100.0),
        # motion 7: a gap (motion 6 is fine) starts a new event
        violation("joint_limit", 7, 103.0, 100.0),
        # motion 4 on rho1's *lower* limit: another check
        violation("joint_limit", 4, -120.0, -100.0),
        # rho2 on motions 4 and 5: another joint
        violation("joint_limit", 5, 150.0, 140.0, "rho2"),
        violation("joint_limit", 4, 141.0, 140.0, "rho2"),
        # two stretches of one motion: one event
        violation("lambda_max", 1, 3.5, 3.0, None),
        violation("lambda_max", 1, 3.2, 3.0, None),
    ]
    events = group_events(vs)
    got = [(e.kind, e.axis, e.limit, e.motions, e.count, e.worst, e.worst_line) for e in events]
    assert got == [
        ("lambda_max", None, 3.0, (1, 1), 2, 3.5, 11),
        ("joint_limit", "rho1", 100.0, (3, 5), 3, 107.5, 14),
        ("joint_limit", "rho1", -100.0, (4, 4), 1, -120.0, 14),
        ("joint_limit", "rho2", 140.0, (4, 5), 2, 150.0, 15),
        ("joint_limit", "rho1", 100.0, (7, 7), 1, 103.0, 17),
    ]
    assert events[1].first_line == 13 and events[1].last_line == 15
    assert events[1].message == (
        "rho1 above its upper limit 100.0000 mm on lines 13-15 (3 violations); "
        "worst 107.5000 mm at line 14"
    )
    assert events[2].message.startswith("rho1 below its lower limit -100.0000 mm on line 14 ")
    assert group_events([]) == []


@pytest.mark.skipif(not CORPUS.is_dir(), reason="the shared G-code corpus is not here")
def test_corpus_program_gets_a_few_events() -> None:
    machine = resolve_machine(preset("isotropic"))
    path = CORPUS / "gsender__KB-17_test.gcode"
    report = validate_program(interpret(path.read_bytes(), machine, name=path.name), machine)
    assert len(report.violations) == 354
    events = report.events
    assert 3 <= len(events) <= 12
    assert sum(e.count for e in events) == len(report.violations)
    firsts = [e.motions[0] for e in events]
    assert firsts == sorted(firsts)
    for e in events:
        mine = [
            v
            for v in report.violations
            if v.kind == e.kind
            and v.axis == e.axis
            and v.limit == e.limit
            and e.motions[0] <= v.motion <= e.motions[1]
        ]
        assert len(mine) == e.count
        # consecutive motions: every motion of the run has a violation
        assert {v.motion for v in mine} == set(range(e.motions[0], e.motions[1] + 1))
        far = max(abs(v.worst - v.limit) for v in mine)
        assert abs(e.worst - e.limit) == far
    # the report's JSON carries them before the violations
    text = report.to_json()
    assert text.index('"events"') < text.index('"violations"')

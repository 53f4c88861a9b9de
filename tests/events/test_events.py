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


def test_a_timed_violation_is_an_event_with_its_window_of_time() -> None:
    """On the serial machine (``ρ = P``) a 50 mm cut at 50 mm/s then 1 mm on, joint 1 held
    to 40 mm/s: ρ̇_1 is the path speed, over 40 mm/s from 4/5 of the ramp up to 50 mm/s
    at 2000 mm/s² (20 ms) to where the 1 mm move, having peaked at √(2000 · 1) = 44.7 mm/s
    at 1.025 + 1/√2000 s, slows under 40 mm/s again, (√2000 − 40)/2000 s later: one
    timed violation over both motions (its window certified: its ends within 1 ms
    outside the true crossings), one event among the report's events, as the CLI prints
    it."""
    from pkmcheck.cli.validate import format_text
    from pkmcheck.events import timed_events
    from pkmcheck.pipeline import check_program
    from pkmcheck.report import Report

    program = "G21 G90 G61.1\nG1 X50 F3000\nG1 X51\nM2\n"
    report = check_program(program, "ppp", ini="[JOINT_0]\nMAX_VELOCITY = 40\n",
                           ini_name="m.ini").report
    assert report.timing is not None
    (tv,) = report.timing.violations
    (event,) = report.events
    assert event == timed_events(report.timing.violations)[0]
    assert (event.kind, event.severity, event.axis, event.first_line, event.last_line,
            event.motions, event.count, event.worst_line) == (
        "joint_velocity", "warning", "rho1", 2, 3, (0, 1), 1, 2)
    assert (event.worst, event.limit) == (pytest.approx(50.0, rel=1e-12), 40.0)
    t_in, t_out = 0.8 * 0.025, 1.025 + 2000 ** -0.5 + (2000 ** 0.5 - 40.0) / 2000.0
    assert event.t_start_s == tv.t_start_s and t_in - 1e-3 <= tv.t_start_s <= t_in
    assert event.t_end_s == tv.t_end_s and t_out <= tv.t_end_s <= t_out + 1e-3
    assert event.message == ("rho1 velocity above its limit 40.0000 mm/s on lines 2-3 "
                             "(2 motions); worst 50.0000 mm/s at line 2, t = 0.020–1.050 s")
    assert tv.message == ("rho1 velocity 50 mm/s exceeds its limit 40 mm/s (the feed that "
                          "holds: 2400 mm/min)")
    assert Report.model_validate_json(report.to_json()) == report
    text = format_text(report, "p.ngc", violations=True)
    assert text.count("joint_velocity") == 2 and (
        "p.ngc:2: warning: joint_velocity: rho1 velocity above its limit 40.0000 mm/s on "
        "lines 2-3 (2 motions); worst 50.0000 mm/s at line 2, t = 0.020–1.050 s\n"
        "    p.ngc:2: warning: joint_velocity: rho1 velocity 50 mm/s exceeds its limit "
        "40 mm/s (the feed that holds: 2400 mm/min) (t = 0.020–1.050 s)\n") in text
    # without the INI nothing is timed: no event, and no window in any event's JSON
    plain = check_program(program, "ppp").report
    assert plain.events == [] and "t_start_s" not in plain.to_json()


def test_timed_events_go_among_the_path_events_in_program_order() -> None:
    from pkmcheck.events import with_timed_events
    from pkmcheck.report import TimedViolation

    path = group_events([violation("joint_limit", 0, 5.0, 4.0),
                         violation("joint_limit", 3, 5.0, 4.0)])
    timed = [TimedViolation(kind=k, line=12, last_line=13, motions=(2, 3), axis="rho2",
                            worst=9.0, worst_line=12, limit=3.0, t_start_s=0.5,
                            t_end_s=0.75, message="m")
             for k in ("joint_acceleration", "joint_velocity")]
    merged = with_timed_events(path, timed)
    assert [(e.kind, e.motions[0]) for e in merged] == [
        ("joint_limit", 0), ("joint_velocity", 2), ("joint_acceleration", 2),
        ("joint_limit", 3)]
    assert [e.t_start_s for e in merged] == [None, 0.5, 0.5, None]
    assert merged[1].message == ("rho2 velocity above its limit 3.0000 mm/s on lines 12-13 "
                                 "(2 motions); worst 9.0000 mm/s at line 12, t = 0.500–0.750 s")

"""A check registered from tests/ (``y_positive``, :mod:`tests.extending.toy_check`) runs
through the validation into the report's violations, its events and its JSON, beside the
built-in checks, which are unchanged; it leaves with its ``with`` block."""

from __future__ import annotations

import json

import pytest

from pkmcheck.checks import kinds, registered
from pkmcheck.events import group_events
from pkmcheck.gcode import interpret
from pkmcheck.kinematics.machine import load_machine
from pkmcheck.report import KINDS, Report, Violation
from pkmcheck.validate import validate_program
from pkmcheck.validate.machine_numbers import resolve
from tests.extending.toy_check import Y_POSITIVE

#: From the isotropic machine's initial position (0, 0): up to Y 80, on to Y 100, back to
#: Y 0 (machine coordinates). The part is on the table (``P = T0 − M``) and the table
#: origin is at ``T0_y = 86.8928... mm``, so the table's Y is negative beyond machine
#: Y = T0_y: from s = (T0_y − 80)/20 on line 2 and until s = (100 − T0_y)/100 on line 3.
PROGRAM = b"G1 X0 Y80 F600\nG1 Y100\nG1 Y0\n"


def report_of_program() -> Report:
    machine = resolve(load_machine("isotropic"))
    return validate_program(interpret(PROGRAM, machine, name="y.ngc"), machine)


def test_the_toy_check_reports_the_stretches_where_it_fails() -> None:
    machine = resolve(load_machine("isotropic"))
    assert machine.table_origin is not None
    t0y = machine.table_origin[1]
    without = report_of_program()
    with registered(Y_POSITIVE) as check:
        assert kinds() == (*KINDS, "y_positive") and check.rows == (16, 17)
        report = report_of_program()
    assert kinds() == KINDS  # gone with its block
    assert without.ok and not without.violations  # the path is valid for every built-in check
    assert not report.ok and report.verdict == "not_valid"
    assert [(v.kind, v.line, v.severity, v.axis) for v in report.violations] == [
        ("y_positive", 2, "error", None),
        ("y_positive", 3, "error", None),
    ]
    first, second = report.violations
    # entry and exit within 1 µm of path (20 mm and 100 mm long lines), on the outside
    assert first.s[0] == pytest.approx((t0y - 80.0) / 20.0, abs=1e-3 / 20)
    assert first.s[0] <= (t0y - 80.0) / 20.0 and first.s[1] == 1.0
    assert second.s[0] == 0.0 and second.s[1] >= (100.0 - t0y) / 100.0
    assert second.s[1] == pytest.approx((100.0 - t0y) / 100.0, abs=1e-3 / 100)
    # the worst point: the far end of line 2, where the table's Y is T0_y − 100
    assert first.worst == pytest.approx(t0y - 100.0, abs=1e-6) and first.limit == 0.0
    assert first.message.startswith(f"table Y = {t0y - 100.0:.4f} mm below 0 mm (s = ")
    assert report.summary.by_kind == {"y_positive": 2} and report.summary.errors == 2


def test_the_toy_checks_violations_make_one_event_and_round_trip_through_json() -> None:
    with registered(Y_POSITIVE):
        report = report_of_program()
        (event,) = report.events
        assert group_events(report.violations) == report.events
        assert (event.kind, event.first_line, event.last_line, event.count) == (
            "y_positive", 2, 3, 2,
        )
        assert event.message.startswith("table Y below 0 mm on lines 2-3 (2 violations); worst ")
        assert event.message.endswith(" mm at line 2")
        # the headline says it in the check's declared shop-floor words
        assert report.headline == "The table point's Y goes negative (lines 2–3)"
        text = report.to_json()
        assert Report.model_validate_json(text) == report
        assert "y_positive" in json.dumps(Report.model_json_schema())
    # outside its block the kind is unknown again, to a report read back as to the schema
    with pytest.raises(ValueError, match="unknown check 'y_positive'"):
        Report.model_validate_json(text)
    assert "y_positive" not in json.dumps(Violation.model_json_schema())


def test_a_check_declared_as_leaving_the_table_is_said_in_table_terms() -> None:
    # the path goes up to machine Y 100, inside the table square: it stays over the
    # table, and the headline says which check fails there in its words
    from dataclasses import replace

    with registered(replace(Y_POSITIVE, leaves="table")):
        report = report_of_program()
    assert report.headline == (
        "The path stays over the table but the table point's Y goes negative (lines 2–3)")


def test_a_check_added_at_run_time_needs_its_enclosure_and_a_new_kind() -> None:
    from dataclasses import replace

    with pytest.raises(ValueError, match="needs bound and value"), registered(
        replace(Y_POSITIVE, bound=None)
    ):
        pass
    with pytest.raises(ValueError, match="already declared"), registered(
        replace(Y_POSITIVE, kind="z_limit")
    ):
        pass
    # nor the kind of a timed check, nor a check of the timed family
    with pytest.raises(ValueError, match="already declared"), registered(
        replace(Y_POSITIVE, kind="joint_velocity")
    ):
        pass
    with pytest.raises(ValueError, match="only a path check"), registered(
        replace(Y_POSITIVE, family="timed")
    ):
        pass
    assert kinds() == KINDS


def test_the_toy_check_runs_on_the_generic_paving_too() -> None:
    # the skewed toy morphology has no compiled kernel: the generic paving encloses the
    # check by its own bound (P_y of the tool-carried table point, P = M here) and takes
    # its worst value from its own value; line 2 runs from Y 10 to Y −10, so P_y < 0 from
    # s = 1/2 on, worst −10 mm at its end; line 3 comes back, P_y < 0 until s = 1/2
    from tests.mechanisms.toy import toy_machine

    machine = toy_machine()
    source = "G21 G90 G1 F600 X0 Y10\nG1 Y-10\nG1 Y10\n"
    with registered(Y_POSITIVE):
        report = validate_program(interpret(source, machine), machine)
    assert [(v.kind, v.line, v.severity, v.axis) for v in report.violations] == [
        ("y_positive", 2, "error", None),
        ("y_positive", 3, "error", None),
    ]
    first, second = report.violations
    assert first.s[0] == pytest.approx(0.5, abs=1e-3 / 20) and first.s[0] <= 0.5
    assert second.s[1] == pytest.approx(0.5, abs=1e-3 / 20) and second.s[1] >= 0.5
    assert (first.s[1], second.s[0]) == (1.0, 0.0)
    assert first.worst == pytest.approx(-10.0, abs=1e-9) and first.limit == 0.0
    assert first.message.startswith("table Y = -10.0000 mm below 0 mm (s = ")

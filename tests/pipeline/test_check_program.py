"""check_program: the one orchestration gives what its steps give one by one."""

from __future__ import annotations

import json
import math
import sys

import pytest

from pkmcheck.errors import OptionError
from pkmcheck.gcode import interpret, parse_tool_table
from pkmcheck.kinematics import preset
from pkmcheck.pipeline import (
    MAX_TOLERANCE_MM,
    check_program,
    check_tolerance,
    machine_for_request,
    parse_vector,
)
from pkmcheck.trajectory import joint_trajectory, to_csv
from pkmcheck.validate import validate_program

PROGRAM = "G21 G90 G17\nG0 X0 Y0 Z5\nT1 M6 G43\nG1 X20 Y10 F600\nG2 X40 Y10 I10 J0\nM2\n"
TOOLS = "T1 P1 Z10 ;ten\n"


def test_same_report_as_the_steps() -> None:
    base = preset("isotropic")
    tools = parse_tool_table(TOOLS)
    checked = check_program(
        PROGRAM, base, name="p.ngc", tools=tools, offset=(5.0, -3.0, 0.0),
        initial_position=(1.0, 2.0, 30.0), initial_position_from="the test",
        tolerance=0.01, report_trajectory=True, export="csv",
    )
    machine = machine_for_request(base, offset=(5.0, -3.0, 0.0),
                                  initial_position=(1.0, 2.0, 30.0))
    program = interpret(PROGRAM, machine, tools, name="p.ngc")
    report = validate_program(program, machine, tolerance=0.01, trajectory=True,
                              initial_position_source="the test")
    assert json.loads(checked.report.to_json()) == json.loads(report.to_json())
    assert checked.report.machine.work_offsets["G54"] == (5.0, -3.0, 0.0)
    assert any("from the test" in n.message for n in checked.report.notices)
    assert checked.exported == to_csv(
        joint_trajectory(program.motions, report.machine, tolerance=0.01)
    )
    assert checked.picture is None


def test_without_initial_position_the_machine_is_named() -> None:
    checked = check_program(PROGRAM, preset("isotropic"), tools=parse_tool_table(TOOLS))
    assert any("from the machine description" in n.message for n in checked.report.notices)
    assert checked.trajectory is None and checked.exported is None
    assert checked.report.trajectory is None


def test_picture_and_bad_formats() -> None:
    checked = check_program("G0 X1\nM2\n", preset("isotropic"), picture="svg")
    assert checked.picture is not None and checked.picture.lstrip().startswith(b"<?xml")
    with pytest.raises(OptionError, match="expected svg or png for a plot, got 'csv'"):
        check_program("G0 X1\nM2\n", preset("isotropic"), picture="csv")
    with pytest.raises(OptionError, match="expected json, csv or gcode for a trajectory"):
        check_program("G0 X1\nM2\n", preset("isotropic"), export="png")


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, MAX_TOLERANCE_MM, "fine", ""])
def test_tolerance_rejected(bad: float | str) -> None:
    with pytest.raises(OptionError, match="option '--tolerance': expected a length of at least"):
        check_tolerance(bad, "--tolerance")
    with pytest.raises(OptionError, match="option 'tolerance'"):
        check_program("G0 X1\nM2\n", preset("isotropic"), tolerance=bad)  # type: ignore[arg-type]


def test_tolerance_accepted_and_floor() -> None:
    assert check_tolerance(0.5) == 0.5
    assert check_tolerance(" 0.25 ") == 0.25
    assert check_tolerance(999.0) == 999.0
    assert check_tolerance(1e-4, floor=1e-4) == 1e-4
    with pytest.raises(OptionError, match=r"at least 0\.0001 mm, got 5e-05"):
        check_tolerance(5e-5, floor=1e-4)


@pytest.mark.parametrize(
    ("field", "vector"),
    [
        ("offset", (0.0, 2e6, 0.0)),
        ("initial_position", (0.0, 1.1256439980885837e146, 9007199254740992.0)),
        ("initial_position", (-1_000_000.001, 0.0, 0.0)),
    ],
)
def test_a_coordinate_beyond_what_a_machine_may_hold_is_refused(
    field: str, vector: tuple[float, float, float]
) -> None:
    # the offset and the initial position become part of the machine the report
    # describes, which holds coordinates within ±1,000,000 mm (a report once described
    # a machine at 1.1e146 mm that its own schema refuses)
    with pytest.raises(OptionError) as exc:
        machine_for_request(preset("isotropic"), **{field: vector})
    assert exc.value.option == field
    assert exc.value.detail.startswith(
        "expected coordinates within ±1,000,000 mm (machine coordinates), got ["
    )


def test_coordinates_at_the_bound_are_kept() -> None:
    machine = machine_for_request(
        preset("isotropic"), offset=(1e6, -1e6, 0.0), initial_position=(-1e6, 1e6, 5.0)
    )
    assert machine.work_offsets["G54"] == (1e6, -1e6, 0.0)
    assert machine.initial_position == (-1e6, 1e6, 5.0)


def test_parse_vector_refuses_a_coordinate_beyond_the_bound() -> None:
    assert parse_vector("1e6, -1e6, 0", "--offset") == (1e6, -1e6, 0.0)
    with pytest.raises(OptionError) as exc:
        parse_vector("0,2e6,0", "--offset")
    assert str(exc.value) == (
        "option '--offset': expected coordinates within ±1,000,000 mm (machine coordinates), "
        "got '0,2e6,0'"
    )


def _large_program(lines: int) -> bytes:
    """A raster that leaves the isotropic preset's zone now and then, ``lines`` lines."""
    rows = ["G21 G90 G17", "G0 X0 Y0 Z5", "G1 F1200 Z-1"]
    for k in range(lines):
        x, y = (k % 400) * 0.75, (k // 400) * 0.5
        line = f"X{x:.4f} Y{y:.4f} Z{-1 - 0.001 * (k % 7):.4f}"
        rows.append({50: f"G2 X{x:.4f} Y{y:.4f} R200 F900", 51: "G1 " + line}.get(k % 97, line))
    return ("\n".join([*rows, "M2"]) + "\n").encode()


def test_a_large_program_on_a_preset_by_name_is_the_same_check(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # by name and at least OVERLAP_BYTES, the program is interpreted on the preset's
    # setup while its description loads: the report is the description's, bit for bit
    import pkmcheck.pipeline as pipeline

    data = _large_program(50_000)
    assert len(data) >= pipeline.OVERLAP_BYTES
    overlapped: list[str] = []
    real = pipeline._interpret_while_loading

    def spy(name, setup, run):  # type: ignore[no-untyped-def]
        overlapped.append(name)
        return real(name, setup, run)

    monkeypatch.setattr(pipeline, "_interpret_while_loading", spy)
    interval = sys.getswitchinterval()
    by_name = check_program(data, "isotropic", name="big.ngc", workers=2)
    assert overlapped == ["isotropic"]
    assert sys.getswitchinterval() == interval
    by_model = check_program(data, preset("isotropic"), name="big.ngc", workers=2)
    assert overlapped == ["isotropic"]  # a description is used as it is
    assert not by_model.report.ok and by_model.report.summary.errors > 0
    assert by_name.report.to_json() == by_model.report.to_json()
    # with an offset the description is loaded first, then moved
    moved = check_program(data, "isotropic", name="big.ngc", offset=(50.0, 60.0, 0.0))
    assert overlapped == ["isotropic"]
    assert moved.report.machine.work_offsets["G54"] == (50.0, 60.0, 0.0)
    assert moved.report.to_json() != by_model.report.to_json()


def test_errors_on_the_overlapped_path_are_the_program_s(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import pkmcheck.pipeline as pipeline
    from pkmcheck.errors import GcodeError, MachineError

    monkeypatch.setattr(pipeline, "OVERLAP_BYTES", 0)
    interval = sys.getswitchinterval()
    expected = r"p\.ngc:3:5: error: named parameter #<_nope> not defined"
    with pytest.raises(GcodeError, match=expected):
        check_program("G21\nG1 X1 F100\nG1 X#<_nope>\nM2\n", "ppp", name="p.ngc")
    assert sys.getswitchinterval() == interval
    small = check_program("G21\nG1 X1 F100\nM2\n", "ppp")
    assert small.report.ok and small.report.machine.name == "ppp"
    with pytest.raises(MachineError, match="unknown machine 'nope'"):
        check_program("G21\nM2\n", "nope")


def test_overlapping_checks_on_threads_put_the_switch_interval_back(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # two large checks interpreting at once on threads (a barrier holds each until both
    # are in), each lowering the interval: the first to end leaves it low for the other,
    # the last restores the caller's
    import threading

    import pkmcheck.gcode.program as program_module
    import pkmcheck.pipeline as pipeline

    data = _large_program(50_000)
    interval = sys.getswitchinterval()
    both_in = threading.Barrier(2, timeout=60)
    at_end: list[float] = []
    real = program_module.interpret

    def interpret(*args, **kw):  # type: ignore[no-untyped-def]
        both_in.wait()
        out = real(*args, **kw)
        at_end.append(sys.getswitchinterval())
        return out

    monkeypatch.setattr(program_module, "interpret", interpret)
    threads = [threading.Thread(target=check_program, args=(data, "isotropic"))
               for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert at_end == [pipeline.OVERLAP_SWITCH_INTERVAL_S] * 2
    assert sys.getswitchinterval() == interval


def test_the_timing_beside_the_validation_is_the_one_after_it(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The timing runs on a thread beside the validation: its report is the one the
    steps give in turn (the timing's constant-feed estimate the validation's), and what
    the timing or the chain points raise is raised by the check."""
    from pkmcheck import timed
    from pkmcheck.dynamics import dynamics_from_ini
    from pkmcheck.planner import naivecam

    ini = "[JOINT_0]\nMAX_VELOCITY = 5\n"
    checked = check_program(PROGRAM, "isotropic", tools=parse_tool_table(TOOLS), ini=ini)
    report, timing = checked.report, checked.report.timing
    assert timing is not None and timing.violations
    dynamics = dynamics_from_ini(ini, report.machine, name="<ini>").dynamics
    alone = timed.timing_of(checked.program.motions, report.machine, dynamics,
                            report.program.duration_s)
    assert timing.model_dump() == alone.model_dump()
    assert timing.constant_feed_estimate_s == report.program.duration_s > 0

    def fails(*args: object, **kwargs: object) -> None:
        raise OptionError("ini", "the planner failed here")

    for module, name in ((timed, "timing_of"), (naivecam, "program_chains")):
        with monkeypatch.context() as mp:
            mp.setattr(module, name, fails)
            with pytest.raises(OptionError, match="the planner failed here"):
                check_program(PROGRAM, "isotropic", tools=parse_tool_table(TOOLS), ini=ini)

"""Dynamics from a LinuxCNC INI: the generated configuration reads back as the defaults,
missing sections fall back with a notice, nonsense is an error at its line."""

from __future__ import annotations

from pathlib import Path

import pytest

from pkmcheck.cli.main import main
from pkmcheck.dynamics import ACCELERATION_MM_S2, default_dynamics, dynamics_from_ini
from pkmcheck.errors import IniError
from pkmcheck.kinematics.machine import load_machine


@pytest.mark.parametrize("spec", ["isotropic", "ppp"])
def test_generated_ini_reads_back_as_the_defaults(spec: str, tmp_path: Path) -> None:
    """One source: the INI ``pkmcheck linuxcnc`` writes holds the default dynamics."""
    assert main(["linuxcnc", "--machine", spec, "--out", str(tmp_path / "cfg")]) == 0
    machine = load_machine(spec)
    read = dynamics_from_ini((tmp_path / "cfg" / "pkmcheck.ini").read_text(), machine)
    assert read.dynamics == default_dynamics(machine)
    assert read.notices == ()
    # the isotropic preset: rapid 15000 mm/min = 250 mm/s, joints 30000 mm/min = 500 mm/s
    if spec == "isotropic":
        assert read.dynamics.max_linear_velocity == 250.0
        assert read.dynamics.joint_max_velocity == (500.0, 500.0, 250.0)
        assert read.dynamics.axis_max_acceleration == (ACCELERATION_MM_S2,) * 3


def test_values_missing_sections_and_first_key_wins() -> None:
    machine = load_machine("isotropic")
    text = "\n".join([
        "# a comment",
        "[TRAJ]",
        "MAX_LINEAR_VELOCITY = 120",
        "MAX_LINEAR_VELOCITY = 999",  # LinuxCNC reads the first
        "ARC_BLEND_OPTIMIZATION_DEPTH = 12",
        "[AXIS_X]",
        "MAX_ACCELERATION = 1.5e3",
        "[JOINT_1]",
        "MAX_VELOCITY = 100",
        "[EMCMOT]",
        "SERVO_PERIOD = 500000",
    ])
    read = dynamics_from_ini(text, machine)
    d = read.dynamics
    assert d.max_linear_velocity == 120.0
    assert d.axis_max_acceleration == (1500.0, 2000.0, 2000.0)
    assert d.joint_max_velocity == (500.0, 100.0, 250.0)
    assert d.servo_period_s == pytest.approx(5e-4)
    assert d.arc_blend_optimization_depth == 12
    assert any("no [AXIS_Y] section" in n for n in read.notices)
    assert any("no [JOINT_0] section" in n for n in read.notices)
    assert any("[TRAJ]MAX_LINEAR_ACCELERATION" in n for n in read.notices)


@pytest.mark.parametrize(("value", "column"), [("0", 20), ("-5", 20), ("nan", 20),
                                               ("fast", 20), ("inf", 20)])
def test_nonsense_is_an_error_at_its_line(value: str, column: int) -> None:
    text = f"[AXIS_Y]\nMIN_LIMIT = 0\nMAX_ACCELERATION = {value}\n"
    with pytest.raises(IniError) as err:
        dynamics_from_ini(text, load_machine("isotropic"), name="m.ini")
    (d,) = err.value.diagnostics
    assert (d.line, d.column) == (3, column)
    assert d.format() == (f"m.ini:3:{column}: error: [AXIS_Y]MAX_ACCELERATION must be a "
                          f"positive number (at most 1e+06 mm/s²), got '{value}'")


def test_cli_ini_error_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    program = tmp_path / "p.ngc"
    program.write_text("G0 X1\nM2\n")
    ini = tmp_path / "bad.ini"
    ini.write_text("[TRAJ]\nMAX_LINEAR_VELOCITY = 100\n[JOINT_0]\nMAX_VELOCITY = -1\n")
    assert main(["validate", str(program), "--ini", str(ini)]) == 2
    err = capsys.readouterr().err
    assert f"{ini}:4:16: error: [JOINT_0]MAX_VELOCITY must be a positive number" in err


def test_cli_prints_the_timing_and_its_warnings(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """50 mm at 50 mm/s then back: 2 × 1.025 s timed against 2 s at constant feed; the
    joints held to 40 mm/s, rho1 is over its limit on both lines (one warning)."""
    program = tmp_path / "p.ngc"
    program.write_text("G21 G90 G61.1\nG1 X50 F3000\nG1 X0\nM2\n")
    ini = tmp_path / "m.ini"
    ini.write_text("[JOINT_0]\nMAX_VELOCITY = 40\n")
    assert main(["validate", str(program), "--ini", str(ini)]) == 0  # warnings only
    captured = capsys.readouterr()
    assert ("timed (LinuxCNC's planner, exact stop): 0:00:02.0 (constant feed: "
            "0:00:02.0), 0.100 s accelerating; 1 joint velocity/acceleration warning(s)"
            ) in captured.out
    assert f"{program}:2: warning: joint_velocity: rho1 velocity" in captured.out
    assert "the INI has no [TRAJ] section" in captured.err


def test_machine_dynamics_time_the_program_and_go_into_the_generated_ini(
        tmp_path: Path) -> None:
    """A description's ``dynamics`` times the program without an INI, and the
    configuration generated for it reads back as the same dynamics."""
    import json

    from pkmcheck.kinematics.machine import PRESETS_DIR
    from pkmcheck.pipeline import check_program

    data = json.loads((PRESETS_DIR / "isotropic.json").read_text())
    data["name"] = "slow"
    data["dynamics"] = {
        "max_linear_velocity": 100.0, "max_linear_acceleration": 500.0,
        "axis_max_velocity": [100.0, 80.0, 50.0], "axis_max_acceleration": [500.0] * 3,
        "joint_max_velocity": [90.0, 90.0, 50.0], "joint_max_acceleration": [400.0] * 3,
    }
    spec = tmp_path / "slow.json"
    spec.write_text(json.dumps(data))
    machine = load_machine(str(spec))
    timing = check_program("G61.1 G1 X50 F6000\nM2\n", machine).report.timing
    # 50 mm capped at the X axis's 100 mm/s, a = 500 mm/s²: ramps of 0.2 s
    assert timing is not None and timing.cycle_time_s == pytest.approx(0.5 + 0.2)
    assert timing.model == "exact_stop"
    # in the controller's start-up G64 the one move keeps its parabolic end condition,
    # half the acceleration: ramps of 0.4 s over 20 mm each, 10 mm at 100 mm/s
    timing = check_program("G1 X50 F6000\nM2\n", machine).report.timing
    assert timing is not None and timing.model == "blend"
    assert timing.cycle_time_s == pytest.approx(0.8 + 0.1)
    assert main(["linuxcnc", "--machine", str(spec), "--out", str(tmp_path / "cfg")]) == 0
    read = dynamics_from_ini((tmp_path / "cfg" / "pkmcheck.ini").read_text(), machine)
    assert read.dynamics == machine.dynamics

"""The joint trajectory timed by the planner model: time stamps of the exact-stop
trapezoid, the joints' velocity and acceleration at each point, and the exporters'
extra columns (without dynamics nothing changes)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.cli.main import main
from pkmcheck.dynamics import default_dynamics
from pkmcheck.pipeline import check_program
from pkmcheck.trajectory import RATE_COLUMNS, joint_trajectory, to_csv, to_json, to_model

INI = "[TRAJ]\nMAX_LINEAR_VELOCITY = 250\n"


def test_a_straight_move_on_the_serial_machine() -> None:
    """ppp carries the table: ρ_1 = P_x = origin − X. 50 mm at 50 mm/s with ramps of
    25 ms: the end at 1.025 s, at rest at both ends; ρ̈_1 = −Ẍ = −2000 mm/s² as it starts
    and +2000 as it stops (the point ending a motion carries its deceleration)."""
    checked = check_program("G61.1 G1 X50 F3000\nM2\n", "ppp", ini=INI)
    machine = checked.report.machine
    traj = joint_trajectory(checked.program.motions, machine,
                            dynamics=default_dynamics(machine))
    assert traj.t_s == pytest.approx([0.0, 1.025])
    assert traj.velocity is not None and traj.acceleration is not None
    assert traj.velocity == pytest.approx(np.zeros((2, 3)))
    assert traj.acceleration == pytest.approx(np.array([[-2000.0, 0, 0], [2000.0, 0, 0]]))


def test_points_along_a_long_move_follow_the_trapezoid() -> None:
    """On the isotropic machine a 200 mm cut is subdivided; each point's time inverts
    the trapezoid (d = a t²/2 on the ramp, then d_ramp + v (t − t_ramp)), and cruising
    points carry no tangential acceleration."""
    checked = check_program("G61.1 G1 X200 F6000\nM2\n", "isotropic", ini=INI,
                            trajectory=True)
    traj = checked.trajectory
    assert traj is not None and traj.velocity is not None
    assert traj.t_s.size > 4
    d = np.abs(traj.points[:, 0])
    v, a = 100.0, 2000.0
    expected = np.where(d < 2.5, np.sqrt(2 * d / a),
                        np.where(d > 197.5, 2.05 - np.sqrt(2 * (200 - d) / a),
                                 0.05 + (d - 2.5) / v))
    assert traj.t_s == pytest.approx(expected, abs=1e-9)
    assert traj.t_s[-1] == pytest.approx(2.05)
    timing = checked.report.timing
    assert timing is not None and timing.cycle_time_s == pytest.approx(2.05)


def test_exports_carry_the_rates_only_with_dynamics(tmp_path: Path) -> None:
    program = tmp_path / "p.ngc"
    program.write_text("G1 X20 Y10 F3000\nG2 X30 Y0 I10 J0\nM2\n")
    ini = tmp_path / "m.ini"
    ini.write_text(INI)
    timed, plain = tmp_path / "timed.csv", tmp_path / "plain.csv"
    assert main(["validate", str(program), "--ini", str(ini), "--trajectory", str(timed)]) == 0
    assert main(["validate", str(program), "--trajectory", str(plain)]) == 0
    head = timed.read_text().splitlines()[0].split(",")
    assert head == ["t_s", "line", "x", "y", "z", "rho1", "rho2", "rho3", *RATE_COLUMNS]
    assert plain.read_text().splitlines()[0] == "t_s,line,x,y,z,rho1,rho2,rho3"
    rows = np.array([[float(v) for v in r.split(",")] for r in timed.read_text().splitlines()[1:]])
    assert rows[-1, 0] > float(plain.read_text().splitlines()[-1].split(",")[0])  # slower
    assert np.abs(rows[:, 8:10]).max() > 10.0  # the legs move at tens of mm/s
    checked = check_program(program.read_text(), "isotropic", ini=INI, trajectory=True)
    assert checked.trajectory is not None
    model = to_model(checked.trajectory)
    assert model.rho1_dot is not None and len(model.rho1_dot) == model.points
    assert to_csv(checked.trajectory).splitlines()[0].endswith(",rho3_ddot")
    # the streamed JSON is the model's, rate columns included
    assert json.loads(to_json(checked.trajectory)) == json.loads(model.model_dump_json())
    assert not math.isnan(rows[:, 8:].sum())

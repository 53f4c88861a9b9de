"""Joint trajectories: deviation by dense forward kinematics, exporters, read-back."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import MotionKind, Motions
from pkmcheck.kinematics import MachineDescription, preset
from pkmcheck.mechanisms import kinematics_for
from pkmcheck.trajectory import JointTrajectory, joint_trajectory, to_csv, to_gcode, to_json
from tests.support.bruteforce import curve, make_motions

ISO = preset("isotropic").model_copy(
    update={"joint_limits": ((-250.0, 260.0), (-100.0, 380.0)), "table_origin": (373.0, 87.0)}
)
BIGLIDE = preset("biglide").model_copy(
    update={"joint_limits": ((-100.0, 100.0), (-100.0, 100.0)), "table_origin": (281.0, 275.0)}
)


def program() -> Motions:
    return make_motions(
        [
            {"kind": MotionKind.RAPID, "start": (0, 0, 0), "end": (-60, 40, 5)},
            {"kind": MotionKind.LINE, "start": (-60, 40, 5), "end": (60, -30, -2), "feed": 800},
            {  # G17 helix, 1.5 turns
                "kind": MotionKind.ARC,
                "start": (60, -30, -2),
                "end": (20, -30, -6),
                "center": (40, -30, -2),
                "direction": 1,
                "turns": 1,
                "feed": 1200,
            },
            {  # G18 arc
                "kind": MotionKind.ARC,
                "start": (20, -30, -6),
                "end": (0, -30, 14),
                "center": (0, -30, -6),
                "plane": 1,
                "direction": -1,
                "inverse_time": 3.0,
                "feed": math.nan,
            },
        ]
    )


def deviation(traj: JointTrajectory, machine: MachineDescription, motions: Motions) -> float:
    """Largest distance from the joint-linear interpolation (dense FK) to the path."""
    kin = kinematics_for(machine)
    dense = np.concatenate(
        [curve(motions, i, np.linspace(0.0, 1.0, 400_001)) for i in range(len(motions))]
    )
    tree = cKDTree(dense)
    u = np.linspace(0.0, 1.0, 101)[None, :, None]
    rho = (1 - u) * traj.joints[:-1, None, :] + u * traj.joints[1:, None, :]
    flat = rho.reshape(-1, 3)
    p, ok = kin.forward_kinematics(flat[:, :2])
    assert ok.all()
    t0 = np.asarray(machine.table_origin)
    xyz = np.column_stack([t0[None, :] - p, flat[:, 2]])  # carrier: table
    dist, _ = tree.query(xyz)
    # the dense polyline itself is within (spacing²/8r) of the curve: negligible here
    return float(dist.max())


@pytest.mark.parametrize("machine", [ISO, BIGLIDE], ids=["isotropic", "biglide"])
@pytest.mark.parametrize("tol", [1e-3, 1e-2])
def test_deviation_below_tolerance(machine: MachineDescription, tol: float) -> None:
    motions = program()
    traj = joint_trajectory(motions, machine, tolerance=tol)
    dev = deviation(traj, machine, motions)
    assert dev <= tol
    assert dev > tol / 50  # the subdivision is not wastefully fine
    # points lie on the path, joints are the inverse kinematics of the points
    kin = kinematics_for(machine)
    rho, _ = kin.inverse_kinematics(np.asarray(machine.table_origin) - traj.points[:, :2])
    np.testing.assert_allclose(traj.joints[:, :2], rho, atol=1e-9)


def test_time_stamps() -> None:
    motions = program()
    traj = joint_trajectory(motions, ISO)
    rapid = math.dist((0, 0, 0), (-60, 40, 5)) / ISO.rapid_rate * 60
    line = math.dist((-60, 40, 5), (60, -30, -2)) / 800 * 60
    helix = math.hypot(20 * 3 * math.pi, 4) / 1200 * 60
    g93 = 60 / 3.0
    assert traj.duration_s == pytest.approx(rapid + line + helix + g93, rel=1e-9)
    assert np.all(np.diff(traj.t_s) >= 0)
    assert traj.t_s[0] == 0.0
    # the end of the rapid is a point, at its time
    k = int(np.argmin(np.abs(traj.t_s - rapid)))
    np.testing.assert_allclose(traj.points[k], (-60, 40, 5), atol=1e-9)
    assert traj.line[k] == 1


def test_csv_and_json() -> None:
    traj = joint_trajectory(program(), ISO)
    text = to_csv(traj)
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["t_s", "line", "x", "y", "z", "rho1", "rho2", "rho3"]
    assert len(rows) == traj.t_s.size + 1
    np.testing.assert_allclose(
        [float(v) for v in rows[-1][2:]], [*traj.points[-1], *traj.joints[-1]], atol=1e-6
    )
    data = json.loads(to_json(traj))
    assert data["points"] == traj.t_s.size
    assert data["rho2"][5] == pytest.approx(traj.joints[5, 1])
    assert data["tolerance_mm"] == 1e-3


def test_joint_space_program_reads_back() -> None:
    motions = program()
    traj = joint_trajectory(motions, ISO)
    text = to_gcode(traj)
    ppp = preset("ppp").model_copy(
        update={
            "joint_limits": ((-1e4, 1e4), (-1e4, 1e4)),
            "initial_position": tuple(float(v) for v in traj.joints[0]),
        }
    )
    back = interpret(text, ppp, name="joint.ngc").motions
    ends = back.end[back.kind != MotionKind.RAPID]
    np.testing.assert_allclose(ends, traj.joints[1:], atol=2e-6)
    duration_s = 60.0 * float(np.nansum(1.0 / back.inverse_time))
    assert duration_s == pytest.approx(traj.duration_s, rel=1e-3)
    # the joint-space path maps back onto the programmed points
    p, _ = kinematics_for(ISO).forward_kinematics(ends[:, :2])
    np.testing.assert_allclose(np.asarray(ISO.table_origin) - p, traj.points[1:, :2], atol=1e-5)

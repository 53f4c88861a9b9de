"""Serial and parallel singularities with wide λ bounds, where their thresholds bind
before λ, against the brute-force oracle."""

from __future__ import annotations

import math

import numpy as np

from pkmcheck import check_program
from pkmcheck.gcode.motions import MotionKind
from pkmcheck.kinematics import MachineDescription
from tests.support.bruteforce import curve, mechanism
from tests.validate.checks import (
    validate,
)
from tests.validate.test_bruteforce import compare, iso, machine_xy


def test_serial_and_parallel_singularities_bind_before_lambda() -> None:
    """λ bounds (1e-3, 1e3): the serial (|cos| < 0.01) and parallel (δ < 0.01) thresholds
    bind first; a line approaching leg 1's reach limit without leaving it, and an arc
    crossing the parallel-singular circle |ν| = 1, ν_1 ν_2 < 0, and back."""
    m = iso(joint_limits=((-1e4, 1e4), (-1e4, 1e4)), lambda_bounds=(1e-3, 1e3))
    py_max = 400.0 * math.sqrt(1 - 0.5e-4)  # |ν_1| = 0.999975: serial, reachable
    cx, cy = machine_xy(80.0, -240.0)
    rows: list[dict[str, object]] = [
        {
            "kind": MotionKind.RAPID,
            "start": (*machine_xy(250.0, 350.0), 0.0),
            "end": (*machine_xy(250.0, py_max), 0.0),
        },
        {
            "kind": MotionKind.ARC,
            "start": (cx + 3.0, cy, 0.0),
            "end": (cx + 3.0, cy, 0.0),
            "center": (cx, cy, 0.0),
            "direction": 1,
        },
    ]
    report, motions = validate(m, rows)
    f0 = compare(report, motions, 0, samples=400_000)
    assert len(f0["serial_singularity"]) == 1 and not f0["unreachable"] and not f0["lambda_min"]
    f1 = compare(report, motions, 1, samples=400_000)
    assert len(f1["parallel_singularity"]) >= 1


def test_lambda_max_worst_is_found_inside_a_stretch_that_ends_at_the_reach_limit() -> None:
    """A custom machine (found by an independent check): the arc of line 3 crosses a
    parallel singularity at s ≈ 0.918, where λ_2 is unbounded, and its λ_max stretch ends
    at s = 1 within 1e-12 (in 1 − ν²) of leg 2's reach. The worst value was once replaced
    by λ_2 at that end, 18.2, as a stretch ending at a reach limit asks; it is the largest
    the search finds, above every value brute force samples on the stretch."""
    machine = MachineDescription.model_validate({
        "name": "custom", "morphology": "prr2", "assembly_mode": 1,
        "legs": [
            {"rail_origin": (-58.36356087363911, 53.397172165442726),
             "rail_angle_deg": -7.208473876588531, "length": 433.1711027534874,
             "working_mode": 1},
            {"rail_origin": (375.1707504011413, -386.6188255354882),
             "rail_angle_deg": 78.63323270989781, "length": 333.37421562303985,
             "working_mode": 1},
        ],
        "lambda_bounds": (1 / 3, 3.0), "z_travel": (-150.0, 150.0), "carrier": "table",
        "max_joint_speed": (5962.163866936764, 21217.175959354936, 39067.57899518577),
        "rapid_rate": 15000.0,
    })
    program = ("G21 G90 G17 G94\nG0 X304.060742278 Y132.028002649 Z0\n"
               "G17 G2 X304.601331311 Y134.721219133 Z0 I-1.17460744 J1.636632514 "
               "F27370.63011653\nM2\n")
    checked = check_program(program, machine)
    report, motions = checked.report, checked.program.motions
    (v,) = [v for v in report.violations if v.kind == "lambda_max" and v.motion == 1]
    assert report.machine.table_origin is not None
    s = np.linspace(v.s[0], v.s[1], 200_001)
    pts = np.asarray(report.machine.table_origin)[None, :] - curve(motions, 1, s)[:, 0:2]
    mech = mechanism(report.machine, pts)
    reachable = (mech.reach < 1.0).all(axis=1)
    sampled = float(np.nanmax(np.where(reachable, mech.lam[:, 1], np.nan)))
    assert sampled > 1e6  # the crossing: brute force sees λ_2 blow up on the stretch
    assert v.worst >= sampled

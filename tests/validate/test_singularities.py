"""Serial and parallel singularities with wide λ bounds, where their thresholds bind
before λ, against the brute-force oracle."""

from __future__ import annotations

import math

from pkmcheck.gcode.motions import MotionKind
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

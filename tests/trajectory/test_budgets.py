"""Budgets of a trajectory, decided before the memory is spent: the tolerance's range and
the number of points (estimated from lengths and tolerance, then counted every round)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.errors import GcodeError, LimitError, OptionError
from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.pipeline import MIN_TOLERANCE_MM, check_tolerance
from pkmcheck.trajectory import joint_trajectory, to_json
from pkmcheck.zone import resolve_machine

REPO = Path(__file__).resolve().parents[2]
ISO = resolve_machine(preset("isotropic"))


def test_tolerance_floor_is_exact() -> None:
    assert check_tolerance(MIN_TOLERANCE_MM) == 1e-4
    with pytest.raises(OptionError, match=r"at least 0\.0001 mm"):
        check_tolerance(math.nextafter(MIN_TOLERANCE_MM, 0.0))
    for bad in (1e-9, 0.0, -1.0, math.nan, math.inf, 1000.0):
        with pytest.raises(OptionError):
            check_tolerance(bad)


def test_cli_tolerance_below_the_floor_is_one_line() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "pkmcheck.cli", "validate", "--tolerance", "1e-9",
         str(REPO / "samples" / "pocket-mm.ngc")],
        capture_output=True, text=True, timeout=60, check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "pkmcheck: error: option '--tolerance': expected a length of at least 0.0001 mm, "
        "got 1e-09"
    ]


def test_point_limit_exactly_at_the_count() -> None:
    motions = interpret((REPO / "samples" / "line-dips-out.ngc").read_bytes(), ISO).motions
    full = joint_trajectory(motions, ISO, tolerance=1e-3)
    k = int(full.t_s.size)
    at = joint_trajectory(motions, ISO, tolerance=1e-3, max_points=k)
    np.testing.assert_array_equal(at.joints, full.joints)
    with pytest.raises(LimitError) as info:
        joint_trajectory(motions, ISO, tolerance=1e-3, max_points=k - 1)
    assert info.value.option == "tolerance" and info.value.limit == k - 1


def test_a_billion_turns_is_refused_by_the_interpreter() -> None:
    # G2 with P1000000000: 1.6e10 segments of 22.5° (119 GiB as arrays) once.
    with pytest.raises(GcodeError) as info:
        interpret("G21 G90 G17 G0 X10 Y0\nG2 X10 Y0 I-10 J0 P1000000000 F100\nM2\n", ISO)
    assert info.value.line == 2


def test_many_turns_are_refused_before_any_allocation() -> None:
    # 100,000 turns: 1.6 million initial segments, over a limit of a million points.
    motions = interpret("G21 G90 G17 G0 X10 Y0\nG2 X10 Y0 I-10 J0 P100000 F100\nM2\n",
                        ISO).motions
    tracemalloc.start()
    try:
        with pytest.raises(LimitError, match="more than the limit of 1000000"):
            joint_trajectory(motions, ISO, tolerance=1e-3, max_points=1_000_000)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2**20


def test_json_is_strict_where_values_are_not_finite() -> None:
    motions = interpret("G21 G90 G0 X10 Y0\nG1 X20 F100\nM2\n", ISO).motions
    traj = joint_trajectory(motions, ISO, tolerance=1e-3)
    broken = type(traj)(
        t_s=np.array([0.0, np.inf]),
        line=np.array([1, 2]),
        points=np.array([[0.0, 0, 0], [np.nan, 1, 2]]),
        joints=np.array([[np.inf, 0, 0], [-np.inf, 1, 2]]),
        tolerance_mm=1e-3,
    )
    for t in (traj, broken):
        text = to_json(t)
        data = json.loads(text, parse_constant=lambda name: pytest.fail(f"{name} in JSON"))
        assert data["points"] == t.t_s.size
    data = json.loads(to_json(broken))
    assert data["duration_s"] is None and data["t_s"] == [0.0, None]
    assert data["rho1"] == [None, None] and data["x"] == [0.0, None]

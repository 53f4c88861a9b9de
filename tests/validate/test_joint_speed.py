"""Joint-speed warnings against the brute-force oracle: the worst speed and the feed the
actuators hold (``max_feed``, once taken from 33 coarse samples and above it on a sharp
peak), G93 inverse-time moves and rapids."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pkmcheck.gcode.motions import MotionKind
from tests.support.bruteforce import (
    curve,
    joint_speeds,
    mechanism,
    path_length,
)
from tests.validate.checks import (
    validate,
)
from tests.validate.test_bruteforce import T0, compare, iso, machine_xy


@pytest.mark.parametrize("py", [390.0, 399.9])
def test_max_feed_is_a_feed_the_actuators_hold(py: float) -> None:
    """An arc whose top passes near leg 1's serial singularity: |ρ̇_1| per unit feed has a
    sharp peak there. max_feed must be max_joint_speed / that peak (the engine used to
    take it from 33 coarse samples: up to 0.06 % too high)."""
    m = iso(
        joint_limits=((-1e4, 1e4), (-1e4, 1e4)),
        lambda_bounds=(1e-3, 1e3),
        max_joint_speed=(1000.0, 1e9, 1e9),
    )
    cx, cy = machine_xy(300.0, py - 50.0)
    rows = [
        {
            "kind": MotionKind.ARC,
            "start": (cx - 50.0, cy, 0.0),
            "end": (cx + 50.0, cy, 0.0),
            "center": (cx, cy, 0.0),
            "direction": 1,
            "feed": 1000.0,
        }
    ]
    report, motions = validate(m, rows)
    ell = path_length(motions, 0)
    speed = [v for v in report.violations if v.kind == "joint_speed"]
    assert len(speed) == 2
    for v in speed:
        s = np.linspace(v.s[0], v.s[1], 400_001)
        pts = curve(motions, 0, s)
        dp = -np.gradient(pts[:, :2], s, axis=0) / ell  # table velocity per unit feed
        inv = mechanism(report.machine, np.asarray(T0)[None, :] - pts[:, :2]).inverse_jacobian
        peak = np.abs(np.einsum("nij,nj->ni", inv, dp)[:, 0]).max()
        hold = 1000.0 / peak
        assert v.max_feed is not None
        assert v.max_feed <= hold * (1 + 1e-7)
        assert v.max_feed == pytest.approx(hold, rel=1e-6)
        assert v.worst == pytest.approx(1000.0 * peak, rel=1e-6)


# --- G93, rapids, singularities with wide λ bounds ------------------------------------------


def test_g93_and_rapid_joint_speeds() -> None:
    """Inverse-time feeds: the speed is ℓ × F (the move takes 1/F min); rapids run at the
    rapid rate. Both against brute force, with max_feed = the feed the joints hold."""
    m = iso(max_joint_speed=(3500.0, 4000.0, 800.0))
    a = (*machine_xy(300.0, -60.0), 0.0)
    b = (*machine_xy(420.0, 60.0), -30.0)
    c = (*machine_xy(300.0, 60.0), 0.0)
    rows: list[dict[str, object]] = [
        {"kind": MotionKind.LINE, "start": a, "end": b, "inverse_time": 30.0},
        {"kind": MotionKind.RAPID, "start": b, "end": c},
        {"kind": MotionKind.LINE, "start": c, "end": a, "inverse_time": 40.0},
    ]
    report, motions = validate(m, rows)
    for i in range(3):
        found = compare(report, motions, i, samples=200_000)
        assert found["joint_speed"]
    # the feed along the path, by hand: ℓ × F for the G93 lines, the rapid rate for G0
    feeds = [30.0 * math.dist(a, b), m.rapid_rate, 40.0 * math.dist(c, a)]
    speeds = [v for v in report.violations if v.kind == "joint_speed"]
    assert speeds
    for v in speeds:
        assert v.max_feed is not None
        ax = ("rho1", "rho2", "rho3").index(v.axis or "")
        s = np.linspace(v.s[0], v.s[1], 200_001)
        ell = math.dist(motions.start[v.motion], motions.end[v.motion])
        peak = float(joint_speeds(m, motions, v.motion, feeds[v.motion], s, ell)[:, ax].max())
        assert v.worst == pytest.approx(peak, rel=1e-6)
        # at max_feed the worst joint exactly reaches its maximum
        assert v.max_feed == pytest.approx(feeds[v.motion] * m.max_joint_speed[ax] / peak,
                                           rel=1e-6)

"""The exact-stop profile as a timeline: each piece's stretch is what its speed and
acceleration run in its time, the pieces follow each other, and they cover each curve."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pkmcheck.curves import curves_from_motions
from pkmcheck.dynamics import default_dynamics
from pkmcheck.pipeline import check_program
from pkmcheck.planner import plan
from pkmcheck.planner.timeline import timeline_of_plan
from pkmcheck.timing import effective_feeds


def test_exact_stop_timeline() -> None:
    """50 mm at 50 mm/s, a = 2000 mm/s²: 0.625 mm up in 25 ms, 48.75 mm at speed, 0.625 mm
    down; then a 1 mm move that turns at √2000 mm/s; a G2 and a G0 run their curves."""
    checked = check_program("G1 X50 F3000\nG1 X51\nG2 X61 Y0 I5 J0\nG0 X0 Y20\nM2\n",
                            "isotropic")
    motions, machine = checked.program.motions, checked.report.machine
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, machine.rapid_rate, curves.length)
    profile = plan(motions, curves, default_dynamics(machine), feeds)
    timeline = timeline_of_plan(profile, curves)
    p = timeline.pieces
    assert len(p) == 3 * len(motions)
    assert p.d1[:3] == pytest.approx([0.625, 49.375, 50.0])
    assert p.duration[:3] == pytest.approx([0.025, 0.975, 0.025])
    assert p.v0[3:6] == pytest.approx([0.0, math.sqrt(2000.0), math.sqrt(2000.0)])
    # every piece runs what its speed and acceleration give, ends where the next begins
    ran = p.v0 * p.duration + 0.5 * p.a * p.duration**2
    assert ran == pytest.approx(p.d1 - p.d0, abs=1e-9)
    end = p.t0 + p.duration
    assert end[:-1] == pytest.approx(p.t0[1:], abs=1e-12)
    assert timeline.total == pytest.approx(end[-1])
    # the three pieces of a motion cover its curve, from rest to rest
    d = np.stack([p.d0, p.d1], axis=1).reshape(-1, 3, 2)
    assert d[:, 0, 0] == pytest.approx(0.0)
    assert d[:, 2, 1] == pytest.approx(curves.length)
    assert p.v1.reshape(-1, 3)[:, 2] == pytest.approx(0.0, abs=1e-9)

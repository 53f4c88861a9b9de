"""``_lines.c``, the certified joint peaks' fast pass on straight pieces, against the numpy
bisection alone and against dense sampling: random short moves on every preset, a turned
machine carrying the tool and random custom 2-PRRs, limits under the typical rates (so
that many motions go on to the bisection) and over them (so that the fast pass decides
them alone)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkmcheck.pipeline import check_program
from pkmcheck.planner import joints
from tests.planner.test_certified_peaks import _check, _timeline
from tests.support.bruteforce import make_motions
from tests.support.references import require
from tests.validate.test_random_machines import random_machine

TURNED = str(Path(__file__).resolve().parents[1] / "linuxcnc" / "turned-tool.json")


def short_moves(seed: int, n: int = 150) -> np.ndarray:
    """The vertices of ``n`` random moves of up to 1 mm (some in Z, some of no length)."""
    rng = np.random.default_rng(seed)
    steps = rng.uniform(-0.55, 0.55, (n, 3)) * (rng.random((n, 1)) < 0.95)
    steps[rng.random(n) < 0.8, 2] = 0.0
    return np.cumsum(np.vstack([np.zeros((1, 3)), steps]), axis=0)


def _program(pts: np.ndarray, seed: int) -> str:
    feeds = np.random.default_rng(seed).uniform(300, 6000, len(pts))
    lines = ["G21 G90 G94 G61.1", "G1 X0 Y0 Z0 F1200"]
    lines += [f"G1 X{x:.4f} Y{y:.4f} Z{z:.4f} F{f:.0f}"
              for (x, y, z), f in zip(pts[1:], feeds, strict=False)]
    return "\n".join([*lines, "M2", ""])


def _both(timeline: joints.Timeline, machine: object, lim: np.ndarray,
          monkeypatch: pytest.MonkeyPatch) -> tuple[joints.JointPeaks, joints.JointPeaks]:
    c = joints.certified_joint_peaks(timeline, machine, lim[:3], lim[3:])  # type: ignore[arg-type]
    with monkeypatch.context() as mp:  # numpy's alone: no compiled pass at all
        mp.setattr(joints, "compiled_fast_pass", None)
        mp.setattr(joints, "compiled_bisection", None)
        n = joints.certified_joint_peaks(timeline, machine, lim[:3], lim[3:])  # type: ignore[arg-type]
    return c, n


@pytest.mark.parametrize("machine", ["isotropic", "biglide", "ppp", TURNED])
def test_the_fast_pass_is_certified_and_decides_as_numpy(
        machine: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # fail in CI, else skip, when setup.py could not build it (CI has a C compiler)
    require(joints.compiled_fast_pass is not None, "the compiled pkmcheck.planner._lines",
            "setup.py builds it when a C compiler and Python's headers are installed")
    checked = check_program(_program(short_moves(len(machine), 60), len(machine)), machine)
    motions, resolved = checked.program.motions, checked.report.machine
    timeline = _timeline(motions, resolved)
    # limits a little under the typical rates: many motions over, many proven under
    for lim in (np.array([8.0, 8.0, 8.0, 1500.0, 1500.0, 1500.0]), np.full(6, 1e6)):
        c, n = _both(timeline, resolved, lim, monkeypatch)
        assert c.upper is not None and n.upper is not None
        _check(timeline, resolved, lim, c)
        # the same decisions; the attained values to the peaks' precisions
        np.testing.assert_array_equal(c.upper > lim, n.upper > lim)
        np.testing.assert_allclose(c.peaks, n.peaks, rtol=joints.UNDER_RTOL, atol=1e-9)
        over = c.upper > lim
        np.testing.assert_allclose(c.peaks[over], n.peaks[over], rtol=joints.PEAK_RTOL)
    assert over.sum() == 0


@pytest.mark.parametrize("seed", range(3))
def test_the_fast_pass_on_random_machines(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    require(joints.compiled_fast_pass is not None, "the compiled pkmcheck.planner._lines",
            "setup.py builds it when a C compiler and Python's headers are installed")
    rng = np.random.default_rng(300 + seed)
    machine = random_machine(rng)
    pts = short_moves(seed, 60) * rng.uniform(1.0, 20.0)
    rows = [{"start": tuple(pts[i]), "end": tuple(pts[i + 1]),
             "feed": float(rng.uniform(300, 9000))} for i in range(len(pts) - 1)]
    motions = make_motions(rows)
    timeline = _timeline(motions, machine)
    c, n = _both(timeline, machine, np.full(6, 1e6), monkeypatch)
    assert c.upper is not None
    _check(timeline, machine, np.full(6, 1e6), c)
    lim = np.nanmedian(c.peaks, axis=0) + 1e-3  # about half the motions over
    c, n = _both(timeline, machine, lim, monkeypatch)
    assert c.upper is not None and n.upper is not None
    assert _check(timeline, machine, lim, c) >= 3
    np.testing.assert_array_equal(c.upper > lim, n.upper > lim)

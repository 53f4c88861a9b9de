"""``_lines.c`` against the numpy closed form it compiles: the same peaks and over-limit
windows of short straight moves, on every preset and a turned machine carrying the tool."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkmcheck.curves import curves_from_motions
from pkmcheck.dynamics import default_dynamics
from pkmcheck.pipeline import check_program
from pkmcheck.planner import joints, plan
from pkmcheck.timing import effective_feeds
from tests.support.references import require

TURNED = str(Path(__file__).resolve().parents[1] / "linuxcnc" / "turned-tool.json")


def short_moves(seed: int) -> str:
    """400 random moves of up to 1 mm (some in Z, some of no length), feeds 300–6000."""
    rng = np.random.default_rng(seed)
    steps = rng.uniform(-0.55, 0.55, (400, 3)) * (rng.random((400, 1)) < 0.95)
    steps[rng.random(400) < 0.8, 2] = 0.0
    pts = np.cumsum(steps, axis=0)
    lines = ["G21 G90 G94 G61.1", "G1 X0 Y0 Z0 F1200"]
    for (x, y, z), f in zip(pts, rng.uniform(300, 6000, 400), strict=True):
        lines.append(f"G1 X{x:.4f} Y{y:.4f} Z{z:.4f} F{f:.0f}")
    return "\n".join([*lines, "M2", ""])


@pytest.mark.parametrize("machine", ["isotropic", "biglide", "ppp", TURNED])
def test_compiled_short_moves_are_numpys(machine: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # fail in CI, else skip, when setup.py could not build it (CI has a C compiler)
    require(joints.compiled_line_peaks is not None, "the compiled pkmcheck.planner._lines",
            "setup.py builds it when a C compiler and Python's headers are installed")
    checked = check_program(short_moves(len(machine)), machine)
    motions, resolved = checked.program.motions, checked.report.machine
    curves = curves_from_motions(motions)
    dyn = default_dynamics(resolved)
    profile = plan(motions, curves, dyn, effective_feeds(motions, resolved.rapid_rate,
                                                         curves.length))
    # limits a little under the typical rates: many windows open, many stay NaN
    vlim, alim = np.array([8.0, 8.0, 8.0]), np.array([1500.0, 1500.0, 1500.0])
    c = joints.joint_peaks(profile, curves, resolved, vlim, alim)
    monkeypatch.setattr(joints, "compiled_line_peaks", None)
    n = joints.joint_peaks(profile, curves, resolved, vlim, alim)
    assert (profile.length <= joints.DENSE_MM).all()
    np.testing.assert_allclose(c.velocity, n.velocity, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(c.acceleration, n.acceleration, rtol=1e-12, atol=1e-9)
    for cw, nw in ((c.velocity_over, n.velocity_over), (c.acceleration_over,
                                                        n.acceleration_over)):
        assert (np.isnan(cw) == np.isnan(nw)).all()
        np.testing.assert_array_equal(cw[~np.isnan(cw)], nw[~np.isnan(nw)])
    assert np.isnan(c.acceleration_over).any() and (~np.isnan(c.acceleration_over)).any()

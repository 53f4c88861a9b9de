"""``pkmcheck fit``: exit statuses, the JSON keys, the text, the picture."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pkmcheck.cli.main import main

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "samples"
KEYS = {"fits", "offset", "rotation_deg", "margin_mm", "region", "gcode", "reason", "report"}


def test_fits_exit_0_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    prog = str(SAMPLES / "far-pocket.ngc")
    assert main(["fit", prog]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"{prog}: fits on machine isotropic with the G54 offset X")
    assert lines[1].startswith("  G10 L2 P1 X")
    assert lines[2].startswith("  margin ") and lines[2].endswith("over the whole path)")
    assert lines[3].startswith("  valid offsets: a region of ")
    assert main(["fit", prog, "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == KEYS
    assert out["fits"] is True and out["reason"] is None and out["report"]["ok"] is True
    x, y, z = out["offset"]
    assert out["gcode"] == f"G10 L2 P1 X{x:.3f} Y{y:.3f} Z{z:.3f}"
    assert lines[1] == f"  {out['gcode']}"
    assert set(out["region"]) == {"polygon", "area_mm2"}
    assert out["report"]["machine"]["work_offsets"]["G54"] == [x, y, z]
    assert f"{out['margin_mm']:.3f}" in lines[2]


def test_keeps_the_z_of_the_offset(capsys: pytest.CaptureFixture[str]) -> None:
    prog = str(SAMPLES / "far-pocket.ngc")
    assert main(["fit", prog, "--offset", "-10,20,-7.5", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["offset"][2] == -7.5
    # Z5 and Z-2 at Z offset -7.5, and the initial position at z = 0
    assert out["report"]["summary"]["joints"]["rho3"] == pytest.approx([-9.5, 0.0])


def test_does_not_fit_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    prog = str(SAMPLES / "big-square.ngc")
    assert main(["fit", prog]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == (
        f"{prog}: does NOT fit on machine isotropic: the part needs ρ₁ to travel 651.2 mm; "
        "the useful zone gives 467.6 mm"
    )
    assert lines[1].startswith("  least bad offset X")
    assert lines[2].startswith(f"{prog}:3: error: joint_limit: ")
    assert main(["fit", prog, "--format", "json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["fits"] is False and out["region"] is None and out["report"]["ok"] is False


def test_unusable_input_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prog = str(SAMPLES / "syntax-error.ngc")
    assert main(["fit", prog]) == 2
    assert capsys.readouterr().err.strip() == f"{prog}:5:8: error: Y word without a number"
    assert main(["fit", str(tmp_path / "missing.ngc")]) == 2
    assert main(["fit", str(SAMPLES / "far-pocket.ngc"), "--offset", "1,2"]) == 2
    assert "--offset" in capsys.readouterr().err
    assert main(["fit", str(SAMPLES / "far-pocket.ngc"), "--plot", str(tmp_path / "a.gif")]) == 2


def test_plot_draws_the_region(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fit.svg"
    assert main(["fit", str(SAMPLES / "far-pocket.ngc"), "--plot", str(out)]) == 0
    svg = out.read_text()
    assert svg.startswith("<?xml") and 'id="fit-region"' in svg
    assert "FITS at G54 X" in svg or "FITS" in svg

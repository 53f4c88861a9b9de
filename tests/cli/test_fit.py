"""``pkmcheck fit``: exit statuses, the JSON keys, the text, the picture."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pkmcheck.cli.main import main

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "samples"
KEYS = {"fits", "offset", "rotation_deg", "margin_mm", "region", "gcode", "reason", "report",
        "shift", "nearest"}


def test_fits_exit_0_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    prog = str(SAMPLES / "far-pocket.ngc")
    assert main(["fit", prog]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"{prog}: fits on machine isotropic with the G54 offset X")
    assert lines[1].startswith("  G21 G10 L2 P1 X")
    assert lines[2].startswith("  margin ") and lines[2].endswith("over the whole path)")
    assert lines[3].startswith("  valid offsets: a region of ")
    assert main(["fit", prog, "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == KEYS
    assert out["fits"] is True and out["reason"] is None and out["report"]["ok"] is True
    x, y, z = out["offset"]
    assert z == 0.0
    # no Z word: Z0 would wipe out the Z offset the machinist touched off
    assert out["gcode"] == f"G21 G10 L2 P1 X{x:.3f} Y{y:.3f}"
    assert lines[1] == f"  {out['gcode']}"
    assert set(out["region"]) == {"polygon", "area_mm2"}
    assert out["report"]["machine"]["work_offsets"]["G54"] == [x, y, z]
    assert f"{out['margin_mm']:.3f}" in lines[2]


def test_keeps_the_z_of_the_offset(capsys: pytest.CaptureFixture[str]) -> None:
    prog = str(SAMPLES / "far-pocket.ngc")
    assert main(["fit", prog, "--offset", "-10,20,-7.5", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["offset"][2] == -7.5
    assert out["gcode"].endswith(" Z-7.500")  # the answer's Z, given: written
    # Z5 and Z-2 at Z offset -7.5, and the initial position at z = 0
    assert out["report"]["summary"]["joints"]["rho3"] == pytest.approx([-9.5, 0.0])


def test_does_not_fit_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    prog = str(SAMPLES / "big-square.ngc")
    assert main(["fit", prog]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == (
        f"{prog}: fits nowhere on machine isotropic: the part needs ρ₁ to travel 651.2 mm; "
        "the useful zone gives 467.6 mm, 183.6 mm too little (it would take a smaller part, "
        "the program split in pieces, or a machine with longer joint travel)"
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


def test_an_inch_program_gets_its_g10_line_in_inches(capsys: pytest.CaptureFixture[str]) -> None:
    from pkmcheck.gcode import interpret
    from pkmcheck.kinematics import preset

    prog = str(SAMPLES / "pocket-inch.ngc")
    assert main(["fit", prog, "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    x, y, _ = out["offset"]
    line = out["gcode"]
    assert line == f"G20 G10 L2 P1 X{x / 25.4:.4f} Y{y / 25.4:.4f}"
    # LinuxCNC reads the line in inches: typed before the program, it sets the very
    # offset (mm) the report was certified at
    typed = interpret(f"{line}\nG54 G20 G0 X0 Y0\nM2\n", preset("isotropic"))
    assert typed.motions.end[0, :2] == pytest.approx([x, y], abs=1e-9)
    assert main(["fit", prog]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.endswith(f"X{x:.3f} Y{y:.3f} Z0.000 mm (X{x / 25.4:.4f} Y{y / 25.4:.4f} "
                          "Z0.0000 in)")


def test_fit_reads_subroutines_and_the_initial_position(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    subs = tmp_path / "subs"
    subs.mkdir()
    (subs / "square.ngc").write_text(
        "o<square> sub\nG1 X#1 F600\nG1 Y#1\nG1 X0\nG1 Y0\no<square> endsub\nM2\n"
    )
    prog = tmp_path / "main.ngc"
    prog.write_text("G21 G90\nG0 X0 Y0 Z5\nG1 Z-1 F300\no<square> call [40]\nG0 Z5\nM2\n")
    args = ["fit", str(prog), "--subroutines", str(subs), "--initial", "10,20,5"]
    assert main([*args, "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    report = out["report"]
    assert report["program"]["motions"] == 7  # the four sides come from the file
    assert report["machine"]["initial_position"] == [10.0, 20.0, 5.0]
    # the first motion starts at the initial position, which stays where it is
    x, y, _ = out["offset"]
    assert report["program"]["extent"]["min"][:2] == pytest.approx(
        [min(0.0, 10.0 - x), min(0.0, 20.0 - y)], abs=1e-6)
    assert main(["fit", str(prog)]) == 2  # without the folder, the call is an error
    assert "square" in capsys.readouterr().err


def test_nearest_placement_in_fit_and_in_a_failing_validation(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from pkmcheck.fit import fit_program
    from pkmcheck.kinematics import preset

    prog = str(SAMPLES / "far-pocket.ngc")
    expected = fit_program(Path(prog).read_bytes(), preset("isotropic"), nearest=True,
                           margin_wanted=5.0)
    assert expected.fits and expected.shift is not None
    dx, dy = expected.shift
    moved = f"if moved X{dx:+.3f} Y{dy:+.3f} mm ({(dx * dx + dy * dy) ** 0.5:.1f} mm)"
    assert main(["fit", prog, "--nearest", "--margin", "5"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"{prog}: fits on machine isotropic {moved}: the G54 offset ")
    assert lines[1] == f"  {expected.gcode}"
    assert main(["fit", prog, "--nearest", "--margin", "5", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["nearest"] is True and out["shift"] == [dx, dy] and out["margin_mm"] >= 5.0
    # the failing validation says how far to move and what to type
    assert main(["validate", prog, "--nearest", "--margin", "5"]) == 1
    text = capsys.readouterr().out.splitlines()
    assert text[0].startswith(f"{prog}: NOT valid on machine isotropic: ")
    assert text[1].startswith("  → The path leaves the table past its ")
    assert text[1].endswith(f"; it fits {moved}: {expected.gcode}")
    # and a program that fits nowhere says so
    assert main(["validate", str(SAMPLES / "big-square.ngc"), "--nearest"]) == 1
    assert capsys.readouterr().out.splitlines()[1].endswith(
        "; it fits nowhere on this machine: the part needs ρ₁ to travel 651.2 mm; the useful "
        "zone gives 467.6 mm, 183.6 mm too little (it would take a smaller part, the program "
        "split in pieces, or a machine with longer joint travel)")
    with pytest.raises(SystemExit):
        main(["fit", prog, "--nearest", "--margin", "-1"])
    assert "expected a margin from 0 to 1000 mm" in capsys.readouterr().err

"""``pkmcheck validate``: report shape, text format, exit statuses, options."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pkmcheck.cli.main import main

MACHINE = {
    "name": "iso-explicit",
    "legs": [
        {"rail_origin": [0, 0], "rail_angle_deg": 0, "length": 400},
        {"rail_origin": [400, -400], "rail_angle_deg": 90, "length": 400},
    ],
    "joint_limits": [[-250, 260], [-100, 380]],
    "table_origin": [373, 87],
}

VALID = "G21 G90 G17\nG0 X0 Y0 Z5\nG1 X20 Y10 F600\nG2 X40 Y10 I10 J0\nG0 Z10\nM2\n"
# table point (300, 0) -> machine (73, 87); rho1 = 300 - 400 at Py = 0: below -99.9
INVALID = "G21 G90\nG0 X73 Y47\nG1 Y127 F1000\nM2\n"


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    m = dict(MACHINE)
    m["joint_limits"] = [[-99.9, 260], [-100, 380]]
    paths = {
        "machine": tmp_path / "m.json",
        "valid": tmp_path / "ok.ngc",
        "invalid": tmp_path / "bad.ngc",
        "broken": tmp_path / "broken.ngc",
    }
    paths["machine"].write_text(json.dumps(m))
    paths["valid"].write_text(VALID)
    paths["invalid"].write_text(INVALID)
    paths["broken"].write_text("G21\nG1 X1 Q\n")
    return paths


def test_json_report(files: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(
        ["validate", str(files["invalid"]), "--machine", str(files["machine"]), "--format", "json"]
    )
    out = json.loads(capsys.readouterr().out)
    assert rc == 1
    assert set(out) == {
        "ok",
        "verdict",
        "headline",
        "machine",
        "program",
        "summary",
        "events",
        "violations",
        "notices",
        "trajectory",
    }
    assert out["ok"] is False
    assert out["verdict"] == "not_valid"
    assert out["machine"]["joint_limits"] == [[-99.9, 260], [-100, 380]]
    assert out["program"]["motions"] == 2 and out["program"]["units"] == "mm"
    assert out["program"]["extent"] == {"min": [0.0, 0.0, 0.0], "max": [73.0, 127.0, 0.0]}
    assert set(out["summary"]) == {"errors", "warnings", "by_kind", "lambda", "joints", "margin_mm"}
    assert out["summary"]["by_kind"] == {"joint_limit": 1}
    assert out["summary"]["margin_mm"] == pytest.approx(-0.1, abs=1e-6)
    (v,) = out["violations"]
    assert set(v) == {
        "kind",
        "severity",
        "line",
        "motion",
        "s",
        "from",
        "to",
        "worst",
        "limit",
        "axis",
        "message",
        "max_feed",
    }
    assert (v["kind"], v["severity"], v["line"], v["motion"], v["axis"]) == (
        "joint_limit",
        "error",
        3,
        1,
        "rho1",
    )
    assert v["worst"] == pytest.approx(-100.0, abs=1e-9)
    assert v["from"][0] == pytest.approx(73.0) and v["to"][0] == pytest.approx(73.0)
    half = (400.0**2 - 399.9**2) ** 0.5  # |Py| where rho1 = -99.9: the stretch's ends
    assert v["from"][1] == pytest.approx(87 - half, abs=1e-3)
    assert v["to"][1] == pytest.approx(87 + half, abs=1e-3)
    assert out["trajectory"] is None


def test_text_and_exit_codes(files: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(files["valid"]), "--machine", str(files["machine"])]) == 0
    out = capsys.readouterr().out
    assert "valid on machine iso-explicit" in out and "NOT" not in out
    assert main(["validate", str(files["invalid"]), "--machine", str(files["machine"])]) == 1
    out = capsys.readouterr().out
    assert f"{files['invalid']}:3: error: joint_limit: rho1 below its lower limit" in out
    assert "rho1 = -100.0000 mm below" not in out
    assert main(["validate", str(files["invalid"]), "--machine", str(files["machine"]),
                 "--violations"]) == 1
    out = capsys.readouterr().out
    assert f"    {files['invalid']}:3: error: joint_limit: rho1 = -100.0000 mm below" in out
    assert main(["validate", str(files["broken"])]) == 2
    err = capsys.readouterr().err
    assert f"{files['broken']}:2:" in err


def test_offset_moves_the_program(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    # the valid program shifted by the G54 offset (73, 87, 0) -> table point P = T0 - XY
    # near (300, 0): still valid; shifted far away it leaves the zone
    assert (
        main(
            [
                "validate",
                str(files["valid"]),
                "--machine",
                str(files["machine"]),
                "--offset",
                "30,40,0",
                "--format",
                "json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["machine"]["work_offsets"]["G54"] == [30.0, 40.0, 0.0]
    assert (
        main(
            [
                "validate",
                str(files["valid"]),
                "--machine",
                str(files["machine"]),
                "--offset",
                "600,0,0",
            ]
        )
        == 1
    )
    capsys.readouterr()
    assert main(["validate", str(files["valid"]), "--offset", "1,2"]) == 2
    assert "option '--offset'" in capsys.readouterr().err


def test_trajectory_outputs(
    files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for name in ("t.csv", "t.json", "t.ngc"):
        out = tmp_path / name
        assert (
            main(
                [
                    "validate",
                    str(files["valid"]),
                    "--machine",
                    str(files["machine"]),
                    "--trajectory",
                    str(out),
                    "--tolerance",
                    "0.01",
                ]
            )
            == 0
        )
        assert out.stat().st_size > 100
    assert out.read_text().startswith("(pkmcheck joint-space program")
    assert main(["validate", str(files["valid"]), "--trajectory", str(tmp_path / "t.txt")]) == 2
    assert main(["validate", str(files["valid"]), "--tolerance", "-1"]) == 2
    capsys.readouterr()


def test_jobs_option(
    tmp_path: Path, files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    """``--jobs`` changes how many threads check the motions, never the report; a count
    below 1 is refused with exit status 2."""
    # 140,000 short lines: three blocks of the fast pass, so two threads do run
    lines = ["G21 G90 G0 X0 Y0 Z1", "G1 F3000"]
    lines += [f"X{(k % 400) * 0.05:.2f} Y{(k // 400) * 0.05:.2f}" for k in range(140_000)]
    big = tmp_path / "big.ngc"
    big.write_text("\n".join([*lines, "M2"]) + "\n")
    reports = []
    for jobs in ("1", "2"):
        rc = main(["validate", str(big), "--format", "json", "--jobs", jobs])
        assert rc == 0
        reports.append(json.loads(capsys.readouterr().out))
    assert reports[0] == reports[1]
    assert reports[0]["program"]["motions"] > 131_072
    with pytest.raises(SystemExit) as exc:
        main(["validate", str(files["valid"]), "--jobs", "0"])
    assert exc.value.code == 2
    assert "--jobs: expected a whole number of threads ≥ 1, got '0'" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("text", "lines"),
    [("", 0), ("G21 G90\nM3 S1000\nM8\nM30\n", 4), ("%\n(only a comment)\n%\n", 3)],
)
def test_a_program_without_motions_is_not_valid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, lines: int
) -> None:
    path = tmp_path / "nothing.ngc"
    path.write_text(text)
    assert main(["validate", str(path)]) == 1
    out = capsys.readouterr().out
    assert out == (f"{path}: no motion: nothing was checked (machine isotropic, {lines} "
                   "lines, 0 motions)\n")
    assert main(["validate", str(path), "--format", "json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert (report["ok"], report["verdict"]) == (False, "no_motion")
    assert report["program"]["motions"] == 0


def test_a_binary_file_is_one_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "part.ngc"
    # an ELF header: DEL at byte 0, then zeros
    path.write_bytes(b"\x7fELF\x02\x01\x01" + b"\x00" * 9 + b"G0 X1\n" * 20)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == (f"{path}:1:1: error: not a G-code text file: binary data from byte 0 "
                   "(code 127); 13 of its first 136 bytes are control characters no "
                   "program holds\n")


def test_a_utf16_file_is_not_text_and_a_stray_control_stays_positioned(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    utf16 = tmp_path / "notepad.ngc"
    utf16.write_bytes("G21\nG0 X1\nM2\n".encode("utf-16-le"))
    assert main(["validate", str(utf16)]) == 2
    assert capsys.readouterr().err.startswith(
        f"{utf16}:1:2: error: not a G-code text file: binary data from byte 1 (code 0)"
    )
    stray = tmp_path / "stray.ngc"
    stray.write_bytes(b"G21 G90\nG0 X1\nG1 X2 F100\x01\nM2\n")
    # the line is refused, the motion before it checked: a report with the error
    assert main(["validate", str(stray)]) == 1
    out = capsys.readouterr().out.splitlines()
    refused = [t for t in out if t.startswith(f"{stray}:3:")]
    assert refused[0].startswith(f"{stray}:3:11: error: bad character (code 1)")
    assert refused[1] == (f"{stray}:3: error: the program is not checked from line 3 on: "
                          "line 3 was refused, and where the tool and the modes are after it "
                          "is not known")
    stray.write_bytes(b"G21 G90\nG1 X2 F100\x01\nM2\n")  # nothing before it to check
    assert main(["validate", str(stray)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"{stray}:2:11: error: bad character (code 1)")


def test_the_summary_says_when_the_program_is_in_inches(
    capsys: pytest.CaptureFixture[str],
) -> None:
    samples = Path(__file__).resolve().parents[2] / "samples"
    tools = str(samples / "tools.tbl")
    assert main(["validate", str(samples / "pocket-inch.ngc"), "--tools", tools]) == 0
    inch = capsys.readouterr().out.splitlines()[0]
    assert main(["validate", str(samples / "pocket-mm.ngc"), "--tools", tools]) == 0
    mm = capsys.readouterr().out.splitlines()[0]
    assert ", 28 lines, program in inches (G20; figures in mm), 2214.228 mm, " in inch
    assert "inch" not in mm
    # the same toolpath: the rest of the line is the same
    assert inch.replace(", program in inches (G20; figures in mm)", "").split(": ", 1)[1] \
        == mm.split(": ", 1)[1]


def test_notices_that_change_the_answer_come_first_and_ignored_words_are_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    prog = str(Path(__file__).resolve().parents[2] / "samples" / "pocket-mm.ngc")
    assert main(["validate", prog]) == 0
    notices = capsys.readouterr().err.splitlines()
    assert notices == [
        f"{prog}:7: notice: the first motion is checked from the initial position (0, 0, 0) "
        "mm, machine coordinates, from the machine description",
        f"{prog}:5: notice: G43 uses tool 1, but no tool table was given: checked with "
        "zero tool length",
        f"{prog}:4: notice: T (tool select) read; the tool is only used by G43 without H",
        f"{prog}:4: notice: M6 tool change: no motion is made for it (the tool-change "
        "position is not modelled); lengths apply with G43",
        f"{prog}:6: notice: read but not part of the motion model, nothing to check: M3 "
        "(spindle) line 6, S (spindle speed) line 6, M5 (spindle) line 26",
    ]


def test_the_motion_bound_names_its_option_and_the_line_it_was_crossed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # 70,000 lines: read by the fast path in chunks, where the line being executed is not
    # the one that crossed the bound
    path = tmp_path / "long.ngc"
    path.write_text("G21 G90 F1000\n" + "".join(f"G1 X{i % 7} Y{i % 5}\n" for i in range(70_000))
                    + "M2\n")
    assert main(["validate", str(path), "--max-motions", "50,000"]) == 2
    assert capsys.readouterr().err == (
        f"{path}:50002:1: error: the program does not end within its bounds: more than "
        "50,000 motions by line 50002 (the bound is set by --max-motions: raise it for a "
        "program this long; else an endless loop?)\n")
    assert main(["validate", str(path), "--max-motions", "70001", "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["program"]["motions"] == 70_000


@pytest.mark.parametrize(("sample", "program", "expected"), [
    # line 7 is G1 X-150 Y190 from Y210: its stretch between Y 207.6 and 192.2 is out of
    # the zone, 25.8 mm past the table square's +Y edge (side 363.7 mm, centred on zero)
    ("line-dips-out.ngc", None,
     "The path leaves the table past its +Y edge by about 25.8 mm (line 7)"),
    # down to Z-200 and back up: both moves are partly below the travel of ±150 mm
    (None, "G21 G90\nG0 X0 Y0 Z5\nG1 Z-200 F300\nG0 Z5\nM2\n",
     "Z goes below its travel by 50.0 mm (lines 3–4)"),
    # X250 is 68.1 mm past the square's +X edge; X-250 is still in the useful workspace
    (None, "G21 G90\nG0 X0 Y0 Z5\nG1 X250 F300\nG1 X-250\nG0 X0\nM2\n",
     "The path leaves the table past its +X edge by about 68.1 mm (lines 3–4)"),
])
def test_the_verdict_says_where_in_table_terms(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], sample: str | None,
    program: str | None, expected: str,
) -> None:
    if sample is not None:
        path = Path(__file__).resolve().parents[2] / "samples" / sample
    else:
        path = tmp_path / "p.ngc"
        path.write_text(program or "")
    assert main(["validate", str(path)]) == 1
    second = capsys.readouterr().out.splitlines()[1]
    then = ("no XY placement changes it: change the Z offset or the tool length"
            if expected.startswith("Z") else
            "pkmcheck fit finds where it fits (--nearest: the smallest move)")
    assert second == f"  → {expected}; {then}"
    assert main(["validate", str(path), "--format", "json"]) == 1
    assert json.loads(capsys.readouterr().out)["headline"] == expected


def test_a_refused_line_is_an_error_of_the_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """One unknown G code in the middle: the report of every motion, the line as
    ``FILE:LINE:COL: error: MESSAGE``, exit status 1; a refused line with an axis word
    stops the check there, said once."""
    path = tmp_path / "p.ngc"
    path.write_text("G21 G90\nG0 X0 Y0 Z5\nG1 X10 F600\nG13\nG1 Y10\nG1 X0\nM2\n")
    assert main(["validate", str(path)]) == 1
    cap = capsys.readouterr()
    out = cap.out.splitlines()
    assert out[0] == (f"{path}: NOT valid on machine isotropic: 4 motions, 7 lines, "
                      f"{5 + 10 + 10 + 10:.3f} mm, " + out[0].split("mm, ")[1])
    assert out[0].endswith("1 error(s), 0 warning(s)")
    assert "  gcode: 1" in out
    assert f"{path}:4:1: error: unknown G code G13" in out
    assert "not checked" not in cap.out
    assert main(["validate", str(path), "--format", "json"]) == 1
    cap = capsys.readouterr()
    report = json.loads(cap.out)
    assert report["ok"] is False and report["verdict"] == "not_valid"
    assert report["refused"] == [{"kind": "gcode", "severity": "error", "line": 4,
                                  "column": 1, "message": "unknown G code G13"}]
    assert "unchecked" not in report
    assert report["summary"]["errors"] == 1 and report["summary"]["by_kind"] == {"gcode": 1}
    assert report["program"]["motions"] == 4
    assert cap.err.splitlines()[0] == f"{path}:4:1: error: unknown G code G13"

    path.write_text("G21 G90\nG0 X0 Y0 Z5\nG1 X10 F600\nG1 Y10 E3\nG1 X0\nM2\n")
    traj = tmp_path / "t.csv"
    assert main(["validate", str(path), "--format", "json", "--trajectory", str(traj)]) == 1
    cap = capsys.readouterr()
    report = json.loads(cap.out)
    assert report["program"]["motions"] == 2
    assert report["unchecked"] == {
        "from_line": 4, "to_line": 6, "message": "the program is not checked from line 4 "
        "on: line 4 was refused, and where the tool and the modes are after it is not known"}
    # no trajectory to run is written for a program that is not the one checked
    assert not traj.exists()
    assert f"the joint trajectory is not written to {traj}" in cap.err

"""What the commands share: negative ``X,Y,Z`` values, what a command imports at start-up."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pkmcheck.cli.common import join_vector_values
from pkmcheck.cli.main import build_parser, main

PROGRAM = "G21 G90\nG0 X0 Y0 Z5\nG1 X10 F600\nM2\n"


def test_join_vector_values_only_joins_vector_options() -> None:
    build_parser()  # registers the vector options
    argv = ["validate", "f.ngc", "--offset", "-10,0,0", "--initial", "-.5,1,2", "--tolerance",
            "-1", "--machine", "-x"]
    assert join_vector_values(argv) == [
        "validate", "f.ngc", "--offset=-10,0,0", "--initial=-.5,1,2", "--tolerance", "-1",
        "--machine", "-x",
    ]
    # a flag-like word after a vector option stays a flag; after "--" nothing is touched
    assert join_vector_values(["--offset", "--format", "--", "--offset", "-1,0,0"]) == [
        "--offset", "--format", "--", "--offset", "-1,0,0",
    ]


@pytest.mark.parametrize(
    ("flag", "key"), [("--offset", "work_offsets"), ("--initial", "initial_position")]
)
def test_negative_first_value(
    flag: str, key: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "p.ngc"
    path.write_text(PROGRAM)
    rc = main(["validate", str(path), flag, "-10,0.5,0", "--format", "json"])
    out = json.loads(capsys.readouterr().out)
    assert rc in (0, 1)
    got = out["machine"][key]["G54"] if key == "work_offsets" else out["machine"][key]
    assert got == [-10.0, 0.5, 0.0]
    # the joined and the "=" spelling give the same report
    main(["validate", str(path), f"{flag}=-10,0.5,0", "--format", "json"])
    assert json.loads(capsys.readouterr().out) == out


def _modules_after(code: str) -> set[str]:
    run = subprocess.run(
        [sys.executable, "-c", f"{code}\nimport sys\nprint('\\n'.join(sorted(sys.modules)))"],
        capture_output=True, text=True, check=True, timeout=60,
    )
    return set(run.stdout.split())


def test_help_loads_no_library() -> None:
    mods = _modules_after(
        "from pkmcheck.cli.main import build_parser\nbuild_parser().format_help()"
    )
    assert "argparse" in mods
    heavy = {"numpy", "pydantic", "scipy", "matplotlib", "fastapi", "uvicorn", "pkmcheck.validate",
             "pkmcheck.gcode", "pkmcheck.kinematics"}
    assert not heavy & mods, heavy & mods


def test_help_through_the_module() -> None:
    run = subprocess.run([sys.executable, "-m", "pkmcheck.cli", "--help"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0
    for command in ("zone", "compare", "motions", "validate", "serve"):
        assert command in run.stdout


def test_the_console_script_exits_with_everything_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # the script leaves without tearing the interpreter down (os._exit): what it wrote to
    # a pipe and to files must all be there, with the command's exit status
    lines = [f"G1 X{k % 50} Y{k % 7} F900" for k in range(3000)]
    prog = tmp_path / "p.ngc"
    prog.write_text("G21 G90\n" + "\n".join(lines) + "\nM2\n")
    cli = [sys.executable, "-m", "pkmcheck.cli"]
    run = subprocess.run([*cli, "motions", str(prog)], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0
    records = [json.loads(line) for line in run.stdout.splitlines()]
    assert len(records) == 3000
    assert records[-1]["end"] == [2999 % 50, 2999 % 7, 0.0]
    traj = tmp_path / "t.csv"
    run = subprocess.run([*cli, "validate", str(prog), "--trajectory", str(traj), "--format",
                          "json"], capture_output=True, text=True, timeout=120)
    # the same status and report as the command run in this process
    status = main(["validate", str(prog), "--format", "json"])
    assert run.returncode == status, run.stderr
    assert json.loads(run.stdout) == json.loads(capsys.readouterr().out)
    assert json.loads(run.stdout)["program"]["motions"] == 3000
    rows = traj.read_text().splitlines()
    assert len(rows) > 3000 and rows[-1].count(",") == rows[0].count(",")
    bad = tmp_path / "bad.ngc"
    bad.write_text("G1 X(\nG1 X1 F100\n")  # refused before any motion: no report
    run = subprocess.run([*cli, "validate", str(bad)], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2
    assert run.stderr.startswith(f"{bad}:1:")


def test_no_option_is_taken_by_its_prefix(capsys: pytest.CaptureFixture[str]) -> None:
    # `--ini` used to be completed to `--initial` (before --ini existed): a guessed option
    # is an error instead
    with pytest.raises(SystemExit) as exc:
        main(["validate", "prog.ngc", "--init", "1,2,3"])
    assert exc.value.code == 2
    assert "unrecognized arguments: --init 1,2,3" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["fit", "prog.ngc", "--rot"])
    assert "unrecognized arguments: --rot" in capsys.readouterr().err


def test_version_and_every_help_has_a_description(capsys: pytest.CaptureFixture[str]) -> None:
    import pkmcheck

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"pkmcheck {pkmcheck.__version__}\n"
    for command in ("zone", "compare", "motions", "validate", "fit", "serve"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = capsys.readouterr().out
        # usage, a blank line, then the description before the options
        description = text.split("\n\n")[1]
        assert not description.startswith(("options:", "positional")), command
        assert len(description) > 60, command
    with pytest.raises(SystemExit):
        main(["fit", "--help"])
    text = capsys.readouterr().out
    assert "--initial X,Y,Z" in text and "--subroutines DIR" in text


def test_durations_read_as_hours_minutes_seconds() -> None:
    from pkmcheck.report import duration_text

    assert duration_text(15874.87) == "4:24:34.9"
    assert duration_text(110.9) == "0:01:50.9"
    assert duration_text(59.96) == "0:01:00.0"
    assert duration_text(0.0) == "0:00:00.0"

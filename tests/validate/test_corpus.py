"""Every corpus program that interprets validates without a crash on the presets."""

from __future__ import annotations

from pathlib import Path

import pytest

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine

CORPUS = Path(__file__).resolve().parents[3] / "shared" / "gcode-corpus"
FILES = sorted(p for p in CORPUS.glob("*") if p.suffix in {".nc", ".ngc", ".gcode"})


@pytest.mark.slow
@pytest.mark.skipif(not FILES, reason="the shared G-code corpus is not beside the repository")
@pytest.mark.parametrize("name", ["isotropic", "biglide", "ppp"])
def test_corpus_validates(name: str) -> None:
    machine = resolve_machine(preset(name))
    validated = 0
    for path in FILES:
        try:
            program = interpret(path.read_bytes(), machine, name=path.name)
        except GcodeError:
            continue  # unsupported constructs: the interpreter's tests cover them
        report = validate_program(program, machine)
        assert report.program.motions == len(program.motions)
        assert report.ok == (report.summary.errors == 0)
        assert report.summary.errors + report.summary.warnings == len(report.violations)
        if len(program.motions):
            assert report.summary.margin_mm is not None
        validated += 1
    assert validated >= 20

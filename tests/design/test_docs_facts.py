"""docs/design-sweep.md says what the command does: its option table lists every option,
its column list is the CSV's header, and its error examples are what the command prints."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from pkmcheck.cli.main import build_parser, main
from pkmcheck.design import COLUMNS, MAX_DESIGNS

PAGE = Path(__file__).resolve().parents[2] / "docs" / "design-sweep.md"
TEXT = PAGE.read_text(encoding="utf-8")


def test_the_option_table_lists_every_option() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    design = sub.choices["design"]  # type: ignore[index]
    options = {s for a in design._actions for s in a.option_strings if s.startswith("--")}
    cells = re.findall(r"^\| (`.*?) \|", TEXT, re.MULTILINE)
    documented = {o for cell in cells for o in re.findall(r"`(--[a-z-]+)", cell)}
    assert documented == options - {"--help"}


def test_the_column_list_is_the_csv_header() -> None:
    listed = re.search(r"`designs.csv` has one line per design with the columns `(.*?)`",
                       TEXT, re.DOTALL)
    assert listed is not None
    assert tuple(re.split(r",\s+", listed.group(1))) == COLUMNS
    assert f"{MAX_DESIGNS:,} of them" in TEXT


@pytest.mark.parametrize("example", re.findall(
    r"^\$ pkmcheck (design --(?:length|lambda)[^\n]*)\n(pkmcheck: error: [^\n]*)$", TEXT,
    re.MULTILINE))
def test_error_examples_are_what_it_prints(
    example: tuple[str, str], capsys: pytest.CaptureFixture[str]
) -> None:
    command, printed = example
    assert main(command.split()) == 2
    assert capsys.readouterr().err.strip() == printed

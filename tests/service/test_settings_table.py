"""The settings table of docs/api.md is the service's settings: one row per
``PKMCHECK_*`` variable, and a default shown as a literal is the default the service
applies."""

from __future__ import annotations

import re

from pkmcheck_service.settings import Settings
from tests.service.conftest import REPO

ROW = re.compile(r"^\| `PKMCHECK_(\w+)` \| ([^|]*) \|", re.MULTILINE)


def rows() -> dict[str, str]:
    text = (REPO / "docs" / "api.md").read_text()
    table = text.split("\n## Settings\n", 1)[1].split("\n## ", 1)[0]
    return {name.lower(): default.strip() for name, default in ROW.findall(table)}


def test_every_setting_has_one_row() -> None:
    documented = rows()
    assert set(documented) == set(Settings.model_fields)


def test_literal_defaults_are_the_service_s() -> None:
    checked = 0
    for name, cell in rows().items():
        literal = re.match(r"`([^`]+)`", cell)
        if literal is None:  # "empty ...", "none", "the number of CPU cores"...
            continue
        default = Settings.model_fields[name].default
        value = literal.group(1)
        assert value == str(default) or float(value) == default, (name, value, default)
        checked += 1
    assert checked >= 20

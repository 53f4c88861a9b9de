"""The tables of docs/api.md are the service's: the routes table has one row per route the
running service answers, and the settings table one row per ``PKMCHECK_*`` variable,
a default shown as a literal being the default the service applies."""

from __future__ import annotations

import re

from pkmcheck_service.settings import Settings
from tests.service.conftest import REPO, Server

ROW = re.compile(r"^\| `PKMCHECK_(\w+)` \| ([^|]*) \|", re.MULTILINE)
ROUTE = re.compile(r"^\| `(GET|POST) (/\S*)` \|", re.MULTILINE)


def section(title: str) -> str:
    text = (REPO / "docs" / "api.md").read_text()
    return text.split(f"\n## {title}\n", 1)[1].split("\n## ", 1)[0]


def rows() -> dict[str, str]:
    return {name.lower(): default.strip() for name, default in ROW.findall(section("Settings"))}


def test_every_route_has_one_row(server: Server) -> None:
    documented = ROUTE.findall(section("Routes"))
    assert len(documented) == len(set(documented))
    with server.client() as client:
        spec = client.get("/openapi.json").json()
        assert client.get("/").status_code == 200  # the page, outside the API's schema
    served = {(m.upper(), path) for path, ops in spec["paths"].items() for m in ops}
    assert set(documented) == served | {("GET", "/")}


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

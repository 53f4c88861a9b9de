"""The page's tables show the kinds the report declares: a check registered from tests/
(``y_positive``, :mod:`tests.extending.toy_check`) appears in the headline in its own
words and in the events and violations tables as any built-in check does.

The server's workers know the built-in checks only (the check is registered in this
process), so the page's ``/v1/validate`` answer is the report this process makes of the
same program with the check in force; the rest (the machines, the picture) is the real
server's.
"""

from __future__ import annotations

from playwright.sync_api import Browser, Route, expect

from pkmcheck.checks import registered
from pkmcheck.gcode import interpret
from pkmcheck.kinematics.machine import load_machine
from pkmcheck.validate import validate_program
from pkmcheck.validate.machine_numbers import resolve
from tests.extending.test_toy_check import PROGRAM
from tests.extending.toy_check import Y_POSITIVE
from tests.service.conftest import Server
from tests.service.test_browser import browser  # noqa: F401 - the fixture


def test_a_check_registered_from_tests_shows_in_the_pages_tables(
    server: Server, browser: Browser  # noqa: F811 - the fixture
) -> None:
    # the toy check's two violations, and below Z's travel (z_min = -150 mm) on line 4
    machine = resolve(load_machine("isotropic"))
    program = interpret(PROGRAM + b"G1 Z-160\n", machine, name="y.ngc")
    with registered(Y_POSITIVE):
        report = validate_program(program, machine).to_json()

    def answer(route: Route) -> None:
        route.fulfill(status=200, content_type="application/json", body=report)

    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.route("**/v1/validate", answer)
    page.goto(f"{server.url}/")
    expect(page.locator("#machine option").nth(3)).to_be_attached()
    page.fill("#program-text", PROGRAM.decode())
    page.click("#validate")
    page.wait_for_selector("#result:not([hidden])", timeout=60_000)
    assert (page.text_content("#verdict") or "").startswith("Invalid: 3 errors")
    # the headline: Z's travel, then the toy check in its declared words; Z's kind says
    # it is not a matter of the XY placement (checks.js), the toy's does not, so a
    # placement is suggested
    assert page.text_content("#headline") == (
        "Z goes below its travel by 10.0 mm (line 4); the table point's Y goes negative "
        "(lines 2–3). Find a placement looks for where it fits.")
    rows = page.query_selector_all("#violations tbody tr")
    cells = [[c.text_content() for c in r.query_selector_all("td")][:3] for r in rows]
    assert cells == [
        ["2", "y_positive", "error"], ["3", "y_positive", "error"], ["4", "z_limit", "error"],
    ]
    # the kind's tooltip: a built-in check's label and unit from checks.js (generated from
    # the declaration); the toy check, which checks.js does not list, its kind
    titles = [r.query_selector_all("td")[1].get_attribute("title") for r in rows]
    assert titles == ["y_positive", "y_positive", "Z within its travel (mm)"]
    events = page.query_selector_all("#events tbody tr")
    assert len(events) == 2
    first = [c.text_content() for c in events[0].query_selector_all("td")]
    assert first[:4] == ["2–3", "y_positive", "error", "2"]
    assert (first[6] or "").startswith("table Y below 0 mm on lines 2-3")

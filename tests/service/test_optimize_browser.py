"""The page's **Make it run** button, in Debian's Chromium: a program whose joints cannot
follow at its feeds, the controller's INI pasted, the optimised program shown with its
figures and offered for download; then a program with a rapid no feed slows."""

from __future__ import annotations

from playwright.sync_api import Browser

from pkmcheck.optimize import optimize
from pkmcheck.request import CheckRequest
from tests.optimize.test_optimize import ini
from tests.service.conftest import SAMPLES, Server
from tests.service.test_browser import browser  # noqa: F401  (the shared Chromium fixture)

#: joints 100 mm/s and 1000 mm/s², ramps at 400 mm/s² they follow
INI = ini(joint_a=1000.0, axis_a=400.0)


def test_make_it_run(server: Server, browser: Browser) -> None:  # noqa: F811
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.goto(f"{server.url}/")
    page.wait_for_function("document.querySelectorAll('#machine option').length >= 4")
    program = (SAMPLES / "fast-corners.ngc").read_text()
    page.fill("#program-text", program)
    page.set_input_files("#ini-file", files=[
        {"name": "m.ini", "mimeType": "text/plain", "buffer": INI.encode()}])
    page.wait_for_selector("#ini-chosen:not([hidden])")
    page.click("#optimize")
    page.wait_for_selector("#optimized:not([hidden])", timeout=60_000)
    expected = optimize(CheckRequest(program=program, ini=INI, ini_name="ini"))
    assert expected.holds and expected.program is not None
    verdict = page.text_content("#optimized-verdict") or ""
    assert verdict == (f"Runs within the joints' limits with {expected.lines_changed} "
                       "line(s) changed")
    figures = page.text_content("#optimized-figures") or ""
    assert f"{expected.cycle_time_after_s:.3f} s" in figures
    items = [li.text_content() for li in page.query_selector_all("#optimized-lines li")]
    assert items == [f"line {c.line}: {c.before}  →  {c.after}" for c in expected.changes]
    assert page.get_attribute("#download-optimized", "download") == "program-optimized.ngc"
    with page.expect_download() as info:
        page.click("#download-optimized")
    path = info.value.path()
    assert path is not None and path.read_text() == expected.program

    page.fill("#program-text", "G21 G0 X50\nM2\n")
    page.click("#optimize")
    page.wait_for_selector("#optimized:not([hidden]) #optimized-verdict.bad", timeout=60_000)
    assert (page.text_content("#optimized-verdict") or "").startswith("Cannot be made")
    assert page.is_hidden("#download-optimized")
    (item,) = page.query_selector_all("#optimized-lines li")
    assert (item.text_content() or "").startswith("line 1: column 1: rho1 velocity")

"""The page's **Find a placement** button and its events list, in Debian's Chromium.

A machinist's path: paste a program whose zero is a corner far from the part, validate
(invalid: the events are listed first, choosing one shows only its violations), press
Find a placement (the region of valid offsets is drawn on the table picture with the
toolpath moved there, the offset fields are filled, the margin said), validate again at
that offset (valid). Then a part too large for the table: the reason is shown.
"""

from __future__ import annotations

from pathlib import Path

from playwright.sync_api import Browser

from pkmcheck.fit import fit_program
from pkmcheck.kinematics import preset
from tests.service.conftest import SAMPLES, Server
from tests.service.test_browser import browser  # noqa: F401  (the shared Chromium fixture)


def test_find_a_placement(server: Server, browser: Browser, tmp_path: Path) -> None:  # noqa: F811
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.goto(f"{server.url}/")
    page.wait_for_function("document.querySelectorAll('#machine option').length >= 4")
    program = (SAMPLES / "far-pocket.ngc").read_text()
    page.fill("#program-text", program)

    page.click("#validate")
    page.wait_for_selector("#result:not([hidden])", timeout=60_000)
    assert (page.text_content("#verdict") or "").startswith("Invalid")
    events = page.query_selector_all("#events tbody tr")
    violations = page.query_selector_all("#violations tbody tr")
    assert 0 < len(events) < len(violations)
    # the first event: rho1 below its lower limit on lines 4-6, three violations
    cells = [c.text_content() for c in events[0].query_selector_all("td")]
    assert cells[:4] == ["4–6", "joint_limit", "error", "3"]
    events[0].click()
    shown = page.query_selector_all("#violations tbody tr:not(.filtered)")
    assert [r.get_attribute("data-line") for r in shown] == ["4", "5", "6"]
    assert page.is_visible("#all-violations")
    page.click("#all-violations")
    assert len(page.query_selector_all("#violations tbody tr:not(.filtered)")) == len(violations)

    page.click("#fit")
    page.wait_for_selector("#placement:not([hidden])", timeout=120_000)
    page.wait_for_selector("#picture svg #fit-region", timeout=120_000)
    expected = fit_program(program, preset("isotropic"))
    assert expected.fits and expected.offset is not None and expected.margin_mm is not None
    x, y, z = expected.offset
    verdict = page.text_content("#placement-verdict") or ""
    assert verdict == f"Fits at G54 X{x:.3f} Y{y:.3f} Z{z:.3f} mm"
    # every offset field says its unit
    assert [page.text_content(f"label:has(#offset-{a})").strip() for a in "xyz"] == [
        "Offset X (mm)", "Y (mm)", "Z (mm)"]
    assert "ok" in (page.get_attribute("#placement-verdict", "class") or "")
    assert f"{expected.margin_mm:.3f} mm" in (page.text_content("#placement-figures") or "")
    assert page.text_content("#placement-gcode") == expected.gcode
    assert [float(page.input_value(f"#offset-{a}")) for a in "xyz"] == [x, y, z]
    assert page.is_hidden("#placement-reason")
    # the region's ranges: the G54 offsets (machine coordinates), and as the picture draws
    # it, in its program coordinates at the offset found (the same region moved by -offset)
    assert expected.region is not None
    poly = expected.region.polygon
    figs = dict(zip(page.locator("#placement-figures dt").all_text_contents(),
                    page.locator("#placement-figures dd").all_text_contents(), strict=True))

    def span(values: list[float]) -> str:
        return f"{min(values):.1f} … {max(values):.1f}"

    assert figs["valid offsets"] == (
        f"a region of {expected.region.area_mm2:.1f} mm²: G54 X {span([p[0] for p in poly])}, "
        f"Y {span([p[1] for p in poly])} mm (machine coordinates)")
    assert figs["in the picture"] == (
        f"green, in the picture's program coordinates: X {span([p[0] - x for p in poly])}, "
        f"Y {span([p[1] - y for p in poly])} mm (the part zero may go anywhere in it)")
    # the report shown is the one at that offset: valid, no events
    assert (page.text_content("#verdict") or "").startswith("Valid")
    page.screenshot(path=str(tmp_path / "fit.png"), full_page=True)
    page.screenshot(path="/tmp/wt29b-fit.png", full_page=True)

    # validating now uses the filled offset fields
    page.click("#validate")
    page.wait_for_selector("#result:not([hidden])", timeout=60_000)
    assert (page.text_content("#verdict") or "").startswith("Valid")

    page.fill("#program-text", (SAMPLES / "big-square.ngc").read_text())
    page.click("#fit")
    page.wait_for_selector("#placement:not([hidden])", timeout=120_000)
    assert page.text_content("#placement-verdict") == "Does not fit anywhere on this machine"
    assert page.is_visible("#placement-reason")
    assert page.text_content("#placement-reason") == (
        "Why: the part needs ρ₁ to travel 651.2 mm; the useful zone gives 467.6 mm, 183.6 mm "
        "too little (it would take a smaller part, the program split in pieces, or a "
        "machine with longer joint travel)."
    )


def test_the_smallest_move_on_the_page(server: Server, browser: Browser) -> None:  # noqa: F811
    program = (SAMPLES / "line-dips-out.ngc").read_text()
    expected = fit_program(program, preset("isotropic"), nearest=True, margin_wanted=2.0)
    assert expected.fits and expected.shift is not None and expected.offset is not None
    dx, dy = expected.shift
    x, y, z = expected.offset
    page = browser.new_page()
    page.goto(f"{server.url}/")
    page.fill("#program-text", program)
    page.check("#nearest")
    page.fill("#margin", "2")
    page.click("#fit")
    page.wait_for_selector("#placement:not([hidden])", timeout=120_000)
    assert page.text_content("#placement-verdict") == (
        f"Fits if moved X{dx:+.3f} Y{dy:+.3f} mm ({(dx * dx + dy * dy) ** 0.5:.1f} mm): "
        f"G54 X{x:.3f} Y{y:.3f} Z{z:.3f} mm")
    assert page.text_content("#placement-gcode") == expected.gcode
    assert (page.text_content("#verdict") or "").startswith("Valid")

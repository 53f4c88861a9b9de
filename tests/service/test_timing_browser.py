"""The page's charts of the joints' velocity and acceleration against time, in a real
browser against the real server: an INI chosen on the page times the program, and the
charts show each joint's peaks, the INI's limits and the window of the known violation.

The program and the INI are those of ``tests/service/test_timed.py``: on the isotropic
machine joint 1 is held to 40 mm/s, and the 50 mm cut at 50 mm/s and the 1 mm move after
it (which peaks at √(2000 · 1) = 44.7 mm/s) are both over it: one velocity violation.
"""

from __future__ import annotations

from playwright.sync_api import Browser, expect

from pkmcheck.pipeline import check_program
from tests.service.conftest import Server
from tests.service.test_browser import browser  # noqa: F401 - the fixture

PROGRAM = "G21 G90 G61.1\nG1 X50 F3000\nG1 X51\nM2\n"
#: every joint's limits given, so that each limit line is a number of this file
INI = ("[TRAJ]\nMAX_LINEAR_VELOCITY = 250\n"
       "[JOINT_0]\nMAX_VELOCITY = 40\nMAX_ACCELERATION = 3000\n"
       "[JOINT_1]\nMAX_VELOCITY = 45\nMAX_ACCELERATION = 3100\n"
       "[JOINT_2]\nMAX_VELOCITY = 50\nMAX_ACCELERATION = 3200\n")


def test_the_page_charts_the_joints_rates_against_time(
    server: Server, browser: Browser  # noqa: F811 - the fixture
) -> None:
    timing = check_program(PROGRAM, "isotropic", ini=INI, ini_name="ini").report.timing
    assert timing is not None
    (tv,) = timing.violations
    assert (tv.kind, tv.axis, tv.line, tv.last_line) == ("joint_velocity", "rho1", 2, 3)

    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.goto(f"{server.url}/")
    expect(page.locator("#machine option").nth(3)).to_be_attached()
    page.set_input_files("#ini-file", files=[
        {"name": "m.ini", "mimeType": "text/plain", "buffer": INI.encode()}])
    expect(page.locator("#ini-name")).to_have_text("m.ini: the program is timed under its limits")
    page.fill("#program-text", PROGRAM)
    page.click("#validate")
    page.wait_for_selector("#timing:not([hidden])", timeout=60_000)

    charts = page.locator("#timing-charts svg.timed-chart")
    expect(charts).to_have_count(2)
    velocity = page.locator('svg.timed-chart[data-kind="joint_velocity"]')
    acceleration = page.locator('svg.timed-chart[data-kind="joint_acceleration"]')
    for chart in (velocity, acceleration):  # ρ1, ρ2, ρ3: a step a motion, 2 motions
        expect(chart.locator("polyline.series")).to_have_count(3)
        assert [len((p or "").split()) for p in
                chart.locator("polyline.series").evaluate_all(
                    "ps => ps.map(p => p.getAttribute('points'))")] == [4, 4, 4]
    # the limits drawn at the INI's values
    assert velocity.locator("line.limit").evaluate_all(
        "ls => ls.map(l => Number(l.dataset.value))") == [40, 45, 50]
    assert acceleration.locator("line.limit").evaluate_all(
        "ls => ls.map(l => Number(l.dataset.value))") == [3000, 3100, 3200]
    # the violation's window shaded over its time, in the velocity chart only
    expect(acceleration.locator("rect.window")).to_have_count(0)
    window = velocity.locator("rect.window")
    expect(window).to_have_count(1)
    assert window.get_attribute("data-axis") == "rho1"
    assert float(window.get_attribute("data-t0") or "nan") == tv.t_start_s
    assert float(window.get_attribute("data-t1") or "nan") == tv.t_end_s
    # the timed event in the events table; choosing it marks its window
    rows = page.locator("#events tbody tr")
    expect(rows).to_have_count(1)
    assert rows.locator("td").all_text_contents()[:4] == [
        "2–3", "joint_velocity", "warning", "1"]
    rows.first.click()
    expect(window).to_have_class("window rho1 chosen")
    # pointing at the middle of the cut says its time, its line and the joints' peaks
    box = velocity.bounding_box()
    assert box is not None
    velocity.hover(position={"x": box["width"] * 0.4, "y": box["height"] / 2})
    tip = page.text_content("#timing-tip") or ""
    assert " · line 2 | G1 X50 F3000 — ρ1 " in tip and tip.endswith(" mm/s")

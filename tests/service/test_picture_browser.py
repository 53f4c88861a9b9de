"""The page's toolpath picture in Debian's Chromium: zoom, pan, hover, click, events.

A machinist's path on ``far-pocket.ngc`` (42 violations on the isotropic machine): the
legends sit under the panels, never on the path; the line labels do not pile up; the
wheel, the buttons and a drag change the picture's viewBox; pointing at a red stretch
says its line, clicking it chooses its row; choosing an event marks its stretches;
choosing a row at the bottom of the violations table keeps both the table and the
picture on the screen, the page not scrolled.
"""

from __future__ import annotations

import pytest
from playwright.sync_api import Browser, Page, expect

from tests.service.conftest import SAMPLES, Server
from tests.service.test_browser import browser  # noqa: F401  (the shared Chromium fixture)

Box = dict[str, float]


def view_box(page: Page) -> list[float]:
    text = page.get_attribute("#picture svg", "viewBox") or ""
    return [float(v) for v in text.split()]


def box(page: Page, selector: str) -> Box:
    found = page.locator(selector).bounding_box()
    assert found is not None, selector
    return dict(found)


def overlap(a: Box, b: Box) -> bool:
    return (a["x"] < b["x"] + b["width"] and b["x"] < a["x"] + a["width"]
            and a["y"] < b["y"] + b["height"] and b["y"] < a["y"] + a["height"])


def classes(page: Page, selector: str) -> list[str]:
    return (page.get_attribute(selector, "class") or "").split()


def validated(server: Server, browser: Browser) -> Page:  # noqa: F811
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.goto(f"{server.url}/")
    page.fill("#program-text", (SAMPLES / "far-pocket.ngc").read_text())
    page.click("#validate")
    page.wait_for_selector("#picture svg #violation-0", timeout=60_000)
    return page


def test_the_picture_reads_well(server: Server, browser: Browser) -> None:  # noqa: F811
    page = validated(server, browser)
    # the legends outside the drawn regions
    for area, legend in (("#toolpath-area", "#legend-toolpath"), ("#joint-area", "#legend-joint")):
        assert not overlap(box(page, area), box(page, legend)), (area, legend)
    # labels do not pile up: fewer than the violations, no two on each other
    n = page.locator("#violations tbody tr").count()
    labels = [dict(b) for b in (lab.bounding_box() for lab in
              page.locator('#picture svg g[id$="-label"]').all()) if b]
    assert 0 < len(labels) < n
    assert not any(overlap(a, b) for i, a in enumerate(labels) for b in labels[i + 1:])
    page.screenshot(path="/tmp/wt29b-picture.png")


def test_zoom_and_pan_change_the_view_box(server: Server, browser: Browser) -> None:  # noqa: F811
    page = validated(server, browser)
    full = view_box(page)
    page.click("#zoom-in")
    x, y, w, h = view_box(page)
    assert abs(w - full[2] / 1.5) < 1e-6 * full[2] and abs(h - full[3] / 1.5) < 1e-6 * full[3]
    # about the centre
    assert abs(x + w / 2 - (full[0] + full[2] / 2)) < 1e-6 * full[2]
    assert abs(y + h / 2 - (full[1] + full[3] / 2)) < 1e-6 * full[3]
    # the wheel zooms about the pointer: the point under it stays under it
    pic = box(page, "#picture svg")
    px, py = pic["x"] + pic["width"] * 0.25, pic["y"] + pic["height"] * 0.5
    page.mouse.move(px, py)
    before = view_box(page)
    page.mouse.wheel(0, -100)
    page.wait_for_timeout(100)
    after = view_box(page)
    assert after[2] < before[2]
    fx = (px - pic["x"]) / pic["width"]
    assert abs((before[0] + fx * before[2]) - (after[0] + fx * after[2])) < 0.01 * before[2]
    # a drag pans: the picture follows the pointer, the size kept
    page.mouse.move(px, py)
    page.mouse.down()
    page.mouse.move(px + 100, py + 40, steps=5)
    page.mouse.up()
    panned = view_box(page)
    assert panned[2:] == pytest.approx(after[2:], rel=1e-6)
    assert panned[0] < after[0] and panned[1] < after[1]
    page.click("#zoom-out")
    assert view_box(page)[2] > panned[2]
    page.click("#zoom-reset")
    assert view_box(page) == pytest.approx(full, rel=1e-6)


# The screen point halfway along stretch K's path, if there the stretch is on top (the
# stretches of one motion touch; a later one covers an earlier one's end).
_OWN_POINT = """([k, at]) => {
  const path = document.querySelector(`#violation-${k} path:not(.hit)`);
  const q = path.getPointAtLength(path.getTotalLength() * at).matrixTransform(path.getScreenCTM());
  const top = document.elementFromPoint(q.x, q.y);
  const g = top && top.closest('g[id^="violation-"]');
  return g && g.id === `violation-${k}` ? [q.x, q.y] : null;
}"""


def own_point(page: Page, k: int) -> tuple[float, float] | None:
    for at in (0.5, 0.25, 0.75):
        found: list[float] | None = page.evaluate(_OWN_POINT, [k, at])
        if found:
            return found[0], found[1]
    return None


def test_hover_and_click_on_a_stretch(server: Server, browser: Browser) -> None:  # noqa: F811
    page = validated(server, browser)
    source = (SAMPLES / "far-pocket.ngc").read_text().splitlines()
    rows = page.locator("#violations tbody tr")
    reachable = [(k, pt) for k in range(rows.count()) if (pt := own_point(page, k))]
    assert len(reachable) >= 2
    (hk, hover_at), (ck, click_at) = reachable[0], reachable[-1]

    def line_of(k: int) -> int:
        return int(page.get_attribute(f'#violations tbody tr[data-index="{k}"]', "data-line") or 0)

    # pointing at a stretch says its line and source
    page.mouse.move(*hover_at)
    kind = page.text_content(f'#violations tbody tr[data-index="{hk}"] td:nth-child(2)')
    severity = page.text_content(f'#violations tbody tr[data-index="{hk}"] td:nth-child(3)')
    expect(page.locator("#picture-tip")).to_have_text(
        f"line {line_of(hk)} | {source[line_of(hk) - 1].strip()} — {kind}, {severity}")
    assert "hovered" in classes(page, f"#violation-{hk}")
    assert "selected" not in classes(page, f'#violations tbody tr[data-index="{hk}"]')

    # a click on a stretch chooses its row and shows its source line
    page.mouse.click(*click_at)
    row = page.locator(f'#violations tbody tr[data-index="{ck}"]')
    assert "selected" in classes(page, f'#violations tbody tr[data-index="{ck}"]')
    assert page.locator("#violations tbody tr.selected").count() == 1
    assert "highlight" in classes(page, f"#violation-{ck}")
    assert "highlight" in classes(page, f"#violation-{ck}-joint")
    current = page.text_content("#source .current") or ""
    assert current.strip() == f"{line_of(ck)} | {source[line_of(ck) - 1]}"
    # the chosen row scrolled into view in its table, the chosen label drawn once
    assert overlap(box(page, "#lists"), dict(row.bounding_box() or {}))
    assert page.locator("#picture svg text.chosen-label").all_text_contents() == [f"L{line_of(ck)}"]


def test_an_event_marks_its_stretches(server: Server, browser: Browser) -> None:  # noqa: F811
    page = validated(server, browser)
    page.locator("#events tbody tr").first.click()
    shown = page.locator("#violations tbody tr:not(.filtered)")
    ks = {int(r.get_attribute("data-index") or "-1") for r in shown.all()}
    assert len(ks) == 3  # rho1 below its limit on lines 4-6 (as the placement test reads it)
    n = page.locator("#violations tbody tr").count()
    for k in range(n):
        marked = "in-event" in classes(page, f"#violation-{k}")
        assert marked == (k in ks), k
        assert ("in-event" in classes(page, f"#violation-{k}-joint")) == (k in ks), k
    page.click("#all-violations")
    assert page.locator("#picture svg g.in-event").count() == 0


def test_choosing_a_row_does_not_scroll_the_page_away(
    server: Server, browser: Browser  # noqa: F811
) -> None:
    page = validated(server, browser)
    page.locator("#picture").scroll_into_view_if_needed()
    last = page.locator("#violations tbody tr").last
    last.scroll_into_view_if_needed()
    before = page.evaluate("() => window.scrollY")
    last.click()
    assert "selected" in classes(page, "#violations tbody tr:last-child")
    assert page.evaluate("() => window.scrollY") == before
    # the picture and the chosen row on the screen together
    for el in (box(page, "#picture svg"), last.bounding_box() or {}):
        assert el["y"] >= 0 and el["y"] + el["height"] <= 1000, el
    k = int(last.get_attribute("data-index") or "-1")
    assert "highlight" in classes(page, f"#violation-{k}")
    page.screenshot(path="/tmp/wt29b-chosen.png")

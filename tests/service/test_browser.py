"""The web page in a real browser: Debian's Chromium, headless, against the real server.

A newcomer's path through the page: upload a sample with a known violation, validate,
read the verdict and the violations table, choose a row (the stretch is highlighted in
the picture and the source line shown), download the trajectory CSV. The test saves a
screenshot in its temporary folder.

Nothing here downloads a browser: Playwright drives ``/usr/bin/chromium`` (installed by
``.ci/run`` from Debian). Without it the test is skipped locally and fails in CI.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, expect, sync_playwright

from tests.service.conftest import SAMPLES, Server

CHROMIUM = Path("/usr/bin/chromium")
# The flags this workplace's Chromium needs as root with no network (see the env notes):
# no sandbox, no GPU, and none of the background connections that are refused here.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@pytest.fixture
def browser() -> Iterator[Browser]:
    """Headless Debian Chromium (skipped locally without it, a failure in CI)."""
    if not CHROMIUM.exists():
        if os.environ.get("CI") == "true":
            pytest.fail("CI must have Debian's chromium installed for the browser test")
        pytest.skip("no /usr/bin/chromium on this machine")
    with sync_playwright() as pw:
        chromium = pw.chromium.launch(
            executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS
        )
        try:
            yield chromium
        finally:
            chromium.close()


def test_validate_a_sample_in_the_browser(server: Server, browser: Browser, tmp_path: Path) -> None:
    page = browser.new_page(accept_downloads=True, viewport={"width": 1400, "height": 1000})
    page.goto(f"{server.url}/")
    # the preset list comes from the service
    # Locator waits, not wait_for_function: the page's Content-Security-Policy forbids the
    # eval that a string predicate needs (and the test must run under that policy).
    expect(page.locator("#machine option").nth(3)).to_be_attached()
    assert page.input_value("#machine") == "isotropic"

    page.set_input_files("#program-file", str(SAMPLES / "line-dips-out.ngc"))
    # the file is uploaded as it is: its name and size shown, the text box left empty
    size = (SAMPLES / "line-dips-out.ngc").stat().st_size
    expect(page.locator("#file-name")).to_have_text(
        f"line-dips-out.ngc, {size} bytes: uploaded as it is")
    assert page.input_value("#program-text") == ""
    page.click("#validate")
    page.wait_for_selector("#result:not([hidden])", timeout=60_000)
    page.wait_for_selector("#picture svg", timeout=60_000)

    verdict = page.text_content("#verdict") or ""
    assert verdict.startswith("Invalid: 1 error")
    # the duration as the command line prints it (18.349 s), and the length with its unit
    figures = dict(zip(page.locator("#figures dt").all_text_contents(),
                       page.locator("#figures dd").all_text_contents(), strict=True))
    assert figures["duration"] == "0:00:18.3"
    assert figures["length"].endswith(" mm")
    assert "bad" in (page.get_attribute("#verdict", "class") or "")
    # what is wrong in table terms, before the joint terms of the events
    assert page.text_content("#headline") == (
        "The path leaves the table past its +Y edge by about 25.8 mm (line 7). Find a "
        "placement looks for where it fits.")

    rows = page.query_selector_all("#violations tbody tr")
    assert len(rows) == 1
    cells = [c.text_content() for c in rows[0].query_selector_all("td")]
    # line 7 is `G1 X-150 Y190`: the straight cut whose middle leaves the zone
    assert cells[0] == "7"
    assert cells[1] == "joint_limit"
    assert cells[2] == "error"

    # choosing the row highlights the stretch in both panels and shows the source
    assert page.eval_on_selector("#violation-0", "g => g.classList.contains('highlight')") is False
    rows[0].click()
    assert page.eval_on_selector("#violation-0", "g => g.classList.contains('highlight')")
    assert page.eval_on_selector("#violation-0-joint", "g => g.classList.contains('highlight')")
    assert "selected" in (rows[0].get_attribute("class") or "")
    current = page.text_content("#source .current") or ""
    assert current.strip() == "7 | G1 X-150 Y190"
    assert page.is_visible("#source-view")
    # the neighbours, each on its own visible line
    shown = [s.inner_text().strip() for s in page.query_selector_all("#source span")]
    assert [t.split(" |")[0] for t in shown] == ["4", "5", "6", "7", "8", "9", "10"]
    assert page.is_hidden("#machine-json")

    page.screenshot(path=str(tmp_path / "page.png"), full_page=True)
    assert (tmp_path / "page.png").stat().st_size > 10_000

    with page.expect_download(timeout=60_000) as info:
        page.click("#download-csv")
    csv_path = tmp_path / "trajectory.csv"
    info.value.save_as(str(csv_path))
    lines = csv_path.read_text().splitlines()
    assert lines[0] == "t_s,line,x,y,z,rho1,rho2,rho3"
    assert len(lines) > 10


def test_program_errors_are_shown_next_to_the_source(server: Server, browser: Browser) -> None:
    page = browser.new_page()
    page.goto(f"{server.url}/")
    # the error comes before any motion: nothing to check, the errors instead of a report
    page.fill("#program-text", "G21 G90\nG1 X20 Q F100\nG1 X10\nM2\n")
    page.click("#validate")
    page.wait_for_selector("#errors:not([hidden])", timeout=60_000)
    item = page.query_selector("#error-list li")
    assert item is not None
    assert item.get_attribute("data-line") == "2"
    text = item.text_content() or ""
    assert text.startswith("line 2, column")
    assert "G1 X20 Q F100" in text  # the source line, with a caret under the column
    assert page.is_hidden("#result")


def test_a_refused_line_is_a_row_of_the_violations_table(server: Server,
                                                         browser: Browser) -> None:
    page = browser.new_page()
    page.goto(f"{server.url}/")
    page.fill("#program-text", "G21 G90\nG1 X10 F100\nG13\nG1 X20\nG1 X30 Q\nM2\n")
    page.click("#validate")
    page.wait_for_selector("#result:not([hidden])", timeout=60_000)
    assert (page.text_content("#verdict") or "").startswith("Invalid: 2 errors")
    rows = page.query_selector_all("#violations tbody tr")
    cells = [[c.text_content() for c in r.query_selector_all("td")] for r in rows]
    assert cells == [
        ["3", "gcode", "error", "–", "–", "column 1: unknown G code G13"],
        ["5", "gcode", "error", "–", "–", "column 8: Q word without a number. The "
         "program is not checked from line 5 on: line 5 was refused, and where the tool "
         "and the modes are after it is not known"],
    ]
    assert page.is_hidden("#no-violations")
    rows[0].click()
    assert (page.text_content("#source .current") or "").strip() == "3 | G13"


def test_a_program_without_motions_is_shown_neutral(server: Server, browser: Browser) -> None:
    page = browser.new_page()
    page.goto(f"{server.url}/")
    page.fill("#program-text", "G21 G90\nM3 S1000\nM30\n")
    page.click("#validate")
    page.wait_for_selector("#result:not([hidden])", timeout=60_000)
    assert page.text_content("#verdict") == (
        "No motion: nothing was checked (the program makes no move)"
    )
    assert page.get_attribute("#verdict", "class") == "neutral"
    # grey, neither the green of a valid program nor the red of a failed one
    assert page.eval_on_selector("#verdict", "e => getComputedStyle(e).color") == "rgb(87, 96, 106)"
    assert page.is_hidden("#no-violations")
    assert page.is_hidden("#headline")
    # the spindle words are one notice, not one each
    assert page.locator("#notices li").all_text_contents() == [
        "line 2: read but not part of the motion model, nothing to check: M3 (spindle) "
        "line 2, S (spindle speed) line 2"]


def test_a_binary_file_is_one_error_on_the_page(
    server: Server, browser: Browser, tmp_path: Path
) -> None:
    # the start of a real executable, as a user might pick it by mistake
    binary = tmp_path / "a.out"
    binary.write_bytes(Path(sys.executable).resolve().read_bytes()[:4096])
    page = browser.new_page()
    page.goto(f"{server.url}/")
    page.set_input_files("#program-file", str(binary))
    expect(page.locator("#file-name")).to_have_text("a.out, 4.1 kB: uploaded as it is")
    page.click("#validate")
    page.wait_for_selector("#errors:not([hidden])", timeout=60_000)
    items = page.query_selector_all("#error-list li")
    assert len(items) == 1
    text = items[0].text_content() or ""
    assert text.startswith("line 1, column 1: not a G-code text file: binary data from byte 0")
    assert items[0].query_selector("pre") is None  # no garbled source line under it
    assert page.is_hidden("#result")


def test_the_custom_machine_box_holds_the_documented_sample(
    server: Server, browser: Browser
) -> None:
    import json

    sample = (SAMPLES / "custom-machine.json").read_text()
    page = browser.new_page()
    page.goto(f"{server.url}/")
    expect(page.locator("#machine option").nth(3)).to_be_attached()
    page.select_option("#machine", "__custom__")
    assert page.is_visible("#machine-json") and page.is_visible("#machine-help")
    assert json.loads(page.input_value("#machine-json")) == json.loads(sample)
    # the diagram the help links is the sample's
    served = page.request.get(f"{server.url}/static/machine-fields.svg")
    assert served.ok and served.body() == (SAMPLES / "custom-machine.svg").read_bytes()
    page.fill("#program-text", (SAMPLES / "pocket-mm.ngc").read_text())
    page.click("#validate")
    page.wait_for_selector("#result:not([hidden])", timeout=60_000)
    assert (page.text_content("#verdict") or "").startswith("Valid")
    assert "custom-380" in (page.text_content("#figures") or "")
    # a bad field is named by its path
    bad = json.loads(sample)
    bad["legs"][0]["length"] = 0
    page.fill("#machine-json", json.dumps(bad))
    page.click("#validate")
    page.wait_for_selector("#errors:not([hidden])", timeout=60_000)
    title = page.text_content("#error-title") or ""
    assert title.startswith("The machine description is not usable: bad machine: ")
    assert title.endswith("(field machine.legs.0.length)")

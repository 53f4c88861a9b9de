"""A large program on the page, in Debian's Chromium: the file is uploaded as it is.

The shop-floor case: a CAM program of 2,500,000 lines (about 42 MB, short G1 lines
zig-zagging inside the table). Choosing it shows its name and size, never its text (the
text box that once held such a file froze the page for a minute); validating shows the
upload's share, then ``checking… N s`` while the service works, the page answering
clicks all the while; then the verdict and the picture. On the default service the
same file passes the 64 MiB upload limit, and its report too (it is validated in chunks
of 250,000 motions, in bounded memory: no motion cap but PKMCHECK_MAX_REPORT_MOTIONS,
50,000,000); its picture, which holds every motion, is over the 2,000,000-motion cap,
and the page says there is no picture.

The whole 2.5 M lines, as the shop-floor file had. The page asks for the report and the
picture in one request (``/v1/plot``, ``Accept: multipart/mixed``): measured on the
shared 2-core machine, idle, "Done in 8.7 s" (upload, validation and drawing; 11.4 s when
the picture was a second upload, interpreted and validated again), and 5.1 s where the
picture is refused (the report validated in chunks, a problem for the picture). At a
load average of 8 to 9, before the picture dropped the passes that retrace others (it
coarsened the zig-zag instead, 13 times over, to a triangle), the picture alone took
about 28 s.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page, expect

from tests.service.conftest import API_KEYS, UPLOAD_LIMIT, Server, start_server, stop_server
from tests.service.test_browser import browser  # noqa: F401  (the shared Chromium fixture)

LINES = 2_500_000

# Every text the progress line shows, kept by the page's own observer (installed by the
# test before the page's script runs; it only reads the DOM).
_RECORD_PROGRESS = """
window.__progress = [];
new MutationObserver(() => {
  const el = document.getElementById("progress");
  if (el && window.__progress[window.__progress.length - 1] !== el.textContent) {
    window.__progress.push(el.textContent);
  }
}).observe(document, { subtree: true, childList: true, characterData: true });
"""


def write_program(path: Path, lines: int) -> int:
    """A valid program of ``lines`` lines on the isotropic machine; its size, bytes."""
    body = "".join(
        f"G1 X{60.0 if i % 2 else -60.0:.1f} Y{-60.0 + (i % 12000) * 0.01:.2f}\n"
        for i in range(lines - 4)
    )
    path.write_text("G21 G90 G17\nG0 X0 Y0 Z5\nG1 Z-1 F3000\n" + body + "M2\n")
    return path.stat().st_size


@pytest.fixture(scope="module")
def big_program(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("big") / "big.ngc"
    write_program(path, LINES)
    return path


@pytest.fixture(scope="module")
def roomy(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The service with room for the program: the motion cap raised (and the worker
    memory with it, about 850 bytes a motion), two validation threads."""
    root = tmp_path_factory.mktemp("roomy")
    env = {
        "PKMCHECK_MAX_MOTIONS": str(3_000_000),
        "PKMCHECK_WORKER_MEMORY_MB": "4096",
        "PKMCHECK_MAX_CONCURRENT": "1",
        "PKMCHECK_VALIDATION_THREADS": "2",
    }
    srv = start_server(env, root / "server.log")
    yield srv
    stop_server(srv)


def progress_seen(page: Page) -> list[str]:
    seen: list[str] = page.evaluate("() => window.__progress")
    return seen


def test_a_large_file_is_uploaded_with_progress(
    roomy: Server, browser: Browser, big_program: Path, tmp_path: Path  # noqa: F811
) -> None:
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.add_init_script(_RECORD_PROGRESS)
    page.goto(f"{roomy.url}/")
    size = big_program.stat().st_size
    page.set_input_files("#program-file", str(big_program))
    expect(page.locator("#file-name")).to_have_text(
        f"big.ngc, {size / 1e6:.1f} MB: uploaded as it is")
    assert page.input_value("#program-text") == ""

    page.click("#validate")
    # the service is checking: the page still answers a click on another control
    expect(page.locator("#progress")).to_contain_text("checking…", timeout=30_000)
    page.click("#nearest")
    expect(page.locator("#nearest")).to_be_checked(timeout=1_000)
    page.click("#nearest")
    expect(page.locator("#nearest")).not_to_be_checked(timeout=1_000)

    # 5 s alone on the idle 2-core machine; the timeouts leave room for a loaded host
    # (a hang still fails)
    page.wait_for_selector("#result:not([hidden])", timeout=150_000)
    assert (page.text_content("#verdict") or "").startswith("Valid")
    figures = dict(zip(page.locator("#figures dt").all_text_contents(),
                       page.locator("#figures dd").all_text_contents(), strict=True))
    assert figures["lines"] == str(LINES)
    assert figures["motions"] == str(LINES - 2)
    page.wait_for_selector("#picture svg", timeout=150_000)
    expect(page.locator("#progress")).to_contain_text("Done in")

    seen = progress_seen(page)
    uploading = [t for t in seen if "uploading…" in t and "%" in t]
    checking = [t for t in seen if t.startswith("Validating: checking…")]
    assert uploading, seen
    assert uploading[-1].endswith(f"of {size / 1e6:.1f} MB")
    assert checking, seen
    # the seconds count while the service works
    assert len({t for t in checking}) >= 2, checking
    page.screenshot(path="/tmp/wt29b-large.png", full_page=False)


def test_the_report_is_not_capped_but_the_picture_is(
    server: Server, browser: Browser, big_program: Path  # noqa: F811
) -> None:
    page = browser.new_page()
    page.goto(f"{server.url}/")
    page.set_input_files("#program-file", str(big_program))
    page.click("#validate")
    page.wait_for_selector("#result:not([hidden])", timeout=90_000)
    assert (page.text_content("#verdict") or "").startswith("Valid")
    figures = dict(zip(page.locator("#figures dt").all_text_contents(),
                       page.locator("#figures dd").all_text_contents(), strict=True))
    assert figures["motions"] == str(LINES - 2)
    expect(page.locator("#progress")).to_contain_text("Done in", timeout=90_000)
    expect(page.locator("#picture")).to_contain_text("no picture")
    page.screenshot(path="/tmp/wt29b-refused.png")


def test_a_file_over_the_upload_limit_is_refused_on_the_page(
    guarded: Server, browser: Browser, tmp_path: Path  # noqa: F811
) -> None:
    """The guarded service takes 4 KiB: a 340 kB file gets its 413, shown with the
    setting that sets the limit."""
    program = tmp_path / "large.ngc"
    size = write_program(program, 20_000)
    assert size > 50 * UPLOAD_LIMIT
    page = browser.new_page()
    page.goto(f"{guarded.url}/")
    page.fill("#api-key", API_KEYS[0])
    page.set_input_files("#program-file", str(program))
    page.click("#validate")
    page.wait_for_selector("#errors:not([hidden])", timeout=30_000)
    text = page.text_content("#error-title") or ""
    assert "PKMCHECK_MAX_UPLOAD_BYTES" in text, text
    assert f"limit of {UPLOAD_LIMIT} bytes" in text, text
    assert page.is_hidden("#result")
    page.screenshot(path="/tmp/wt29b-too-large.png")

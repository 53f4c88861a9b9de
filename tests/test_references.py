"""The references the differential and end-to-end tests need are really there in CI.

Locally a missing reference makes its tests skip; in CI (``CI=true``) nothing may be
skipped for that reason, so this test fails instead of letting a skip pass unnoticed.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "gcode-corpus"


@pytest.mark.skipif(os.environ.get("CI") != "true", reason="checked in CI only")
def test_ci_has_every_reference() -> None:
    programs = [p for p in CORPUS.glob("*") if p.name != "MANIFEST.md"]
    assert len(programs) == 37, f"the G-code corpus must be at {CORPUS}"
    assert shutil.which("rs274"), "LinuxCNC's rs274 (Debian linuxcnc-uspace) must be installed"
    assert Path("/usr/bin/chromium").exists(), "Debian's chromium must be installed"

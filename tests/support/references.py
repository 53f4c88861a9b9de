"""The references some tests need beside the repository, and what happens without one.

A missing reference fails the tests that need it in CI (``CI=true``). Elsewhere, where the
docs/development.md says a user may lack it (rs274, chromium, the G-code corpus), those tests are
skipped with the reason, visibly, never collected as an empty parametrization.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

__all__ = ["CORPUS", "corpus_files", "corpus_params", "require"]

CORPUS = (Path(__file__).resolve().parents[2] / ".." / "shared" / "gcode-corpus").resolve()


def require(present: bool, what: str, how: str) -> None:
    """Fail in CI, else skip with the reason, when ``what`` is missing (``how``: where it
    comes from)."""
    if present:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"{what} is missing and CI must have it ({how})")
    pytest.skip(f"{what} is missing ({how})")


def _programs() -> list[Path]:
    if not CORPUS.is_dir():
        return []
    return sorted(p for p in CORPUS.iterdir() if p.is_file() and p.name != "MANIFEST.md")


def corpus_files() -> list[Path]:
    """The corpus programs; inside a test, skips or fails (see :func:`require`) without
    them."""
    files = _programs()
    require(bool(files), f"the G-code corpus {CORPUS}", "../shared/gcode-corpus beside the "
            "repository")
    return files


def corpus_params() -> list[Any]:
    """For ``parametrize``: the corpus programs, or one case that reports the corpus
    missing when run (its path does not exist: the test calls :func:`corpus_files`)."""
    files = _programs()
    if files:
        return files
    return [pytest.param(CORPUS / "missing", id="corpus-missing")]

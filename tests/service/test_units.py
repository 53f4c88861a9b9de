"""The service's pure helpers: settings parsing, content negotiation, route templates."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from pydantic import ValidationError

from pkmcheck_service.middleware import RouteTemplates
from pkmcheck_service.negotiation import trajectory_formats
from pkmcheck_service.settings import Settings


def test_settings_defaults(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("HOST", "PORT", "API_KEYS", "MAX_UPLOAD_BYTES", "MACHINES_DIR", "WORKERS",
                 "VALIDATION_THREADS", "INLINE_MAX_BYTES"):
        monkeypatch.delenv(f"PKMCHECK_{name}", raising=False)
    s = Settings()
    assert (s.host, s.port, s.workers) == ("127.0.0.1", 8000, 1)
    # One thread per validation, every validation in a worker process.
    assert (s.validation_threads, s.inline_max_bytes) == (1, 0)
    assert s.max_upload_bytes == 64 * 1024 * 1024
    assert s.api_keys == ()
    assert s.machines_dir is None
    assert s.max_concurrent >= 1


def test_settings_from_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("PKMCHECK_API_KEYS", " a1 , b2,,")
    monkeypatch.setenv("PKMCHECK_MAX_CONCURRENT", "3")
    monkeypatch.setenv("PKMCHECK_REQUEST_TIMEOUT_S", "2.5")
    monkeypatch.setenv("PKMCHECK_MACHINES_DIR", str(tmp_path))
    s = Settings()
    assert s.api_keys == ("a1", "b2")
    assert "a1" not in repr(s)  # keys stay out of logs
    assert (s.max_concurrent, s.request_timeout_s, s.machines_dir) == (3, 2.5, tmp_path)
    monkeypatch.setenv("PKMCHECK_PORT", "70000")
    with pytest.raises(ValidationError):
        Settings()


@pytest.mark.parametrize(
    ("accept", "formats"),
    [
        (None, []),
        ("", []),
        ("*/*", ["json"]),
        ("text/csv", ["csv"]),
        ("text/csv;q=0.2, text/x-gcode", ["gcode", "csv"]),
        ("application/json;q=0.5, text/csv;q=0.9", ["csv", "json"]),
        ("text/*", ["csv"]),
        ("text/csv;q=0, application/json", ["json"]),
        ("image/png", []),
        ("TEXT/CSV; charset=utf-8", ["csv"]),
        ("text/csv;q=bad", []),
    ],
)
def test_trajectory_formats(accept: str | None, formats: list[str]) -> None:
    assert trajectory_formats(accept) == formats


def test_route_templates() -> None:
    names = RouteTemplates(["/healthz", "/v1/machines/{name}", "/v1/machines/{name}/zone.svg"])
    assert names("/healthz") == "/healthz"
    assert names("/v1/machines/isotropic") == "/v1/machines/{name}"
    assert names("/v1/machines/isotropic/zone.svg") == "/v1/machines/{name}/zone.svg"
    assert names("/v1/machines/a/b") == "unmatched"
    assert names("/nope") == "unmatched"


def test_installed_under_its_own_name(tmp_path: Path) -> None:
    # Run away from the repository so that the folder service/ is not on sys.path: only the
    # installed names count.
    probe = (
        "import importlib.util, pathlib, pkmcheck_service.app as app\n"
        "print(importlib.util.find_spec('service') is None)\n"
        "print(pathlib.Path(app.__file__).parent.name)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["True", "service"]

"""The registry of formats: suffixes, media types, names, and the messages that list them."""

from __future__ import annotations

import pytest

from pkmcheck.errors import OptionError
from pkmcheck.formats import (
    FORMATS,
    format_from_path,
    format_named,
    formats_of,
    media_types,
)


@pytest.mark.parametrize(
    ("path", "kind", "name"),
    [
        ("out.json", "trajectory", "json"),
        ("OUT.CSV", "trajectory", "csv"),
        ("a/b.ngc", "trajectory", "gcode"),
        ("b.nc", "trajectory", "gcode"),
        ("z.svg", "plot", "svg"),
        ("z.Png", "plot", "png"),
    ],
)
def test_format_from_path(path: str, kind: str, name: str) -> None:
    assert format_from_path(path, kind, "--x").name == name  # type: ignore[arg-type]


def test_format_from_path_messages() -> None:
    with pytest.raises(OptionError) as exc:
        format_from_path("t.txt", "trajectory", "--trajectory")
    assert str(exc.value) == (
        "option '--trajectory': expected a file name ending in .json, .csv or .ngc, got 't.txt'"
    )
    with pytest.raises(OptionError) as exc:
        format_from_path("p.svg.gz", "plot", "--plot")
    assert str(exc.value) == (
        "option '--plot': expected a file name ending in .svg or .png, got 'p.svg.gz'"
    )


def test_names_and_media_types() -> None:
    assert [f.name for f in formats_of("trajectory")] == ["json", "csv", "gcode"]
    assert media_types("plot") == {"image/svg+xml": "svg", "image/png": "png"}
    assert media_types("trajectory")["text/x-gcode"] == "gcode"
    for f in FORMATS:
        assert format_named(f.name).kind == f.kind
        assert format_named(f.name, f.kind) is f
    with pytest.raises(OptionError) as exc:
        format_named("pdf")
    assert str(exc.value) == (
        "option 'format': expected json, csv, gcode (trajectory), svg or png (plot), got 'pdf'"
    )
    with pytest.raises(OptionError, match="expected svg or png for a plot, got 'json'"):
        format_named("json", "plot")

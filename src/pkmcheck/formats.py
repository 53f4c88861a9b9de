"""The one registry of output formats: name, kind, media type, file suffixes, exporter.

Two kinds of output leave pkmcheck besides the report: the joint trajectory
(:mod:`pkmcheck.trajectory`: JSON, CSV, joint-space G-code) and pictures (SVG, PNG). The
command line chooses a format by the output file's suffix, the service by the ``format``
field or the Accept header; both look it up here, so a format is added in one place.

Importing this module is cheap: the exporters import what they need when they run.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from pkmcheck.errors import OptionError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from pkmcheck.trajectory import JointTrajectory

__all__ = [
    "FORMATS",
    "Format",
    "FormatKind",
    "PlotFormat",
    "TrajectoryFormat",
    "export_pieces",
    "export_trajectory",
    "format_from_path",
    "format_named",
    "formats_of",
    "media_types",
    "openapi_content",
    "render_figure",
]

FormatKind = Literal["trajectory", "plot"]
TrajectoryFormat = Literal["json", "csv", "gcode"]
PlotFormat = Literal["svg", "png"]


@dataclass(frozen=True, slots=True)
class Format:
    """One output format.

    Attributes
    ----------
    name
        Its name in options and request fields (``"csv"``).
    kind
        ``"trajectory"`` or ``"plot"``.
    media_type
        Its media type in HTTP answers and Accept headers.
    suffixes
        File name suffixes that select it on the command line (the first is the one named
        in messages).
    binary
        Whether its content is bytes rather than text.
    exporter
        A trajectory format's exporter: the name of the function of
        :mod:`pkmcheck.trajectory` that yields its text in pieces (named, not imported:
        importing this registry stays cheap). ``None`` for a picture, which matplotlib
        writes (:func:`render_figure`).
    """

    name: str
    kind: FormatKind
    media_type: str
    suffixes: tuple[str, ...]
    binary: bool = False
    exporter: str | None = None


#: Every format, in the order messages list them.
FORMATS: tuple[Format, ...] = (
    Format("json", "trajectory", "application/json", (".json",), exporter="iter_json"),
    Format("csv", "trajectory", "text/csv", (".csv",), exporter="iter_csv"),
    Format("gcode", "trajectory", "text/x-gcode", (".ngc", ".nc"), exporter="iter_gcode"),
    Format("svg", "plot", "image/svg+xml", (".svg",)),
    Format("png", "plot", "image/png", (".png",), binary=True),
)


def _either(words: list[str]) -> str:
    """``["a", "b", "c"]`` → ``"a, b or c"``."""
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]


def formats_of(kind: FormatKind | None = None) -> tuple[Format, ...]:
    """The formats of one kind (all of them for ``None``)."""
    return tuple(f for f in FORMATS if kind is None or f.kind == kind)


def format_named(name: str, kind: FormatKind | None = None, option: str = "format") -> Format:
    """The format called ``name`` (of ``kind`` if given).

    Raises
    ------
    OptionError
        Naming ``option``, listing the formats expected.
    """
    for f in formats_of(kind):
        if f.name == name:
            return f
    if kind is None:
        # "json, csv, gcode (trajectory), svg or png (plot)": each kind after its last
        words = [
            f.name + (f" ({f.kind})" if i + 1 == len(FORMATS) or FORMATS[i + 1].kind != f.kind
                      else "")
            for i, f in enumerate(FORMATS)
        ]
        raise OptionError(option, f"expected {_either(words)}, got {name!r}")
    names = _either([f.name for f in formats_of(kind)])
    raise OptionError(option, f"expected {names} for a {kind}, got {name!r}")


def format_from_path(path: str, kind: FormatKind, option: str) -> Format:
    """The format of an output file, by its suffix (case-insensitive).

    Raises
    ------
    OptionError
        Naming ``option`` for a suffix no format of ``kind`` has.
    """
    suffix = Path(path).suffix.lower()
    for f in formats_of(kind):
        if suffix in f.suffixes:
            return f
    endings = _either([f.suffixes[0] for f in formats_of(kind)])
    raise OptionError(option, f"expected a file name ending in {endings}, got {path!r}")


def media_types(kind: FormatKind) -> dict[str, str]:
    """``{media type: format name}`` of one kind, for content negotiation."""
    return {f.media_type: f.name for f in formats_of(kind)}


def openapi_content(kind: FormatKind) -> dict[str, dict[str, object]]:
    """The OpenAPI ``content`` of an answer in any format of ``kind``."""
    content: dict[str, dict[str, object]] = {}
    for f in formats_of(kind):
        schema: dict[str, str] = {"type": "object" if f.name == "json" else "string"}
        if f.binary:
            schema["format"] = "binary"
        content[f.media_type] = {"schema": schema}
    return content


def export_pieces(traj: JointTrajectory, name: str) -> Iterator[str]:
    """The joint trajectory as the text of format ``name`` (``json``, ``csv``, ``gcode``),
    in pieces of a few thousand rows (to be written or sent as they are made), by the
    format's :attr:`Format.exporter`."""
    import pkmcheck.trajectory

    fmt = format_named(name, "trajectory")
    assert fmt.exporter is not None  # every trajectory format has one
    exporter: Callable[[JointTrajectory], Iterator[str]] = getattr(
        pkmcheck.trajectory, fmt.exporter)
    return exporter(traj)


def export_trajectory(traj: JointTrajectory, name: str) -> str:
    """The joint trajectory as the text of format ``name`` (``json``, ``csv``, ``gcode``)."""
    return "".join(export_pieces(traj, name))


def render_figure(fig: Figure, name: str) -> bytes:
    """A matplotlib figure as the bytes of format ``name`` (``svg``, ``png``)."""
    import io

    fmt = format_named(name, "plot")
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt.name, dpi=110)
    return buf.getvalue()

"""Content negotiation of ``/v1/trajectory``, ``/v1/plot`` and ``/v1/fit`` from the
Accept header (RFC 9110 §12.5.1)."""

from __future__ import annotations

from typing import TypeVar, cast

from pkmcheck.formats import media_types

from .schemas import PlotFormat, TrajectoryFormat

__all__ = ["plot_formats", "trajectory_formats", "wants_parts"]

F = TypeVar("F", bound=str)

# {media type: format} from the one registry of formats
_PLOT_TYPES = cast(dict[str, PlotFormat], media_types("plot"))
_TRAJECTORY_TYPES = cast(dict[str, TrajectoryFormat], media_types("trajectory"))


def trajectory_formats(accept: str | None) -> list[TrajectoryFormat]:
    """The trajectory formats the Accept header asks for, most preferred first.

    ``text/*`` stands for CSV and ``*/*`` for JSON, each just below an exact type of the
    same weight; types the service cannot produce are ignored (the answer is then JSON, as
    RFC 9110 allows instead of a 406).
    """
    return _ranked(accept, _TRAJECTORY_TYPES, {"text/*": "csv", "*/*": "json"})


def plot_formats(accept: str | None) -> list[PlotFormat]:
    """The picture formats the Accept header asks for, most preferred first (``image/*``
    and ``*/*`` stand for SVG)."""
    return _ranked(accept, _PLOT_TYPES, {"image/*": "svg", "*/*": "svg"})


def wants_parts(accept: str | None) -> bool:
    """Whether the Accept header lists ``multipart/mixed`` with a weight above 0: the
    answer and its picture in one response (:mod:`.parts`)."""
    return any(media == "multipart/mixed" for media, _, _ in _accepted(accept))


def _accepted(accept: str | None) -> list[tuple[str, float, int]]:
    """The Accept header's media ranges ``(type, weight, order)``, lower case, those of
    weight 0 left out."""
    out: list[tuple[str, float, int]] = []
    for order, part in enumerate((accept or "").split(",")):
        media, *params = (p.strip() for p in part.split(";"))
        q = 1.0
        for param in params:
            key, _, value = param.partition("=")
            if key.strip().lower() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = 0.0
        if q > 0 and media:
            out.append((media.lower(), q, order))
    return out


def _ranked(accept: str | None, exact: dict[str, F], wildcards: dict[str, F]) -> list[F]:
    """Formats by the Accept header's weights; a wildcard ranks just below an exact type
    of the same weight; unknown types are ignored."""
    ranked: list[tuple[float, int, F]] = []
    for media, q, order in _accepted(accept):
        if media in exact:
            ranked.append((q, order, exact[media]))
        elif media in wildcards:
            # the more general the range, the lower it ranks (RFC 9110 §12.5.1)
            ranked.append((q - (2e-6 if media == "*/*" else 1e-6), order, wildcards[media]))
    ranked.sort(key=lambda r: (-r[0], r[1]))
    out: list[F] = []
    for _, _, fmt in ranked:
        if fmt not in out:
            out.append(fmt)
    return out

"""Content negotiation of ``/v1/trajectory`` from the Accept header (RFC 9110 §12.5.1)."""

from __future__ import annotations

from service.schemas import TrajectoryFormat

__all__ = ["trajectory_formats"]

_BY_TYPE: dict[str, TrajectoryFormat] = {
    "application/json": "json",
    "text/csv": "csv",
    "text/x-gcode": "gcode",
}


def trajectory_formats(accept: str | None) -> list[TrajectoryFormat]:
    """The trajectory formats the Accept header asks for, most preferred first.

    ``text/*`` stands for CSV and ``*/*`` for JSON, each just below an exact type of the
    same weight; types the service cannot produce are ignored (the answer is then JSON, as
    RFC 9110 allows instead of a 406).
    """
    if not accept:
        return []
    ranked: list[tuple[float, int, TrajectoryFormat]] = []
    for order, part in enumerate(accept.split(",")):
        media, *params = (p.strip() for p in part.split(";"))
        q = 1.0
        for param in params:
            key, _, value = param.partition("=")
            if key.strip().lower() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = 0.0
        media = media.lower()
        if q <= 0:
            continue
        if media in _BY_TYPE:
            ranked.append((q, order, _BY_TYPE[media]))
        elif media == "text/*":
            ranked.append((q - 1e-6, order, "csv"))
        elif media == "*/*":
            ranked.append((q - 2e-6, order, "json"))
    ranked.sort(key=lambda r: (-r[0], r[1]))
    out: list[TrajectoryFormat] = []
    for _, _, fmt in ranked:
        if fmt not in out:
            out.append(fmt)
    return out

"""The verdict in machine terms: one sentence a machinist reads in five seconds.

A failed report lists violations in joint terms (ρ₁ below its lower limit...), which say
where the mechanism is in trouble, not where the part is. The headline says it in table
terms: which side of the table the path leaves and by how much in X and Y (program
coordinates, the part's own axes), Z beyond its travel, on which lines; or, when the path
stays over the table, which check fails. The joint terms stay in the events. What each
kind says of the path (the table, the Z travel) and its shop-floor words are declared with
the check (:attr:`pkmcheck.checks.Check.leaves`, :attr:`~pkmcheck.checks.Check.words`).

The table is the square a machinist can count on, the largest axis-aligned square inside
the useful workspace (``pkmcheck zone``'s inscribed square), taken to program coordinates
through the carrier, the table origin and the G54 offset. The useful workspace is larger
than that square, so a stretch can leave the square and still be valid: only the error
violations' entry and exit points are measured, and the distances are "about" (the worst
point of an arc's stretch can lie between them).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pkmcheck.checks import check_of
from pkmcheck.report import Event, Violation
from pkmcheck.violation_columns import columns_of
from pkmcheck.zone.model import Square

__all__ = ["headline"]

def _leaves(kind: str) -> str | None:
    """What a violation of ``kind`` says of the path (:attr:`pkmcheck.checks.Check.leaves`)."""
    return check_of(kind).leaves


def _words(kind: str) -> str:
    """What ``kind`` means on the shop floor (:attr:`pkmcheck.checks.Check.words`), or the
    kind itself for a check declared without words."""
    return check_of(kind).words or kind


def _lines(events: Sequence[Event]) -> str:
    """``line 7``, ``lines 6-8``, ``lines 4-6, 9, 12-14`` (at most three runs, then "…")."""
    runs = sorted({(e.first_line, e.last_line) for e in events})
    merged: list[list[int]] = []
    for a, b in runs:
        if merged and a <= merged[-1][1] + 1:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    text = [f"{a}" if a == b else f"{a}–{b}" for a, b in merged[:3]]
    more = ", …" if len(merged) > 3 else ""
    one = len(merged) == 1 and merged[0][0] == merged[0][1]
    return ("line " if one else "lines ") + ", ".join(text) + more


def headline(
    violations: Sequence[Violation],
    events: Sequence[Event],
    table: Square | None,
    z_travel: tuple[float, float],
    z_range: tuple[float, float] | None,
) -> str | None:
    """What is wrong and where, in table terms; ``None`` without error violations.

    Parameters
    ----------
    violations, events
        The report's.
    table
        The table square in program coordinates (machine XY less the G54 offset), mm;
        ``None`` where the machine has none (a spatial mechanism): the errors are then
        said by what fails, on which lines.
    z_travel, z_range
        The machine's Z travel and the program's ρ₃ range (machine mm), or ``None``.
    """
    cols = columns_of(violations)
    if not cols.error.any():
        return None
    error_events = [e for e in events if e.severity == "error"]
    parts: list[str] = []
    # what each kind says of the path, looked up once per kind (tens of thousands of
    # violations have a handful of kinds)
    leaves = [_leaves(kind) for kind in cols.kinds]
    error_leaves = {leaves[k] for k in np.unique(cols.kind[cols.error]).tolist()}
    xy = cols.error & np.array([leaf == "table" for leaf in leaves], dtype=bool)[cols.kind]
    if xy.any() and table is not None:
        # the extremes of the error stretches' entry and exit points
        ends = np.concatenate([cols.p_from[xy, :2], cols.p_to[xy, :2]])
        (x_lo, y_lo), (x_hi, y_hi) = ends.min(axis=0).tolist(), ends.max(axis=0).tolist()
        (x0, y0), (x1, y1) = table.lower, table.upper
        beyond = [
            ("−X", x0 - x_lo), ("+X", x_hi - x1), ("−Y", y0 - y_lo), ("+Y", y_hi - y1),
        ]
        sides = [f"{side} edge by about {d:.1f} mm" for side, d in beyond if d > 0.05]
        if len(sides) > 1:  # "its −X edge by …, +X edge by … and −Y edge by …"
            sides = [", ".join(sides[:-1]) + " and " + sides[-1].removeprefix("its ")]
        where = _lines([e for e in error_events if _leaves(e.kind) == "table"])
        if sides:
            parts.append(f"the path leaves the table past its {sides[0]} ({where})")
        else:
            first = next(e for e in error_events if _leaves(e.kind) == "table")
            parts.append(f"the path stays over the table but {_words(first.kind)} "
                         f"({where})")
    if "z_travel" in error_leaves and z_range is not None:
        lo, hi = z_travel
        below, above = lo - z_range[0], z_range[1] - hi
        how = [f"below its travel by {below:.1f} mm" for _ in (0,) if below > 0]
        how += [f"above its travel by {above:.1f} mm" for _ in (0,) if above > 0]
        where = _lines([e for e in error_events if _leaves(e.kind) == "z_travel"])
        parts.append(f"Z goes {' and '.join(how) or 'beyond its travel'} ({where})")
    # the kinds that say nothing of the table or the Z travel (a check of its own), in
    # their words: an error is never left out of the headline
    other = [e for e in error_events if _leaves(e.kind) is None]
    for kind in dict.fromkeys(e.kind for e in other):
        parts.append(f"{_words(kind)} ({_lines([e for e in other if e.kind == kind])})")
    if not parts:  # Z beyond its travel without the program's Z range
        parts.append(f"{_words(error_events[0].kind)} ({_lines(error_events)})")
    text = "; ".join(parts)
    return text[0].upper() + text[1:]

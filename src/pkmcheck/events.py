"""Events: runs of consecutive motions that violate the same check on the same joint.

A program that leaves the useful zone on a long pocket pass gets one violation per motion
(hundreds of rows that say the same thing). :func:`group_events` folds them into
*events*: violations of the same kind, on the same axis, against the same limit (the
lower and the upper joint limits are different checks), on the same or adjacent motions,
form one event. Events are listed in program order (by their first motion); the
violations themselves are unchanged and an event's violations are exactly those of its
kind and axis whose motion lies in ``motions = [first, last]`` and whose limit is its
limit.

The timed checks' violations (the report's ``timing.violations``) are already runs of
consecutive motions of one kind and joint: :func:`timed_events` makes each one event,
with the window of time it is over its limit, and :func:`with_timed_events` lists them
among the others, in program order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pkmcheck.checks import check_of, declared, kinds
from pkmcheck.report import Event, TimedViolation, Violation
from pkmcheck.violation_columns import AXES, columns_of

__all__ = ["group_events", "timed_events", "with_timed_events"]

def _unit(kind: str) -> str:
    unit = check_of(kind).unit
    return f" {unit}" if unit else ""


def _fmt(v: float) -> str:
    return f"{v:.6g}" if abs(v) < 1e-3 or abs(v) >= 1e6 else f"{v:.4f}"


def _where(first: int, last: int) -> str:
    return f"line {first}" if first == last else f"lines {first}-{last}"


def _what(kind: str, axis: str | None, worst: float, limit: float) -> str:
    """What is wrong, in the words of the violations' messages (no value, no place): the
    check's declared event template."""
    check = check_of(kind)
    side = "" if check.sides is None else check.sides[1 if worst > limit else 0]
    return check.event.format(
        leg=AXES.index(axis) if axis else 2, axis=axis, limit=_fmt(limit), bound=limit, side=side
    )


def group_events(violations: Sequence[Violation]) -> list[Event]:
    """Group ``violations`` into events, in program order.

    Parameters
    ----------
    violations
        The report's violations (any order).

    Returns
    -------
    list of Event
        One per maximal run of violations with the same kind, axis and limit on the same
        or adjacent motions, sorted by first motion (then kind). ``worst`` is the value of
        the run's violation farthest beyond the limit, ``worst_line`` its line.
    """
    n = len(violations)
    if n == 0:
        return []
    # the columns (:func:`columns_of`), the kinds coded in the order of the checks in force
    cols = columns_of(violations)
    order_of = {k: i for i, k in enumerate(kinds())}
    kind = np.array([order_of[k] for k in cols.kinds], dtype=np.int64)[cols.kind]
    axis, motion, line, worst, limit = cols.axis, cols.motion, cols.line, cols.worst, cols.limit
    order = np.lexsort((motion, limit, axis, kind))
    k, a, m, lim = kind[order], axis[order], motion[order], limit[order]
    new = np.ones(n, dtype=bool)
    new[1:] = (k[1:] != k[:-1]) | (a[1:] != a[:-1]) | (lim[1:] != lim[:-1]) | (
        m[1:] > m[:-1] + 1
    )
    starts = np.flatnonzero(new)
    ends = np.r_[starts[1:], n] - 1
    group = np.cumsum(new) - 1
    beyond = np.abs(worst[order] - lim)
    # the worst violation of each group: the largest distance beyond the limit, first wins
    best = np.lexsort((np.arange(n), -beyond, group))
    worst_idx = order[best[np.r_[True, group[best][1:] != group[best][:-1]]]]
    first_motion, last_motion = m[starts], m[ends]
    first_line = np.minimum.reduceat(line[order], starts)
    last_line = np.maximum.reduceat(line[order], starts)
    count = np.diff(np.r_[starts, n])
    events: list[Event] = []
    for g in np.lexsort((k[starts], first_motion)).tolist():
        v = violations[int(worst_idx[g])]
        l0, l1 = int(first_line[g]), int(last_line[g])
        c = int(count[g])
        where = _where(l0, l1)
        what = _what(v.kind, v.axis, v.worst, v.limit)
        runs = "1 violation" if c == 1 else f"{c} violations"
        events.append(
            Event(
                kind=v.kind,
                severity=v.severity,
                axis=v.axis,
                first_line=l0,
                last_line=l1,
                motions=(int(first_motion[g]), int(last_motion[g])),
                count=c,
                worst=v.worst,
                worst_line=v.line,
                limit=v.limit,
                message=(
                    f"{what} on {where} ({runs}); worst {_fmt(v.worst)}{_unit(v.kind)} "
                    f"at line {v.line}"
                ),
            )
        )
    return events


def timed_events(violations: Sequence[TimedViolation]) -> list[Event]:
    """One event per timed violation (a run of consecutive motions over one joint's limit).

    Parameters
    ----------
    violations
        The report's ``timing.violations``.

    Returns
    -------
    list of Event
        In the order given; ``count`` 1, ``t_start_s``/``t_end_s`` the violation's window
        (s), the message the check's declared event words, where, the worst value and when.
    """
    events: list[Event] = []
    for v in violations:
        first, last = min(v.line, v.last_line), max(v.line, v.last_line)
        n = v.motions[1] - v.motions[0] + 1
        motions = "1 motion" if n == 1 else f"{n} motions"
        what = _what(v.kind, v.axis, v.worst, v.limit)
        events.append(Event(
            kind=v.kind, severity=v.severity, axis=v.axis, first_line=first, last_line=last,
            motions=v.motions, count=1, worst=v.worst, worst_line=v.worst_line, limit=v.limit,
            message=(f"{what} on {_where(first, last)} ({motions}); worst {_fmt(v.worst)}"
                     f"{_unit(v.kind)} at line {v.worst_line}, "
                     f"t = {v.t_start_s:.3f}–{v.t_end_s:.3f} s"),
            t_start_s=v.t_start_s, t_end_s=v.t_end_s,
        ))
    return events


def with_timed_events(events: Sequence[Event], violations: Sequence[TimedViolation]
                      ) -> list[Event]:
    """``events`` and the events of the timed ``violations``, in program order: by first
    motion, then in the order the checks are declared (path checks before timed ones)."""
    order = {c.kind: i for i, c in enumerate(declared())}
    merged = [*events, *timed_events(violations)]
    # a stable sort: the path events keep their order among themselves
    return sorted(merged, key=lambda e: (e.motions[0], order[e.kind]))

"""Defence in depth: nothing non-finite reaches a check or a report.

The interpreter rejects numbers that overflow a double at their line and column; these
checks catch what still slips through (a sum or product of finite values that
overflows, a caller building motions by hand) before any enclosure is computed, and
refuse a report holding a non-finite number instead of calling anything valid.
"""

from __future__ import annotations

import math

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, indices, stored_rows
from pkmcheck.errors import Diagnostic, GcodeError, PkmcheckError
from pkmcheck.gcode.motions import MotionKind, Motions
from pkmcheck.report import Report

__all__ = ["check_finite_motions", "check_finite_report"]


def _all_finite(x: FloatArray) -> bool:
    """Whether every value of ``x`` is finite: its minimum and maximum are (NaN
    propagates through both). Two vectorized reductions over the stored rows, about four
    times cheaper than ``isfinite(x).all()`` and its boolean temporary."""
    x = stored_rows(x)
    return x.size == 0 or bool(np.isfinite(x.min()) and np.isfinite(x.max()))


def _no_inf(x: FloatArray) -> bool:
    """Whether no value of ``x`` is infinite (NaN allowed: ``fmin``/``fmax`` skip it)."""
    x = stored_rows(x)
    if x.size == 0:
        return True
    return not (np.isinf(np.fmin.reduce(x, axis=None)) or np.isinf(np.fmax.reduce(x, axis=None)))


def _rows_not_finite(x: FloatArray) -> BoolArray:
    """Rows of ``x (N, k)`` holding a value that is not finite (whole-array reductions
    first: a row-wise ``all`` over 3 columns costs ten times more)."""
    if _all_finite(x):
        return np.zeros(x.shape[0], dtype=bool)
    out: BoolArray = np.logical_not(np.isfinite(x).all(axis=1))
    return out


def _bad_rows(motions: Motions, length: FloatArray | None, feeds: FloatArray | None) -> BoolArray:
    """Motions with a non-finite coordinate, offset, centre, feed or rotation, or (with
    ``length`` and ``feeds``, for motions checked already) a non-finite length or feed."""
    bad: BoolArray = np.zeros(len(motions.line), dtype=bool)
    if length is not None and feeds is not None:
        if not (_all_finite(length) and _all_finite(feeds)):
            bad |= ~np.isfinite(length) | ~np.isfinite(feeds)
        return bad
    bad |= _rows_not_finite(motions.start)
    bad |= _rows_not_finite(motions.end)
    bad |= _rows_not_finite(motions.work_offset)
    arc = indices(motions.kind == MotionKind.ARC)
    if arc.size:  # the centres of arcs only (a straight motion's is NaN)
        bad[arc] |= _rows_not_finite(motions.center[arc])
    if motions.control is not None:  # a spline's two inner control points
        sp = indices(motions.kind == MotionKind.SPLINE)
        if sp.size:
            bad[sp] |= _rows_not_finite(motions.center[sp]) | _rows_not_finite(
                motions.control[sp])
    if motions.weights is not None:  # a NURBS piece's weights (NaN: a polynomial spline)
        rat = indices(np.isfinite(motions.weights[:, 0]))
        if rat.size:
            bad[rat] |= _rows_not_finite(motions.weights[rat]) | (
                motions.weights[rat] <= 0.0).any(axis=1)
    # NaN means "no feed known" (no speed check); an infinite feed is an overflow
    for column in (motions.feed, motions.inverse_time):
        if not _no_inf(column):
            bad |= np.isinf(column)
    if motions.xy_rotation is not None and not _all_finite(motions.xy_rotation):
        bad |= ~np.isfinite(motions.xy_rotation)
    return bad


def check_finite_motions(
    motions: Motions, length: FloatArray | None = None, feeds: FloatArray | None = None
) -> None:
    """Raise :class:`~pkmcheck.errors.GcodeError` at the first motion (by its source
    line) holding a value that is not a finite number.

    Parameters
    ----------
    motions
        The interpreted motions.
    length, feeds : (N,), optional
        Their path lengths (mm) and effective feeds (mm/min): given, only these are
        checked (the motions themselves were, by a first call without them).
    """
    bad = _bad_rows(motions, length, feeds)
    if not bad.any():
        return
    first = int(indices(bad)[0])
    raise _at_line(
        int(motions.line[first]),
        "this block moves to, at or by a value that is not a finite number "
        "(beyond ±1.8e308 once offsets, units and feeds are applied): "
        "expected coordinates, offsets and feeds a double can hold",
    )


def _at_line(line: int, message: str) -> GcodeError:
    """The error of the block at ``line`` (a motion keeps its line, not its column)."""
    return GcodeError([Diagnostic(line=line, column=1, message=message)])


def check_finite_report(report: Report) -> None:
    """Raise :class:`~pkmcheck.errors.PkmcheckError` if any number of ``report``'s summary
    or program info is not finite (the violations' are checked as they are built, by
    :func:`pkmcheck.validate.violations.report_violations`): a report must never call a
    path at infinity valid."""
    s, p = report.summary, report.program
    values: list[float] = [p.length_mm, p.duration_s]
    if s.lam is not None:
        values += list(s.lam)
    if s.joints is not None:
        values += [v for pair in s.joints.values() for v in pair]
    if s.margin_mm is not None:
        values.append(s.margin_mm)
    if p.extent is not None:
        values += [*p.extent.min, *p.extent.max]
    # the violations' numbers are checked where they are built (report_violations)
    if not all(math.isfinite(x) for x in values):
        raise PkmcheckError(
            "the validation produced a value that is not a finite number; "
            "expected every coordinate and result to fit a double"
        )

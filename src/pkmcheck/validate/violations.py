"""The report's violations (kind, where, worst value, limit, message) and the extent."""

from __future__ import annotations

from functools import lru_cache
from string import Formatter
from typing import Any

import numpy as np
from pydantic import BaseModel

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices, stored_rows
from pkmcheck.curves import Curves, Family, Paths, family_ranges
from pkmcheck.errors import PkmcheckError
from pkmcheck.frames import machine_to_program
from pkmcheck.gcode.motions import Motions
from pkmcheck.report import Extent, Violation
from pkmcheck.validate.layout import Layout, layout
from pkmcheck.validate.pave import Records
from pkmcheck.validate.points import point_quantities
from pkmcheck.validate.problem import Problem
from pkmcheck.validate.worst import worst_points
from pkmcheck.violation_columns import ViolationColumns, ViolationList, axis_codes


def fmt(v: float) -> str:
    return f"{v:.6g}" if abs(v) < 1e-3 or abs(v) >= 1e6 else f"{v:.4f}"


def _check_finite_rows(
    p_from: FloatArray, p_to: FloatArray, rec: Records, max_feed: FloatArray, is_speed: BoolArray
) -> None:
    """Refuse non-finite entry and exit points, parameters or ``max_feed`` (vectorized)."""
    ok = np.isfinite(p_from).all(axis=1) & np.isfinite(p_to).all(axis=1)
    ok &= np.isfinite(rec.s0) & np.isfinite(rec.s1)
    ok &= ~is_speed | np.isfinite(max_feed)
    if not ok.all():
        raise PkmcheckError(
            "the validation produced a violation with a value that is not a finite number; "
            "expected every coordinate and result to fit a double"
        )


def report_violations(
    pb: Problem, motions: Motions, rec: Records, feeds: FloatArray, index: IntArray,
    first: int = 0,
) -> list[Violation]:
    """The report's violations of stretches ``rec`` of the motions of ``pb``, which are
    motions ``index`` of ``motions`` (``feeds`` is per motion of ``pb``); ``motions`` are
    the program's from its motion ``first`` on (a chunk of it)."""
    if rec.kind.size == 0:
        return []
    lay = layout()
    names_of = [c.kind for c in lay.checks]
    s_w, sub, g_w = worst_points(pb, rec)
    q = point_quantities(pb, rec.motion, s_w)
    glob = index[rec.motion]
    p_from = machine_to_program(motions, glob, pb.curves.points(rec.motion, rec.s0))
    p_to = machine_to_program(motions, glob, pb.curves.points(rec.motion, rec.s1))
    # max_feed of a joint_speed stretch: the feed at which its fastest joint, relative to
    # its maximum, just reaches it. The joint-speed margin is 1 − max_i |ρ̇_i| / ρ̇_max,i and
    # |ρ̇_i| is proportional to the feed, so the feed it holds is F / (1 − g_w) with g_w
    # the margin at the worst point found by the zoomed search of worst_points (coarse samples
    # alone miss a sharp peak and report a feed the actuators cannot hold).
    is_speed = rec.kind == names_of.index("joint_speed")
    with np.errstate(divide="ignore", invalid="ignore"):
        max_feed = np.where(is_speed, feeds[rec.motion] / (1.0 - g_w), np.nan)
    _check_finite_rows(p_from, p_to, rec, max_feed, is_speed)
    worst_a, limit_a = _worst_and_limit(lay, pb, rec, s_w, sub, q)
    bad = ~(np.isfinite(worst_a) & np.isfinite(limit_a))
    if bad.any():
        r = int(indices(bad)[0])
        raise PkmcheckError(
            f"the validation of line {int(motions.line[glob[r]])} produced a "
            f"{names_of[int(rec.kind[r])]} value that is not a finite number; expected every "
            "result to fit a double"
        )
    return violation_models(lay, rec.kind, sub, motions.line[glob], glob + first, rec.s0,
                            rec.s1, p_from, p_to, worst_a, limit_a, feeds[rec.motion],
                            max_feed)


_VIOLATION_FIELDS = frozenset(Violation.model_fields)
#: The setters of a pydantic model's slots: its fields, which were set, its extra fields
#: and its private attributes.
_SET_DICT, _SET_FIELDS, _SET_EXTRA, _SET_PRIVATE = (
    vars(BaseModel)[slot].__set__ for slot in (
        "__dict__", "__pydantic_fields_set__", "__pydantic_extra__", "__pydantic_private__"))
#: The end of every violation's message: where on its motion the stretch lies.
_WHERE = " (s = %.6f..%.6f of the motion)"


def violation_models(
    lay: Layout, kind: IntArray, sub: IntArray, line: IntArray, motion: IntArray,
    s0: FloatArray, s1: FloatArray, p_from: FloatArray, p_to: FloatArray, worst: FloatArray,
    limit: FloatArray, feed: FloatArray, max_feed: FloatArray,
) -> ViolationList:
    """The report's violations from their columns, one per stretch.

    Parameters
    ----------
    lay
        The checks' layout: ``kind`` indexes ``lay.checks``, ``sub`` ``lay.margins``.
    kind, sub : (n,) int
        Each stretch's check and margin row.
    line, motion : (n,) int
        Its source line and motion (0-based, in the program).
    s0, s1 : (n,) float
        Its entry and exit, fractions of the motion's path length.
    p_from, p_to : (n, 3) float
        Its entry and exit points, program coordinates, mm.
    worst, limit : (n,) float
        The checked quantity's worst value and the bound it violates (the check's unit).
    feed, max_feed : (n,) float
        The motion's feed and the feed its joints hold, mm/min (``max_feed`` reported for
        ``joint_speed`` only).

    Returns
    -------
    ViolationList
        In the order of the stretches, with their columns (what the events, the
        headline and the summary counts read). Built without pydantic's per-object
        validation: every column is already of its field's type (kinds, severities and
        axes taken from the declared checks and margins, numbers Python floats and ints
        from ``tolist``), and validating tens of thousands of objects one by one
        dominated a large report's cost; each equals its validated self.
    """
    n = kind.size
    names = np.array([c.kind for c in lay.checks], dtype=object)
    severity = np.array([c.severity for c in lay.checks], dtype=object)
    axis = np.array([m.axis for m in lay.margins], dtype=object)
    speed = np.isin(kind, [k for k, c in enumerate(lay.checks) if c.kind == "joint_speed"])
    held = np.full(n, None, dtype=object)
    held[speed] = max_feed[speed]  # Python floats (numpy's float-to-object cast)
    messages = _messages(lay, kind, sub, s0, s1, {
        "worst": worst, "limit": limit, "feed": feed, "max_feed": max_feed})
    # Python ints, floats and tuples of them, column by column (``tolist``, ``zip``)
    columns = zip(
        names[kind].tolist(), severity[kind].tolist(), line.tolist(), motion.tolist(),
        zip(s0.tolist(), s1.tolist(), strict=True), zip(*p_from.T.tolist(), strict=True),
        zip(*p_to.T.tolist(), strict=True), worst.tolist(), limit.tolist(),
        axis[sub].tolist(), messages, held.tolist(), strict=True)
    # each model's slots set as pydantic's model_construct sets them, through the slots'
    # own descriptors (no attribute lookup per object): the result equals (``==``) and
    # serializes like ``Violation(**fields)``. Every field is set, so every violation
    # shares one set of the names set: pydantic copies it before a copy's update
    # (``model_copy``), and a frozen model's fields are never assigned.
    out: list[Violation] = []
    new = object.__new__
    every = set(_VIOLATION_FIELDS)
    for k, sev, ln, mo, s, p, q, w, lim, ax, msg, mf in columns:
        v = new(Violation)
        _SET_DICT(v, {"kind": k, "severity": sev, "line": ln, "motion": mo, "s": s,
                      "from_": p, "to": q, "worst": w, "limit": lim, "axis": ax,
                      "message": msg, "max_feed": mf})
        _SET_FIELDS(v, every)
        _SET_EXTRA(v, None)
        _SET_PRIVATE(v, None)
        out.append(v)
    return ViolationList(out, ViolationColumns(
        kinds=tuple(names.tolist()), kind=kind.astype(np.int64),
        error=(severity == "error")[kind],
        axis=axis_codes([m.axis for m in lay.margins])[sub],
        motion=motion.astype(np.int64), line=line.astype(np.int64), worst=worst,
        limit=limit, p_from=p_from, p_to=p_to))


def _worst_and_limit(
    lay: Layout, pb: Problem, rec: Records, s_w: FloatArray, sub: IntArray,
    q: dict[str, FloatArray],
) -> tuple[FloatArray, FloatArray]:
    """Per stretch, the reported quantity at its worst point ``s_w`` and the bound it
    violates: the declared quantity and limit of its margin row ``sub`` (vectorized over
    the stretches of each row; ``q`` is :func:`point_quantities` there)."""
    worst = np.full(sub.size, np.nan)
    limit = np.full(sub.size, np.nan)
    for r in np.unique(sub).tolist():
        sel = indices(sub == r)
        margin = lay.margins[r]
        check = lay.checks[int(lay.kind_of_sub[r])]
        if check.value is not None:  # a check added at run time: its own point values
            got = np.asarray(check.value(pb, rec.motion[sel], s_w[sel]), dtype=np.float64)
            worst[sel] = got.reshape(len(check.margins), -1)[r - check.rows[0]]
        else:
            v = q[margin.quantity]
            worst[sel] = v[sel] if margin.index is None else v[margin.index, sel]
        limit[sel] = margin.limit(pb.st)
    return worst, limit


@lru_cache(maxsize=64)
def _pattern(template: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """A check's :meth:`str.format` template as its literal parts, escaped for ``%``
    (one more than the fields), and the names of its fields, in order: ``%`` on a tuple
    is the cheapest way to write hundreds of thousands of messages (a report of a large
    program leaving its zone has that many), cheaper than ``format`` with keywords by
    half."""
    parts: list[str] = [""]
    names: list[str] = []
    for literal, name, spec, conversion in Formatter().parse(template):
        parts[-1] += literal.replace("%", "%%")
        if name is not None:
            if spec or conversion:
                raise ValueError(f"template {template!r}: a field is a bare name")
            names.append(name)
            parts.append("")
    return tuple(parts), tuple(names)


#: :func:`fmt`'s two forms as ``%`` specifications: ``%.4f``, or ``%.6g`` where
#: ``|v| < 1e-3`` or ``|v| ≥ 1e6`` (:func:`_wide`).
_FORMS = ("%.4f", "%.6g")


def _wide(v: FloatArray) -> BoolArray:
    """Where :func:`fmt` prints ``v (n,)`` with ``%.6g`` rather than ``%.4f`` (NaN: not)."""
    a = np.abs(v)
    with np.errstate(invalid="ignore"):
        out: BoolArray = (a < 1e-3) | (a >= 1e6)
    return out


def _messages(
    lay: Layout, kind: IntArray, sub: IntArray, s0: FloatArray, s1: FloatArray,
    values: dict[str, FloatArray],
) -> list[str]:
    """Each violation's message: its check's declared template
    (:attr:`pkmcheck.checks.Check.message`) filled with the stretch's ``values`` (each
    ``(n,)``), printed as :func:`fmt` prints them (``bound``: the limit as Python prints
    it; ``axis``, ``leg``, ``side``: its margin row ``sub``'s), then where the stretch
    lies on its motion (``s0``, ``s1``).

    Per check and per combination of :func:`fmt`'s forms of its numbers, one ``%``
    pattern fills every row's columns at once: no call per value.
    """
    n = kind.size
    out: list[str] = [""] * n
    axis_of = np.array([m.axis for m in lay.margins], dtype=object)
    # the leg of a per-leg row is its axis's number (rho3: the third leg of a spatial
    # mechanism); rows without a leg never print one
    leg_of = np.array([int(m.axis[-1]) if m.axis else 2 for m in lay.margins], dtype=object)
    for k in np.unique(kind).tolist():
        check = lay.checks[k]
        rows = indices(kind == k)
        parts, names = _pattern(check.message)
        side_of = np.array(
            ["" if check.sides is None or m.side is None else check.sides[m.side]
             for m in lay.margins], dtype=object)
        per_row = {"axis": axis_of, "leg": leg_of, "side": side_of}
        numbers = list(dict.fromkeys(f for f in names if f not in per_row and f != "bound"))
        # one bit per number of the template: which of fmt's forms it takes
        form = np.zeros(rows.size, dtype=np.int64)
        for bit, name in enumerate(numbers):
            form |= _wide(values[name][rows]).astype(np.int64) << bit
        for f in np.unique(form).tolist():
            mask = form == f
            sel = rows if mask.all() else rows[mask]
            specs: list[str] = []
            columns: list[list[Any]] = []
            for name in names:
                if name == "bound":
                    specs.append("%s")
                    columns.append(values["limit"][sel].tolist())
                elif name in per_row:
                    specs.append("%s")
                    columns.append(per_row[name][sub[sel]].tolist())
                else:
                    specs.append(_FORMS[(f >> numbers.index(name)) & 1])
                    columns.append(values[name][sel].tolist())
            pattern = "".join(p + s for p, s in zip(parts, [*specs, ""], strict=True)) + _WHERE
            columns += [s0[sel].tolist(), s1[sel].tolist()]
            texts = [pattern % row for row in zip(*columns, strict=True)]
            if sel.size == n:  # one check, one form: the messages in order
                return texts
            for r, text in zip(sel.tolist(), texts, strict=True):
                out[r] = text
    return out


def extent_of(paths: Paths) -> Extent | None:
    """Bounding box of every exact curve, program coordinates (:func:`to_program`)."""
    motions = paths.motions
    n = len(paths)
    if n == 0:
        return None
    off = motions.work_offset
    rot = motions.xy_rotation
    frames = stored_rows(off)
    if (rot is None or not rot.any()) and bool((frames == frames[0]).all()):
        # one frame, no rotation: program = machine − offset, and rounding is monotone,
        # so min(x − c) = min(x) − c exactly; chained motions' vertices are the starts
        # and the last end
        pts = (motions.start, motions.end[-1:]) if paths.chained else (motions.start, motions.end)
        lo = np.array([min(float(x[:, c].min()) for x in pts) for c in range(3)]) - off[0]
        hi = np.array([max(float(x[:, c].max()) for x in pts) for c in range(3)]) - off[0]
    else:
        a = machine_to_program(motions, None, motions.start)
        b = machine_to_program(motions, None, motions.end)
        lo = np.array([min(a[:, c].min(), b[:, c].min()) for c in range(3)])
        hi = np.array([max(a[:, c].max(), b[:, c].max()) for c in range(3)])
    arc = indices(paths.is_arc)
    if arc.size:
        sub = paths.curves(arc)
        # the same curves in program coordinates: C as a point, D, E_a, E_b as vectors
        off = motions.work_offset[arc]
        lin, ea, eb = (machine_to_program(motions, arc, x + off) for x in (sub.lin, sub.ea, sub.eb))
        prog = Curves(
            machine_to_program(motions, arc, sub.base),
            lin,
            ea,
            eb,
            sub.r0,
            sub.dr,
            sub.phi0,
            sub.sweep,
            sub.length,
            sub.is_arc,
            None if sub.c1 is None else machine_to_program(motions, arc, sub.c1),
            None if sub.c2 is None else machine_to_program(motions, arc, sub.c2),
            sub.spline,
            sub.weights,
        )
        rg = family_ranges(
            Family.of(prog, np.eye(3), np.zeros(3)),
            prog,
            None,
            np.zeros(arc.size),
            np.ones(arc.size),
            second=False,
        )
        lo = np.minimum(lo, rg.lo.min(axis=1))
        hi = np.maximum(hi, rg.hi.max(axis=1))
    return Extent(
        min=(float(lo[0]), float(lo[1]), float(lo[2])),
        max=(float(hi[0]), float(hi[1]), float(hi[2])),
    )

"""The report's violations (kind, where, worst value, limit, message) and the extent."""

from __future__ import annotations

from functools import lru_cache
from string import Formatter
from typing import Any

import numpy as np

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
    # Python lists, not numpy scalars, per violation (a report may hold tens of thousands)
    kinds, subs, s0s, s1s = rec.kind.tolist(), sub.tolist(), rec.s0.tolist(), rec.s1.tolist()
    worsts, limits = worst_a.tolist(), limit_a.tolist()
    what = _what(lay, rec.kind, sub, worsts, limits, feeds[rec.motion].tolist(),
                 max_feed.tolist())
    lines, globs = motions.line[glob].tolist(), (glob + first).tolist()
    froms, tos, mfs = p_from.tolist(), p_to.tolist(), max_feed.tolist()
    names = [names_of[k] for k in kinds]
    severity = [c.severity for c in lay.checks]
    axes = [lay.margins[j].axis for j in subs]
    return [
        _violation(
            {
                "kind": names[r],
                "severity": severity[kinds[r]],
                "line": lines[r],
                "motion": globs[r],
                "s": (s0s[r], s1s[r]),
                "from_": tuple(froms[r]),
                "to": tuple(tos[r]),
                "worst": worsts[r],
                "limit": limits[r],
                "axis": axes[r],
                "message": f"{what[r]} (s = {s0s[r]:.6f}..{s1s[r]:.6f} of the motion)",
                "max_feed": mfs[r] if names[r] == "joint_speed" else None,
            }
        )
        for r in range(len(kinds))
    ]


_VIOLATION_FIELDS = frozenset(Violation.model_fields)


def _violation(fields: dict[str, object]) -> Violation:
    """A :class:`Violation` from ``fields`` (every field, by name) without pydantic's
    per-object validation: every value is already of its declared type (Python ints and
    floats from ``tolist``, checked finite; kinds and axes taken from their literals), and
    validating tens of thousands of them one by one dominated a large report's cost. The
    result equals (``==``) and serializes like ``Violation(**fields)``."""
    v = object.__new__(Violation)
    object.__setattr__(v, "__dict__", fields)
    object.__setattr__(v, "__pydantic_fields_set__", set(_VIOLATION_FIELDS))
    object.__setattr__(v, "__pydantic_extra__", None)
    object.__setattr__(v, "__pydantic_private__", None)
    return v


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
def _pattern(template: str) -> tuple[str, tuple[str, ...]]:
    """A check's :meth:`str.format` template as a ``%`` pattern and the names of its
    fields, in order: ``%`` on a tuple of strings is the cheapest way to write hundreds of
    thousands of messages (a report of a large program leaving its zone has that many),
    cheaper than ``format`` with keywords by half."""
    parts: list[str] = []
    names: list[str] = []
    for literal, name, spec, conversion in Formatter().parse(template):
        parts.append(literal.replace("%", "%%"))
        if name is not None:
            if spec or conversion:
                raise ValueError(f"template {template!r}: a field is a bare name")
            parts.append("%s")
            names.append(name)
    return "".join(parts), tuple(names)


def _column(
    name: str,
    rows: list[int],
    subs: list[int],
    per_row: dict[str, list[Any]],
    values: dict[str, list[float]],
) -> list[object]:
    """The values of field ``name`` of a message template on violations ``rows``: per
    margin row (``axis``, ``leg``, ``side``), the limit as Python prints it (``bound``),
    or a number as :func:`fmt` prints it."""
    if name == "bound":
        limit = values["limit"]
        return [limit[r] for r in rows]
    if name in per_row:
        of = per_row[name]
        return [of[subs[r]] for r in rows]
    v = values[name]
    return [fmt(v[r]) for r in rows]


def _what(
    lay: Layout,
    kind: IntArray,
    sub: IntArray,
    worst: list[float],
    limit: list[float],
    feed: list[float],
    max_feed: list[float],
) -> list[str]:
    """The first clause of each violation's message: its check's declared template
    (:attr:`pkmcheck.checks.Check.message`) filled with the stretch's values, printed as
    :func:`fmt` prints them (``bound``: the limit as Python prints it)."""
    out = [""] * kind.size
    subs = sub.tolist()
    values = {"worst": worst, "limit": limit, "feed": feed, "max_feed": max_feed}
    axis_of = [m.axis for m in lay.margins]
    # the leg of a per-leg row is its axis's number (rho3: the third leg of a spatial
    # mechanism); rows without a leg never print one
    leg_of = [int(m.axis[-1]) if m.axis else 2 for m in lay.margins]
    for k, check in enumerate(lay.checks):
        rows: list[int] = indices(kind == k).tolist()
        if not rows:
            continue
        pattern, names = _pattern(check.message)
        side_of = [
            "" if check.sides is None or m.side is None else check.sides[m.side]
            for m in lay.margins
        ]
        per_row: dict[str, list[Any]] = {"axis": axis_of, "leg": leg_of, "side": side_of}
        columns = [_column(n, rows, subs, per_row, values) for n in names]
        texts = [pattern % row for row in zip(*columns, strict=True)]
        for r, text in zip(rows, texts, strict=True):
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

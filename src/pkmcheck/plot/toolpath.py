"""The picture of a validated program: the toolpath on the machine, in program coordinates.

Left: the machinable region at the program's work offset (the useful workspace mapped
to program coordinates, with its inscribed square), the λ field shaded underneath, the
toolpath (feeds solid, rapids dashed) and every violating stretch in red with its line
number (labels at least ``_LABEL_SPACING_PX`` apart: the nearer ones go unlabelled).
Right: the same path in joint space inside the useful-zone square. The legends sit under
the panels, outside the drawn region.

Large programs stay light: every motion is sampled only as finely as one pixel needs, the
samples are merged into one polyline per style (NaN-separated runs: one SVG element each,
never one per motion) and simplified to half a pixel before matplotlib sees them.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon, Rectangle

from pkmcheck.arrays import FloatArray, IntArray
from pkmcheck.curves import Curves, curves_from_motions
from pkmcheck.frames import ProgramFrame
from pkmcheck.gcode.motions import InterpretedProgram, MotionKind
from pkmcheck.mechanisms.parsed import Machine, machine_of
from pkmcheck.plot.zone import plain_text
from pkmcheck.report import Report
from pkmcheck.zone import useful_zone

LineStyle = Literal["-", "--"]

__all__ = [
    "MAX_DRAWN_VIOLATIONS",
    "figure_title",
    "label_stretch",
    "legend_below",
    "planar_program_figure",
    "sampled_path",
    "simplify_polyline",
    "styled_lines",
]


#: Figure size in inches and resolution: a panel is about PANEL_PX pixels wide.
_FIG_SIZE = (14.0, 6.6)
_DPI = 100
_PANEL_PX = 560.0
_MAX_SAMPLES_PER_ARC = 256
_MAX_LABELS = 40
#: Least distance between two line labels of the toolpath panel, pixels.
_LABEL_SPACING_PX = 40.0
#: Violating stretches drawn (each one a group in the SVG); past it the title says how
#: many more there are. With the vertex cap below, an SVG stays under a few MB.
MAX_DRAWN_VIOLATIONS = 1000
#: Most vertices of one drawn polyline: simplification coarsens until it holds.
_MAX_VERTICES = 50_000
#: How far a drawn path may be from the motions it draws, pixels: half a pixel.
_DRAWN_PX = 0.5


def legend_below(ax: Axes, gid: str) -> None:
    """The legend of ``ax`` under its axes, outside the drawn region, with the SVG id
    ``gid``: it never covers the path."""
    legend = ax.legend(
        loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=7, frameon=False
    )
    legend.set_gid(gid)


def _bounded(xy: FloatArray, tolerance_px: float) -> tuple[FloatArray, float]:
    """``simplify_polyline`` at ``tolerance_px``; over ``_MAX_VERTICES``, with the
    segments that retrace others dropped, at the same tolerance; then coarser until at
    most ``_MAX_VERTICES``. The polyline, and the tolerance it is drawn within, px (each
    coarser pass adds its tolerance to the ones before)."""
    out = simplify_polyline(xy, tolerance_px)
    if out.shape[0] > _MAX_VERTICES:
        out = simplify_polyline(xy, tolerance_px, retraced=True)
    within = tolerance_px
    while out.shape[0] > _MAX_VERTICES:
        tolerance_px *= 2.0
        within += tolerance_px
        out = simplify_polyline(out, tolerance_px, retraced=True)
    return out, within


def _drawn_path(xy: FloatArray, mm_per_px: float, label: str) -> tuple[FloatArray, str]:
    """The polyline ``xy`` (N, 2), mm, as it is drawn at ``mm_per_px`` (:func:`_bounded`
    at half a pixel), and its legend entry: ``label``, and past half a pixel how far from
    the motions the drawn path may be (a path too dense to draw within half a pixel under
    the vertex cap is coarsened, and says so)."""
    scaled, within = _bounded(xy / mm_per_px, _DRAWN_PX)
    if within > _DRAWN_PX:
        label = f"{label} (drawn within {within:g} px)"
    return scaled * mm_per_px, label


def simplify_polyline(
    xy: FloatArray, tolerance: float, *, retraced: bool = False
) -> FloatArray:
    """Drop the vertices a viewer cannot see, keeping the polyline within ``tolerance``.

    NaN rows separate runs and are kept. Vectorized passes, each bounded so that the
    result stays within ``tolerance`` of every original vertex:

    1. consecutive vertices in the same square cell of side ``tolerance / 4`` collapse to
       the first (moves the polyline by at most the cell's diagonal, 0.36·tolerance);
       with ``retraced``, cells of side ``tolerance / 7.5`` (0.19·tolerance);
    2. with ``retraced`` only, a segment whose two ends are in the cells of an earlier
       segment's two ends (in either order) is dropped, the polyline broken there by a
       NaN row: it lies within the cell's diagonal of that segment everywhere (the
       distance between two segments taken at the same fraction is convex, so largest at
       the ends), 0.19·tolerance more. A zig-zag of a million passes a fraction of a
       pixel apart is then drawn as the few hundred segments a viewer can tell apart,
       where a coarser tolerance would draw another shape;
    3. six times, every other vertex whose distance to the chord of its neighbours is
       below ``tolerance / 10`` is removed (alternating keeps neighbours from going
       together; removing a vertex moves the polyline by less than that distance), so
       these passes add at most 0.6·tolerance.

    Parameters
    ----------
    xy : (N, 2)
        Vertices in display units (pixels), NaN rows as separators.
    tolerance
        Half a pixel, typically.
    retraced
        Drop the segments that retrace earlier ones (step 2).

    Returns
    -------
    (M, 2) ndarray
        At most N rows; with ``retraced``, plus at most one NaN row per segment dropped
        (in practice far fewer: segments dropped one after another share one).
    """
    if xy.shape[0] < 3:
        return xy
    breaks = np.isnan(xy[:, 0])
    cell = tolerance / (7.5 if retraced else 4.0)
    cells = np.floor(np.nan_to_num(xy) / cell).astype(np.int64)
    same = np.zeros(xy.shape[0], dtype=bool)
    same[1:] = (cells[1:] == cells[:-1]).all(axis=1) & ~breaks[1:] & ~breaks[:-1]
    # keep the last vertex of a run even when it shares the cell of the previous one
    last = np.zeros(xy.shape[0], dtype=bool)
    last[-1] = True
    last[:-1] = breaks[1:]
    kept = ~same | last
    pts = xy[kept]
    if retraced:
        pts = _drop_repeated_segments(pts, cells[kept], breaks[kept])
    step = tolerance / 10.0
    for parity in (0, 1, 0, 1, 0, 1):
        if pts.shape[0] < 3:
            break
        a, b, c = pts[:-2], pts[1:-1], pts[2:]
        chord = c - a
        length = np.hypot(chord[:, 0], chord[:, 1])
        cross = np.abs(chord[:, 0] * (b[:, 1] - a[:, 1]) - chord[:, 1] * (b[:, 0] - a[:, 0]))
        with np.errstate(divide="ignore", invalid="ignore"):
            dist = np.where(length > 0, cross / length, np.hypot(*(b - a).T))
            # a vertex is only dropped when it lies between its neighbours along the chord
            along = np.einsum("ij,ij->i", b - a, chord) / (length * length)
        drop = (dist < step) & (along > 0) & (along < 1)
        drop &= ~np.isnan(a[:, 0]) & ~np.isnan(b[:, 0]) & ~np.isnan(c[:, 0])
        drop &= (np.arange(drop.size) % 2) == parity
        keep = np.ones(pts.shape[0], dtype=bool)
        keep[1:-1] = ~drop
        pts = pts[keep]
    return pts


def _drop_repeated_segments(pts: FloatArray, cells: IntArray,
                             breaks: npt.NDArray[np.bool_]) -> FloatArray:
    """``pts`` (N, 2) without the segments whose ends are in the cells (N, 2) of an
    earlier segment's ends, in either order; NaN rows where the polyline is broken.
    ``breaks`` (N,) marks the NaN rows of ``pts``."""
    n = pts.shape[0]
    if n < 3:
        return pts
    # the segments between two vertices (not touching a NaN row), by their ends' cells
    segment = np.flatnonzero(~breaks[:-1] & ~breaks[1:])
    a, b = cells[segment], cells[segment + 1]
    swap = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
    lo = np.where(swap[:, None], b, a)
    hi = np.where(swap[:, None], a, b)
    # np.lexsort is stable: among equal keys the earliest segment comes first
    order = np.lexsort((hi[:, 1], hi[:, 0], lo[:, 1], lo[:, 0]))
    lo, hi = lo[order], hi[order]
    first = np.ones(order.size, dtype=bool)
    first[1:] = (lo[1:] != lo[:-1]).any(axis=1) | (hi[1:] != hi[:-1]).any(axis=1)
    if first.all():
        return pts
    keep_segment = np.zeros(n - 1, dtype=bool)
    keep_segment[segment[order[first]]] = True
    # the vertices a kept segment touches, in order; a NaN row between two of them that
    # no kept segment joins (the original separators among them)
    vertex = np.zeros(n, dtype=bool)
    vertex[:-1] |= keep_segment
    vertex[1:] |= keep_segment
    # a run of one vertex has no segment to drop: it stays as it was
    alone = ~breaks
    alone[:-1] &= breaks[1:]
    alone[1:] &= breaks[:-1]
    vertex |= alone
    rows = np.flatnonzero(vertex)
    joined = (np.diff(rows) == 1) & keep_segment[rows[:-1]]
    gap = np.zeros(rows.size, dtype=np.int64)
    gap[:-1] = ~joined
    out = np.repeat(pts[rows], 1 + gap, axis=0)
    out[(np.cumsum(1 + gap) - 1)[gap == 1]] = np.nan
    return out


def sampled_path(curves: Curves, idx: IntArray, mm_per_px: float) -> FloatArray:
    """The path of motions ``idx`` as one polyline (machine XYZ), NaN rows between runs.

    Consecutive motions share their end points, so a line adds only its end point (and
    its start where a run of consecutive motions begins); an arc adds one point per pixel
    of arc, capped.
    """
    n = np.ones(idx.size, dtype=np.int64)
    arc = curves.is_arc[idx]
    span = np.abs(curves.sweep[idx]) * np.maximum(curves.r0[idx], curves.r0[idx] + curves.dr[idx])
    if curves.spline is not None:  # a spline: one point per pixel of its length
        span = np.where(curves.spline[idx], curves.length[idx], span)
    n[arc] = np.clip(np.ceil(span[arc] / mm_per_px), 4, _MAX_SAMPLES_PER_ARC).astype(np.int64)
    run_start = np.ones(idx.size, dtype=bool)
    run_start[1:] = np.diff(idx) > 1
    counts = n + run_start
    owner = np.repeat(idx, counts)
    first = np.cumsum(counts) - counts
    k = np.arange(owner.size) - np.repeat(first, counts)
    # a run's first motion starts at s = 0; the others at s = 1/n (their start is the
    # previous motion's end, already in the polyline)
    s = (k + np.repeat(~run_start, counts)) / np.repeat(n, counts)
    points = curves.points(owner, s.astype(np.float64))
    return np.insert(points, first[run_start][1:], np.nan, axis=0)


def _subdivide(xy: FloatArray, step: float) -> FloatArray:
    """Insert points so that no segment is longer than ``step``; NaN separators kept."""
    if xy.shape[0] < 2:
        return xy
    seg = np.diff(xy, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    finite = np.isfinite(length)
    m = np.where(finite, np.clip(np.ceil(np.nan_to_num(length) / step), 1, 64), 1)
    m = m.astype(np.int64)
    first = np.cumsum(m) - m
    t = (np.arange(int(m.sum())) - np.repeat(first, m)) / np.repeat(m, m)
    start = np.repeat(xy[:-1], m, axis=0)
    out = start + np.where(
        np.repeat(finite, m)[:, None], t[:, None] * np.repeat(seg, m, axis=0), 0.0
    )
    return np.concatenate([out, xy[-1:]])


def _draw_region(
    ax: Axes, machine: Machine, frame: ProgramFrame, bbox: tuple[FloatArray, FloatArray]
) -> None:
    zone = useful_zone(machine.description)
    kin = machine.mechanism
    lo, hi = bbox
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 220), np.linspace(lo[1], hi[1], 220))
    prog = np.stack([gx.ravel(), gy.ravel()], axis=1)
    post = kin.postures(frame.program_xy_to_table(machine, prog))
    (lo1, hi1), (lo2, hi2) = machine.limits[:2].tolist()
    j = post.joints
    inside = (
        post.reachable & (j[:, 0] >= lo1) & (j[:, 0] <= hi1) & (j[:, 1] >= lo2) & (j[:, 1] <= hi2)
    )
    lam = post.amplification_factors
    with np.errstate(divide="ignore", invalid="ignore"):
        distortion = np.maximum(lam[:, 1], 1.0 / lam[:, 0])
    field = np.where(inside, distortion, np.nan).reshape(gx.shape)
    image = ax.imshow(
        field,
        origin="lower",
        extent=(lo[0], hi[0], lo[1], hi[1]),
        cmap="Blues",
        vmin=1.0,
        vmax=max(3.0, 1.0 / machine.lambda_bounds[0], machine.lambda_bounds[1]),
        alpha=0.55,
        interpolation="nearest",
        zorder=0,
    )
    colorbar = ax.figure.colorbar(image, ax=ax, fraction=0.04, pad=0.02)
    colorbar.set_label("max(λ2, 1/λ1)")
    boundary = frame.table_to_program_xy(machine, zone.boundary)
    ax.plot(
        boundary[:, 0],
        boundary[:, 1],
        color="#1f5fa8",
        linewidth=1.4,
        label="machinable region",
        zorder=1,
    )
    sq = zone.inscribed_square
    (x0, y0), (x1, y1) = sq.lower, sq.upper
    # a square of the base frame; rotated in program coordinates under G10 L2 R
    corners = frame.table_to_program_xy(machine, np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
    ax.add_patch(
        Polygon(
            corners,
            closed=True,
            fill=False,
            edgecolor="#1f5fa8",
            linestyle=":",
            linewidth=1.2,
            label="inscribed square",
            zorder=1,
        )
    )


def _bbox(*arrays: FloatArray) -> tuple[FloatArray, FloatArray]:
    stacked = np.concatenate([a[np.isfinite(a).all(axis=1)] for a in arrays if a.size])
    lo, hi = stacked.min(axis=0), stacked.max(axis=0)
    centre = (lo + hi) / 2
    half = 0.55 * float(max(np.max(hi - lo), 1.0))
    return centre - half, centre + half


def styled_lines(
    ax: Axes,
    xy: FloatArray,
    mm_per_px: float,
    color: str,
    linestyle: LineStyle,
    linewidth: float,
    label: str,
    *,
    simplified: bool = False,
) -> None:
    """The polyline ``xy`` (N, 2), mm, NaN rows between runs, on ``ax`` at ``mm_per_px``,
    simplified (:func:`simplify_polyline`) unless it already is (``simplified``: a
    second pass would move it by up to a second tolerance)."""
    if xy.shape[0] == 0:
        return
    px = xy
    if not simplified:
        px, label = _drawn_path(xy, mm_per_px, label)
    ax.add_line(
        Line2D(
            px[:, 0],
            px[:, 1],
            color=color,
            linestyle=linestyle,
            linewidth=linewidth,
            label=label,
            zorder=2,
        )
    )


def label_stretch(ax: Axes, labels: list[FloatArray], mid: FloatArray, text: str, color: str,
                  mm_per_px: float, gid: str) -> None:
    """Label a violating stretch at ``mid`` (2,) unless one of ``labels`` (the points
    labelled so far, mm, appended to) is nearer than ``_LABEL_SPACING_PX``: labels do not
    pile up, the nearer ones go unlabelled (a page shows the chosen stretch's line itself),
    and there are at most ``_MAX_LABELS``."""
    if len(labels) >= _MAX_LABELS or any(
        float(np.hypot(*(mid - other))) < _LABEL_SPACING_PX * mm_per_px for other in labels
    ):
        return
    annotation = ax.annotate(text, (float(mid[0]), float(mid[1])), color=color, fontsize=8,
                             fontweight="bold", xytext=(4, 4), textcoords="offset points",
                             zorder=4)
    annotation.set_gid(gid)
    labels.append(mid)


def figure_title(report: Report) -> tuple[str, str]:
    """The validation picture's title and its colour: the verdict, the motions, the
    machine, and how many violations are drawn when not all are."""
    summary = report.summary
    if report.verdict == "no_motion":
        verdict = "NO MOTION: nothing was checked"
    elif report.ok:
        verdict = "VALID"
        if summary.warnings:
            verdict += f", {summary.warnings} warning{'s' if summary.warnings != 1 else ''}"
    else:
        verdict = (
            f"INVALID: {summary.errors} error{'s' if summary.errors != 1 else ''},"
            f" {summary.warnings} warning{'s' if summary.warnings != 1 else ''}"
        )
    hidden = len(report.violations) - MAX_DRAWN_VIOLATIONS
    more = f" (the first {MAX_DRAWN_VIOLATIONS} violations drawn)" if hidden > 0 else ""
    # neutral grey without motions: nothing was proven, nothing failed
    color = {"valid": "#1a7f37", "not_valid": "#b42318"}.get(report.verdict, "#57606a")
    name = plain_text(report.machine.name)
    return f"{verdict} — {report.program.motions} motions on {name}{more}", color


def planar_program_figure(report: Report, program: InterpretedProgram,
                          machine: Machine | None = None) -> Figure:
    """The validation picture of ``program`` as ``report`` judged it.

    Parameters
    ----------
    report
        The report of :func:`pkmcheck.validate.validate_program`; its ``machine`` is the
        resolved machine (joint limits and table origin filled in).
    program
        The interpreted program the report is about.
    machine
        The machine parsed from ``report.machine`` (:class:`~pkmcheck.mechanisms.parsed.Machine`),
        when the caller holds it; else parsed here.
    """
    described = report.machine
    parsed = machine if machine is not None else machine_of(described)
    motions = program.motions
    zone = useful_zone(described)
    kin = parsed.mechanism
    # one frame for the whole picture: the one the program starts in
    frame = (
        ProgramFrame.of_motion(motions, 0)
        if len(motions)
        else ProgramFrame(np.asarray(described.offset("G54"), dtype=np.float64))
    )
    fig = Figure(figsize=_FIG_SIZE, dpi=_DPI, layout="constrained")
    ax, jx = fig.subplots(1, 2, width_ratios=[1.25, 1.0])

    region = frame.table_to_program_xy(parsed, zone.boundary)
    curves = curves_from_motions(motions)
    if len(motions):
        ends = frame.to_program_xy(np.concatenate([motions.start[:1], motions.end]))
        bbox = _bbox(region, ends)
    else:
        bbox = _bbox(region)
    mm_per_px = float(np.max(bbox[1] - bbox[0])) / _PANEL_PX
    _draw_region(ax, parsed, frame, bbox)

    # Joint-space panel frame: the zone square and the joint limits.
    (lo1, hi1), (lo2, hi2) = parsed.limits[:2].tolist()
    jx.add_patch(
        Rectangle(
            (lo1, lo2),
            hi1 - lo1,
            hi2 - lo2,
            fill=True,
            facecolor="#e8f0fa",
            edgecolor="#1f5fa8",
            linewidth=1.4,
            label="useful zone",
        )
    )

    joint_pts: list[FloatArray] = []
    rapid = np.asarray(motions.kind == MotionKind.RAPID)
    all_idx = np.arange(len(motions), dtype=np.int64)
    styles: tuple[tuple[npt.NDArray[np.bool_], LineStyle, str, float], ...] = (
        (~rapid, "-", "feed", 0.9),
        (rapid, "--", "rapid", 0.7),
    )
    for mask, style, label, width in styles:
        idx = all_idx[mask]
        if idx.size == 0:
            continue
        prog_xy = frame.to_program_xy(sampled_path(curves, idx, mm_per_px))
        prog_xy, drawn_label = _drawn_path(prog_xy, mm_per_px, label)
        styled_lines(ax, prog_xy, mm_per_px, "#222222", style, width, drawn_label,
                     simplified=True)
        # A straight move is curved in joint space: subdivide what simplification merged.
        dense = _subdivide(prog_xy, 8.0 * mm_per_px)
        joints, _ = kin.inverse_kinematics(frame.program_xy_to_table(parsed, dense))
        joint_pts.append(joints)
        j_mm_per_px = max(hi1 - lo1, hi2 - lo2) * 1.3 / _PANEL_PX
        styled_lines(jx, joints, j_mm_per_px, "#222222", style, width, label)

    # Violating stretches, in red, labelled with their line numbers.
    # Each stretch carries an SVG id (``violation-K`` in the toolpath panel,
    # ``violation-K-joint`` in joint space) so that a page can highlight it.
    labels: list[FloatArray] = []
    for k, v in enumerate(report.violations[:MAX_DRAWN_VIOLATIONS]):
        red = "#d62728" if v.severity == "error" else "#ff9f1c"
        s = np.linspace(v.s[0], v.s[1], 48)
        m = np.full(s.shape, v.motion, dtype=np.int64)
        xyz = curves.points(m, s)
        prog_xy = frame.to_program_xy(xyz)
        (line,) = ax.plot(prog_xy[:, 0], prog_xy[:, 1], color=red, linewidth=2.6, zorder=3)
        line.set_gid(f"violation-{k}")
        joints, _ = kin.inverse_kinematics(frame.program_xy_to_table(parsed, prog_xy))
        (jline,) = jx.plot(joints[:, 0], joints[:, 1], color=red, linewidth=2.6, zorder=3)
        jline.set_gid(f"violation-{k}-joint")
        label_stretch(ax, labels, prog_xy[len(s) // 2], f"L{v.line}", red, mm_per_px,
                      f"violation-{k}-label")
    ax.plot([], [], color="#d62728", linewidth=2.6, label="violation (error)")
    if any(v.severity == "warning" for v in report.violations):
        ax.plot([], [], color="#ff9f1c", linewidth=2.6, label="violation (warning)")

    ax.set_xlim(bbox[0][0], bbox[1][0])
    ax.set_ylim(bbox[0][1], bbox[1][1])
    ax.set_aspect("equal")
    ax.set_xlabel("X (mm, program)")
    ax.set_ylabel("Y (mm, program)")
    ax.set_title("toolpath on the machinable region")
    ax.patch.set_gid("toolpath-area")
    legend_below(ax, "legend-toolpath")

    finite = [j[np.isfinite(j).all(axis=1)] for j in joint_pts]
    jlo, jhi = np.array([lo1, lo2]), np.array([hi1, hi2])
    if any(f.size for f in finite):
        allj = np.concatenate([f for f in finite if f.size])
        jlo, jhi = np.minimum(jlo, allj.min(axis=0)), np.maximum(jhi, allj.max(axis=0))
    pad = 0.08 * float(np.max(jhi - jlo))
    jx.set_xlim(jlo[0] - pad, jhi[0] + pad)
    jx.set_ylim(jlo[1] - pad, jhi[1] + pad)
    jx.set_aspect("equal")
    jx.set_xlabel("ρ1 (mm)")
    jx.set_ylabel("ρ2 (mm)")
    jx.set_title("joint space")
    jx.patch.set_gid("joint-area")
    legend_below(jx, "legend-joint")

    text, color = figure_title(report)
    fig.suptitle(text, color=color, fontweight="bold")
    return fig

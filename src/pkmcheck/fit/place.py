"""Placement: the G54 work offset (and optionally rotation) at which a program runs.

A program that fails at the offset it was sent with often runs elsewhere on the table.
:func:`fit_program` searches the XY part of the G54 work offset (Z stays as given) that
makes the program valid under every check of :func:`pkmcheck.validate.validate_program`
and, among those, maximizes the **XY margin**: the smallest distance of ρ_1, ρ_2 to their
limits over the whole path. With ``rotate`` it also searches the rotation about Z of the
coordinate system (LinuxCNC's ``G10 L2 P1 R``).

How
---
The motions are the interpreter's: the program is interpreted at the given offset and,
unless it is plain (:func:`_weights_of_plain` then says which points move), at a probe
offset, and each motion end is classified as
moving with the G54 offset or not (the initial position, G53 moves, G28/G30 stored
positions stay where the machine puts them; the lines joining such a point to the part
stretch). The whole path is sampled
(every 0.5 mm, arcs as arcs) and :func:`pkmcheck.fit.search.search` finds the set of valid
shifts (the useful workspace eroded by the path's footprint, the stretched lines by ray
tables from their fixed ends) and its best point. The motions at the chosen offset
(rounded to 1 µm, what a machinist types) are those at the given offset with the moving
points moved, which the probe confirms (the motions at the probe offset must be exactly
that; a program whose motions depend otherwise on its offset is interpreted again at the
chosen one), and the certified validator gives the report: ``fits`` is true only when
that report is ``ok``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict

from pkmcheck.arrays import FloatArray
from pkmcheck.bounds import DEFAULT_MAX_LINES, DEFAULT_MAX_MOTIONS
from pkmcheck.curves import curves_from_motions
from pkmcheck.fit.grid import TableModel
from pkmcheck.fit.reason import xy_margin
from pkmcheck.fit.region import region_polygon
from pkmcheck.fit.search import Samples, SearchResult, model_lipschitz, score, search
from pkmcheck.fit.spatial import refuse_options, spatial_fit, spatial_reason
from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import InterpretedProgram, MotionKind, Motions
from pkmcheck.gcode.program import SubroutineDirs
from pkmcheck.gcode.tools import ToolTable
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.kinematics.morphologies import morphology
from pkmcheck.offsets import machine_for_request
from pkmcheck.report import Report
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine

__all__ = [
    "NEAREST_MARGIN_MM",
    "FitRegion",
    "FitResult",
    "Placement",
    "fit_placement",
    "fit_program",
    "gcode_line",
    "xy_margin",
]


#: Probe shift of the G54 offset (mm): exact in binary, so that moving points move by it
#: exactly and fixed points by exactly zero.
_PROBE = (512.0, 256.0)
#: Sample spacing along the path, mm (the fine lattice's spacing).
_DS = 0.5
#: At most this many samples (a longer path is sampled more coarsely).
_MAX_SAMPLES = 1_500_000
#: Rotations tried first with ``rotate`` (degrees), then refined around the best.
_ANGLE_STEP = 15.0


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FitRegion(_Model):
    """The set of valid G54 XY offsets: outer boundary ``polygon`` (mm, machine
    coordinates, closed: first point repeated last) and its area (holes removed), mm²."""

    polygon: list[tuple[float, float]]
    area_mm2: float


class FitResult(_Model):
    """The answer of ``pkmcheck fit`` and ``POST /v1/fit``.

    ``offset``: the G54 work offset (machine coordinates, mm) found, or the least bad one
    when nothing fits (``None`` only for a program without motion); ``rotation_deg``: the
    rotation about Z (G10 L2 R), degrees; ``margin_mm``: the XY margin of ``report`` (the
    smallest distance of ρ_1, ρ_2 to their limits, negative when violated); ``region``: the
    valid offsets at that rotation (``None`` when nothing fits); ``gcode``: the line that
    sets the offset, in the program's units (:func:`gcode_line`); ``reason``: why nothing
    fits, else ``None``; ``report``: the certified validation at ``offset``; ``shift``: the
    XY move from the offset searched from, mm; ``nearest``: the placement is the nearest
    one with the margin asked for rather than the largest margin's. On a spatial machine
    (:mod:`pkmcheck.fit.spatial`) the offset's Z is searched too: ``margin_mm`` is of
    ρ_1, ρ_2, ρ_3, ``shift`` the XYZ move, ``region`` ``None`` (no planar region) and
    ``rotation_deg`` 0.
    """

    fits: bool
    offset: tuple[float, float, float] | None
    rotation_deg: float
    margin_mm: float | None
    region: FitRegion | None
    gcode: str | None
    reason: str | None
    report: Report
    shift: tuple[float, float] | tuple[float, float, float] | None = None
    nearest: bool = False

    def to_json(self, *, indent: int | None = None) -> str:
        """The result as JSON text (the report with its field names ``from``, ``lambda``)."""
        return self.model_dump_json(by_alias=True, indent=indent)


#: What may make a point not move with the G54 offset, or move otherwise than by it:
#: machine coordinates (G53), stored positions (G28, G30), the other coordinate systems
#: (G55-G59.3), offsets the program sets (G10, G52, G92), incremental moves from the
#: fixed initial position (G91), saved modal state (M70-M73), block delete ("/", which
#: may skip the first X or Y word), and anything computed (parameters, expressions,
#: O-words), which may read the offsets themselves. LinuxCNC reads a word with spaces
#: inside it and leading zeros ("G 053"): spaces are removed before the search and zeros
#: allowed.
_MAY_NOT_TRANSLATE = re.compile(
    rb"G0*(?:53|28|30|10|52|92|91|5[5-9])(?![0-9])|M0*7[0-3](?![0-9])|[#\[O(/]",
    re.IGNORECASE,
)
#: A comment: parenthesised on one line, or from a semicolon to the end of the line.
_COMMENT = re.compile(rb"\([^()\n]*\)|;[^\n]*")


def _plain_code(source: str | bytes) -> bytes | None:
    """The program's text without comments and blanks (lines kept), when nothing in it
    may make a point move otherwise than with the G54 offset (:data:`_MAY_NOT_TRANSLATE`);
    else ``None``. Conservative: a ``None`` only costs a second interpretation."""
    data = source.encode("utf-8", "surrogatepass") if isinstance(source, str) else source
    code = _COMMENT.sub(b"", data).translate(None, b" \t\r")
    return None if _MAY_NOT_TRANSLATE.search(code) else code


def _weights_of_plain(code: bytes, motions: Motions) -> tuple[FloatArray, FloatArray,
                                                                FloatArray] | None:
    """:func:`_weights` of a plain program (:func:`_plain_code`) without a probe, or
    ``None`` where it takes one.

    In absolute coordinates an axis follows the offset once the program has named it: a
    motion ends at a moving point from the line where both X and Y have been named, and
    before it at the initial position (which stays), unless it moved one axis only (it
    then moves otherwise than by the shift: the probe decides). Each start is the
    previous end, the first the initial position. The tests hold it to the probe on
    every program of the corpus.
    """
    n = len(motions)
    named = [m.start() if (m := re.search(axis, code)) else -1 for axis in (rb"[Xx]", rb"[Yy]")]
    if min(named) < 0:
        return None  # an axis never named: its points all stay
    both = code.count(b"\n", 0, max(named)) + 1  # the line where both are named
    we = np.ones(n)
    before = motions.line < both
    if before.any():
        if not np.array_equal(motions.end[before, :2],
                              np.broadcast_to(motions.start[0, :2], (int(before.sum()), 2))):
            return None
        we[before] = 0.0
    ws = np.empty(n)
    ws[0] = 0.0
    ws[1:] = we[:-1]
    if not np.array_equal(motions.start[1:, :2], motions.end[:-1, :2]):
        return None  # a gap: the probe measures it
    return ws, we, np.ones(n)


def _weights(a: Motions, b: Motions) -> tuple[FloatArray, FloatArray, FloatArray]:
    """How far each motion's start, end and frame (work offset) move per unit of G54
    shift (0 or 1), from the motions at the base offset ``a`` and at the probe ``b``."""
    probe = np.asarray(_PROBE)

    def w(pa: FloatArray, pb: FloatArray) -> FloatArray:
        ratio = (pb[:, :2] - pa[:, :2]) / probe
        fixed = np.all(np.abs(ratio) < 1e-9, axis=1)
        return np.where(fixed, 0.0, 1.0)

    return w(a.start, b.start), w(a.end, b.end), w(a.work_offset, b.work_offset)


def _probed_weights(
    program: InterpretedProgram, probed: InterpretedProgram
) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
    """The weights of :func:`_weights` from the program at the base offset and at the
    probe, and whether its motions at any offset are those at the base with the moving
    points moved (``affine``; otherwise it is interpreted again at the chosen offset)."""
    mo = program.motions
    if len(probed.motions) != len(mo):
        ones = np.ones(len(mo))  # the program branches on its offset: all move
        return ones, ones, ones, False
    ws, we, wo = _weights(mo, probed.motions)
    # the motions at the probe are those at the base with the moving points moved
    predicted = _shifted(program, ws, we, wo, np.asarray(_PROBE)).motions
    affine = all(
        np.allclose(getattr(predicted, k), getattr(probed.motions, k), rtol=0.0,
                    atol=1e-9, equal_nan=True)
        for k in ("start", "end", "center", "work_offset")
    )
    return ws, we, wo, affine


def _samples(motions: Motions, ws: FloatArray, we: FloatArray) -> Samples:
    """The path sampled every :data:`_DS` mm or less (arcs at least 64 per turn)."""
    curves = curves_from_motions(motions)
    total = float(curves.length.sum())
    ds = max(_DS, total / _MAX_SAMPLES)
    n = np.ceil(curves.length / ds).astype(np.int64)
    n = np.maximum(n, np.ceil(np.abs(curves.sweep) * (32.0 / math.pi)).astype(np.int64))
    n = np.maximum(n, 1)
    # s = j / n for j < n; the end (s = 1) only where the next motion does not start there
    gap = np.ones(len(motions), dtype=bool)
    gap[:-1] = np.any(motions.end[:-1] != motions.start[1:], axis=1)
    count = n + gap
    m = np.repeat(np.arange(len(motions)), count)
    first = np.cumsum(count) - count
    j = np.arange(m.size) - np.repeat(first, count)
    s = j / n[m].astype(np.float64)
    a = curves.points(m, s)[:, :2]
    hinge = (ws[m] != we[m]) & (motions.kind[m] != MotionKind.ARC)
    w = np.where(hinge, ws[m] + (we[m] - ws[m]) * s, we[m])
    fixed_end = np.where((ws[m] == 0.0)[:, None], motions.start[m, :2], motions.end[m, :2])
    f = np.where(hinge[:, None], fixed_end, np.nan)
    return Samples(a, w, f)


def _rotated(motions: Motions, ws: FloatArray, we: FloatArray, wo: FloatArray,
             pivot: FloatArray, degrees: float) -> Motions:
    """The motions with the moving points turned by ``degrees`` about ``pivot`` (machine
    XY, the part zero): the G54 system rotated as G10 L2 R does."""
    if degrees == 0.0:
        return motions
    th = math.radians(degrees)
    c, s = math.cos(th), math.sin(th)

    def turn(p: FloatArray, moving: FloatArray) -> FloatArray:
        out = p.copy()
        d = p[:, :2] - pivot
        rot = np.stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]], axis=1) + pivot
        out[:, :2] = np.where(moving[:, None] > 0.0, rot, p[:, :2])
        return out

    rotation = np.where(wo > 0.0, degrees, 0.0)
    return Motions(
        kind=motions.kind,
        start=turn(motions.start, ws),
        end=turn(motions.end, we),
        center=turn(motions.center, we),
        plane=motions.plane,
        direction=motions.direction,
        turns=motions.turns,
        feed=motions.feed,
        inverse_time=motions.inverse_time,
        work_offset=motions.work_offset,
        line=motions.line,
        xy_rotation=rotation,
        control=None if motions.control is None else turn(motions.control, we),
        weights=motions.weights,
        path=motions.path,
        path_modes=motions.path_modes,
        dwell=motions.dwell,
        segment_flush=motions.segment_flush,
        final_dwell=motions.final_dwell,
    )


def _shifted(program: InterpretedProgram, ws: FloatArray, we: FloatArray, wo: FloatArray,
             delta: FloatArray) -> InterpretedProgram:
    """The program with its moving points and frames moved by ``delta`` (XY, mm)."""
    mo = program.motions
    d3 = np.array([delta[0], delta[1], 0.0])
    moved = Motions(
        kind=mo.kind,
        start=mo.start + ws[:, None] * d3,
        end=mo.end + we[:, None] * d3,
        center=mo.center + we[:, None] * d3,
        plane=mo.plane,
        direction=mo.direction,
        turns=mo.turns,
        feed=mo.feed,
        inverse_time=mo.inverse_time,
        work_offset=mo.work_offset + wo[:, None] * d3,
        line=mo.line,
        xy_rotation=mo.xy_rotation,
        control=None if mo.control is None else mo.control + we[:, None] * d3,
        weights=mo.weights,
        path=mo.path,
        path_modes=mo.path_modes,
        dwell=mo.dwell,
        segment_flush=mo.segment_flush,
        final_dwell=mo.final_dwell,
    )
    return InterpretedProgram(moved, program.notices, program.lines, program.units)


#: Per program units: mm per unit, the G-code word that sets them, decimals typed.
_UNITS = {"mm": (1.0, "G21", 3), "inch": (25.4, "G20", 4)}


def _typed(xy: FloatArray, units: str) -> FloatArray:
    """Machine XY (mm; XYZ on a spatial machine) rounded to what a machinist types in the
    program's units: 1 µm in mm, 0.0001 in in inches (so that the certified offset is the
    typed one)."""
    scale, _, digits = _UNITS.get(units, _UNITS["mm"])
    out: FloatArray = np.round(xy / scale, digits) * scale
    return out


def gcode_line(offset: Sequence[float], degrees: float, units: str = "mm") -> str:
    """The MDI line that sets the G54 offset: ``G21 G10 L2 P1 X… Y…`` in the program's
    units (``G20`` and inches for an inch program: LinuxCNC reads G10 in the units in
    force, so the line sets them first).

    Z is written only when it is not zero: the search moves XY alone, and ``Z0`` would
    wipe out the Z the machinist touched off.
    """
    scale, word, digits = _UNITS.get(units, _UNITS["mm"])
    x, y, z = (0.0 if abs(v) < 5e-4 else v / scale for v in offset)
    line = f"{word} G10 L2 P1 X{x:.{digits}f} Y{y:.{digits}f}"
    if z != 0.0:
        line += f" Z{z:.{digits}f}"
    return line + (f" R{degrees:.3f}" if degrees else "")


def _can_rotate(program: InterpretedProgram, we: FloatArray) -> bool:
    """Rotating needs a program in an unrotated system and no G18/G19 arc that moves."""
    mo = program.motions
    if mo.xy_rotation is not None:
        return False
    arcs = (mo.kind == MotionKind.ARC) & (mo.plane != 0) & (we > 0.0)
    return not bool(arcs.any())


def _best_rotation(model: TableModel, program: InterpretedProgram, ws: FloatArray,
                   we: FloatArray, wo: FloatArray,
                   pivot: FloatArray) -> tuple[float, SearchResult]:
    """The rotation (degrees, in (−180, 180]) whose best placement has the largest margin.

    Rotations are ranked by the coarse pass (:func:`pkmcheck.fit.search.score`): a scan
    every :data:`_ANGLE_STEP`°, halving steps down to 0.25° around the best two, then
    the full search at those two decides.
    """
    ranks: dict[float, tuple[bool, float]] = {}

    def norm(deg: float) -> float:
        d = round(((deg + 180.0) % 360.0) - 180.0, 6)
        return 180.0 if d == -180.0 else d

    def samples(deg: float) -> Samples:
        return _samples(_rotated(program.motions, ws, we, wo, pivot, deg), ws, we)

    def rank(deg: float) -> tuple[bool, float]:
        deg = norm(deg)
        if deg not in ranks:
            ranks[deg] = score(model, samples(deg))
        return ranks[deg]

    scan = [norm(k * _ANGLE_STEP) for k in range(int(360 / _ANGLE_STEP))]
    top = sorted(scan, key=rank, reverse=True)[:2]
    finals: list[tuple[float, SearchResult]] = []
    for start in top:
        best, step = start, _ANGLE_STEP / 2.0
        while step >= 0.25:
            best = max((best - step, best, best + step), key=rank)
            step /= 2.0
        deg = norm(best)
        finals.append((deg, search(model, samples(deg))))
    return max(finals, key=lambda f: (f[1].fits, f[1].margin))


def _badness(report: Report) -> tuple[bool, float]:
    """How bad a placement that fails is, to compare two: out of reach anywhere first
    (the joint margin says nothing where a leg cannot reach the path), then the XY
    margin's shortfall."""
    unreachable = any(v.kind == "unreachable" for v in report.violations)
    margin = xy_margin(report)
    return unreachable, -margin if margin is not None else math.inf


#: Default margin of a nearest placement, mm: the path keeps this far from the limits.
NEAREST_MARGIN_MM = 1.0

_Placed = tuple[tuple[float, float, float], InterpretedProgram, Report]


def _nearest(placed: Callable[[FloatArray], _Placed], found: SearchResult,
             model: TableModel, wanted: float, best: _Placed) -> _Placed:
    """The smallest shift from the offset searched from whose certified report is valid
    with an XY margin of at least ``wanted`` mm; ``best`` (the largest margin's) when none
    nearer is.

    The fine field of shifts (margin of the sampled path at each node) gives the nearest
    node at least ``wanted`` plus the field's error (its spacing times the margin's
    Lipschitz bound) deep; the certified report decides, and a shift it refuses is moved
    towards the best one until one passes.
    """
    if found.field is None or found.x is None or found.y is None:
        return best
    at_zero = placed(np.zeros(2))
    if at_zero[2].ok and (xy_margin(at_zero[2]) or -math.inf) >= wanted:
        return at_zero  # it already fits with that margin: no move
    h = float(found.x[1] - found.x[0]) if found.x.size > 1 else 0.5
    deep = found.field >= wanted + model_lipschitz(model) * h
    if not deep.any():
        return best
    iy, ix = np.nonzero(deep)
    dx, dy = found.x[ix], found.y[iy]
    k = int(np.argmin(dx * dx + dy * dy))
    near = np.array([dx[k], dy[k]])
    for t in (0.0, 0.25, 0.5, 0.75):
        cand = placed(near + t * (found.delta - near))
        if cand[2].ok and (xy_margin(cand[2]) or -math.inf) >= wanted:
            return cand
    return best


@dataclass(frozen=True, eq=False)
class Placement:
    """:func:`fit_placement`'s answer: the result and the program as placed (its motions
    at the returned offset and rotation, for pictures)."""

    result: FitResult
    program: InterpretedProgram


def fit_program(
    source: str | bytes,
    machine: MachineDescription,
    tools: ToolTable | None = None,
    *,
    name: str = "<program>",
    offset: Sequence[float] | None = None,
    rotate: bool = False,
    subroutine_dirs: SubroutineDirs = (),
    nearest: bool = False,
    margin_wanted: float = NEAREST_MARGIN_MM,
) -> FitResult:
    """:func:`fit_placement`'s result alone."""
    return fit_placement(source, machine, tools, name=name, offset=offset, rotate=rotate,
                         subroutine_dirs=subroutine_dirs, nearest=nearest,
                         margin_wanted=margin_wanted).result


def fit_placement(
    source: str | bytes,
    machine: MachineDescription,
    tools: ToolTable | None = None,
    *,
    name: str = "<program>",
    offset: Sequence[float] | None = None,
    rotate: bool = False,
    subroutine_dirs: SubroutineDirs = (),
    nearest: bool = False,
    margin_wanted: float = NEAREST_MARGIN_MM,
    max_motions: int | None = None,
    max_lines: int | None = None,
    bound_settings: Mapping[str, str] | None = None,
) -> Placement:
    """Search the G54 work offset (and with ``rotate`` the rotation) that makes the program
    valid with the largest XY margin.

    Parameters
    ----------
    source
        The program text.
    machine
        The machine (joint limits and table origin resolved if left ``None``).
    tools
        Tool table for G43 / M6, or ``None``.
    name
        File name for diagnostics.
    offset : (3,), optional
        The G54 offset to start from, machine mm; its Z is kept. Default: the machine's.
    rotate
        Also search the rotation about Z (G10 L2 R).
    subroutine_dirs
        Folders where ``o<name> call`` finds ``NAME.ngc`` (as for
        :func:`pkmcheck.gcode.interpret`).
    nearest
        Instead of the largest margin, the smallest move from ``offset`` that makes the
        program valid with an XY margin of at least ``margin_wanted`` mm (no move when
        it is already so).
    max_motions, max_lines, bound_settings
        Bounds on the program's work, for each of its interpretations, and what sets
        them (see :func:`pkmcheck.gcode.interpret`; ``None``: the interpreter's defaults).

    Returns
    -------
    Placement
        ``result.fits`` iff the certified report at ``result.offset`` is ``ok``. When
        nothing fits, the least bad offset found, or ``offset`` itself where its margin
        is better.

    Raises
    ------
    GcodeError
        When the program does not interpret.
    OptionError
        For a non-finite offset.
    """
    base = tuple(float(v) for v in (offset if offset is not None else machine.offset("G54")))
    spatial = morphology(machine.morphology).spatial
    if spatial:
        refuse_options(rotate)
    at_base = machine_for_request(machine, offset=base)
    resolved = resolve_machine(at_base)

    def run(at: MachineDescription) -> InterpretedProgram:
        """The program interpreted on ``at``, within the request's bounds."""
        return interpret(source, at, tools, name=name, subroutine_dirs=subroutine_dirs,
                         max_motions=DEFAULT_MAX_MOTIONS if max_motions is None else max_motions,
                         max_lines=DEFAULT_MAX_LINES if max_lines is None else max_lines,
                         bound_settings=bound_settings)

    program = run(at_base)
    mo = program.motions
    if len(mo) == 0:
        report = validate_program(program, resolved)
        return Placement(FitResult(fits=report.ok, offset=None, rotation_deg=0.0,
                                   margin_mm=None, region=None, gcode=None, reason=None,
                                   report=report), program)
    if spatial:
        return _spatial_placement(program, machine, resolved, base, run,
                                  margin_wanted if nearest else None)
    probe = (base[0] + _PROBE[0], base[1] + _PROBE[1], base[2])
    code = _plain_code(source)
    plain = _weights_of_plain(code, mo) if code is not None else None
    if plain is not None:
        # interpreted once: these are the weights the probe would find
        ws, we, wo = plain
        affine = True
    else:
        ws, we, wo, affine = _probed_weights(
            program, run(machine_for_request(machine, offset=probe)))
    model = TableModel.of(resolved, explicit=machine.joint_limits is not None)
    pivot = np.asarray(base[:2])
    if not (we > 0.0).any():
        report = validate_program(program, resolved)
        return Placement(FitResult(
            fits=report.ok, offset=base, rotation_deg=0.0, margin_mm=xy_margin(report),
            region=None, gcode=gcode_line(base, 0.0, program.units),
            reason=None if report.ok else "no motion moves with the G54 offset (G53 moves "
            "and stored positions only)", report=report,
        ), program)
    degrees = 0.0
    if rotate and _can_rotate(program, we):
        degrees, found = _best_rotation(model, program, ws, we, wo, pivot)
    else:
        found = search(model, _samples(mo, ws, we))
    def placed(delta_xy: FloatArray) -> tuple[tuple[float, float, float], InterpretedProgram,
                                               Report]:
        """The offset typed for ``delta_xy``, the program there and its certified report."""
        xy = _typed(pivot + delta_xy, program.units)
        chosen = (float(xy[0]), float(xy[1]), base[2])
        delta = xy - pivot
        if degrees == 0.0 and not affine:
            final = run(machine_for_request(machine, offset=chosen))
        elif degrees == 0.0:
            final = _shifted(program, ws, we, wo, delta)
        else:
            turned = _rotated(mo, ws, we, wo, pivot, degrees)
            final = _shifted(InterpretedProgram(turned, program.notices, program.lines,
                                                program.units), ws, we, wo, delta)
        return chosen, final, validate_program(final, machine_for_request(resolved,
                                                                          offset=chosen))

    chosen, final, report = placed(found.delta)
    if nearest and found.fits:
        chosen, final, report = _nearest(placed, found, model, margin_wanted,
                                         (chosen, final, report))
    region = None
    if found.fits and found.field is not None and found.x is not None and found.y is not None:
        poly, area = region_polygon(found.field, found.x, found.y, found.delta)
        if poly is not None:
            region = FitRegion(polygon=[(round(float(px + pivot[0]), 3),
                                         round(float(py + pivot[1]), 3)) for px, py in poly],
                               area_mm2=round(area, 1))
    fits = found.fits and report.ok
    if not fits:
        # the least bad placement is never worse than where the part already is (the
        # search ranks sampled joint margins; the certified one can disagree)
        here = validate_program(program, resolved)
        if here.ok or _badness(here) < _badness(report):
            chosen, final, report, degrees = (base[0], base[1], base[2]), program, here, 0.0
            fits = here.ok
    from pkmcheck.fit.reason import reason_for

    return Placement(FitResult(
        fits=fits,
        offset=chosen,
        rotation_deg=degrees,
        margin_mm=xy_margin(report),
        region=region if fits else None,
        gcode=gcode_line(chosen, degrees, final.units),
        reason=None if fits else reason_for(report, final.motions, ws, we,
                                           explicit=machine.joint_limits is not None),
        report=report,
        shift=(round(chosen[0] - base[0], 6), round(chosen[1] - base[1], 6)),
        nearest=nearest,
    ), final)


def _spatial_placement(program: InterpretedProgram, machine: MachineDescription,
                       resolved: MachineDescription, base: tuple[float, ...],
                       run: Callable[[MachineDescription], InterpretedProgram],
                       nearest: float | None) -> Placement:
    """:func:`fit_placement` on a spatial machine: the XYZ offset of
    :func:`pkmcheck.fit.spatial.spatial_fit` (with ``nearest``, the margin wanted of the
    nearest one), the certified report deciding, never worse than where the part
    already is."""
    from pkmcheck.zone import spatial_zone

    zone = spatial_zone(machine)
    b3 = (base[0], base[1], base[2])

    def placed(delta: FloatArray) -> _Placed:
        """The offset typed for a shift (3,), the program there, its certified report."""
        xyz = _typed(np.asarray(b3) + delta, program.units)
        chosen = (float(xyz[0]), float(xyz[1]), float(xyz[2]))
        final = run(machine_for_request(machine, offset=chosen))
        return chosen, final, validate_program(final, machine_for_request(resolved,
                                                                          offset=chosen))

    (chosen, final, report), samples = spatial_fit(
        placed, lambda at: run(machine_for_request(machine, offset=at)), resolved, zone, b3,
        program, nearest)
    if not report.ok:
        here = validate_program(program, resolved)
        if here.ok or _badness(here) < _badness(report):
            chosen, final, report = b3, program, here
    return Placement(FitResult(
        fits=report.ok, offset=chosen, rotation_deg=0.0, margin_mm=xy_margin(report),
        region=None, gcode=gcode_line(chosen, 0.0, final.units),
        reason=None if report.ok else spatial_reason(zone, samples, report), report=report,
        shift=tuple(round(c - b, 6) for c, b in zip(chosen, b3, strict=True)),
        nearest=nearest is not None,
    ), final)

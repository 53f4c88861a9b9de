"""Certified validation of every motion of a program: the public API and why it is sound.

What is checked
---------------
For every motion (rapids and canned-cycle moves included), the *whole continuum* of its
exact curve (:mod:`pkmcheck.curves`: lines, circles, helices, cubic Bézier splines and
the rational cubic pieces of NURBS, never chords or samples) is mapped to
the mechanism: machine coordinates ``M = program + work offset``, table point
``P = table_origin − (X, Y)`` (``carrier: table``) or ``+ (X, Y)`` (``carrier: tool``),
``ρ_3 = z = M_z``. With, for leg ``i``, ``ν_i = n_i / L_i = u_i × (P − O_i) / L_i`` and
``t_i = u_i·(P − O_i)``, the kinematics give everything in closed form:

- ``u_i·v_i = σ_i L_i β_i`` with ``β_i = σ_i √(1 − ν_i²)`` (the signed leg/rail cosine;
  ``σ_i`` the working mode), ``ρ_i = t_i − σ_i L_i √(1 − ν_i²)``;
- ``J⁻¹`` has rows ``m_i = u_i + q_i u_i^⊥`` with ``q_i = ν_i / β_i`` (``u^⊥`` = ``u``
  turned +90°), so ``S = ‖J⁻¹‖_F² = 2 + q_1² + q_2²`` and
  ``D = det J⁻¹ = s₁₂ (1 + q_1 q_2) + c₁₂ (q_2 − q_1)`` (``s₁₂ = u_1 × u_2``,
  ``c₁₂ = u_1·u_2``); ``δ = det A / (L_1 L_2) = β_1 β_2 D`` (its sign is the assembly mode
  ``τ``);
- the squared singular values of ``J⁻¹`` are the roots of ``x² − S x + D²``:
  ``σ_max² = (S + √(S² − 4D²))/2`` (increasing in ``S``, decreasing in ``D²``) and
  ``σ_min² = 2D²/(S + √(S² − 4D²))`` (the reverse), so ``λ_1 = 1/σ_max`` and
  ``λ_2 = 1/σ_min``; ``λ_1 > λ_min`` ⟺ ``1 − λ_min² σ_max² > 0`` and ``λ_2 < λ_max`` ⟺
  ``λ_max² σ_min² − 1 > 0``. These margins are O(1) near the bound whatever the bounds
  (the expanded quadratic ``c² − cS + D²`` is not: with ``λ_max = 1000`` its two terms are
  1e6 times the margin and interval enclosures lose the µm);
- joint speeds ``ρ̇_i = m_i·ṗ = (t_i' + q_i n_i') · F / ℓ`` (``'`` = d/ds, ``F`` the feed,
  ``ℓ`` the path length), ``ρ̇_3 = z' F / ℓ``.

Each check is a set of *margins* ``g(s)`` that are ≥ 0 exactly where the
check holds (declared once in :mod:`pkmcheck.checks`): reach ``1 − ν_i²``; serial singularity
``1 − β_min² − ν_i²``; joint limits ``ρ_i − lo_i``, ``hi_i − ρ_i``; the λ margins
above; parallel singularity ``τ δ − δ_min``; Z travel; joint speed ``1 − |ρ̇_i| / ρ̇_max,i``.
Thresholds (our choice, documented in :data:`PARALLEL_THRESHOLD`,
:data:`SERIAL_THRESHOLD`): ``δ_min = 0.01`` (legs at least 0.57° from aligned) and
``β_min = 0.01`` (each leg at least 0.57° from perpendicular to its rail). With the default
λ bounds these never bind first: ``λ_1 > λ_min`` forces ``|β_i| > λ_min`` and
``λ_min < λ_1 ≤ λ_2 < λ_max`` forces ``|δ| > (λ_min/λ_max)²`` = 1/81; they matter for
custom machines with wide λ bounds.

Method (a certified paving in ``s``)
------------------------------------
Pieces ``[s_0, s_1]`` of every motion are processed all at once, in rounds (a Python loop
over rounds, never over motions). For each piece an *enclosure* ``[lo, hi]`` of every
margin is computed:

- ``ν_i``, ``t_i``, ``z`` and their s-derivatives: exact ranges along lines (affine in
  ``s``) and splines (cubic in ``s``: the ends and the roots of the quadratic
  derivative); along arcs the intersection of the natural enclosure and the mean-value
  form (:func:`pkmcheck.curves.family_ranges`). Along the rational pieces of NURBS
  (``F/W``, cubics ``F`` and ``W``) each of them and its first two derivatives is a
  ratio of polynomials whose denominator, a power of ``W``, has positive Bernstein
  coefficients on the piece: the enclosure is the least and greatest ratio of the
  Bernstein coefficients on the piece (a weighted mean of them), intersected with the
  mean-value form (:func:`pkmcheck.rational.rational_ranges`). Splines take the arcs'
  path everywhere else (natural ∩ mean-value forms of ``ρ``, no line shortcut), their
  joint speeds divided by bounds of ``|M'|`` over the piece (the lower bound for the
  lower margin, the upper for the upper), their floor measured with
  ``3 max|P_{k+1} − P_k|`` mm of path per unit of ``s`` (on a rational piece, the norm of
  the coordinates' derivative enclosures over the whole piece); the compiled
  enclosures are not used for a problem holding a spline;
- ``ρ_i`` along lines: the exact range, from the closed-form critical point of
  ``ρ_i(s) = a + b s − σ √(L² − (c + d s)²)`` (at ``n* = −σ sgn(t'n') |t'| L / ℓ_P``)
  and, where the piece leaves the reach, the value ``t_i`` at ``|ν_i| = 1`` (ν is clipped
  to the reach, so ρ has a kink there: an extreme the end values need not show);
  along arcs the natural enclosure intersected with the mean-value form
  ``ρ(m) ± h·max|t' + q n'|``;
- ``q_i`` from the range of ``ν_i`` (``q`` is monotone in ``ν``); ``S`` and ``D`` over the
  box ``[q_1] × [q_2]`` (``D`` is bilinear: its range is attained at corners), ``σ_max²``
  and ``σ_min²`` at the corners of the ``(S, D²)`` box by their monotonicity (off the
  feasible corner ``S < 2|D|``, ``σ_min² ≤ |D|``);
- the same in bounded variables, intersected with the above: ``δ`` from its expression
  in ``β_i`` and ``ν_i``, and with ``x = β_1²``, ``y = β_2²``, ``e = δ²`` (all in [0, 1]),
  ``λ_1² = 2xy / (x + y + R)`` and ``1/λ_2² = 2e / (x + y + R)``,
  ``R = √((x + y)² − 4exy)``, monotone in each variable (the first increasing in all
  three, the second decreasing in ``x``, ``y`` and increasing in ``e``, since ``e ≤ 1``),
  so their ranges are attained at corners of the box. ``S`` and ``D`` blow up at a
  leg's reach limit; these stay finite and decide pieces next to it;
- the mean-value forms ``f(m) ± h·max|f'|`` of ``S``, ``D``, ``δ`` (and ``ρ`` on arcs) only
  on pieces where both legs stay ``1 − ν_i² ≥ 1e-12`` inside their reach: there the
  midpoint is a point of the mechanism and the derivative bounds (∝ ``(1 − ν²)^−3/2``)
  are finite and true. Elsewhere the natural forms alone are used.

A piece is **proven valid** for a check if every margin's lower bound is ≥ −ε, **proven
violating** if one margin's upper bound is < −ε, otherwise it is split in two (eight for
long pieces) and re-examined. Splitting stops when a piece is no longer than
:data:`FLOOR_MM` (0.1 µm) of path: such a *boundary* piece is counted as violating. Hence:

- *No miss* (soundness): every point of every motion lies in a piece that was proven
  valid — where the margin is ≥ −ε − (rounding) — or in a reported stretch. Enclosures
  are sound because each is either an exact range or an interval extension / mean-value
  form of the exact function (the mean-value theorem with an enclosure of the derivative).
- *Entry and exit*: a stretch is a maximal union of adjacent violating pieces; its ends are
  the outer ends of boundary pieces (or the motion's ends), so the true entry and exit
  are within 0.1 µm inside the reported ones (the report promises 1 µm).
- *No false alarm* on paths kept ≥ 1 µm inside: enclosures converge to the exact range as
  pieces shrink (linearly for the natural form, quadratically for the mean-value form),
  and the over-estimation on a 0.1 µm piece is far below the margin of a point 1 µm inside.
- *Rounding*: evaluation is in double precision, round-to-nearest. Every enclosure is a
  fixed expression of a few dozen operations on quantities of magnitude ≤ 1e4 (mm) or
  normalized to O(1) near the decision boundary, so its rounding error is < 1e-10;
  decisions use the band ε = 1e-9 (:data:`DECISION_EPS`), mm for lengths and
  dimensionless otherwise, which covers it. A violation shallower than ε (1 nm) is
  accepted as valid; nothing deeper can hide.
- Where ``|ν_i| → 1`` (serial singularity) ``q_i`` is clipped to ±1e50: the clipped box
  holds the limit values, and only the single point ``|ν_i| = 1`` is left out.

Pieces at the reach limit
-------------------------
Past a leg's reach (``|ν_i| > 1``) the mechanism does not exist: only ``unreachable`` and
``z_limit`` are defined there, and a value computed with ``ν`` clipped to the reach is
not a value of anything. So a kind that needs the mechanism is decided on a piece only
when the reach is: where the piece is proven out of some leg's reach
(``1 − ν_i² < −ε`` throughout) nothing of that kind is reported; where it is not proven
within both reaches (by this piece or an ancestor) the kind is left undecided whatever
its clipped enclosure says, and the piece is split. Straight pieces are split at the
roots of ``ν_i(s) = ±1`` (``ν_i`` is affine along a line: the children lie each on one
side, up to the rounding of the root, ~1e-16 of the parameter); arcs are bisected, so
their crossings are bracketed to :data:`FLOOR_MM` like any other boundary. Hence each
kind's stretches are those of the reachable part, to the same 0.1 µm: their ends at the
reach limit are the ends of the ``unreachable`` stretch.

One exception, stated: an undecided boundary piece of a kind that needs the mechanism is
not reported when it touches both legs' reach limits (``1 − ν_i² ≤ 1e-6``, ~0.2 µm from
``|n_i| = L_i``, not excluded for either leg). Where both legs reach their limits at the
same point (rails on one line, as the ``biglide``'s), ``β_1²``, ``β_2²`` and ``δ²``
vanish together and ``λ_2`` is undecidable on a piece of any width; ``lambda_min`` and
``serial_singularity`` are proven violating there (``λ_1 → 0``) and are unaffected. A
stretch of another kind shorter than 0.1 µm lying in that band can thus go unreported; a
longer one is reported with its ends within 0.1 µm.

Fast pass (:func:`pkmcheck.validate.fastpass.fast_pass`): before the paving, the
program's XY extent is cut into at most 256 × 256 square tiles and each tile, padded far
beyond the rounding of the tile index, is checked once with the same box enclosures
(ν_i, t_i affine in the table point: exact ranges over the box; ρ by its natural
extension; λ and δ over the q box). A straight motion whose bounding box lies in a 2×2
block of proven tiles lies, as a segment, in their union, so every position margin is ≥
−ε along it; its Z range is exact and its joint speeds are bounded by ``|t_i'| +
max|q_i| L_i |ν_i'|`` over the block. Such a motion is proven valid for every check;
everything else (arcs, long or marginal lines) goes to the paving below, unchanged. The
fast pass only ever *accepts* (never reports), so the no-miss argument is the paving's
plus tile containment.

Rooms: :mod:`~pkmcheck.validate.machine_numbers` (the machine as numbers),
:mod:`~pkmcheck.validate.layout` (the margin rows of the checks declared in
:mod:`pkmcheck.checks`, and the C kernel's header),
:mod:`~pkmcheck.validate.enclose` (enclosures over pieces, with its sections),
:mod:`~pkmcheck.validate.pave` (the paving and the stretches),
:mod:`~pkmcheck.validate.fastpass` (the tile grid), :mod:`~pkmcheck.validate.worst` (worst
values), :mod:`~pkmcheck.validate.extremes` (summary extremes),
:mod:`~pkmcheck.validate.violations` (the report's violations);
:mod:`~pkmcheck.validate.generic` (a planar morphology without the compiled kernel,
from the mechanism's interval hooks) and :mod:`~pkmcheck.validate.spatial` (a spatial
mechanism: three coupled joints, the same guarantee over boxes of 3-D points), where
:func:`validate_program` sends those machines.

Performance: the fast pass decides short CAM moves well inside the zone with a table
lookup each, in cache-sized blocks (no N-sized temporaries); the paving's first round
examines the remaining motions as one piece each, so only long or marginal motions are
refined.

Worst values and ``max_feed`` are certified like the stretches
(:func:`pkmcheck.validate.worst.worst_points`): a branch and bound on the same
enclosures (with a mean-value form of the joint speeds, from the curves' second
derivatives), the values attained at points of the stretch bounding the extreme from
inside and the enclosures from outside, refined until the reported value is within 1e-6
of the true extreme (relative for λ, speeds and distances; 1e-6 mm for joints and Z;
1e-8 relative for speeds, so that ``max_feed`` never promises more than the joints hold).
For a kind that needs the mechanism only reachable points count. Where the extreme is
unbounded (λ_1 → 0 and joint speeds → ∞ at the reach limit, λ_2 → ∞ at a parallel
singularity) the most extreme value found after 48 halvings is reported, a finite value
of the mechanism at a point next to where it blows up.
Program-wide extremes (``summary``) come from a branch and bound on the same enclosures,
to 1e-6, seeded with the values at every vertex and the exact ρ/z ranges of the motions
the fast pass accepted (only motions whose bound can beat the best value are refined).
At a reach limit ρ is known only to ~√(2 L² ulp) (1e-5 mm for L = 400 mm): pieces too
narrow to split are left at that precision. The extremes of a program that leaves the reach
are those of the points outside its certified unreachable stretches, whose ends are known
to 0.1 µm of path (:data:`FLOOR_MM`); ρ's slope is infinite at the limit, so there the
reported range may fall short of the values at the true limit by up to √(2 L · 0.1 µm)
(0.28 mm for L = 400 mm; an independent check found 0.025 mm on a motion that leaves the
reach 1.8 nm after its start).
With few such motions, each is first sampled and zoomed on (inner bounds only) and its
first pieces grow geometrically away from its best sample, so that most are decided by
their first enclosure; which pieces are dropped still depends on the enclosures alone.
"""

from __future__ import annotations

import contextlib
import functools
import gc
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, ParamSpec, TypeVar

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray
from pkmcheck.checks import PARALLEL_THRESHOLD, SERIAL_THRESHOLD
from pkmcheck.curves import Paths
from pkmcheck.errors import OptionError
from pkmcheck.events import group_events
from pkmcheck.gcode.motions import InterpretedProgram, Motions
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.mechanisms.parsed import Machine
from pkmcheck.mechanisms.spatial import is_spatial
from pkmcheck.report import (
    Event,
    Extent,
    Notice,
    ProgramInfo,
    Refused,
    Report,
    Summary,
    TrajectoryData,
    Unchecked,
    Verdict,
    Violation,
)
from pkmcheck.timing import effective_feeds, motion_durations
from pkmcheck.tolerance import check_tolerance
from pkmcheck.validate.extremes import summary_extremes
from pkmcheck.validate.fastpass import Fast, GridFrame, fast_pass
from pkmcheck.validate.finite import check_finite_motions, check_finite_report
from pkmcheck.validate.machine_numbers import (
    DECISION_EPS,
    FLOOR_MM,
    Setup,
    make_setup,
    parse_machine,
)
from pkmcheck.validate.pave import Records, merge_stretches, pave, trim_to_reach, unreachable_of
from pkmcheck.validate.problem import Problem, make_problem
from pkmcheck.validate.violations import extent_of, report_violations
from pkmcheck.violation_columns import columns_of, with_columns

if TYPE_CHECKING:
    from concurrent.futures import ThreadPoolExecutor

__all__ = [
    "DECISION_EPS",
    "FLOOR_MM",
    "PARALLEL_THRESHOLD",
    "SERIAL_THRESHOLD",
    "effective_feeds",
    "validate_program",
    "with_violations",
]


_P = ParamSpec("_P")
_R = TypeVar("_R")


def _gc_paused(func: Callable[_P, _R]) -> Callable[_P, _R]:
    """``func`` run with Python's cyclic garbage collector paused (then restored).

    A report with tens of thousands of violations allocates as many objects, none of
    them in a reference cycle; each allocation burst would otherwise trigger full
    collections that scan the whole heap again and again (measured: a third of the time
    of a 57,000-violation validation). Only speed depends on it: reference counting
    frees everything as usual, and a collector paused elsewhere is left paused.
    """

    @functools.wraps(func)
    def run(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        was_enabled = gc.isenabled()
        gc.disable()
        try:
            return func(*args, **kwargs)
        finally:
            if was_enabled:
                gc.enable()

    return run


#: Below this many motions a validation runs on the calling thread alone (the fast pass
#: works in blocks of 65,536 motions: fewer make one block).
_THREADS_FROM = 2 * 65536


@contextlib.contextmanager
def _threads(workers: int, n: int) -> Iterator[ThreadPoolExecutor | None]:
    """A pool of ``workers`` threads for a validation of ``n`` motions, or ``None`` when
    one thread is asked for or the program is small."""
    if workers <= 1 or n < _THREADS_FROM:
        yield None
        return
    from concurrent.futures import ThreadPoolExecutor  # large programs only

    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="pkmcheck") as pool:
        yield pool


def _headline(violations: list[Violation], events: list[Event], m: Machine,
              summary: Summary) -> str | None:
    """:func:`pkmcheck.verdict.headline` on the machine's table, in program coordinates
    (the inscribed square through the carrier and the table origin, less G54)."""
    if not columns_of(violations).error.any():
        return None
    from pkmcheck.verdict import headline
    from pkmcheck.zone import useful_zone
    from pkmcheck.zone.model import Square

    machine = m.description
    square = useful_zone(machine).inscribed_square
    g54 = machine.offset("G54")
    xy = m.to_machine(np.asarray([square.center], dtype=np.float64))[0]
    centre = (float(xy[0]) - g54[0], float(xy[1]) - g54[1])
    z = summary.joints["rho3"] if summary.joints is not None else None
    return headline(violations, events, Square(centre, square.side),
                    tuple(machine.z_travel), z)  # type: ignore[arg-type]


def _spatial_headline(violations: list[Violation], events: list[Event]) -> str | None:
    """:func:`pkmcheck.verdict.headline` without a table square (a spatial machine's
    useful workspace is a volume the planar square does not describe)."""
    if not columns_of(violations).error.any():
        return None
    from pkmcheck.verdict import headline

    return headline(violations, events, None, (0.0, 0.0), None)


@_gc_paused
def validate_program(
    program: InterpretedProgram,
    machine: MachineDescription | Machine,
    *,
    tolerance: float = 0.001,
    trajectory: bool = False,
    initial_position_source: str = "the machine description",
    workers: int = 1,
) -> Report:
    """Prove every motion of ``program`` valid on ``machine``, or say where it is not.

    Parameters
    ----------
    program
        The interpreter's output for ``machine`` (interpret with
        :func:`pkmcheck.pipeline.machine_for_request` applied first when the request sets
        an offset or an initial position).
    machine
        The machine, parsed (:class:`~pkmcheck.mechanisms.parsed.Machine`) or its
        description, whose ``joint_limits`` / ``table_origin`` left ``None`` are resolved
        to the useful zone and the centre of its inscribed square
        (:func:`pkmcheck.zone.resolve_machine`) before it is parsed. A machine whose
        mechanism is spatial (:func:`~pkmcheck.mechanisms.spatial.is_spatial`) is
        certified by :mod:`pkmcheck.validate.spatial`.
    tolerance
        Trajectory tolerance, mm (largest deviation of the joint-linear path), used
        when ``trajectory`` is true.
    trajectory
        Also compute the joint trajectory (:func:`pkmcheck.trajectory.joint_trajectory`).
    initial_position_source
        Wording of the notice saying where the first motion was assumed to start from.
    workers
        Threads a large program (over 131,072 motions) is checked on; the report does not
        depend on it.

    Returns
    -------
    Report
        ``ok`` iff the program makes a motion, no violation has severity ``error`` and
        ``program.refused`` is empty (``verdict`` tells ``no_motion`` from ``not_valid``).
        Each refused line is an error of kind ``gcode`` (``report.refused``); where the
        interpretation stopped, ``report.unchecked`` says which lines were not checked.
        A failed validation is a result.

    Raises
    ------
    OptionError
        If ``tolerance`` is not a positive finite number, or a trajectory is asked of a
        spatial machine.
    """
    tolerance = check_tolerance(tolerance)
    parsed = parse_machine(machine)
    resolved = parsed.description
    motions = program.motions
    if is_spatial(parsed.mechanism):
        if trajectory:
            raise OptionError("trajectory", "the joint trajectory of a spatial machine is "
                              "not computed yet; validate without it")
        return _generic_report(program, parsed, tolerance, initial_position_source, False,
                               spatial=True)
    if parsed.mechanism.kernel is None:  # a morphology the compiled enclosures do not know
        return _generic_report(program, parsed, tolerance, initial_position_source,
                               trajectory)
    st = make_setup(parsed)
    c = check_chunk(st, resolved, motions, workers)
    summary = summary_extremes(
        st, c.paths, c.feeds, c.fast, c.rest, c.first_q, c.un, rest_problem=c.pb
    )
    traj: TrajectoryData | None = None
    if trajectory:
        from pkmcheck.trajectory import joint_trajectory, to_model  # asked for only

        traj = to_model(joint_trajectory(motions, parsed, tolerance=tolerance))
    info = program_info(program, len(motions), c.extent, float(c.paths.length.sum()),
                        float(c.durations_min.sum()))
    first = (int(motions.line[0]), motions.start[0]) if len(motions) else None
    return make_report(program, parsed, info, c.violations, c.capped, summary, first,
                       initial_position_source, traj)


def program_info(program: InterpretedProgram, motions: int, extent: Extent | None,
                 length_mm: float, duration_min: float) -> ProgramInfo:
    """The report's ``program`` part: the interpreter's lines and units, and the motions'
    count, extent, path length (mm) and constant-feed time (``duration_min``, min)."""
    return ProgramInfo(
        lines=program.lines,
        motions=motions,
        units="inch" if program.units == "inch" else "mm",
        extent=extent,
        length_mm=length_mm,
        duration_s=60.0 * duration_min,
    )


def _generic_report(program: InterpretedProgram, parsed: Machine, tolerance: float,
                    initial_position_source: str, trajectory: bool, *,
                    spatial: bool = False) -> Report:
    """The report of ``program`` certified by the generic paving
    (:mod:`pkmcheck.validate.generic`: the mechanism's interval hooks), for a morphology
    the compiled enclosures do not know, or (``spatial``) by the spatial paving
    (:mod:`pkmcheck.validate.spatial`)."""
    if spatial:
        from pkmcheck.validate.spatial import certify_spatial as certify
    else:
        from pkmcheck.validate.generic import certify

    resolved = parsed.description
    motions = program.motions
    check_finite_motions(motions)
    paths = Paths.of(motions)
    with np.errstate(over="ignore", invalid="ignore"):  # overflows are refused just below
        feeds = effective_feeds(motions, resolved.rapid_rate, paths.length)
    check_finite_motions(motions, paths.length, feeds)
    out = certify(parsed, paths, feeds)
    durations = motion_durations(motions, paths.length, resolved.rapid_rate)
    traj: TrajectoryData | None = None
    if trajectory:
        from pkmcheck.trajectory import joint_trajectory, to_model  # asked for only

        traj = to_model(joint_trajectory(motions, parsed, tolerance=tolerance))
    info = program_info(program, len(motions), extent_of(paths), float(paths.length.sum()),
                        float(durations.sum()))
    first = (int(motions.line[0]), motions.start[0]) if len(motions) else None
    extra: list[Notice] = []
    if spatial:
        extra.append(Notice(line=0, message=(
            "Z travel is not checked on a spatial machine: Z moves with the three coupled "
            "joints rho1..rho3, each checked against its joint limits")))
    return make_report(program, parsed, info, out.violations, out.capped,
                       (out.joints, out.margin_mm, out.lam, extra), first,
                       initial_position_source, traj, spatial=spatial)


@dataclass(frozen=True, eq=False)
class Checked:
    """What the validation of some motions found (:func:`check_chunk`)."""

    paths: Paths
    #: (N,) effective feeds, mm/min
    feeds: FloatArray
    fast: Fast
    #: the motions the fast pass did not accept (indices into ``paths``), their problem
    #: and their first-round enclosures
    rest: IntArray
    pb: Problem
    first_q: tuple[FloatArray, FloatArray]
    #: certified unreachable stretches (indices into ``paths``)
    un: Records
    violations: list[Violation]
    capped: bool
    extent: Extent | None
    #: (N,) durations, min
    durations_min: FloatArray


def check_chunk(
    st: Setup,
    resolved: MachineDescription,
    motions: Motions,
    workers: int,
    frame: GridFrame | None = None,
    first: int = 0,
    reference: bool = False,
) -> Checked:
    """The certified checks of ``motions`` on the resolved machine ``resolved``: fast
    pass, paving, violations, extent and durations (all but the program-wide summary).

    For a chunk of a program checked in chunks: ``frame`` the program's (the fast pass's
    grid), ``first`` the index of the chunk's first motion in the program (the
    violations' ``motion``), ``reference`` to enclose with the numpy functions (the
    program has a spline: its problem would be enclosed so).
    """
    check_finite_motions(motions)
    # every length, but curves only where they are refined (memory: a large program's
    # full curves would take more than its motions)
    paths = Paths.of(motions)
    with np.errstate(over="ignore", invalid="ignore"):  # overflows are refused just below
        feeds = effective_feeds(motions, resolved.rapid_rate, paths.length)
    check_finite_motions(motions, paths.length, feeds)
    # Most motions are proven valid by the fast pass; the full refinement takes the rest.
    with _threads(workers, len(motions)) as pool:
        if pool is None:
            fast = fast_pass(st, paths, feeds, frame=frame)
            program_extent = extent_of(paths)
            durations_min = motion_durations(motions, paths.length, resolved.rapid_rate)
        else:  # the extent and the durations meanwhile, on the same threads
            extent = pool.submit(extent_of, paths)
            durations = pool.submit(motion_durations, motions, paths.length, resolved.rapid_rate)
            fast = fast_pass(st, paths, feeds, pool, frame=frame)
            program_extent, durations_min = extent.result(), durations.result()
    rest = np.flatnonzero(~fast.accepted)
    pb = make_problem(st, paths.curves(rest), feeds[rest], reference=reference)
    rec, first_q, capped = pave(pb)
    stretches = merge_stretches(rec)
    un = unreachable_of(stretches)
    un = Records(un.kind, rest[un.motion], un.s0, un.s1)  # indices into the motions
    violations = report_violations(pb, motions, trim_to_reach(stretches), feeds[rest], rest,
                                   first)
    return Checked(paths, feeds, fast, rest, pb, first_q, un, violations, capped,
                   program_extent, durations_min)


def make_report(
    program: InterpretedProgram,
    parsed: Machine,
    info: ProgramInfo,
    violations: list[Violation],
    capped: bool,
    summary: tuple[
        dict[str, tuple[float, float]] | None,
        float | None,
        tuple[float, float] | None,
        list[Notice],
    ],
    first: tuple[int, FloatArray] | None,
    initial_position_source: str,
    traj: TrajectoryData | None = None,
    *,
    spatial: bool = False,
) -> Report:
    """The report of ``program`` from what its checks found: its ``violations`` (in
    program order), whether the paving was ``capped``, the ``summary`` extremes
    (:func:`summary_extremes`), the line and start point of its ``first`` motion;
    ``spatial``: the machine's mechanism is spatial (its headline names no table
    square: the planar zone's does not apply)."""
    # what the validation assumed comes before the interpreter's remarks (which put their
    # own assumptions first and the words outside the motion model last)
    notices: list[Notice] = []
    if first is not None:
        x0, y0, z0 = (float(v) for v in first[1])
        notices.append(
            Notice(
                line=first[0],
                message=(
                    f"the first motion is checked from the initial position "
                    f"({x0:g}, {y0:g}, {z0:g}) mm, machine coordinates, from "
                    f"{initial_position_source}"
                ),
            )
        )
    if capped:
        notices.append(
            Notice(
                line=0,
                message="refinement budget exhausted: undecided pieces are reported as violations",
            )
        )
    # counted on the violations' columns (a large report has tens of thousands), the
    # kinds in the order they first come
    violations = with_columns(violations)
    cols = violations.columns
    found, first_at, count = np.unique(cols.kind, return_index=True, return_counts=True)
    by_kind: dict[str, int] = {
        cols.kinds[k]: c for _, k, c in sorted(zip(first_at.tolist(), found.tolist(),
                                                   count.tolist(), strict=True))}
    errors = int(np.count_nonzero(cols.error))
    warnings = len(violations) - errors
    refused = [Refused(line=d.line, column=d.column, message=d.message) for d in program.refused]
    if refused:
        by_kind["gcode"] = len(refused)
        errors += len(refused)
    joints, margin, lam, extra = summary
    notices.extend(extra)
    notices.extend(Notice(line=n.line, message=n.message) for n in program.notices)
    summary_model = Summary(
        errors=errors,
        warnings=warnings,
        by_kind=by_kind,
        **{"lambda": lam},
        joints=joints,
        margin_mm=margin,
    )
    verdict: Verdict = (
        "no_motion" if info.motions == 0 else "valid" if errors == 0 else "not_valid"
    )
    events = group_events(violations)
    unchecked = None
    if program.stopped_at:
        first_line = program.stopped_at
        # "from line N on": in the order the lines run (a loop or a call may come back
        # to lines above N; none of them is checked after the stop either)
        unchecked = Unchecked(
            from_line=first_line,
            to_line=max(program.lines, first_line),
            message=f"the program is not checked from line {first_line} on: line "
            f"{first_line} was refused, and where the tool and the modes are after it is "
            "not known",
        )
    report = Report(
        ok=verdict == "valid",
        verdict=verdict,
        headline=(_spatial_headline(violations, events) if spatial
                  else _headline(violations, events, parsed, summary_model)),
        machine=parsed.description,
        program=info,
        summary=summary_model,
        events=events,
        violations=violations,
        notices=notices,
        trajectory=traj,
        refused=refused,
        unchecked=unchecked,
    )
    check_finite_report(report)
    return report


def with_violations(report: Report, extra: list[Violation]) -> Report:
    """``report`` with the violations ``extra`` among its own (in program order), its
    summary's counts, verdict, events and headline made again; the summary's extremes
    (joints, margin, λ) stay those of the programmed motions.

    Parameters
    ----------
    report
        A validation report (:func:`validate_program`).
    extra
        More violations of its program's motions (the chords LinuxCNC runs in G64 Q:
        :func:`pkmcheck.validate.chords.chord_violations`).
    """
    if not extra:
        return report
    violations = sorted([*report.violations, *extra], key=lambda v: (v.motion, v.s[0]))
    by_kind = dict(report.summary.by_kind)
    for v in extra:
        by_kind[v.kind] = by_kind.get(v.kind, 0) + 1
    added_errors = sum(1 for v in extra if v.severity == "error")
    summary = report.summary.model_copy(update={
        "errors": report.summary.errors + added_errors,
        "warnings": report.summary.warnings + len(extra) - added_errors,
        "by_kind": by_kind,
    })
    verdict: Verdict = ("no_motion" if report.program.motions == 0
                        else "valid" if summary.errors == 0 else "not_valid")
    events = group_events(violations)
    parsed = parse_machine(report.machine)
    spatial = is_spatial(parsed.mechanism)
    return report.model_copy(update={
        "ok": verdict == "valid", "verdict": verdict, "summary": summary,
        "violations": violations, "events": events,
        "headline": (_spatial_headline(violations, events) if spatial
                     else _headline(violations, events, parsed, summary)),
    })

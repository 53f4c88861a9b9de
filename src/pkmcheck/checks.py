"""The checks, declared once: each check's kind, severity, unit, words and margin rows.

A *check* is what a report's violation names (``kind``); it is made of one or more
*margins*, functions of the path that are ≥ 0 exactly where the check holds. Every
margin has a row in the enclosure arrays ``g_lo``, ``g_hi`` ``(rows, n)`` of the
validation; the rows of one check are consecutive, and a check is violated where any of
its margins is negative. This module is the one place those rows are numbered:

- the validation's numpy code reads them through :mod:`pkmcheck.validate.layout`: the
  named rows of the built-in checks (``REACH[i]``, ``Z_LO``...) and the table
  :func:`~pkmcheck.validate.layout.layout` derives (the kind of each row, the kinds that
  need the legs);
- the C kernel ``validate/_enclose.c`` reads them from ``validate/_checks.h``, which
  :func:`pkmcheck.validate.layout.c_header` writes from this table (a test holds the
  checked-in header to it, byte for byte);
- the report's kinds (:data:`pkmcheck.report.KINDS`), the violations' and events'
  messages and units, and the page's table come from here.

Two families of checks share this declaration (:attr:`Check.family`):

- ``path`` checks are margins enclosed along the exact curves by the validation: the
  built-in ones (:data:`BUILTIN`) have rows in the compiled kernel, and a check added at
  run time has rows after them, computed by numpy;
- ``timed`` checks (:data:`TIMED`: the joints' velocity and acceleration) have no margin
  row: the planner model (:mod:`pkmcheck.timed`) evaluates them along the program's
  timing, against the controller's per-joint limits (:attr:`Check.timed` says which).

The built-in path checks (:data:`BUILTIN`) are those of the compiled kernel. A check added at
run time (:func:`registered`) brings its own enclosure, a numpy function over pieces
(``bound``), and its own point value (``value``): the C kernel's rows are fixed when it
is compiled, so such a check's rows come after them, computed by numpy, and the fast
pass (which knows the built-in rows only) stands aside while one is registered.
docs/extending.md walks through adding a check.

Pure data: no numpy, so that importing the report loads no numeric code.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Literal, Protocol

if TYPE_CHECKING:  # the types of the run-time hooks only
    from pkmcheck.arrays import FloatArray

#: ``δ_min``: smallest accepted ``τ·det A / (L_1 L_2) = τ sin(θ_2 − θ_1)``; 0.01 is legs
#: at least 0.57° from aligned (our choice; implied by the default λ bounds).
PARALLEL_THRESHOLD = 0.01
#: ``β_min``: smallest accepted ``|u_i·v_i| / L_i = |cos(θ_i − α_i)|``; 0.01 is each leg at
#: least 0.57° from perpendicular to its rail (our choice, as above).
SERIAL_THRESHOLD = 0.01


class MachineNumbers(Protocol):
    """What a margin's limit reads of the machine: the fields of the validator's
    ``pkmcheck.validate.machine_numbers.Setup`` (declared here as a protocol, so that this
    declaration, below the validator, does not import it)."""

    @property
    def limits(self) -> FloatArray: ...  # (3, 2): rho1, rho2, z, mm

    @property
    def lengths(self) -> FloatArray: ...  # (2,) leg lengths, mm

    @property
    def vmax(self) -> FloatArray: ...  # (3,) joint speeds, mm/min

    @property
    def lam_bounds(self) -> tuple[float, float]: ...


#: The enclosures' inputs a run-time check's ``bound`` and ``value`` receive
#: (``pkmcheck.validate.problem.Problem``), opaque to the declaration.
EnclosureProblem = Any

__all__ = [
    "BUILTIN",
    "SPATIAL",
    "TIMED",
    "Check",
    "Family",
    "Leaves",
    "Margin",
    "Severity",
    "Timed",
    "check_of",
    "checks",
    "declared",
    "kinds",
    "registered",
    "timed_kinds",
]

Severity = Literal["error", "warning"]
Axis = Literal["rho1", "rho2", "rho3"]
_AXES: tuple[Axis, ...] = ("rho1", "rho2", "rho3")
#: How close the worst-value search gets to a check's extreme (validate/worst.py):
#: ``absolute`` 1e-6 of the margin; ``reach``, ``serial`` and ``speed`` relative to the
#: reported distance, ``β`` or speed; ``relative`` 1e-6 of the quantity (the λ checks,
#: whose search minimizes the quantity itself, :attr:`Check.objective`).
Tolerance = Literal["absolute", "reach", "serial", "speed", "relative"]
#: What the worst-value search minimizes: the smallest of the check's margins, ``λ_1``,
#: or ``−λ_2`` (the λ margins flatten as λ grows, so their precision would not carry).
Objective = Literal["margin", "lam1", "-lam2"]
#: How a check is evaluated: ``path``, margins enclosed along the curves by the validation
#: (rows in ``g_lo``, ``g_hi``); ``timed``, peaks evaluated by the planner model along the
#: program's timing (no row).
Family = Literal["path", "timed"]
#: What a violated check means for the part (the headline's words, :mod:`pkmcheck.verdict`):
#: ``table``, the path leaves the XY table (the useful workspace); ``z_travel``, Z leaves
#: its travel; ``None``, neither (a speed, a check of its own).
Leaves = Literal["table", "z_travel"]


@dataclass(frozen=True, slots=True)
class Margin:
    """One margin of a check: one row of the enclosure arrays.

    ``name`` is the row's name in the C kernel (``ROW_<NAME>``, upper-cased);
    ``axis`` the joint it concerns; ``what`` what it bounds; ``side`` which of the
    check's bounds it is (0 lower, 1 upper: the words of :attr:`Check.sides`), or None.
    ``quantity`` and ``index`` name the point value the report gives as the worst value
    (a key of :func:`pkmcheck.validate.points.point_quantities`, and its row there for a
    per-leg or per-axis value; a check added at run time gives its own, :attr:`Check.value`,
    and these are not read); ``limit`` is the bound of the row for a machine, in the
    quantity's unit.
    """

    name: str
    axis: Axis | None
    what: str
    quantity: str
    index: int | None
    limit: Callable[[MachineNumbers], float]
    side: int | None = None


class DynamicsNumbers(Protocol):
    """What a timed check's limit reads of the controller's limits: the fields of
    :class:`pkmcheck.kinematics.machine.Dynamics` (a protocol, as above)."""

    @property
    def joint_max_velocity(self) -> tuple[float, float, float]: ...  # mm/s

    @property
    def joint_max_acceleration(self) -> tuple[float, float, float]: ...  # mm/s²


@dataclass(frozen=True, slots=True)
class Timed:
    """What the planner model evaluates for a timed check.

    ``quantity`` names the joints' peaks and over-limit windows of
    :class:`pkmcheck.planner.joints.JointPeaks` (``velocity`` and ``velocity_over``);
    ``peaks`` the report's per-motion column of them (a field of
    :class:`pkmcheck.report.Timing`); ``limit`` the controller's per-joint limits,
    ``(ρ_1, ρ_2, ρ_3)`` in the check's unit, and ``limits`` the name of that field of
    the report's ``timing.dynamics`` (the page reads it); ``hold_feed``: whether a
    violation says the feed at which the worst motion's cruise holds the limit.
    """

    quantity: Literal["velocity", "acceleration"]
    peaks: str
    limits: str
    limit: Callable[[DynamicsNumbers], tuple[float, float, float]]
    hold_feed: bool = False


@dataclass(frozen=True, slots=True)
class Check:
    """One check: what a violation's ``kind`` names.

    Parameters
    ----------
    kind, severity, unit
        The report's ``kind`` and ``severity``; the unit of its worst value and limit
        (``mm``, ``mm/min``, ``mm/s``, ``mm/s²``, or ``""``: dimensionless).
    label
        What the check asks, in a few words (the page's table, the docs).
    words
        What a violation means on the shop floor, when the path stays over the table
        (the headline, :mod:`pkmcheck.verdict`); ``""``: the kind itself is said.
    leaves
        What a violation says of the path (:data:`Leaves`): ``table``, that it leaves the
        XY table; ``z_travel``, that Z leaves its travel; ``None``, neither.
    message
        The first clause of a violation's message, a :meth:`str.format` template over
        ``leg`` (1 or 2), ``axis``, ``worst``, ``limit``, ``feed``, ``max_feed`` (each
        printed to 4 decimals or 6 significant digits), ``bound`` (the limit as Python
        prints it) and ``side`` (the words of the violated bound, :attr:`sides`). A timed
        check's templates get ``axis``, ``worst``, ``limit`` and ``max_feed`` printed to 4
        significant digits, ``max_feed`` to the mm/min.
    event
        The same for an event, without the worst value and the place.
    margins
        Its rows, in order (``row`` numbers them; the built-in checks' rows are fixed);
        none for a timed check.
    rows
        The first and one past the last of its rows in the enclosure arrays.
    needs_legs
        Whether it is decided on the mechanism only (both legs in reach; ``False``:
        reach itself, and the Z travel, which needs no legs).
    sides
        The words of its lower and upper bound, for ``side`` in the messages.
    tolerance, objective
        How the worst-value search treats it: :data:`Tolerance`, and what it minimizes
        (``margin``: the smallest of its margins; ``lam1``: ``λ_1``; ``-lam2``: ``−λ_2``).
    bound, value
        For a check added at run time only: its enclosure over pieces,
        ``bound(problem, m, s0, s1) -> (lo, hi)`` with ``lo``, ``hi`` ``(len(margins), n)``
        (``m`` the pieces' motions, or None for one piece per motion), and its value at
        points, ``value(problem, m, s) -> (len(margins), n)`` in its unit.
    family, timed
        :data:`Family`: ``path`` (margin rows) or ``timed`` (evaluated by the planner
        model, no row); for a timed check, what the planner model evaluates (:class:`Timed`).
    """

    kind: str
    severity: Severity
    unit: str
    label: str
    message: str
    event: str
    margins: tuple[Margin, ...]
    rows: tuple[int, int] = (0, 0)
    needs_legs: bool = True
    sides: tuple[str, str] | None = None
    tolerance: Tolerance = "absolute"
    objective: Objective = "margin"
    bound: Callable[[EnclosureProblem, Any, Any, Any], tuple[Any, Any]] | None = None
    value: Callable[[EnclosureProblem, Any, Any], Any] | None = None
    compiled: bool = field(default=False)
    words: str = ""
    leaves: Leaves | None = None
    family: Family = "path"
    timed: Timed | None = None


# The thresholds live with the validation's constants; read there when a limit is asked.
def _serial(st: MachineNumbers) -> float:
    return SERIAL_THRESHOLD


def _parallel(st: MachineNumbers) -> float:
    return PARALLEL_THRESHOLD


def _legs(name: str, what: str, quantity: str, limit: Callable[[MachineNumbers, int], float],
          side: int | None = None, n: int = 2) -> tuple[Margin, ...]:
    """The margins of one per-leg bound, leg 1 to leg ``n``."""

    def one(i: int) -> Margin:
        return Margin(f"{name}_{i}", _AXES[i], what.format(i=i + 1), quantity, i,
                      lambda st: limit(st, i), side)

    return tuple(one(i) for i in range(n))


def _speed(i: int) -> Margin:
    """The margin of the speed of joint ``i`` (ρ_1, ρ_2, ρ_3)."""
    axis = _AXES[i]
    return Margin(f"speed_{i}", axis, f"|{axis}'| <= max", "speed", i,
                  lambda st: float(st.vmax[i]))


def _limit_lo(st: MachineNumbers, i: int) -> float:
    return float(st.limits[i, 0])


def _limit_hi(st: MachineNumbers, i: int) -> float:
    return float(st.limits[i, 1])


def _joint_limits(n: int = 2) -> tuple[Margin, ...]:
    """ρ_1 ≥ lo, ρ_1 ≤ hi, ρ_2 ≥ lo, ρ_2 ≤ hi (… for ``n`` legs): the C kernel writes a
    leg's two rows together."""
    lo = _legs("rho_lo", "rho{i} >= low", "rho", _limit_lo, 0, n)
    hi = _legs("rho_hi", "rho{i} <= high", "rho", _limit_hi, 1, n)
    return tuple(m for i in range(n) for m in (lo[i], hi[i]))


def _reach(n: int = 2) -> tuple[Margin, ...]:
    return _legs("reach", "leg {i} reach |n{i}| <= L{i}", "n",
                 lambda st, i: float(st.lengths[i]), n=n)


def _serial_margins(n: int = 2) -> tuple[Margin, ...]:
    return _legs("serial", "leg {i} |cos(theta{i} - alpha{i})| >= beta_min", "beta",
                 lambda st, i: _serial(st), n=n)


#: The built-in checks, in the order the report lists kinds. Their rows (``rows``) are the
#: C kernel's, in the order of the enclosure arrays: reach (0, 1), serial singularity
#: (2, 3), joint limits (4-7), λ_min (8), λ_max (9), parallel singularity (10), Z travel
#: (11, 12), joint speeds (13-15).
BUILTIN: tuple[Check, ...] = (
    Check(
        "unreachable", "error", "mm", "the legs reach the point in their working modes",
        "leg {leg} cannot reach: distance to its rail {worst} mm > L = {limit} mm",
        "leg {leg} cannot reach (distance to its rail > L = {limit} mm)",
        _reach(),
        rows=(0, 2), needs_legs=False, tolerance="reach", compiled=True,
        words="a leg cannot reach the path", leaves="table",
    ),
    Check(
        "joint_limit", "error", "mm", "joints within the joint limits (the useful zone)",
        "{axis} = {worst} mm {side} limit {limit} mm",
        "{axis} {side} limit {limit} mm",
        _joint_limits(),
        rows=(4, 8), sides=("below its lower", "above its upper"), compiled=True,
        words="an actuator runs past its travel", leaves="table",
    ),
    Check(
        "lambda_min", "error", "", "lambda_1 above lambda_min",
        "lambda1 = {worst} not above lambda_min = {limit}",
        "lambda1 not above lambda_min = {limit}",
        (Margin("lambda_min", None, "1 - lambda_min^2 sigma_max(J^-1)^2 >= 0", "lam1", None,
                lambda st: float(st.lam_bounds[0])),),
        rows=(8, 9), tolerance="relative", objective="lam1", compiled=True,
        words="the table moves too slowly for its actuators (λ₁ too small)", leaves="table",
    ),
    Check(
        "lambda_max", "error", "", "lambda_2 below lambda_max",
        "lambda2 = {worst} not below lambda_max = {limit}",
        "lambda2 not below lambda_max = {limit}",
        (Margin("lambda_max", None, "lambda_max^2 sigma_min(J^-1)^2 - 1 >= 0", "lam2", None,
                lambda st: float(st.lam_bounds[1])),),
        rows=(9, 10), tolerance="relative", objective="-lam2", compiled=True,
        words="the actuators amplify speed too much (λ₂ too large)", leaves="table",
    ),
    Check(
        "parallel_singularity", "error", "", "no parallel singularity, tau kept",
        "near a parallel singularity: tau * det A / (L1 L2) = {worst} < {bound}",
        "near a parallel singularity (tau * det A / (L1 L2) < {bound})",
        (Margin("parallel", None, "tau * det A / (L1 L2) >= delta_min", "delta", None,
                _parallel),),
        rows=(10, 11), compiled=True,
        words="the legs line up (a singular posture)", leaves="table",
    ),
    Check(
        "serial_singularity", "error", "", "no serial singularity",
        "leg {leg} near a serial singularity: |cos(theta - alpha)| = {worst} < {bound}",
        "leg {leg} near a serial singularity (|cos(theta - alpha)| < {bound})",
        _serial_margins(),
        rows=(2, 4), tolerance="serial", compiled=True,
        words="a leg stands square to its rail (a singular posture)", leaves="table",
    ),
    Check(
        "z_limit", "error", "mm", "Z within its travel",
        "z = {worst} mm (machine) {side} {limit} mm",
        "z {side} {limit} mm",
        (
            Margin("z_lo", "rho3", "z >= z_min", "z", None,
                   lambda st: float(st.limits[2, 0]), 0),
            Margin("z_hi", "rho3", "z <= z_max", "z", None,
                   lambda st: float(st.limits[2, 1]), 1),
        ),
        rows=(11, 13), needs_legs=False,
        sides=("below the Z travel minimum", "above the Z travel maximum"), compiled=True,
        words="Z leaves its travel", leaves="z_travel",
    ),
    Check(
        "joint_speed", "warning", "mm/min", "joint speeds at the programmed feed",
        "{axis} speed {worst} mm/min exceeds its maximum {limit} mm/min at feed {feed} "
        "mm/min; the actuators hold {max_feed} mm/min",
        "{axis} speed above its maximum {limit} mm/min",
        (_speed(0), _speed(1), _speed(2)),
        rows=(13, 16), tolerance="speed", compiled=True,
        words="the actuators cannot hold the programmed feed",
    ),
)

#: The checks of the joints' timed motion (docs/timing.md): evaluated by the planner model
#: along the program's timing (:mod:`pkmcheck.timed`), no margin row; warnings, since in
#: world mode LinuxCNC's planner holds the Cartesian axes to their limits and lets the
#: joints exceed theirs (whether the drives follow is the machine's affair).
TIMED: tuple[Check, ...] = (
    Check(
        "joint_velocity", "warning", "mm/s",
        "joint velocities under LinuxCNC's planner within [JOINT_n]MAX_VELOCITY",
        "{axis} velocity {worst} mm/s exceeds its limit {limit} mm/s "
        "(the feed that holds: {max_feed} mm/min)",
        "{axis} velocity above its limit {limit} mm/s",
        (), words="the actuators run faster than their drives allow", family="timed",
        timed=Timed("velocity", "peak_velocity", "joint_max_velocity",
                    lambda d: d.joint_max_velocity, hold_feed=True),
    ),
    Check(
        "joint_acceleration", "warning", "mm/s²",
        "joint accelerations under LinuxCNC's planner within [JOINT_n]MAX_ACCELERATION",
        "{axis} acceleration {worst} mm/s² exceeds its limit {limit} mm/s²",
        "{axis} acceleration above its limit {limit} mm/s²",
        (), words="the actuators accelerate harder than their drives allow",
        family="timed",
        timed=Timed("acceleration", "peak_acceleration", "joint_max_acceleration",
                    lambda d: d.joint_max_acceleration),
    ),
)

#: The checks of a spatial mechanism (three coupled joints, no separate Z slide): the
#: built-in kinds, words and severities with three legs' rows, in the report's order,
#: without ``z_limit`` (planar only: ρ_3 is a leg of the mechanism, bounded by
#: ``joint_limit``). ``lambda_max`` bounds the greatest factor (λ_3). Their rows are
#: numbered in this order; no compiled kernel reads them (:mod:`pkmcheck.validate.spatial`).
def _spatial() -> tuple[Check, ...]:
    three = {"unreachable": _reach(3), "joint_limit": _joint_limits(3),
             "serial_singularity": _serial_margins(3)}
    out: list[Check] = []
    first = 0
    for c in BUILTIN:
        if c.kind == "z_limit":
            continue
        margins = three.get(c.kind, c.margins)
        out.append(replace(c, margins=margins, rows=(first, first + len(margins)),
                           compiled=False))
        first += len(margins)
    return tuple(out)


SPATIAL: tuple[Check, ...] = _spatial()

#: The checks in force: the built-in ones, then those :func:`registered` (in order).
_checks: list[Check] = list(BUILTIN)
#: How many times the checks in force changed: the tables made of them
#: (:func:`pkmcheck.validate.layout.layout`) are made again when it moves. Read, never
#: written, outside this module.
generation = 0


def checks() -> tuple[Check, ...]:
    """The path checks in force (those the validation encloses), in the order the report
    lists kinds."""
    return tuple(_checks)


def kinds() -> tuple[str, ...]:
    """The kinds of the path checks in force, in the order the report lists them (the
    kinds of a report's ``violations``)."""
    return tuple(c.kind for c in _checks)


def timed_kinds() -> tuple[str, ...]:
    """The kinds of the timed checks (the report's ``timing.violations``)."""
    return tuple(c.kind for c in TIMED)


def declared() -> tuple[Check, ...]:
    """Every check in force: the path checks, then the timed ones (the kinds of the
    report's events, in the order events of one motion are listed)."""
    return (*_checks, *TIMED)


def check_of(kind: str) -> Check:
    """The check of ``kind``, of either family; ``KeyError`` for a kind no check has."""
    for c in declared():
        if c.kind == kind:
            return c
    raise KeyError(kind)


def n_rows() -> int:
    """How many margin rows the checks in force have."""
    return max(c.rows[1] for c in _checks)


def _page_entry(c: Check) -> dict[str, Any]:
    """What the page knows of a check: its words, unit, severity, family and, for a timed
    one, the report's fields of its peaks and limits (the page's charts)."""
    entry: dict[str, Any] = {"label": c.label, "unit": c.unit, "severity": c.severity,
                             "family": c.family, "leaves": c.leaves, "words": c.words}
    if c.timed is not None:
        entry |= {"peaks": c.timed.peaks, "limits": c.timed.limits}
    return entry


def page_table() -> str:
    """The text of the page's ``service/static/checks.js``: every built-in check (path and
    timed) by kind, with its label, unit, severity, family, what it says of the path
    (``leaves``), its shop-floor words and, for a timed check, the report's fields of its
    peaks and limits (``scripts/gen_checks.py`` writes it; a test holds the checked-in
    file to this function)."""
    rows = [f"  {json.dumps(c.kind)}: {json.dumps(_page_entry(c), ensure_ascii=False)},"
            for c in (*BUILTIN, *TIMED)]
    return "\n".join([
        "// The checks by kind (words, unit, severity, family...), for the page's tables",
        "// and charts. Generated from pkmcheck.checks by scripts/gen_checks.py: do not edit.",
        '"use strict";',
        "const CHECKS = Object.freeze({",
        *rows,
        "});",
        "",
    ])


@contextmanager
def registered(check: Check) -> Iterator[Check]:
    """Add ``check`` to the checks in force for the ``with`` block; yields it as placed.

    Its rows are numbered after every row in force (the C kernel's come first and are
    fixed); it needs ``bound`` and ``value``, the ``path`` family, and a kind no other
    check (of either family) has.
    """
    if check.bound is None or check.value is None:
        raise ValueError(f"check {check.kind!r}: a check added at run time needs bound and value")
    if check.family != "path":
        raise ValueError(f"check {check.kind!r}: only a path check is added at run time")
    if any(c.kind == check.kind for c in declared()):
        raise ValueError(f"check {check.kind!r} is already declared")
    first = n_rows()
    placed = Check(**{f: getattr(check, f) for f in Check.__dataclass_fields__
                      if f not in ("rows", "compiled")},
                   rows=(first, first + len(check.margins)), compiled=False)
    global generation
    _checks.append(placed)
    generation += 1
    try:
        yield placed
    finally:
        _checks.remove(placed)
        generation += 1

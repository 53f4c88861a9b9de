"""One design's figures: its useful zone, inscribed square, λ ranges and the programs
that fit on it (what a Dask task computes)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from pkmcheck.design.grid import Design
from pkmcheck.errors import MachineError

__all__ = ["NO_PROGRAMS", "DesignResult", "ProgramSet", "evaluate_design", "evaluate_designs"]


@dataclass(frozen=True)
class ProgramSet:
    """The programs a sweep places on every design: ``(name, source)`` pairs (sent to the
    workers once)."""

    programs: tuple[tuple[str, bytes], ...] = ()


@dataclass(frozen=True)
class DesignResult:
    """A design's figures, in the mechanism's base frame (mm).

    Attributes
    ----------
    design
        The design.
    status
        ``"ok"``; ``"unverified"`` when the zone search found a square it could not
        verify; or ``"no useful zone: REASON"``.
    zone_side
        Side of the useful zone (the joint-space square), mm; 0 without one.
    square_side, square_center
        The inscribed square of the useful workspace: side and centre, mm (0 and NaN
        without a zone).
    lambda_inscribed : (min λ_1, max λ_2)
        Over the inscribed square (NaN without a zone).
    lambda_workspace : (min λ_1, max λ_2)
        Over the useful workspace (NaN without a zone).
    programs_fit
        The names of the programs that fit (``pkmcheck fit``'s answer ``fits``).
    """

    design: Design
    status: str
    zone_side: float
    square_side: float
    square_center: tuple[float, float]
    lambda_inscribed: tuple[float, float]
    lambda_workspace: tuple[float, float]
    programs_fit: tuple[str, ...]

    @property
    def has_zone(self) -> bool:
        """A useful zone with an inscribed square of positive side."""
        return not self.status.startswith("no useful zone")

    @property
    def lambda_ratio(self) -> float:
        """``max λ_2 / min λ_1`` over the inscribed square (≥ 1; NaN without a zone): how
        unequal the table's speeds are for unit joint speeds, whatever their scale."""
        lo, hi = self.lambda_inscribed
        return hi / lo if self.has_zone and lo > 0 else math.nan


#: No program to place.
NO_PROGRAMS = ProgramSet()

_NAN2 = (math.nan, math.nan)


def _no_zone(design: Design, reason: str) -> DesignResult:
    return DesignResult(design, f"no useful zone: {reason}", 0.0, 0.0, _NAN2, _NAN2, _NAN2, ())


def evaluate_design(design: Design, programs: ProgramSet = NO_PROGRAMS) -> DesignResult:
    """The useful zone of ``design`` and the programs of ``programs`` that fit on it.

    The zone is :func:`pkmcheck.zone.useful_zone`'s (cached per geometry in the process,
    the shipped one for an unchanged preset), the fits :func:`pkmcheck.fit.fit_program`'s
    (the offset searched from the machine's own G54). A design without a useful zone is
    a result that says so, not an error.
    """
    from pkmcheck.fit import fit_program
    from pkmcheck.zone import useful_zone

    try:
        zone = useful_zone(design.machine)
    except MachineError as exc:
        return _no_zone(design, exc.detail)
    square = zone.inscribed_square
    if zone.zone.side <= 0 or square.side <= 0 or not math.isfinite(zone.lambda_inscribed[0]):
        return _no_zone(design, "no joint values where it assembles within its modes and "
                        "lambda bounds")
    fits = tuple(
        name for name, source in programs.programs
        if fit_program(source, design.machine, name=name).fits
    )
    return DesignResult(
        design=design,
        status="ok" if zone.verified else "unverified",
        zone_side=zone.zone.side,
        square_side=square.side,
        square_center=square.center,
        lambda_inscribed=zone.lambda_inscribed,
        lambda_workspace=zone.lambda_workspace,
        programs_fit=fits,
    )


def evaluate_designs(designs: Sequence[Design], programs: ProgramSet = NO_PROGRAMS
                     ) -> list[DesignResult]:
    """:func:`evaluate_design` for each design of a chunk (one Dask task)."""
    return [evaluate_design(d, programs) for d in designs]

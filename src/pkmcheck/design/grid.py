"""The designs of a sweep: ranges of parameters, varied from base machines.

A range is ``START:STOP:COUNT`` (``COUNT`` values evenly spaced from ``START`` to ``STOP``,
both included, as :func:`numpy.linspace`) or one value ``V``. The parameters:

========================  ====================================================  ======
parameter                 what it sets on the base machine                      unit
========================  ====================================================  ======
``length``                both legs' length ``L_1 = L_2``                        mm
``rail_distance``         ``|O_2 − O_1|``: rail 2's origin moved along the       mm
                          base's direction from ``O_1`` to ``O_2``
``rail_bearing_deg``      the direction of ``O_2 − O_1`` from the x axis: rail   degree
                          2's origin turned about ``O_1``
``rail_angle_deg``        ``α_2``, the direction of rail 2 (rail 1 keeps its)   degree
``lambda_min``            ``λ_min``, the lower velocity-amplification bound     —
``lambda_max``            ``λ_max``, the upper bound                            —
========================  ====================================================  ======

A parameter not given keeps each base's own value. The designs are every combination of
the bases and the given ranges (their Cartesian product), built from whole arrays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pkmcheck.arrays import FloatArray
from pkmcheck.errors import OptionError
from pkmcheck.kinematics.machine import MIN_LAMBDA_ROOM, MachineDescription, machine_from_mapping

__all__ = [
    "MAX_DESIGNS",
    "PARAMETERS",
    "Design",
    "ParameterRange",
    "build_designs",
    "parse_range",
]

#: The swept parameters, in the order of the table's columns, with the option that
#: names each in messages.
PARAMETERS: tuple[tuple[str, str], ...] = (
    ("length", "--length"),
    ("rail_distance", "--rail-distance"),
    ("rail_bearing_deg", "--rail-bearing-deg"),
    ("rail_angle_deg", "--rail-angle-deg"),
    ("lambda_min", "--lambda-min"),
    ("lambda_max", "--lambda-max"),
)

#: Most designs one sweep may hold: each costs about a second of zone computation on a
#: core, so this is hours of a small cluster, and beyond it a typo (a count of 1000
#: instead of 10) rather than a plan.
MAX_DESIGNS = 10_000

#: Parameters that must be positive (lengths, bounds); an angle may be anything finite.
_POSITIVE = {"length", "rail_distance", "lambda_min", "lambda_max"}


@dataclass(frozen=True)
class ParameterRange:
    """``count`` values from ``start`` to ``stop``, both included.

    Attributes
    ----------
    parameter
        One of the names of :data:`PARAMETERS`.
    start, stop
        The first and last value (mm, degrees or dimensionless, as the parameter).
    count
        How many values, ≥ 1 (with 1, ``start`` alone, which must equal ``stop``).
    """

    parameter: str
    start: float
    stop: float
    count: int

    @property
    def values(self) -> FloatArray:
        """(count,) the values, evenly spaced."""
        return np.linspace(self.start, self.stop, self.count)


def _option(parameter: str) -> str:
    return dict(PARAMETERS)[parameter]


def parse_range(parameter: str, text: str) -> ParameterRange:
    """Read ``START:STOP:COUNT`` or ``V`` for ``parameter``.

    Raises
    ------
    OptionError
        Naming the parameter's option when the text is not a range, the count is < 1,
        the bounds are reversed, a value is not finite, or a length or λ bound is ≤ 0.
    """
    option = _option(parameter)
    parts = text.strip().split(":")
    if len(parts) == 1:
        parts = [parts[0], parts[0], "1"]
    if len(parts) != 3:
        raise OptionError(option, f"expected START:STOP:COUNT or one value, got {text!r}")
    try:
        start, stop = float(parts[0]), float(parts[1])
    except ValueError:
        raise OptionError(option, f"expected numbers for START and STOP, got {text!r}") from None
    try:
        count = int(parts[2])
    except ValueError:
        raise OptionError(option, f"expected a whole number for COUNT, got {parts[2]!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise OptionError(option, f"expected finite values, got {text!r}")
    if count < 1:
        raise OptionError(option, f"COUNT must be at least 1, got {count}")
    if start > stop:
        raise OptionError(option, f"bounds reversed: START {start:g} > STOP {stop:g}")
    if count == 1 and start != stop:
        raise OptionError(option, f"COUNT 1 takes one value, but START {start:g} != STOP "
                          f"{stop:g}")
    if parameter in _POSITIVE and start <= 0:
        raise OptionError(option, f"must be > 0, got {start:g}")
    return ParameterRange(parameter, start, stop, count)


@dataclass(frozen=True)
class Design:
    """One machine of a sweep, and the parameter values it was built with.

    Attributes
    ----------
    index
        Its row in the sweep (0-based).
    base
        The name of the base machine it varies.
    machine
        The machine description (``joint_limits`` and ``table_origin`` left to the zone).
    length : (L_1, L_2)
        Leg lengths, mm.
    rail_distance
        ``|O_2 − O_1|``, mm.
    rail_bearing_deg
        The direction of ``O_2 − O_1`` from the x axis, degrees.
    rail_angle_deg
        ``α_2``, degrees.
    lambda_bounds : (λ_min, λ_max)
    """

    index: int
    base: str
    machine: MachineDescription
    length: tuple[float, float]
    rail_distance: float
    rail_bearing_deg: float
    rail_angle_deg: float
    lambda_bounds: tuple[float, float]


def _base_values(base: MachineDescription) -> dict[str, float]:
    o1, o2 = (np.asarray(leg.rail_origin, dtype=np.float64) for leg in base.legs)
    return {
        "length": float(base.legs[0].length),
        "rail_distance": float(np.hypot(*(o2 - o1))),
        "rail_bearing_deg": math.degrees(math.atan2(o2[1] - o1[1], o2[0] - o1[0])),
        "rail_angle_deg": base.legs[1].angle_deg,
        "lambda_min": float(base.lambda_bounds[0]),
        "lambda_max": float(base.lambda_bounds[1]),
    }


def _check_bases(bases: Sequence[MachineDescription]) -> None:
    if not bases:
        raise OptionError("--machine", "a sweep needs at least one base machine")
    for base in bases:
        if base.morphology != "prr2":
            raise OptionError("--machine", f"machine {base.name!r} is {base.morphology!r}; "
                              "a design sweep varies the legs of a 'prr2' machine")
        if base.joint_limits is not None:
            raise OptionError("--machine", f"machine {base.name!r} gives its own joint "
                              "limits; a design sweep computes each design's useful zone "
                              "(give 'joint_limits': null)")


def _check_lambda(ranges: Mapping[str, ParameterRange], bases: Sequence[MachineDescription]
                  ) -> None:
    """λ_min below λ_max, with the room a zone needs, for every combination."""
    for base in bases:
        own = _base_values(base)
        lo = ranges["lambda_min"].stop if "lambda_min" in ranges else own["lambda_min"]
        hi = ranges["lambda_max"].start if "lambda_max" in ranges else own["lambda_max"]
        if hi < lo * (1.0 + MIN_LAMBDA_ROOM):
            option = "--lambda-min" if "lambda_min" in ranges else "--lambda-max"
            raise OptionError(option, f"lambda_min {lo:g} must stay below lambda_max {hi:g} "
                              f"(by a factor {1 + MIN_LAMBDA_ROOM:g}) on machine {base.name!r}")


def build_designs(
    bases: Sequence[MachineDescription], ranges: Sequence[ParameterRange]
) -> list[Design]:
    """Every combination of a base machine and the ranges' values.

    Parameters
    ----------
    bases
        ``prr2`` machines without explicit joint limits.
    ranges
        At most one range per parameter; a parameter without one keeps each base's value.

    Returns
    -------
    list of Design
        Base by base, then the parameters in the order of :data:`PARAMETERS`, the last
        varying fastest. A design equal to its base keeps the base's name (a preset's
        shipped zone is then the one used); the others are named ``BASE-INDEX``.

    Raises
    ------
    OptionError
        Naming the option of a repeated parameter, reversed λ bounds, a base that cannot
        be varied, or more than :data:`MAX_DESIGNS` designs.
    MachineError
        When a combination is not a valid machine (the field named).
    """
    _check_bases(bases)
    by_name: dict[str, ParameterRange] = {}
    for r in ranges:
        if r.parameter in by_name:
            raise OptionError(_option(r.parameter), "given twice")
        by_name[r.parameter] = r
    _check_lambda(by_name, bases)
    total = len(bases) * math.prod(r.count for r in by_name.values())
    if total > MAX_DESIGNS:
        raise OptionError(_option(next(iter(by_name))) if by_name else "--machine",
                          f"the ranges make {total:,} designs; at most {MAX_DESIGNS:,}")
    designs: list[Design] = []
    for base in bases:
        own = _base_values(base)
        axes = [by_name[p].values if p in by_name else np.array([own[p]]) for p, _ in PARAMETERS]
        grid = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
        for row in grid:
            designs.append(_design(len(designs), base, own, row))
    return designs


def _design(index: int, base: MachineDescription, own: Mapping[str, float], row: FloatArray
            ) -> Design:
    length, distance, bearing, angle, lam_min, lam_max = (float(v) for v in row)
    data = base.model_dump(mode="json")
    legs = data["legs"]
    o1 = np.asarray(base.legs[0].rail_origin, dtype=np.float64)
    o2 = np.asarray(base.legs[1].rail_origin, dtype=np.float64)
    if bearing != own["rail_bearing_deg"]:
        turn = math.radians(bearing)
        o2 = o1 + distance * np.array([math.cos(turn), math.sin(turn)])
        legs[1]["rail_origin"] = [float(o2[0]), float(o2[1])]
    elif distance != own["rail_distance"]:
        if own["rail_distance"] == 0:
            raise OptionError("--rail-distance", f"machine {base.name!r} has both rails "
                              "through one point: no direction to move rail 2 along (give "
                              "--rail-bearing-deg)")
        # the base's own direction from O_1 to O_2, scaled (no rounding of a turn)
        o2 = o1 + (o2 - o1) * (distance / own["rail_distance"])
        legs[1]["rail_origin"] = [float(o2[0]), float(o2[1])]
    if length != own["length"]:
        legs[0]["length"] = legs[1]["length"] = length
    legs[1]["rail_angle_deg"] = angle
    data["lambda_bounds"] = [lam_min, lam_max]
    unchanged = all(float(v) == own[p] for v, (p, _) in zip(row, PARAMETERS, strict=True))
    name = base.name if unchanged else f"{base.name}-{index}"
    data["name"] = name
    machine = base if unchanged else machine_from_mapping(data, name=name)
    return Design(
        index=index,
        base=base.name,
        machine=machine,
        length=(float(machine.legs[0].length), float(machine.legs[1].length)),
        rail_distance=float(np.hypot(*(o2 - o1))),
        rail_bearing_deg=bearing,
        rail_angle_deg=angle,
        lambda_bounds=(lam_min, lam_max),
    )

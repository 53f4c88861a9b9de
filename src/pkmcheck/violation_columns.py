"""A report's violations as columns: what the events, the headline and the summary counts
read of them, as arrays rather than by walking tens of thousands of models.

The validation's writer (:func:`pkmcheck.validate.violations.violation_models`) builds the
models from arrays and hands them on as a :class:`ViolationList`, which keeps those arrays
beside the models; any other sequence of violations (a caller's list, the chunks of a
streamed program joined) has its columns read from the models by :func:`columns_of`,
with the same values.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from operator import attrgetter

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.report import Violation

__all__ = ["AXES", "ViolationColumns", "ViolationList", "axis_codes", "columns_of", "with_columns"]

#: The axes a violation names, by code: ``None`` (no joint) then ρ_1, ρ_2, ρ_3.
AXES: tuple[str | None, ...] = (None, "rho1", "rho2", "rho3")
_AXIS_CODE = {a: i for i, a in enumerate(AXES)}


@dataclass(frozen=True, eq=False)
class ViolationColumns:
    """The violations' fields the report's grouping reads, one entry per violation, in
    their order."""

    #: the kinds ``kind`` indexes
    kinds: tuple[str, ...]
    #: (n,) index into :attr:`kinds`
    kind: IntArray
    #: (n,) whether the violation's severity is ``error``
    error: BoolArray
    #: (n,) index into :data:`AXES`
    axis: IntArray
    #: (n,) 0-based motion and 1-based source line
    motion: IntArray
    line: IntArray
    #: (n,) worst value and the limit it violates (the check's unit)
    worst: FloatArray
    limit: FloatArray
    #: (n, 3) entry and exit points, program coordinates, mm
    p_from: FloatArray
    p_to: FloatArray


class ViolationList(list[Violation]):
    """Violations and the same as :class:`ViolationColumns` (``columns``), as the writer
    built them. Never changed once built: a copy or a join is a plain list, whose
    columns :func:`columns_of` reads from its models."""

    columns: ViolationColumns

    def __init__(self, violations: list[Violation], columns: ViolationColumns) -> None:
        super().__init__(violations)
        self.columns = columns


def columns_of(violations: Sequence[Violation]) -> ViolationColumns:
    """The columns of ``violations``: those a :class:`ViolationList` holds, or read from
    the models (C-level maps over them, each kind and axis coded by a dict)."""
    if isinstance(violations, ViolationList) and violations.columns.kind.size == len(violations):
        return violations.columns
    n = len(violations)
    kind_of = map(attrgetter("kind"), violations)
    kinds = tuple(dict.fromkeys(kind_of))
    code = {k: i for i, k in enumerate(kinds)}

    def ints(name: str) -> IntArray:
        return np.fromiter(map(attrgetter(name), violations), np.int64, n)

    def floats(name: str) -> FloatArray:
        return np.fromiter(map(attrgetter(name), violations), np.float64, n)

    def points(name: str) -> FloatArray:
        out: FloatArray = np.array(list(map(attrgetter(name), violations)),
                                   dtype=np.float64).reshape(n, 3)
        return out

    return ViolationColumns(
        kinds=kinds,
        kind=np.fromiter(map(code.__getitem__, map(attrgetter("kind"), violations)),
                         np.int64, n),
        error=np.fromiter(map("error".__eq__, map(attrgetter("severity"), violations)),
                          bool, n),
        axis=np.fromiter(map(_AXIS_CODE.__getitem__, map(attrgetter("axis"), violations)),
                         np.int64, n),
        motion=ints("motion"), line=ints("line"), worst=floats("worst"),
        limit=floats("limit"), p_from=points("from_"), p_to=points("to"),
    )


def axis_codes(axes: Sequence[str | None]) -> IntArray:
    """The codes (:data:`AXES`) of ``axes``."""
    return np.array([_AXIS_CODE[a] for a in axes], dtype=np.int64)


def with_columns(violations: Sequence[Violation]) -> ViolationList:
    """``violations`` as a :class:`ViolationList` (itself if it is one, its columns read
    once otherwise)."""
    if isinstance(violations, ViolationList) and violations.columns.kind.size == len(violations):
        return violations
    return ViolationList(list(violations), columns_of(violations))

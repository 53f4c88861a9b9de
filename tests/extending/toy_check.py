"""A check defined only here, as docs/extending.md adds one: the table point's Y is not
negative (``y_positive``: ``P_y ≥ 0`` in the mechanism's base frame, mm).

``P = table_origin + c · M_xy`` (``c`` the carrier sign) is affine in the machine point,
so ``P_y`` is a functional of the exact curve like ``ν_i``, ``t_i`` and ``z``: its range
over any piece of a line, an arc or a spline is exact (:func:`pkmcheck.curves.family_ranges`).
"""

from __future__ import annotations

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray
from pkmcheck.checks import Check, Margin
from pkmcheck.curves import Family, family_ranges
from pkmcheck.validate.problem import Problem


def _table_y(pb: Problem) -> Family:
    """``P_y`` along every motion of ``pb``: the functional ``c M_y + T0_y``."""
    w = np.array([[0.0], [pb.st.carrier], [0.0]])
    return Family.of(pb.curves, w, np.array([pb.st.table_origin[1]]))


def bound(
    pb: Problem, m: IntArray | None, s0: FloatArray, s1: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The margin ``P_y − 0`` over pieces ``[s0, s1]`` of motions ``m``: ``(1, n)`` lo, hi."""
    rg = family_ranges(_table_y(pb), pb.curves, m, s0, s1, second=False)
    return rg.lo, rg.hi


def value(pb: Problem, m: IntArray, s: FloatArray) -> FloatArray:
    """``P_y`` at points ``(m, s)``, ``(1, n)`` mm."""
    val, _ = _table_y(pb).values(pb.curves, m, s)
    return val


Y_POSITIVE = Check(
    "y_positive",
    "error",
    "mm",
    "the table point's Y is not negative",
    "table Y = {worst} mm below {limit} mm",
    "table Y below {limit} mm",
    (Margin("y_positive", None, "table y >= 0", "table_y", None, lambda st: 0.0),),
    needs_legs=False,
    words="the table point's Y goes negative",
    bound=bound,
    value=value,
)

"""The pieces one enclosure examines, and the ranges its sections share."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, clipped
from pkmcheck.curves import Ranges
from pkmcheck.validate.intervals import dq_range, q_of_nu, sq_range, take
from pkmcheck.validate.problem import Problem


@dataclass(frozen=True, eq=False)
class Pieces:
    """The pieces one call of :func:`enclose` examines, and what every section shares."""

    pb: Problem
    m: IntArray | None
    s0: FloatArray
    s1: FloatArray
    rg: Ranges
    arc: IntArray  # pieces on arcs
    points: bool
    #: ``(n,)``: both legs stay at least :data:`MV_REACH` inside their reach
    #: (``1 − ν_i² ≥ 1e-12``) on the piece, so the mean-value forms' derivative bounds
    #: (∝ ``(1 − ν²)^−3/2``) are finite and true, and the midpoint is a point of the
    #: mechanism. Elsewhere only the natural forms are used.
    mv_ok: BoolArray
    #: The functionals at the pieces' midpoints, ``(K, n)``, in refinement rounds (the
    #: mean-value forms); ``None`` otherwise.
    mid: FloatArray | None = None
    #: ``(n,)`` a lower bound of ``F / |M'|`` over each piece, 1/min, where it differs
    #: from the upper bound the joint speeds' lower margins use (splines, whose path
    #: speed varies): the margins' upper bounds use it, so that a piece is proven
    #: violating at the slowest advance it may have. ``None``: the same.
    fol_lo: FloatArray | None = None

    @cached_property
    def feeds(self) -> FloatArray:
        """``(n,)`` the feed of each piece's motion, mm/min (the speed along the path)."""
        return take(self.pb.feed, self.m)

    @cached_property
    def nu_sq(self) -> list[tuple[FloatArray, FloatArray]]:
        """Range of ``ν_i²`` of each leg (:func:`sq_range`), computed once: the reach,
        the σ bounds, the parallel singularity and the derivative of ``q`` use it."""
        return [sq_range(self.rg.lo[i], self.rg.hi[i]) for i in range(2)]

    @cached_property
    def beta_sq(self) -> list[tuple[FloatArray, FloatArray]]:
        """Range of ``β_i² = 1 − ν_i²`` of each leg, clipped to [0, 1] (the reach),
        computed once."""
        return [(np.maximum(1.0 - h, 0.0), clipped(1.0 - lo, 0.0, 1.0)) for lo, h in self.nu_sq]

    @cached_property
    def signed_beta(self) -> list[tuple[FloatArray, FloatArray]]:
        """Ranges of the signed ``β_i = σ_i √(1 − ν_i²)`` (ν clipped to the reach),
        computed once."""
        out = []
        for i, (b2l, b2h) in enumerate(self.beta_sq):
            b_l, b_h = np.sqrt(b2l), np.sqrt(b2h)
            out.append((b_l, b_h) if self.pb.st.modes[i] > 0 else (-b_h, -b_l))
        return out

    @cached_property
    def dq(self) -> list[tuple[FloatArray, FloatArray]]:
        """:func:`_dq_range` of each leg (the joint speeds' and σ's mean-value forms use
        it), computed once."""
        return [
            dq_range(self.rg, i, self.nu_sq[i], float(self.pb.st.modes[i])) for i in range(2)
        ]

    @cached_property
    def q_mid(self) -> list[FloatArray]:
        """``q_i`` of each leg at the pieces' midpoints (needs :attr:`mid`), computed once."""
        assert self.mid is not None
        return [q_of_nu(self.mid[i], float(self.pb.st.modes[i])) for i in range(2)]

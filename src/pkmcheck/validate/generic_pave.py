"""The bisection of the pavings that enclose margins with a mechanism's interval hooks
(the generic one, :mod:`pkmcheck.validate.generic`, and the spatial one,
:mod:`pkmcheck.validate.spatial`): what they read of a certification (:class:`PaveRun`),
the decision of a piece (the closed-form path's: proven at ≥ −ε, violated below −ε, the
kinds that need the mechanism only where both chains reach) and the halving of the
undecided pieces down to the floor (:func:`pave_pieces`)."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.checks import MachineNumbers
from pkmcheck.curves import Curves
from pkmcheck.validate.layout import Layout
from pkmcheck.validate.machine_numbers import DECISION_EPS, FLOOR_MM
from pkmcheck.validate.pave import Records
from pkmcheck.validate.problem import Problem

__all__ = ["PaveRun", "pave_pieces"]

#: Rounds of halving before the budget is spent (2⁻⁶⁰ of a motion is below any floor).
_MAX_ROUNDS = 60
#: Most pieces one round examines; beyond it the undecided pieces are reported.
_MAX_PIECES = 1 << 20


class PaveRun(Protocol):
    """What the paving and the violations read of one certification, whatever the
    mechanism's dimension (the spatial paving, :mod:`pkmcheck.validate.spatial`, runs
    the same bisection and writes its violations alike): the checks in force, the
    curves paved and their feeds, the numbers the declared limits read, and every
    margin's enclosure over pieces."""

    @property
    def lay(self) -> Layout: ...

    @property
    def curves(self) -> Curves: ...

    @property
    def feeds(self) -> FloatArray: ...

    @property
    def st(self) -> MachineNumbers: ...

    @property
    def pb(self) -> Problem | None: ...

    @property
    def reach_rows(self) -> BoolArray: ...

    @property
    def leg_rows(self) -> BoolArray: ...

    def enclose(self, idx: IntArray, s0: FloatArray, s1: FloatArray
                ) -> tuple[FloatArray, FloatArray]: ...


def _decide(run: PaveRun, lo: FloatArray, hi: FloatArray
            ) -> tuple[BoolArray, BoolArray, BoolArray]:
    """Per piece and row (each ``(n, rows)``): proven, violated, and whether both chains
    are proven to reach ``(n,)``; the kinds that need the mechanism are decided only
    where both chains reach, and there is nothing to report where one is proven not to."""
    reach_rows, leg_rows = run.reach_rows, run.leg_rows
    ok: BoolArray = np.ascontiguousarray((lo >= -DECISION_EPS).T)
    bad: BoolArray = np.ascontiguousarray((hi < -DECISION_EPS).T)
    reach_in: BoolArray = np.all(ok[:, reach_rows], axis=1)
    reach_out: BoolArray = np.any(bad[:, reach_rows], axis=1)
    bad[:, leg_rows] &= reach_in[:, None]
    ok[:, leg_rows] = (ok[:, leg_rows] & reach_in[:, None]) | reach_out[:, None]
    return ok, bad, reach_in


def pave_pieces(run: PaveRun, first: tuple[FloatArray, FloatArray] | None = None,
                idx: IntArray | None = None) -> tuple[Records, bool]:
    """Violating pieces ``(row, motion, s0, s1)`` of motions ``idx`` (every motion by
    default), and whether the budget ran out; ``first``: the enclosures ``(lo, hi)`` of
    those whole motions, when the caller has them (the first round's)."""
    curves = run.curves
    idx = np.arange(len(curves)) if idx is None else idx
    n = idx.size
    s0, s1 = np.zeros(n), np.ones(n)
    leg_rows = run.leg_rows
    open_: BoolArray = np.ones((n, run.lay.n_sub), dtype=bool)
    found: list[tuple[IntArray, IntArray, FloatArray, FloatArray]] = []
    capped = False
    for rnd in range(_MAX_ROUNDS):
        if rnd == 0 and first is not None:
            lo, hi = first
        else:  # a piece's rows decided on its parent stay decided: the open ones alone
            rows_of = getattr(run, "enclose_rows", None)
            lo, hi = (run.enclose(idx, s0, s1) if rows_of is None
                      else rows_of(idx, s0, s1, np.any(open_, axis=0)))
        ok, bad, reach_in = _decide(run, lo, hi)
        hit: BoolArray = open_ & bad
        open_ = np.asarray(open_ & ~ok & ~bad)
        floor = (s1 - s0) * curves.speed_bound[idx] <= FLOOR_MM
        at_floor: BoolArray = open_ & floor[:, None]
        at_floor[:, leg_rows] &= reach_in[:, None]
        hit |= at_floor
        open_[floor] = False
        r, c = np.nonzero(hit)
        found.append((c, idx[r], s0[r], s1[r]))
        live = indices(np.any(open_, axis=1))
        idx, s0, s1, open_ = idx[live], s0[live], s1[live], open_[live]
        if live.size == 0:
            break
        if 2 * live.size > _MAX_PIECES:
            break
        mid = 0.5 * (s0 + s1)
        idx = np.concatenate([idx, idx])
        s0, s1 = np.concatenate([s0, mid]), np.concatenate([mid, s1])
        open_ = np.concatenate([open_, open_])
    if idx.size:  # the budget is spent: what is still undecided is reported
        capped = True
        r, c = np.nonzero(open_)
        found.append((c, idx[r], s0[r], s1[r]))
    if not found:
        none = np.zeros(0, np.int64)
        return Records(none, none, np.zeros(0), np.zeros(0)), capped
    rows = [np.concatenate([f[k] for f in found]) for k in range(4)]
    return Records(rows[0].astype(np.int64), rows[1].astype(np.int64),
                   rows[2].astype(np.float64), rows[3].astype(np.float64)), capped

"""Certified validation of a program's motions on a spatial mechanism.

A spatial mechanism (:class:`~pkmcheck.mechanisms.spatial.SpatialMechanism`: three
coupled joints, the Orthoglide family) moves the base-frame point ``P = T + c·M`` of the
machine point ``M`` in X, Y and Z at once: there is no Z slide, ``ρ_3`` is a leg. Every
motion (lines, arcs in G17/G18/G19, helices, splines) is certified on its exact curve
(:mod:`pkmcheck.curves`) with the guarantee of the planar paving: nothing hides between
samples, and each stretch's entry and exit are known to :data:`FLOOR_MM` of path
(0.1 µm, the report promises 1 µm).

Enclosures over a piece ``[s0, s1]`` of a motion:

- ``M`` and ``M' = dM/ds``: the certified ranges of X, Y and Z of
  :func:`pkmcheck.curves.family_ranges` (exact on lines, natural ∩ mean-value forms on
  arcs and helices in any plane, Bernstein ranges on splines), so the piece's points
  ``P`` lie in an axis-aligned box and their ``s``-derivatives in another;
- every position margin (reach, joint limits, λ_1 above λ_min, λ_3 below λ_max, the
  serial and parallel singularity thresholds) over the box:
  :meth:`~pkmcheck.mechanisms.spatial.SpatialMechanism.box_bounds`;
- the joints intersected with their mean-value form ``ρ(mid) ± h·max|dρ/ds|``, where the
  whole box is within reach (there ``ρ`` is differentiable along the piece and
  ``dρ/ds = J⁻¹(P)·c·M'`` lies in
  :meth:`~pkmcheck.mechanisms.spatial.SpatialMechanism.rate_bounds` of the two boxes):
  exact on lines of a linear mechanism, quadratic convergence otherwise;
- the joint speeds at the programmed feed ``F``: ``|ρ̇_i| = |dρ_i/ds|·F/|M'(s)|``, its
  upper bound dividing by the least path speed of the piece, its lower bound by the
  greatest (:func:`pkmcheck.validate.generic.path_speeds`); where the path speed may
  vanish (a spline's cusp) the upper bound is also ``F·max|J⁻¹(P)·d|`` over unit-box
  ``d`` (the point moves at most at ``F``).

The decision and the bisection are the generic paving's
(:func:`pkmcheck.validate.generic.pave_pieces`, vectorised over every undecided piece
at once): a margin is proven where its lower bound is ≥ −ε
(:data:`DECISION_EPS`), violated where its upper bound is < −ε; an undecided piece is
halved down to :data:`FLOOR_MM` of path, where it counts as violating. The kinds that
need the mechanism are decided only where every leg is proven to reach, and are not
reported where one is proven not to. The checks are :data:`pkmcheck.checks.SPATIAL`:
the planar kinds, words and severities with three legs' rows, no ``z_limit`` (ρ_3 is a
joint, bounded by ``joint_limit``); the violations are written by the generic path's
writer (:func:`pkmcheck.validate.generic.write_violations`, the planar templates).

The modules, by role:

- :mod:`~pkmcheck.validate.spatial_enclose`: the enclosures above, over pieces;
- :mod:`~pkmcheck.validate.spatial_fast`: the fast pass. Straight motions are first
  accepted without building their curves: a grid of cubic tiles over the program's
  extent, each padded far beyond the rounding of its index and enclosed once (a line
  whose ends lie in a 2×2×2 block of proven tiles lies in the block, a segment being in
  its ends' box; its speeds are at most ``F·‖m_i‖`` over the block, ``m_i`` row ``i``
  of ``J⁻¹``, or that failing ``F·|J⁻¹ u|_i`` with its direction ``u``), the other lines
  as the box of their ends. The fast pass only ever accepts; the rest
  are paved. On an Orthoglide it is compiled
  (:mod:`~pkmcheck.validate.spatial_kernel`, ``_spatial.c``);
- :mod:`~pkmcheck.validate.spatial_search`: worst values and the summary's extremes,
  certified by a branch and bound on the same enclosures: a value attained at a point
  of the stretch (of the program), and the least lower bound of the pieces left, refined
  until the two are within ``TOL_ABS`` (1e-6 mm for joints; 1e-7 of the margin for the
  dimensionless checks, 1e-9 of the maximum for speeds), or the pieces reach the floor
  (where λ_1 → 0 at a reach limit the extreme is unbounded: the most extreme value found
  is reported, finite, at a point next to it). ``max_feed`` is taken from the lower
  bound (it never promises more than the joints hold). Only reachable points count.
  On an Orthoglide, on straight motions wholly within reach, λ's search runs on the
  compiled enclosures (:mod:`~pkmcheck.validate.spatial_kernel`) and is valued by numpy's
  at the point found; every λ search drops the pieces along which λ is proven monotone
  (their least value is at an end, already valued), and numpy's search encloses a joint
  or λ row alone;
- :mod:`~pkmcheck.validate.spatial_lines`: an Orthoglide's joint-limit worst values on
  straight motions wholly within reach in closed form (each margin is convex or concave
  along a line), in place of the search;
- :mod:`~pkmcheck.validate.spatial_lambda`: an Orthoglide's λ worst values on straight
  motions wholly within reach where λ is proven monotone along the stretch (the
  characteristic polynomial's implicit derivative, enclosed): at an end, in place of the
  search; and the same proof over pieces of any curve, for the searches;
- this module: the certification, in that order, and the report's violations (the
  generic path's writer).
"""

from __future__ import annotations

import numpy as np

from pkmcheck.arrays import FloatArray, indices
from pkmcheck.checks import BUILTIN, checks
from pkmcheck.curves import Family, Paths
from pkmcheck.errors import PkmcheckError
from pkmcheck.mechanisms.parsed import Machine
from pkmcheck.validate.generic import (
    GenericOutcome,
    pave_pieces,
    write_violations,
)
from pkmcheck.validate.pave import Records, merge_stretches
from pkmcheck.validate.spatial_enclose import (
    LAYOUT,
    SpatialNumbers,
    SpatialRun,
    enclose_run,
    numbers,
)
from pkmcheck.validate.spatial_fast import fast_pass
from pkmcheck.validate.spatial_search import piece_objectives, summary, worsts

# --- the certification -----------------------------------------------------------------

__all__ = ["LAYOUT", "SpatialNumbers", "certify_spatial", "numbers"]


def certify_spatial(m: Machine, paths: Paths, feeds: FloatArray) -> GenericOutcome:
    """Certify every motion of ``paths`` on the spatial machine ``m``.

    Parameters
    ----------
    m
        A resolved machine whose mechanism is a
        :class:`~pkmcheck.mechanisms.spatial.SpatialMechanism` (``table_origin`` (3,),
        ``limits`` (3, 2) of ρ_1..ρ_3, mm).
    paths
        The program's motions as exact curves (machine coordinates, mm).
    feeds : (N,)
        Each motion's effective feed, mm/min.

    Returns
    -------
    GenericOutcome
        The violations (by motion and parameter), whether a refinement budget was
        spent, and the summary's certified extremes.

    Raises
    ------
    PkmcheckError
        If a check added at run time is in force (its enclosures are planar).
    """
    extra = [c.kind for c in checks()[len(BUILTIN):]]
    if extra:
        raise PkmcheckError(f"the check {extra[0]!r} added at run time is planar: it cannot "
                            "be applied on a spatial machine")
    st = numbers(m)
    fast = fast_pass(m, st, paths.motions, paths.length, feeds)
    rest = indices(~fast.accepted)
    curves = paths.curves(rest)
    run = SpatialRun(m, Family.of(curves, np.eye(3), np.zeros(3)), curves, feeds[rest], st, rest)
    # the whole motions' enclosures: the paving's first round and the summary's bounds
    k = rest.size
    lo, hi, j_lo, j_hi, bb = enclose_run(run, np.arange(k), np.zeros(k), np.ones(k))
    pieces, capped = pave_pieces(run, (lo, hi))
    stretches = merge_stretches(pieces)
    order = np.lexsort((stretches.kind, stretches.s0, stretches.motion))
    rec = Records(stretches.kind[order], stretches.motion[order], stretches.s0[order],
                  stretches.s1[order])
    violations = write_violations(run, paths.motions, rec, worsts, rest)
    (joints, margin, lam), summary_capped = summary(m, st, paths, fast, rest,
                                                     piece_objectives(st, j_lo, j_hi, bb))
    return GenericOutcome(violations, capped or summary_capped, joints, margin, lam)

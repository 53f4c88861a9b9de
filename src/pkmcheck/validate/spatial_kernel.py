"""The Orthoglide's compiled fast pass (``_spatial.c``): the tiles' enclosures, the
lookup of every straight motion in the tile grid, and the box pass, one call each,
without the GIL.

:mod:`pkmcheck.validate.spatial_fast` builds the grid and asks this module for the steps
that cost: enclosing every tile (:func:`tile_enclosures`, what
:meth:`~pkmcheck.mechanisms.orthoglide.OrthoglideMechanism.box_bounds` and
``rate_bounds`` of the unit vectors give, with the position margins' decision), finding
each motion's block of tiles and deciding it (:func:`lookup`), deciding the other lines
by the box of their ends with the summary's bounds over them (:func:`line_boxes`) and
those bounds over tile-accepted lines (:func:`tiled_objectives`). Each has a numpy form
there, the reference; the kernel is used where it is built (a C compiler at install
time) and the mechanism is an :class:`~pkmcheck.mechanisms.orthoglide.OrthoglideMechanism`.
The C computes the numpy expressions; the centre matrix's singular values are a Jacobi
iteration instead of LAPACK's SVD, and the Weyl radius around them is widened by 1e-13
of the matrix's Frobenius norm (both are accurate to a few units of 2⁻⁵³ of it), so that
λ's bounds stay outward whatever the last bits of either.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import BoolArray, FloatArray, IntArray
from pkmcheck.checks import PARALLEL_THRESHOLD, SERIAL_THRESHOLD
from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
from pkmcheck.mechanisms.parsed import Machine
from pkmcheck.mechanisms.spatial import SpatialMechanism
from pkmcheck.validate.machine_numbers import DECISION_EPS
from pkmcheck.validate.spatial_enclose import SpatialNumbers

__all__ = ["TileEnclosures", "compiled", "lambda_line_bounds", "line_boxes", "lookup",
           "tile_enclosures", "tiled_objectives", "usable"]


def _module() -> Any:
    """The compiled kernel, built at install time where a C compiler and Python's headers
    are; ``None`` elsewhere."""
    try:
        from pkmcheck.validate import _spatial  # type: ignore[attr-defined]
    except ImportError:
        return None
    return _spatial


#: The compiled kernel, or None (the tests set it to None to run numpy's alone).
compiled = _module()


@dataclass(frozen=True, eq=False)
class TileEnclosures:
    """What the fast pass reads of each of K tiles.

    Attributes
    ----------
    ok : (K,) bool
        Every position margin proven over the tile (reach, joint limits, λ, serial and
        parallel singularities, each ≥ −ε).
    inv_lo, inv_hi : (K, 9)
        ``J⁻¹``'s entries over the tile, row major, mm/mm (±∞ in the rows of a leg whose
        reach is not proven).
    objectives : (9, K)
        Lower bounds of ρ_1..ρ_3, −ρ_1..−ρ_3 (mm), λ_1, −λ_3 and the least distance of a
        joint to its limits (mm); NaN where unknown.
    """

    ok: BoolArray
    inv_lo: FloatArray
    inv_hi: FloatArray
    objectives: FloatArray


def usable(mech: object) -> bool:
    """Whether the kernel is built and knows ``mech``'s morphology."""
    return compiled is not None and isinstance(mech, OrthoglideMechanism)


def _params(mech: OrthoglideMechanism, st: SpatialNumbers) -> FloatArray:
    """The kernel's ``P_*`` parameters: per leg ``O_i``, ``u_i``, ``L_i``, ``σ_i``; then
    ``τ``, the singularity thresholds, the λ bounds, the limits and ε."""
    return np.concatenate([mech.leg_parameters, [float(mech.assembly_mode), SERIAL_THRESHOLD,
                                   PARALLEL_THRESHOLD, *st.lam_bounds],
                           st.limits.ravel(), [DECISION_EPS]]).astype(np.float64)


def tile_enclosures(mech: SpatialMechanism, st: SpatialNumbers, lo: FloatArray,
                    hi: FloatArray) -> TileEnclosures:
    """The kernel's enclosures over boxes of base-frame points ``[lo, hi]`` ``(K, 3)``,
    mm (:class:`TileEnclosures`), for a mechanism the kernel knows (:func:`usable`)."""
    k = lo.shape[0]
    ok = np.zeros(k, np.uint8)
    inv_lo, inv_hi, obj = np.empty((k, 9)), np.empty((k, 9)), np.empty((9, k))
    params = _params(cast(OrthoglideMechanism, mech), st)
    compiled.tiles(params, np.ascontiguousarray(lo, np.float64),
                   np.ascontiguousarray(hi, np.float64), ok, inv_lo, inv_hi, obj)
    return TileEnclosures(ok.view(bool), inv_lo, inv_hi, obj)


def lambda_line_bounds(mech: SpatialMechanism, st: SpatialNumbers, w: FloatArray,
                       v: FloatArray, least: BoolArray | npt.NDArray[np.uint8],
                       line: IntArray, s0: FloatArray,
                       s1: FloatArray) -> FloatArray:
    """The λ rows' lower bounds ``(K,)`` over pieces ``[s0, s1]`` of lines ``w + s v``.

    The bits of :func:`tile_enclosures` over the box of each piece's ends, read as λ's
    worst-value search reads them: ``λ_1/λ_min − 1`` where the line's row is λ_1's
    (``least``), else ``1 − λ_3/λ_max``; NaN as ``−∞``, ``±∞`` as the largest finite
    float of that sign (:func:`numpy.nan_to_num`). One pass over the pieces, without
    the tiles' other outputs (``J⁻¹``'s entries, the joints', the parallel measure).

    Parameters
    ----------
    mech, st
        A mechanism the kernel knows (:func:`usable`) and the checks' numbers.
    w, v : (n, 3)
        The lines' points at ``s = 0`` and their ``s``-derivatives, base-frame mm.
    least : (n,) bool (or uint8: no copy per call)
        Each line's row is λ_1's (else λ_3's).
    line : (K,) int
        Each piece's line.
    s0, s1 : (K,)
        The pieces' ends on their lines.
    """
    out = np.empty(line.size)
    compiled.lambda_lines(_params(cast(OrthoglideMechanism, mech), st),
                          np.ascontiguousarray(w, np.float64),
                          np.ascontiguousarray(v, np.float64),
                          np.ascontiguousarray(least, np.uint8),
                          np.ascontiguousarray(line, np.int64),
                          np.ascontiguousarray(s0, np.float64),
                          np.ascontiguousarray(s1, np.float64), out)
    return out


def lookup(st: SpatialNumbers, carrier: float, g0: FloatArray, inv_h: float,
           shape: tuple[int, ...], start: FloatArray, end: FloatArray, feeds: FloatArray,
           lengths: FloatArray, blk_ok: BoolArray, held: FloatArray, blk_lo: FloatArray,
           blk_hi: FloatArray) -> tuple[BoolArray, IntArray]:
    """Each straight motion's block of 2×2×2 tiles and whether the block proves it.

    Parameters
    ----------
    st
        The checks' numbers (the joints' maxima, mm/min).
    carrier
        ±1: base-frame velocity = ``carrier`` × machine velocity.
    g0 : (3,)
        The grid's origin, machine mm; ``inv_h`` the reciprocal of its tiles' side, 1/mm;
        ``shape`` its tiles per axis.
    start, end : (N, 3)
        The motions' ends, machine mm (every one within the grid).
    feeds, lengths : (N,)
        mm/min and mm.
    blk_ok, held : (B,)
        Each block proven, and the feed it holds in any direction (mm/min).
    blk_lo, blk_hi : (B, 3, 3)
        ``J⁻¹``'s entries over each block.

    Returns
    -------
    accepted : (N,) bool
    cell : (N,) int64
    """
    n = start.shape[0]
    acc = np.zeros(n, np.uint8)
    cell = np.zeros(n, np.int64)
    params = np.concatenate([g0, [inv_h, carrier, DECISION_EPS], st.vmax]).astype(np.float64)
    compiled.lookup(params, np.ascontiguousarray(start, np.float64),
                    np.ascontiguousarray(end, np.float64),
                    np.ascontiguousarray(feeds, np.float64),
                    np.ascontiguousarray(lengths, np.float64), np.asarray(shape, np.int64),
                    np.ascontiguousarray(blk_ok, np.uint8),
                    np.ascontiguousarray(held, np.float64),
                    np.ascontiguousarray(blk_lo, np.float64).reshape(-1, 9),
                    np.ascontiguousarray(blk_hi, np.float64).reshape(-1, 9), acc, cell)
    return acc.view(bool), cell


def _frame(m: Machine, st: SpatialNumbers) -> FloatArray:
    """The kernel's ``F_*`` numbers: ``T``, the carrier and the joints' maxima."""
    return np.concatenate([m.table_origin, [m.carrier], st.vmax]).astype(np.float64)


def _lines(m: Machine, st: SpatialNumbers, start: FloatArray, end: FloatArray,
           lengths: FloatArray, feeds: FloatArray, cell: IntArray, blk_lo: FloatArray,
           blk_hi: FloatArray, lam: FloatArray) -> tuple[BoolArray, FloatArray]:
    k = start.shape[0]
    ok = np.ones(k, np.uint8)
    obj = np.empty((9, k))
    compiled.lines(_params(cast(OrthoglideMechanism, m.mechanism), st), _frame(m, st),
                   np.ascontiguousarray(start, np.float64),
                   np.ascontiguousarray(end, np.float64),
                   np.ascontiguousarray(lengths, np.float64),
                   np.ascontiguousarray(feeds, np.float64),
                   np.ascontiguousarray(cell, np.int64),
                   np.ascontiguousarray(blk_lo, np.float64).reshape(-1, 9),
                   np.ascontiguousarray(blk_hi, np.float64).reshape(-1, 9),
                   np.ascontiguousarray(lam, np.float64), ok, obj)
    return ok.view(bool), obj


def line_boxes(m: Machine, st: SpatialNumbers, start: FloatArray, end: FloatArray,
               lengths: FloatArray, feeds: FloatArray) -> tuple[BoolArray, FloatArray]:
    """Straight motions from ``start`` to ``end`` ``(k, 3)`` (machine mm, lengths mm,
    feeds mm/min) each decided by the box of its ends: accepted ``(k,)`` and the
    summary's lower bounds ``(9, k)`` over them (−∞ where not accepted), as
    :func:`pkmcheck.validate.spatial_fast._box_pass` gives them."""
    none = np.zeros(0)
    return _lines(m, st, start, end, lengths, feeds, np.zeros(0, np.int64), none, none,
                  none)


def tiled_objectives(m: Machine, st: SpatialNumbers, start: FloatArray, end: FloatArray,
                     cell: IntArray, blk_lo: FloatArray, blk_hi: FloatArray,
                     lam: FloatArray) -> FloatArray:
    """The summary's lower bounds ``(9, k)`` over tile-accepted straight motions (their
    blocks ``cell``, whose ``J⁻¹`` ``[blk_lo, blk_hi]`` ``(B, 3, 3)`` bounds their
    slopes, and the blocks' λ rows ``lam`` ``(2, k)``), as
    :func:`pkmcheck.validate.spatial_fast._tiled_objectives` gives them."""
    k = start.shape[0]
    _, obj = _lines(m, st, start, end, np.zeros(k), np.zeros(k), cell, blk_lo, blk_hi, lam)
    return obj

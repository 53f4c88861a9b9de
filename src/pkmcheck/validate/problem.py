"""The problem the enclosures solve: the curves of N motions, their functionals and
feeds, and the compiled kernel (``_enclose.c``) where it was built."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.curves import Curves, Family
from pkmcheck.validate.intervals import take
from pkmcheck.validate.layout import setup_params
from pkmcheck.validate.machine_numbers import Setup, functionals


def _compiled_functions() -> tuple[Any, Any, Any]:
    """The compiled :func:`enclose`, :func:`point_values` and fast-pass block
    (``_enclose.c``), built at install time where a C compiler and Python's headers are;
    else None, and the numpy functions compute them."""
    try:
        from pkmcheck.validate import _enclose
    except ImportError:  # pragma: no cover - depends on the install
        return None, None, None
    return _enclose.enclose, _enclose.point_values, _enclose.fast_block


#: The compiled enclosure, point values and fast-pass block, or None (then the numpy
#: functions compute them; the modules that call them keep their own reference, which
#: the tests set to None).
compiled_enclose, compiled_points, compiled_fast_block = _compiled_functions()


#: ``flags`` of the compiled enclosure (``_enclose.c``'s ``FLAG_POINTS``, ``FLAG_MV``):
#: point values; the refinement's mean-value forms.
FLAG_POINTS, FLAG_MV = 1, 2


@dataclass(frozen=True, eq=False)
class Problem:
    """Everything the enclosures need, for N motions."""

    st: Setup
    curves: Curves
    fam: Family  # rows ν_1, ν_2, t_1, t_2, z
    #: (N,) ``F / min |M'(s)|`` over the motion, 1/min: the most ``s`` advances per minute
    #: (``F / ℓ`` but on spiral arcs; 0 for zero-length or feedless moves)
    feed_over_len: FloatArray
    crit: FloatArray  # (2, N) s* of ρ_i along lines (NaN if none)
    feed: FloatArray  # (N,) F, mm/min
    #: (N,) arcs whose radius changes: their path speed along ``s`` is not constant
    spiral: BoolArray
    #: enclose with the numpy functions even without a spline: a chunk of a program
    #: streamed in chunks is enclosed as the whole program's problem would be (the
    #: compiled functions agree with them to 1e-12, not to the last bit)
    reference: bool = False

    @cached_property
    def any_spline(self) -> bool:
        """Whether any motion is a spline: the compiled enclosures know lines and arcs
        only, so a problem with splines is enclosed by the numpy functions (the
        reference the compiled ones are held to)."""
        return self.curves.spline is not None and bool(self.curves.spline.any())

    @cached_property
    def numpy_only(self) -> bool:
        """Whether the numpy functions enclose this problem (a spline, or ``reference``)."""
        return self.reference or self.any_spline

    @cached_property
    def any_spiral(self) -> bool:
        """Whether any motion is a spiral (asked by every enclosure)."""
        return bool(self.spiral.any())

    @cached_property
    def packed(
        self,
    ) -> tuple[FloatArray, FloatArray, npt.NDArray[np.uint8], FloatArray, FloatArray]:
        """The arrays of the compiled enclosure, made once per problem: the family's
        ``a, b, p, q`` ``(4, 5, N)``; the curves' ``φ_0, Δ, r_0, dr`` ``(4, N)``; ``is_arc``
        as bytes; ``crit`` ``(2, N)``; the machine's numbers and the thresholds, in the
        order of ``_enclose.c``'s ``P_*``."""
        st, c, f = self.st, self.curves, self.fam
        # the family as it was built (no copy: on a large program it is most of the
        # problem's memory); the curves' four columns are a small copy
        fam = f.rows if f.rows is not None else np.stack([f.a, f.b, f.p, f.q])
        arcs = np.ascontiguousarray(np.stack([c.phi0, c.sweep, c.r0, c.dr]), dtype=np.float64)
        params = setup_params(st)
        return (
            np.ascontiguousarray(fam, dtype=np.float64),
            arcs,
            np.ascontiguousarray(c.is_arc).view(np.uint8),
            np.ascontiguousarray(self.crit, dtype=np.float64),
            params,
        )


def make_problem(st: Setup, curves: Curves, feeds: FloatArray, *,
                 reference: bool = False) -> Problem:
    """The enclosures' inputs for ``curves`` at ``feeds`` (mm/min); ``reference``: see
    :attr:`Problem.reference`."""
    w, w0 = functionals(st)
    fam = Family.of(curves, w, w0)
    spiral = curves.spiral
    least = curves.length
    if spiral.any():
        n = len(curves)
        least = np.where(spiral, curves.least_tangent_norms(None, np.zeros(n), np.ones(n)), least)
    fol = feed_over_least(feeds, least, curves.length)
    crit = np.full((2, len(curves)), np.nan)
    if not st.serial:
        tp = fam.b[2:4]  # t'
        nu0, nup = fam.a[0:2], fam.b[0:2]
        lp = np.hypot(fam.b[2], st.lengths[0] * fam.b[0])  # table-plane length
        with np.errstate(divide="ignore", invalid="ignore"):
            # n* / L = −σ sgn(t' n') |t'| / ℓ_P  (closed-form critical point of ρ_i)
            nstar = -st.modes[:, None] * np.sign(tp * nup) * np.abs(tp) / lp[None, :]
            s_star = (nstar - nu0) / nup
        ok = (~curves.is_arc)[None, :] & (nup != 0) & (lp[None, :] > 0) & np.isfinite(s_star)
        ok &= (s_star > 0.0) & (s_star < 1.0)
        crit = np.where(ok, s_star, np.nan)
    return Problem(st, curves, fam, fol, crit, feeds, spiral, reference)


def feed_over_len(pb: Problem, m: IntArray | None, s0: FloatArray, s1: FloatArray
                   ) -> FloatArray:
    """``F / min |M'(s)|`` over each piece, 1/min: a joint's speed is at most
    ``|dρ/ds|`` times it. On a spiral arc ``|M'|`` changes with the radius: the least over
    the piece, so that the bound tightens as the pieces shrink."""
    fol = take(pb.feed_over_len, m)
    if not pb.any_spiral or m is None:
        return fol
    k = indices(pb.spiral[m])
    if k.size:
        mk = m[k]
        least = pb.curves.least_tangent_norms(mk, s0[k], s1[k])
        fol[k] = feed_over_least(pb.feed[mk], least, pb.curves.length[mk])
    return fol


def spline_feed_lower(pb: Problem, m: IntArray | None, s0: FloatArray, s1: FloatArray,
                       fol: FloatArray) -> FloatArray | None:
    """``F / max |M'|`` over the pieces, 1/min, on splines (``fol`` elsewhere); ``None``
    without splines. ``max |M'| ≤ |M'(mid)| + h·max|M''|`` (:meth:`Curves.most_speeds`)."""
    if not pb.any_spline:
        return None
    mm = np.arange(len(pb.curves)) if m is None else m
    k = indices(pb.curves.is_spline[mm])
    out = fol.copy()
    if k.size:
        most = pb.curves.most_speeds(mm[k], s0[k], s1[k])
        with np.errstate(divide="ignore", invalid="ignore"):
            out[k] = np.where(most > 0, pb.feed[mm[k]] / most, 0.0)
    return out


#: The least path speed a bound may divide by, mm: a spline's lower bound of ``|M'|`` is 0
#: on a piece where it cannot prove more (a wide piece, a cusp), and the joint speed is
#: then unbounded, not zero (``F`` / this is finite, so that margins stay numbers).
LEAST_SPEED = 1e-200


def feed_over_least(feed: FloatArray, least: FloatArray, length: FloatArray) -> FloatArray:
    """``F / least |M'|``, 1/min: 0 for a motion of no length (no speed), and for a lower
    bound of 0 on a motion that has a length, ``F / 1e-200`` (its joints' speed bound
    is then as good as infinite and the piece is split, never accepted)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        out: FloatArray = np.where(
            least > 0, feed / least, np.where(length > 0, feed / LEAST_SPEED, 0.0))
    return out

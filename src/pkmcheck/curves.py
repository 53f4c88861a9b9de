"""Motions as exact parametric curves, and certified ranges of linear functionals on them.

Every motion of :class:`~pkmcheck.gcode.motions.Motions` is written, for ``s ∈ [0, 1]``
(the fraction of its path length), as::

    M(s) = C + s·D + r(s)·(cos φ(s)·E_a + sin φ(s)·E_b),   r(s) = r_0 + s·dr,
    φ(s) = φ_0 + s·Δ                                           (machine coordinates, mm)

- lines and rapids: ``C = start``, ``D = end − start``, ``r ≡ 0``;
- arcs and helices in the plane with axes (a, b, normal) of
  :data:`~pkmcheck.gcode.motions.PLANE_AXES`: ``C`` the centre (its normal coordinate is
  the start's), ``D = (end − start)·e_n`` the helical rise, ``E_a = e_a``, ``E_b = e_b``,
  ``φ_0`` the start angle, ``Δ`` the signed sweep including full turns (LinuxCNC's rule:
  an arc whose end angle equals its start angle is a full turn). ``r`` goes linearly from
  the start radius to the end radius, so the curve passes exactly through both end
  points even when the interpreter accepted a radius mismatch (as LinuxCNC's spiral arcs
  do: it accepts a change of 0.1 % of the radius, or of any size up to its arc tolerance).
  ``s`` is then proportional to the angle, and the path speed along ``s``,
  ``|M'(s)| = √(|D|² + dr² + (r(s)·Δ)²)``, varies with the radius: :attr:`Curves.length`
  is its integral (:func:`spiral_lengths`), and the joint speeds are divided by
  ``|M'(s)|`` itself (:meth:`Curves.tangent_norms`, :meth:`Curves.least_tangent_norms`),
  not by the length. On a sliver arc the radius change is most of the path.

- splines (G5, G5.1): cubic Bézier curves ``M(s) = Σ B_k(s) P_k`` at Bézier parameter
  ``s`` (not the fraction of the length), control points ``P_0 = C``, ``P_1 = c1``,
  ``P_2 = c2``, ``P_3 = C + D`` (:attr:`Curves.c1`, :attr:`Curves.c2`); ``r ≡ 0``. Their
  length is integrated (:func:`bezier_lengths`) and their path speed varies, so the
  joint speeds use bounds of ``|M'|`` over each piece (:func:`bezier_speed_bounds`). A
  linear functional of a spline is a cubic whose Bernstein coefficients are its values
  at the control points; :func:`family_ranges` gives its exact range on a piece.
- pieces of NURBS (G5.2/G5.3): rational cubics ``M(s) = Σ w_k B_k P_k / Σ w_k B_k``, the
  same control points with the weights :attr:`Curves.weights`; a linear functional is a
  ratio of cubics, enclosed on a piece by :func:`pkmcheck.rational.rational_ranges`.

Any quantity that is an affine function of ``M`` (a coordinate, the signed distance
``n_i`` of the table point to rail ``i``, its abscissa ``t_i`` along the rail) is then of
the *sinusoid-affine* form ``f(s) = a + b·s + r(s)·(p cos φ(s) + q sin φ(s))``.
:func:`family_ranges` gives certified enclosures of ``f`` and ``f' = df/ds`` over
sub-intervals ``[s_0, s_1]``:

- lines: ``f`` is affine, its range is the hull of the end values (exact);
- arcs: the intersection of the natural enclosure (affine part + ``r·R·cos(φ − ψ)``
  with the exact range of the cosine over the angle interval) and the mean-value form
  ``f(m) ± h·max|f'|`` (quadratic convergence as the pieces shrink).

Rounding: evaluations are in IEEE double round-to-nearest. Every enclosure here is a
fixed expression of at most ~20 operations on numbers of magnitude ≤ 1e4, so its
rounding error is below 1e-10 in the quantity's unit; the checks of
:mod:`pkmcheck.validate` decide with a band ε = 1e-9 that covers it (see there).
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices, linear_rows
from pkmcheck.gcode.motions import PLANE_AXES, MotionKind, Motions

__all__ = [
    "Curves",
    "Family",
    "Paths",
    "Ranges",
    "cos_range",
    "curves_from_motions",
    "family_ranges",
    "mul_range",
    "path_lengths",
]


TWO_PI = 2.0 * np.pi


@dataclass(frozen=True, eq=False)
class Curves:
    """The exact curves of N motions (see the module docstring for the formula).

    Attributes
    ----------
    base, lin, ea, eb : (N, 3)
        ``C``, ``D``, ``E_a``, ``E_b``, machine mm (``E_a``, ``E_b`` unit or zero).
    r0, dr : (N,)
        Start radius and radius change, mm (0 for straight motions).
    phi0, sweep : (N,)
        ``φ_0`` and ``Δ``, rad.
    length : (N,)
        Path length in machine XYZ, mm (``∫₀¹ |M'(s)| ds``).
    is_arc : (N,) bool
        The curved motions: arcs, and splines (so that every shortcut that holds for
        straight motions only is kept from both).
    c1, c2 : (N, 3) or None
        For splines (:attr:`spline`), the inner control points of the cubic Bézier curve
        ``M(s) = (1−s)³ C + 3s(1−s)² c1 + 3s²(1−s) c2 + s³ (C + D)`` (``C`` the start,
        ``C + D`` the end, ``s`` the Bézier parameter, not the fraction of the length);
        NaN rows for other motions. ``None`` when no motion is a spline.
    spline : (N,) bool or None
        The splines; ``None`` when there are none.
    weights : (N, 4) or None
        For the rational splines (pieces of G5.2/G5.3 NURBS curves), the weights of the
        four control points, ``M(s) = Σ w_k B_k P_k / Σ w_k B_k`` (:mod:`pkmcheck.rational`);
        NaN rows for the other motions. ``None`` when no spline is rational.
    """

    base: FloatArray
    lin: FloatArray
    ea: FloatArray
    eb: FloatArray
    r0: FloatArray
    dr: FloatArray
    phi0: FloatArray
    sweep: FloatArray
    length: FloatArray
    is_arc: BoolArray
    c1: FloatArray | None = None
    c2: FloatArray | None = None
    spline: BoolArray | None = None
    weights: FloatArray | None = None

    def __len__(self) -> int:
        return int(self.r0.shape[0])

    def _rational(self, m: IntArray) -> IntArray:
        """Of motions ``m``, the positions of the rational splines."""
        if self.weights is None:
            return m[:0]
        return indices(np.isfinite(self.weights[m, 0]))

    @functools.cached_property
    def spiral(self) -> BoolArray:
        """``(N,)`` the arcs whose radius changes: their path speed along ``s`` is not
        constant (:meth:`tangent_norms`)."""
        out: BoolArray = self.is_arc & (self.dr != 0.0)
        if self.spline is not None:
            out |= self.spline
        return out

    @functools.cached_property
    def is_spline(self) -> BoolArray:
        """``(N,)`` the splines (all false when there are none)."""
        if self.spline is None:
            return np.zeros(len(self), dtype=bool)
        return self.spline

    @functools.cached_property
    def speed_bound(self) -> FloatArray:
        """``(N,)`` mm: an upper bound of ``|dM/ds|`` over each motion, so that a piece
        ``[s0, s1]`` is at most ``(s1 − s0)·speed_bound`` mm of path: the length, but on
        splines ``3·max_k |P_{k+1} − P_k|`` (the derivative is a quadratic Bézier curve
        whose control points are the ``3(P_{k+1} − P_k)``: it lies in their convex hull,
        and the norm, convex, is largest at a vertex)."""
        if self.spline is None or self.c1 is None or self.c2 is None:
            return self.length
        out = self.length.copy()
        k = indices(self.spline)
        p0, p1, p2, p3 = self._controls(k)
        legs = [np.sqrt(((b - a) ** 2).sum(1)) for a, b in ((p0, p1), (p1, p2), (p2, p3))]
        out[k] = 3.0 * np.maximum(np.maximum(legs[0], legs[1]), legs[2])
        r = self._rational(k)
        if r.size:
            from pkmcheck.rational import rational_most_speed

            out[k[r]] = rational_most_speed(self._controls(k[r]), self._w(k[r]))
        return out

    def _w(self, m: IntArray) -> FloatArray:
        """The weights of rational splines ``m``, ``(K, 4)``."""
        assert self.weights is not None
        return self.weights[m]

    def most_speeds(self, m: IntArray, s0: FloatArray, s1: FloatArray) -> FloatArray:
        """An upper bound of ``|dM/ds|`` over pieces ``[s0, s1]`` of splines ``m``, ``(K,)``
        mm (:func:`bezier_speed_bounds`)."""
        out = bezier_speed_bounds(self._controls(m), s0, s1)[1]
        r = self._rational(m)
        if r.size:
            from pkmcheck.rational import rational_speed_bounds

            out[r] = rational_speed_bounds(self._controls(m[r]), self._w(m[r]), s0[r], s1[r])[1]
        return out

    def _weights_or_none(self, m: IntArray) -> FloatArray | None:
        """The weights of splines ``m`` (NaN rows: polynomial), ``None`` if none is
        rational."""
        if self.weights is None or not self._rational(m).size:
            return None
        return self.weights[m]

    def _spline_derivatives(self, m: IntArray, s: FloatArray) -> FloatArray:
        """``dM/ds`` of splines ``m`` at ``s``, ``(K, 3)`` mm, rational or not."""
        out = bezier_derivatives(self._controls(m), s)
        r = self._rational(m)
        if r.size:
            from pkmcheck.rational import rational_derivatives

            out[r] = rational_derivatives(self._controls(m[r]), self._w(m[r]), s[r])
        return out

    def _round(self, m: IntArray) -> BoolArray:
        """Of motions ``m``, the arcs proper (curved and not a spline)."""
        arc: BoolArray = self.is_arc[m]
        if self.spline is not None:
            arc = arc & ~self.spline[m]
        return arc

    def _controls(self, m: IntArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The four control points of splines ``m``, each ``(K, 3)`` mm."""
        assert self.c1 is not None and self.c2 is not None
        p0 = self.base[m]
        return p0, self.c1[m], self.c2[m], p0 + self.lin[m]

    def subset(self, idx: IntArray) -> Curves:
        """The curves of motions ``idx``, in that order."""
        return Curves(
            self.base[idx],
            self.lin[idx],
            self.ea[idx],
            self.eb[idx],
            self.r0[idx],
            self.dr[idx],
            self.phi0[idx],
            self.sweep[idx],
            self.length[idx],
            self.is_arc[idx],
            None if self.c1 is None else self.c1[idx],
            None if self.c2 is None else self.c2[idx],
            None if self.spline is None else self.spline[idx],
            None if self.weights is None else self.weights[idx],
        )

    def points(self, m: IntArray, s: FloatArray) -> FloatArray:
        """``M(s)`` for motions ``m`` at parameters ``s`` (same shape ``(K,)``), ``(K, 3)`` mm."""
        out = self.base[m] + s[:, None] * self.lin[m]
        arc = self._round(m)
        if self.spline is not None:
            k = indices(self.spline[m])
            if k.size:
                out[k] = bezier_points(self._controls(m[k]), s[k])
                kr = k[self._rational(m[k])]
                if kr.size:
                    from pkmcheck.rational import rational_points

                    out[kr] = rational_points(self._controls(m[kr]), self._w(m[kr]), s[kr])
        if arc.any():
            ma, sa = m[arc], s[arc]
            phi = self.phi0[ma] + sa * self.sweep[ma]
            r = (self.r0[ma] + sa * self.dr[ma])[:, None]
            out[arc] += r * (
                np.cos(phi)[:, None] * self.ea[ma] + np.sin(phi)[:, None] * self.eb[ma]
            )
        return out

    def tangent_norms(self, m: IntArray, s: FloatArray) -> FloatArray:
        """``|dM/ds|`` for motions ``m`` at parameters ``s`` (same shape ``(K,)``), mm: the
        path speed per unit of ``s``, ``√(|D|² + dr² + (r(s)·Δ)²)`` (the length of a line;
        the radial, tangential and rise directions are orthogonal)."""
        r = self.r0[m] + s * self.dr[m]
        out = _tangent_norms(self.lin[m], self.dr[m], r * self.sweep[m])
        if self.spline is not None:
            k = indices(self.spline[m])
            if k.size:
                out[k] = np.sqrt((self._spline_derivatives(m[k], s[k]) ** 2).sum(1))
        return out

    def least_tangent_norms(self, m: IntArray | None, s0: FloatArray, s1: FloatArray
                            ) -> FloatArray:
        """The least ``|dM/ds|`` over pieces ``[s0, s1]`` of motions ``m`` (``None``: one
        piece per motion, in order), ``(K,)`` mm: at the piece's end of smaller radius,
        ``r`` being affine in ``s``. A joint's speed is at most ``|dρ/ds| · F`` over it."""
        if m is None:
            lin, r0, dr, sweep = self.lin, self.r0, self.dr, self.sweep
        else:
            lin, r0, dr, sweep = self.lin[m], self.r0[m], self.dr[m], self.sweep[m]
        r = np.minimum(np.abs(r0 + s0 * dr), np.abs(r0 + s1 * dr))
        out = _tangent_norms(lin, dr, r * sweep)
        if self.spline is not None:
            mm = np.arange(len(self)) if m is None else m
            k = indices(self.spline[mm])
            if k.size:
                out[k] = bezier_least_speeds(self._controls(mm[k]), s0[k], s1[k])
                r = self._rational(mm[k])
                if r.size:
                    from pkmcheck.rational import rational_speed_bounds

                    mr, kr = mm[k[r]], k[r]
                    out[kr] = rational_speed_bounds(self._controls(mr), self._w(mr), s0[kr],
                                                    s1[kr])[0]
        return out

    def length_fractions(self, m: IntArray, s: FloatArray) -> FloatArray:
        """The fraction of the path length travelled at parameters ``s`` of motions ``m``,
        ``(K,)``: ``s`` itself but on spiral arcs, whose path speed along ``s`` changes with
        the radius (there the length of the spiral from 0 to ``s``, itself a spiral, over
        :attr:`length`; 1 at ``s = 1``)."""
        out = s.copy()
        if self.spline is not None:
            j = indices(self.spline[m])
            if j.size:
                mj = m[j]
                part = bezier_lengths(self._controls(mj), s[j], self._weights_or_none(mj))
                whole = self.length[mj]
                with np.errstate(divide="ignore", invalid="ignore"):
                    out[j] = np.where(s[j] == 1.0, 1.0, np.where(whole > 0, part / whole, s[j]))
        k = indices(self.spiral[m] & ~self.is_spline[m])
        if k.size:
            mk, sk = m[k], s[k]
            r0 = self.r0[mk]
            rise = _row_norms((self.lin[mk, c] for c in range(3)), k.size)  # D: the rise
            part = spiral_lengths(r0, r0 + sk * self.dr[mk], sk * self.sweep[mk], sk * rise)
            whole = self.length[mk]
            with np.errstate(divide="ignore", invalid="ignore"):
                out[k] = np.where(sk == 1.0, 1.0, np.where(whole > 0, part / whole, sk))
        return out

    def derivatives(self, m: IntArray, s: FloatArray) -> FloatArray:
        """``dM/ds`` for motions ``m`` at parameters ``s``, ``(K, 3)`` mm."""
        out = self.lin[m].copy()
        arc = self._round(m)
        if self.spline is not None:
            k = indices(self.spline[m])
            if k.size:
                out[k] = self._spline_derivatives(m[k], s[k])
        if arc.any():
            ma, sa = m[arc], s[arc]
            phi = self.phi0[ma] + sa * self.sweep[ma]
            r = (self.r0[ma] + sa * self.dr[ma])[:, None]
            c, sn = np.cos(phi)[:, None], np.sin(phi)[:, None]
            ea, eb = self.ea[ma], self.eb[ma]
            out[arc] += self.dr[ma][:, None] * (c * ea + sn * eb) + r * self.sweep[ma][:, None] * (
                c * eb - sn * ea
            )
        return out


def curves_from_motions(motions: Motions, which: IntArray | None = None) -> Curves:
    """Build the exact curves of every motion (or of motions ``which``), vectorized.

    Parameters
    ----------
    motions
        The interpreter's motions (machine coordinates, mm).
    which : (K,), optional
        Build only the curves of these motions, in this order (a large program's
        validation builds curves only for the motions it refines).
    """
    if which is None:
        start, end = motions.start, motions.end
        kind = motions.kind
    else:
        start, end = motions.start[which], motions.end[which]
        kind = motions.kind[which]
    n = start.shape[0]
    # base is the start points themselves (read only here and downstream: no copy)
    base = np.ascontiguousarray(start, dtype=np.float64)
    with np.errstate(over="ignore"):  # an overflow gives an infinite length, refused later
        lin = end - start
    ea = np.zeros((n, 3))
    eb = np.zeros((n, 3))
    r0 = np.zeros(n)
    dr = np.zeros(n)
    phi0 = np.zeros(n)
    sweep = np.zeros(n)
    is_arc = np.asarray(kind == MotionKind.ARC)
    with np.errstate(over="ignore"):  # as path_lengths: an infinite length is refused later
        length = _row_norms((lin[:, c] for c in range(3)), n)
    idx = indices(is_arc)
    c1: FloatArray | None = None
    c2: FloatArray | None = None
    spline: BoolArray | None = None
    weights: FloatArray | None = None
    if motions.control is not None:
        spline = np.asarray(kind == MotionKind.SPLINE)
        sp = indices(spline)
        if sp.size:
            g = sp if which is None else which[sp]
            c1 = np.full((n, 3), np.nan)
            c2 = np.full((n, 3), np.nan)
            c1[sp], c2[sp] = motions.center[g], motions.control[g]
            if motions.weights is not None:
                weights = np.full((n, 4), np.nan)
                weights[sp] = motions.weights[g]
                if not np.isfinite(weights[sp, 0]).any():
                    weights = None
            length[sp] = spline_lengths(start[sp], c1[sp], c2[sp], end[sp],
                                        None if weights is None else weights[sp])
            is_arc = is_arc | spline
        else:
            spline = None
    if idx.size:
        if which is None:
            base = base.copy()  # written below: not the motions' own start points
        g = idx if which is None else which[idx]  # the arcs' indices in ``motions``
        axes = np.asarray(PLANE_AXES, dtype=np.int64)[motions.plane[g].astype(np.int64)]
        ia, ib, inn = axes[:, 0], axes[:, 1], axes[:, 2]
        k = np.arange(idx.size)
        st, en, ce = start[idx], end[idx], motions.center[g]
        sa, sb = st[k, ia] - ce[k, ia], st[k, ib] - ce[k, ib]
        fa, fb = en[k, ia] - ce[k, ia], en[k, ib] - ce[k, ib]
        th0 = np.arctan2(sb, sa)
        th1 = np.arctan2(fb, fa)
        direction = motions.direction[g].astype(np.float64)
        # LinuxCNC (rs274ngc find_turn): counter-clockwise, the end angle is pushed above
        # the start angle (equal angles: a full turn); clockwise, below it.
        ccw = np.mod(th1 - th0, TWO_PI)
        ccw = np.where(ccw <= 0.0, TWO_PI, ccw)
        cw = np.mod(th0 - th1, TWO_PI)
        cw = np.where(cw <= 0.0, TWO_PI, cw)
        sw = np.where(direction > 0, ccw, -cw)
        sw = sw + np.sign(sw) * TWO_PI * motions.turns[g].astype(np.float64)
        rs = np.hypot(sa, sb)
        re = np.hypot(fa, fb)
        b = ce.copy()
        b[k, inn] = st[k, inn]
        li = np.zeros((idx.size, 3))
        li[k, inn] = en[k, inn] - st[k, inn]
        e_a = np.zeros((idx.size, 3))
        e_b = np.zeros((idx.size, 3))
        e_a[k, ia] = 1.0
        e_b[k, ib] = 1.0
        base[idx], lin[idx], ea[idx], eb[idx] = b, li, e_a, e_b
        r0[idx], dr[idx], phi0[idx], sweep[idx] = rs, re - rs, th0, sw
        length[idx] = spiral_lengths(rs, re, sw, li[k, inn])
    return Curves(base, lin, ea, eb, r0, dr, phi0, sweep, length, is_arc, c1, c2, spline,
                  weights)


@dataclass(frozen=True, eq=False)
class Paths:
    """The paths of N motions, their curves built on demand: a large program's validation
    needs every length but the curves of only the motions it refines.

    Attributes
    ----------
    motions
        The motions (machine coordinates, mm).
    length : (N,)
        Path lengths, mm (:func:`path_lengths`, equal to :attr:`Curves.length`).
    is_arc : (N,) bool
    built : Curves or None
        Every motion's curves, when built with the paths (a program of at most
        :data:`_BUILD_ALL_UP_TO` motions; :meth:`curves` takes its subsets from them).
    """

    motions: Motions
    length: FloatArray
    is_arc: BoolArray
    built: Curves | None = field(default=None, repr=False)

    @staticmethod
    def of(motions: Motions) -> Paths:
        # curved: arcs and splines (MotionKind's order: the straight kinds come first)
        is_arc = np.asarray(motions.kind >= MotionKind.ARC)
        if len(motions) <= _BUILD_ALL_UP_TO:
            # every curve is built anyway (:meth:`curves`): their lengths are the same
            # doubles as path_lengths' (one summation order, the same arc formula)
            every = curves_from_motions(motions)
            return Paths(motions, every.length, is_arc, every)
        return Paths(motions, path_lengths(motions), is_arc)

    def __len__(self) -> int:
        return int(self.length.shape[0])

    def curves(self, which: IntArray) -> Curves:
        """The curves of motions ``which``, in that order (a small program's are built
        once for all its motions and taken from there)."""
        if len(self) <= _BUILD_ALL_UP_TO:
            return self._all.subset(which)
        return curves_from_motions(self.motions, which)

    @functools.cached_property
    def chained(self) -> bool:
        """Each motion starts where the previous one ended (the interpreter's invariant,
        checked: motions built by hand may break it), so the starts and the last end are
        every vertex."""
        m = self.motions
        return bool(np.array_equal(m.start[1:], m.end[:-1]))

    @functools.cached_property
    def _all(self) -> Curves:
        return self.built if self.built is not None else curves_from_motions(self.motions)


#: Up to this many motions :meth:`Paths.curves` builds every curve once (a validation asks
#: for the curves of a few subsets: each build pays numpy's per-call cost again).
_BUILD_ALL_UP_TO = 4096


def _tangent_norms(lin: FloatArray, dr: FloatArray, tangential: FloatArray) -> FloatArray:
    """``√(|D|² + dr² + t²)`` per row: ``lin`` ``(K, 3)``, ``dr`` and ``t`` ``(K,)``."""
    acc = dr * dr
    acc += tangential * tangential
    for c in range(3):
        acc += lin[:, c] * lin[:, c]
    out: FloatArray = np.sqrt(acc, out=acc)
    return out


#: Up to this relative change of ``r·|Δ|`` along an arc, :func:`spiral_lengths` takes the
#: midpoint value with its second-order term (error ``(δu)⁴ / 1920`` relative at most, below
#: 1e-15); beyond, the closed form, whose cancellation costs ``1e-16 / δu`` relative (below
#: 2e-13).
_MIDPOINT_UP_TO = 1e-3


def spiral_lengths(r_start: FloatArray, r_end: FloatArray, sweep: FloatArray,
                   rise: FloatArray) -> FloatArray:
    """Lengths of arcs whose radius goes linearly with the angle, mm, ``(K,)``.

    ``∫₀¹ g(u(s)) ds`` with ``g(u) = √(a² + u²)``, ``a² = rise² + (r_end − r_start)²`` and
    ``u = r(s)·|Δ|`` going linearly from ``u_0 = r_start·|Δ|`` to ``u_1 = r_end·|Δ|``: the
    closed form ``(F(u_1) − F(u_0)) / (u_1 − u_0)``, ``F(u) = (u g(u) + a² asinh(u / a)) / 2``,
    or, when ``u`` hardly changes, the midpoint value ``g(ū) + (u_1 − u_0)² g''(ū) / 24``
    with ``g'' = a² / g³`` (exactly ``√(rise² + (r·Δ)²)`` for a circle or a helix). Relative
    error below 1e-12 either way.

    Parameters
    ----------
    r_start, r_end : (K,)
        Start and end radius, mm.
    sweep : (K,)
        Signed sweep ``Δ``, rad.
    rise : (K,)
        Travel along the plane's normal, mm.
    """
    u0 = r_start * np.abs(sweep)
    u1 = r_end * np.abs(sweep)
    du = u1 - u0
    a = np.hypot(rise, r_end - r_start)
    out: FloatArray = np.hypot(a, 0.5 * (u0 + u1))
    bent = indices(du != 0.0)
    if bent.size:
        ab, db, gm = a[bent], du[bent], out[bent]
        with np.errstate(divide="ignore", invalid="ignore"):
            mid = gm + db * db * (ab * ab) / (24.0 * gm * gm * gm)
        spiral = np.abs(db) > _MIDPOINT_UP_TO * np.maximum(np.maximum(u0[bent], u1[bent]), ab)
        k = indices(spiral)
        if k.size:
            ak, v0, v1 = ab[k], u0[bent][k], u1[bent][k]

            def big_f(u: FloatArray) -> FloatArray:
                f: FloatArray = 0.5 * (u * np.hypot(ak, u) + ak * ak * np.arcsinh(u / ak))
                return f

            mid[k] = (big_f(v1) - big_f(v0)) / db[k]
        out[bent] = mid
    return out


def _row_norms(columns: Iterable[FloatArray], n: int) -> FloatArray:
    """``√(Σ x²)`` over the columns, ``(n,)``: one summation order wherever it is used,
    so that :func:`curves_from_motions` and :func:`path_lengths` give the same doubles."""
    acc = np.zeros(n)
    for x in columns:
        acc += x * x
    out: FloatArray = np.sqrt(acc, out=acc)
    return out


def path_lengths(motions: Motions) -> FloatArray:
    """Path length of every motion, mm, ``(N,)``: :attr:`Curves.length` without building
    the curves of the straight motions (column by column: no ``(N, 3)`` temporary).

    Parameters
    ----------
    motions
        The interpreter's motions (machine coordinates, mm).
    """
    with np.errstate(over="ignore"):  # an overflow gives an infinite length, refused later
        length = _row_norms(
            (motions.end[:, c] - motions.start[:, c] for c in range(3)), len(motions)
        )
    arcs = indices(motions.kind == MotionKind.ARC)
    if arcs.size:
        length[arcs] = curves_from_motions(motions, arcs).length
    if motions.control is not None:
        splines = indices(motions.kind == MotionKind.SPLINE)
        if splines.size:
            length[splines] = spline_lengths(
                motions.start[splines], motions.center[splines], motions.control[splines],
                motions.end[splines],
                None if motions.weights is None else motions.weights[splines],
            )
    return length


#: The lengths' rule: 16 Gauss-Legendre nodes on each of this many equal parts.
_GL_PARTS = 8


@functools.cache
def _length_rule(parts: int = _GL_PARTS) -> tuple[FloatArray, FloatArray]:
    """Nodes ``(16 parts,)`` in [0, 1] and weights of the splines' length rule (made when a
    spline is first measured: a program without splines does not load numpy.polynomial)."""
    x, w = np.polynomial.legendre.leggauss(16)
    x, w = (x + 1.0) / 2.0, w / 2.0
    u = ((np.arange(parts)[:, None] + x[None, :]) / parts).ravel()
    return u, np.tile(w, parts) / parts


#: Parts of the rule on a rational piece: its speed, a ratio, varies far more than a
#: polynomial's where the weights differ (weights 0.1 to 10: 8 parts err by 1e-4 mm on
#: 120 mm, 64 parts by 1e-9 mm).
_GL_PARTS_RATIONAL = 64

Controls = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


def bezier_points(ctrl: Controls, s: FloatArray) -> FloatArray:
    """Points of cubic Bézier curves, ``(K, 3)`` mm: control points ``ctrl`` (four
    ``(K, 3)``), parameters ``s`` ``(K,)``. The Bernstein form: exactly the end control
    points at ``s = 0`` and ``s = 1``."""
    p0, p1, p2, p3 = ctrl
    u = s[:, None]
    v = 1.0 - u
    out: FloatArray = v * v * v * p0 + 3.0 * u * v * (v * p1 + u * p2) + u * u * u * p3
    return out


def bezier_derivatives(ctrl: Controls, s: FloatArray) -> FloatArray:
    """``dM/ds`` of cubic Bézier curves at ``s``, ``(K, 3)`` mm (see :func:`bezier_points`):
    ``3[(1−s)² (P1−P0) + 2s(1−s) (P2−P1) + s² (P3−P2)]``."""
    p0, p1, p2, p3 = ctrl
    u = s[:, None]
    v = 1.0 - u
    out: FloatArray = 3.0 * (v * v * (p1 - p0) + 2.0 * u * v * (p2 - p1) + u * u * (p3 - p2))
    return out


def bezier_speed_bounds(ctrl: Controls, s0: FloatArray, s1: FloatArray
                        ) -> tuple[FloatArray, FloatArray]:
    """Bounds of ``|dM/ds|`` over pieces ``[s0, s1]`` of cubic Bézier curves, each ``(K,)``
    mm: ``|M'(m)| ∓ h·max|M''|`` (mean value theorem on the norm, which is 1-Lipschitz),
    ``m`` the midpoint, ``h`` the half-width; ``M''`` is affine in ``s``, so its norm, convex,
    is largest at an end. The lower bound never below 0; both converge to the range as
    pieces shrink. A relative 1e-12 widening covers the rounding of the midpoint speed."""
    p0, p1, p2, p3 = ctrl
    e0, e1 = p2 - 2.0 * p1 + p0, p3 - 2.0 * p2 + p1  # M'' = 6[(1−s) e0 + s e1]
    sm = 0.5 * (s0 + s1)
    h = 0.5 * (s1 - s0)
    mid = np.sqrt((bezier_derivatives(ctrl, sm) ** 2).sum(1))
    acc0 = (1.0 - s0)[:, None] * e0 + s0[:, None] * e1
    acc1 = (1.0 - s1)[:, None] * e0 + s1[:, None] * e1
    top = 6.0 * np.maximum(np.sqrt((acc0**2).sum(1)), np.sqrt((acc1**2).sum(1))) * (1.0 + 1e-12)
    lo: FloatArray = np.maximum(mid * (1.0 - 1e-12) - h * top, 0.0)
    hi: FloatArray = mid * (1.0 + 1e-12) + h * top
    return lo, hi


def bezier_least_speeds(ctrl: Controls, s0: FloatArray, s1: FloatArray) -> FloatArray:
    """A lower bound of ``|dM/ds|`` over pieces ``[s0, s1]`` of cubic Bézier curves, ``(K,)``
    mm (:func:`bezier_speed_bounds`)."""
    return bezier_speed_bounds(ctrl, s0, s1)[0]


def bezier_lengths(ctrl: Controls, s: FloatArray, weights: FloatArray | None = None
                   ) -> FloatArray:
    """Lengths of cubic Bézier curves from ``0`` to ``s``, mm, ``(K,)``; with ``weights
    (K, 4)``, of the rational ones among them (rows not NaN).

    ``∫₀ˢ |M'(u)| du`` by 16-point Gauss-Legendre on each of 8 equal parts: the speed is
    the square root of a quartic, smooth wherever it does not vanish, so the rule is
    accurate to far below a µm on any spline a program writes; where the speed vanishes,
    at a cusp, a few digits below the length. A rational piece takes 64 parts
    (:data:`_GL_PARTS_RATIONAL`). A length sets times, the summary's length
    and the fraction of the length the report gives, never a check's margin.
    """
    u, w = _length_rule()
    k = s.shape[0]
    su = (s[:, None] * u[None, :]).ravel()
    rep = [np.repeat(c, u.size, axis=0) for c in ctrl]
    speed = np.sqrt((bezier_derivatives((rep[0], rep[1], rep[2], rep[3]), su) ** 2).sum(1))
    # a row-wise sum, not a matrix product: the same doubles whatever the number of
    # rows (BLAS changes its summation order with the shape), so that a subset's curves
    # are the subset of all the curves, bit for bit
    out: FloatArray = s * (speed.reshape(k, u.size) * w[None, :]).sum(axis=1)
    r = indices(np.isfinite(weights[:, 0])) if weights is not None else s[:0].astype(np.int64)
    if r.size and weights is not None:
        from pkmcheck.rational import rational_derivatives

        u, w = _length_rule(_GL_PARTS_RATIONAL)
        su = (s[r, None] * u[None, :]).ravel()
        rr = [np.repeat(c[r], u.size, axis=0) for c in ctrl]
        der = rational_derivatives((rr[0], rr[1], rr[2], rr[3]),
                                   np.repeat(weights[r], u.size, axis=0), su)
        speed = np.sqrt((der**2).sum(1))
        out[r] = s[r] * (speed.reshape(r.size, u.size) * w[None, :]).sum(axis=1)
    return out


def spline_lengths(p0: FloatArray, p1: FloatArray, p2: FloatArray, p3: FloatArray,
                   w: FloatArray | None = None) -> FloatArray:
    """Lengths of whole cubic Bézier curves, mm, ``(K,)``, from their control points
    ``(K, 3)`` and, for rational ones, weights ``w (K, 4)`` (:func:`bezier_lengths` to
    ``s = 1``)."""
    return bezier_lengths((p0, p1, p2, p3), np.ones(p0.shape[0]), w)


@dataclass(frozen=True, eq=False)
class Family:
    """Coefficients of K sinusoid-affine functions on N motions, each ``(K, N)``.

    ``f_k(s) = a + b·s + r(s)·(p cos φ(s) + q sin φ(s))`` for motion ``i``: column ``i``
    of row ``k`` (rows are contiguous: every computation runs on 1-D arrays).
    Built from linear functionals ``f = M·w + w_0`` by :meth:`of`, whose ``a``, ``b``,
    ``p``, ``q`` are the four planes of one ``(4, K, N)`` array, ``rows`` (the compiled
    enclosures read it as it is).
    """

    a: FloatArray
    b: FloatArray
    p: FloatArray
    q: FloatArray
    rows: FloatArray | None = None

    @staticmethod
    def of(curves: Curves, w: FloatArray, w0: FloatArray) -> Family:
        """The functions ``M(s)·w_k + w0_k`` for functionals ``w (3, K)``, ``w0 (K,)``."""
        rows = np.empty((4, w.shape[1], len(curves)))
        rows[0] = linear_rows(w, curves.base, w0)
        rows[1] = linear_rows(w, curves.lin)
        rows[2] = linear_rows(w, curves.ea)
        rows[3] = linear_rows(w, curves.eb)
        if curves.spline is not None and curves.c1 is not None and curves.c2 is not None:
            # a spline's f is the cubic with Bernstein coefficients f(P0) = a,
            # f(P1) = p, f(P2) = q, f(P3) = a + b
            sp = indices(curves.spline)
            rows[2][:, sp] = linear_rows(w, curves.c1[sp], w0)
            rows[3][:, sp] = linear_rows(w, curves.c2[sp], w0)
        return Family(a=rows[0], b=rows[1], p=rows[2], q=rows[3], rows=rows)

    def values(self, curves: Curves, m: IntArray, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``f(s)`` and ``f'(s)`` at points ``(m, s)``, each ``(K, n)``."""
        a, b = self.a[:, m], self.b[:, m]
        val = a + s[None, :] * b
        der = b
        if curves.spline is not None:
            k = indices(curves.spline[m])
            if k.size:
                der = b.copy()
                coef = _bernstein(self, m[k])
                val[:, k] = _cubic(coef, s[k])
                der[:, k] = _cubic_der(coef, s[k])
                rat = curves._rational(m[k])
                if rat.size:  # f = F/W, f' = (F' − f W')/W
                    kr = k[rat]
                    w = curves._w(m[kr])
                    wc = (w[:, 0], w[:, 1], w[:, 2], w[:, 3])
                    cr = tuple(x[:, rat] * wk for x, wk in zip(coef, wc, strict=True))
                    hom = (cr[0], cr[1], cr[2], cr[3])
                    den = _cubic(tuple(x[None, :] for x in wc), s[kr])  # type: ignore[arg-type]
                    dden = _cubic_der(tuple(x[None, :] for x in wc), s[kr])  # type: ignore[arg-type]
                    f = _cubic(hom, s[kr]) / den
                    val[:, kr] = f
                    der[:, kr] = (_cubic_der(hom, s[kr]) - f * dden) / den
        arc = indices(curves._round(m))
        if arc.size:
            ma = m[arc]
            sa = s[arc]
            phi = curves.phi0[ma] + sa * curves.sweep[ma]
            r = curves.r0[ma] + sa * curves.dr[ma]
            c, sn = np.cos(phi), np.sin(phi)
            p, q = self.p[:, ma], self.q[:, ma]
            trig = p * c + q * sn
            val[:, arc] += r * trig
            der[:, arc] += curves.dr[ma] * trig + r * curves.sweep[ma] * (q * c - p * sn)
        return val, der


Bernstein = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


def _bernstein(fam: Family, m: IntArray) -> Bernstein:
    """The Bernstein coefficients ``c_0..c_3`` ``(K, n)`` of the family on splines ``m``."""
    a = fam.a[:, m]
    return a, fam.p[:, m], fam.q[:, m], a + fam.b[:, m]


def _cubic(c: Bernstein, s: FloatArray) -> FloatArray:
    """``Σ B_k(s) c_k`` at ``s`` ``(n,)`` (``c_0`` and ``c_3`` exactly at the ends)."""
    u, v = s[None, :], 1.0 - s[None, :]
    out: FloatArray = v * v * v * c[0] + 3.0 * u * v * (v * c[1] + u * c[2]) + u * u * u * c[3]
    return out


def _cubic_der(c: Bernstein, s: FloatArray) -> FloatArray:
    """``d/ds Σ B_k(s) c_k`` at ``s``."""
    u, v = s[None, :], 1.0 - s[None, :]
    out: FloatArray = 3.0 * (v * v * (c[1] - c[0]) + 2.0 * u * v * (c[2] - c[1])
                             + u * u * (c[3] - c[2]))
    return out


def _spline_ranges(c: Bernstein, t0: FloatArray, t1: FloatArray, second: bool
                   ) -> tuple[FloatArray, ...]:
    """Exact ranges of a cubic ``f`` (Bernstein coefficients ``c``), of ``f'`` and ``f''``
    over ``[t0, t1]``, and ``f`` at the ends and the midpoint.

    A cubic's extremes on an interval are at its ends or where ``f' = 0``; ``f'``, a
    quadratic ``A s² + B s + C``, has its roots by the cancellation-free formula
    ``q = −(B + sgn(B)√(B² − 4AC))/2``, ``q/A``, ``C/q`` (a vanishing ``A`` leaves the one
    root ``−C/B``); ``f'``'s own extreme is at its vertex ``−B/(2A)``; ``f''`` is affine.
    Every candidate is a point of the interval where the value is computed, so the ranges
    are attained values: exact up to the rounding of the evaluation and of the roots (an
    error ``δ`` in a root changes the value at it by ``|f''| δ²/2``, below 1e-20 here),
    which the decision band covers. Returns ``lo, hi, d_lo, d_hi, d2_lo, d2_hi, v0, v1,
    fm``, each ``(K, n)`` (``d2`` zeros without ``second``).
    """
    d0, d1, d2 = c[1] - c[0], c[2] - c[1], c[3] - c[2]
    qa, qb, qc = d0 - 2.0 * d1 + d2, 2.0 * (d1 - d0), d0  # f'/3 = qa s² + qb s + qc
    v0, v1 = _cubic(c, t0), _cubic(c, t1)
    lo, hi = np.minimum(v0, v1), np.maximum(v0, v1)
    lo_s, hi_s = t0[None, :], t1[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = qb * qb - 4.0 * qa * qc
        q = -0.5 * (qb + np.copysign(np.sqrt(np.maximum(disc, 0.0)), qb))
        vertex = -qb / (2.0 * qa)
        cands = (q / qa, qc / q, vertex)
    for r in cands:
        inside = np.isfinite(r) & (r > lo_s) & (r < hi_s)
        if inside.any():
            rr = np.where(inside, r, lo_s)
            u, v = rr, 1.0 - rr
            fr = v * v * v * c[0] + 3.0 * u * v * (v * c[1] + u * c[2]) + u * u * u * c[3]
            lo = np.where(inside, np.minimum(lo, fr), lo)
            hi = np.where(inside, np.maximum(hi, fr), hi)
    e0, e1 = _cubic_der(c, t0), _cubic_der(c, t1)
    d_lo, d_hi = np.minimum(e0, e1), np.maximum(e0, e1)
    inside = np.isfinite(vertex) & (vertex > lo_s) & (vertex < hi_s)
    if inside.any():
        u = np.where(inside, vertex, lo_s)
        v = 1.0 - u
        ev = 3.0 * (v * v * d0 + 2.0 * u * v * d1 + u * u * d2)
        d_lo = np.where(inside, np.minimum(d_lo, ev), d_lo)
        d_hi = np.where(inside, np.maximum(d_hi, ev), d_hi)
    if second:
        g0 = 6.0 * ((1.0 - t0)[None, :] * (d1 - d0) + t0[None, :] * (d2 - d1))
        g1 = 6.0 * ((1.0 - t1)[None, :] * (d1 - d0) + t1[None, :] * (d2 - d1))
        d2_lo, d2_hi = np.minimum(g0, g1), np.maximum(g0, g1)
    else:
        d2_lo = d2_hi = np.zeros(v0.shape)
    fm = _cubic(c, 0.5 * (t0 + t1))
    return lo, hi, d_lo, d_hi, d2_lo, d2_hi, v0, v1, fm


def cos_range(x0: FloatArray, x1: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Exact range of ``cos`` over ``[x0, x1]`` (elementwise, ``x0 ≤ x1``), rad.

    The maximum 1 is reached iff the interval holds a multiple of 2π, the minimum −1 iff
    it holds an odd multiple of π; otherwise the extremes are at the ends (cos is
    monotone between its critical points).
    """
    c0, c1 = np.cos(x0), np.cos(x1)
    has_max = np.ceil(x0 / TWO_PI) <= np.floor(x1 / TWO_PI)
    has_min = np.ceil((x0 - np.pi) / TWO_PI) <= np.floor((x1 - np.pi) / TWO_PI)
    lo = np.where(has_min, -1.0, np.minimum(c0, c1))
    hi = np.where(has_max, 1.0, np.maximum(c0, c1))
    return lo, hi


@dataclass(frozen=True, eq=False)
class Ranges:
    """Enclosures over pieces, each ``(K, n)``: ``f ∈ [lo, hi]``, ``f' ∈ [d_lo, d_hi]``,
    ``f'' ∈ [d2_lo, d2_hi]``.

    ``v0``, ``v1`` are the values at the piece ends (exact up to rounding); ``d2_lo``,
    ``d2_hi`` are ``None`` where :func:`family_ranges` was asked for ``second=False``.
    """

    lo: FloatArray
    hi: FloatArray
    d_lo: FloatArray
    d_hi: FloatArray
    v0: FloatArray
    v1: FloatArray
    d2_lo: FloatArray | None
    d2_hi: FloatArray | None
    #: ``f`` at the midpoints of the pieces on arcs, ``(K, n_arcs)`` in the order of
    #: ``is_arc.nonzero()`` (the arcs' mean-value forms compute it; their callers reuse it).
    arc_mid: FloatArray


def mul_range(
    al: FloatArray, ah: FloatArray, bl: FloatArray, bh: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Interval product ``[al, ah] × [bl, bh]``, elementwise.

    Parameters
    ----------
    al, ah, bl, bh : broadcastable arrays
        The two intervals' ends (``al ≤ ah``, ``bl ≤ bh``), any units.

    Returns
    -------
    lo, hi
        The product's ends, in the product of the operands' units: the least and the
        greatest of the four corner products (exact up to their rounding).

    Four products and three ``minimum``/``maximum`` each, rather than ``np.stack`` and
    reductions: on the small arrays of a short program numpy's per-call cost dominates.
    """
    p1, p2, p3, p4 = al * bl, al * bh, ah * bl, ah * bh
    return (
        np.minimum(np.minimum(p1, p2), np.minimum(p3, p4)),
        np.maximum(np.maximum(p1, p2), np.maximum(p3, p4)),
    )


def family_ranges(
    fam: Family,
    curves: Curves,
    m: IntArray | None,
    s0: FloatArray,
    s1: FloatArray,
    *,
    second: bool = True,
) -> Ranges:
    """Certified enclosures of ``f`` and ``f'`` over pieces ``[s0, s1]`` of motions ``m``.

    Parameters
    ----------
    fam
        K functions on the N motions of ``curves``.
    curves
        The motions' curves.
    m : (n,) or None
        Motion index of each piece; ``None`` means one piece per motion, in order.
    s0, s1 : (n,)
        Parameter interval of each piece, ``0 ≤ s0 ≤ s1 ≤ 1``.
    second
        Also enclose ``f''`` (only the joint speeds' mean-value forms use it; on a short
        program its dozen numpy calls are a tenth of the function).

    Returns
    -------
    Ranges
        ``f([s0, s1]) ⊂ [lo, hi]``, ``f'([s0, s1]) ⊂ [d_lo, d_hi]`` and (with
        ``second``) ``f''([s0, s1]) ⊂ [d2_lo, d2_hi]``, ``(K, n)`` each
        (up to the rounding bound of the module docstring). Exact for straight motions.
    """
    if m is None:
        a, b, is_arc = fam.a, fam.b, curves.is_arc
    else:
        a, b, is_arc = fam.a[:, m], fam.b[:, m], curves.is_arc[m]
    v0 = a + s0 * b
    v1 = a + s1 * b
    f_lo = np.minimum(v0, v1)
    f_hi = np.maximum(v0, v1)
    d_lo = b
    d_hi = b
    d2_lo = np.zeros(b.shape) if second else None
    d2_hi = np.zeros(b.shape) if second else None
    arc = curved = indices(is_arc)
    spl = arc[:0]
    if curves.spline is not None:
        sp_mask = curves.spline if m is None else curves.spline[m]
        spl = indices(sp_mask)
        arc = indices(is_arc & ~sp_mask)
    fm = np.zeros((a.shape[0], 0))
    if arc.size:
        d_lo = b.copy()
        d_hi = b.copy()
        ma = arc if m is None else m[arc]
        t0, t1 = s0[arc], s1[arc]
        sw = curves.sweep[ma]
        x0 = curves.phi0[ma] + t0 * sw
        x1 = curves.phi0[ma] + t1 * sw
        xl = np.minimum(x0, x1)
        xh = np.maximum(x0, x1)
        r0 = curves.r0[ma] + t0 * curves.dr[ma]
        r1 = curves.r0[ma] + t1 * curves.dr[ma]
        rl = np.minimum(r0, r1)
        rh = np.maximum(r0, r1)
        p, q = fam.p[:, ma], fam.q[:, ma]
        amp = np.hypot(p, q)
        psi = np.arctan2(q, p)
        # p cos φ + q sin φ = R cos(φ − ψ);  its φ-derivative: R cos(φ − ψ + π/2).
        cl, ch = cos_range(xl - psi, xh - psi)
        tl, th = amp * cl, amp * ch
        cl, ch = cos_range(xl - psi + 0.5 * np.pi, xh - psi + 0.5 * np.pi)
        ul, uh = amp * cl, amp * ch
        trig0 = p * np.cos(x0) + q * np.sin(x0)
        trig1 = p * np.cos(x1) + q * np.sin(x1)
        v0[:, arc] += r0 * trig0
        v1[:, arc] += r1 * trig1
        # natural enclosure of f: affine part + r·trig (r ≥ 0)
        nat_lo = f_lo[:, arc] + np.minimum(rl * tl, rh * tl)
        nat_hi = f_hi[:, arc] + np.maximum(rl * th, rh * th)
        # f' = b + dr·trig + r·Δ·trig⊥
        drc = curves.dr[ma]
        e1l, e1h = np.minimum(drc * tl, drc * th), np.maximum(drc * tl, drc * th)
        rsl, rsh = np.minimum(rl * sw, rh * sw), np.maximum(rl * sw, rh * sw)
        dl, dh = mul_range(rsl, rsh, ul, uh)
        dl += b[:, arc] + e1l
        dh += b[:, arc] + e1h
        # mean-value form around the midpoint
        sm = 0.5 * (t0 + t1)
        h = 0.5 * (t1 - t0)
        xm = curves.phi0[ma] + sm * sw
        rm = curves.r0[ma] + sm * curves.dr[ma]
        fm = a[:, arc] + sm * b[:, arc] + rm * (p * np.cos(xm) + q * np.sin(xm))
        dmax = np.maximum(np.abs(dl), np.abs(dh))
        lo_arc = np.maximum(nat_lo, fm - h * dmax)
        hi_arc = np.minimum(nat_hi, fm + h * dmax)
        # the end values belong to the range: keep them inside it despite rounding
        f_lo[:, arc] = np.minimum(lo_arc, np.minimum(v0[:, arc], v1[:, arc]))
        f_hi[:, arc] = np.maximum(hi_arc, np.maximum(v0[:, arc], v1[:, arc]))
        d_lo[:, arc] = dl
        d_hi[:, arc] = dh
        if d2_lo is not None and d2_hi is not None:
            # f'' = 2·dr·Δ·trig⊥ − r·Δ²·trig
            a1l, a1h = (
                np.minimum(2 * drc * sw * ul, 2 * drc * sw * uh),
                np.maximum(2 * drc * sw * ul, 2 * drc * sw * uh),
            )
            r2l, r2h = rl * sw * sw, rh * sw * sw  # r·Δ² ≥ 0
            p2_lo, p2_hi = mul_range(r2l, r2h, tl, th)
            d2_lo[:, arc] = a1l - p2_hi
            d2_hi[:, arc] = a1h - p2_lo
    if spl.size:
        if d_lo is b:
            d_lo, d_hi = b.copy(), b.copy()
        ms = spl if m is None else m[spl]
        coef = _bernstein(fam, ms)
        lo_s, hi_s, dl_s, dh_s, d2l_s, d2h_s, v0_s, v1_s, fm_s = _spline_ranges(
            coef, s0[spl], s1[spl], second)
        rat = curves._rational(ms)
        if rat.size:
            from pkmcheck.rational import rational_ranges

            out = rational_ranges((coef[0][:, rat], coef[1][:, rat], coef[2][:, rat],
                                   coef[3][:, rat]), curves._w(ms[rat]), s0[spl][rat],
                                  s1[spl][rat], second)
            for arr, part in zip((lo_s, hi_s, dl_s, dh_s, d2l_s, d2h_s, v0_s, v1_s, fm_s), out,
                                 strict=True):
                arr[:, rat] = part
        f_lo[:, spl], f_hi[:, spl] = lo_s, hi_s
        d_lo[:, spl], d_hi[:, spl] = dl_s, dh_s
        v0[:, spl], v1[:, spl] = v0_s, v1_s
        if d2_lo is not None and d2_hi is not None:
            d2_lo[:, spl], d2_hi[:, spl] = d2l_s, d2h_s
        # the midpoints in the order of the curved pieces, as the callers read them
        fm_all = np.empty((a.shape[0], curved.size))
        fm_all[:, np.searchsorted(curved, arc)] = fm
        fm_all[:, np.searchsorted(curved, spl)] = fm_s
        fm = fm_all
    return Ranges(f_lo, f_hi, d_lo, d_hi, v0, v1, d2_lo, d2_hi, fm)

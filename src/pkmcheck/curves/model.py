"""The exact curves of motions (:class:`Curves`): one struct of arrays for lines, arcs,
helices, splines and NURBS pieces, and their points, derivatives and path speeds at any
parameters (the formula is the one of :mod:`pkmcheck.curves`)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from pkmcheck.arrays import BoolArray, FloatArray, IntArray, indices
from pkmcheck.curves.arcs import _row_norms, _tangent_norms, spiral_lengths
from pkmcheck.curves.bezier import (
    bezier_derivatives,
    bezier_least_speeds,
    bezier_lengths,
    bezier_points,
    bezier_speed_bounds,
)

__all__ = ["Curves"]


@dataclass(frozen=True, eq=False)
class Curves:
    """The exact curves of N motions (the formula is the one of :mod:`pkmcheck.curves`).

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
        # np.take: a few times faster than fancy indexing on 2-D arrays
        return self.with_columns(lambda _name, column: np.take(column, idx, axis=0))

    def with_columns(self, make: Callable[[str, np.ndarray[Any, Any]], Any]) -> Curves:
        """Curves whose every column is ``make(name, column)`` of this one's (an absent
        optional column stays absent): rows taken, joined, put behind others."""
        columns: dict[str, Any] = {f.name: None if (c := getattr(self, f.name)) is None
                                   else make(f.name, c) for f in fields(self)}
        return Curves(**columns)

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

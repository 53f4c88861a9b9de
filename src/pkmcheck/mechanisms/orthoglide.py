"""The Orthoglide: three prismatic joints on fixed rails, three legs of fixed length to a
platform of fixed orientation (Wenger & Chablat, "Design of a Three-Axis Isotropic
Parallel Manipulator for Machining Applications: The Orthoglide", 2002; Pashkevich,
Chablat & Wenger, "The Orthoglide: Kinematics and Workspace Analysis").

Conventions, for each leg ``i`` in {1, 2, 3} (the planar 2-PRR's, one dimension up):

- ``O_i`` rail origin and ``u_i`` unit rail direction, 3-D; the slider sits at
  ``C_i = O_i + ρ_i u_i``, ``ρ_i`` the actuated joint, mm;
- a parallelogram leg of length ``L_i`` joins ``C_i`` to the tool point ``P``. The
  platform keeps its orientation, so the offset of the leg's platform joint from ``P`` is
  a constant vector, folded into ``O_i``: the constraint is ``|P − C_i| = L_i``;
- ``v_i = P − C_i`` the leg vector; with ``w = P − O_i``, ``t_i = u_i·w`` (along the rail)
  and ``n_i = w − t_i u_i`` (across it, ``|n_i|`` the distance of ``P`` to the rail), the
  leg reaches ``P`` when ``|n_i| ≤ L_i``, and then ``u_i·v_i = t_i − ρ_i = ±r_i`` with
  ``r_i = √(L_i² − |n_i|²)``;
- ``σ_i = sign(u_i·v_i)``, the **working mode** (whether the leg leans ahead of its
  slider along the rail or behind it), fixed for the machine: ``ρ_i = t_i − σ_i r_i``;
- ``τ = sign(det A)``, the **assembly mode**: ``det A = v_1·((C_2 − C_1) × (C_3 − C_1))``
  is the signed distance of ``P`` from the plane of the three sliders times twice their
  triangle's area, so ``τ`` picks one of the two intersections of the three spheres.

Velocity: differentiating ``|P − C_i|² = L_i²`` gives ``v_i·Ṗ = (u_i·v_i) ρ̇_i``, i.e.
``A Ṗ = B ρ̇`` with ``A = [v_1ᵀ; v_2ᵀ; v_3ᵀ]`` and ``B = diag(u_i·v_i)``; ``J = A⁻¹B`` and
the rows of ``J⁻¹ = B⁻¹A`` are ``m_i = v_i / (u_i·v_i) = u_i + σ_i n_i / r_i``, the
gradients of ``ρ_i``. The velocity amplification factors ``λ_1 ≤ λ_2 ≤ λ_3`` are the
singular values of ``J``. A **serial** singularity is ``u_i·v_i = 0`` (a leg perpendicular
to its rail: the edge of what it reaches), a **parallel** one ``det A = 0`` (the three
legs coplanar). The Orthoglide's rails are mutually orthogonal and, at its isotropic
posture, its legs are parallel to them (``v_i = L_i u_i``): there ``J = I``.

Every method takes ``(N, 3)`` arrays and returns arrays; none loops over points.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import BoolArray, FloatArray
from pkmcheck.mechanisms.base import (
    LegLengths,
    as_points,
    interval_matvec,
    product_range,
    square_range,
)
from pkmcheck.mechanisms.spatial import SpatialBoxBounds, SpatialPostures

if TYPE_CHECKING:
    from pkmcheck.kinematics.machine import MachineDescription

__all__ = ["SV_SLACK", "OrthoglideMechanism", "singular_value_brackets", "singular_values"]


def _points3(points: npt.ArrayLike) -> FloatArray:
    """``points`` as a float ``(N, 3)`` array, mm."""
    return as_points(points, 3)


def _compiled() -> Any:
    """The compiled singular values and legs' boxes (``_orthoglide.c``), built at install
    time where a C compiler and Python's headers are; ``None`` elsewhere."""
    try:
        from pkmcheck.mechanisms import _orthoglide
    except ImportError:
        return None
    return _orthoglide


#: The compiled singular values and legs' boxes, or None (the tests set it to None to run
#: LAPACK's and numpy's).
compiled = _compiled()


def singular_values(m: FloatArray) -> FloatArray:
    """Singular values of ``(N, 3, 3)`` matrices, descending, ``(N, 3)``; NaN for a matrix
    with a non-finite entry.

    One-sided Jacobi rotations in C where :data:`compiled` is built, LAPACK's batched
    SVD on the finite matrices otherwise: both accurate to a few units of 2⁻⁵³ of each
    matrix's Frobenius norm (Demmel and Veselić, SIAM J. Matrix Anal. Appl. 13(4), 1992),
    far inside the validation's decision band on the margins they enter (1e-9,
    :data:`pkmcheck.validate.machine_numbers.DECISION_EPS`); the C is five times faster
    than LAPACK on 200,000 matrices (0.11 s against 0.57 s). The trigonometric closed
    form of a symmetric 3 × 3 eigenproblem was only twice as fast as LAPACK and loses
    half the digits where two singular values are close (1.8e-8 relative on random
    matrices, against 1e-16), which the certified bounds cannot afford
    (:func:`singular_value_brackets` is a screen)."""
    if compiled is not None:
        flat = np.ascontiguousarray(m, dtype=np.float64).reshape(-1, 9)
        values = np.empty((flat.shape[0], 3))
        compiled.singular_values(flat, values)
        return values
    out = np.full(m.shape[:2], np.nan)
    ok = np.isfinite(m).all(axis=(1, 2))
    if ok.any():
        out[ok] = np.linalg.svd(m[ok], compute_uv=False)
    return out


#: The brackets' half-width in the eigenvalues of ``MᵀM`` (:func:`singular_value_brackets`),
#: relative to its trace: the trigonometric form's error is at most about √ε of it
#: (1.5e-8: ``acos`` near ±1 where two eigenvalues meet), LAPACK's a few ε.
SV_SLACK = 1e-6


def singular_value_brackets(m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Brackets ``(lo, hi)`` ``(N, 3)``, descending, of the singular values of ``(N, 3, 3)``
    matrices that hold LAPACK's (:func:`singular_values`), without it: the eigenvalues
    ``μ`` of the symmetric ``G = MᵀM`` by the trigonometric closed form (Smith, "Eigenvalues
    of a symmetric 3 × 3 matrix", Comm. ACM 4(4), 1961), widened by :data:`SV_SLACK` of
    ``tr G``, then ``σ = √μ``. NaN for a matrix with a non-finite entry.

    A screen, not a result: the form loses half the digits where two singular values
    meet, so a caller that reports a singular value takes LAPACK's where the brackets
    cannot decide (:func:`pkmcheck.validate.spatial_fast.least_point_objectives`)."""
    g = np.einsum("nki,nkj->nij", m, m)
    g00, g11, g22 = g[:, 0, 0], g[:, 1, 1], g[:, 2, 2]
    g01, g02, g12 = g[:, 0, 1], g[:, 0, 2], g[:, 1, 2]
    trace = g00 + g11 + g22
    q = trace / 3.0
    b00, b11, b22 = g00 - q, g11 - q, g22 - q
    off = g01 * g01 + g02 * g02 + g12 * g12
    p = np.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off) / 6.0)
    # r = det(B / p) / 2, B scaled first: p³ underflows where p is tiny but not 0
    scale = 1.0 / np.where(p > 0.0, p, 1.0)
    c00, c11, c22 = b00 * scale, b11 * scale, b22 * scale
    c01, c02, c12 = g01 * scale, g02 * scale, g12 * scale
    r = 0.5 * (c00 * (c11 * c22 - c12 * c12) - c01 * (c01 * c22 - c12 * c02)
               + c02 * (c01 * c12 - c11 * c02))
    phi = np.arccos(np.clip(np.nan_to_num(r), -1.0, 1.0)) / 3.0
    top = q + 2.0 * p * np.cos(phi)
    least = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    mu = np.stack([top, 3.0 * q - top - least, least], axis=1)
    slack = (SV_SLACK * trace)[:, None]
    lo = np.sqrt(np.maximum(mu - slack, 0.0))
    hi = np.sqrt(np.maximum(mu + slack, 0.0))
    bad = ~np.isfinite(m).all(axis=(1, 2))
    lo[bad], hi[bad] = np.nan, np.nan
    return lo, hi


def _cross_range(
    a: tuple[FloatArray, FloatArray], b: tuple[FloatArray, FloatArray]
) -> tuple[FloatArray, FloatArray]:
    """An enclosure of ``a × b`` for vectors in the boxes ``a``, ``b`` (each ``(K, 3)``
    lo/hi), by interval products."""
    lo = np.empty_like(a[0])
    hi = np.empty_like(a[0])
    for k in range(3):  # the three components: whole arrays each
        i, j = (k + 1) % 3, (k + 2) % 3
        p_lo, p_hi = product_range(a[0][:, i], a[1][:, i], b[0][:, j], b[1][:, j])
        q_lo, q_hi = product_range(a[0][:, j], a[1][:, j], b[0][:, i], b[1][:, i])
        lo[:, k] = p_lo - q_hi
        hi[:, k] = p_hi - q_lo
    return lo, hi


@dataclass(frozen=True, eq=False)
class OrthoglideMechanism(LegLengths):
    """Three prismatic-spherical legs on fixed rails, a platform of fixed orientation.

    Attributes
    ----------
    rail_origins : (3, 3)
        ``O_1, O_2, O_3`` (rows), mm.
    rail_directions : (3, 3)
        ``u_1, u_2, u_3`` (rows), unit vectors.
    leg_lengths : (3,)
        ``L_1, L_2, L_3``, mm.
    working_modes : (3,)
        ``σ_i`` in {−1, +1}.
    assembly_mode : int
        ``τ`` in {−1, +1}.
    """

    rail_origins: FloatArray
    rail_directions: FloatArray
    leg_lengths: FloatArray
    working_modes: FloatArray
    assembly_mode: int

    @property
    def dof(self) -> int:
        """3: the mechanism moves the tool in X, Y and Z."""
        return 3

    @property
    def morphology(self) -> str:
        return "orthoglide"

    @property
    def is_serial(self) -> bool:
        """Not a serial machine (what the planar consumers ask first)."""
        return False

    @property
    def kernel(self) -> None:
        """No compiled closed-form enclosures know this morphology."""
        return None

    @staticmethod
    def from_description(machine: MachineDescription) -> OrthoglideMechanism:
        """Build from a machine description's three spatial legs (the description has
        checked them: 3-D origins, unit directions, rails pairwise not parallel)."""
        legs = machine.legs
        if len(legs) != 3 or any(leg.rail_direction is None for leg in legs):
            raise ValueError(f"machine {machine.name!r} has no three spatial legs")
        return OrthoglideMechanism(
            rail_origins=np.array([leg.rail_origin for leg in legs], dtype=np.float64),
            rail_directions=np.array([leg.rail_direction for leg in legs], dtype=np.float64),
            leg_lengths=np.array([leg.length for leg in legs], dtype=np.float64),
            working_modes=np.array([leg.working_mode for leg in legs], dtype=np.float64),
            assembly_mode=int(machine.assembly_mode),
        )

    # -- position -------------------------------------------------------------------

    def rail_coordinates(self, points: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``t_i = u_i·(P − O_i)`` ``(N, 3)`` and ``n_i = w − t_i u_i`` ``(N, 3 legs, 3)``,
        mm."""
        p = _points3(points)
        w = p[:, None, :] - self.rail_origins[None, :, :]
        t = np.einsum("nij,ij->ni", w, self.rail_directions)
        n = w - t[:, :, None] * self.rail_directions[None, :, :]
        return t, n

    def _solve(self, points: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
        """Joints, ``u_i·v_i = σ_i r_i``, ``n_i`` and reachability."""
        t, n = self.rail_coordinates(points)
        radicand = self.leg_lengths[None, :] ** 2 - np.einsum("nij,nij->ni", n, n)
        reachable = np.all(radicand >= 0.0, axis=1)
        with np.errstate(invalid="ignore"):
            u_dot_v = self.working_modes[None, :] * np.sqrt(radicand)
        return t - u_dot_v, u_dot_v, n, reachable

    def inverse_kinematics(self, points: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        """Joints ``ρ_i = t_i − σ_i √(L_i² − |n_i|²)`` in the machine's working modes.

        Parameters
        ----------
        points : (N, 3) array_like
            Tool points in the base frame, mm.

        Returns
        -------
        joints : (N, 3) ndarray
            mm; NaN where a leg cannot reach.
        reachable : (N,) bool ndarray
            ``|n_i| ≤ L_i`` for the three legs.
        """
        joints, _, _, reachable = self._solve(points)
        return joints, reachable

    def slider_positions(self, joints: npt.ArrayLike) -> FloatArray:
        """``C_i = O_i + ρ_i u_i``, ``(N, 3 legs, 3)``, mm."""
        rho = _points3(joints)
        return self.rail_origins[None] + rho[:, :, None] * self.rail_directions[None]

    def forward_kinematics(self, joints: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        """The tool point of joints, in the machine's assembly mode ``τ``.

        ``P`` is on the spheres ``(C_i, L_i)``: subtracting the first sphere's equation
        from the others leaves two planes, ``2(C_j − C_1)·P = |C_j|² − |C_1|² − L_j² +
        L_1²``; their line meets the sliders' plane (normal ``N = (C_2 − C_1) × (C_3 −
        C_1)``) at ``X`` (Cramer's rule by cross products), and ``P = X + τ h N/|N|`` with
        ``h² = L_1² − |X − C_1|²`` (``det A = τ h |N|``: see the module's conventions).

        Parameters
        ----------
        joints : (N, 3) array_like
            ``ρ``, mm.

        Returns
        -------
        points : (N, 3) ndarray
            mm; NaN where the spheres do not meet (or the sliders are aligned).
        assembled : (N,) bool ndarray
        """
        c = self.slider_positions(joints)
        c1, c2, c3 = c[:, 0], c[:, 1], c[:, 2]
        l1, l2, l3 = self.leg_lengths
        a, b = 2.0 * (c2 - c1), 2.0 * (c3 - c1)
        normal = np.cross(c2 - c1, c3 - c1)
        sq1 = np.einsum("ni,ni->n", c1, c1)
        ra = np.einsum("ni,ni->n", c2, c2) - sq1 - l2 * l2 + l1 * l1
        rb = np.einsum("ni,ni->n", c3, c3) - sq1 - l3 * l3 + l1 * l1
        rc = np.einsum("ni,ni->n", normal, c1)
        bn, na, ab = np.cross(b, normal), np.cross(normal, a), np.cross(a, b)
        det = np.einsum("ni,ni->n", a, bn)
        norm = np.sqrt(np.einsum("ni,ni->n", normal, normal))
        with np.errstate(divide="ignore", invalid="ignore"):
            x = (ra[:, None] * bn + rb[:, None] * na + rc[:, None] * ab) / det[:, None]
            d = x - c1
            h_sq = l1 * l1 - np.einsum("ni,ni->n", d, d)
            assembled = (norm > 0) & np.isfinite(h_sq) & (h_sq >= 0)
            h = np.sqrt(np.where(assembled, h_sq, np.nan))
            p = x + (self.assembly_mode * h / norm)[:, None] * normal
        p[~assembled] = np.nan
        return p, assembled

    def leg_vectors(self, points: npt.ArrayLike) -> FloatArray:
        """``v_i = P − C_i = n_i + σ_i r_i u_i`` for the working-mode solution,
        ``(N, 3 legs, 3)``, mm; NaN where unreachable."""
        _, u_dot_v, n, _ = self._solve(points)
        return n + u_dot_v[:, :, None] * self.rail_directions[None]

    # -- velocity -------------------------------------------------------------------

    def parallel_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        """``A = [v_1ᵀ; v_2ᵀ; v_3ᵀ]``, ``(N, 3, 3)``, mm."""
        return self.leg_vectors(points)

    def serial_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        """``B = diag(u_i·v_i)``, ``(N, 3, 3)``, mm."""
        _, u_dot_v, _, _ = self._solve(points)
        out = np.zeros((u_dot_v.shape[0], 3, 3))
        idx = np.arange(3)
        out[:, idx, idx] = u_dot_v
        return out

    def postures(self, points: npt.ArrayLike) -> SpatialPostures:
        """Joints, ``J⁻¹``, singularity measures and λ at tool points ``(N, 3)``, mm.

        The serial measures are the signed cosines ``u_i·v_i / L_i`` (``σ_i`` where the
        leg is along its rail, 0 perpendicular to it); the parallel measure is
        ``τ det A / (L_1 L_2 L_3)``, the determinant of the legs' unit vectors signed so
        that it is positive in the machine's assembly mode (1 at the isotropic posture).
        """
        p = _points3(points)
        joints, u_dot_v, n, reachable = self._solve(p)
        v = n + u_dot_v[:, :, None] * self.rail_directions[None]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_jac = v / u_dot_v[:, :, None]
            # λ_1 ≤ λ_2 ≤ λ_3: the reciprocals of J⁻¹'s singular values (descending)
            lam = 1.0 / singular_values(inv_jac)
        det_a = np.linalg.det(np.where(np.isfinite(v), v, 0.0))
        det_a = np.where(reachable, det_a, np.nan)
        return SpatialPostures(
            points=p,
            joints=joints,
            reachable=reachable,
            inverse_jacobian=inv_jac,
            serial_measures=u_dot_v / self.leg_lengths[None, :],
            parallel_measure=self.assembly_mode * det_a / float(np.prod(self.leg_lengths)),
            amplification_factors=lam,
        )

    # -- the zone ---------------------------------------------------------------------

    def feasibility_margin(
        self, joints: npt.ArrayLike, lambda_bounds: tuple[float, float]
    ) -> FloatArray:
        """``min(σ_i cos_i, λ_1/λ_min − 1, 1 − λ_3/λ_max)`` on the posture assembled in
        mode τ, ``(N,)``, dimensionless; −1 where it does not assemble.

        ``cos_i = u_i·v_i / L_i`` is taken on the forward-kinematics posture, so a leg
        that has flipped to the other working mode shows a cosine of the wrong sign. A
        parallel singularity makes ``λ_3`` infinite, so the margin is negative there.
        """
        rho = _points3(joints)
        points, assembled = self.forward_kinematics(rho)
        v = points[:, None, :] - self.slider_positions(rho)
        b = np.einsum("nij,ij->ni", v, self.rail_directions)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = 1.0 / singular_values(v / b[:, :, None])
        cosines = self.working_modes[None, :] * b / self.leg_lengths[None, :]
        lam_min, lam_max = lambda_bounds
        terms = np.concatenate(
            [cosines, (lam[:, 0] / lam_min - 1.0)[:, None], (1.0 - lam[:, 2] / lam_max)[:, None]],
            axis=1,
        )
        margin = np.min(terms, axis=1)
        out: FloatArray = np.where(assembled & np.isfinite(margin), margin, -1.0)
        return out

    def feasible_postures(
        self, postures: SpatialPostures, lambda_bounds: tuple[float, float]
    ) -> BoolArray:
        """``(N,)``: reached, every leg's signed cosine of the sign of its working mode,
        the parallel measure (signed by τ) positive, ``λ_min < λ_1`` and
        ``λ_3 < λ_max``."""
        lam = postures.amplification_factors
        lam_min, lam_max = lambda_bounds
        with np.errstate(invalid="ignore"):
            ok: BoolArray = (
                postures.reachable
                & np.all(postures.serial_measures * self.working_modes[None, :] > 0, axis=1)
                & (postures.parallel_measure > 0)
                & (lam[:, 0] > lam_min)
                & (lam[:, 2] < lam_max)
            )
        return ok

    def search_box(self) -> tuple[FloatArray, FloatArray]:
        """The point nearest the three rails (least squares) ± twice the longest leg, mm:
        a reachable point is within ``L_i`` of rail ``i``, so within a few leg lengths of
        it (the rails are pairwise not parallel)."""
        u, o = self.rail_directions, self.rail_origins
        proj = np.eye(3)[None] - u[:, :, None] * u[:, None, :]
        near = np.linalg.lstsq(proj.sum(axis=0), np.einsum("ijk,ik->j", proj, o), rcond=None)[0]
        reach = 2.0 * float(self.leg_lengths.max())
        lo: FloatArray = near - reach
        hi: FloatArray = near + reach
        return lo, hi

    def reach_box(self, limits: FloatArray) -> tuple[FloatArray, FloatArray]:
        """A box ``(lo (3,), hi (3,))`` holding every point reachable with the joints in
        ``limits`` ``(3, 2)``: ``P`` lies within ``L_i`` of the segment of rail ``i``
        between its limits, so within the box of that segment grown by ``L_i``; the
        three boxes' intersection, mm."""
        ends = self.rail_origins[:, None, :] + limits[:, :, None] * self.rail_directions[:, None, :]
        grow = self.leg_lengths[:, None]
        lo = (ends.min(axis=1) - grow).max(axis=0)
        hi = (ends.max(axis=1) + grow).min(axis=0)
        return lo, hi

    # -- certification hooks ----------------------------------------------------------

    @property
    def leg_parameters(self) -> FloatArray:
        """``(24,)``: per leg ``i`` at ``8 i`` its rail's origin ``O_i`` (3, mm), direction
        ``u_i`` (3), length ``L_i`` (mm) and working mode ``σ_i``: the compiled passes'
        layout (``_orthoglide_legs.h``)."""
        return np.concatenate([self.rail_origins, self.rail_directions,
                               self.leg_lengths[:, None], self.working_modes[:, None]],
                              axis=1).ravel()

    def _legs(self, lo: FloatArray, hi: FloatArray) -> tuple[
        FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
        FloatArray
    ]:
        """:meth:`_leg_boxes` and :meth:`_inverse_jacobian_box` over boxes ``[lo, hi]``
        ``(K, 3)`` (mm): ``t_lo, t_hi, n_lo, n_hi, r_lo, r_hi, m_lo, m_hi``. In one
        compiled pass where :data:`compiled` is built and the boxes are finite (the same
        expressions, operation by operation, so the same bits: ``_orthoglide_legs.h``),
        by numpy's otherwise."""
        if compiled is not None and np.isfinite(lo).all() and np.isfinite(hi).all():
            k = lo.shape[0]
            t_lo, t_hi, r_lo, r_hi = (np.empty((k, 3)) for _ in range(4))
            n_lo, n_hi, m_lo, m_hi = (np.empty((k, 3, 3)) for _ in range(4))
            compiled.leg_boxes(self.leg_parameters, np.ascontiguousarray(lo, np.float64),
                               np.ascontiguousarray(hi, np.float64), t_lo, t_hi, n_lo, n_hi,
                               r_lo, r_hi, m_lo, m_hi)
            return t_lo, t_hi, n_lo, n_hi, r_lo, r_hi, m_lo, m_hi
        legs = self._leg_boxes(lo, hi)
        return (*legs, *self._inverse_jacobian_box(*legs[2:]))

    def _leg_boxes(
        self, lo: FloatArray, hi: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Over boxes ``[lo, hi]`` ``(K, 3)``: the exact ranges of ``t_i`` ``(K, 3)`` and
        of the components of ``n_i`` ``(K, 3 legs, 3)`` (both affine in ``P``: the
        centre's value ∓ the half-widths times the coefficients' moduli), and the range of
        ``r_i = √(L_i² − |n_i|²)`` ``(K, 3)`` from that of ``|n_i|²`` (the sum of its
        components' square ranges: exact when the rails are along the axes, since each
        component then depends on one coordinate only), clipped to the reach."""
        mid = 0.5 * (lo + hi)
        half = 0.5 * (hi - lo)
        u = self.rail_directions
        au = np.abs(u)
        wm = mid[:, None, :] - self.rail_origins[None]  # (K, leg, xyz)
        proj = np.eye(3)[None, :, :] - u[:, :, None] * u[:, None, :]  # (leg, 3, 3)
        aproj = np.abs(proj)
        # the sums over the coordinate written out, left to right as the compiled kernel
        # adds them (the same bits; einsum took a third longer on these small axes)
        tc = wm[:, :, 0] * u[:, 0] + wm[:, :, 1] * u[:, 1] + wm[:, :, 2] * u[:, 2]
        tr = half[:, None, 0] * au[:, 0] + half[:, None, 1] * au[:, 1] + half[:, None, 2] * au[:, 2]
        nc = (proj[None, :, :, 0] * wm[:, :, None, 0] + proj[None, :, :, 1] * wm[:, :, None, 1]
              + proj[None, :, :, 2] * wm[:, :, None, 2])
        nr = (aproj[None, :, :, 0] * half[:, None, None, 0]
              + aproj[None, :, :, 1] * half[:, None, None, 1]
              + aproj[None, :, :, 2] * half[:, None, None, 2])
        n_lo, n_hi = nc - nr, nc + nr
        sq_lo, sq_hi = square_range(n_lo, n_hi)
        n2_lo, n2_hi = sq_lo.sum(axis=2), sq_hi.sum(axis=2)
        ll = self.leg_lengths[None, :] ** 2
        r_lo = np.sqrt(np.maximum(0.0, ll - n2_hi))
        r_hi = np.sqrt(np.maximum(0.0, ll - n2_lo))
        return tc - tr, tc + tr, n_lo, n_hi, r_lo, r_hi

    def _inverse_jacobian_box(
        self, n_lo: FloatArray, n_hi: FloatArray, r_lo: FloatArray, r_hi: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """An enclosure ``(K, 3, 3)`` of ``J⁻¹``'s entries ``u_ij + σ_i n_ij / r_i`` by
        interval division (``r_i > 0`` on a box that reaches; unbounded otherwise)."""
        rl, rh = r_lo[:, :, None], r_hi[:, :, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            q = np.stack([n_lo / rl, n_lo / rh, n_hi / rl, n_hi / rh])
            q_lo = np.nan_to_num(q.min(axis=0), nan=-np.inf)
            q_hi = np.nan_to_num(q.max(axis=0), nan=np.inf)
        q_lo = np.where(rl > 0, q_lo, -np.inf)
        q_hi = np.where(rl > 0, q_hi, np.inf)
        sig = self.working_modes[None, :, None]
        u = self.rail_directions[None]
        return u + np.where(sig > 0, q_lo, -q_hi), u + np.where(sig > 0, q_hi, -q_lo)

    def joint_bounds(
        self, lo: FloatArray, hi: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """What :meth:`box_bounds` gives of the reach and the joints over boxes
        ``[lo, hi]`` ``(K, 3)`` (mm), the same expressions to the bit, without λ and the
        singularities: ``reach_lo``, ``joints_lo``, ``joints_hi``, each ``(K, 3)``."""
        t_lo, t_hi, n_lo, n_hi, r_lo, r_hi, _, _ = self._legs(lo, hi)
        return (self._reach_lo(n_lo, n_hi), *self._joint_range(t_lo, t_hi, r_lo, r_hi))

    def solved_points(
        self, points: npt.ArrayLike
    ) -> tuple[FloatArray, BoolArray, FloatArray, FloatArray]:
        """At tool points ``(N, 3)`` (mm), from one inverse kinematics: the joints
        ``(N, 3)`` and reachability ``(N,)`` of :meth:`inverse_kinematics`, and the reach
        margins ``1 − |n_i|²/L_i²`` ``(N, 3)`` and ``J⁻¹`` ``(N, 3, 3)`` (rows
        ``u_i + n_i/(u_i·v_i)``) of its ``n_i`` and ``u_i·v_i``: equal to
        :meth:`point_inverse_jacobians`' up to rounding, not to the bit."""
        joints, u_dot_v, n, reachable = self._solve(points)
        reach = 1.0 - np.einsum("nij,nij->ni", n, n) / self.leg_lengths[None, :] ** 2
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_jac = self.rail_directions[None] + n / u_dot_v[:, :, None]
        return joints, reachable, reach, inv_jac

    def point_inverse_jacobians(self, points: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """What :meth:`box_bounds` reads over the degenerate boxes ``[P, P]`` of tool points
        ``(N, 3)`` (mm), the same expressions to the bit: the reach margins
        ``1 − |n_i|²/L_i²`` ``(N, 3)`` and the matrices ``J⁻¹`` ``(N, 3, 3)`` whose singular
        values give λ there (``λ_1 = 1/σ_max``, ``λ_3 = 1/σ_min``; NaN entries where a
        leg is at its reach limit, where :meth:`box_bounds` gives ``λ_1 = 0``,
        ``λ_3 = ∞``)."""
        p = _points3(points)
        _, _, n_lo, n_hi, _, _, m_lo, m_hi = self._legs(p, p)
        with np.errstate(invalid="ignore", over="ignore"):
            centre = 0.5 * (m_lo + m_hi)
        return self._reach_lo(n_lo, n_hi), centre

    def _reach_lo(self, n_lo: FloatArray, n_hi: FloatArray) -> FloatArray:
        """``1 − max|n_i|²/L_i²`` ``(K, 3)``, unclipped: < 0 where out of reach."""
        ll = self.leg_lengths[None, :]
        _, sq_hi = square_range(n_lo, n_hi)
        out: FloatArray = 1.0 - sq_hi.sum(axis=2) / (ll * ll)
        return out

    def _reach_hi(self, n_lo: FloatArray, n_hi: FloatArray) -> FloatArray:
        """``1 − min|n_i|²/L_i²`` ``(K, 3)``: the reach margins' upper bounds."""
        ll = self.leg_lengths[None, :]
        sq_lo, _ = square_range(n_lo, n_hi)
        out: FloatArray = 1.0 - sq_lo.sum(axis=2) / (ll * ll)
        return out

    def reach_joint_rate_bounds(
        self, lo: FloatArray, hi: FloatArray, d_lo: FloatArray, d_hi: FloatArray, lam: bool
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray,
               tuple[FloatArray, FloatArray] | None, tuple[FloatArray, FloatArray]]:
        """What :meth:`box_and_rate_bounds` gives of the reach, the joints, λ (where
        ``lam``, else ``None``) and the rates over boxes ``[lo, hi]`` ``(K, 3)`` (mm),
        ``d`` in ``[d_lo, d_hi]`` ``(K, 3)``, the same bits, without the singularities:
        ``reach_lo``, ``reach_hi``, ``joints_lo``, ``joints_hi`` ``(K, 3)`` each,
        ``(lam_lo, lam_hi)`` ``(K, 2)`` each and the rates' ``(lo, hi)`` ``(K, 3)``."""
        t_lo, t_hi, n_lo, n_hi, r_lo, r_hi, m_lo, m_hi = self._legs(lo, hi)
        joints = self._joint_range(t_lo, t_hi, r_lo, r_hi)
        return (self._reach_lo(n_lo, n_hi), self._reach_hi(n_lo, n_hi), *joints,
                self._lambda_range(m_lo, m_hi) if lam else None,
                self._rates(m_lo, m_hi, d_lo, d_hi))

    def _joint_range(self, t_lo: FloatArray, t_hi: FloatArray, r_lo: FloatArray,
                     r_hi: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``ρ_i = t_i − σ_i r_i``'s range ``(K, 3)`` from those of ``t_i`` and ``r_i``."""
        sig = self.working_modes[None, :]
        return (t_lo - np.maximum(sig * r_lo, sig * r_hi),
                t_hi - np.minimum(sig * r_lo, sig * r_hi))

    def _lambda_range(self, m_lo: FloatArray, m_hi: FloatArray
                      ) -> tuple[FloatArray, FloatArray]:
        """``[λ_1, λ_3]``'s lower and upper bounds ``(K, 2)`` each from the box of ``J⁻¹``'s
        entries ``(K, 3, 3)`` (:meth:`_inverse_jacobian_box`): ``1/σ_max`` and ``1/σ_min``
        by Weyl's inequality around its midpoint matrix (:meth:`box_bounds`)."""
        with np.errstate(invalid="ignore", over="ignore"):
            centre = 0.5 * (m_lo + m_hi)  # NaN where an entry is unbounded: λ unbounded
            spread = np.sqrt(np.sum((0.5 * (m_hi - m_lo)) ** 2, axis=(1, 2)))
            sv = singular_values(centre)
            spread = np.where(np.isfinite(spread), spread, np.inf)
            s_max, s_min = sv[:, 0], sv[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam1_lo = 1.0 / (s_max + spread)
            lam1_hi = 1.0 / np.maximum(s_max - spread, 0.0)
            lam3_lo = 1.0 / (s_min + spread)
            lam3_hi = 1.0 / np.maximum(s_min - spread, 0.0)
        lam_lo = np.nan_to_num(np.stack([lam1_lo, lam3_lo], axis=1), nan=0.0)
        lam_hi = np.nan_to_num(np.stack([lam1_hi, lam3_hi], axis=1), nan=np.inf, posinf=np.inf)
        return lam_lo, lam_hi

    def lambda_bounds(
        self, lo: FloatArray, hi: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """What :meth:`box_bounds` gives of the reach and λ over boxes ``[lo, hi]``
        ``(K, 3)`` (mm), the same expressions to the bit, without the joints and the
        singularities: ``reach_lo`` ``(K, 3)``, ``lam_lo`` and ``lam_hi`` ``(K, 2)``
        (``[λ_1, λ_3]``)."""
        _, _, n_lo, n_hi, _, _, m_lo, m_hi = self._legs(lo, hi)
        return (self._reach_lo(n_lo, n_hi), *self._lambda_range(m_lo, m_hi))

    def box_bounds(
        self, lo: FloatArray, hi: FloatArray, thresholds: tuple[float, float]
    ) -> SpatialBoxBounds:
        """Certified enclosures over boxes of tool points ``[lo, hi]`` ``(K, 3)``, mm.

        ``t_i`` and the components of ``n_i`` exactly (affine); ``|n_i|²`` from those;
        ``ρ_i = t_i − σ_i r_i`` and the reach and serial margins ``1 − |n_i|²/L_i²`` and
        ``1 − |n_i|²/L_i² − β_min²`` from them; ``J⁻¹``'s entries by interval division,
        and ``λ_1 = 1/σ_max(J⁻¹)``, ``λ_3 = 1/σ_min(J⁻¹)`` by Weyl's inequality: every
        singular value of a matrix of the box is within ``‖R‖_F`` (``R`` the entries'
        half-widths) of that of the box's midpoint matrix; ``δ = τ det A / (L_1 L_2 L_3)``
        as ``v_1·(v_2 × v_3)`` by interval products, ``v_i = n_i + σ_i r_i u_i``. A
        degenerate box gives the point's own values.
        """
        legs = self._legs(lo, hi)
        return self._box_bounds(legs[:6], legs[6], legs[7], thresholds)

    def _box_bounds(self, legs: tuple[FloatArray, FloatArray, FloatArray, FloatArray,
                                      FloatArray, FloatArray],
                    m_lo: FloatArray, m_hi: FloatArray, thresholds: tuple[float, float]
                    ) -> SpatialBoxBounds:
        """:meth:`box_bounds` from the legs' ranges (:meth:`_leg_boxes`) and the box of
        ``J⁻¹``'s entries (:meth:`_inverse_jacobian_box`)."""
        beta_min, delta_min = thresholds
        t_lo, t_hi, n_lo, n_hi, r_lo, r_hi = legs
        reach_lo = self._reach_lo(n_lo, n_hi)  # unclipped: < 0 where out of reach
        reach_hi = self._reach_hi(n_lo, n_hi)
        sig = self.working_modes[None, :]
        joints_lo, joints_hi = self._joint_range(t_lo, t_hi, r_lo, r_hi)
        serial_lo = reach_lo - beta_min * beta_min
        serial_hi = reach_hi - beta_min * beta_min

        lam_lo, lam_hi = self._lambda_range(m_lo, m_hi)

        # v_i's components: n_ij + σ_i u_ij r_i, an interval sum
        ur_lo, ur_hi = product_range(
            (sig[:, :, None] * self.rail_directions[None]),
            (sig[:, :, None] * self.rail_directions[None]),
            r_lo[:, :, None],
            r_hi[:, :, None],
        )
        v_lo, v_hi = n_lo + ur_lo, n_hi + ur_hi
        c_lo, c_hi = _cross_range((v_lo[:, 1], v_hi[:, 1]), (v_lo[:, 2], v_hi[:, 2]))
        d_lo, d_hi = product_range(v_lo[:, 0], v_hi[:, 0], c_lo, c_hi)
        det_lo, det_hi = d_lo.sum(axis=1), d_hi.sum(axis=1)
        scale = float(np.prod(self.leg_lengths))
        if self.assembly_mode > 0:
            par_lo, par_hi = det_lo / scale, det_hi / scale
        else:
            par_lo, par_hi = -det_hi / scale, -det_lo / scale
        return SpatialBoxBounds(
            reach_lo=reach_lo,
            reach_hi=reach_hi,
            joints_lo=joints_lo,
            joints_hi=joints_hi,
            serial_lo=serial_lo,
            serial_hi=serial_hi,
            parallel_lo=par_lo - delta_min,
            parallel_hi=par_hi - delta_min,
            lam_lo=lam_lo,
            lam_hi=lam_hi,
        )

    def rate_bounds(
        self, lo: FloatArray, hi: FloatArray, d_lo: FloatArray, d_hi: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """A certified enclosure ``(K, 3)`` of ``J⁻¹(P) d`` for ``P`` in the boxes
        ``[lo, hi]`` and ``d`` in ``[d_lo, d_hi]`` (each ``(K, 3)``): the enclosure of
        ``J⁻¹``'s entries (:meth:`box_bounds`) times the velocity box, each product by its
        four corners, in the units of ``d``."""
        *_, m_lo, m_hi = self._legs(lo, hi)
        return self._rates(m_lo, m_hi, d_lo, d_hi)

    @staticmethod
    def _rates(m_lo: FloatArray, m_hi: FloatArray, d_lo: FloatArray, d_hi: FloatArray
               ) -> tuple[FloatArray, FloatArray]:
        """:meth:`rate_bounds` from the box of ``J⁻¹``'s entries ``(K, 3, 3)``."""
        with np.errstate(invalid="ignore"):
            out_lo, out_hi = interval_matvec(m_lo, m_hi, d_lo, d_hi)
        return (np.nan_to_num(out_lo, nan=-np.inf), np.nan_to_num(out_hi, nan=np.inf))

    def box_and_rate_bounds(
        self, lo: FloatArray, hi: FloatArray, d_lo: FloatArray, d_hi: FloatArray,
        thresholds: tuple[float, float],
    ) -> tuple[SpatialBoxBounds, tuple[FloatArray, FloatArray]]:
        """:meth:`box_bounds` and :meth:`rate_bounds` over the same boxes ``[lo, hi]``
        ``(K, 3)`` (mm), with ``d`` in ``[d_lo, d_hi]`` ``(K, 3)``, the same bits, the legs'
        ranges and ``J⁻¹``'s box made once for both."""
        legs = self._legs(lo, hi)
        return (self._box_bounds(legs[:6], legs[6], legs[7], thresholds),
                self._rates(legs[6], legs[7], d_lo, d_hi))

    def acceleration_bounds(
        self, lo: FloatArray, hi: FloatArray, v_lo: FloatArray, v_hi: FloatArray,
        a_lo: FloatArray, a_hi: FloatArray,
    ) -> tuple[FloatArray, FloatArray]:
        """A certified enclosure ``(K, 3)`` of ``ρ̈_i = m_i·P̈ + ṖᵀH_iṖ`` (mm/s²) for tool
        points ``P`` in the boxes ``[lo, hi]`` (mm), velocities ``Ṗ`` in ``[v_lo, v_hi]``
        (mm/s) and accelerations ``P̈`` in ``[a_lo, a_hi]`` (mm/s²), each ``(K, 3)``.

        ``m_i·P̈`` as :meth:`rate_bounds`; the Hessian's term
        ``σ_i (|Π_iṖ|² / r_i + (n_i·Ṗ)² / r_i³)`` (:meth:`joint_rates`) is a sum of two
        non-negative terms, each increasing in its numerator and decreasing in ``r_i``:
        ``|Π_iṖ|²`` from the exact ranges of ``Π_iṖ``'s components (affine in ``Ṗ``),
        ``n_i·Ṗ`` by interval products of the components' ranges, ``r_i``'s range from
        :meth:`_leg_boxes`. ±∞ where a leg may be at its reach limit (``r_i = 0``); a
        degenerate box gives the point's own values up to rounding.
        """
        _, _, n_lo, n_hi, r_lo, r_hi, m_lo, m_hi = self._legs(lo, hi)
        u = self.rail_directions
        vc, vr = 0.5 * (v_lo + v_hi), 0.5 * (v_hi - v_lo)
        proj = np.eye(3)[None, :, :] - u[:, :, None] * u[:, None, :]  # Π_i, (leg, 3, 3)
        pc = np.einsum("ijl,kl->kij", proj, vc)
        pr = np.einsum("ijl,kl->kij", np.abs(proj), vr)
        p_sq_lo, p_sq_hi = square_range(pc - pr, pc + pr)
        perp_lo, perp_hi = p_sq_lo.sum(axis=2), p_sq_hi.sum(axis=2)  # |Π_iṖ|², (K, leg)
        d_lo, d_hi = product_range(n_lo, n_hi, v_lo[:, None, :], v_hi[:, None, :])
        c_lo, c_hi = square_range(d_lo.sum(axis=2), d_hi.sum(axis=2))  # (n_i·Ṗ)²
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            q_lo = perp_lo / r_hi + c_lo / (r_hi * r_hi * r_hi)
            q_hi = perp_hi / r_lo + c_hi / (r_lo * r_lo * r_lo)
            g_lo, g_hi = interval_matvec(m_lo, m_hi, a_lo, a_hi)
        # 0/0 where the leg may be at its reach limit and the velocity vanish: no bound
        q_lo = np.where(np.isnan(q_lo), 0.0, q_lo)
        q_hi = np.where(np.isnan(q_hi), np.inf, q_hi)
        sig = self.working_modes[None, :]
        h_lo = np.where(sig > 0, q_lo, -q_hi)
        h_hi = np.where(sig > 0, q_hi, -q_lo)
        out_lo = np.nan_to_num(h_lo + g_lo, nan=-np.inf)
        out_hi = np.nan_to_num(h_hi + g_hi, nan=np.inf)
        return out_lo, out_hi

    # -- timing ---------------------------------------------------------------------

    def joint_rates(
        self, points: FloatArray, velocities: FloatArray, accelerations: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``ρ̇_i = m_i·Ṗ`` and ``ρ̈_i = m_i·P̈ + ṖᵀH_iṖ`` at tool points ``(N, 3)``.

        ``ρ_i = t_i − σ_i r_i`` has the gradient ``m_i = u_i + σ_i n_i / r_i`` (the row of
        ``J⁻¹``) and, with ``Π_i = I − u_i u_iᵀ`` (so ``dn_i = Π_i dP`` and
        ``dr_i = −n_i·dP / r_i``), the Hessian ``H_i = σ_i (Π_i / r_i + n_i n_iᵀ / r_i³)``:
        ``ṖᵀH_iṖ = σ_i (|Π_iṖ|² / r_i + (n_i·Ṗ)² / r_i³)``, which makes ``ρ̈`` equal to
        ``J⁻¹P̈ + (dJ⁻¹/dt)Ṗ``. ∞ or NaN where a leg is at its reach limit.

        Returns
        -------
        velocity, acceleration : (N, 3)
            mm/s and mm/s² for velocities in mm/s and accelerations in mm/s².
        """
        _, n = self.rail_coordinates(points)
        u = self.rail_directions
        vel_in = np.asarray(velocities, dtype=np.float64)
        acc_in = np.asarray(accelerations, dtype=np.float64)
        radicand = self.leg_lengths[None, :] ** 2 - np.einsum("nij,nij->ni", n, n)
        r = np.sqrt(np.maximum(radicand, 0.0))
        sig = self.working_modes[None, :]
        along_v = vel_in @ u.T  # (N, leg): u_i·Ṗ
        across_v = np.einsum("nij,nj->ni", n, vel_in)  # n_i·Ṗ
        perp_sq = np.einsum("nj,nj->n", vel_in, vel_in)[:, None] - along_v * along_v  # |Π_iṖ|²
        with np.errstate(divide="ignore", invalid="ignore"):
            vel = along_v + sig * across_v / r
            acc = (
                acc_in @ u.T
                + sig * np.einsum("nij,nj->ni", n, acc_in) / r
                + sig * (perp_sq / r + across_v * across_v / (r * r * r))
            )
        return vel, acc

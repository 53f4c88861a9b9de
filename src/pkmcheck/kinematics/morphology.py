"""Vectorized kinematics of the planar morphologies: 2-PRR ("prismatic five-bar") and PPP.

Conventions (docs/design.md, Mechanism), for each leg ``i`` in {1, 2}:

- ``O_i`` rail origin, ``u_i = (cos α_i, sin α_i)`` rail direction (``alpha``: rail angle);
- ``rho_i`` (ρ_i) the actuated joint: slider ``C_i = O_i + ρ_i u_i``;
- ``L_i`` leg length, ``v_i = P − C_i`` the leg vector, ``|v_i| = L_i``;
- ``sigma_i`` (σ_i) = sign(u_i·v_i), the leg's working mode, fixed for the machine;
- ``tau`` (τ) = sign(v_1 × v_2), the assembly mode, fixed for the machine.

Velocity: ``A ṗ = B ρ̇`` with ``A = [v_1ᵀ; v_2ᵀ]`` (parallel Jacobian) and
``B = diag(u_1·v_1, u_2·v_2)`` (serial Jacobian); ``J = A⁻¹B`` and ``J⁻¹ = B⁻¹A`` whose
rows are ``v_iᵀ / (u_i·v_i)``. The velocity amplification factors ``lam`` (λ_1 ≤ λ_2)
are the singular values of ``J``, i.e. the reciprocals of those of ``J⁻¹``.

Every function takes ``(N, 2)`` arrays and returns arrays; none loops over points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import BoolArray, FloatArray
from pkmcheck.kinematics.linalg import condition_number, inverse_2x2, singular_values_2x2
from pkmcheck.kinematics.machine import MachineDescription

__all__ = [
    "Kinematics",
    "Postures",
    "PppKinematics",
    "Prr2Kinematics",
    "kinematics_for",
]



def _as_points(points: npt.ArrayLike) -> FloatArray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"expected an (N, 2) array, got shape {p.shape}")
    return p


def _finite_rows(p: FloatArray) -> BoolArray:
    return np.asarray(np.isfinite(p).all(axis=1), dtype=np.bool_)


@dataclass(frozen=True, eq=False)
class Postures:
    """Everything the checks need about N table points, computed once.

    Attributes
    ----------
    points : (N, 2)
        Table points ``P`` in the base frame, mm.
    joints : (N, 2)
        ``[ρ_1, ρ_2]`` in the machine's working modes, mm; NaN where unreachable.
    reachable : (N,) bool
        Whether each leg can reach ``P`` (``|u_i × (P − O_i)| ≤ L_i`` for both legs).
    inverse_jacobian : (N, 2, 2)
        ``J⁻¹`` (mm/mm); rows ``v_iᵀ / (u_i·v_i)``. NaN where unreachable.
    leg_rail_cosines : (N, 2)
        ``cos(θ_i − α_i) = (u_i·v_i) / L_i``, signed; 0 at a serial singularity.
    normalized_det_a : (N,)
        ``det A / (L_1 L_2) = sin(θ_2 − θ_1)``; 0 at a parallel singularity, its sign is τ.
    amplification_factors : (N, 2)
        ``[λ_1, λ_2]``, ascending singular values of ``J``.
    """

    points: FloatArray
    joints: FloatArray
    reachable: BoolArray
    inverse_jacobian: FloatArray
    leg_rail_cosines: FloatArray
    normalized_det_a: FloatArray
    amplification_factors: FloatArray


class Kinematics(Protocol):
    """What every morphology answers, vectorized over points."""

    @property
    def is_serial(self) -> bool:
        """True for PPP, where ``J = I`` everywhere."""
        ...

    def inverse_kinematics(self, points: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        """``(joints (N, 2), reachable (N,))`` for table points ``(N, 2)``, mm."""
        ...

    def forward_kinematics(self, joints: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        """``(points (N, 2), assembled (N,))`` for joints ``(N, 2)``, mm."""
        ...

    def postures(self, points: npt.ArrayLike) -> Postures:
        """Joints, Jacobians, singularity measures and λ at table points ``(N, 2)``."""
        ...

    def parallel_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        """``A`` at table points, ``(N, 2, 2)``."""
        ...

    def serial_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        """``B`` at table points, ``(N, 2, 2)`` (diagonal)."""
        ...


@dataclass(frozen=True, eq=False)
class Prr2Kinematics:
    """The general planar 2-PRR mechanism (docs/design.md, Mechanism).

    Attributes
    ----------
    rail_origins : (2, 2)
        ``O_1, O_2``, mm.
    rail_directions : (2, 2)
        ``u_1, u_2``, unit vectors.
    leg_lengths : (2,)
        ``L_1, L_2``, mm.
    working_modes : (2,)
        ``σ_1, σ_2`` in {−1, +1}.
    assembly_mode : int
        ``τ`` in {−1, +1}.
    """

    rail_origins: FloatArray
    rail_directions: FloatArray
    leg_lengths: FloatArray
    working_modes: FloatArray
    assembly_mode: int

    @property
    def is_serial(self) -> bool:
        return False

    @staticmethod
    def from_machine(machine: MachineDescription) -> Prr2Kinematics:
        """Build from a ``prr2`` machine description."""
        if machine.morphology != "prr2":
            raise ValueError(f"machine {machine.name!r} is not a prr2 morphology")
        angles = [math.radians(leg.rail_angle_deg) for leg in machine.legs]
        return Prr2Kinematics(
            rail_origins=np.array([leg.rail_origin for leg in machine.legs], dtype=np.float64),
            rail_directions=np.array([[math.cos(a), math.sin(a)] for a in angles]),
            leg_lengths=np.array([leg.length for leg in machine.legs], dtype=np.float64),
            working_modes=np.array([leg.working_mode for leg in machine.legs], dtype=np.float64),
            assembly_mode=int(machine.assembly_mode),
        )

    # -- position -------------------------------------------------------------------

    def rail_coordinates(self, points: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``t_i = u_i·(P − O_i)`` and ``n_i = u_i × (P − O_i)`` for every point and leg.

        Returns
        -------
        t, n : (N, 2) each, mm
        """
        p = _as_points(points)
        x = p[:, 0:1] - self.rail_origins[None, :, 0]
        y = p[:, 1:2] - self.rail_origins[None, :, 1]
        ux, uy = self.rail_directions[:, 0], self.rail_directions[:, 1]
        return x * ux + y * uy, y * ux - x * uy

    def inverse_kinematics(self, points: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        """Joint values ``ρ_i = t_i − σ_i √(L_i² − n_i²)`` in the machine's working modes.

        Parameters
        ----------
        points : (N, 2) array_like
            Table points in the base frame, mm.

        Returns
        -------
        joints : (N, 2) ndarray
            ``[ρ_1, ρ_2]``, mm; NaN where a leg cannot reach.
        reachable : (N,) bool ndarray
            ``|n_i| ≤ L_i`` for both legs.
        """
        joints, _, reachable = self._solve(points)
        return joints, reachable

    def _solve(self, points: npt.ArrayLike) -> tuple[FloatArray, FloatArray, BoolArray]:
        """Joints, ``u_i·v_i = σ_i √(L_i² − n_i²)`` and reachability, each per leg."""
        t, n = self.rail_coordinates(points)
        radicand = self.leg_lengths[None, :] ** 2 - n * n
        ok = radicand >= 0
        with np.errstate(invalid="ignore"):
            # u_i·v_i = u_i·(P − O_i − ρ_i u_i) = t_i − ρ_i = σ_i √(L_i² − n_i²)
            u_dot_v = self.working_modes[None, :] * np.sqrt(radicand)
        joints = t - u_dot_v
        return joints, u_dot_v, np.logical_and(ok[:, 0], ok[:, 1])

    def forward_kinematics(self, joints: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        """Table point from joint values, in the machine's assembly mode ``τ``.

        ``P`` is the intersection of the circles ``(C_1, L_1)`` and ``(C_2, L_2)`` on the side
        where ``sign(v_1 × v_2) = τ``.

        Parameters
        ----------
        joints : (N, 2) array_like
            ``[ρ_1, ρ_2]``, mm.

        Returns
        -------
        points : (N, 2) ndarray
            mm; NaN where the circles do not meet.
        assembled : (N,) bool ndarray
            Whether the circles meet (the mechanism can be assembled at all).
        """
        rho = _as_points(joints)
        c1 = self.rail_origins[0] + rho[:, 0:1] * self.rail_directions[0]
        c2 = self.rail_origins[1] + rho[:, 1:2] * self.rail_directions[1]
        d = c2 - c1
        dist = np.hypot(d[:, 0], d[:, 1])
        l1, l2 = self.leg_lengths
        with np.errstate(divide="ignore", invalid="ignore"):
            along = (l1 * l1 - l2 * l2 + dist * dist) / (2.0 * dist)
            h_sq = l1 * l1 - along * along
            assembled = (dist > 0) & (h_sq >= 0)
            h = np.sqrt(np.where(assembled, h_sq, np.nan))
            ex = d / dist[:, None]
        # v_1 × v_2 = h·|d|·(side) with the perpendicular (−e_y, e_x): τ picks the side.
        perp = np.stack([-ex[:, 1], ex[:, 0]], axis=1)
        p = c1 + along[:, None] * ex + (self.assembly_mode * h)[:, None] * perp
        p[~assembled] = np.nan
        return p, assembled

    def slider_positions(self, joints: npt.ArrayLike) -> FloatArray:
        """``C_i = O_i + ρ_i u_i``, shape ``(N, 2, 2)`` (point, leg, xy), mm."""
        rho = _as_points(joints)
        return self.rail_origins[None] + rho[:, :, None] * self.rail_directions[None]

    def leg_vectors(self, points: npt.ArrayLike) -> FloatArray:
        """``v_i = P − C_i`` for the working-mode solution, ``(N, 2, 2)``, mm."""
        p = _as_points(points)
        joints, _ = self.inverse_kinematics(p)
        return p[:, None, :] - self.slider_positions(joints)

    # -- velocity -------------------------------------------------------------------

    def parallel_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        """``A = [v_1ᵀ; v_2ᵀ]``, ``(N, 2, 2)``, mm."""
        return self.leg_vectors(points)

    def serial_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        """``B = diag(u_1·v_1, u_2·v_2)``, ``(N, 2, 2)``, mm."""
        v = self.leg_vectors(points)
        b = np.einsum("nij,ij->ni", v, self.rail_directions)
        out = np.zeros(v.shape)
        out[:, 0, 0] = b[:, 0]
        out[:, 1, 1] = b[:, 1]
        return out

    def postures(self, points: npt.ArrayLike) -> Postures:
        """Joints, ``J⁻¹``, singularity measures and λ at table points.

        Parameters
        ----------
        points : (N, 2) array_like
            Table points in the base frame, mm.
        """
        p = _as_points(points)
        joints, u_dot_v, reachable = self._solve(p)
        # v_i = P − O_i − ρ_i u_i, built per component to stay in 2-D arrays (speed).
        vx = p[:, 0:1] - self.rail_origins[None, :, 0] - joints * self.rail_directions[None, :, 0]
        vy = p[:, 1:2] - self.rail_origins[None, :, 1] - joints * self.rail_directions[None, :, 1]
        inv_jac = np.empty((p.shape[0], 2, 2))
        # At a serial singularity u·v = 0 and J⁻¹ is infinite; unreachable points are NaN.
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_u_dot_v = 1.0 / u_dot_v
            inv_jac[:, :, 0] = vx * inv_u_dot_v
            inv_jac[:, :, 1] = vy * inv_u_dot_v
        det_a = vx[:, 0] * vy[:, 1] - vy[:, 0] * vx[:, 1]
        sv = singular_values_2x2(inv_jac)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = 1.0 / sv[:, ::-1]
        return Postures(
            points=p,
            joints=joints,
            reachable=reachable,
            inverse_jacobian=inv_jac,
            leg_rail_cosines=u_dot_v / self.leg_lengths[None, :],
            normalized_det_a=det_a / float(np.prod(self.leg_lengths)),
            amplification_factors=lam,
        )


@dataclass(frozen=True, eq=False)
class PppKinematics:
    """The serial reference machine: ``ρ = P`` and ``J = I`` everywhere."""

    @property
    def is_serial(self) -> bool:
        return True

    def inverse_kinematics(self, points: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        p = _as_points(points).copy()
        return p, _finite_rows(p)

    def forward_kinematics(self, joints: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        rho = _as_points(joints).copy()
        return rho, _finite_rows(rho)

    def parallel_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        n = _as_points(points).shape[0]
        return np.broadcast_to(np.eye(2), (n, 2, 2)).copy()

    def serial_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        return self.parallel_jacobian(points)

    def postures(self, points: npt.ArrayLike) -> Postures:
        p = _as_points(points)
        n = p.shape[0]
        return Postures(
            points=p,
            joints=p.copy(),
            reachable=_finite_rows(p),
            inverse_jacobian=np.broadcast_to(np.eye(2), (n, 2, 2)).copy(),
            leg_rail_cosines=np.ones((n, 2)),
            normalized_det_a=np.ones(n),
            amplification_factors=np.ones((n, 2)),
        )


def kinematics_for(machine: MachineDescription) -> Prr2Kinematics | PppKinematics:
    """The kinematics object of a machine description's morphology."""
    if machine.morphology == "ppp":
        return PppKinematics()
    return Prr2Kinematics.from_machine(machine)


def jacobian(postures: Postures) -> FloatArray:
    """``J = A⁻¹B = (J⁻¹)⁻¹``, ``(N, 2, 2)``; ``inf``/NaN at a parallel singularity."""
    return inverse_2x2(postures.inverse_jacobian)


def condition_numbers(kin: Kinematics, points: npt.ArrayLike) -> dict[str, FloatArray]:
    """``κ(A)``, ``κ(B)`` and ``κ(J)`` (singular-value definition), each ``(N,)``.

    The paper's ``κ(A) = 1/|tan((θ₂−θ₁)/2)|`` holds for ``|θ₂−θ₁| ≤ π/2``; in general
    ``κ(A) = max(|tan(Δ/2)|, |cot(Δ/2)|)`` (the singular values' ratio, for any Δ).
    ``κ(B)`` here is the ratio of singular values, without the paper's square root.
    """
    post = kin.postures(points)
    lam = post.amplification_factors
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa_j = np.where(lam[:, 0] > 0, lam[:, 1] / lam[:, 0], np.inf)
    return {
        "A": condition_number(kin.parallel_jacobian(points)),
        "B": condition_number(kin.serial_jacobian(points)),
        "J": kappa_j,
    }

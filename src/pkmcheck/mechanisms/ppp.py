"""The serial reference machine (PPP): ``ρ = P`` and ``J = I`` everywhere."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import BoolArray, FloatArray
from pkmcheck.mechanisms.base import BoxBounds, KernelGeometry, Postures, as_points, finite_rows

if TYPE_CHECKING:
    from pkmcheck.kinematics.machine import MachineDescription

__all__ = ["PppMechanism"]

#: Half-width of the box :meth:`PppMechanism.search_box` gives, mm: the largest coordinate
#: a machine description holds (``kinematics.machine.MAX_COORDINATE_MM``).
_WHOLE_PLANE_MM = 1e6


@dataclass(frozen=True, eq=False)
class PppMechanism:
    """The serial reference machine: ``ρ = P`` and ``J = I`` everywhere."""

    @staticmethod
    def from_description(machine: MachineDescription) -> PppMechanism:
        """The ``ppp`` morphology has no geometry of its own."""
        return PppMechanism()

    @property
    def morphology(self) -> str:
        return "ppp"

    @property
    def is_serial(self) -> bool:
        return True

    @functools.cached_property
    def kernel(self) -> KernelGeometry:
        """Rails along X and Y through the origin, unit lengths (the kernels skip legs)."""
        return KernelGeometry.of(
            serial=True,
            origins=np.zeros((2, 2)),
            dirs=np.eye(2),
            lengths=np.ones(2),
            modes=np.ones(2),
            tau=1.0,
        )

    @property
    def reach_lengths(self) -> FloatArray:
        """Unit lengths: the slides reach every point (their reach margin is 1)."""
        return np.ones(2)

    @property
    def length_scale(self) -> float:
        return 1.0

    def inverse_kinematics(self, points: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        p = as_points(points).copy()
        return p, finite_rows(p)

    def forward_kinematics(self, joints: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        rho = as_points(joints).copy()
        return rho, finite_rows(rho)

    def parallel_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        n = as_points(points).shape[0]
        return np.broadcast_to(np.eye(2), (n, 2, 2)).copy()

    def serial_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        return self.parallel_jacobian(points)

    def postures(self, points: npt.ArrayLike) -> Postures:
        p = as_points(points)
        n = p.shape[0]
        return Postures(
            points=p,
            joints=p.copy(),
            reachable=finite_rows(p),
            inverse_jacobian=np.broadcast_to(np.eye(2), (n, 2, 2)).copy(),
            leg_rail_cosines=np.ones((n, 2)),
            normalized_det_a=np.ones(n),
            amplification_factors=np.ones((n, 2)),
        )

    def feasibility_margin(
        self, joints: FloatArray, lambda_bounds: tuple[float, float]
    ) -> FloatArray:
        """1 everywhere: a serial machine is feasible wherever its joints are."""
        return np.ones(as_points(joints).shape[0])

    def search_box(self) -> tuple[FloatArray, FloatArray]:
        return np.full(2, -_WHOLE_PLANE_MM), np.full(2, _WHOLE_PLANE_MM)

    def placement_margins(
        self,
        points: FloatArray,
        limits: FloatArray,
        lambda_bounds: tuple[float, float],
        thresholds: tuple[float, float],
    ) -> tuple[FloatArray, BoolArray]:
        """The joints' distance inside their limits; feasible everywhere."""
        px, py = points[:, 0], points[:, 1]
        lo, hi = limits[:, 0], limits[:, 1]
        margin = np.minimum(np.minimum(px - lo[0], hi[0] - px),
                            np.minimum(py - lo[1], hi[1] - py))
        return margin, np.ones(margin.shape[0], dtype=bool)

    def reach_box(self, limits: FloatArray) -> tuple[FloatArray, FloatArray]:
        return limits[:, 0].copy(), limits[:, 1].copy()

    def joint_lipschitz(self, lambda_bounds: tuple[float, float]) -> float:
        return 1.0

    def box_bounds(
        self, lo: FloatArray, hi: FloatArray, thresholds: tuple[float, float]
    ) -> BoxBounds:
        """The joints are the box; reach, cosines, ``δ`` and λ are constant."""
        beta_min, delta_min = thresholds
        k = lo.shape[0]
        ones = np.ones((k, 2))
        serial = np.full((k, 2), 1.0 - beta_min * beta_min)
        par = np.full(k, 1.0 - delta_min)
        return BoxBounds(ones, ones, lo, hi, serial, serial, par, par, ones, ones)

    def rate_bounds(
        self, lo: FloatArray, hi: FloatArray, d_lo: FloatArray, d_hi: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        return d_lo, d_hi

    def acceleration_bounds(
        self, lo: FloatArray, hi: FloatArray, v_lo: FloatArray, v_hi: FloatArray,
        a_lo: FloatArray, a_hi: FloatArray,
    ) -> tuple[FloatArray, FloatArray]:
        """``ρ = P``: the joints accelerate as the table point (no Hessian term)."""
        return a_lo, a_hi

    def joint_rates(
        self, points: FloatArray, velocities: FloatArray, accelerations: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``ρ = P``: the joints move as the table point, ``(N, 2)`` mm/s and mm/s²."""
        vel: FloatArray = np.array(velocities, dtype=np.float64)
        acc: FloatArray = np.array(accelerations, dtype=np.float64)
        return vel, acc

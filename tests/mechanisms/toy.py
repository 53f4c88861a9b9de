"""A toy morphology defined only here: the skewed PPP, registered as ``skewed``.

Its second slide runs at ``γ = 60°`` from the first, so a table point is
``P = ρ_1 e_1 + ρ_2 (cos γ, sin γ)``: ``P = K ρ`` with ``K = [[1, cos γ], [0, sin γ]]``,
``ρ = K⁻¹ P``, ``J = K`` and ``J⁻¹ = K⁻¹`` everywhere, and the amplification factors are
the singular values of ``K``: with ``S = ‖K‖_F² = 2`` and ``det K = sin γ``,
``λ² = (2 ∓ √(4 − 3))/2``, so ``λ_1 = √(1/2)`` and ``λ_2 = √(3/2)``. Nothing about it is
known to the library but what the :class:`~pkmcheck.mechanisms.base.Mechanism` protocol
asks; the compiled kernels do not know it (``kernel`` is ``None``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pkmcheck.arrays import BoolArray, FloatArray
from pkmcheck.kinematics import MachineDescription, machine_from_mapping
from pkmcheck.mechanisms import BoxBounds, Morphology, Postures, register_morphology
from pkmcheck.mechanisms.base import as_points, finite_rows, interval_matvec

GAMMA = math.radians(60.0)
K = np.array([[1.0, math.cos(GAMMA)], [0.0, math.sin(GAMMA)]])
K_INV = np.linalg.inv(K)
LAMBDA = (math.sqrt(0.5), math.sqrt(1.5))


@dataclass(frozen=True, eq=False)
class SkewedPpp:
    """Two slides at 60°: ``P = K ρ``."""

    @property
    def morphology(self) -> str:
        return "skewed"

    @property
    def is_serial(self) -> bool:
        return False

    @property
    def kernel(self) -> None:
        return None

    @property
    def length_scale(self) -> float:
        return 100.0

    @property
    def reach_lengths(self) -> FloatArray:
        return np.ones(2)  # the slides reach every point

    def inverse_kinematics(self, points: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        p = as_points(points)
        rho = p @ K_INV.T
        return rho, finite_rows(rho)

    def forward_kinematics(self, joints: npt.ArrayLike) -> tuple[FloatArray, BoolArray]:
        p = as_points(joints) @ K.T
        return p, finite_rows(p)

    def postures(self, points: npt.ArrayLike) -> Postures:
        p = as_points(points)
        n = p.shape[0]
        rho, ok = self.inverse_kinematics(p)
        return Postures(
            points=p,
            joints=rho,
            reachable=ok,
            inverse_jacobian=np.broadcast_to(K_INV, (n, 2, 2)).copy(),
            leg_rail_cosines=np.ones((n, 2)),
            normalized_det_a=np.full(n, math.sin(GAMMA)),
            amplification_factors=np.tile(LAMBDA, (n, 1)),
        )

    def parallel_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        return np.broadcast_to(K_INV, (as_points(points).shape[0], 2, 2)).copy()

    def serial_jacobian(self, points: npt.ArrayLike) -> FloatArray:
        return np.broadcast_to(np.eye(2), (as_points(points).shape[0], 2, 2)).copy()

    def feasibility_margin(
        self, joints: FloatArray, lambda_bounds: tuple[float, float]
    ) -> FloatArray:
        lam_min, lam_max = lambda_bounds
        m = min(LAMBDA[0] / lam_min - 1.0, 1.0 - LAMBDA[1] / lam_max)
        return np.full(as_points(joints).shape[0], m)

    def search_box(self) -> tuple[FloatArray, FloatArray]:
        return np.full(2, -1e6), np.full(2, 1e6)

    def placement_margins(
        self,
        points: FloatArray,
        limits: FloatArray,
        lambda_bounds: tuple[float, float],
        thresholds: tuple[float, float],
    ) -> tuple[FloatArray, BoolArray]:
        rho, _ = self.inverse_kinematics(points)
        margin = np.min(np.minimum(rho - limits[:, 0], limits[:, 1] - rho), axis=1)
        ok = self.feasibility_margin(rho, lambda_bounds) > 0
        return margin, ok

    def reach_box(self, limits: FloatArray) -> tuple[FloatArray, FloatArray]:
        corners = np.array([[a, b] for a in limits[0] for b in limits[1]]) @ K.T
        return corners.min(axis=0), corners.max(axis=0)

    def joint_lipschitz(self, lambda_bounds: tuple[float, float]) -> float:
        return float(np.sqrt((K_INV**2).sum(axis=1)).max())

    def box_bounds(
        self, lo: FloatArray, hi: FloatArray, thresholds: tuple[float, float]
    ) -> BoxBounds:
        beta_min, delta_min = thresholds
        k = lo.shape[0]
        m = np.broadcast_to(K_INV, (k, 2, 2))
        j_lo, j_hi = interval_matvec(m, m, lo, hi)
        ones = np.ones((k, 2))
        serial = np.full((k, 2), 1.0 - beta_min**2)
        par = np.full(k, math.sin(GAMMA) - delta_min)
        lam = np.tile(LAMBDA, (k, 1))
        return BoxBounds(ones, ones, j_lo, j_hi, serial, serial, par, par, lam, lam)

    def rate_bounds(
        self, lo: FloatArray, hi: FloatArray, d_lo: FloatArray, d_hi: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        m = np.broadcast_to(K_INV, (lo.shape[0], 2, 2))
        return interval_matvec(m, m, d_lo, d_hi)

    def acceleration_bounds(
        self, lo: FloatArray, hi: FloatArray, v_lo: FloatArray, v_hi: FloatArray,
        a_lo: FloatArray, a_hi: FloatArray,
    ) -> tuple[FloatArray, FloatArray]:
        # ρ = K⁻¹ P is linear: no Hessian term, ρ̈ = K⁻¹ P̈
        m = np.broadcast_to(K_INV, (lo.shape[0], 2, 2))
        return interval_matvec(m, m, a_lo, a_hi)

    def joint_rates(
        self, points: FloatArray, velocities: FloatArray, accelerations: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        # ρ = K⁻¹ P is linear: its rates are the table point's, mapped by K⁻¹
        return velocities @ K_INV.T, accelerations @ K_INV.T


register_morphology(Morphology("skewed", lambda _: SkewedPpp(), legs=0, explicit_limits=True))


def toy_machine(**update: object) -> MachineDescription:
    """A skewed machine carrying the tool, joint limits ±100 mm, table origin at 0."""
    data: dict[str, object] = {
        "name": "skewed-60",
        "morphology": "skewed",
        "legs": [],
        "joint_limits": [[-100.0, 100.0], [-100.0, 100.0]],
        "z_travel": [-50.0, 50.0],
        "carrier": "tool",
        "table_origin": [0.0, 0.0],
    }
    data.update(update)
    return machine_from_mapping(data, name="toy")

"""Brute-force oracle of the spatial validation: dense samples of each check on a toy.

Independent of the code under test: the curve is :func:`tests.support.bruteforce.curve`'s
(re-derived from the motion's fields), and the toys' kinematics are re-derived here from
their numbers alone, by the textbook route: ``ρ_i`` the root of ``|P − O_i − ρ e_i|² = L²``
in the leg's working mode, ``A`` with rows ``v_i = P − O_i − ρ_i e_i``,
``B = diag(v_i · e_i)``, ``J = A⁻¹ B`` and ``λ`` its singular values by
:func:`numpy.linalg.svd`; the parallel measure ``det A / L³``, the serial one
``|v_i · e_i| / L``. Nothing is imported from :mod:`pkmcheck.validate` or
:mod:`pkmcheck.curves`; the toys' interval enclosures are not used.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from pkmcheck.gcode.motions import Motions
from pkmcheck.mechanisms.parsed import Machine
from tests.support.bruteforce import curve, curve_derivative
from tests.support.spatial_toys import LinearToy, OrthoToy

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: The validator's documented thresholds, stated here as numbers.
SERIAL_THRESHOLD = 0.01
PARALLEL_THRESHOLD = 0.01
SPEED_EPS = 1e-9

__all__ = ["Kinematics", "kinematics", "predicates", "speeds"]


class Kinematics:
    """``ρ (n, 3)``, reach ``(n,)``, ``J (n, 3, 3)``, ``λ (n, 3)`` ascending, serial
    measures ``(n, 3)`` and the parallel measure ``(n,)`` at base-frame points."""

    def __init__(self, rho: FloatArray, reach: BoolArray, jac: FloatArray, lam: FloatArray,
                 serial: FloatArray, parallel: FloatArray) -> None:
        self.rho, self.reach, self.jac, self.lam = rho, reach, jac, lam
        self.serial, self.parallel = serial, parallel


def kinematics(mech: object, p: FloatArray) -> Kinematics:
    """The toy ``mech``'s kinematics at base-frame points ``p`` ``(n, 3)``."""
    n = p.shape[0]
    if isinstance(mech, LinearToy):
        jac = np.broadcast_to(np.linalg.inv(mech.a), (n, 3, 3))
        lam = np.sort(np.linalg.svd(jac, compute_uv=False), axis=1)
        rho = np.einsum("ij,nj->ni", mech.a, p) + mech.b
        return Kinematics(rho, np.ones(n, dtype=bool), jac, lam, np.ones((n, 3)), np.ones(n))
    assert isinstance(mech, OrthoToy)
    big_l = mech.length
    rho = np.empty((n, 3))
    reach = np.ones(n, dtype=bool)
    a = np.empty((n, 3, 3))
    for i in range(3):  # the three legs, each over every point
        w = p - mech.origins[i]
        # ρ² − 2 w_i ρ + (|w|² − L²) = 0
        half_b = w[:, i]
        c = (w * w).sum(axis=1) - big_l**2
        disc = half_b * half_b - c
        reach &= disc >= 0.0
        rho[:, i] = half_b - mech.modes[i] * np.sqrt(np.maximum(disc, 0.0))
        v = w.copy()
        v[:, i] -= rho[:, i]
        a[:, i, :] = v
    b = a[:, np.arange(3), np.arange(3)]  # v_i · e_i
    with np.errstate(divide="ignore", invalid="ignore"):
        jac = np.linalg.solve(np.where(reach[:, None, None], a, np.eye(3)),
                              b[:, :, None] * np.eye(3))
        lam = np.sort(np.linalg.svd(jac, compute_uv=False), axis=1)
    serial = np.abs(b) / big_l
    parallel = np.linalg.det(a) / big_l**3
    rho[~reach] = np.nan
    return Kinematics(rho, reach, jac, lam, serial, parallel)


def _points(m: Machine, motions: Motions, i: int, s: FloatArray) -> FloatArray:
    out: FloatArray = m.table_origin + m.carrier * curve(motions, i, s)
    return out


def speeds(m: Machine, motions: Motions, i: int, feed: float, s: FloatArray) -> FloatArray:
    """``|ρ̇|`` ``(n, 3)`` mm/min at fractions ``s`` of motion ``i`` run at ``feed``."""
    dm = curve_derivative(motions, i, s)
    norm = np.linalg.norm(dm, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        pdot = m.carrier * dm * np.where(norm > 0, feed / norm, 0.0)[:, None]
    k = kinematics(m.mechanism, _points(m, motions, i, s))
    # ρ̇ = J⁻¹ Ṗ, solved rather than inverted
    return np.abs(np.linalg.solve(k.jac, pdot[:, :, None])[:, :, 0])


def predicates(m: Machine, motions: Motions, i: int, feed: float
               ) -> dict[str, Callable[[FloatArray], BoolArray]]:
    """Per kind, where at fractions ``s`` of motion ``i`` its check fails (the kinds
    that need the mechanism only where every leg reaches)."""
    lim = m.limits
    lam_min, lam_max = m.lambda_bounds

    def kin(s: FloatArray) -> Kinematics:
        return kinematics(m.mechanism, _points(m, motions, i, s))

    def legs(f: Callable[[Kinematics], BoolArray]) -> Callable[[FloatArray], BoolArray]:
        def pred(s: FloatArray) -> BoolArray:
            k = kin(s)
            with np.errstate(invalid="ignore"):
                return np.asarray(k.reach & f(k))
        return pred

    def speed(s: FloatArray) -> BoolArray:
        k = kin(s)
        with np.errstate(invalid="ignore"):
            over = speeds(m, motions, i, feed, s) > m.max_joint_speed * (1 + SPEED_EPS)
        return np.asarray(k.reach & over.any(axis=1))

    return {
        "unreachable": lambda s: ~kin(s).reach,
        "joint_limit": legs(lambda k: np.any((k.rho < lim[:, 0]) | (k.rho > lim[:, 1]),
                                             axis=1)),
        "lambda_min": legs(lambda k: k.lam[:, 0] <= lam_min),
        "lambda_max": legs(lambda k: k.lam[:, 2] >= lam_max),
        "parallel_singularity": legs(lambda k: k.parallel < PARALLEL_THRESHOLD),
        "serial_singularity": legs(lambda k: np.any(k.serial < SERIAL_THRESHOLD, axis=1)),
        "joint_speed": speed,
    }

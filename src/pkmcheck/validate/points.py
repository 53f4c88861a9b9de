"""Point values for the report and the summary's searches: the quantities, λ and the
reach at points ``(m, s)``."""

from __future__ import annotations

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray
from pkmcheck.validate.intervals import q_of_nu, rho_of
from pkmcheck.validate.layout import N_QTY
from pkmcheck.validate.machine_numbers import Setup
from pkmcheck.validate.problem import Problem, compiled_points

#: The compiled point values, or None (the tests set it to None to run the numpy ones).
_compiled_points = compiled_points


def point_values(pb: Problem, m: IntArray, s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The summary's quantities and the legs' reach margins at points ``(m, s)``.

    A light :func:`enclose` with ``points=True`` for the branch and bounds that only need
    attained values (a few dozen numpy calls instead of a few hundred).

    Returns
    -------
    q : (5, n)
        ρ_1, ρ_2, ρ_3 (mm), λ_1, λ_2 (ν clipped to the reach, as :func:`enclose`).
    reach : (2, n)
        ``1 − ν_i²``: positive where leg ``i`` reaches the point.
    """
    if _compiled_points is not None and not pb.numpy_only:
        out = np.empty((N_QTY + 2, m.shape[0]))
        fam, arcs, is_arc, _, params = pb.packed
        _compiled_points(
            fam,
            arcs,
            is_arc,
            np.ascontiguousarray(m, dtype=np.int64),
            np.ascontiguousarray(s, dtype=np.float64),
            params,
            out,
        )
        return out[:N_QTY], out[N_QTY:]
    st = pb.st
    val, _ = pb.fam.values(pb.curves, m, s)
    nu = val[0:2]
    reach = 1.0 - nu * nu
    q_out = np.empty((N_QTY, m.shape[0]))
    q_out[0] = rho_of(st, 0, val[0], val[2])
    q_out[1] = rho_of(st, 1, val[1], val[3])
    q_out[2] = val[4]
    _, _, q_out[3], q_out[4] = point_lambdas(st, val[0], val[1])
    return q_out, reach


def point_lambdas(
    st: Setup, nu1: FloatArray, nu2: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``q (2, n)``, ``D``, ``λ_1`` and ``λ_2`` at points where the legs' ``ν`` are ``nu1``,
    ``nu2`` ``(n,)`` (clipped to the reach, as :func:`q_of_nu`; ``q = 0`` for PPP).

    ``σ_max² = (S + √(S² − 4D²))/2`` and ``σ_min² = D²/σ_max²`` of ``J⁻¹``, with
    ``S = 2 + q_1² + q_2²``; ``λ_1 = 1/σ_max``, ``λ_2 = 1/σ_min``.
    """
    q = np.zeros((2, nu1.shape[0]))
    if not st.serial:
        q[0] = q_of_nu(nu1, float(st.modes[0]))
        q[1] = q_of_nu(nu2, float(st.modes[1]))
    s_f = 2.0 + q[0] * q[0] + q[1] * q[1]
    det = st.s12 * (1.0 + q[0] * q[1]) + st.c12 * (q[1] - q[0])
    big = 0.5 * (s_f + np.sqrt(np.maximum(s_f * s_f - 4.0 * det * det, 0.0)))
    small = det * det / np.maximum(big, 1e-300)
    with np.errstate(divide="ignore"):
        lam1, lam2 = 1.0 / np.sqrt(big), 1.0 / np.sqrt(small)
    return q, det, lam1, lam2


def point_quantities(pb: Problem, m: IntArray, s: FloatArray) -> dict[str, FloatArray]:
    """Quantities the report shows, at points ``(m, s)``; per-leg arrays are ``(2, n)``."""
    st = pb.st
    val, der = pb.fam.values(pb.curves, m, s)
    nu, z = val[0:2], val[4]
    rho = np.stack([rho_of(st, i, val[i], val[2 + i]) for i in range(2)])
    beta = np.sqrt(np.maximum(1.0 - nu * nu, 0.0))
    q, det, lam1, lam2 = point_lambdas(st, nu[0], nu[1])
    sgn = st.tau * st.modes[0] * st.modes[1]
    delta = sgn * beta[0] * beta[1] * det if not st.serial else np.ones(m.shape[0])
    if st.serial:
        k = der[2:4]
    else:
        k = der[2:4] + q * st.lengths[:, None] * der[0:2]
    # ds/dt = F / |M'(s)|: |M'| is the length but on spiral arcs
    length = pb.curves.length[m]
    feed = pb.feed_over_len[m] * length
    if pb.any_spiral:
        spiral = pb.spiral[m]
        length = np.where(spiral, pb.curves.tangent_norms(m, s), length)
        feed = np.where(spiral, pb.feed[m], feed)
    with np.errstate(divide="ignore", invalid="ignore"):
        per_feed = np.abs(np.concatenate([k, der[4:5]])) / np.where(length > 0, length, np.inf)
    return {
        "n": np.abs(nu) * st.lengths[:, None],
        "beta": beta,
        "rho": rho,
        "z": z,
        "lam1": lam1,
        "lam2": lam2,
        "delta": delta,
        "speed": per_feed * feed,
        "speed_per_feed": per_feed,
    }

"""The machine as the numbers the checks need, the checks' margins, and the request's machine.

:class:`Setup` holds a resolved machine's rails, modes, limits and bounds as arrays;
:func:`functionals` writes ``ν_1, ν_2, t_1, t_2, z`` as affine functions of the machine
point. The margins (≥ 0 where a check holds) and their rows are declared in
:mod:`pkmcheck.checks`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pkmcheck.arrays import FloatArray
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.mechanisms.parsed import Machine, machine_of

#: Decision band ε (mm for lengths, dimensionless for normalized margins): a margin whose
#: enclosure lower bound is ≥ −ε is accepted. It covers the a-priori rounding error
#: (< 1e-10) of the enclosures; see the module docstring.
DECISION_EPS = 1e-9
#: Refinement floor, mm of path: a still undecided piece this short is a boundary piece,
#: counted as violating. 0.1 µm, ten times finer than the 1 µm promised for entry
#: and exit, so that paths 1 µm inside are never flagged.
FLOOR_MM = 1e-4
#: Clip of ``q_i = ν_i / β_i`` at a serial singularity (keeps the λ polynomials finite).
Q_CLIP = 1e50


# --- the machine, as the numbers the checks need -----------------------------------------


@dataclass(frozen=True, eq=False)
class Setup:
    serial: bool
    carrier: float  # c: −1 (table) or +1 (tool)
    table_origin: FloatArray  # (2,)
    origins: FloatArray  # (2, 2) O_i
    dirs: FloatArray  # (2, 2) u_i
    lengths: FloatArray  # (2,) L_i
    modes: FloatArray  # (2,) σ_i
    tau: float
    s12: float
    c12: float
    limits: FloatArray  # (3, 2): rho1, rho2, z
    lam_bounds: tuple[float, float]
    vmax: FloatArray  # (3,)


def make_setup(m: Machine) -> Setup:
    """The numbers of the closed-form enclosures, from a parsed machine: its mechanism's
    kernel (:attr:`pkmcheck.mechanisms.base.Mechanism.kernel`), its frame, limits and
    bounds. Built from the :class:`~pkmcheck.mechanisms.parsed.Machine`, never from the
    description (:func:`parse_machine` makes one).

    Raises
    ------
    ValueError
        If the mechanism has no closed-form kernel (the generic paving,
        :mod:`pkmcheck.validate.generic`, certifies those).
    """
    kernel = m.mechanism.kernel
    if kernel is None:
        raise ValueError(f"no closed-form kernel for the {m.mechanism.morphology!r} morphology")
    return Setup(
        serial=kernel.serial,
        carrier=m.carrier,
        table_origin=m.table_origin,
        origins=kernel.origins,
        dirs=kernel.dirs,
        lengths=kernel.lengths,
        modes=kernel.modes,
        tau=kernel.tau,
        s12=kernel.s12,
        c12=kernel.c12,
        limits=m.limits,
        lam_bounds=m.lambda_bounds,
        vmax=m.max_joint_speed,
    )


def functionals(st: Setup) -> tuple[FloatArray, FloatArray]:
    """Linear functionals of ``M`` (columns): ``ν_1, ν_2, t_1, t_2, z``.

    For PPP, ``t_i`` is ``P_i = ρ_i`` and ``ν_i ≡ 0``.
    """
    c = st.carrier
    w = np.zeros((3, 5))
    w0 = np.zeros(5)
    for i in range(2):
        ux, uy = st.dirs[i]
        d = st.table_origin - st.origins[i]
        if not st.serial:
            # ν = u × (T0 + c M_xy − O) / L
            w[0, i], w[1, i] = -c * uy / st.lengths[i], c * ux / st.lengths[i]
            w0[i] = (ux * d[1] - uy * d[0]) / st.lengths[i]
        w[0, 2 + i], w[1, 2 + i] = c * ux, c * uy
        w0[2 + i] = ux * d[0] + uy * d[1]
    w[2, 4] = 1.0
    return w, w0


def resolve(machine: MachineDescription) -> MachineDescription:
    """``machine`` with its joint limits and table origin filled in
    (:func:`pkmcheck.zone.resolve_machine`; the zone is imported only where one is
    missing)."""
    if machine.joint_limits is not None and machine.table_origin is not None:
        return machine
    from pkmcheck.zone import resolve_machine

    return resolve_machine(machine)


def parse_machine(machine: MachineDescription | Machine) -> Machine:
    """The :class:`~pkmcheck.mechanisms.parsed.Machine` of a description, resolved first
    where it leaves its joint limits or table origin to the useful zone; a
    :class:`~pkmcheck.mechanisms.parsed.Machine` is returned as it is."""
    if isinstance(machine, Machine):
        return machine
    return machine_of(resolve(machine))

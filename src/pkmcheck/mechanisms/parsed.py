"""A machine parsed once: its checked description, its mechanism, and the resolved
numbers every consumer reads (joint limits, the frame, the bounds).

The derivation runs one way: a checked
:class:`~pkmcheck.kinematics.machine.MachineDescription` is resolved (its joint limits
and table origin filled in by :func:`pkmcheck.zone.resolve_machine`), made a
:class:`Machine` once (:func:`machine_of`), and everything after reads the
:class:`Machine`: the validator's numbers (:func:`pkmcheck.validate.machine_numbers.make_setup`),
the joint trajectory, the pictures, the LinuxCNC configuration, the placement search.
A consumer handed a resolved description makes its :class:`Machine` with
:func:`machine_of`, which returns a :class:`Machine` as it is.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np

from pkmcheck.arrays import FloatArray
from pkmcheck.kinematics.morphologies import morphology
from pkmcheck.mechanisms.base import Mechanism
from pkmcheck.mechanisms.spatial import SpatialMechanism, is_spatial

if TYPE_CHECKING:
    from pkmcheck.kinematics.machine import MachineDescription

__all__ = ["Machine", "kinematics_for", "machine_of", "mechanism_for"]


def mechanism_for(description: MachineDescription) -> Mechanism:
    """The mechanism of a machine description's morphology (the registry's: its factories
    are untyped there, below the mechanisms; a spatial one answers
    :class:`~pkmcheck.mechanisms.spatial.SpatialMechanism`, told apart by
    :func:`~pkmcheck.mechanisms.spatial.is_spatial`)."""
    return cast(Mechanism, morphology(description.morphology).mechanism(description))


#: The name the public API has always given :func:`mechanism_for`.
kinematics_for = mechanism_for


@dataclass(frozen=True, eq=False)
class Machine:
    """A resolved machine: what the validator, fit, zone and trajectory read.

    Attributes
    ----------
    description
        The checked description, ``joint_limits`` and ``table_origin`` filled in.
    mechanism
        Its XY mechanism; for a spatial morphology (``orthoglide``) a
        :class:`~pkmcheck.mechanisms.spatial.SpatialMechanism` moving the point in X, Y
        and Z (:attr:`spatial` gives it with that type).
    carrier : float
        ``c``: −1 when the mechanism carries the table (``P = T − M_xy``), +1 the tool
        (a spatial machine: ``P = T + M``, its default).
    table_origin : (2,) or (3,)
        ``T``, the table point at machine XY = 0, mm; for a spatial machine the
        base-frame point at machine XYZ = 0, shape (3,).
    limits : (3, 2)
        ``[[lo, hi]]`` of ρ_1, ρ_2 and Z, mm; for a spatial machine of ρ_1, ρ_2, ρ_3
        (Z is a coupled joint there, there is no separate slide).
    lambda_bounds : (float, float)
        ``(λ_min, λ_max)`` (for a spatial machine, applied to λ_1 and λ_3).
    max_joint_speed : (3,)
        ``ρ̇_max`` of the three joints, mm/min.
    """

    description: MachineDescription
    mechanism: Mechanism
    carrier: float
    table_origin: FloatArray
    limits: FloatArray
    lambda_bounds: tuple[float, float]
    max_joint_speed: FloatArray

    @property
    def spatial(self) -> SpatialMechanism | None:
        """The mechanism as a spatial one, or ``None`` for a planar machine."""
        if is_spatial(self.mechanism):
            return cast(SpatialMechanism, self.mechanism)
        return None

    def to_table(self, xy: FloatArray) -> FloatArray:
        """Table points ``P = T + c·xy`` ``(N, 2)`` of machine XY points ``(N, 2)`` (or
        ``(N, 3)``: Z is ignored), mm; for a spatial machine (``T`` of shape ``(3,)``),
        base-frame points ``(N, 3)`` of machine points ``(N, 3)``."""
        d = self.table_origin.shape[0]
        out: FloatArray = self.table_origin + self.carrier * np.asarray(xy, np.float64)[:, 0:d]
        return out

    def to_machine(self, p: FloatArray) -> FloatArray:
        """Machine XY ``(N, 2)`` of table points ``p (N, 2)``, mm (XYZ ``(N, 3)`` of
        base-frame points on a spatial machine): the inverse of :meth:`to_table`
        (``c = ±1``, so ``xy = c·(P − T)``)."""
        out: FloatArray = self.carrier * (np.asarray(p, dtype=np.float64) - self.table_origin)
        return out


def machine_of(description: MachineDescription | Machine) -> Machine:
    """The machine of a resolved description (its ``joint_limits`` and ``table_origin``
    set: :func:`pkmcheck.zone.resolve_machine` fills them in); a :class:`Machine` is
    returned as it is.

    Raises
    ------
    ValueError
        If the description is not resolved.
    """
    if isinstance(description, Machine):
        return description
    if description.joint_limits is None or description.table_origin is None:
        raise ValueError("resolve the machine first (joint_limits and table_origin)")
    mechanism = mechanism_for(description)
    if is_spatial(mechanism):
        limits = np.array(description.joint_limits, dtype=np.float64)  # ρ_1..ρ_3, no Z slide
    else:
        limits = np.array([*description.joint_limits, description.z_travel], dtype=np.float64)
    return Machine(
        description=description,
        mechanism=mechanism,
        carrier=-1.0 if description.carrier == "table" else 1.0,  # as frames.carrier_sign
        table_origin=np.asarray(description.table_origin, dtype=np.float64),
        limits=limits,
        lambda_bounds=(float(description.lambda_bounds[0]), float(description.lambda_bounds[1])),
        max_joint_speed=np.asarray(description.max_joint_speed, dtype=np.float64),
    )

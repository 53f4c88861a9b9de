"""The three coordinate frames and the changes between them, written once.

- **Program** coordinates: what the G-code's X, Y, Z words mean in the coordinate system
  in force (G54..., G92, tool length, G10 L2 R rotation).
- **Machine** coordinates: the interpreter's output, mm.
  ``machine_xy = R(θ) · program_xy + offset_xy`` and ``machine_z = program_z + offset_z``,
  with ``offset`` the motion's total offset (``Motions.work_offset``) and ``θ`` the XY
  rotation of its coordinate system (``Motions.xy_rotation``, degrees; Z is not rotated),
  as LinuxCNC applies them (``emccanon.cc``).
- **Table** points ``P``: where the mechanism's output point is in its base frame, the
  frame of the legs and of the useful zone. The machine XY is the displacement of the
  tool relative to the part, so ``P = table_origin − machine_xy`` when the mechanism
  carries the table (``carrier: table``: moving the part +X moves the table −X) and
  ``P = table_origin + machine_xy`` when it carries the tool. Z is the third joint,
  ``ρ₃ = machine_z``.

See ``docs/design.md`` (Coordinates) for the conventions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import FloatArray, IntArray

if TYPE_CHECKING:
    from pkmcheck.gcode.motions import Motions
    from pkmcheck.kinematics.machine import MachineDescription
    from pkmcheck.mechanisms.parsed import Machine

__all__ = [
    "ProgramFrame",
    "carrier_sign",
    "machine_to_program",
    "machine_to_table",
    "table_to_machine",
]


def carrier_sign(machine: MachineDescription) -> float:
    """``−1`` when the mechanism carries the table, ``+1`` when it carries the tool."""
    return -1.0 if machine.carrier == "table" else 1.0


def _origin(machine: MachineDescription) -> FloatArray:
    if machine.table_origin is None:
        raise ValueError("resolve the machine first (its table_origin is not set)")
    return np.asarray(machine.table_origin, dtype=np.float64)


def machine_to_table(machine: MachineDescription, xy: FloatArray) -> FloatArray:
    """Table points ``P = table_origin ∓ machine_xy`` of machine points.

    Parameters
    ----------
    machine
        A resolved machine (``table_origin`` set).
    xy : (K, 2) or (K, 3)
        Machine coordinates, mm (a Z column is ignored).

    Returns
    -------
    (K, 2) ndarray
        Table points in the mechanism's base frame, mm.
    """
    out: FloatArray = _origin(machine)[None, :] + carrier_sign(machine) * xy[:, 0:2]
    return out


def table_to_machine(machine: MachineDescription, p: FloatArray) -> FloatArray:
    """Machine XY of table points ``p (K, 2)``: the inverse of :func:`machine_to_table`."""
    out: FloatArray = carrier_sign(machine) * (p - _origin(machine)[None, :])
    return out


def _rotate(xy: FloatArray, degrees: FloatArray | float) -> FloatArray:
    """``R(θ) · xy`` for rows ``xy (K, 2)``, ``θ`` in degrees (one or one per row)."""
    th = np.radians(degrees)
    c, s = np.cos(th), np.sin(th)
    out = np.empty_like(xy)
    out[:, 0] = c * xy[:, 0] - s * xy[:, 1]
    out[:, 1] = s * xy[:, 0] + c * xy[:, 1]
    return out


def machine_to_program(motions: Motions, idx: IntArray | None, pts: FloatArray) -> FloatArray:
    """Program coordinates of machine points, each in the frame of its own motion.

    Parameters
    ----------
    motions
        The motions the points belong to.
    idx : (K,) or None
        The motion of each point (``None``: one point per motion, in order).
    pts : (K, 3)
        Machine coordinates, mm.

    Returns
    -------
    (K, 3) ndarray
        ``program = R(−θ) (machine − offset)`` per point (Z only shifted).
    """
    offset = motions.work_offset if idx is None else motions.work_offset[idx]
    p: FloatArray = pts - offset
    if motions.xy_rotation is not None:
        rot = motions.xy_rotation if idx is None else motions.xy_rotation[idx]
        p[:, 0:2] = _rotate(p[:, 0:2], -rot)
    return p


@dataclass(frozen=True, eq=False)
class ProgramFrame:
    """One program coordinate system: its offset and its XY rotation.

    Attributes
    ----------
    offset : (3,)
        Total offset from program to machine coordinates, mm.
    rotation_deg
        XY rotation (G10 L2 R), degrees counter-clockwise.
    """

    offset: FloatArray
    rotation_deg: float = 0.0

    @classmethod
    def of_motion(cls, motions: Motions, i: int) -> ProgramFrame:
        """The frame motion ``i`` is programmed in."""
        rot = 0.0 if motions.xy_rotation is None else float(motions.xy_rotation[i])
        return cls(np.asarray(motions.work_offset[i], dtype=np.float64), rot)

    def to_program_xy(self, machine_xy: FloatArray) -> FloatArray:
        """Program XY of machine points ``(K, 2)`` (or ``(K, 3)``; Z ignored)."""
        p = machine_xy[:, 0:2] - self.offset[None, 0:2]
        return _rotate(p, -self.rotation_deg) if self.rotation_deg else p

    def to_machine_xy(self, program_xy: FloatArray) -> FloatArray:
        """Machine XY of program points ``(K, 2)``."""
        p = _rotate(program_xy, self.rotation_deg) if self.rotation_deg else program_xy
        out: FloatArray = p + self.offset[None, 0:2]
        return out

    def table_to_program_xy(self, machine: Machine, p: FloatArray) -> FloatArray:
        """Program XY of table points ``p (K, 2)`` of ``machine``."""
        return self.to_program_xy(machine.to_machine(p))

    def program_xy_to_table(self, machine: Machine, xy: FloatArray) -> FloatArray:
        """Table points of program points ``xy (K, 2)`` on ``machine``."""
        return machine.to_table(self.to_machine_xy(xy))

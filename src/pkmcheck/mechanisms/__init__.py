"""The machines' XY mechanisms: one protocol, one implementation per morphology.

- :mod:`~pkmcheck.mechanisms.base`: the :class:`Mechanism` protocol (everything the
  validator, fit, zone, trajectory, pictures and exporters may ask of a machine), the
  postures and the certification bounds;
- :mod:`~pkmcheck.mechanisms.prr2`, :mod:`~pkmcheck.mechanisms.ppp`: the planar 2-PRR
  and the serial reference machine;
- :mod:`~pkmcheck.mechanisms.spatial`, :mod:`~pkmcheck.mechanisms.orthoglide`: the
  protocol of a spatial mechanism and the Orthoglide;
- :mod:`~pkmcheck.kinematics.morphologies`: morphology name → implementation (import-light);
- :mod:`~pkmcheck.mechanisms.parsed`: :class:`Machine`, a description parsed once.

Each name is imported from its module on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pkmcheck._lazy import lazy_names

#: Every public name and the module it is defined in.
_HOME: dict[str, str] = {
    "BoxBounds": "pkmcheck.mechanisms.base",
    "KernelGeometry": "pkmcheck.mechanisms.base",
    "Mechanism": "pkmcheck.mechanisms.base",
    "Postures": "pkmcheck.mechanisms.base",
    "condition_numbers": "pkmcheck.mechanisms.base",
    "jacobian": "pkmcheck.mechanisms.base",
    "Machine": "pkmcheck.mechanisms.parsed",
    "kinematics_for": "pkmcheck.mechanisms.parsed",
    "machine_of": "pkmcheck.mechanisms.parsed",
    "mechanism_for": "pkmcheck.mechanisms.parsed",
    "PppMechanism": "pkmcheck.mechanisms.ppp",
    "OrthoglideMechanism": "pkmcheck.mechanisms.orthoglide",
    "SpatialBoxBounds": "pkmcheck.mechanisms.spatial",
    "SpatialMechanism": "pkmcheck.mechanisms.spatial",
    "SpatialPostures": "pkmcheck.mechanisms.spatial",
    "is_spatial": "pkmcheck.mechanisms.spatial",
    "Prr2Mechanism": "pkmcheck.mechanisms.prr2",
    "Morphology": "pkmcheck.kinematics.morphologies",
    "morphology": "pkmcheck.kinematics.morphologies",
    "morphology_names": "pkmcheck.kinematics.morphologies",
    "register_morphology": "pkmcheck.kinematics.morphologies",
}

__all__ = [
    "BoxBounds",
    "KernelGeometry",
    "Machine",
    "Mechanism",
    "Morphology",
    "OrthoglideMechanism",
    "Postures",
    "PppMechanism",
    "Prr2Mechanism",
    "SpatialBoxBounds",
    "SpatialMechanism",
    "SpatialPostures",
    "condition_numbers",
    "is_spatial",
    "jacobian",
    "kinematics_for",
    "machine_of",
    "mechanism_for",
    "morphology",
    "morphology_names",
    "register_morphology",
]

if TYPE_CHECKING:  # what type checkers and editors see; at run time __getattr__ imports
    from pkmcheck.kinematics.morphologies import (
        Morphology,
        morphology,
        morphology_names,
        register_morphology,
    )
    from pkmcheck.mechanisms.base import (
        BoxBounds,
        KernelGeometry,
        Mechanism,
        Postures,
        condition_numbers,
        jacobian,
    )
    from pkmcheck.mechanisms.orthoglide import OrthoglideMechanism
    from pkmcheck.mechanisms.parsed import Machine, kinematics_for, machine_of, mechanism_for
    from pkmcheck.mechanisms.ppp import PppMechanism
    from pkmcheck.mechanisms.prr2 import Prr2Mechanism
    from pkmcheck.mechanisms.spatial import (
        SpatialBoxBounds,
        SpatialMechanism,
        SpatialPostures,
        is_spatial,
    )


__getattr__, __dir__ = lazy_names(__name__, _HOME, globals())

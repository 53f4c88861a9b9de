"""The useful zone and the useful workspace of a machine (paper §2.5; docs/design.md, Useful zone).

Definitions
-----------
- **Feasible joint set**: joint values ``rho = (ρ_1, ρ_2)`` where the mechanism
  assembles in its mode ``τ``, each leg is in its working mode ``σ_i`` and the velocity
  amplification factors satisfy ``λ_min < λ_1 ≤ λ_2 < λ_max`` (paper eq. 5).
- **Useful zone**: the largest axis-aligned square of joint space inside the feasible set.
  It becomes the machine's joint limits unless the machine gives explicit ones.
- **Useful workspace**: the image of the useful zone by forward kinematics. Inside the
  zone there is no singularity, so forward kinematics is a diffeomorphism there and the
  image of the square's boundary bounds it; a table point belongs to it exactly when its
  inverse kinematics (in the working modes) falls in the zone.
- **Inscribed square**: the largest axis-aligned square of the useful workspace, the
  "table" a machinist can count on.

Layout
------
- :mod:`pkmcheck.zone.model`: the result types and their exact JSON records;
- :mod:`pkmcheck.zone.square`: the largest-square search and its verification (its
  method and tolerance);
- :mod:`pkmcheck.zone.workspace`: feasibility margins, the zone of each morphology, the
  useful workspace, inscribed square, λ ranges and isotropic posture;
- :mod:`pkmcheck.zone.spatial`: the same for a spatial machine (the Orthoglide): the
  largest joint-space cube, its image, the inscribed cube, certified by interval bounds;
- here: the geometry key, the shipped preset zones, the cache and :func:`resolve_machine`.

Everything here is deterministic and pure; :func:`useful_zone` caches its result per
machine geometry.
"""

from __future__ import annotations

import functools
import json
from importlib import resources
from typing import Any

from pkmcheck.errors import MachineError
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.kinematics.morphologies import morphology
from pkmcheck.mechanisms.parsed import mechanism_for
from pkmcheck.zone.model import (
    IsotropicPosture,
    Square,
    UsefulZone,
    zone_from_record,
    zone_to_record,
)
from pkmcheck.zone.spatial import (
    SpatialZone,
    compute_zone,
    spatial_zone_from_record,
)
from pkmcheck.zone.workspace import _mechanism_zone, _ppp_zone, feasibility_margin

__all__ = [
    "IsotropicPosture",
    "SpatialZone",
    "Square",
    "UsefulZone",
    "compute_spatial_zone",
    "compute_useful_zone",
    "feasibility_margin",
    "geometry_key",
    "machine_zone",
    "resolve_machine",
    "spatial_zone",
    "useful_zone",
    "zone_from_record",
    "zone_to_record",
]


def _shipped_record(key: str) -> dict[str, Any] | None:
    """The shipped zone of a preset whose geometry is exactly ``key``, else ``None``.

    The zone is a pure function of the geometry key, so a preset's zone is computed once
    (``scripts/gen_zone_presets.py``) and shipped as the data file
    ``kinematics/presets/NAME.zone.json`` (``{"geometry_key": ..., "zone": record}``); this
    saves ~0.8 s per process. Any other geometry (an edited preset, a custom machine)
    misses and is computed.
    """
    name = json.loads(key).get("name")
    if not isinstance(name, str) or not name.isidentifier():
        return None
    path = resources.files("pkmcheck.kinematics").joinpath("presets", f"{name}.zone.json")
    if not path.is_file():
        return None
    shipped = json.loads(path.read_text(encoding="utf-8"))
    if shipped.get("geometry_key") != key:
        return None
    record: dict[str, Any] = shipped["zone"]
    return record


def _precomputed(key: str) -> UsefulZone | None:
    """The shipped zone of a planar preset whose geometry is exactly ``key``."""
    record = _shipped_record(key)
    return None if record is None else zone_from_record(record)


# --- the whole zone -----------------------------------------------------------------------


def geometry_key(machine: MachineDescription) -> str:
    """Everything the zone of ``machine`` depends on, as a canonical JSON string."""
    return machine.model_dump_json(
        include={
            "name",
            "morphology",
            "legs",
            "assembly_mode",
            "lambda_bounds",
            "joint_limits",
            "z_travel",
        }
    )


def useful_zone(machine: MachineDescription) -> UsefulZone:
    """The useful zone, useful workspace and inscribed square of a machine.

    For a machine with explicit ``joint_limits`` the limits are used as they are and
    checked against the feasible set (``verified`` and ``infeasible_joints`` say whether
    and where they leave it). Cached per machine geometry.

    Returns
    -------
    UsefulZone

    Raises
    ------
    MachineError
        For a spatial machine, whose zone is :func:`spatial_zone`'s (a cube, not a square).
    """
    planar_only(machine, "its useful zone is a cube of joint space (what pkmcheck zone "
                "reports), not the planar square this needs")
    return _useful_zone_cached(geometry_key(machine))


def planar_only(machine: MachineDescription, why: str) -> None:
    """Refuse a spatial machine where only a planar one can be used (``why``: what the
    message says after naming the machine's morphology).

    Raises
    ------
    MachineError
        Naming ``morphology``.
    """
    if morphology(machine.morphology).spatial:
        raise MachineError(
            "morphology", f"a {machine.morphology!r} machine is spatial: {why}",
            source=machine.name,
        )


def spatial_zone(machine: MachineDescription) -> SpatialZone:
    """The useful zone of a spatial machine: the largest certified joint-space cube, its
    image, the inscribed Cartesian cube, the λ ranges and the isotropic posture
    (:mod:`pkmcheck.zone.spatial`). Cached per machine geometry; a preset's is shipped."""
    return _spatial_zone_cached(geometry_key(machine))


@functools.lru_cache(maxsize=16)
def _spatial_zone_cached(key: str) -> SpatialZone:
    record = _shipped_record(key)
    if record is not None:
        return spatial_zone_from_record(record)
    return compute_spatial_zone(key)


def compute_spatial_zone(key: str) -> SpatialZone:
    """Compute the zone of the spatial machine whose :func:`geometry_key` is ``key`` (no
    cache, no shipped data)."""
    return compute_zone(MachineDescription.model_validate_json(key))


def machine_zone(machine: MachineDescription) -> UsefulZone | SpatialZone:
    """The zone of any machine: :func:`spatial_zone` for a spatial one, else
    :func:`useful_zone`."""
    if morphology(machine.morphology).spatial:
        return spatial_zone(machine)
    return useful_zone(machine)


@functools.lru_cache(maxsize=64)
def _useful_zone_cached(key: str) -> UsefulZone:
    shipped = _precomputed(key)
    if shipped is not None:
        return shipped
    return compute_useful_zone(key)


def compute_useful_zone(key: str) -> UsefulZone:
    """Compute the zone of the machine whose :func:`geometry_key` is ``key`` (no cache,
    no shipped data: what ``kinematics/presets/NAME.zone.json`` is generated from and
    checked against)."""
    # The key holds every field the zone depends on (the model itself is not hashable:
    # it has dict fields), so the machine is rebuilt from it.
    machine = MachineDescription.model_validate_json(key)
    kin = mechanism_for(machine)
    if kin.is_serial:
        return _ppp_zone(machine)
    return _mechanism_zone(machine, kin)


def resolve_machine(machine: MachineDescription) -> MachineDescription:
    """The machine with ``joint_limits`` and ``table_origin`` filled in.

    ``joint_limits: null`` becomes the useful zone; ``table_origin: null`` the centre of
    the inscribed square of the useful workspace (of a spatial machine: three joints'
    limits, the centre of the inscribed cube).
    """
    if machine.joint_limits is not None and machine.table_origin is not None:
        return machine
    zone = machine_zone(machine)
    if isinstance(zone, SpatialZone):
        center: tuple[float, ...] = zone.inscribed_cube.center
    else:
        center = zone.inscribed_square.center
    update: dict[str, object] = {}
    if machine.joint_limits is None:
        update["joint_limits"] = zone.joint_limits
    if machine.table_origin is None:
        update["table_origin"] = center
    return machine.model_copy(update=update)

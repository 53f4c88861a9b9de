"""The morphologies a machine description may name, and how each becomes a mechanism.

Import-light (no numpy): the machine description's model reads it to check a
description's ``morphology`` and legs, and the interpreter loads neither. A morphology's
implementation is imported when a machine of it is first built. A factory takes a
checked :class:`~pkmcheck.kinematics.machine.MachineDescription` and gives a
:class:`~pkmcheck.mechanisms.base.Mechanism` (planar) or a
:class:`~pkmcheck.mechanisms.spatial.SpatialMechanism`; this module names neither type,
even for type checkers: the description imports it, and the mechanisms stand above
both (an import of either, even one for type checkers only, would tie the layers in a
circle). :func:`pkmcheck.mechanisms.parsed.mechanism_for` gives the result its type.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeAlias, cast

#: How a checked description becomes its mechanism (see the module docstring).
Factory: TypeAlias = Callable[[Any], Any]

__all__ = ["Morphology", "morphology", "morphology_names", "register_morphology"]


@dataclass(frozen=True)
class Morphology:
    """One morphology: its name, how a description becomes its mechanism, and what a
    description of it must hold.

    Attributes
    ----------
    name
        The ``morphology`` field's value.
    build
        ``description → Mechanism``, or ``"module:attribute"`` naming it (imported on
        first use).
    legs
        How many ``legs`` a description of it holds.
    explicit_limits
        Whether a description must give ``joint_limits`` (no computed useful zone).
    spatial
        Whether its mechanism is a spatial one (three coupled joints moving the point in
        X, Y and Z, :class:`~pkmcheck.mechanisms.spatial.SpatialMechanism`): its legs
        have 3-D rails, its joint limits three pairs, and there is no Z slide.
    """

    name: str
    build: Factory | str
    legs: int
    explicit_limits: bool
    spatial: bool = False

    def mechanism(self, description: Any) -> Any:
        """The mechanism of ``description``."""
        build = self.build
        if isinstance(build, str):
            build = _resolved(build)
        return build(description)


@functools.cache
def _resolved(path: str) -> Factory:
    """The callable ``"module:attribute"`` names (imported once)."""
    module, _, attr = path.partition(":")
    target: object = importlib.import_module(module)
    for part in attr.split("."):
        target = getattr(target, part)
    if not callable(target):
        raise TypeError(f"morphology factory {path!r} is not callable")
    # what a name imported by its string is, only the registration says: the built-in
    # entries name the mechanisms' ``from_description``, typed as a Factory
    return cast("Factory", target)


_MORPHOLOGIES: dict[str, Morphology] = {
    m.name: m
    for m in (
        Morphology("prr2", "pkmcheck.mechanisms.prr2:Prr2Mechanism.from_description", 2, False),
        Morphology("ppp", "pkmcheck.mechanisms.ppp:PppMechanism.from_description", 0, True),
        Morphology(
            "orthoglide",
            "pkmcheck.mechanisms.orthoglide:OrthoglideMechanism.from_description",
            3,
            False,
            spatial=True,
        ),
    )
}


def register_morphology(entry: Morphology) -> None:
    """Make ``entry.name`` a morphology machine descriptions may name (replacing one of
    that name). The built-in ones are ``prr2``, ``ppp`` and ``orthoglide``."""
    _MORPHOLOGIES[entry.name] = entry


def morphology_names() -> tuple[str, ...]:
    """The registered morphologies' names, built-in first."""
    return tuple(_MORPHOLOGIES)


def morphology(name: str) -> Morphology:
    """The registered morphology ``name``.

    Raises
    ------
    ValueError
        Naming the registered ones, when ``name`` is not one.
    """
    try:
        return _MORPHOLOGIES[name]
    except KeyError:
        expected = ", ".join(repr(n) for n in _MORPHOLOGIES)
        raise ValueError(f"unknown morphology {name!r}; expected one of {expected}") from None

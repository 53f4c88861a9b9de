"""What LinuxCNC's motion controller limits: read from its INI file, or the machine's
defaults (docs/timing.md).

:func:`default_dynamics` gives a machine's dynamics when its description has none: the
figures :func:`pkmcheck.linuxcnc.linuxcnc_config` writes into the generated INI (one
source: that module takes them from here). :func:`dynamics_from_ini` reads the keys
LinuxCNC 2.9 reads (``[TRAJ]``, ``[AXIS_X/Y/Z]``, ``[JOINT_0/1/2]``,
``[EMCMOT]SERVO_PERIOD``); a missing section or key keeps the machine's value and says
so in a notice, a value that is not a positive finite number is an
:class:`~pkmcheck.errors.IniError` at its INI line naming the section and key.

Units are LinuxCNC's with ``LINEAR_UNITS = mm``: mm/s and mm/s²; ``SERVO_PERIOD`` is in
ns in the INI and seconds here.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pkmcheck.errors import Diagnostic, IniError

if TYPE_CHECKING:
    from pkmcheck.kinematics.machine import Dynamics, MachineDescription

__all__ = [
    "ACCELERATION_MM_S2",
    "SERVO_PERIOD_NS",
    "IniDynamics",
    "default_dynamics",
    "dynamics_from_ini",
    "dynamics_of",
    "startup_path",
]

#: Servo (and trajectory) period, ns: LinuxCNC's usual 1 kHz.
SERVO_PERIOD_NS = 1_000_000
#: The acceleration of every joint and axis when the machine description gives none,
#: mm/s²: the description has no drives' figures, so this is a placeholder to set from
#: them (docs/linuxcnc.md), written into the generated INI.
ACCELERATION_MM_S2 = 2000.0
#: Largest velocity or acceleration an INI may give, mm/s or mm/s² (1 km/s: beyond any
#: machine tool, and far from where the planner's squares lose digits).
_MAX_FIGURE = 1e6

_SECTION = re.compile(r"^\s*\[([^\]]*)\]")
_KEY = re.compile(r"^\s*([A-Za-z0-9_]+)\s*=\s*(.*?)\s*$")


def default_dynamics(machine: MachineDescription) -> Dynamics:
    """The dynamics of a machine whose description gives none.

    TRAJ and the X and Y axes run at the rapid rate, Z at the least of it and ρ_3's
    speed; each joint's speed is the description's ``max_joint_speed``; every
    acceleration is :data:`ACCELERATION_MM_S2`; the servo period
    :data:`SERVO_PERIOD_NS`. Speeds in mm/s (the description's are mm/min).
    """
    from pkmcheck.kinematics.machine import Dynamics

    rapid = machine.rapid_rate / 60.0
    return Dynamics(
        max_linear_velocity=rapid,
        max_linear_acceleration=ACCELERATION_MM_S2,
        axis_max_velocity=(rapid, rapid, min(rapid, machine.max_joint_speed[2] / 60.0)),
        axis_max_acceleration=(ACCELERATION_MM_S2,) * 3,
        joint_max_velocity=tuple(v / 60.0 for v in machine.max_joint_speed),
        joint_max_acceleration=(ACCELERATION_MM_S2,) * 3,
        servo_period_s=SERVO_PERIOD_NS * 1e-9,
    )


def dynamics_of(machine: MachineDescription) -> Dynamics:
    """The machine's own dynamics, or :func:`default_dynamics` when it gives none."""
    return machine.dynamics if machine.dynamics is not None else default_dynamics(machine)


@dataclass(frozen=True)
class IniDynamics:
    """What :func:`dynamics_from_ini` read.

    Attributes
    ----------
    dynamics
        The machine's dynamics with the INI's values in place of its own.
    notices
        One sentence per section or key the INI lacks (the machine's value is kept).
    """

    dynamics: Dynamics
    notices: tuple[str, ...]


def _entries(text: str) -> dict[tuple[str, str], tuple[str, int, int]]:
    """``(SECTION, KEY) → (value, line, column)`` of an INI text; the first of a
    repeated key, as LinuxCNC's IniFile finds it; ``#`` and ``;`` lines are comments."""
    out: dict[tuple[str, str], tuple[str, int, int]] = {}
    section = ""
    for number, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not stripped or stripped[0] in "#;":
            continue
        head = _SECTION.match(raw)
        if head is not None:
            section = head.group(1).strip()
            continue
        entry = _KEY.match(raw)
        if entry is not None:
            key = (section, entry.group(1))
            if key not in out:
                out[key] = (entry.group(2), number, entry.start(2) + 1)
    return out


def _number(value: str) -> float:
    """The number LinuxCNC's strtod reads from a value; NaN for text."""
    try:
        return float(value)
    except ValueError:
        return math.nan


#: (field, index or None, section, key, scale from the INI's unit to the field's)
_Spec = tuple[str, int | None, str, str, float]


def _specs() -> list[_Spec]:
    out: list[_Spec] = [
        ("max_linear_velocity", None, "TRAJ", "MAX_LINEAR_VELOCITY", 1.0),
        ("max_linear_acceleration", None, "TRAJ", "MAX_LINEAR_ACCELERATION", 1.0),
    ]
    for k, letter in enumerate("XYZ"):
        out.append(("axis_max_velocity", k, f"AXIS_{letter}", "MAX_VELOCITY", 1.0))
        out.append(("axis_max_acceleration", k, f"AXIS_{letter}", "MAX_ACCELERATION", 1.0))
    for k in range(3):
        out.append(("joint_max_velocity", k, f"JOINT_{k}", "MAX_VELOCITY", 1.0))
        out.append(("joint_max_acceleration", k, f"JOINT_{k}", "MAX_ACCELERATION", 1.0))
    out.append(("servo_period_s", None, "EMCMOT", "SERVO_PERIOD", 1e-9))
    return out


#: The planner's blending keys, ``[TRAJ]ARC_BLEND_*`` and ``[DISPLAY]MAX_FEED_OVERRIDE``:
#: (field, section, key, kind); kind ``bool`` is LinuxCNC's 0/1.
_BLEND_KEYS = (
    ("arc_blend_enable", "TRAJ", "ARC_BLEND_ENABLE", "bool"),
    ("arc_blend_fallback_enable", "TRAJ", "ARC_BLEND_FALLBACK_ENABLE", "bool"),
    ("arc_blend_optimization_depth", "TRAJ", "ARC_BLEND_OPTIMIZATION_DEPTH", "int"),
    ("arc_blend_gap_cycles", "TRAJ", "ARC_BLEND_GAP_CYCLES", "float"),
    ("arc_blend_ramp_freq", "TRAJ", "ARC_BLEND_RAMP_FREQ", "float"),
    ("max_feed_override", "DISPLAY", "MAX_FEED_OVERRIDE", "scale"),
    ("task_cycle_s", "TASK", "CYCLE_TIME", "cycle"),
)


_STARTUP_WORD = re.compile(r"([GPQ])\s*([-+]?(?:\d+\.?\d*|\.\d+))")


def startup_path(code: str) -> tuple[int, float, float] | None:
    """The path control mode a start-up code leaves in force, ``(mode, P mm, Q mm)``
    (1 G61.1, 2 G61, 3 G64: P and Q as ``convert_control_mode`` reads them, in the
    units of the code's G20/G21, mm without), or ``None`` if it sets none. The start-up
    code is one block of G-code; its comments are left out."""
    words = _STARTUP_WORD.findall(re.sub(r"\([^)]*\)|;.*", "", code.upper()))
    scale, mode = 1.0, None
    p = q = -1.0
    for letter, number in words:
        value = float(number)
        if letter == "P":
            p = value
        elif letter == "Q":
            q = value
        elif value in (20.0, 21.0):
            scale = 25.4 if value == 20.0 else 1.0
        elif value in (61.0, 61.1, 64.0):
            mode = value
    if mode is None:
        return None
    if mode != 64.0:
        return (1 if mode == 61.1 else 2, 0.0, 0.0)
    tolerance = max(p, 0.0) * scale
    return (3, tolerance, q * scale if q >= 0 else tolerance)


def dynamics_from_ini(text: str, machine: MachineDescription, *, name: str = "<ini>"
                      ) -> IniDynamics:
    """The machine's dynamics with what a LinuxCNC INI file sets in their place.

    Parameters
    ----------
    text
        The INI file's text.
    machine
        The machine (its own or default dynamics fill what the INI lacks).
    name
        The INI's name in diagnostics (``FILE:LINE:COL``).

    Raises
    ------
    IniError
        For each value that is not a positive finite number (velocities and
        accelerations up to 10⁶ mm/s or mm/s², a servo period up to 0.1 s), or a
        ``ARC_BLEND_*`` value out of its range, at its line and column, naming
        ``[SECTION]KEY``.
    """
    from pkmcheck.kinematics.machine import MAX_SERVO_PERIOD_S

    base = dynamics_of(machine)
    entries = _entries(text)
    sections = {s for s, _ in entries}
    values: dict[str, object] = base.model_dump()
    diags: list[Diagnostic] = []
    missing_sections: list[str] = []
    missing_keys: list[str] = []
    for field, index, section, key, scale in _specs():
        found = entries.get((section, key))
        if found is None:
            if section not in sections:
                if section not in missing_sections:
                    missing_sections.append(section)
            else:
                missing_keys.append(f"[{section}]{key}")
            continue
        value, line, column = found
        number = _number(value) * scale
        top = MAX_SERVO_PERIOD_S if field == "servo_period_s" else _MAX_FIGURE
        if not (math.isfinite(number) and 0.0 < number <= top):
            unit = {"servo_period_s": "ns"}.get(
                field, "mm/s²" if "acceleration" in field else "mm/s")
            diags.append(Diagnostic(
                line, column,
                f"[{section}]{key} must be a positive number (at most {top / scale:g} "
                f"{unit}), got {value!r}", name))
            continue
        if index is None:
            values[field] = number
        else:
            seq = list(values[field])  # type: ignore[call-overload]
            seq[index] = number
            values[field] = tuple(seq)
    for field, section, key, kind in _BLEND_KEYS:
        found = entries.get((section, key))
        if found is None:
            continue
        value, line, column = found
        number = _number(value)
        ok = math.isfinite(number) and number >= 0
        if kind == "bool":
            ok = ok and number in (0.0, 1.0)
        elif kind == "int":
            ok = ok and number == int(number) and number <= 100_000
        elif kind == "scale":
            ok = ok and 0 < number <= 100
        elif kind == "cycle":
            ok = ok and 0 < number <= 1
        else:
            ok = ok and number <= 1e6
        if not ok:
            what = {"bool": "0 or 1", "int": "a whole number from 0 to 100000",
                    "float": "a number from 0 to 1e6",
                    "scale": "a positive number up to 100",
                    "cycle": "a positive number of seconds up to 1"}[kind]
            diags.append(Diagnostic(line, column,
                                    f"[{section}]{key} must be {what}, got {value!r}", name))
            continue
        values[field] = bool(number) if kind == "bool" else (
            int(number) if kind == "int" else number)
    found = entries.get(("RS274NGC", "RS274NGC_STARTUP_CODE"))
    if found is not None:
        values["startup_path"] = startup_path(found[0])
    if diags:
        raise IniError(diags)
    notices = tuple(
        [f"the INI has no [{s}] section: the machine's {s} values are used"
         for s in missing_sections]
        + [f"the INI does not set {k}: the machine's value is used" for k in missing_keys]
    )
    from pkmcheck.kinematics.machine import Dynamics

    return IniDynamics(Dynamics.model_validate(values), notices)

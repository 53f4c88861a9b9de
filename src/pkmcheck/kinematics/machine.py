"""The machine description: one pydantic model shared by the CLI and the service
(docs/design.md, Machine description).

Lengths are mm, speeds mm/min, angles degrees. Positions (work offsets, stored positions,
the initial position) are machine coordinates. A description is loaded from a preset
name, a JSON or TOML file, or a mapping; every problem becomes a
:class:`~pkmcheck.errors.MachineError` naming the field.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from pkmcheck.errors import MachineError, from_validation_error
from pkmcheck.kinematics.interpreter_view import PRESET_NAMES, PRESETS_DIR, WORK_OFFSET_NAMES
from pkmcheck.kinematics.morphologies import morphology

__all__ = [
    "PRESET_NAMES",
    "WORK_OFFSET_NAMES",
    "Dynamics",
    "Leg",
    "MachineDescription",
    "load_machine",
    "machine_from_mapping",
    "preset",
]

#: Largest coordinate or length a description may hold, mm (1 km): beyond any machine,
#: and far from where squares and products of lengths overflow double precision.
MAX_COORDINATE_MM = 1e6
#: Shortest leg, mm.
MIN_LEG_MM = 1e-3
#: Least relative room between the λ bounds: the zone computation needs a region with
#: an interior, which bounds that nearly meet do not leave.
MIN_LAMBDA_ROOM = 1e-3

# strict: a number (an integer or a decimal), never a boolean or a string that pydantic's
# lax mode would turn into one (``true`` as a leg of 1 mm)
Finite = Annotated[
    float, Field(ge=-MAX_COORDINATE_MM, le=MAX_COORDINATE_MM, allow_inf_nan=False, strict=True)
]
Positive = Annotated[
    float, Field(gt=0, le=MAX_COORDINATE_MM, allow_inf_nan=False, strict=True)
]
Mode = Literal[-1, 1]
Vec2 = tuple[Finite, Finite]
Vec3 = tuple[Finite, Finite, Finite]


def _check_interval(value: tuple[float, float], what: str) -> tuple[float, float]:
    lo, hi = value
    if not lo < hi:
        raise ValueError(f"{what} must be [low, high] with low < high, got [{lo}, {hi}]")
    return value


class Leg(BaseModel):
    """One prismatic-revolute-revolute leg: a rail, its slider, a leg of fixed length.

    Attributes
    ----------
    rail_origin
        ``O_i``: origin of the rail in the base frame, mm (the paper's points A and B).
    rail_angle_deg
        ``alpha_i``: direction of the rail from the base x axis, degrees.
    length
        ``L_i``: leg length from the slider ``C_i`` to the table point ``P``, mm.
    working_mode
        ``sigma_i = sign(u_i . v_i)``: which of the two inverse-kinematic branches the
        leg is built in; fixed for the machine.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    rail_origin: Vec2
    rail_angle_deg: Finite
    length: Annotated[
        float, Field(ge=MIN_LEG_MM, le=MAX_COORDINATE_MM, allow_inf_nan=False, strict=True)
    ]
    working_mode: Mode = 1


class MachineTool(BaseModel):
    """One tool of a machine's own tool table (used when a request brings no table)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    number: Annotated[int, Field(ge=1, le=99999)]
    pocket: Annotated[int, Field(ge=0, le=99999)] | None = None
    offset: Vec3 = (0.0, 0.0, 0.0)
    diameter: Annotated[float, Field(ge=0, allow_inf_nan=False, strict=True)] = 0.0


#: Longest servo period a description may give, s (LinuxCNC runs at 0.1–1 ms; 0.1 s
#: is already no controller).
MAX_SERVO_PERIOD_S = 0.1


#: A G64 tolerance, mm.
Tolerance = Annotated[float, Field(ge=0, le=1e6, allow_inf_nan=False)]


class Dynamics(BaseModel):
    """What LinuxCNC's motion controller limits, as its INI file gives it (mm, s).

    ``max_linear_velocity``, ``max_linear_acceleration``: ``[TRAJ]`` (mm/s, mm/s²);
    ``axis_max_velocity``, ``axis_max_acceleration``: ``[AXIS_X/Y/Z]`` (X, Y, Z);
    ``joint_max_velocity``, ``joint_max_acceleration``: ``[JOINT_0/1/2]`` (ρ_1, ρ_2, ρ_3);
    ``servo_period_s``: ``[EMCMOT]SERVO_PERIOD`` in seconds; the ``arc_blend_*`` fields
    are ``[TRAJ]ARC_BLEND_*`` (read and reported; see docs/timing.md for what the
    planner model does with them). In world mode LinuxCNC's planner obeys the TRAJ and
    AXIS limits only; the JOINT limits are what pkmcheck checks the joints against.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    max_linear_velocity: Positive
    max_linear_acceleration: Positive
    axis_max_velocity: tuple[Positive, Positive, Positive]
    axis_max_acceleration: tuple[Positive, Positive, Positive]
    joint_max_velocity: tuple[Positive, Positive, Positive]
    joint_max_acceleration: tuple[Positive, Positive, Positive]
    servo_period_s: Annotated[
        float, Field(gt=0, le=MAX_SERVO_PERIOD_S, allow_inf_nan=False, strict=True)
    ] = 0.001
    # LinuxCNC 2.9's defaults when the INI does not set them (milltask's INI reading)
    arc_blend_enable: bool = True
    arc_blend_fallback_enable: bool = False
    arc_blend_optimization_depth: Annotated[int, Field(ge=0, le=100_000)] = 50
    arc_blend_gap_cycles: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = 4.0
    arc_blend_ramp_freq: Annotated[float, Field(ge=0, le=1e6, allow_inf_nan=False)] = 100.0
    #: ``[DISPLAY]MAX_FEED_OVERRIDE``: the planner sizes blend arcs for the fastest feed
    #: the operator may dial (the generated configuration's 1.2; LinuxCNC reads 1 if
    #: the INI has none)
    max_feed_override: Annotated[float, Field(gt=0, le=100, allow_inf_nan=False)] = 1.2
    #: ``[TASK]CYCLE_TIME``, s: the task runs a dwell, and waits for the motion before
    #: it to stop, in steps of it
    task_cycle_s: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)] = 0.010
    #: ``[RS274NGC]RS274NGC_STARTUP_CODE``'s path control mode, ``(mode, P mm, Q mm)``
    #: as in ``Motions.path_modes`` (1 G61.1, 2 G61, 3 G64): what a program runs in
    #: before its own G61/G64. The default is the generated configuration's start-up
    #: code, G64 P0.001 Q0.001 (``pkmcheck.linuxcnc.config.BLEND_TOLERANCE_MM``);
    #: ``None``: the controller's own start-up mode, G64 P0.001 in
    startup_path: tuple[Literal[1, 2, 3], Tolerance, Tolerance] | None = (3, 0.001, 0.001)


class MachineDescription(BaseModel):
    """A whole machine: mechanism geometry, modes, limits, speeds and offsets."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: Annotated[str, Field(min_length=1, max_length=200)]
    #: a registered morphology (:mod:`pkmcheck.kinematics.morphologies`): ``prr2`` or ``ppp``
    morphology: Annotated[str, Field(min_length=1, max_length=64)] = "prr2"
    legs: tuple[Leg, ...] = ()
    assembly_mode: Mode = 1
    lambda_bounds: tuple[Positive, Positive] = (1.0 / 3.0, 3.0)
    joint_limits: tuple[tuple[Finite, Finite], tuple[Finite, Finite]] | None = None
    z_travel: tuple[Finite, Finite] = (-150.0, 150.0)
    carrier: Literal["table", "tool"] = "table"
    table_origin: Vec2 | None = None
    max_joint_speed: tuple[Positive, Positive, Positive] = (30000.0, 30000.0, 15000.0)
    rapid_rate: Positive = 15000.0
    work_offsets: dict[str, Vec3] = Field(default_factory=lambda: {"G54": (0.0, 0.0, 0.0)})
    stored_positions: dict[str, Vec3] = Field(
        default_factory=lambda: {"G28": (0.0, 0.0, 0.0), "G30": (0.0, 0.0, 0.0)}
    )
    initial_position: Vec3 = (0.0, 0.0, 0.0)
    #: tool lengths (``offset``, mm) and diameters of the machine's own tool table
    tools: tuple[MachineTool, ...] = ()
    #: what LinuxCNC's planner limits (``None``: the defaults of
    #: :func:`pkmcheck.dynamics.default_dynamics`, which the generated configuration
    #: writes); left out of the JSON when not given
    dynamics: Dynamics | None = Field(default=None, exclude_if=lambda v: v is None)

    @field_validator("morphology")
    @classmethod
    def _registered(cls, value: str) -> str:
        morphology(value)  # raises, naming the registered ones
        return value

    @field_validator("lambda_bounds")
    @classmethod
    def _lambda_interval(cls, value: tuple[float, float]) -> tuple[float, float]:
        lo, hi = _check_interval(value, "lambda_bounds")
        if hi < lo * (1.0 + MIN_LAMBDA_ROOM):
            raise ValueError(
                f"lambda_bounds must leave room for a zone: high >= {1 + MIN_LAMBDA_ROOM:g} "
                f"x low, got [{lo}, {hi}]"
            )
        return value

    @field_validator("z_travel")
    @classmethod
    def _z_interval(cls, value: tuple[float, float]) -> tuple[float, float]:
        return _check_interval(value, "z_travel")

    @field_validator("joint_limits")
    @classmethod
    def _joint_intervals(
        cls, value: tuple[tuple[float, float], tuple[float, float]] | None
    ) -> tuple[tuple[float, float], tuple[float, float]] | None:
        if value is not None:
            _check_interval(value[0], "joint_limits[0] (rho1)")
            _check_interval(value[1], "joint_limits[1] (rho2)")
        return value

    @field_validator("work_offsets")
    @classmethod
    def _known_offsets(cls, value: dict[str, tuple[float, float, float]]) -> dict[str, Any]:
        unknown = sorted(set(value) - set(WORK_OFFSET_NAMES))
        if unknown:
            raise ValueError(
                f"unknown work offset {unknown[0]!r}; expected names among "
                + ", ".join(WORK_OFFSET_NAMES)
            )
        return value

    @field_validator("stored_positions")
    @classmethod
    def _known_positions(cls, value: dict[str, tuple[float, float, float]]) -> dict[str, Any]:
        unknown = sorted(set(value) - {"G28", "G30"})
        if unknown:
            raise ValueError(f"unknown stored position {unknown[0]!r}; expected G28 or G30")
        return value

    @model_validator(mode="after")
    def _morphology_consistent(self) -> MachineDescription:
        entry = morphology(self.morphology)
        name = self.morphology
        if entry.legs and len(self.legs) != entry.legs:
            raise ValueError(
                f"a {name!r} machine needs exactly {entry.legs} legs, got {len(self.legs)}"
            )
        if not entry.legs and self.legs:
            raise ValueError(f"a {name!r} machine has no legs; give 'legs': []")
        if entry.explicit_limits and self.joint_limits is None:
            raise ValueError(f"a {name!r} machine needs explicit 'joint_limits'")
        return self

    def offset(self, name: str) -> tuple[float, float, float]:
        """Work offset ``name`` (``"G54"``...), zero when the description does not set it."""
        return self.work_offsets.get(name, (0.0, 0.0, 0.0))

    def stored_position(self, name: str) -> tuple[float, float, float]:
        """Stored position ``"G28"`` or ``"G30"``, zero when not set."""
        return self.stored_positions.get(name, (0.0, 0.0, 0.0))


def machine_from_mapping(data: object, *, name: str = "") -> MachineDescription:
    """Build and check a machine description from already-parsed JSON or TOML data
    (``name``: where it came from, for messages).

    Raises
    ------
    MachineError
        Naming the first offending field and what was expected there.
    """
    if not isinstance(data, Mapping):
        raise MachineError(
            "", "a machine description must be a JSON object / TOML table", source=name
        )
    try:
        return MachineDescription.model_validate(dict(data))
    except ValidationError as exc:
        raise from_validation_error(
            exc,
            machine_source=name,
            unknown_field="unknown field (a machine description has the fields of the presets;"
            " see docs/design.md, Machine description)",
        ) from None


def preset(name: str) -> MachineDescription:
    """One of the built-in machines, ``isotropic``, ``biglide`` or ``ppp``.

    Raises
    ------
    MachineError
        If ``name`` is not a preset.
    """
    if name not in PRESET_NAMES:
        raise MachineError(
            "",
            f"unknown machine {name!r}; expected one of {', '.join(PRESET_NAMES)} or a file",
            source=name,
        )
    text = (PRESETS_DIR / f"{name}.json").read_text(encoding="utf-8")
    return machine_from_mapping(json.loads(text), name=name)


def _toml(text: str, name: str) -> object:
    """The data of TOML text (tomllib is loaded by the first TOML file: presets are JSON)."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MachineError("", f"not valid TOML: {exc}", source=name) from None


def parse_machine_text(
    text: str, *, fmt: Literal["json", "toml"], name: str
) -> MachineDescription:
    """Parse a machine description from JSON or TOML text.

    Raises
    ------
    MachineError
        For text that is not valid JSON/TOML (with its position) or a bad field.
    """
    data: object
    try:
        if fmt == "json":
            data = json.loads(text)
        else:
            data = _toml(text, name)
    except json.JSONDecodeError as exc:
        raise MachineError(
            "", f"not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}", source=name
        ) from None
    except RecursionError:
        message = "not a machine description: nested too deeply"
        raise MachineError("", message, source=name) from None
    return machine_from_mapping(data, name=name)


def load_machine(spec: str | Path) -> MachineDescription:
    """A preset by name, or a ``.json`` / ``.toml`` machine file by path.

    Raises
    ------
    MachineError
        Unknown preset, unreadable file, bad syntax or a bad field.
    """
    text_spec = str(spec)
    if isinstance(spec, str) and spec in PRESET_NAMES:
        return preset(spec)
    path = Path(spec)
    if not path.exists():
        if isinstance(spec, str) and "/" not in spec and "." not in spec:
            return preset(spec)  # raises the "unknown machine" error
        raise MachineError("", "no such machine file", source=text_spec)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MachineError("", f"cannot read the machine file: {exc}", source=text_spec) from None
    fmt: Literal["json", "toml"] = "toml" if path.suffix.lower() == ".toml" else "json"
    return parse_machine_text(text, fmt=fmt, name=text_spec)

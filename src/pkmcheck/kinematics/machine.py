"""The machine description: one pydantic model shared by the CLI and the service
(docs/design.md, Machine description).

Lengths are mm, speeds mm/min, angles degrees. Positions (work offsets, stored positions,
the initial position) are machine coordinates. A description is loaded from a preset
name, a JSON or TOML file, or a mapping; every problem becomes a
:class:`~pkmcheck.errors.MachineError` naming the field.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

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
#: Shortest rail direction a spatial leg may give before it is normalised (a zero vector
#: has no direction; anything above this is rescaled to unit length).
MIN_DIRECTION_NORM = 1e-9
#: Least sine of the angle between two spatial rails: rails closer to parallel leave the
#: three-sphere intersection ill-conditioned (the Orthoglide's rails are orthogonal).
MIN_RAIL_SINE = 1e-3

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
    """One leg: a rail, its slider, a leg of fixed length to the moving point.

    A planar leg (``prr2``) gives a 2-D ``rail_origin`` and ``rail_angle_deg``; a spatial
    one (``orthoglide``) a 3-D ``rail_origin`` and ``rail_direction``.

    Attributes
    ----------
    rail_origin
        ``O_i``: origin of the rail in the base frame, mm (the paper's points A and B);
        ``(x, y)`` for a planar leg, ``(x, y, z)`` for a spatial one.
    rail_angle_deg
        ``alpha_i``: direction of a planar leg's rail from the base x axis, degrees.
    rail_direction
        ``u_i``: direction of a spatial leg's rail, 3-D (normalised when read; a zero
        vector is refused).
    length
        ``L_i``: leg length from the slider ``C_i`` to the point ``P``, mm.
    working_mode
        ``sigma_i = sign(u_i . v_i)``: which of the two inverse-kinematic branches the
        leg is built in; fixed for the machine.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    rail_origin: tuple[Finite, ...]
    # optional, and left out of the JSON when not given: a planar leg's dump (and so the
    # geometry keys of the shipped zones) is what it was before spatial legs existed
    rail_angle_deg: Finite | None = Field(default=None, exclude_if=lambda v: v is None)
    rail_direction: Vec3 | None = Field(default=None, exclude_if=lambda v: v is None)
    length: Annotated[
        float, Field(ge=MIN_LEG_MM, le=MAX_COORDINATE_MM, allow_inf_nan=False, strict=True)
    ]
    working_mode: Mode = 1

    @field_validator("rail_origin")
    @classmethod
    def _origin_size(cls, value: tuple[float, ...]) -> tuple[float, ...]:
        if len(value) not in (2, 3):
            raise ValueError(
                f"rail_origin must be [x, y] (a planar leg) or [x, y, z] (a spatial leg), "
                f"got {len(value)} numbers"
            )
        return value

    @field_validator("rail_direction")
    @classmethod
    def _unit_direction(cls, value: Vec3 | None) -> Vec3 | None:
        if value is None:
            return None
        norm = math.sqrt(sum(c * c for c in value))
        if not norm > MIN_DIRECTION_NORM:
            raise ValueError(
                f"rail_direction must be a non-zero vector [ux, uy, uz], got {list(value)}"
            )
        return (value[0] / norm, value[1] / norm, value[2] / norm)

    @property
    def angle_deg(self) -> float:
        """``rail_angle_deg`` of a planar leg (the description requires it there)."""
        if self.rail_angle_deg is None:
            raise ValueError("a spatial leg has no rail_angle_deg")
        return self.rail_angle_deg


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
    #: a registered morphology (:mod:`pkmcheck.kinematics.morphologies`): ``prr2``,
    #: ``ppp`` or ``orthoglide``
    morphology: Annotated[str, Field(min_length=1, max_length=64)] = "prr2"
    legs: tuple[Leg, ...] = ()
    assembly_mode: Mode = 1
    lambda_bounds: tuple[Positive, Positive] = (1.0 / 3.0, 3.0)
    #: ``[[lo, hi]]`` of ρ_1, ρ_2 (planar) or ρ_1, ρ_2, ρ_3 (spatial), or ``None``
    joint_limits: tuple[tuple[Finite, Finite], ...] | None = None
    z_travel: tuple[Finite, Finite] = (-150.0, 150.0)
    carrier: Literal["table", "tool"] = "table"
    #: ``T``: (x, y) for a planar machine, (x, y, z) for a spatial one, or ``None``
    table_origin: tuple[Finite, ...] | None = None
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

    @model_validator(mode="before")
    @classmethod
    def _spatial_carrier(cls, data: Any) -> Any:
        # A spatial mechanism (the Orthoglide) moves the tool: that is its default carrier.
        if isinstance(data, dict) and "carrier" not in data:
            name = data.get("morphology")
            try:
                spatial = isinstance(name, str) and morphology(name).spatial
            except ValueError:
                spatial = False  # the field's own validator names the morphology
            if spatial:
                return {**data, "carrier": "tool"}
        return data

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
        cls, value: tuple[tuple[float, float], ...] | None
    ) -> tuple[tuple[float, float], ...] | None:
        if value is not None:
            for i, pair in enumerate(value):
                _check_interval(pair, f"joint_limits[{i}] (rho{i + 1})")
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
        _check_legs(self, entry.spatial)
        return self

    def offset(self, name: str) -> tuple[float, float, float]:
        """Work offset ``name`` (``"G54"``...), zero when the description does not set it."""
        return self.work_offsets.get(name, (0.0, 0.0, 0.0))

    def stored_position(self, name: str) -> tuple[float, float, float]:
        """Stored position ``"G28"`` or ``"G30"``, zero when not set."""
        return self.stored_positions.get(name, (0.0, 0.0, 0.0))


def _field_error(loc: tuple[str | int, ...], message: str, value: object) -> ValidationError:
    """A validation error at ``loc`` (a model validator's check of one field: pydantic
    keeps the location, so the error names the field, not the whole description)."""
    return ValidationError.from_exception_data(
        "MachineDescription",
        [
            InitErrorDetails(
                type=PydanticCustomError("value_error", message), loc=loc, input=value
            )
        ],
    )


def _check_joint_count(machine: MachineDescription, joints: int) -> None:
    """``joint_limits`` and ``table_origin`` sized for ``joints`` joints (2 or 3)."""
    limits = machine.joint_limits
    if limits is not None and len(limits) != joints:
        raise _field_error(
            ("joint_limits",),
            f"a {machine.morphology!r} machine has {joints} joints: give {joints} "
            f"[low, high] pairs, got {len(limits)}",
            limits,
        )
    origin = machine.table_origin
    if origin is not None and len(origin) != joints:
        what = "[x, y]" if joints == 2 else "[x, y, z]"
        raise _field_error(
            ("table_origin",),
            f"a {machine.morphology!r} machine's table_origin is {what}, got "
            f"{len(origin)} numbers",
            origin,
        )


def _check_legs(machine: MachineDescription, spatial: bool) -> None:
    """The legs of a planar machine (2-D origins and rail angles) or of a spatial one
    (3-D origins and directions, rails pairwise not parallel), and the joint count of its
    limits and origin."""
    dims, shape = (3, "[x, y, z]") if spatial else (2, "[x, y]")
    # the direction a leg of this kind gives, and the other kind's
    given, other = ("rail_direction", "rail_angle_deg") if spatial else (
        "rail_angle_deg", "rail_direction"
    )
    name = machine.morphology
    for i, leg in enumerate(machine.legs):
        if len(leg.rail_origin) != dims:
            raise _field_error(
                ("legs", i, "rail_origin"),
                f"a {name!r} leg's rail_origin is {shape}, got {len(leg.rail_origin)} numbers",
                leg.rail_origin,
            )
        wrong = getattr(leg, other)
        if wrong is not None:
            kind = "spatial" if spatial else "planar"
            raise _field_error(
                ("legs", i, other), f"a {name!r} leg is {kind}: give {given}, not {other}", wrong
            )
        if getattr(leg, given) is None:
            raise _field_error(("legs", i, given), "this field is required", None)
    if spatial:
        _check_independent_rails(machine)
    _check_joint_count(machine, dims)


def _check_independent_rails(machine: MachineDescription) -> None:
    """No two rails of a spatial machine parallel (the sine of their angle at least
    :data:`MIN_RAIL_SINE`)."""
    dirs = [leg.rail_direction for leg in machine.legs if leg.rail_direction is not None]
    for i in range(len(dirs)):
        for j in range(i):
            a, b = dirs[i], dirs[j]
            cross = (
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            )
            if math.sqrt(sum(c * c for c in cross)) < MIN_RAIL_SINE:
                raise _field_error(
                    ("legs", i, "rail_direction"),
                    f"rail {i + 1} is parallel to rail {j + 1}: the rails of a "
                    f"{machine.morphology!r} machine must point in independent directions",
                    list(a),
                )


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

"""The request and response bodies of the HTTP API (pydantic), as OpenAPI documents them.

The validation report itself is :class:`pkmcheck.report.Report`, shared with the CLI;
the machine description is :class:`pkmcheck.kinematics.MachineDescription`. Lengths are
mm, in the mechanism's base frame for the kinematics endpoints (as ``pkmcheck zone``).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from pkmcheck.errors import OptionError
from pkmcheck.formats import PlotFormat, TrajectoryFormat, format_named
from pkmcheck.kinematics import MachineDescription
from pkmcheck.kinematics.machine import Vec3
from pkmcheck.pipeline import MAX_TOLERANCE_MM, MIN_TOLERANCE_MM

__all__ = [
    "BatchAccepted",
    "BatchForm",
    "BatchProgram",
    "BatchRequest",
    "BatchResult",
    "BatchStatus",
    "FitForm",
    "FitRequest",
    "ForwardRequest",
    "ForwardResponse",
    "Health",
    "InverseRequest",
    "InverseResponse",
    "MachineDetail",
    "MachineList",
    "MachineSummary",
    "OutputFormat",
    "PlotFormat",
    "Readiness",
    "TrajectoryFormat",
    "ValidateForm",
    "ValidateRequest",
]

#: A number in JSON (an integer or a decimal), finite: strict, so that ``true`` or ``"1"``
#: is an error naming the field rather than a coordinate of 1 mm (pydantic's lax mode
#: takes both).
Finite = Annotated[float, Field(allow_inf_nan=False, strict=True)]
Vec2 = tuple[Finite, Finite]
# Vec3 (offsets, initial positions) is the machine description's own bounded point
# (±1,000,000 mm): an offset or a position becomes part of the machine the report
# describes.
#: The names of :data:`pkmcheck.formats.FORMATS`, as one literal (a union of the two
#: would make pydantic name the field ``format.literal['json','csv','gcode']``).
OutputFormat = Literal[TrajectoryFormat, PlotFormat]

MachineField = Annotated[
    str | dict[str, Any],
    Field(
        description=(
            "a machine name (GET /v1/machines lists them) or a whole machine description "
            "(the schema MachineDescription)"
        ),
    ),
]


class _Request(BaseModel):
    # Unknown fields are refused: a misspelt option must not be silently ignored.
    model_config = ConfigDict(extra="forbid")


class ValidateRequest(_Request):
    """The JSON body of ``POST /v1/validate``, ``/v1/trajectory`` and ``/v1/plot``."""

    program: str = Field(description="the G-code program (LinuxCNC RS274/NGC)")
    machine: MachineField = "isotropic"
    offset: Vec3 | None = Field(
        default=None,
        description="where the part zero is, machine coordinates, mm: replaces G54",
    )
    initial_position: Vec3 | None = Field(
        default=None,
        description="where the machine is when the program starts, machine coordinates, mm",
    )
    tools: str | None = Field(default=None, description="a LinuxCNC tool table (lengths mm)")
    ini: str | None = Field(
        default=None,
        description="a LinuxCNC INI file's text: the program is timed under its limits and "
        "the joints' velocities and accelerations are checked (the report's timing)",
    )
    tolerance: Annotated[
        float, Field(ge=MIN_TOLERANCE_MM, lt=MAX_TOLERANCE_MM, allow_inf_nan=False, strict=True)
    ] = Field(default=0.001, description="trajectory tolerance, mm")
    trajectory: bool = Field(
        default=False, description="include the joint trajectory in the report"
    )
    format: OutputFormat | None = Field(
        default=None,
        description=(
            "the answer's format, winning over Accept: json, csv or gcode for "
            "POST /v1/trajectory, svg or png for POST /v1/plot"
        ),
    )

    @field_validator("format", mode="before")
    @classmethod
    def _known_format(cls, value: object) -> object:
        # the sentence a form's field gets: every format, by kind
        if isinstance(value, str):
            try:
                format_named(value)
            except OptionError as exc:
                raise ValueError(exc.detail) from None
        return value


class ValidateForm(BaseModel):
    """The multipart form of ``POST /v1/validate``, ``/v1/trajectory`` and ``/v1/plot``."""

    program: bytes = Field(
        description="the G-code program file",
        json_schema_extra={"format": "binary"},
    )
    machine: str = Field(
        default="isotropic",
        description="a machine name, or a machine description as JSON text",
    )
    offset: str | None = Field(default=None, description="X,Y,Z (or [X, Y, Z]), mm")
    initial_position: str | None = Field(default=None, description="X,Y,Z (or [X, Y, Z]), mm")
    tools: str | None = Field(default=None, description="a LinuxCNC tool table (text or file)")
    ini: str | None = Field(default=None, description="a LinuxCNC INI file (text or file)")
    tolerance: str | None = Field(default=None, description="trajectory tolerance, mm")
    trajectory: str | None = Field(default=None, description="true or false")
    format: str | None = Field(
        default=None, description="json, csv or gcode (trajectory); svg or png (plot)"
    )


class FitRequest(ValidateRequest):
    """The JSON body of ``POST /v1/fit``: the inputs of ``/v1/validate`` plus ``rotate``.

    ``offset`` is where the search starts from (its Z is kept); ``format``: ``svg`` or
    ``png`` for the picture of the placement instead of the JSON answer.
    """

    rotate: bool = Field(
        default=False, description="also search the rotation about Z (G10 L2 R)"
    )
    nearest: bool = Field(
        default=False,
        description="the smallest move from `offset` that makes the program valid with "
        "`margin` mm to spare, instead of the largest margin",
    )
    margin: float = Field(
        default=1.0, ge=0.0, le=1000.0,
        description="with `nearest`: the XY margin the path keeps from the limits, mm",
    )


class FitForm(ValidateForm):
    """The multipart form of ``POST /v1/fit``."""

    rotate: str | None = Field(default=None, description="true or false")
    nearest: str | None = Field(default=None, description="true or false")
    margin: str | None = Field(default=None, description="mm, default 1")


#: A point or joint vector of a planar (2) or spatial (3) machine: the machine decides
#: which (a planar machine refuses three numbers, naming the entry).
Coordinates = Annotated[list[Finite], Field(min_length=2, max_length=3)]


class InverseRequest(_Request):
    """``POST /v1/kinematics/inverse``: table points in the mechanism's base frame, mm."""

    machine: MachineField = "isotropic"
    points: list[Coordinates] = Field(
        description="table points [x, y], mm ([x, y, z] for a spatial machine)"
    )


class ForwardRequest(_Request):
    """``POST /v1/kinematics/forward``: joint values ``[ρ1, ρ2]``, mm."""

    machine: MachineField = "isotropic"
    joints: list[Coordinates] = Field(
        description="joint values [rho1, rho2], mm ([rho1, rho2, rho3] for a spatial machine)"
    )


# A list of two rather than a tuple: arrays of tuples become nested ``prefixItems``,
# which some OpenAPI tools still mishandle; the length is stated all the same (three
# for a spatial machine).
Pair = Annotated[list[float | None], Field(min_length=2, max_length=3)]


class InverseResponse(BaseModel):
    """Joints and velocity figures at each point; ``null`` where a leg cannot reach."""

    model_config = ConfigDict(populate_by_name=True)

    joints: list[Pair] = Field(description="[rho1, rho2], mm, in the machine's working modes")
    reachable: list[bool] = Field(description="both legs reach the point")
    lam: list[Pair] = Field(
        alias="lambda",
        serialization_alias="lambda",
        description="velocity amplification factors [lambda1, lambda2], lambda1 <= lambda2"
        " ([lambda1, lambda2, lambda3] for a spatial machine)",
    )
    det_a: list[float | None] = Field(
        description="det A / (L1 L2) = sin(theta2 - theta1): 0 at a parallel singularity"
        " (a spatial machine: tau det A / (L1 L2 L3), the determinant of the legs' unit"
        " vectors)"
    )


class ForwardResponse(BaseModel):
    """Table points in the machine's assembly mode; ``null`` where it cannot assemble."""

    model_config = ConfigDict(populate_by_name=True)

    points: list[Pair] = Field(description="table points [x, y], mm")
    assembled: list[bool] = Field(description="the legs' circles meet")
    lam: list[Pair] = Field(
        alias="lambda",
        serialization_alias="lambda",
        description="velocity amplification factors at the points",
    )
    det_a: list[float | None] = Field(description="det A / (L1 L2) at the points")


class MachineSummary(BaseModel):
    """One machine the service knows by name."""

    name: str
    morphology: Literal["prr2", "ppp", "orthoglide"]
    source: Literal["builtin", "file"]


class MachineList(BaseModel):
    """``GET /v1/machines``."""

    machines: list[MachineSummary]


class MachineDetail(BaseModel):
    """``GET /v1/machines/{name}``: the description and its useful zone (``pkmcheck zone``)."""

    name: str
    source: Literal["builtin", "file"]
    description: MachineDescription
    zone: dict[str, Any] = Field(description="the JSON of `pkmcheck zone --format json`")


class Health(BaseModel):
    """``GET /healthz``: the process answers, and its worker pool can recover."""

    status: Literal["ok", "failing"]
    version: str
    detail: str | None = Field(
        default=None, description="why the service is failing (absent when ok)"
    )


class Readiness(BaseModel):
    """``GET /readyz``: every worker process is up."""

    status: Literal["ready", "starting"]
    workers: int = Field(description="worker processes the pool keeps (PKMCHECK_MAX_CONCURRENT)")
    busy: int = Field(description="worker processes running a computation now")
    ready: int = Field(description="worker processes ready, idle or busy")
    starting: int = Field(
        description="worker processes starting, or waiting to start again after a failed start"
    )
    start_failures: int = Field(
        description="failed starts in a row since a worker process was last ready"
    )


class BatchProgram(_Request):
    """One program of a batch."""

    name: Annotated[str, Field(min_length=1, max_length=255)] = Field(
        description="its name: it names its lines in the report (as a file's path does)")
    text: str = Field(description="the G-code program (LinuxCNC RS274/NGC)")


class BatchRequest(_Request):
    """The JSON body of ``POST /v1/batch``: every program on every machine (at every
    offset)."""

    programs: Annotated[list[BatchProgram], Field(min_length=1, max_length=10_000)]
    # (pydantic copies a mutable default for each request)
    machines: Annotated[list[MachineField], Field(min_length=1, max_length=100)] = [
        "isotropic"]
    offsets: Annotated[list[Vec3], Field(max_length=100)] = Field(
        default_factory=list,
        description="G54 offsets, machine coordinates, mm, each replacing the machines' "
        "(none: the machines' own)",
    )


class BatchResult(BaseModel):
    """The result of one pair (the columns of ``pkmcheck batch``'s results.csv)."""

    program: str
    machine: str
    offset: Vec3 | None
    status: str = Field(description="valid, not_valid, no_motion, refused or failed")
    ok: bool
    errors: int | None = None
    warnings: int | None = None
    cycle_time_s: float | None = None
    margin_mm: float | None = None
    message: str = Field(description="a failing report's headline, or why there is none")
    report: dict[str, Any] | None = Field(
        description="the report (the schema Report), as POST /v1/validate answers it")


class BatchAccepted(BaseModel):
    """The answer of ``POST /v1/batch`` (202; its Location is the status)."""

    id: str
    status: Literal["queued", "running", "done"]
    pairs: int
    location: str


class BatchStatus(BaseModel):
    """The answer of ``GET /v1/batch/{id}``."""

    id: str
    status: Literal["queued", "running", "done"]
    pairs: int
    done: int = Field(description="pairs finished")
    progress: float = Field(description="done / pairs, from 0 to 1")
    results: list[BatchResult] | None = Field(
        description="every pair's result, programs outermost, once the batch is done")


class BatchForm(BaseModel):
    """The multipart form of ``POST /v1/batch``: each field may be repeated."""

    program: list[bytes] = Field(
        description="a G-code program file (repeated: one part per program; its file name "
        "names it)", json_schema_extra={"items": {"type": "string", "format": "binary"}},
    )
    machine: list[str] = Field(
        default_factory=lambda: ["isotropic"],
        description="a machine name, or a machine description as JSON text (repeated)",
    )
    offset: list[str] = Field(default_factory=list, description="X,Y,Z, mm (repeated)")

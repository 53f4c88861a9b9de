"""What the worker processes run: request bodies in, library calls, answer bytes out.

Everything CPU-bound happens here, in a worker process, never on the event loop: the
JSON body is parsed here (a 64 MiB program is a lot of JSON), the machine is resolved,
the program interpreted and validated, the answer serialized. A function here takes
plain picklable data and returns a :class:`Answer`; it raises only
:class:`~pkmcheck.errors.PkmcheckError` subclasses for bad input (an input problem of
the request itself becomes :class:`~pkmcheck.errors.OptionError` naming the field), which
the pool rebuilds in the server process for :mod:`pkmcheck_service.problems` to map.
"""

from __future__ import annotations

import gc
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, TypeVar, cast

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ValidationError

from pkmcheck.errors import (
    GcodeError,
    LimitError,
    MachineError,
    OptionError,
    from_validation_error,
)
from pkmcheck.formats import format_named
from pkmcheck.kinematics import (
    MachineDescription,
    kinematics_for,
    machine_from_mapping,
    parse_machine_text,
)
from pkmcheck.pipeline import (
    DEFAULT_TOLERANCE_MM,
    check_margin,
    check_program,
    check_tolerance,
    parse_vector,
)

from .schemas import (
    FitRequest,
    ForwardRequest,
    ForwardResponse,
    InverseRequest,
    InverseResponse,
    OutputFormat,
    PlotFormat,
    TrajectoryFormat,
    ValidateRequest,
)

__all__ = [
    "INLINE_MAX_LINES",
    "INLINE_MAX_MOTIONS",
    "Answer",
    "NotInline",
    "ProgramStats",
    "RawProgramInput",
    "fit_job",
    "forward_job",
    "init_inline",
    "init_worker",
    "inverse_job",
    "plot_job",
    "trajectory_job",
    "validate_job",
    "zone_json_job",
    "zone_svg_job",
]

if TYPE_CHECKING:
    from pkmcheck.pipeline import CheckedProgram

M = TypeVar("M", bound=BaseModel)

@dataclass(frozen=True)
class ProgramStats:
    """What the metrics count of one validated program."""

    ok: bool
    lines: int
    by_kind: dict[str, int]
    motions: bool = True


@dataclass(frozen=True)
class Answer:
    """A computed answer: its bytes, media type and extra headers.

    A large answer (a trajectory, a report that carries one: more than
    ``SPOOL_MIN_BYTES``) comes back as a file instead (``file``, ``size`` bytes), which
    the worker wrote in the service's spool folder: the server streams it from disk and
    deletes it, and holds none of it in memory, whether the client reads fast, slowly or
    not at all.
    """

    content: bytes
    media_type: str
    headers: dict[str, str] = field(default_factory=dict)
    stats: ProgramStats | None = None
    file: str | None = None
    size: int = 0


#: Answers larger than this are written to a spool file by the worker rather than sent
#: through its pipe and held by the server (bytes).
SPOOL_MIN_BYTES = 1 << 20


@dataclass(frozen=True)
class RawProgramInput:
    """A validation request as the server read it, before any parsing.

    ``kind == "json"``: ``body`` is the raw JSON body. ``kind == "form"``: ``program`` is
    the uploaded file's bytes and ``fields`` the other form fields as text.
    """

    kind: Literal["json", "form"]
    body: bytes = b""
    program: bytes = b""
    fields: Mapping[str, str] = field(default_factory=dict)

    @property
    def nbytes(self) -> int:
        """Bytes of the request's data (the worker pool moves small ones on its event loop)."""
        return len(self.body) + len(self.program) + sum(len(v) for v in self.fields.values())


@dataclass(frozen=True)
class _Inputs:
    program: bytes | str
    machine: MachineDescription
    offset: tuple[float, float, float] | None
    initial_position: tuple[float, float, float] | None
    tools: str | None
    tolerance: float
    trajectory: bool
    format: OutputFormat | None
    rotate: bool = False
    nearest: bool = False
    margin: float = 1.0


class NotInline(Exception):  # noqa: N818 - a signal, not an error of the request
    """A request :func:`validate_job` does not answer in the server process: a worker must."""


#: Budgets of a validation run in the server process (``inline``), where nothing stops
#: it once started: a program that expands beyond them goes to a worker process. (The
#: interpreter runs a few hundred thousand executed lines a second on its general path.)
INLINE_MAX_MOTIONS = 2_000
INLINE_MAX_LINES = 5_000


# --- the worker's machines ----------------------------------------------------------------

#: Where a worker writes its large answers (:class:`Answer` ``file``), set by
#: :func:`init_worker` (``None``: the system's temporary folder).
_spool: dict[str, str | None] = {"dir": None}
#: Machines by name, set once per worker process by :func:`init_worker`.
_machines: dict[str, MachineDescription] = {}
#: The budgets of a job (the ``PKMCHECK_*`` settings of the same names).
_limits: dict[str, int] = {
    "max_points": 1_000_000,
    "max_motions": 2_000_000,
    "max_report_motions": 50_000_000,
    "chunk_motions": 250_000,
    "max_violations": 1_000_000,
    "max_lines": 300_000,
    "max_trajectory_points": 2_000_000,
    "validation_threads": 1,
}


def limits(settings: Any) -> dict[str, int]:
    """The budgets a worker process needs, from the service's settings."""
    return {name: int(getattr(settings, name)) for name in _limits}


def _load(config: Mapping[str, Any]) -> None:
    """Read the machines and the budgets, and compute every named machine's zone once
    (presets are read from data; a machine from ``PKMCHECK_MACHINES_DIR`` is computed, a
    second or more): never in a request."""
    for name, data in config.get("machines", {}).items():
        _machines[name] = machine_from_mapping(data, name=name)
    _limits.update({k: int(v) for k, v in config.get("limits", {}).items() if k in _limits})
    _spool["dir"] = config.get("spool_dir")
    from pkmcheck.zone import useful_zone

    for machine in _machines.values():
        useful_zone(machine)


def init_worker(config: Mapping[str, Any]) -> None:
    """Initializer of a worker process: load the machines, import and warm the library.

    ``config``: ``{"machines": {name: description as JSON data}, "limits": {name: int},
    "spool_dir": folder of large answers}``.
    """
    # The first validation must not pay for the imports and the default machine's zone,
    # nor the first picture for matplotlib's start (its fonts take about a second), nor
    # the first zone of a machine that is not a preset for scipy's (a second or more).
    import scipy.ndimage
    import scipy.optimize  # noqa: F401

    _load(config)
    if "isotropic" in _machines:
        check_program("G0 X1\nM2\n", _machines["isotropic"], picture="svg")
    # What survives the warm-up (modules, schemas, zones, matplotlib's fonts) lives as
    # long as the process: frozen, the cyclic collector never walks it again. Unfrozen,
    # a busy worker ran a full collection every few hundred requests, each walking it all
    # (100-125 ms measured, paid by the request that triggered it). The warm-up's own
    # cyclic garbage is collected first, not frozen with it.
    gc.collect()
    gc.freeze()


def init_inline(config: Mapping[str, Any]) -> None:
    """Prepare the server process for :func:`validate_job` with ``inline=True`` (the
    machines, their zones and a first validation; no pictures, no fits)."""
    _load(config)
    if "isotropic" in _machines:
        check_program("G0 X1\nM2\n", _machines["isotropic"])


def _machine(spec: str | Mapping[str, Any], field_name: str = "machine") -> MachineDescription:
    if isinstance(spec, str):
        text = spec.strip()
        if text.startswith("{"):  # a description sent as JSON text (multipart forms)
            return parse_machine_text(text, fmt="json", name=field_name)
        if text in _machines:
            return _machines[text]
        known = ", ".join(sorted(_machines))
        raise MachineError("", f"unknown machine {text!r}; expected one of {known}")
    return machine_from_mapping(spec, name=field_name)


def _parse(model: type[M], body: bytes) -> M:
    """Validate a JSON body; a problem becomes an :class:`OptionError` naming the field."""
    try:
        return model.model_validate_json(body)
    except ValidationError as exc:
        raise from_validation_error(exc, whole="body") from None


def _form_vector(fields: Mapping[str, str], name: str) -> tuple[float, float, float] | None:
    text = fields.get(name)
    if text is None or not text.strip():
        return None
    return parse_vector(text.strip().removeprefix("[").removesuffix("]"), name)


def _form_tolerance(fields: Mapping[str, str], name: str) -> float:
    text = fields.get(name)
    if text is None or not text.strip():
        return DEFAULT_TOLERANCE_MM
    return check_tolerance(text, name)


def _form_bool(fields: Mapping[str, str], name: str) -> bool:
    text = (fields.get(name) or "false").strip().lower()
    if text in ("1", "true", "yes", "on"):
        return True
    if text in ("", "0", "false", "no", "off"):
        return False
    raise OptionError(name, f"expected true or false, got {fields[name]!r}")


_FORM_FIELDS = (
    "machine",
    "offset",
    "initial_position",
    "tools",
    "tolerance",
    "trajectory",
    "format",
)


def _inputs(raw: RawProgramInput, *, fit: bool = False) -> _Inputs:
    if raw.kind == "json":
        req = _parse(FitRequest if fit else ValidateRequest, raw.body)
        return _Inputs(
            program=req.program,
            machine=_machine(req.machine),
            offset=req.offset,
            initial_position=req.initial_position,
            tools=req.tools,
            tolerance=req.tolerance,
            trajectory=req.trajectory,
            format=req.format,
            rotate=isinstance(req, FitRequest) and req.rotate,
            nearest=isinstance(req, FitRequest) and req.nearest,
            margin=req.margin if isinstance(req, FitRequest) else 1.0,
        )
    f = raw.fields
    unknown = sorted(set(f) - set(_FORM_FIELDS)
                     - ({"rotate", "nearest", "margin"} if fit else set()))
    if unknown:
        raise OptionError(unknown[0], "unknown field")
    fmt_text = (f.get("format") or "").strip()
    fmt = cast(OutputFormat, format_named(fmt_text).name) if fmt_text else None
    return _Inputs(
        program=raw.program,
        machine=_machine(f.get("machine") or "isotropic"),
        offset=_form_vector(f, "offset"),
        initial_position=_form_vector(f, "initial_position"),
        tools=f.get("tools") or None,
        tolerance=_form_tolerance(f, "tolerance"),
        trajectory=_form_bool(f, "trajectory"),
        format=fmt,
        rotate=_form_bool(f, "rotate"),
        nearest=_form_bool(f, "nearest"),
        margin=check_margin((f.get("margin") or "1").strip(), "margin"),
    )


def _line_count(program: bytes | str) -> int:
    """Lines of the program's own text (the budget of executed lines comes on top)."""
    newline: Any = b"\n" if isinstance(program, bytes) else "\n"
    return program.count(newline) + (0 if program.endswith(newline) else 1)


def _budgets(inputs: _Inputs, *, inline: bool = False, streamed: bool = False
             ) -> tuple[int, int]:
    """``max_motions`` and ``max_lines`` of a job: the service's budgets (``PKMCHECK_MAX_
    MOTIONS``, or ``PKMCHECK_MAX_REPORT_MOTIONS`` for a report validated in chunks
    (``streamed``); ``PKMCHECK_MAX_LINES`` beyond the program's own lines), or the
    smaller ones of the server process (``inline``). Every route that interprets uses
    them."""
    max_motions = _limits["max_report_motions" if streamed else "max_motions"]
    max_lines = _line_count(inputs.program) + _limits["max_lines"]
    if inline:
        max_motions = min(max_motions, INLINE_MAX_MOTIONS)
        max_lines = INLINE_MAX_LINES
    return max_motions, max_lines


def _bound_settings(*, streamed: bool = False) -> dict[str, str]:
    """What sets each bound of :func:`_budgets`, as the refusal names it."""
    return {
        "max_motions": "PKMCHECK_MAX_REPORT_MOTIONS" if streamed else "PKMCHECK_MAX_MOTIONS",
        "max_violations": "PKMCHECK_MAX_VIOLATIONS",
        "max_lines": f"PKMCHECK_MAX_LINES = {_limits['max_lines']:,} lines beyond the "
        "program's own",
    }


def _check(
    inputs: _Inputs,
    *,
    report_trajectory: bool = False,
    trajectory: bool = False,
    picture: str | None = None,
    inline: bool = False,
    partial: bool = False,
) -> CheckedProgram:
    """Interpret and validate (and draw) with :func:`pkmcheck.pipeline.check_program`,
    within the worker's budgets (``inline``: the smaller ones of the server process)."""
    from pkmcheck.gcode import parse_tool_table

    # a report without its trajectory is validated in chunks: memory does not bound it
    streamed = not (report_trajectory or trajectory or picture or inline)
    max_motions, max_lines = _budgets(inputs, inline=inline, streamed=streamed)
    try:
        return check_program(
            inputs.program,
            inputs.machine,
            name="program",
            tools=parse_tool_table(inputs.tools, name="tools") if inputs.tools else None,
            offset=inputs.offset,
            initial_position=inputs.initial_position,
            max_motions=max_motions,
            max_lines=max_lines,
            max_trajectory_points=_limits["max_trajectory_points"],
            workers=1 if inline else _limits["validation_threads"],
            bound_settings=_bound_settings(streamed=streamed),
            tolerance=inputs.tolerance,
            report_trajectory=report_trajectory,
            trajectory=trajectory,
            picture=picture,
            partial=partial,
            chunk=_limits["chunk_motions"] if streamed else None,
            max_violations=_limits["max_violations"],
        )
    except LimitError as exc:
        if exc.setting == "PKMCHECK_MAX_VIOLATIONS":
            raise
        # Say which setting holds the limit here.
        setting = "PKMCHECK_MAX_TRAJECTORY_POINTS"
        raise LimitError(
            exc.option, f"{exc.detail} ({setting})", limit=exc.limit, setting=setting
        ) from None


def _spooled(pieces: Iterable[bytes], media_type: str, headers: dict[str, str],
             stats: ProgramStats | None) -> Answer:
    """An answer written piece by piece to a new file of the spool folder."""
    fd, path = tempfile.mkstemp(prefix="answer-", dir=_spool["dir"])
    size = 0
    try:
        with os.fdopen(fd, "wb") as out:
            for piece in pieces:
                out.write(piece)
                size += len(piece)
    except BaseException:
        os.unlink(path)
        raise
    return Answer(b"", media_type, headers, stats, file=path, size=size)


def _answer(content: bytes, media_type: str, headers: dict[str, str] | None = None,
            stats: ProgramStats | None = None) -> Answer:
    """An answer of ``content``, spooled to a file when it is large."""
    if len(content) > SPOOL_MIN_BYTES:
        return _spooled((content,), media_type, headers or {}, stats)
    return Answer(content, media_type, headers or {}, stats)


def _stats(report: Any) -> ProgramStats:
    return ProgramStats(
        ok=bool(report.ok),
        lines=int(report.program.lines),
        by_kind=dict(report.summary.by_kind),
        motions=report.verdict != "no_motion",
    )


def _verdict_headers(report: Any) -> dict[str, str]:
    return {
        "X-Pkmcheck-Ok": "true" if report.ok else "false",
        "X-Pkmcheck-Errors": str(report.summary.errors),
        "X-Pkmcheck-Warnings": str(report.summary.warnings),
    }


def validate_job(raw: RawProgramInput, *, inline: bool = False) -> Answer:
    """``POST /v1/validate``: the report as JSON (``ok`` says whether the program is valid).

    ``inline``: run in the server process (in a thread beside its event loop), within
    ``INLINE_MAX_MOTIONS`` and ``INLINE_MAX_LINES``; a request it should not answer there
    (a trajectory, a machine that is not named, a program beyond those budgets or with
    no motion that can be checked) raises :class:`NotInline` for a worker process to
    answer it in full. A program with refused lines gets its report (``refused``,
    ``ok`` false) when a motion of it could be checked; the other routes refuse it whole.
    """
    inputs = _inputs(raw)
    if inputs.format not in (None, "json"):
        # the report is JSON only: another format here is a request for another endpoint
        raise OptionError(
            "format",
            f"expected json (or no format) for a report, got {inputs.format!r}: "
            "POST /v1/trajectory answers csv or gcode, POST /v1/plot svg or png",
        )
    if inline and (
        inputs.trajectory or not any(inputs.machine is m for m in _machines.values())
    ):
        # A trajectory grows with the tolerance; a machine sent whole has its zone to
        # compute (a second or more): worker processes' work.
        raise NotInline()
    try:
        # a program with refused lines still gets its report (200, ok false, the lines in
        # ``refused``) when a motion of it could be checked; else it is a 422 problem
        report = _check(inputs, report_trajectory=inputs.trajectory, inline=inline,
                        partial=True).report
    except GcodeError:
        if inline:
            # Past the inline budgets, or a real error: the worker's run, with the
            # service's own budgets, gives the answer either way.
            raise NotInline() from None
        raise
    return _answer(report.to_json().encode(), "application/json", _verdict_headers(report),
                   _stats(report))


def trajectory_job(raw: RawProgramInput, accepted: Sequence[TrajectoryFormat]) -> Answer:
    """``POST /v1/trajectory``: the joint trajectory as JSON, CSV or joint-space G-code.

    The format is the body's ``format`` field if set, else the first of ``accepted`` (from
    the Accept header), else JSON.
    """
    inputs = _inputs(raw)
    fmt = format_named(inputs.format or (accepted[0] if accepted else "json"), "trajectory")
    checked = _check(inputs, trajectory=True)
    report = checked.report
    from pkmcheck.formats import export_pieces

    assert checked.trajectory is not None  # asked for
    # Written as it is made, a few thousand rows at a time: never whole in memory.
    pieces = (piece.encode() for piece in export_pieces(checked.trajectory, fmt.name))
    return _spooled(pieces, fmt.media_type, _verdict_headers(report), _stats(report))


def plot_job(raw: RawProgramInput, accepted: Sequence[PlotFormat]) -> Answer:
    """``POST /v1/plot``: the validation picture (``pkmcheck validate --plot``) as SVG or
    PNG, chosen by the ``format`` field, else the Accept header, else SVG."""
    inputs = _inputs(raw)
    fmt = format_named(inputs.format or (accepted[0] if accepted else "svg"), "plot")
    checked = _check(inputs, picture=fmt.name)
    assert checked.picture is not None
    # No stats: the page asks for the report and the picture of the same program, and
    # the metrics count validated programs once (from /v1/validate and /v1/trajectory).
    return _answer(
        content=checked.picture,
        media_type=fmt.media_type,
        headers=_verdict_headers(checked.report),
    )


def fit_job(raw: RawProgramInput) -> Answer:
    """``POST /v1/fit``: the placement search (``pkmcheck fit``) as JSON, or with
    ``format`` ``svg``/``png`` its picture."""
    from pkmcheck.fit import fit_placement
    from pkmcheck.gcode import parse_tool_table
    from pkmcheck.pipeline import machine_for_request

    inputs = _inputs(raw, fit=True)
    fmt = format_named(inputs.format, "plot") if inputs.format not in (None, "json") else None
    machine = machine_for_request(inputs.machine, initial_position=inputs.initial_position)
    max_motions, max_lines = _budgets(inputs)
    placement = fit_placement(
        inputs.program,
        machine,
        parse_tool_table(inputs.tools, name="tools") if inputs.tools else None,
        name="program",
        offset=inputs.offset,
        rotate=inputs.rotate,
        nearest=inputs.nearest,
        margin_wanted=inputs.margin,
        max_motions=max_motions,
        max_lines=max_lines,
        bound_settings=_bound_settings(),
    )
    result = placement.result
    headers = {"X-Pkmcheck-Fits": "true" if result.fits else "false"}
    if fmt is not None:
        from pkmcheck.formats import render_figure
        from pkmcheck.plot.placement import placement_figure

        image = render_figure(placement_figure(placement), fmt.name)
        return _answer(content=image, media_type=fmt.media_type, headers=headers)
    return _answer(content=result.to_json().encode(), media_type="application/json",
                  headers=headers)


def _nullable(values: npt.NDArray[np.float64]) -> list[Any]:
    """Nested lists with ``None`` where a value is not finite (JSON has no NaN)."""
    out = values.astype(object)
    out[~np.isfinite(values)] = None
    result: list[Any] = out.tolist()
    return result


def _check_count(n: int, field_name: str) -> None:
    if n > _limits["max_points"]:
        raise OptionError(
            field_name,
            f"at most {_limits['max_points']} per request (PKMCHECK_MAX_POINTS), got {n}",
        )


def inverse_job(body: bytes) -> Answer:
    """``POST /v1/kinematics/inverse``."""
    req = _parse(InverseRequest, body)
    _check_count(len(req.points), "points")
    kin = kinematics_for(_machine(req.machine))
    points = np.asarray(req.points, dtype=np.float64).reshape(-1, 2)
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN where out of reach: expected
        post = kin.postures(points)
    reach = post.reachable
    lam = np.where(reach[:, None], post.amplification_factors, np.nan)
    det = np.where(reach, post.normalized_det_a, np.nan)
    res = InverseResponse(
        joints=_nullable(np.where(reach[:, None], post.joints, np.nan)),
        reachable=reach.tolist(),
        lam=_nullable(lam),
        det_a=_nullable(det),
    )
    return _answer(res.model_dump_json(by_alias=True).encode(), "application/json")


def forward_job(body: bytes) -> Answer:
    """``POST /v1/kinematics/forward``."""
    req = _parse(ForwardRequest, body)
    _check_count(len(req.joints), "joints")
    kin = kinematics_for(_machine(req.machine))
    joints = np.asarray(req.joints, dtype=np.float64).reshape(-1, 2)
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN where it cannot assemble
        points, assembled = kin.forward_kinematics(joints)
        safe = np.where(assembled[:, None], points, 0.0)  # postures() wants finite points
        post = kin.postures(safe)
    ok = assembled & post.reachable
    res = ForwardResponse(
        points=_nullable(np.where(assembled[:, None], points, np.nan)),
        assembled=assembled.tolist(),
        lam=_nullable(np.where(ok[:, None], post.amplification_factors, np.nan)),
        det_a=_nullable(np.where(ok, post.normalized_det_a, np.nan)),
    )
    return _answer(res.model_dump_json(by_alias=True).encode(), "application/json")


def zone_json_job(name: str) -> dict[str, Any]:
    """The zone JSON of a known machine (``pkmcheck zone --format json``)."""
    from pkmcheck.zone import useful_zone

    return useful_zone(_machine(name)).to_json_dict()


def zone_svg_job(name: str) -> bytes:
    """The zone plot of a known machine, SVG."""
    from pkmcheck.formats import render_figure
    from pkmcheck.plot.zone import zone_figure

    return render_figure(zone_figure(_machine(name)), "svg")

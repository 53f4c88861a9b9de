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
from typing import TYPE_CHECKING, Any, Literal, TypeVar

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ValidationError

from pkmcheck.errors import (
    BudgetError,
    GcodeError,
    LimitError,
    MachineError,
    OptionError,
    from_validation_error,
)
from pkmcheck.formats import format_named
from pkmcheck.kinematics import MachineDescription, machine_from_mapping, parse_machine_text
from pkmcheck.kinematics.morphologies import morphology
from pkmcheck.mechanisms import kinematics_for
from pkmcheck.pipeline import check
from pkmcheck.request import (
    Budgets,
    CheckRequest,
    PlacementRequest,
    Route,
    inputs_of,
    read_form,
)

from .parts import multipart_mixed
from .schemas import (
    FitRequest,
    ForwardRequest,
    ForwardResponse,
    InverseRequest,
    InverseResponse,
    PlotFormat,
    TrajectoryFormat,
    ValidateRequest,
)

__all__ = [
    "INLINE_MAX_LINES",
    "INLINE_MAX_MOTIONS",
    "Answer",
    "JobContext",
    "NotInline",
    "ProgramStats",
    "RawProgramInput",
    "fit_job",
    "forward_job",
    "init_inline",
    "init_worker",
    "inverse_job",
    "optimize_job",
    "plot_job",
    "trajectory_job",
    "validate_job",
    "zone_json_job",
    "zone_svg_job",
]

if TYPE_CHECKING:
    from pkmcheck.gcode.tools import ToolTable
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


class NotInline(Exception):  # noqa: N818 - a signal, not an error of the request
    """A request :func:`validate_job` does not answer in the server process: a worker must."""


#: Budgets of a validation run in the server process (``inline``), where nothing stops
#: it once started: a program that expands beyond them goes to a worker process. (The
#: interpreter runs a few hundred thousand executed lines a second on its general path.)
INLINE_MAX_MOTIONS = 2_000
INLINE_MAX_LINES = 5_000


# --- the worker's machines ----------------------------------------------------------------

#: The budgets of a job (the ``PKMCHECK_*`` settings of the same names), and their values
#: when the service's settings do not say.
DEFAULT_LIMITS: Mapping[str, int] = {
    "max_points": 1_000_000,
    "max_motions": 2_000_000,
    "max_report_motions": 50_000_000,
    "chunk_motions": 250_000,
    "max_violations": 1_000_000,
    "max_lines": 300_000,
    "max_trajectory_points": 2_000_000,
    "validation_threads": 1,
}


@dataclass(frozen=True)
class JobContext:
    """What a process that runs jobs holds for its whole life: built once by
    :func:`init_worker` (a worker process) or :func:`init_inline` (the server process) and
    handed to every job.

    Attributes
    ----------
    machines
        The machines known by name (their zones computed once, when this was built).
    limits
        The budgets of a job (:data:`DEFAULT_LIMITS`' names).
    spool_dir
        Where large answers are written (:class:`Answer` ``file``; ``None``: the system's
        temporary folder).
    """

    machines: Mapping[str, MachineDescription] = field(default_factory=dict)
    limits: Mapping[str, int] = field(default_factory=lambda: dict(DEFAULT_LIMITS))
    spool_dir: str | None = None


def limits(settings: Any) -> dict[str, int]:
    """The budgets a worker process needs, from the service's settings."""
    return {name: int(getattr(settings, name)) for name in DEFAULT_LIMITS}


def _load(config: Mapping[str, Any]) -> JobContext:
    """Read the machines and the budgets, and compute every named machine's zone once
    (presets are read from data; a machine from ``PKMCHECK_MACHINES_DIR`` is computed, a
    second or more): never in a request."""
    machines = {name: machine_from_mapping(data, name=name)
                for name, data in config.get("machines", {}).items()}
    budgets = dict(DEFAULT_LIMITS)
    budgets.update({k: int(v) for k, v in config.get("limits", {}).items() if k in budgets})
    from pkmcheck.zone import machine_zone

    for machine in machines.values():
        machine_zone(machine)  # a spatial machine's cube, a planar one's square
    return JobContext(machines, budgets, config.get("spool_dir"))


def init_worker(config: Mapping[str, Any]) -> JobContext:
    """Initializer of a worker process: load the machines, import and warm the library;
    returns the process's :class:`JobContext`.

    ``config``: ``{"machines": {name: description as JSON data}, "limits": {name: int},
    "spool_dir": folder of large answers}``.
    """
    # The first validation must not pay for the imports and the default machine's zone,
    # nor the first picture for matplotlib's start (its fonts take about a second), nor
    # the first zone of a machine that is not a preset for scipy's (a second or more).
    import scipy.ndimage
    import scipy.optimize  # noqa: F401

    ctx = _load(config)
    if "isotropic" in ctx.machines:
        check(CheckRequest("G0 X1\nM2\n", ctx.machines["isotropic"], picture="svg"))
    # What survives the warm-up (modules, schemas, zones, matplotlib's fonts) lives as
    # long as the process: frozen, the cyclic collector never walks it again. Unfrozen,
    # a busy worker ran a full collection every few hundred requests, each walking it all
    # (100-125 ms measured, paid by the request that triggered it). The warm-up's own
    # cyclic garbage is collected first, not frozen with it.
    gc.collect()
    gc.freeze()
    return ctx


def init_inline(config: Mapping[str, Any]) -> JobContext:
    """The :class:`JobContext` of the server process for :func:`validate_job` with
    ``inline=True`` (the machines, their zones and a first validation; no pictures, no
    fits)."""
    ctx = _load(config)
    if "isotropic" in ctx.machines:
        check(CheckRequest("G0 X1\nM2\n", ctx.machines["isotropic"]))
    return ctx


def _machine(ctx: JobContext, spec: str | Mapping[str, Any],
             field_name: str = "machine") -> MachineDescription:
    if isinstance(spec, str):
        text = spec.strip()
        if text.startswith("{"):  # a description sent as JSON text (multipart forms)
            return parse_machine_text(text, fmt="json", name=field_name)
        if text in ctx.machines:
            return ctx.machines[text]
        known = ", ".join(sorted(ctx.machines))
        raise MachineError("", f"unknown machine {text!r}; expected one of {known}")
    return machine_from_mapping(spec, name=field_name)


def _parse(model: type[M], body: bytes) -> M:
    """Validate a JSON body; a problem becomes an :class:`OptionError` naming the field."""
    try:
        return model.model_validate_json(body)
    except ValidationError as exc:
        raise from_validation_error(exc, whole="body") from None


def _values(raw: RawProgramInput, route: Route) -> tuple[bytes | str, dict[str, Any]]:
    """The program and the declared inputs of ``route`` (:data:`pkmcheck.request.INPUTS`),
    from a JSON body (its pydantic model, which the tests hold to the declaration) or a
    form (every field text, read by :func:`pkmcheck.request.read_form`)."""
    if raw.kind == "json":
        req = _parse(FitRequest if route == "fit" else ValidateRequest, raw.body)
        if route == "fit" and req.ini is not None:
            raise _no_ini_for_fit()
        return req.program, {i.name: getattr(req, i.name) for i in inputs_of(route)}
    if route == "fit" and "ini" in raw.fields:
        raise _no_ini_for_fit()
    return raw.program, read_form(raw.fields, route)


def _no_ini_for_fit() -> OptionError:
    """``ini`` on ``/v1/fit``, where the placement search does not time the program: a
    field that would be ignored is an error."""
    return OptionError("ini", "/v1/fit does not time the program: send the INI to "
                       "/v1/validate")


def _tools(values: Mapping[str, Any]) -> ToolTable | None:
    from pkmcheck.gcode import parse_tool_table

    text = values["tools"]
    return parse_tool_table(text, name="tools") if text else None


def _line_count(program: bytes | str) -> int:
    """Lines of the program's own text (the budget of executed lines comes on top)."""
    newline: Any = b"\n" if isinstance(program, bytes) else "\n"
    return program.count(newline) + (0 if program.endswith(newline) else 1)


def _budgets(ctx: JobContext, program: bytes | str, *, inline: bool = False,
             streamed: bool = False) -> Budgets:
    """The bounds of a job: the service's budgets (``PKMCHECK_MAX_MOTIONS``, or
    ``PKMCHECK_MAX_REPORT_MOTIONS`` for a report validated in chunks (``streamed``);
    ``PKMCHECK_MAX_LINES`` beyond the program's own lines, ``PKMCHECK_MAX_TRAJECTORY_
    POINTS``, ``PKMCHECK_MAX_VIOLATIONS``), or the smaller ones of the server process
    (``inline``), and the settings that hold them. Every route that interprets uses them."""
    max_motions = ctx.limits["max_report_motions" if streamed else "max_motions"]
    max_lines = _line_count(program) + ctx.limits["max_lines"]
    if inline:
        max_motions = min(max_motions, INLINE_MAX_MOTIONS)
        max_lines = INLINE_MAX_LINES
    settings = {
        "max_motions": "PKMCHECK_MAX_REPORT_MOTIONS" if streamed else "PKMCHECK_MAX_MOTIONS",
        "max_violations": "PKMCHECK_MAX_VIOLATIONS",
        "max_lines": f"PKMCHECK_MAX_LINES = {ctx.limits['max_lines']:,} lines beyond the "
        "program's own",
    }
    return Budgets(max_motions, max_lines, ctx.limits["max_trajectory_points"], settings,
                   ctx.limits["max_violations"])


def _check_request(ctx: JobContext, program: bytes | str, values: Mapping[str, Any],
                   machine: MachineDescription, *, inline: bool = False,
                   report_trajectory: bool = False, trajectory: bool = False,
                   picture: str | None = None, partial: bool = False) -> CheckRequest:
    """The :class:`~pkmcheck.request.CheckRequest` of a job, within the worker's budgets
    (``inline``: the smaller ones of the server process). A report without its trajectory
    or picture, timed or not, is validated in chunks (and timed in the planner's windows
    beside them): memory does not bound its length."""
    ini = values.get("ini")
    streamed = not (report_trajectory or trajectory or picture or inline)
    return CheckRequest(
        program=program, machine=machine, name="program", offset=values["offset"],
        initial_position=values["initial_position"], tools=_tools(values),
        tolerance=values["tolerance"],
        budgets=_budgets(ctx, program, inline=inline, streamed=streamed),
        workers=1 if inline else ctx.limits["validation_threads"], partial=partial,
        report_trajectory=report_trajectory, trajectory=trajectory, picture=picture,
        ini=ini, ini_name="ini", chunk=ctx.limits["chunk_motions"] if streamed else None,
    )


def _check(request: CheckRequest) -> CheckedProgram:
    """:func:`pkmcheck.pipeline.check`, its trajectory's limit named by its setting."""
    try:
        return check(request)
    except LimitError as exc:
        if exc.setting == "PKMCHECK_MAX_VIOLATIONS":
            raise
        # Say which setting holds the limit here.
        setting = "PKMCHECK_MAX_TRAJECTORY_POINTS"
        raise LimitError(
            exc.option, f"{exc.detail} ({setting})", limit=exc.limit, setting=setting
        ) from None


def _spooled(ctx: JobContext, pieces: Iterable[bytes], media_type: str,
             headers: dict[str, str], stats: ProgramStats | None) -> Answer:
    """An answer written piece by piece to a new file of the spool folder."""
    fd, path = tempfile.mkstemp(prefix="answer-", dir=ctx.spool_dir)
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


def _answer(ctx: JobContext, content: bytes, media_type: str,
            headers: dict[str, str] | None = None, stats: ProgramStats | None = None) -> Answer:
    """An answer of ``content``, spooled to a file when it is large."""
    if len(content) > SPOOL_MIN_BYTES:
        return _spooled(ctx, (content,), media_type, headers or {}, stats)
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


def validate_job(ctx: JobContext, raw: RawProgramInput, *, inline: bool = False) -> Answer:
    """``POST /v1/validate``: the report as JSON (``ok`` says whether the program is valid).

    ``inline``: run in the server process (in a thread beside its event loop), within
    ``INLINE_MAX_MOTIONS`` and ``INLINE_MAX_LINES``; a request it should not answer there
    (a trajectory, a machine that is not named, a program beyond those budgets or with
    no motion that can be checked) raises :class:`NotInline` for a worker process to
    answer it in full. A program with refused lines gets its report (``refused``,
    ``ok`` false) when a motion of it could be checked; the other routes refuse it whole.
    """
    program, values = _values(raw, "check")
    machine = _machine(ctx, values["machine"])
    if values["format"] not in (None, "json"):
        # the report is JSON only: another format here is a request for another endpoint
        raise OptionError(
            "format",
            f"expected json (or no format) for a report, got {values['format']!r}: "
            "POST /v1/trajectory answers csv or gcode, POST /v1/plot svg or png",
        )
    if inline and (
        values["trajectory"] or not any(machine is m for m in ctx.machines.values())
    ):
        # A trajectory grows with the tolerance; a machine sent whole has its zone to
        # compute (a second or more): worker processes' work.
        raise NotInline()
    try:
        # a program with refused lines still gets its report (200, ok false, the lines in
        # ``refused``) when a motion of it could be checked; else it is a 422 problem
        report = _check(_check_request(ctx, program, values, machine, inline=inline,
                                       report_trajectory=values["trajectory"],
                                       partial=True)).report
    except GcodeError:
        if inline:
            # Past the inline budgets, or a real error: the worker's run, with the
            # service's own budgets, gives the answer either way.
            raise NotInline() from None
        raise
    return _answer(ctx, report.to_json().encode(), "application/json",
                   _verdict_headers(report), _stats(report))


def trajectory_job(ctx: JobContext, raw: RawProgramInput,
                   accepted: Sequence[TrajectoryFormat]) -> Answer:
    """``POST /v1/trajectory``: the joint trajectory as JSON, CSV or joint-space G-code.

    The format is the body's ``format`` field if set, else the first of ``accepted`` (from
    the Accept header), else JSON.
    """
    program, values = _values(raw, "check")
    machine = _machine(ctx, values["machine"])
    fmt = format_named(values["format"] or (accepted[0] if accepted else "json"), "trajectory")
    checked = _check(_check_request(ctx, program, values, machine, trajectory=True))
    report = checked.report
    from pkmcheck.formats import export_pieces

    assert checked.trajectory is not None  # asked for
    # Written as it is made, a few thousand rows at a time: never whole in memory.
    pieces = (piece.encode() for piece in export_pieces(checked.trajectory, fmt.name))
    return _spooled(ctx, pieces, fmt.media_type, _verdict_headers(report), _stats(report))


def plot_job(ctx: JobContext, raw: RawProgramInput, accepted: Sequence[PlotFormat],
             with_report: bool = False) -> Answer:
    """``POST /v1/plot``: the validation picture (``pkmcheck validate --plot``) as SVG or
    PNG, chosen by the ``format`` field, else the Accept header, else SVG.

    ``with_report`` (``Accept: multipart/mixed``): the report and the picture of one
    validation, as ``/v1/validate`` and ``/v1/plot`` give them, in two parts
    (:mod:`.parts`); a program with refused lines gets both when a motion of it could be
    checked, as from ``/v1/validate``. A program too long to draw
    (``PKMCHECK_MAX_MOTIONS``) still gets its report, validated in chunks as
    ``/v1/validate`` does, and a problem in place of the picture.
    """
    program, values = _values(raw, "check")
    machine = _machine(ctx, values["machine"])
    fmt = format_named(values["format"] or (accepted[0] if accepted else "svg"), "plot")
    if not with_report:
        checked = _check(_check_request(ctx, program, values, machine, picture=fmt.name))
        assert checked.picture is not None
        # No stats: the page asks for the report and the picture of the same program in
        # one request (with_report); the metrics count validated programs once.
        return _answer(ctx, checked.picture, fmt.media_type,
                       _verdict_headers(checked.report))
    try:
        checked = _check(_check_request(ctx, program, values, machine, picture=fmt.name,
                                        partial=True))
    except BudgetError as exc:
        if exc.bound != "max_motions":
            raise  # an endless loop runs on in chunks as well
        # too long to hold whole for its picture: the report in chunks, as /v1/validate
        from .problems import PROBLEM_MEDIA_TYPE, problem_bytes

        report = _check(_check_request(ctx, program, values, machine, partial=True)).report
        why = exc.diagnostics[exc.index].message
        refused = problem_bytes(413, "limit", f"the picture holds every motion at once: {why}",
                                field="program", limit=exc.limit,
                                setting="PKMCHECK_MAX_MOTIONS")
        return _parts(ctx, report, (PROBLEM_MEDIA_TYPE, refused))
    assert checked.picture is not None
    return _parts(ctx, checked.report, (fmt.media_type, checked.picture))


def _parts(ctx: JobContext, report: Any, picture: tuple[str, bytes]) -> Answer:
    """A report and its picture (or the problem that stands for it) in one
    ``multipart/mixed`` answer, counted in the metrics as a validated program."""
    body, media_type = multipart_mixed([("application/json", report.to_json().encode()),
                                        picture])
    return _answer(ctx, body, media_type, _verdict_headers(report), _stats(report))


def fit_job(ctx: JobContext, raw: RawProgramInput, with_result: bool = False) -> Answer:
    """``POST /v1/fit``: the placement search (``pkmcheck fit``) as JSON, or with
    ``format`` ``svg``/``png`` its picture; ``with_result`` (``Accept:
    multipart/mixed``): both from one search, in two parts (:mod:`.parts`), the picture
    SVG unless ``format`` says PNG."""
    from pkmcheck.pipeline import fit

    program, values = _values(raw, "fit")
    machine = _machine(ctx, values["machine"])
    fmt_name = values["format"]
    fmt = format_named(fmt_name, "plot") if fmt_name not in (None, "json") else None
    if with_result and fmt is None:
        fmt = format_named("svg", "plot")
    placement = fit(PlacementRequest(
        program=program, machine=machine, name="program", offset=values["offset"],
        initial_position=values["initial_position"], tools=_tools(values),
        budgets=_budgets(ctx, program), rotate=values["rotate"], nearest=values["nearest"],
        margin=values["margin"],
    ))
    result = placement.result
    headers = {"X-Pkmcheck-Fits": "true" if result.fits else "false"}
    if fmt is None:
        return _answer(ctx, result.to_json().encode(), "application/json", headers)
    from pkmcheck.formats import render_figure
    from pkmcheck.plot.placement import placement_figure

    image = render_figure(placement_figure(placement), fmt.name)
    if not with_result:
        return _answer(ctx, image, fmt.media_type, headers)
    body, media_type = multipart_mixed([("application/json", result.to_json().encode()),
                                        (fmt.media_type, image)])
    return _answer(ctx, body, media_type, headers)


def optimize_job(ctx: JobContext, raw: RawProgramInput) -> Answer:
    """``POST /v1/optimize``: the program with its feeds lowered where the joints cannot
    follow the planner (``pkmcheck optimize``), as JSON; ``holds`` false, with
    ``cannot_hold``, when a motion is over a joint's limit at any feed."""
    from pkmcheck.optimize import optimize

    program, values = _values(raw, "check")
    machine = _machine(ctx, values["machine"])
    if values["trajectory"]:
        raise OptionError("trajectory", "/v1/optimize answers the optimised program: ask "
                          "/v1/trajectory for its trajectory")
    if values["format"] not in (None, "json"):
        raise OptionError("format", f"expected json (or no format), got {values['format']!r}")
    # every motion at once (timed), within the worker's budget of motions
    request = _check_request(ctx, program, values, machine)._replace(
        budgets=_budgets(ctx, program), chunk=None)
    result = optimize(request)
    headers = {"X-Pkmcheck-Holds": "true" if result.holds else "false"}
    return _answer(ctx, result.to_json().encode(), "application/json", headers)


def _nullable(values: npt.NDArray[np.float64]) -> list[Any]:
    """Nested lists with ``None`` where a value is not finite (JSON has no NaN)."""
    out = values.astype(object)
    out[~np.isfinite(values)] = None
    result: list[Any] = out.tolist()
    return result


def _check_count(ctx: JobContext, n: int, field_name: str) -> None:
    if n > ctx.limits["max_points"]:
        raise OptionError(
            field_name,
            f"at most {ctx.limits['max_points']} per request (PKMCHECK_MAX_POINTS), got {n}",
        )


def _dimension(machine: MachineDescription, rows: Sequence[Sequence[float]], name: str) -> int:
    """2 for a planar machine, 3 for a spatial one; an entry of the other size is refused,
    naming it (``points.4``)."""
    dim = 3 if morphology(machine.morphology).spatial else 2
    for i, row in enumerate(rows):
        if len(row) != dim:
            kind = "spatial" if dim == 3 else "planar"
            raise OptionError(
                f"{name}.{i}",
                f"{machine.name!r} is a {kind} machine: give {dim} numbers, got {len(row)}",
            )
    return dim


def _velocity_figures(post: Any) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """λ and the parallel-singularity measure of planar or spatial postures."""
    if hasattr(post, "parallel_measure"):
        return post.amplification_factors, post.parallel_measure
    return post.amplification_factors, post.normalized_det_a


def inverse_job(ctx: JobContext, body: bytes) -> Answer:
    """``POST /v1/kinematics/inverse``."""
    req = _parse(InverseRequest, body)
    _check_count(ctx, len(req.points), "points")
    machine = _machine(ctx, req.machine)
    dim = _dimension(machine, req.points, "points")
    kin = kinematics_for(machine)
    points = np.asarray(req.points, dtype=np.float64).reshape(-1, dim)
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN where out of reach: expected
        post = kin.postures(points)
    lam_all, det_all = _velocity_figures(post)
    reach = post.reachable
    lam = np.where(reach[:, None], lam_all, np.nan)
    det = np.where(reach, det_all, np.nan)
    res = InverseResponse(
        joints=_nullable(np.where(reach[:, None], post.joints, np.nan)),
        reachable=reach.tolist(),
        lam=_nullable(lam),
        det_a=_nullable(det),
    )
    return _answer(ctx, res.model_dump_json(by_alias=True).encode(), "application/json")


def forward_job(ctx: JobContext, body: bytes) -> Answer:
    """``POST /v1/kinematics/forward``."""
    req = _parse(ForwardRequest, body)
    _check_count(ctx, len(req.joints), "joints")
    machine = _machine(ctx, req.machine)
    dim = _dimension(machine, req.joints, "joints")
    kin = kinematics_for(machine)
    joints = np.asarray(req.joints, dtype=np.float64).reshape(-1, dim)
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN where it cannot assemble
        points, assembled = kin.forward_kinematics(joints)
        safe = np.where(assembled[:, None], points, 0.0)  # postures() wants finite points
        post = kin.postures(safe)
    lam_all, det_all = _velocity_figures(post)
    ok = assembled & post.reachable
    res = ForwardResponse(
        points=_nullable(np.where(assembled[:, None], points, np.nan)),
        assembled=assembled.tolist(),
        lam=_nullable(np.where(ok[:, None], lam_all, np.nan)),
        det_a=_nullable(np.where(ok, det_all, np.nan)),
    )
    return _answer(ctx, res.model_dump_json(by_alias=True).encode(), "application/json")


def zone_json_job(ctx: JobContext, name: str) -> dict[str, Any]:
    """The zone JSON of a known machine (``pkmcheck zone --format json``; a spatial
    machine's is its cube's)."""
    from pkmcheck.zone import machine_zone

    return machine_zone(_machine(ctx, name)).to_json_dict()


def zone_svg_job(ctx: JobContext, name: str) -> bytes:
    """The zone plot of a known machine, SVG."""
    from pkmcheck.formats import render_figure
    from pkmcheck.plot.pictures import zone_figure

    return render_figure(zone_figure(_machine(ctx, name)), "svg")

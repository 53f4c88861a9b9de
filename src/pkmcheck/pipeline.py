"""The one orchestration of a check: machine for the request → interpret → validate →
joint trajectory → exports; and of a placement search.

``pkmcheck validate`` and the service's ``/v1/validate``, ``/v1/trajectory`` and
``/v1/plot`` all run :func:`check` on a :class:`~pkmcheck.request.CheckRequest`;
``pkmcheck fit`` and ``/v1/fit`` run :func:`fit` on a
:class:`~pkmcheck.request.PlacementRequest`. The front ends differ only in where the
inputs come from (files and options, a JSON body or a form: :mod:`pkmcheck.request`) and
where the outputs go. :func:`check_program` is the same check with the request's fields
as keyword arguments, for the callers written against it.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

from pkmcheck.bounds import DEFAULT_MAX_LINES, DEFAULT_MAX_MOTIONS
from pkmcheck.request import (
    Budgets,
    CheckRequest,
    PlacementRequest,
    check_margin,
    machine_for_request,
    parse_vector,
)
from pkmcheck.tolerance import (
    DEFAULT_TOLERANCE_MM,
    MAX_TOLERANCE_MM,
    MIN_TOLERANCE_MM,
    check_tolerance,
)

if TYPE_CHECKING:
    from pkmcheck.fit import Placement
    from pkmcheck.gcode.motions import InterpretedProgram, Motions
    from pkmcheck.gcode.tools import ToolTable
    from pkmcheck.kinematics.interpreter_view import MachineSetup
    from pkmcheck.kinematics.machine import Dynamics, MachineDescription
    from pkmcheck.mechanisms.parsed import Machine
    from pkmcheck.planner.naivecam import ProgramChains
    from pkmcheck.report import Notice, Report, Timing
    from pkmcheck.timed import PathModes
    from pkmcheck.trajectory import JointTrajectory
    from pkmcheck.validate.stream import ScanStream

__all__ = [
    "DEFAULT_TOLERANCE_MM",
    "MAX_TOLERANCE_MM",
    "MIN_TOLERANCE_MM",
    "CheckRequest",
    "CheckedProgram",
    "PlacementRequest",
    "check",
    "check_margin",
    "check_program",
    "check_tolerance",
    "fit",
    "machine_for_request",
    "parse_vector",
]

def _dynamics_for(machine: MachineDescription, ini: str | None, ini_name: str
                  ) -> tuple[Dynamics, list[Notice]]:
    """The controller's limits a timed check uses on the resolved ``machine``: the INI's
    when one is given (with its notices), else the machine's own."""
    from pkmcheck.dynamics import dynamics_from_ini, dynamics_of
    from pkmcheck.report import Notice

    if ini is None:
        return dynamics_of(machine), []
    read = dynamics_from_ini(ini, machine, name=ini_name)
    return read.dynamics, [Notice(line=0, message=f"{ini_name}: {n}") for n in read.notices]


def _with_timing(report: Report, timing: Timing, notices: list[Notice]) -> Report:
    """``report`` with its ``timing``, the timed violations' events among its events, and
    the INI's ``notices``."""
    from pkmcheck.events import with_timed_events

    events = with_timed_events(report.events, timing.violations)
    return report.model_copy(update={"timing": timing, "notices": [*report.notices, *notices],
                                     "events": events})


def _with_chords(report: Report, program: InterpretedProgram, tolerance: float,
                 dynamics: Dynamics, chains: ProgramChains) -> Report:
    """``report`` with the violations of the chords LinuxCNC runs where G64 Q merges
    moves (:mod:`pkmcheck.validate.chords`), in the start-up mode of ``dynamics`` (the
    INI's or the machine's configuration); ``chains``: the program's chain points in it."""
    from pkmcheck.validate import with_violations
    from pkmcheck.validate.chords import chord_violations

    return with_violations(report, chord_violations(
        program, report, tolerance=tolerance, startup_path=dynamics.startup_path,
        chains=chains))


class CheckedProgram(NamedTuple):
    """What :func:`check_program` computed (a named tuple: importing the pipeline stays
    cheap for the command line).

    Attributes
    ----------
    program
        The interpreted program (motions in machine coordinates of ``report.machine``).
    report
        The validation report (``report.machine`` is the resolved machine).
    trajectory
        The joint trajectory, when an export or the report asked for it.
    exported
        The trajectory as the text of the requested export format.
    picture
        The validation picture in the requested picture format.
    """

    program: InterpretedProgram
    report: Report
    trajectory: JointTrajectory | None = None
    exported: str | None = None
    picture: bytes | None = None


#: Programs of this many bytes or more, on a built-in machine named by the caller, are
#: interpreted while the machine's description loads (below it the interpretation is
#: shorter than loading pydantic and the models, 0.1-0.15 s, and nothing is gained).
OVERLAP_BYTES = 1 << 20
#: The interpreter's threads and the loading thread take the GIL in turn this often while
#: both run, s. With CPython's default, 5 ms, the import holds it so long that the
#: interpreter's numpy calls barely advance: on the 10⁶-line program, 4 runs each, 0.89-1.04
#: s with the default and 0.84-0.95 s with 0.5 ms, against 0.97 s one after the other.
OVERLAP_SWITCH_INTERVAL_S = 5e-4


def _load_for_validation(spec: str) -> MachineDescription:
    """The description of machine ``spec``, and the validation's modules imported."""
    from pkmcheck.kinematics.machine import load_machine

    machine = load_machine(spec)
    import pkmcheck.validate  # noqa: F401  (its import is part of what is overlapped)

    return machine


def _interpret_on(
    machine: MachineDescription | str,
    offset: Sequence[float] | None,
    initial_position: Sequence[float] | None,
    source_bytes: int,
    run: Callable[[MachineSetup], InterpretedProgram],
) -> tuple[InterpretedProgram, MachineDescription]:
    """``run`` (the interpretation of a program of ``source_bytes``) on the machine for
    the request, and that machine (``machine`` may be a preset's name or a machine file's
    path, which is loaded)."""
    if isinstance(machine, str):
        from pkmcheck.kinematics.interpreter_view import preset_setup

        if source_bytes >= OVERLAP_BYTES and offset is None and initial_position is None:
            setup = preset_setup(machine)
            if setup is not None:
                return _interpret_while_loading(machine, setup, run)
        machine = _load_for_validation(machine)
    described = machine_for_request(machine, offset=offset, initial_position=initial_position)
    return run(described), described


def _interpret_while_loading(
    name: str, setup: MachineSetup, run: Callable[[MachineSetup], InterpretedProgram]
) -> tuple[InterpretedProgram, MachineDescription]:
    """``run`` on a built-in machine's setup (read from its JSON, held to the description
    by the tests) while pydantic, the description and the validation's modules load on a
    thread."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(1, thread_name_prefix="pkmcheck-load") as pool:
        loading = pool.submit(_load_for_validation, name)
        with _SHORT_SWITCH_INTERVAL:
            program = run(setup)
        return program, loading.result()


class _SwitchInterval:
    """The process's GIL switch interval lowered to :data:`OVERLAP_SWITCH_INTERVAL_S`
    while at least one overlapped interpretation runs (they may run on several threads
    at once: the last to end puts the interval back)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._running = 0
        self._saved = 0.0

    def __enter__(self) -> None:
        with self._lock:
            if self._running == 0:
                self._saved = sys.getswitchinterval()
                sys.setswitchinterval(min(self._saved, OVERLAP_SWITCH_INTERVAL_S))
            self._running += 1

    def __exit__(self, *exc: object) -> None:
        with self._lock:
            self._running -= 1
            if self._running == 0:
                sys.setswitchinterval(self._saved)


#: The one switch-interval holder of the process (the interval is the process's).
_SHORT_SWITCH_INTERVAL = _SwitchInterval()


class _Beside:
    """``run()`` on a daemon thread of its own (one that never holds up the process's
    exit: an interrupted check does not wait for it); :meth:`result` waits for it and
    gives its answer, or raises what it raised. A ``background`` thread is scheduled
    after the process's others (:func:`pkmcheck.process.yield_to_other_threads`)."""

    def __init__(self, run: Callable[[], Any], name: str, *, background: bool = False
                 ) -> None:
        self._run: Callable[[], Any] = run
        self._background = background
        self._answer: Any = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._body, name=name, daemon=True)
        self._thread.start()

    def _body(self) -> None:
        if self._background:  # not what the caller waits for last (pkmcheck.process)
            from pkmcheck.process import yield_to_other_threads

            yield_to_other_threads()
        try:
            self._answer = self._run()
        except BaseException as exc:  # handed to the caller of result()
            self._error = exc

    def result(self) -> Any:
        """The answer of ``run()`` (its exception raised here)."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._answer


class _TimingBeside:
    """The program's timing, when the check is timed, on a thread of its own, and its
    chain points: found on that thread while the caller validates (untimed), or by the
    caller while the timing's thread finds the motions' lengths and the validation runs
    on a third, behind the planner (timed: :meth:`find_chains`). The validation is one
    thread's work, and the planner's compiled passes and numpy's large operations let go
    of the GIL, so they overlap."""

    def __init__(self, program: InterpretedProgram, machine: MachineDescription,
                 dynamics: Dynamics, notices: list[Notice], *, timed: bool) -> None:
        self.program, self.machine = program, machine
        self.dynamics, self.notices, self.timed = dynamics, notices, timed
        self._found = threading.Event()
        self._chains: ProgramChains | None = None
        self._work = _Beside(self._beside, "pkmcheck-timing")

    def find_chains(self) -> None:
        """The chain points, found on the calling thread (a timed check's: the timing's
        thread finds the motions' lengths meanwhile, then waits for them; both come
        before the planning, which is the longest part)."""
        from pkmcheck.planner.naivecam import program_chains

        try:
            self._chains = program_chains(self.program.motions, self.machine.rapid_rate,
                                          self.dynamics.startup_path)
        finally:
            self._found.set()  # found or failed: chains() and the timing go on

    def _beside(self) -> Timing | None:
        if not self.timed:
            self.find_chains()
            return None
        from pkmcheck.timed import motion_lengths, timing_of

        length = motion_lengths(self.program.motions)
        self._found.wait()
        if self._chains is None:  # their error is raised on the caller's thread
            return None
        # the constant-feed estimate is the validation's: set once both are done
        return timing_of(self.program.motions, self.machine, self.dynamics, 0.0,
                         chains=self._chains, length=length)

    def chains(self) -> ProgramChains:
        """The chain points G64 Q merges (the chords' validation and the timing read the
        same), once found."""
        self._found.wait()
        if self._chains is None:  # finding them failed: its error raised
            self._work.result()
            raise AssertionError("the chain points were not found")
        return self._chains

    def added_to(self, report: Report) -> Report:
        """``report`` with its timing, when the check is timed."""
        timing = self._work.result()
        if timing is None:
            return report
        timing = timing.model_copy(update={"constant_feed_estimate_s": report.program.duration_s})
        return _with_timing(report, timing, self.notices)


def check_program(
    source: bytes | str,
    machine: MachineDescription | str,
    *,
    name: str = "<program>",
    tools: ToolTable | None = None,
    offset: Sequence[float] | None = None,
    initial_position: Sequence[float] | None = None,
    initial_position_from: str = "the request",
    tolerance: float = DEFAULT_TOLERANCE_MM,
    report_trajectory: bool = False,
    trajectory: bool = False,
    export: str | None = None,
    picture: str | None = None,
    subroutine_dirs: Sequence[str] = (),
    subroutine_sources: Mapping[str, str | bytes] | None = None,
    max_motions: int | None = None,
    max_lines: int | None = None,
    max_trajectory_points: int | None = None,
    workers: int = 1,
    bound_settings: Mapping[str, str] | None = None,
    partial: bool = False,
    ini: str | None = None,
    ini_name: str = "<ini>",
    chunk: int | None = None,
    max_violations: int | None = None,
) -> CheckedProgram:
    """:func:`check` of the :class:`~pkmcheck.request.CheckRequest` of these fields: kept
    for the callers written against it.

    Parameters
    ----------
    source
        The G-code program (the request's ``program``).
    machine, name, tools, offset, initial_position, initial_position_from, tolerance
        As the request's attributes of the same names (``offset`` and
        ``initial_position``: (3,), machine coordinates, mm; ``tolerance`` mm).
    report_trajectory, trajectory, export, picture
        What to return, as the request's attributes.
    subroutine_dirs, subroutine_sources, workers, partial
        As the request's attributes.
    max_motions, max_lines, max_trajectory_points, bound_settings
        The request's :class:`~pkmcheck.request.Budgets` (``bound_settings`` its
        ``settings``).
    ini, ini_name, chunk
        As the request's attributes.
    max_violations
        The request's budget of the same name.

    Raises
    ------
    PkmcheckError
        As :func:`check`.
    """
    return check(CheckRequest(
        program=source, machine=machine, name=name, offset=offset,
        initial_position=initial_position, initial_position_from=initial_position_from,
        tools=tools, tolerance=tolerance, subroutine_dirs=subroutine_dirs,
        subroutine_sources=subroutine_sources,
        budgets=Budgets(max_motions, max_lines, max_trajectory_points, bound_settings,
                        max_violations),
        workers=workers, partial=partial, report_trajectory=report_trajectory,
        trajectory=trajectory, export=export, picture=picture, ini=ini, ini_name=ini_name,
        chunk=chunk,
    ))


def _validates_in_chunks(machine: MachineDescription) -> bool:
    """Whether ``machine`` can be validated chunk by chunk
    (:mod:`pkmcheck.validate.stream`: the compiled planar enclosures' setup): not a
    spatial mechanism, nor a morphology the compiled enclosures do not know."""
    from pkmcheck.mechanisms.parsed import mechanism_for
    from pkmcheck.mechanisms.spatial import is_spatial

    mechanism = mechanism_for(machine)
    return not is_spatial(mechanism) and mechanism.kernel is not None


def _in_chunks(r: CheckRequest, run: Callable[[MachineSetup, Callable[[Motions], None]],
                                              InterpretedProgram],
               on: MachineSetup, scan: ScanStream, modes: PathModes,
               first: InterpretedProgram, machine: Machine, source_of_start: str,
               dynamics: Dynamics, notices: list[Notice], *, timed: bool
               ) -> tuple[InterpretedProgram, Report]:
    """The second pass over a program of more than a chunk (the first streamed its chunks
    to ``scan`` and ``modes`` and ended with ``first``): each chunk validated as it comes
    (:func:`pkmcheck.validate.stream.validate_in_chunks`) and, when the check is timed
    (an INI, or a machine with dynamics), given to the planner's windows
    (:class:`pkmcheck.timed.ChunkedTiming`) as well: the report of the whole program."""
    from pkmcheck.timed import ChunkedTiming
    from pkmcheck.validate.stream import validate_in_chunks

    b = r.budgets
    timing = (ChunkedTiming(machine.description, dynamics, scan.motions + len(first.motions),
                            exact_stop=modes.exact_stop(dynamics)) if timed else None)

    def second(sink: Callable[[Motions], None]) -> InterpretedProgram:
        if timing is None:
            return run(on, sink)

        def both(motions: Motions) -> None:
            assert timing is not None
            sink(motions)
            timing.add(motions)

        again = run(on, both)
        timing.add(again.motions, last=True)  # the motions after the last chunk
        return again

    program, report = validate_in_chunks(
        second, scan, first, machine, startup_path=dynamics.startup_path,
        initial_position_source=source_of_start,
        workers=r.workers, max_violations=b.max_violations,
        violations_setting=(b.settings or {}).get("max_violations", "max_violations"))
    if timing is not None:
        report = _with_timing(report, timing.timing(report.program.duration_s), notices)
    return program, report


def check(request: CheckRequest) -> CheckedProgram:
    """Interpret and validate ``request``'s program, and produce what it asks for.

    Raises
    ------
    PkmcheckError
        For unusable input (options, machine, program: with ``partial``, a program only
        when no motion could be checked); a failed validation is a report.
    """
    r, b = request, request.budgets
    tolerance = check_tolerance(r.tolerance)
    export_fmt = picture_fmt = None
    if r.export is not None or r.picture is not None:
        from pkmcheck.formats import format_named

        export_fmt = format_named(r.export, "trajectory") if r.export is not None else None
        picture_fmt = format_named(r.picture, "plot") if r.picture is not None else None
    bounds = {
        name: value
        for name, value in (("max_motions", b.max_motions), ("max_lines", b.max_lines))
        if value is not None
    }

    # what needs every motion at once: a trajectory, a picture (the planner's timing
    # runs window by window beside the chunks: pkmcheck.planner.chunks)
    whole = (r.report_trajectory or r.trajectory or export_fmt is not None
             or picture_fmt is not None)
    scan = modes = None
    first_pass: Callable[[Motions], None] | None = None
    if r.chunk is not None and not whole:
        from pkmcheck.timed import PathModes
        from pkmcheck.validate.stream import ScanStream

        scan, modes = ScanStream(), PathModes()

        def first_pass(motions: Motions) -> None:
            assert scan is not None and modes is not None
            scan.add(motions)
            modes.add(motions)
    used: list[MachineSetup] = []

    def run(on: MachineSetup, sink: Callable[[Motions], None] | None = None
            ) -> InterpretedProgram:
        from pkmcheck.gcode.program import interpret

        used.append(on)
        return interpret(r.program, on, r.tools, name=r.name,
                         subroutine_dirs=r.subroutine_dirs,
                         subroutine_sources=r.subroutine_sources,
                         bound_settings=b.settings, partial=r.partial,
                         max_motions=bounds.get("max_motions", DEFAULT_MAX_MOTIONS),
                         max_lines=bounds.get("max_lines", DEFAULT_MAX_LINES),
                         # once set aside (a program interpreted again in one
                         # piece), the first pass's sink takes nothing more
                         sink=sink if sink is not None else (
                             first_pass if scan is not None else None),
                         chunk=r.chunk or 0)

    program, described = _interpret_on(r.machine, r.offset, r.initial_position,
                                       len(r.program), run)
    source_of_start = (
        r.initial_position_from if r.initial_position is not None
        else "the machine description"
    )
    from pkmcheck.validate.machine_numbers import parse_machine

    # the machine parsed once (resolved, its mechanism built): the validation, the
    # trajectory and the picture all read this one
    machine = parse_machine(described)
    # the controller's limits, read once: the INI's, else the machine's own
    dynamics, notices = _dynamics_for(machine.description, r.ini, r.ini_name)
    timed = r.ini is not None or machine.description.dynamics is not None
    if scan is not None and scan.motions:
        if not _validates_in_chunks(described):
            # the chunked validation runs on the compiled planar enclosures only:
            # interpreted again in one piece (a program of more than a chunk, on such a
            # machine)
            scan = None
            program = run(used[0])
        else:
            assert modes is not None
            modes.add(program.motions)
            if timed and modes.merges(dynamics):
                # the segments G64 Q merges the motions in are found over the whole
                # program (a chain may run across chunks): interpreted again in one
                # piece, then timed in windows of its segments
                scan = None
                program = run(used[0])
            else:
                # more than a chunk: the second pass validates each chunk as it comes,
                # and times it when the check is timed
                program, report = _in_chunks(r, run, used[0], scan, modes, program,
                                             machine, source_of_start, dynamics, notices,
                                             timed=timed)
                return CheckedProgram(program, report, None, None, None)

    from pkmcheck.validate import validate_program

    with _SHORT_SWITCH_INTERVAL:  # two threads of numpy calls: the GIL passed often
        beside = _TimingBeside(program, machine.description, dynamics, notices, timed=timed)

        def validated() -> Report:
            report = validate_program(
                program,
                machine,
                tolerance=tolerance,
                initial_position_source=source_of_start,
                workers=r.workers,
            )
            return _with_chords(report, program, tolerance, dynamics, beside.chains())

        if timed:
            # the timing ends last (its planner, then its peaks on a third thread, on a
            # 10⁶-line program about twice the validation's time): the validation runs
            # behind it, on a thread scheduled after it, from now on (the chords' wait
            # for the chain points, which this thread finds meanwhile)
            validating = _Beside(validated, "pkmcheck-validation", background=True)
            beside.find_chains()
            report = validating.result()
        else:
            report = validated()
        report = beside.added_to(report)
    traj = exported = image = None
    if program.refused:
        # a trajectory to run is never written for a program with refused lines: it would
        # not be the program's (the report still has the one it asks for)
        export_fmt = None
    if r.report_trajectory or r.trajectory or export_fmt is not None:
        from pkmcheck.trajectory import joint_trajectory, to_model

        traj = joint_trajectory(
            program.motions,
            machine,
            tolerance=tolerance,
            max_points=b.max_trajectory_points,
            # timed: the planner's time stamps and the joints' rates at each point
            dynamics=report.timing.dynamics if report.timing is not None else None,
        )
        if r.report_trajectory:
            report = report.model_copy(update={"trajectory": to_model(traj)})
        if export_fmt is not None:
            from pkmcheck.formats import export_trajectory

            exported = export_trajectory(traj, export_fmt.name)
    if picture_fmt is not None:
        from pkmcheck.formats import render_figure
        from pkmcheck.plot.pictures import program_figure

        image = render_figure(program_figure(report, program, machine), picture_fmt.name)
    return CheckedProgram(program, report, traj, exported, image)


def fit(request: PlacementRequest) -> Placement:
    """The placement search of ``request`` (:func:`pkmcheck.fit.fit_placement`): the G54
    offset (and rotation) at which its program runs with the largest margin, or the
    nearest one.

    Raises
    ------
    PkmcheckError
        For unusable input (the program, an offset); a program that fits nowhere is a
        result (``fits`` false).
    """
    from pkmcheck.fit import fit_placement

    r = request
    machine = r.machine
    if r.initial_position is not None:
        machine = machine_for_request(machine, initial_position=r.initial_position)
    return fit_placement(
        r.program, machine, r.tools, name=r.name, offset=r.offset, rotate=r.rotate,
        subroutine_dirs=r.subroutine_dirs, nearest=r.nearest, margin_wanted=r.margin,
        max_motions=r.budgets.max_motions, max_lines=r.budgets.max_lines,
        bound_settings=r.budgets.settings,
    )

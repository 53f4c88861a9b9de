"""``pkmcheck validate FILE``: certified validation of a program on a machine.

::

    pkmcheck validate FILE [--machine NAME|FILE] [--offset X,Y,Z] [--initial X,Y,Z]
                           [--tools FILE] [--tolerance MM]
                           [--trajectory OUT.json|OUT.csv|OUT.ngc] [--format text|json]
                           [--plot OUT.svg|OUT.png] [--violations] [--jobs N]
                           [--ini LINUXCNC.ini]

The text output lists *events* (consecutive motions that violate the same check on the
same joint, one line each); ``--violations`` lists every violation under its event.

``--offset X,Y,Z`` replaces the machine's G54 work offset: where the part zero is, in
machine coordinates, mm (see :func:`pkmcheck.pipeline.machine_for_request`).
``--initial X,Y,Z`` replaces the machine's initial position (machine coordinates, mm),
where the first motion is checked from.
``--ini FILE`` reads LinuxCNC's limits from its INI file and times the program as
LinuxCNC's planner runs it, checking the joints' velocities and accelerations against
their ``[JOINT_n]`` limits (docs/timing.md).
``--jobs N`` checks a large program's motions on N threads (default: every CPU the
process may use; a program under 131,072 motions uses one).

A line the interpreter refuses (an unknown code, a word it cannot use) does not cost the
report: it is an error of the report, printed ``FILE:LINE:COL: error: MESSAGE``, and the
program is checked before it and, when the line changed nothing (a single unknown G or
M code), after it; otherwise the report says which lines were not checked. No
``--trajectory`` file is written for such a program.

Exit status: 0 when the program is valid (warnings allowed), 1 when a violation of
severity error was found, a line was refused, or the program makes no motion (nothing
was checked), 2 for unusable input, a program included when no motion of it could be
checked (positioned errors on stderr).
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from pkmcheck.bounds import DEFAULT_CHUNK_MOTIONS
from pkmcheck.cli.common import (
    EXIT_OK,
    EXIT_VIOLATION,
    MAX_MOTIONS_SETTING,
    Subparsers,
    add_input_options,
    add_max_motions_option,
    add_subroutines_option,
    keep_freed_memory,
    read_input,
    read_tool_table,
    write_output,
)

if TYPE_CHECKING:
    from pkmcheck.report import Report
    from pkmcheck.request import CheckRequest

__all__ = ["FIT_SUGGESTION", "add_commands", "format_text"]

#: What the headline of a failing report suggests on the command line.
FIT_SUGGESTION = "pkmcheck fit finds where it fits (--nearest: the smallest move)"
#: ... when only Z is out of its travel.
Z_SUGGESTION = "no XY placement changes it: change the Z offset or the tool length"


def format_text(report: Report, source: str, *, violations: bool = False,
                suggestion: str = FIT_SUGGESTION) -> str:
    """The text form: a summary, one ``FILE:LINE:COL: error: MESSAGE`` line per refused
    line (and one for the lines not checked, if any), then one ``FILE:LINE:
    error|warning: KIND: MESSAGE`` line per event (consecutive motions failing the same
    check on the same joint, ``LINE`` its first line; the timed checks' events among
    them, with their window of time); with ``violations``, every violation indented under
    its event."""
    # loaded already: the report is one of its models
    from pkmcheck.checks import check_of
    from pkmcheck.report import VERDICT_TEXT, duration_text, lambda_text

    p, s = report.program, report.summary
    if report.verdict == "no_motion":
        return (f"{source}: {VERDICT_TEXT['no_motion']} (machine {report.machine.name}, "
                f"{p.lines} lines, 0 motions)\n")
    verdict = VERDICT_TEXT[report.verdict]
    # an inch program is easy to miss when every figure is in mm: say so up front
    inch = ", program in inches (G20; figures in mm)" if p.units == "inch" else ""
    out = [
        f"{source}: {verdict} on machine {report.machine.name}: {p.motions} motions, "
        f"{p.lines} lines{inch}, {p.length_mm:.3f} mm, {duration_text(p.duration_s)}; "
        f"{s.errors} error(s), {s.warnings} warning(s)",
    ]
    if report.headline is not None:
        # what is wrong and where in table terms, and what to do: before the figures
        if not any(e.severity == "error" and check_of(e.kind).leaves != "z_travel"
                   for e in report.events):
            suggestion = Z_SUGGESTION  # Z alone: no XY placement changes it
        out.append(f"  → {report.headline}; {suggestion}")
    if s.lam is not None and s.joints is not None and s.margin_mm is not None:
        j = s.joints
        out.append(
            f"  lambda [{lambda_text(s.lam[0])}, {lambda_text(s.lam[1])}]  "
            f"rho1 [{j['rho1'][0]:.3f}, "
            f"{j['rho1'][1]:.3f}]  rho2 [{j['rho2'][0]:.3f}, {j['rho2'][1]:.3f}]  rho3 "
            f"[{j['rho3'][0]:.3f}, {j['rho3'][1]:.3f}] mm  margin {s.margin_mm:.3f} mm"
        )
    if s.by_kind:
        out.append("  " + ", ".join(f"{k}: {v}" for k, v in sorted(s.by_kind.items())))
    if report.timing is not None:
        t = report.timing
        out.append(
            f"  timed (LinuxCNC's planner, {t.model.replace('_', ' ')}): "
            f"{duration_text(t.cycle_time_s)} "
            f"(constant feed: {duration_text(t.constant_feed_estimate_s)}), "
            f"{t.accelerating_s:.3f} s accelerating; {len(t.violations)} joint "
            "velocity/acceleration warning(s)"
        )
    for r in report.refused:
        out.append(f"{source}:{r.line}:{r.column}: error: {r.message}")
    if report.unchecked is not None:
        out.append(f"{source}:{report.unchecked.from_line}: error: {report.unchecked.message}")
    timed = report.timing.violations if report.timing is not None else []
    for e in report.events:
        out.append(f"{source}:{e.first_line}: {e.severity}: {e.kind}: {e.message}")
        if violations and e.t_start_s is not None:  # a timed event: its one violation
            out += [f"    {source}:{tv.line}: {tv.severity}: {tv.kind}: {tv.message} "
                    f"(t = {tv.t_start_s:.3f}–{tv.t_end_s:.3f} s)" for tv in timed
                    if (tv.kind, tv.axis, tv.motions) == (e.kind, e.axis, e.motions)]
        elif violations:
            for v in report.violations:
                if (v.kind, v.axis, v.limit) == (e.kind, e.axis, e.limit) and (
                    e.motions[0] <= v.motion <= e.motions[1]
                ):
                    out.append(f"    {source}:{v.line}: {v.severity}: {v.kind}: {v.message}")
    return "\n".join(out) + "\n"


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the system has one)."""
    import os

    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of threads ≥ 1, got {text!r}")
    return value


def _run_validate(args: argparse.Namespace) -> int:
    from pkmcheck.kinematics.interpreter_view import PRESET_NAMES
    from pkmcheck.pipeline import check
    from pkmcheck.request import Budgets, CheckRequest, read_args

    keep_freed_memory()
    values = read_args(args, "check")
    # a built-in machine by its name: the pipeline loads it, while it interprets a large
    # program; a machine file is read first, so that its errors come before the program's
    machine = values["machine"]
    if machine not in PRESET_NAMES:
        from pkmcheck.kinematics.machine import load_machine

        machine = load_machine(machine)
    export = picture = None
    if args.trajectory or args.plot:
        from pkmcheck.formats import format_from_path

        if args.trajectory:
            export = format_from_path(args.trajectory, "trajectory", "--trajectory")
        if args.plot:
            picture = format_from_path(args.plot, "plot", "--plot")
    tools = read_tool_table(values["tools"]) if values["tools"] else None
    ini_path = values["ini"]
    ini = read_input(ini_path, "--ini").decode("utf-8", errors="replace") if ini_path else None
    request = CheckRequest(
        program=read_input(args.file),
        machine=machine,
        name=args.file,
        tools=tools,
        offset=values["offset"],
        initial_position=values["initial_position"],
        initial_position_from="the --initial option",
        tolerance=values["tolerance"],
        export=export.name if export else None,
        picture=picture.name if picture else None,
        subroutine_dirs=args.subroutines,
        workers=args.jobs if args.jobs is not None else usable_cpus(),
        budgets=Budgets(max_motions=args.max_motions, settings=MAX_MOTIONS_SETTING),
        partial=True,
        ini=ini,
        ini_name=ini_path or "<ini>",
        chunk=args.chunk,
    )
    checked = check(request)
    if checked.exported is not None:
        write_output(args.trajectory, checked.exported, "--trajectory")
    elif args.trajectory:
        print(f"{args.file}: the joint trajectory is not written to {args.trajectory}: the "
              "program has refused lines", file=sys.stderr)
    if checked.picture is not None:
        write_output(args.plot, checked.picture, "--plot")
    report = checked.report
    if args.format == "json":
        sys.stdout.write(report.to_json() + "\n")
        # the refused lines also where an editor reads them, the JSON staying JSON
        for r in report.refused:
            print(f"{args.file}:{r.line}:{r.column}: error: {r.message}", file=sys.stderr)
    else:
        suggestion = FIT_SUGGESTION
        if args.nearest and report.verdict == "not_valid" and not report.refused:
            suggestion = _nearest_text(request, args.margin)
        sys.stdout.write(format_text(report, args.file, violations=args.violations,
                                     suggestion=suggestion))
        for n in report.notices:
            print(f"{args.file}:{n.line}: notice: {n.message}", file=sys.stderr)
    return EXIT_OK if report.ok else EXIT_VIOLATION


def _nearest_text(request: CheckRequest, margin: float) -> str:
    """``--nearest`` of a failing program: the smallest move that makes it valid, or why
    it fits nowhere."""
    from pkmcheck.cli.fit import moved_text
    from pkmcheck.kinematics.machine import load_machine
    from pkmcheck.pipeline import fit
    from pkmcheck.request import PlacementRequest

    # the machine as described: the report's has its zone's limits filled in, and the
    # search tells explicit limits from the useful zone
    machine = request.machine
    described = load_machine(machine) if isinstance(machine, str) else machine
    result = fit(PlacementRequest(
        program=request.program, machine=described, name=request.name,
        offset=request.offset, initial_position=request.initial_position,
        tools=request.tools, subroutine_dirs=request.subroutine_dirs, nearest=True,
        margin=margin,
    )).result
    if result.fits:
        return f"it fits {moved_text(result)}: {result.gcode}"
    return f"it fits nowhere on this machine: {result.reason}"


def add_commands(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """Register ``validate``."""
    p = sub.add_parser(
        "validate",
        help="prove every motion of a G-code program valid on a machine",
        description="Check every motion of FILE (the exact curves) against reach, joint "
        "limits, lambda bounds, singularities, Z travel and joint speeds. Exit 0 when "
        "valid, 1 on an error violation, a refused line or when there is no motion to "
        "check, 2 for unusable input (a program none of whose motions can be checked).",
    )
    p.add_argument("file", metavar="FILE", help="G-code program")
    add_input_options(p, ("machine", "offset", "initial_position", "tools"))
    add_subroutines_option(p)
    add_max_motions_option(p)
    add_input_options(p, ("ini", "tolerance"))
    p.add_argument(
        "--trajectory",
        metavar="OUT",
        help="write the joint trajectory to OUT.json, OUT.csv or OUT.ngc",
    )
    p.add_argument(
        "--format",
        choices=("text", "json"),
        default="text",
        help="report format on stdout (default: text)",
    )
    p.add_argument(
        "--plot",
        metavar="OUT",
        help="draw the toolpath on the machine to OUT.svg or OUT.png",
    )
    p.add_argument(
        "--violations",
        action="store_true",
        help="text format: list every violation under its event",
    )
    p.add_argument(
        "--jobs",
        type=_positive_int,
        metavar="N",
        help="threads for a large program's motions (default: every usable CPU)",
    )
    p.add_argument(
        "--chunk",
        type=_positive_int,
        metavar="N",
        default=DEFAULT_CHUNK_MOTIONS,
        help="validate a program of more than N motions in chunks of about N, in memory "
        f"bounded whatever its length, the same report (default {DEFAULT_CHUNK_MOTIONS:,}; "
        "not with --trajectory or --plot, which hold every motion)",
    )
    add_input_options(p, ("nearest", "margin"))
    p.set_defaults(handler=_run_validate)

"""``pkmcheck validate FILE``: certified validation of a program on a machine (ISSUE 4).

::

    pkmcheck validate FILE [--machine NAME|FILE] [--offset X,Y,Z] [--initial X,Y,Z]
                           [--tools FILE] [--tolerance MM]
                           [--trajectory OUT.json|OUT.csv|OUT.ngc] [--format text|json]
                           [--plot OUT.svg|OUT.png]

``--offset X,Y,Z`` replaces the machine's G54 work offset: where the part zero is, in
machine coordinates, mm (see :func:`pkmcheck.validate.machine_for_request`).
``--initial X,Y,Z`` replaces the machine's initial position (machine coordinates, mm),
where the first motion is checked from.

Exit status: 0 when the program is valid (warnings allowed), 1 when a violation of
severity error was found, 2 for unusable input (positioned errors on stderr).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pkmcheck.errors import OptionError
from pkmcheck.gcode.cli import read_tool_table
from pkmcheck.gcode.interpreter import interpret
from pkmcheck.kinematics.machine import load_machine
from pkmcheck.report import Report
from pkmcheck.trajectory import check_tolerance
from pkmcheck.validate import machine_for_request, parse_vector, validate_program
from pkmcheck.zone_cli import plot_format

__all__ = ["add_commands", "format_text", "trajectory_format"]

_TRAJECTORY_SUFFIXES = {".json": "json", ".csv": "csv", ".ngc": "gcode", ".nc": "gcode"}


def trajectory_format(path: str) -> str:
    """``"json"``, ``"csv"`` or ``"gcode"`` from a trajectory file name.

    Raises
    ------
    OptionError
        For another suffix.
    """
    fmt = _TRAJECTORY_SUFFIXES.get(Path(path).suffix.lower())
    if fmt is None:
        raise OptionError(
            "--trajectory", f"expected a file name ending in .json, .csv or .ngc, got {path!r}"
        )
    return fmt


def format_text(report: Report, source: str) -> str:
    """The text form: a summary, then ``FILE:LINE: error|warning: KIND: MESSAGE`` lines."""
    p, s = report.program, report.summary
    verdict = "valid" if report.ok else "NOT valid"
    out = [
        f"{source}: {verdict} on machine {report.machine.name}: {p.motions} motions, "
        f"{p.lines} lines, {p.length_mm:.3f} mm, {p.duration_s:.2f} s; "
        f"{s.errors} error(s), {s.warnings} warning(s)",
    ]
    if s.lam is not None and s.joints is not None and s.margin_mm is not None:
        j = s.joints
        out.append(
            f"  lambda [{s.lam[0]:.4f}, {s.lam[1]:.4f}]  rho1 [{j['rho1'][0]:.3f}, "
            f"{j['rho1'][1]:.3f}]  rho2 [{j['rho2'][0]:.3f}, {j['rho2'][1]:.3f}]  rho3 "
            f"[{j['rho3'][0]:.3f}, {j['rho3'][1]:.3f}] mm  margin {s.margin_mm:.3f} mm"
        )
    if s.by_kind:
        out.append("  " + ", ".join(f"{k}: {v}" for k, v in sorted(s.by_kind.items())))
    for v in report.violations:
        out.append(f"{source}:{v.line}: {v.severity}: {v.kind}: {v.message}")
    return "\n".join(out) + "\n"


def _keep_freed_memory() -> None:
    """Let glibc's malloc reuse freed blocks instead of returning them to the system.

    The interpreter and the validation allocate and free many arrays of megabytes; by
    default glibc maps each afresh (``mmap``) and unmaps it on free, and touching fresh
    pages costs more than the arithmetic on them (~0.4 s on 10⁶ lines). A one-shot CLI
    process loses nothing by keeping its freed memory until it exits. Elsewhere (no
    glibc) this does nothing.
    """
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return
    m_trim_threshold, m_mmap_threshold = -1, -3  # <malloc.h>
    mallopt(m_mmap_threshold, 32 * 1024 * 1024)  # glibc's maximum on 64-bit
    mallopt(m_trim_threshold, 1 << 30)


def _handle(args: argparse.Namespace) -> int:
    _keep_freed_memory()
    machine = load_machine(args.machine)
    offset = parse_vector(args.offset, "--offset") if args.offset else None
    initial = parse_vector(args.initial, "--initial") if args.initial else None
    if args.tolerance is not None:
        check_tolerance(args.tolerance, "--tolerance")
    fmt = trajectory_format(args.trajectory) if args.trajectory else None
    plot_fmt = plot_format(args.plot) if args.plot else None
    tools = read_tool_table(args.tools) if args.tools else None
    machine = machine_for_request(machine, offset=offset, initial_position=initial)
    try:
        data = Path(args.file).read_bytes()
    except OSError as exc:
        raise OptionError("FILE", f"cannot read {args.file}: {exc.strerror}") from None
    program = interpret(data, machine, tools, name=args.file)
    tolerance = 0.001 if args.tolerance is None else float(args.tolerance)
    report = validate_program(
        program,
        machine,
        tolerance=tolerance,
        initial_position_source="the --initial option" if initial else "the machine description",
    )
    if fmt is not None:
        from pkmcheck.trajectory import joint_trajectory, to_csv, to_gcode, to_json

        traj = joint_trajectory(program.motions, report.machine, tolerance=tolerance)
        text = {"json": to_json, "csv": to_csv, "gcode": to_gcode}[fmt](traj)
        try:
            Path(args.trajectory).write_text(text, encoding="utf-8")
        except OSError as exc:
            raise OptionError(
                "--trajectory", f"cannot write {args.trajectory}: {exc.strerror}"
            ) from None
    if plot_fmt is not None:
        from pkmcheck.plotting import render  # matplotlib: imported only to draw
        from pkmcheck.validation_plot import program_figure

        image = render(program_figure(report, program), "svg" if plot_fmt == "svg" else "png")
        try:
            Path(args.plot).write_bytes(image)
        except OSError as exc:
            raise OptionError("--plot", f"cannot write {args.plot}: {exc.strerror}") from None
    if args.format == "json":
        sys.stdout.write(report.to_json() + "\n")
    else:
        sys.stdout.write(format_text(report, args.file))
        for n in report.notices:
            print(f"{args.file}:{n.line}: notice: {n.message}", file=sys.stderr)
    return 0 if report.ok else 1


def add_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``validate`` on the ``pkmcheck`` parser."""
    p = sub.add_parser(
        "validate",
        help="prove every motion of a G-code program valid on a machine",
        description="Check every motion of FILE (the exact curves) against reach, joint "
        "limits, lambda bounds, singularities, Z travel and joint speeds. Exit 0 when "
        "valid, 1 on an error violation, 2 for unusable input.",
    )
    p.add_argument("file", metavar="FILE", help="G-code program")
    p.add_argument(
        "--machine",
        default="isotropic",
        metavar="NAME|FILE",
        help="preset name or machine file (default: isotropic)",
    )
    p.add_argument(
        "--offset",
        metavar="X,Y,Z",
        help="G54 work offset: the part zero in machine coordinates, mm",
    )
    p.add_argument(
        "--initial",
        metavar="X,Y,Z",
        help="initial machine position, machine coordinates, mm "
        "(default: the machine description's)",
    )
    p.add_argument("--tools", metavar="FILE", help="LinuxCNC tool table (lengths in mm)")
    p.add_argument(
        "--tolerance", type=float, metavar="MM", help="trajectory tolerance, mm (default 0.001)"
    )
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
    p.set_defaults(handler=_handle, error_source=None)

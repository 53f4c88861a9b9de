"""What one batch task runs on a Dask worker: ``pkmcheck validate`` on one program and
one machine, its report as the JSON ``pkmcheck validate --format json`` prints.

The function takes and returns plain picklable data (bytes, a machine description or a
preset's name, tuples): the worker may be on another host, so the program's text travels
with the task, never its path.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, NamedTuple

from pkmcheck.errors import PkmcheckError

if TYPE_CHECKING:
    from pkmcheck.kinematics.machine import MachineDescription

__all__ = ["PairResult", "check_pair"]


class PairResult(NamedTuple):
    """The outcome of one pair.

    Attributes
    ----------
    status
        The report's verdict (``valid``, ``not_valid``, ``no_motion``), or ``refused``
        when the program is unusable input (no report: ``message`` says why).
    ok
        Whether the program is valid on the machine.
    errors, warnings
        The report's counts (``None`` without a report).
    cycle_time_s
        The program's duration at its feeds and the machine's rapid rate, s.
    margin_mm
        The smallest distance of ρ1, ρ2 to their limits along the path, mm (negative
        when outside; ``None`` without a motion).
    message
        The headline of a failing report, or why the program was refused.
    report_json
        The report as ``pkmcheck validate --format json`` writes it (a final newline
        included), or ``None``.
    """

    status: str
    ok: bool
    errors: int | None
    warnings: int | None
    cycle_time_s: float | None
    margin_mm: float | None
    message: str
    report_json: str | None


def check_pair(source: bytes, program: str, machine: MachineDescription | str,
               offset: Sequence[float] | None, *, max_motions: int | None = None,
               max_lines: int | None = None,
               bound_settings: Mapping[str, str] | None = None) -> PairResult:
    """Validate ``source`` on ``machine`` as ``pkmcheck validate PROGRAM --machine M
    [--offset X,Y,Z] --format json`` does.

    Parameters
    ----------
    source
        The program's bytes.
    program
        Its path as the user named it: it names the program's lines in messages.
    machine
        A preset's name (loaded as ``validate`` loads it), or the description read from
        a machine file.
    offset : (3,), optional
        Replaces the G54 work offset, machine coordinates, mm.
    max_motions, max_lines, bound_settings
        The bounds on the program's work and what sets them, as
        :func:`pkmcheck.pipeline.check_program` takes them (``None``: the command line's
        defaults; the service gives its ``PKMCHECK_MAX_MOTIONS`` and ``_MAX_LINES``).

    Returns
    -------
    PairResult
        A report's figures, or ``refused`` with the first error of unusable input.
    """
    from pkmcheck.pipeline import check_program
    from pkmcheck.process import prefer_small_pages

    prefer_small_pages()  # the worker process runs pkmcheck's checks (a user's setting wins)
    try:
        checked = check_program(source, machine, name=program, offset=offset, partial=True,
                                workers=1, max_motions=max_motions, max_lines=max_lines,
                                bound_settings=bound_settings)
    except PkmcheckError as exc:
        return PairResult("refused", False, None, None, None, None, str(exc), None)
    report = checked.report
    return PairResult(
        report.verdict, report.ok, report.summary.errors, report.summary.warnings,
        report.program.duration_s, report.summary.margin_mm, report.headline or "",
        report.to_json() + "\n",
    )

"""The chords LinuxCNC runs in G64 Q, validated: where its interpreter merges nearly
collinear moves (:mod:`pkmcheck.planner.naivecam`), the machine follows the straight
segment from the chain's start to its last point, not the programmed points.

Every point of such a chord lies within Q of the programmed polyline (a plane through
it square to the chord cuts the polyline at a point within Q of the chord's line, hence
of it), but a check's margin may be smaller than Q: the chords are certified by the same
validation as the program (:func:`pkmcheck.validate.validate_program`), and what fails
on one is reported on the programmed motions it covers, at their lines.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pkmcheck.gcode.motions import InterpretedProgram, PathMode
    from pkmcheck.report import Report, Violation

__all__ = ["chord_violations"]


def chord_violations(program: InterpretedProgram, report: Report, *, tolerance: float,
                     startup_path: PathMode | None) -> list[Violation]:
    """The violations on the chords LinuxCNC runs in place of merged moves, each on the
    programmed motions it covers, none where the motion already has one of that kind and
    axis.

    Parameters
    ----------
    program
        The interpreted program (machine mm).
    report
        Its validation (the resolved machine, the violations found on the programmed
        motions).
    tolerance
        The trajectory tolerance, mm (as the program's validation).
    startup_path
        The controller's start-up mode ``(mode, P, Q)`` (``None``: the interpreter's).
    """
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.gcode.motions import InterpretedProgram
    from pkmcheck.planner.naivecam import naive_cam_segments
    from pkmcheck.timing import effective_feeds
    from pkmcheck.validate import validate_program

    motions = program.motions
    if len(motions) == 0:
        return []
    if startup_path is not None:
        motions = replace(motions, path_modes=(startup_path, *motions.path_modes[1:]))
    length = curves_from_motions(motions).length
    machine = report.machine
    queued = naive_cam_segments(motions, length,
                                effective_feeds(motions, machine.rapid_rate, length))
    if queued is None:
        return []
    # the chords: the segments of more than one part (a part: a move, or half an arc)
    # or of half an arc
    rows = len(queued.motions)
    halved = (np.bincount(queued.part_motion, minlength=len(motions)) > 1)[queued.part_motion]
    chords = np.flatnonzero((np.bincount(queued.part_row, minlength=rows) > 1)
                            | (np.bincount(queued.part_row, halved, minlength=rows) > 0))
    if chords.size == 0:
        return []
    seg = queued.motions
    taken = replace(
        seg, **{name: getattr(seg, name)[chords] for name in (
            "kind", "start", "end", "center", "plane", "direction", "turns", "feed",
            "inverse_time", "work_offset", "line")},
        xy_rotation=None if seg.xy_rotation is None else seg.xy_rotation[chords],
        call_site=None if seg.call_site is None else seg.call_site[chords],
        control=None if seg.control is None else seg.control[chords],
        weights=None if seg.weights is None else seg.weights[chords],
        path=None if seg.path is None else seg.path[chords],
        dwell=None, final_dwell=0.0)
    checked = validate_program(InterpretedProgram(motions=taken, lines=program.lines,
                                                  units=program.units),
                               machine, tolerance=tolerance)
    if not checked.violations:
        return []
    have = {(v.motion, v.kind, v.axis) for v in report.violations}
    out: list[Violation] = []
    for v in checked.violations:  # the few violations found, not the motions
        row = int(chords[v.motion])
        mine = np.flatnonzero(queued.part_row == row)
        lo, hi = queued.part_before[mine], queued.part_before[mine] + queued.part_share[mine]
        # the parts the stretch [s0, s1] of the chord runs over (by share of its length)
        over = mine[(hi >= v.s[0]) & (lo <= v.s[1])]
        first_line = int(motions.line[queued.part_motion[mine[0]]])
        last_line = int(motions.line[queued.part_motion[mine[-1]]])
        for part in over.tolist():
            m = int(queued.part_motion[part])
            if (m, v.kind, v.axis) in have:
                continue
            have.add((m, v.kind, v.axis))
            share = float(queued.part_share[part])
            s0 = (v.s[0] - float(queued.part_before[part])) / share if share > 0 else 0.0
            s1 = (v.s[1] - float(queued.part_before[part])) / share if share > 0 else 1.0
            out.append(v.model_copy(update={
                "motion": m, "line": int(motions.line[m]),
                "s": (min(max(s0, 0.0), 1.0), min(max(s1, 0.0), 1.0)),
                "message": f"{v.message} (on the chord LinuxCNC runs for lines "
                           f"{first_line}-{last_line}, merged in G64 Q)",
            }))
    return out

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
    from pkmcheck.planner.naivecam import as_lines, chain_points
    from pkmcheck.timing import effective_feeds
    from pkmcheck.validate import validate_program

    motions = program.motions
    if len(motions) == 0:
        return []
    if startup_path is not None:
        motions = replace(motions, path_modes=(startup_path, *motions.path_modes[1:]))
    machine = report.machine
    # the lengths count for G93's feeds only
    length = (curves_from_motions(motions).length if np.isfinite(motions.inverse_time).any()
              else np.zeros(len(motions)))
    feeds = effective_feeds(motions, machine.rapid_rate, length)
    chains = chain_points(motions, feeds)
    if chains is None:
        return []
    segment = chains.segment
    head = np.flatnonzero(np.concatenate([[True], segment[1:] != segment[:-1]]))
    tail = np.concatenate([head[1:] - 1, [segment.size - 1]])
    # the chords: the segments of more than one point, or of half an arc
    chords = np.flatnonzero((tail > head) | chains.halved[head])
    if chords.size == 0:
        return []
    first, last = head[chords], tail[chords]
    source = chains.owner[first]
    taken = as_lines(motions, source, chains.origin[first], chains.points[last],
                     feeds[source])
    checked = validate_program(InterpretedProgram(motions=taken, lines=program.lines,
                                                  units=program.units),
                               machine, tolerance=tolerance)
    have = {(v.motion, v.kind, v.axis) for v in report.violations}
    out: list[Violation] = []
    for v in checked.violations:  # the few violations found, not the motions
        k = int(v.motion)
        mine = np.arange(first[k], last[k] + 1)
        # each point's share of the chord: its move's length over theirs
        part = np.sqrt(((chains.points[mine] - chains.origin[mine]) ** 2).sum(axis=1))
        total = float(part.sum())
        share = part / total if total > 0 else np.full(mine.size, 1.0 / mine.size)
        lo = np.cumsum(share) - share
        # the points the stretch [s0, s1] of the chord runs over
        over = np.flatnonzero((lo + share >= v.s[0]) & (lo <= v.s[1]))
        first_line = int(motions.line[chains.owner[mine[0]]])
        last_line = int(motions.line[chains.owner[mine[-1]]])
        for j in over.tolist():
            m = int(chains.owner[mine[j]])
            if (m, v.kind, v.axis) in have:
                continue
            have.add((m, v.kind, v.axis))
            s0 = (v.s[0] - lo[j]) / share[j] if share[j] > 0 else 0.0
            s1 = (v.s[1] - lo[j]) / share[j] if share[j] > 0 else 1.0
            out.append(v.model_copy(update={
                "motion": m, "line": int(motions.line[m]),
                "s": (float(min(max(s0, 0.0), 1.0)), float(min(max(s1, 0.0), 1.0))),
                "message": f"{v.message} (on the chord LinuxCNC runs for lines "
                           f"{first_line}-{last_line}, merged in G64 Q)",
            }))
    return out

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

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pkmcheck.gcode.motions import InterpretedProgram, Motions, PathMode
    from pkmcheck.kinematics.machine import MachineDescription
    from pkmcheck.planner.naivecam import ChainPoints, ProgramChains
    from pkmcheck.report import Report, Violation

__all__ = ["ChordCheck", "chord_violations"]


def chord_violations(program: InterpretedProgram, report: Report, *, tolerance: float,
                     startup_path: PathMode | None, chains: ProgramChains | None = None
                     ) -> list[Violation]:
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
    chains
        The program's chain points in that mode, where the check has them already
        (:func:`pkmcheck.planner.naivecam.program_chains`); ``None``: found here.
    """
    check = ChordCheck(report.machine, tolerance=tolerance, startup_path=startup_path,
                       lines=program.lines, units=program.units)
    check.add(program.motions, report.violations, chains)
    return check.finish()


class ChordCheck:
    """The chords of a program's motions given in order, whole or chunk by chunk
    (:class:`pkmcheck.validate.stream.ChunkedValidation`), validated as they close.

    A chain still open at the end of a chunk (its last point the chunk's last motion)
    is carried into the next: its motions are scanned again there, from the chain's
    first point. The scan of a chain depends on nothing before its first point (LinuxCNC's
    canon starts a chain afresh after each flush: ``see_segment`` in ``emccanon.cc``), so
    the segments are those of the whole program's scan, each validated once.

    Parameters
    ----------
    machine
        The resolved machine.
    tolerance
        The trajectory tolerance, mm (as the program's validation).
    startup_path
        The controller's start-up mode ``(mode, P, Q)`` (``None``: the interpreter's).
    lines, units
        The program's line count and units (as its validation's).
    """

    def __init__(self, machine: MachineDescription, *, tolerance: float,
                 startup_path: PathMode | None, lines: int, units: str) -> None:
        self.machine = machine
        self.tolerance = tolerance
        self.startup_path = startup_path
        self.lines = lines
        self.units = units
        #: the carried motions (an open chain's, from its first point's motion), their
        #: first global index, and how many of their points end segments already checked
        self.carry: Motions | None = None
        self.carry_first = 0
        self.carry_done = 0
        self.count = 0  # motions given so far
        self.found: list[Violation] = []
        self.have: set[tuple[int, str, str | None]] = set()

    def add(self, motions: Motions, violations: list[Violation],
            chains: ProgramChains | None = None) -> None:
        """The next motions of the program, and the violations found on them (on them
        or earlier: a chord's violation is not repeated where its motion has one of
        that kind and axis); ``chains``: their chain points in the start-up mode, where
        the check has them already (:func:`pkmcheck.planner.naivecam.program_chains`;
        not read where a chain is carried into them)."""
        self.have.update((v.motion, v.kind, v.axis) for v in violations)
        first = self.count
        self.count += len(motions)
        if self.carry is not None:
            from pkmcheck.gcode.motions import concat_motions

            motions, first = concat_motions([self.carry, motions]), self.carry_first
            chains = None  # of the given motions alone, not of the carried ones before
        done, self.carry = self.carry_done, None
        self.carry_done = 0
        self._check(motions, first, done, closed=False, given=chains)

    def finish(self) -> list[Violation]:
        """The violations found on the chords, once every motion was given (the last
        chain closes at the program's end)."""
        if self.carry is not None:
            carry, self.carry = self.carry, None
            self._check(carry, self.carry_first, self.carry_done, closed=True)
        return self.found

    def _check(self, motions: Motions, first: int, done: int, *, closed: bool,
               given: ProgramChains | None = None) -> None:
        """Validate the chords of ``motions`` (global index of the first: ``first``)
        whose segments start at point ``done`` or later; unless ``closed``, carry the
        last chain if the motions end in it. ``given``: their chain points, where known."""
        from pkmcheck.gcode.motions import InterpretedProgram, motion_rows
        from pkmcheck.planner.naivecam import as_lines, program_chains
        from pkmcheck.validate import validate_program

        if len(motions) == 0:
            return
        machine = self.machine
        found = (given if given is not None
                 else program_chains(motions, machine.rapid_rate, self.startup_path))
        motions, feeds, chains = found.motions, found.feed_mm_min, found.chains
        if chains is None:
            return
        segment = chains.segment
        head = np.flatnonzero(np.concatenate([[True], segment[1:] != segment[:-1]]))
        tail = np.concatenate([head[1:] - 1, [segment.size - 1]])
        keep = head >= done
        if not closed and int(chains.owner[-1]) == len(motions) - 1:
            # the last chain may go on in the next motions: carried, from a first point
            # that starts a chain when scanned again (not an arc's second half: the scan
            # would take the arc's midpoint into that chain)
            h = head.size - 1
            while h > 0 and bool(chains.second[head[h]]):
                h -= 1
            start = int(chains.owner[head[h]])
            self.carry = motion_rows(motions, np.arange(start, len(motions)))
            self.carry_first = first + start
            # the points of the carried motions that end the segments checked here
            self.carry_done = int(head[-1] - np.searchsorted(chains.owner, start))
            keep[head.size - 1] = False
        # the chords: the segments of more than one point, or of half an arc
        chords = np.flatnonzero(((tail > head) | chains.halved[head]) & keep)
        if chords.size == 0:
            return
        first_point, last_point = head[chords], tail[chords]
        source = chains.owner[first_point]
        taken = as_lines(motions, source, chains.origin[first_point],
                         chains.points[last_point], feeds[source])
        checked = validate_program(InterpretedProgram(motions=taken, lines=self.lines,
                                                      units=self.units),
                                   machine, tolerance=self.tolerance)
        for v in checked.violations:  # the few violations found, not the motions
            self._spread(v, motions, chains, int(first_point[int(v.motion)]),
                         int(last_point[int(v.motion)]), first)

    def _spread(self, v: Violation, motions: Motions, chains: ChainPoints, lo_point: int,
                hi_point: int, first: int) -> None:
        """The violation ``v`` of the chord of points ``lo_point..hi_point``, on the
        programmed motions whose points its stretch runs over."""
        mine = np.arange(lo_point, hi_point + 1)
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
            local = int(chains.owner[mine[j]])
            m = first + local
            if (m, v.kind, v.axis) in self.have:
                continue
            self.have.add((m, v.kind, v.axis))
            s0 = (v.s[0] - lo[j]) / share[j] if share[j] > 0 else 0.0
            s1 = (v.s[1] - lo[j]) / share[j] if share[j] > 0 else 1.0
            self.found.append(v.model_copy(update={
                "motion": m, "line": int(motions.line[local]),
                "s": (float(min(max(s0, 0.0), 1.0)), float(min(max(s1, 0.0), 1.0))),
                "message": f"{v.message} (on the chord LinuxCNC runs for lines "
                           f"{first_line}-{last_line}, merged in G64 Q)",
            }))

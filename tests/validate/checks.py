"""Checks shared by the validation tests on custom machines: a motion against the
brute-force oracle whether or not it leaves the reach (:func:`check_motion`)."""

from __future__ import annotations

from pkmcheck.gcode.motions import InterpretedProgram, Motions
from pkmcheck.kinematics import MachineDescription
from pkmcheck.report import KINDS, Report
from pkmcheck.validate import validate_program
from tests.support.bruteforce import (
    make_motions,
    path_length,
    predicates,
    stretches,
    subtract,
)
from tests.validate.test_bruteforce import compare, feed_of, iso

#: Containment slack for random motions: the engine accepts violations shallower than
#: its decision band ε = 1e-9 (module docstring of pkmcheck.validate); at the crossing
#: angles of these motions that is a few nm of path at most.
SLACK_MM = 1e-5

ALL = tuple(KINDS)
NO_JOINTS = ("unreachable", "serial_singularity", "z_limit")


def validate(machine: MachineDescription, rows: list[dict[str, object]]) -> tuple[Report, Motions]:
    motions = make_motions(rows)
    return validate_program(InterpretedProgram(motions, (), len(rows), "mm"), machine), motions


def covers(
    report: Report, motions: Motions, i: int, kind: str, samples: int
) -> list[tuple[float, float]]:
    """Every true stretch of ``kind`` lies in a reported one (the no-miss half of
    :func:`compare`, for motions that also leave the reach). Inside a reported
    ``unreachable`` stretch the engine reports nothing else (the mechanism does not exist
    there; brute force's ν is clipped), so the truth is cut by those stretches first."""
    preds = predicates(report.machine, motions, i, feed_of(report.machine, motions, i))
    ell = path_length(motions, i)
    tol = SLACK_MM / ell if ell > 0 else 0.0
    got = [v.s for v in report.violations if v.motion == i and v.kind == kind]
    cut = sorted(v.s for v in report.violations if v.motion == i and v.kind == "unreachable")
    truth = [
        (a, b) for a, b in subtract(stretches(preds[kind], samples), cut) if b - a > 2 * tol
    ]
    for t0, t1 in truth:
        hit = [g for g in got if g[0] <= t0 + tol and g[1] >= t1 - tol]
        assert hit, (kind, (t0, t1), got)
    return truth


def check_motion(report: Report, motions: Motions, i: int, samples: int) -> None:
    """:func:`compare` on every kind where the legs reach; on a motion that leaves the
    reach, compare what brute force can judge and the coverage of the joint limits."""
    found = compare(report, motions, i, kinds=("unreachable",), samples=samples, slack_mm=SLACK_MM)
    if not found["unreachable"]:
        compare(report, motions, i, kinds=ALL, samples=samples, slack_mm=SLACK_MM)
        return
    compare(report, motions, i, kinds=NO_JOINTS, samples=samples, slack_mm=SLACK_MM)
    covers(report, motions, i, "joint_limit", samples)


#: A machine with narrow λ bounds and joint limits of its own, for arcs and helices.
WIDE = iso(joint_limits=((-120.0, 150.0), (-60.0, 220.0)), lambda_bounds=(0.6, 1.6))

"""The generic paving (:mod:`pkmcheck.validate.generic`) against the closed-form one: the
2-PRR with its compiled kernel hidden goes through the mechanism's interval hooks alone,
and must find the same violations, their ends within the 1 µm the report promises."""

from __future__ import annotations

import functools
import re
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.gcode import InterpretedProgram, interpret
from pkmcheck.gcode.motions import MotionKind
from pkmcheck.kinematics import MachineDescription, preset
from pkmcheck.mechanisms import Mechanism, Morphology, Prr2Mechanism, register_morphology
from pkmcheck.report import Report, Violation
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine
from tests.support.bruteforce import path_length
from tests.support.hidden import NoKernel

SAMPLES = Path(__file__).resolve().parents[2] / "samples"
ENTRY_TOL_MM = 1e-3


def _hidden(description: MachineDescription) -> Mechanism:
    return NoKernel(Prr2Mechanism.from_description(description))  # type: ignore[return-value]


register_morphology(Morphology("prr2-hidden", _hidden, legs=2, explicit_limits=False))


def _spans(report: Report) -> dict[tuple[int, str], tuple[float, float]]:
    """Per motion and kind, the hull of its stretches (the closed-form path reports one
    stretch per kind, the generic one per kind and joint)."""
    out: dict[tuple[int, str], tuple[float, float]] = {}
    for v in report.violations:
        a, b = out.get((v.motion, v.kind), (v.s[0], v.s[1]))
        out[(v.motion, v.kind)] = (min(a, v.s[0]), max(b, v.s[1]))
    return out


@functools.cache
def _both_paths(sample: str) -> tuple[InterpretedProgram, Report, Report]:
    """A sample on the isotropic 2-PRR, and its reports by the kernel and by the generic
    paving (the kernel hidden)."""
    machine = resolve_machine(preset("isotropic"))
    hidden = machine.model_copy(update={"morphology": "prr2-hidden"})
    program = interpret((SAMPLES / f"{sample}.ngc").read_text(), machine)
    return program, validate_program(program, machine), validate_program(program, hidden)


@pytest.mark.parametrize("sample", ["far-pocket", "arc-bulges-out", "lambda-crossing"])
def test_hidden_kernel_finds_the_same_stretches(sample: str) -> None:
    program, closed, generic = _both_paths(sample)
    assert not closed.ok and not generic.ok
    want, got = _spans(closed), _spans(generic)
    assert set(got) == set(want)
    for key, (a, b) in want.items():
        length = path_length(program.motions, key[0])
        c, d = got[key]
        assert abs(a - c) * length <= ENTRY_TOL_MM and abs(b - d) * length <= ENTRY_TOL_MM, key
    # the joints' range: sampled inner bounds inside the certified one
    assert generic.summary.joints is not None and closed.summary.joints is not None
    for name, (lo, hi) in generic.summary.joints.items():
        c_lo, c_hi = closed.summary.joints[name]
        assert c_lo - 1e-6 <= lo <= hi <= c_hi + 1e-6


def test_hidden_kernel_on_splines_with_cusps() -> None:
    # a G5 at rest at both ends (|M'| = 0 there) and one joining it: the joint speeds are
    # bounded without dividing by the path speed, and max_feed never promises more
    machine = resolve_machine(preset("isotropic"))
    hidden = machine.model_copy(update={"morphology": "prr2-hidden"})
    source = ("G21 G90 G17 G1 F1000 X0 Y0\nG5 X40 Y10 P0 Q0 I0 J0 F40000\n"
              "G5 I30 J0 P-30 Q10 X80 Y20\nG5 P0 Q0 X120 Y10\n")
    program = interpret(source, machine)
    closed = validate_program(program, machine)
    generic = validate_program(program, hidden)
    assert set(_spans(generic)) == set(_spans(closed)) and closed.violations
    for key, (a, b) in _spans(closed).items():
        length = path_length(program.motions, key[0])
        c, d = _spans(generic)[key]
        assert abs(a - c) * length <= ENTRY_TOL_MM and abs(b - d) * length <= ENTRY_TOL_MM, key
    held = {(v.motion, v.axis): v.max_feed for v in closed.violations}
    for v in generic.violations:
        assert v.max_feed is not None and v.max_feed <= held[(v.motion, v.axis)] * (1 + 1e-9)


#: A number as a report's message prints it (fmt: 4 decimals or 6 significant digits).
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]\d+)?")


@pytest.mark.parametrize("sample", ["far-pocket", "lambda-crossing"])
def test_hidden_kernel_says_what_the_kernel_says(sample: str) -> None:
    # both paths fill the check's one declared template (pkmcheck.checks): per motion,
    # kind and axis found by both, the same words, severity, limit and worst value
    _, closed, generic = _both_paths(sample)

    def first(report: Report) -> dict[tuple[int, str, str | None], Violation]:
        out: dict[tuple[int, str, str | None], Violation] = {}
        for v in report.violations:
            out.setdefault((v.motion, v.kind, v.axis), v)
        return out

    want, got = first(closed), first(generic)
    both = set(want) & set(got)
    kinds = {k for _, k, _ in both}
    assert len(kinds) >= (7 if sample == "far-pocket" else 2), kinds
    for key in both:
        a, b = want[key], got[key]
        words_a, words_b = (_NUMBER.sub("#", v.message.split(" (s = ")[0]) for v in (a, b))
        assert words_a == words_b, key
        assert (a.severity, a.limit) == (b.severity, b.limit), key
        if a.kind in ("joint_limit", "z_limit", "unreachable"):
            # both worst values are certified to 1e-6 of the quantity (the generic one by
            # branch and bound on the mechanism's boxes): they agree to twice that. Not
            # asked of the singularity checks: on far-pocket their generic searches end at
            # their budget (β, λ_1 and δ up to 6e-4 short of the certified ones, λ_2 near
            # 1e15), where the closed-form path bisects the edges of the reach apart;
            # there the generic worst is an inner bound (below)
            assert b.worst == pytest.approx(a.worst, rel=2e-6, abs=2e-6), key
        if a.kind != "joint_speed":  # never beyond the certified one
            lo, hi = sorted((a.limit, a.worst))
            assert lo - 1e-6 * (1 + abs(lo)) <= b.worst <= hi + 1e-6 * (1 + abs(hi)), key


def test_hidden_kernel_with_chunks_is_validated_in_one_piece() -> None:
    """The chunked validation runs on the compiled enclosures' setup: asked of a
    morphology without them (or a spatial one), the program is validated in one piece,
    and the report is the one without chunks."""
    from pkmcheck.pipeline import check_program

    machine = resolve_machine(preset("isotropic"))
    hidden = machine.model_copy(update={"morphology": "prr2-hidden"})
    text = (SAMPLES / "far-pocket.ngc").read_text()
    whole = check_program(text, hidden).report
    chunked = check_program(text, hidden, chunk=7).report
    assert not whole.ok
    assert chunked.model_dump() == whole.model_dump()


@pytest.mark.parametrize("sample", ["far-pocket", "lambda-crossing", "arc-bulges-out"])
def test_the_fast_pass_proves_lines_and_changes_no_report(
    sample: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the fast pass accepts only motions the paving finds nothing on, and the report is
    # the one of paving every motion, to the byte
    from pkmcheck.validate import generic

    program, _, with_fast = _both_paths(sample)
    seen: list[np.ndarray] = []
    fast = generic._fast

    def spy(run: generic._Run) -> np.ndarray:
        seen.append(fast(run))
        return seen[-1]

    monkeypatch.setattr(generic, "_fast", spy)
    hidden = with_fast.machine  # the resolved 2-PRR, its kernel hidden
    assert validate_program(program, hidden).model_dump_json() == with_fast.model_dump_json()
    accepted = seen[0]
    straight = program.motions.kind < MotionKind.ARC
    assert not accepted[~straight].any()
    assert accepted.any() == (sample != "far-pocket")  # its every motion is off the zone
    assert not accepted[[v.motion for v in with_fast.violations]].any()
    monkeypatch.setattr(generic, "_fast", lambda run: np.zeros(len(run.curves), dtype=bool))
    assert validate_program(program, hidden).model_dump_json() == with_fast.model_dump_json()

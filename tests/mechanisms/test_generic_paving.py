"""The generic paving (:mod:`pkmcheck.validate.generic`) against the closed-form one: the
2-PRR with its compiled kernel hidden goes through the mechanism's interval hooks alone,
and must find the same violations, their ends within the 1 µm the report promises."""

from __future__ import annotations

import functools
import re
from pathlib import Path

import pytest

from pkmcheck.gcode import InterpretedProgram, interpret
from pkmcheck.kinematics import MachineDescription, preset
from pkmcheck.mechanisms import Mechanism, Morphology, Prr2Mechanism, register_morphology
from pkmcheck.report import Report, Violation
from pkmcheck.validate import validate_program
from pkmcheck.zone import resolve_machine
from tests.support.bruteforce import path_length

SAMPLES = Path(__file__).resolve().parents[2] / "samples"
ENTRY_TOL_MM = 1e-3


class _NoKernel:
    """A 2-PRR that does not tell the validator its closed forms."""

    kernel = None

    def __init__(self, inner: Prr2Mechanism) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> object:
        return getattr(self._inner, name)


def _hidden(description: MachineDescription) -> Mechanism:
    return _NoKernel(Prr2Mechanism.from_description(description))  # type: ignore[return-value]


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
    # kind and axis found by both, the same words, severity and limit; the worst value
    # the generic path samples is an inner bound of the certified one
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
        lo, hi = sorted((a.limit, a.worst))
        if a.kind != "joint_speed":  # the generic worst lies between the limit and it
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

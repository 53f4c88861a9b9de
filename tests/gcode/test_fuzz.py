"""Whatever the input, the interpreter returns motions or raises GcodeError, quickly."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret
from pkmcheck.gcode.program import run
from pkmcheck.kinematics.machine import load_machine

ISO = load_machine("isotropic")

WORDS = ["G0", "G1", "G2", "G3", "G4", "G17", "G18", "G19", "G20", "G21", "G28", "G30", "G43",
         "G49", "G53", "G54", "G55", "G59.3", "G80", "G81", "G82", "G83", "G73", "G84", "G85",
         "G86", "G89", "G90", "G91", "G90.1", "G91.1", "G92", "G92.1", "G92.2", "G92.3", "G93",
         "G94", "G98", "G99", "G10 L2 P1", "G10 L20 P2", "M2", "M3", "M5", "M6", "M8", "T1",
         "S100", "(c)", ";x", "/", "%", "N5"]
LETTERS = "XYZIJKRFPQLH"
NUMBERS = st.one_of(
    st.integers(-1000, 1000).map(str),
    st.floats(-1e4, 1e4, allow_nan=False).map(lambda v: f"{v:.4f}"),
    st.sampled_from(["1e308", "NaN", "P1000000000", "-0", ".", "-.5", "1.2.3", "9" * 40]),
)


def check(data: bytes | str, *, fast: bool = True) -> None:
    t0 = time.perf_counter()
    diags = []
    try:
        p = run(data, ISO, None, name="fuzz", fast=fast)
    except GcodeError as exc:
        diags = list(exc.diagnostics)
    else:
        m = p.motions
        assert m.start.shape == (len(m), 3)
        assert np.all(np.isfinite(m.end))
    assert len(diags) <= 100
    for d in diags:
        assert d.line >= 1 and d.column >= 1 and d.message
    # no input makes the interpreter hang (a generous bound: interpreter speed is
    # benchmarks/bench_interpreter.py's)
    assert time.perf_counter() - t0 < 60.0


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=400))
def test_arbitrary_bytes(data: bytes) -> None:
    check(data)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.lists(st.one_of(st.sampled_from(WORDS),
                                   st.tuples(st.sampled_from(LETTERS), NUMBERS).map("".join)),
                         max_size=6).map(" ".join), max_size=30))
def test_word_soup_same_on_both_paths(lines: list[str]) -> None:
    data = ("G21 F100\n" + "\n".join(lines) + "\n").encode()
    check(data)
    try:
        a = run(data, ISO, None, fast=True)
    except GcodeError as exc:
        fast_errors = [d.format() for d in exc.diagnostics]
        with pytest.raises(GcodeError) as exc2:
            run(data, ISO, None, fast=False)
        assert [d.format() for d in exc2.value.diagnostics] == fast_errors
        return
    b = run(data, ISO, None, fast=False)
    assert len(a.motions) == len(b.motions)
    np.testing.assert_allclose(a.motions.end, b.motions.end, atol=1e-9)
    np.testing.assert_array_equal(a.motions.line, b.motions.line)


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=300))
def test_arbitrary_text(text: str) -> None:
    check(text)


def test_named_hostile_inputs() -> None:
    for data in [b"", b"\x00" * 1000, b"G1 X" + b"1" * 100_000 + b"\n", b"G0 X1e308\n",
                 b"G21 F1\nG2 X1 I0.5 P1000000000\n", b"G21 F1\nG3 X1 I0.5 P1e30\n",
                 b"G0 XNaN\n", b"\r" * 1000, b"\n" * 100_000, b"G21 F1\nG81 X1 R1 Z-1 L1e9\n",
                 b"G21 F1\nG83 X1 R1 Z-1000 Q0.000001\n", b"G0 X99999999999999999999999\n",
                 "G0 X1 (\u00e9t\u00e9)\nG0 Y\u00e9\n".encode(), "G0 X\ud800\n"]:
        check(data)
        check(data, fast=False)


def test_huge_turns_is_one_motion_within_the_bound() -> None:
    p = interpret(b"G21 F1\nG2 X1 I0.5 P1000000\nM2\n", ISO)
    assert p.motions.turns.tolist() == [999_999]
    # the turns count against the bound on motions before the arc is made
    with pytest.raises(GcodeError) as exc:
        interpret(b"G21 F1\nG2 X1 I0.5 P1000000000\nM2\n", ISO)
    d = exc.value.diagnostics[0]
    assert (d.line, d.column) == (2, 12) and "more than 50,000,000 motions" in d.message
    with pytest.raises(GcodeError) as exc:
        interpret(b"G21 F1\nG2 X1 I0.5 P1000\nM2\n", ISO, max_motions=999)
    assert exc.value.diagnostics[0].line == 2

"""The fast path's word reader: exact numbers, which lines are plain, chunk boundaries.

Every test here runs twice: on the compiled scan (``pkmcheck.gcode._wordscan``) and on
the numpy passes it replaces where no C compiler was there at install time; the last
tests of ``test_wordscan.py`` hold the two to the same tables on the corpus and on
random lines."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pkmcheck.errors import GcodeError
from pkmcheck.gcode import fast
from pkmcheck.gcode import words as words_module
from pkmcheck.gcode.fast import Source
from pkmcheck.gcode.motions import Motions
from pkmcheck.gcode.program import LOOKAHEAD, run
from pkmcheck.gcode.words import LETTERS, parse_words
from pkmcheck.kinematics.machine import load_machine
from tests.support.references import require

ISO = load_machine("isotropic")
COMPILED = words_module._compiled


def require_compiled() -> None:
    """Fail in CI, else skip, when the compiled scan was not built (setup.py builds it
    wherever a C compiler and Python's headers are: CI's machine has both)."""
    require(COMPILED is not None, "the compiled word scan pkmcheck.gcode._wordscan",
            "setup.py builds it when a C compiler and Python's headers are installed")


@pytest.fixture(autouse=True, params=["compiled", "numpy"])
def scan(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Each test on either scan."""
    if request.param == "numpy":
        monkeypatch.setattr(words_module, "_compiled", None)
    else:
        require_compiled()
    return str(request.param)


def words(text: bytes) -> tuple[np.ndarray, np.ndarray]:
    src = Source.from_bytes(text)
    n = src.nlines
    return parse_words(src.data, int(src.starts[0]), int(src.ends[n - 1]), src.starts)


def first_not_plain(text: bytes) -> int:
    bad = words(text)[1]
    hits = np.flatnonzero(bad)
    return int(hits[0]) if hits.shape[0] else len(bad)


def random_numbers(rng: np.random.Generator, count: int) -> list[str]:
    out = []
    for _ in range(count):
        nd = int(rng.integers(1, 16))
        digits = "".join(str(d) for d in rng.integers(0, 10, nd))
        dot = int(rng.integers(-1, nd + 1))  # -1: no dot
        body = digits if dot < 0 else digits[:dot] + "." + digits[dot:]
        sign = ["", "-", "+"][int(rng.integers(0, 3))]
        if len(sign + body) <= 16:
            out.append(sign + body)
    return out


@pytest.mark.parametrize("widest", [8, 16])
def test_numbers_are_the_doubles_float_reads(widest: int) -> None:
    # widest 8: every number of the chunk fits in one 64-bit word (the short way)
    rng = np.random.default_rng(7)
    numbers = random_numbers(rng, 20000) + [
        "0", "-0", "+0", "-0.0", ".5", "5.", "-.5", "+5.", "000000000000001",
        "123456789012345", "1234567890.12345", ".123456789012345", "-99999999.999999",
        "0.1", "0.3", "2.675", "9007199254740.99", "-12345678901.234",
    ]
    numbers = [v for v in numbers if len(v) <= widest]
    text = "".join(f"X{v}\n" for v in numbers).encode()
    table, bad = words(text)
    assert not bad.any()
    x = table[:, LETTERS.index("x")]
    expected = np.array([float(v) for v in numbers])
    # bit for bit, signed zeros included
    assert x.tobytes() == expected.tobytes()


@pytest.mark.parametrize(("line", "plain"), [
    (b"G1 X1.5 Y-2 Z+.25 F100", True),
    (b"x1y2z3", True),
    (b"N10 G1 X1", True),
    (b"  \t X1 \r", True),
    (b"", True),
    (b"X 1", True),  # blanks inside a word: LinuxCNC drops them (X1)
    (b"X1 2", True),  # X12, likewise
    (b"X1\t. 5", True),
    (b"X1-2", False),  # a sign inside a number
    (b"X--1", False),
    (b"X-", False),
    (b"X.", False),  # no digit
    (b"X1.2.3", False),
    (b"X1 X2", False),  # a letter twice
    (b"G1 N10 X1", False),  # N after another word
    (b"N1.5 X1", False),
    (b"N-1 X1", False),
    (b"G4 P1", False),
    (b"G1.5 X1", False),
    (b"G21", False),
    (b"X1 (comment)", True),  # comments LinuxCNC ignores are blanks
    (b"X1(c)Y2", True),
    (b"F100.0(Penetrate)", True),
    (b"(only a comment)", True),
    (b"X1 (a;b)", True),
    (b"X1 (MSG, hello)", False),  # a comment LinuxCNC acts on: the general path's
    (b"X1 (a, b)", False),  # any comma might be one
    (b"X1 (logClose)", False),
    (b"X1 (a (b) c)", False),  # nested: an error
    (b"X1 (abc", False),  # not closed: an error
    (b"X1 abc)", False),
    (b"X1(c)2", False),  # a number without a letter after the comment
    (b"X(c)1", False),
    (b"X1 ; comment", False),
    (b"M3 X1", False),
    (b"X1e3", False),
    (b"X1234567890123456", False),  # 16 digits
    (b"X-1234567890.12345", False),  # 17 characters
    (b"X1234567890.12345", True),  # 16 characters, 15 digits
])
def test_which_lines_are_plain(line: bytes, plain: bool) -> None:
    text = b"X0\n" + line + b"\nX1\n"
    assert first_not_plain(text) == (3 if plain else 1)


def test_blanks_inside_words_are_dropped() -> None:
    table, bad = words(b"X 1 . 5 Y1 2\nG 1 X - 2\n")
    assert bad.tolist() == [False, False]
    g, x, y = (LETTERS.index(c) for c in "gxy")
    assert table[0, x] == 1.5 and table[0, y] == 12.0
    assert table[1, g] == 1.0 and table[1, x] == -2.0


def test_everything_after_a_broken_line_is_left_to_the_general_path() -> None:
    # the table is only read up to the first line that breaks the structure
    text = b"X1\nY2\nX1-3\nY4\n"
    bad = words(text)[1]
    assert bad.tolist() == [False, False, True, True]


def test_comments_are_blanks_between_words() -> None:
    table, bad = words(b"G1 X1.5(c X9 Y9)Y-2\n(Y7)\nX3 (a) (b) Z4\n")
    assert bad.tolist() == [False, False, False]
    x, y, z = (LETTERS.index(c) for c in "xyz")
    assert table[0, x] == 1.5 and table[0, y] == -2.0
    assert np.isnan(table[1]).all()
    assert table[2, x] == 3.0 and table[2, z] == 4.0


COMMENTED = {
    "trailing": "\n".join(f"G1 X{i * 0.5:.3f} Y{(i % 7) * 0.25:.3f} F{600 + i} (step {i})"
                          if i % 3 else f"(only a comment {i})" for i in range(200)),
    "glued": "\n".join(f"G1 X{i}(c)Y{i % 5} F100.0(Penetrate)" for i in range(100)),
    "active": "\n".join([*(f"G1 X{i} Y1" for i in range(50)), "(MSG, hello)",
                         *(f"G1 X{i} Y2 (DEBUG,x)" for i in range(50))]),
    "nested": "\n".join([*(f"G1 X{i} Y1" for i in range(50)), "G1 X3 (a (b) c)"]),
    "unclosed": "\n".join([*(f"G1 X{i} Y1" for i in range(50)), "G1 X3 (abc"]),
    "stray": "\n".join([*(f"G1 X{i} Y1" for i in range(50)), "G1 X3 abc)"]),
    "split-number": "\n".join("G1 X1(c)2 Y1" for i in range(50)),
    "spaced": "\n".join(f"G1 X {i * 0.5:.3f} Y {(i % 7) * 0.25:.3f} F {600 + i}"
                        for i in range(200)),
    "in-number": "\n".join(f"G1 X1 . {i} Y - {i % 5}" for i in range(100)),
    "split": "\n".join(f"G1 X1 2 Y{i}" for i in range(100)),
    "tabs": "\n".join(f"G1\tX\t{i}\tY 1" for i in range(100)),
    "spaced-comment": "\n".join(f"N {i} G 1 X {i} (a b c) Y 1" for i in range(100)),
    "sign-inside": "\n".join([*(f"G1 X {i} Y 1" for i in range(50)), "G1 X1 -2"]),
}


@pytest.mark.parametrize("name", ["spaced", "in-number", "split", "tabs", "spaced-comment",
                                  "sign-inside", "glued", "trailing"])
def test_blanks_and_comments_read_as_rs274_reads_them(name: str) -> None:
    from tests.support.rs274 import check_against_rs274, feature_machine, feature_tools

    data = ("G21 G90 F500\n" + COMMENTED[name] + "\nM2\n").encode()
    expected = "rejected" if name == "sign-inside" else "accepted"
    assert check_against_rs274(data, feature_machine(), feature_tools(), f"{name}.ngc") == expected


@pytest.mark.parametrize("name", list(COMMENTED))
def test_commented_programs_run_as_on_the_general_path(name: str) -> None:
    # the same motions, notices (an active comment's) or first error as the general path
    data = ("G21 G90 F500\n" + COMMENTED[name] + "\nM2\n").encode()

    def outcome(fast: bool) -> object:
        try:
            r = run(data, ISO, None, fast=fast)
        except GcodeError as exc:
            return [(d.line, d.column, d.message) for d in exc.diagnostics]
        return [(n.line, n.message) for n in r.notices]

    general = outcome(False)
    assert outcome(True) == general
    if not (general and isinstance(general[0][1], int)):  # no error: the same motions too
        assert_same_motions(data)


@pytest.mark.parametrize("name", ["trailing", "glued", "spaced", "in-number", "split", "tabs",
                                  "spaced-comment"])
def test_commented_and_spaced_lines_take_the_fast_path(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    # what the fast path now reads must reach it: only the first line, M2 and the run
    # before it once fewer than LOOKAHEAD plain lines are left go through the general
    # interpreter, line by line (all of them did before)
    from pkmcheck.gcode.lines import LineInterpreter

    general: list[int] = []
    line_by_line = LineInterpreter.run_text_line

    def counted(self: LineInterpreter, text: str, lineno: int, *args: object) -> object:
        general.append(lineno)
        return line_by_line(self, text, lineno, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(LineInterpreter, "run_text_line", counted)
    data = ("G21 G90 F500\n" + COMMENTED[name] + "\nM2\n").encode()
    run(data, ISO, None)
    nlines = data.count(b"\n")
    assert general[0] == 1 and general[-1] == nlines
    assert len(general) <= LOOKAHEAD + 1  # of 100 lines or more


def test_a_word_rule_only_marks_its_own_line() -> None:
    table, bad = words(b"X1\nX2 X3\nY4\n")
    assert bad.tolist() == [False, True, False]
    assert table[2, LETTERS.index("y")] == 4.0


def assert_same_motions(data: bytes) -> None:
    a = run(data, ISO, None, fast=True).motions
    b = run(data, ISO, None, fast=False).motions
    assert len(a) == len(b)
    for name in ("kind", "plane", "direction", "turns", "line", "start", "end", "center",
                 "feed", "inverse_time", "work_offset"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def run_like_the_general_path(lines: list[str]) -> Motions:
    """The motions of ``G21 G90 F500``, ``G1`` and ``lines`` (a motion each), checked bit
    for bit against the general path's."""
    data = ("G21 G90 F500\nG1 " + "\n".join(lines) + "\nM2\n").encode()
    assert_same_motions(data)
    m = run(data, ISO, None).motions
    assert len(m) == len(lines)
    return m


#: The largest chunk in the tests of chunk boundaries (the mechanics do not depend on the
#: size: with the real fast.MAX_CHUNK, four times as many lines would take a minute).
MAX_CHUNK = 1 << 14


@pytest.fixture
def small_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fast, "MAX_CHUNK", MAX_CHUNK)


@pytest.mark.usefixtures("small_chunks")
@pytest.mark.parametrize("breaks", [(), (MAX_CHUNK - 1, MAX_CHUNK, MAX_CHUNK + 1),
                                    (1, 2 * MAX_CHUNK + 3)])
def test_long_runs_in_chunks_match_the_general_path(breaks: tuple[int, ...]) -> None:
    # more lines than one chunk, with lines the fast path does not read at and around
    # the chunk boundaries: the motions are the general path's, bit for bit
    n = 2 * MAX_CHUNK + 50
    k = np.arange(n)
    lines = [f"X{(i % 977) * 0.0625:.4f} Y{-(i % 631) * 0.125:.3f} Z{(i % 7) - 3}"
             for i in k.tolist()]
    for b in breaks:
        lines[b] = f"(here) {lines[b]}"
    for i in range(7, n - 1, 13):  # modal axes and feeds filled forward
        lines[i] = f"Y{i % 11}" if i % 2 else f"Z{i % 5} F{400 + i % 300}"
    lines[100] = "G3 X5 Y5 R10"
    lines[101] = "G1 X0 Y0"
    m = run_like_the_general_path(lines)
    assert m.end[n - 1].tolist() == [((n - 1) % 977) * 0.0625 + 0.0,
                                     -((n - 1) % 631) * 0.125, (n - 1) % 7 - 3.0]
    assert math.isclose(float(m.feed[5]), 500.0)
    # move 20 is "Z0 F420": X and Y as before, and the feed from there on
    assert m.end[20].tolist() == [*m.end[19].tolist()[:2], 0.0]
    assert m.feed[20] == m.feed[21] == 420.0


@pytest.mark.usefixtures("small_chunks")
@pytest.mark.parametrize("readers", [0, 1, 2, 3])
def test_reading_ahead_on_threads_changes_nothing(
    readers: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    # a program long enough for the reader threads: chunks read ahead (1 to 3 at once)
    # are used only for the lines asked next; runs broken at, before and after chunk
    # boundaries (the chunks read ahead are then other ranges and are dropped) give the
    # general path's motions
    import pkmcheck.gcode.program as program

    monkeypatch.setattr(program, "_READ_AHEAD_FROM", 1000 if readers else 10**9)
    monkeypatch.setattr(program, "_READERS", max(readers, 1))
    n = 5 * MAX_CHUNK + 77
    lines = [f"X{(i % 977) * 0.0625:.4f} Y{-(i % 631) * 0.125:.3f}" for i in range(n)]
    # chunks start at source lines 65, 193, 449, ..., 16321, 32705, 49089 (64 lines,
    # doubling to MAX_CHUNK; lines[k] is source line k + 1): a break at a chunk's first
    # line leaves the chunk read ahead unused
    for b in (448, 16320, 32704, 49088, 49090, 3 * MAX_CHUNK, 4 * MAX_CHUNK + 1):
        lines[b] = f"(here) {lines[b]}"
    lines[40_000] = "G0 X3 Y3"
    lines[40_001] = "G1 X1 Y1"
    m = run_like_the_general_path(lines)
    assert m.end[n - 1].tolist() == [((n - 1) % 977) * 0.0625, -((n - 1) % 631) * 0.125, 0.0]


# (the scan fixture holds across the examples, as it should: the fill reads no words)
@settings(max_examples=200, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.lists(st.one_of(st.none(), st.floats(-1e6, 1e6, allow_nan=False)), max_size=60),
    st.floats(-10, 10),
)
def test_forward_fill_carries_the_last_word(values: list[float | None], initial: float) -> None:
    # a column of the word table: NaN where the line has no such word; the modal value in
    # force is the last word before (or the state's value before the chunk)
    from pkmcheck.gcode.fast import _ffill

    column = np.array([np.nan if v is None else v for v in values], dtype=float)
    expected, held = [], initial
    for v in values:
        held = held if v is None else v
        expected.append(held)
    assert _ffill(column, initial).tolist() == expected


"""A program validated in chunks gets the report of the whole program, to the byte.

The chunks are made tiny (7 motions, a few hundred on the larger corpus programs) so
that every part of the merge runs many times: violations and events across chunk
boundaries, the fast pass's grid (the whole program's), the summary's candidates kept
across chunks, the two sums. The interpreter's chunks are the whole program's motions,
in order.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pkmcheck.errors import LimitError
from pkmcheck.gcode.motions import Motions
from pkmcheck.gcode.program import interpret
from pkmcheck.kinematics.interpreter_view import preset_setup
from pkmcheck.pipeline import check_program
from pkmcheck.validate.stream import PairwiseSum

CORPUS = Path(__file__).resolve().parents[3] / "shared" / "gcode-corpus"

#: corpus programs and the chunk each is cut in: short ones in 7 motions; ones above the
#: fast pass's 512 motions (its grid then spans chunks) in a few hundred
CASES = [
    ("bcnc__sample.gcode", "isotropic", 7),
    ("bcnc__sample.gcode", "biglide", 7),
    ("linuxcnc__arcspiral.ngc", "biglide", 7),
    ("mattvenn-cad__polarplotterbd.ngc", "isotropic", 7),
    ("camotics__vcarve.ngc", "biglide", 499),
    ("cncjs__tball-pocket.gcode", "isotropic", 4099),
]


def _reports(source: bytes | str, machine: str, chunk: int) -> tuple[str, str]:
    whole = check_program(source, machine, partial=True).report.to_json()
    parts = check_program(source, machine, partial=True, chunk=chunk).report.to_json()
    return whole, parts


@pytest.mark.parametrize(("name", "machine", "chunk"), CASES)
def test_corpus_reports_in_chunks_are_the_whole_programs(
    name: str, machine: str, chunk: int
) -> None:
    whole, parts = _reports((CORPUS / name).read_bytes(), machine, chunk)
    assert parts == whole


def test_the_interpreter_streams_every_motion_in_order() -> None:
    """A program of O-word subroutines and loops (the general path), 7 motions a chunk:
    the chunks are its motions, their call sites included."""
    data = (CORPUS / "linuxcnc__flowsnake.ngc").read_bytes()
    setup = preset_setup("isotropic")
    assert setup is not None
    whole = interpret(data, setup, partial=True)
    chunks: list[Motions] = []
    last = interpret(data, setup, partial=True, sink=chunks.append, chunk=7)
    parts = [*chunks, last.motions]
    assert len(chunks) > 100
    for field in ("kind", "start", "end", "center", "feed", "line", "turns", "direction"):
        joined = np.concatenate([np.asarray(getattr(p, field)) for p in parts])
        assert np.array_equal(joined, getattr(whole.motions, field), equal_nan=True), field
    assert last.notices == whole.notices and last.lines == whole.lines
    calls = [p.called_from(i) for p in parts for i in range(len(p))]
    assert calls == [whole.motions.called_from(i) for i in range(len(whole.motions))]


def test_a_chunked_report_has_stretches_across_chunk_ends() -> None:
    """Lines out of the isotropic machine's table and back, 7 motions a chunk: the
    violations of consecutive motions on both sides of a chunk's end form one event, as
    in the whole program."""
    moves = "".join(f"G1 X{250 if i % 2 else -250} Y{i - 20}\n" for i in range(40))
    program = f"G21 G90 G0 X0 Y0 Z5\nG1 F2000\n{moves}M2\n"
    whole, parts = _reports(program, "isotropic", 7)
    assert parts == whole
    report = check_program(program, "isotropic", chunk=7).report
    assert not report.ok
    # events span motions of several chunks
    assert any(e.motions[1] - e.motions[0] >= 7 for e in report.events), report.events


def test_a_long_zigzag_keeps_the_rows_of_the_candidates_its_searches_may_pick() -> None:
    """60,000 lines of 120 mm across the table in chunks of 6,000: the first-round λ
    bounds of such lines are loose, so about 15 % of the motions are candidates of the
    summary's λ searches, more than the 4,096 a search refines; the chunks keep the rows
    of those it may still pick only, and the report is the whole program's."""
    lines = "".join(f"G1 X{60.0 if i % 2 else -60.0:.1f} Y{-60.0 + (i % 12000) * 0.01:.2f}\n"
                    for i in range(60_000))
    program = f"G21 G90 G17\nG0 X0 Y0 Z5\nG1 Z-1 F3000\n{lines}M2\n"
    whole, parts = _reports(program, "isotropic", 6000)
    assert parts == whole


def test_a_report_of_too_many_violations_is_refused_naming_its_bound() -> None:
    moves = "".join(f"G1 X{250 if i % 2 else -250} Y{i - 20}\n" for i in range(40))
    program = f"G21 G90 G0 X0 Y0 Z5\nG1 F2000\n{moves}M2\n"
    assert len(check_program(program, "isotropic", chunk=7).report.violations) > 5
    with pytest.raises(LimitError) as exc:
        check_program(program, "isotropic", chunk=7, max_violations=5,
                      bound_settings={"max_violations": "--max-violations"})
    assert exc.value.setting == "--max-violations" and exc.value.limit == 5
    assert "more than 5 violations" in str(exc.value), str(exc.value)


_MOVE = st.one_of(
    st.tuples(st.sampled_from(["G0", "G1"]), st.integers(-300, 300), st.integers(-300, 300),
              st.integers(-5, 5)).map(lambda t: f"{t[0]} X{t[1]} Y{t[2]} Z{t[3]}"),
    st.tuples(st.sampled_from(["G2", "G3"]), st.integers(-200, 200), st.integers(-200, 200),
              st.integers(20, 250)).map(lambda t: f"{t[0]} X{t[1]} Y{t[2]} R{t[3]}"),
    st.tuples(st.integers(-200, 200), st.integers(-200, 200), st.integers(-50, 50),
              st.integers(-50, 50)).map(lambda t: f"G5 I{t[2]} J{t[3]} P{-t[3]} Q{t[2]} "
                                                   f"X{t[0]} Y{t[1]}"),
)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(moves=st.lists(_MOVE, min_size=1, max_size=40),
       machine=st.sampled_from(["isotropic", "biglide"]),
       chunk=st.integers(1, 9), feed=st.sampled_from([300, 5000, 40000]))
def test_generated_reports_in_chunks_are_the_whole_programs(
    moves: list[str], machine: str, chunk: int, feed: int
) -> None:
    """Random lines, arcs and splines reaching in and out of the table (refused arcs
    too: a report with its refused lines), in chunks of 1 to 9 motions."""
    program = f"G21 G90 G17 F{feed}\nG0 X0 Y0 Z2\n" + "\n".join(moves) + "\nM2\n"
    try:
        whole, parts = _reports(program, machine, chunk)
    except Exception as exc:  # a program without a checkable motion: the same error
        with pytest.raises(type(exc)):
            check_program(program, machine, partial=True, chunk=chunk)
        return
    assert parts == whole


@settings(max_examples=40, deadline=None)
@given(n=st.integers(0, 5000), cuts=st.lists(st.integers(0, 5000), max_size=6),
       seed=st.integers(0, 2**32 - 1))
def test_pairwise_sum_in_pieces_is_numpys_sum(n: int, cuts: list[int], seed: int) -> None:
    rng = np.random.default_rng(seed)
    values = rng.random(n) * 10.0 ** rng.uniform(-4, 4, n)
    acc = PairwiseSum(n)
    edges = sorted({0, n, *(c for c in cuts if c <= n)})
    for a, b in itertools.pairwise(edges):
        acc.add(values[a:b])
    assert acc.total() == float(values.sum())


def test_a_spatial_machine_asked_for_chunks_is_interpreted_in_one_piece() -> None:
    """The chunked validation runs on the planar enclosures: on the Orthoglide, a chunk
    size asked for interprets the program again in one piece (nothing streamed to the
    first pass's sink after it is set aside), the same report."""
    source = (CORPUS / "bcnc__sample.gcode").read_bytes()
    assert _reports(source, "orthoglide", 7)[1] == _reports(source, "orthoglide", 7)[0]

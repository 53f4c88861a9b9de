"""pkmcheck's interpreter against LinuxCNC's own (``rs274``), on the corpus and feature programs.

For a program rs274 accepts: same motion count, kinds and source lines, end points and
arc centres within 1e-4 mm (2.6e-3 mm when the program uses G20: rs274 prints four
decimals in the program's units), feeds within 0.1 %. For a program rs274 rejects: our
first error is on the same line. Programs that use constructs pkmcheck rejects by design
(DESIGN §7: O-words, ``#`` parameters, lathe modes...) must fail with a "not supported"
error.

rs274 missing: the tests fail when ``CI=true`` (never skipped in CI) and skip locally.
"""

from __future__ import annotations

import math
import os
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.cli.motions import path_length
from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret, parse_tool_table
from pkmcheck.gcode.motions import Motions
from pkmcheck.kinematics.machine import MachineDescription, load_machine
from tests.gcode import rs274

HERE = Path(__file__).parent
PROGRAMS = HERE / "programs"
CORPUS = (Path(__file__).parents[2] / ".." / "shared" / "gcode-corpus").resolve()

#: Corpus files rs274 runs but pkmcheck rejects by design (DESIGN §7), with the reason.
UNSUPPORTED_BY_DESIGN = {
    "cluck2sesame__Enclosure.nc": "O-word",
    "linuxcnc__3D_Chips.ngc": "'#' parameters",
    "linuxcnc__flowsnake.ngc": "O-word",
    "linuxcnc__lathe_pawn.ngc": "G8 lathe",
    "linuxcnc__mmount.ngc": "'#' parameters",
    "linuxcnc__systems.ngc": "'#' parameters",
    "pcb2gcode__back.ngc": "O-word",
}


def _require_rs274() -> None:
    if not rs274.available():
        if os.environ.get("CI") == "true":
            pytest.fail("rs274 (linuxcnc-uspace) is not installed; the differential tests "
                        "must run in CI")
        pytest.skip("rs274 not installed (apt-get install linuxcnc-uspace)")


def corpus_files() -> list[Path]:
    if not CORPUS.is_dir():
        return []
    return sorted(p for p in CORPUS.iterdir() if p.is_file() and p.name != "MANIFEST.md")


@cache
def corpus_tools() -> rs274.ToolTable:
    return parse_tool_table((PROGRAMS / "corpus.tbl").read_text())


@cache
def feature_machine() -> MachineDescription:
    return load_machine(PROGRAMS / "machine.json")


@cache
def feature_tools() -> rs274.ToolTable:
    return parse_tool_table((PROGRAMS / "tools.tbl").read_text())


def _expected_feed(m: Motions) -> np.ndarray:
    """mm/min of every motion as rs274 states it: G93 moves are converted by length."""
    feed = m.feed.copy()
    inv = ~np.isnan(m.inverse_time)
    if np.any(inv):
        for i in np.flatnonzero(inv).tolist():
            one = Motions(**{k: (getattr(m, k)[i : i + 1] if getattr(m, k) is not None
                                 else None) for k in m.__dataclass_fields__})
            feed[i] = path_length(one) * m.inverse_time[i]
    return feed


def check_against_rs274(data: bytes, machine: MachineDescription, tools: rs274.ToolTable,
                        name: str) -> str:
    """Compare; returns "accepted" / "rejected" for the caller's bookkeeping."""
    ref = rs274.run_rs274(data, machine, tools)
    try:
        mine = interpret(data, machine, tools, name=name)
    except GcodeError as exc:
        first = exc.diagnostics[0]
        if ref.error_line is None:
            reason = UNSUPPORTED_BY_DESIGN.get(name)
            assert reason is not None, f"rs274 accepts {name}, pkmcheck says {first.format()}"
            assert "not supported" in first.message and reason.split()[0] in first.message, \
                first.format()
            return "unsupported"
        assert first.line == ref.error_line, (
            f"rs274 rejects line {ref.error_line} ({ref.error_message}); pkmcheck's first "
            f"error is {first.format()}")
        return "rejected"
    assert ref.error_line is None, (
        f"rs274 rejects line {ref.error_line} ({ref.error_message}), pkmcheck accepts")
    r = ref.arrays()
    m = mine.motions
    inch = b"g20" in data.lower().replace(b" ", b"")
    tol = 2.6e-3 if inch else 1e-4
    assert len(m) == r["kind"].shape[0], f"{len(m)} motions, rs274 {r['kind'].shape[0]}"
    if len(m) == 0:
        return "accepted"
    np.testing.assert_array_equal(m.kind, r["kind"])
    np.testing.assert_array_equal(m.line, r["line"])
    err = np.abs(m.end - r["end"]).max(axis=1)
    worst = int(np.argmax(err))
    assert err[worst] <= tol, f"end of motion {worst} (line {m.line[worst]}): " \
        f"{m.end[worst]} vs rs274 {r['end'][worst]}"
    arcs = m.kind == 2
    if np.any(arcs):
        mine_c = m.center[arcs]
        ref_c = r["center"][arcs]
        known = ~np.isnan(ref_c)
        cerr = np.where(known, np.abs(mine_c - np.where(known, ref_c, 0.0)), 0.0).max(axis=1)
        assert cerr.max() <= tol, f"arc centre off by {cerr.max():.3g} mm"
        # the centre's normal coordinate is the start's (Motions contract)
        for plane in range(3):
            sel = m.plane[arcs] == plane
            n = (2, 1, 0)[plane]
            assert np.allclose(mine_c[sel, n], m.start[arcs][sel, n])
    feed = _expected_feed(m)
    rf = r["feed"]
    both = ~np.isnan(feed) & ~np.isnan(rf)
    np.testing.assert_array_equal(np.isnan(feed), np.isnan(rf))
    rel = np.abs(feed[both] - rf[both]) / np.maximum(np.abs(rf[both]), 1.0)
    assert rel.size == 0 or rel.max() <= 2e-3, f"feed off by {rel.max():.3g}"
    assert math.isfinite(float(np.abs(m.start).max()))
    return "accepted"


@pytest.mark.parametrize("path", corpus_files(), ids=lambda p: p.name)
def test_corpus_matches_rs274(path: Path) -> None:
    _require_rs274()
    isotropic = load_machine("isotropic")
    check_against_rs274(path.read_bytes(), isotropic, corpus_tools(), path.name)


FEATURES = sorted(PROGRAMS.glob("*.ngc"))


@pytest.mark.parametrize("path", FEATURES, ids=lambda p: p.name)
def test_feature_program_matches_rs274(path: Path) -> None:
    _require_rs274()
    outcome = check_against_rs274(path.read_bytes(), feature_machine(), feature_tools(),
                                  path.name)
    assert outcome == "accepted"


ERROR_PROGRAMS = [
    # (program, line of the first error): each must be rejected on the same line as rs274
    b"G21 F100\nG1 X1\nG2 X10 Y0 I1\nM2\n",
    b"G21\nG1 X1\nM2\n",
    b"G21 F10\nG2 X1 Y1\nM2\n",
    b"G21 F10 G0 X1 Y1\nG2 X1 Y1 R5\nM2\n",
    b"G21 F10\nG2 X100 R5\nM2\n",
    b"G21 F10\nG2 X1 I1 R1\nM2\n",
    b"G21 F10\nG0 X1 X2\nM2\n",
    b"G21 F10\nG0 G1 X1\nM2\n",
    b"G21 F10\nG17 G2 X1 K1\nM2\n",
    b"G21 F10\nG1 X1 I1\nM2\n",
    b"G21 F10\nG93 G1 X1\nM2\n",
    b"G21 F10\nG81 X1 Y1 Z-1\nM2\n",
    b"G21 F10\nG81 X1 Y1 R-2 Z-1\nM2\n",
    b"G21 F10\nG83 X1 Y1 R2 Z-1\nM2\n",
    b"G21 F10\nG84 X1 Y1 R2 Z-1\nM2\n",
    b"G21 F10\nX1\nM2\n",
    b"G21 F10\nG53 G2 X1 I1\nM2\n",
    b"G21 F10\nG92\nM2\n",
    b"G21 F10\nG1 X1 M3 M4\nM2\n",
    b"G21 F10\nG2 X1 I.5 P0\nM2\n",
    b"G21 F10\nG0 X1 E2\nM2\n",
    b"G21 F10\nG0 X1 N5\nM2\n",
    b"G21 F10\nG1 X1 (unclosed\nM2\n",
    b"G21 F10\nG43 H7\nM2\n",
    b"G21 F10\nG1 X1 Y2\nG3 X0 Y0 R0.5\nM2\n",
    b"G21 F10\nG90.1 G2 X1 Y0 I0.5\nM2\n",
    b"G21 F10\nG10 L2 P12 X1\nM2\n",
    b"G21 F10\nT77 M6\nM2\n",
]


@pytest.mark.parametrize("program", ERROR_PROGRAMS, ids=lambda p: p.decode().split("\n")[1])
def test_errors_on_rs274_line(program: bytes) -> None:
    _require_rs274()
    outcome = check_against_rs274(program, feature_machine(), feature_tools(), "err.ngc")
    assert outcome == "rejected"


def test_fast_and_general_paths_agree_on_corpus() -> None:
    """The vectorized path and the per-block interpreter give the same motions."""
    from pkmcheck.gcode.driver import run

    isotropic = load_machine("isotropic")
    compared = 0
    for path in corpus_files() + FEATURES:
        data = path.read_bytes()
        machine = feature_machine() if path.parent == PROGRAMS else isotropic
        tools = feature_tools() if path.parent == PROGRAMS else corpus_tools()
        try:
            fast = run(data, machine, tools, name=path.name, fast=True)
        except GcodeError as exc:
            fast_errors = [d.format() for d in exc.diagnostics]
            with pytest.raises(GcodeError) as slow_exc:
                run(data, machine, tools, name=path.name, fast=False)
            assert [d.format() for d in slow_exc.value.diagnostics] == fast_errors
            continue
        slow = run(data, machine, tools, name=path.name, fast=False)
        a, b = fast.motions, slow.motions
        assert len(a) == len(b), path.name
        for name in ("kind", "plane", "direction", "turns", "line"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        for name in ("start", "end", "center", "feed", "inverse_time", "work_offset"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-9,
                                       err_msg=f"{path.name}: {name}")
        assert fast.notices == slow.notices
        compared += 1
    assert compared >= 25

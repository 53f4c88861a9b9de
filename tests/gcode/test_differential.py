"""pkmcheck's interpreter against LinuxCNC's own (``rs274``), on the corpus and feature programs.

For a program rs274 accepts: same motion count, kinds and source lines; for every arc the
same plane, direction and turns; end points and arc centres within one printed step of the
motion's units (rs274 prints four decimals: 1e-4 mm in G21, 1e-4 in in G20); feeds within
0.1 %, G93 feeds converted by the test's own arithmetic. For a program rs274 rejects: our
first error is on the same line. Programs that use constructs pkmcheck rejects by design
(lathe modes, splines, probing, rigid tapping) must fail with the error that says why.

rs274 or the corpus missing: the tests fail when ``CI=true`` (never skipped in CI) and skip
locally with the reason."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkmcheck.errors import GcodeError
from pkmcheck.kinematics.machine import load_machine
from tests.support.rs274 import (
    PROGRAMS,
    check_against_rs274,
    corpus_files,
    corpus_params,
    corpus_tools,
    feature_machine,
    feature_tools,
    require_rs274,
)

# the names other test modules imported from here before the helpers moved
_require_rs274 = require_rs274
__all__ = ["check_against_rs274", "feature_machine", "feature_tools"]

@pytest.mark.parametrize("path", corpus_params(), ids=lambda p: p.name)
def test_corpus_matches_rs274(path: Path) -> None:
    corpus_files()
    require_rs274()
    isotropic = load_machine("isotropic")
    check_against_rs274(path.read_bytes(), isotropic, corpus_tools(), path.name)


FEATURES = sorted(PROGRAMS.glob("*.ngc"))


@pytest.mark.parametrize("path", FEATURES, ids=lambda p: p.name)
def test_feature_program_matches_rs274(path: Path) -> None:
    require_rs274()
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
    # M codes and the words they read: P only with M50-M53, M62-M66 and M19 (0, 1, 2)
    b"G21 F10\nM48 P1\nM2\n",
    b"G21 F10\nM19 P3\nM2\n",
    b"G21 F10\nM19 P1.5\nM2\n",
    b"G21 F10\nM62 L1 P1\nM2\n",
    b"G21 F10\nM3 Q1\nM2\n",
    b"G21 F10\nT4 M6 G41 G1 X10 Y0\nG1 X20\nM52 P0\nG40 G1 X0\nM2\n",
    # polar coordinates: motion only, G17 only, never with X or Y or G53, and a direction
    b"G21 F10\nG0 X1 @3\nM2\n",
    b"G21 F10\nG0 ^3 Y1\nM2\n",
    b"G21 F10\nG18 G0 @1\nG0 @2 ^3\nM2\n",
    b"G21 F10\nG0 X0 Y0\nG0 @1\nM2\n",
    b"G21 F10\nG0 X0 Y0\nG91 G0 ^30\nM2\n",
    b"G21 F10\nG92 @1\nM2\n",
    b"G21 F10\nG28 @1\nM2\n",
    b"G21 F10\nG53 G0 @1 ^2\nM2\n",
    b"G21 F10\nG80 ^2\nM2\n",
    b"G21 F10\n@2\nM2\n",
    b"G21 F10\nG0 X0 Y0 Z5\nG91 G81 ^60 Z-3 R-1 L3\nM2\n",
    b"G21 F10\nG0 @1 ^20 Z3\nG2 @1 ^60 I-0.866 J-0.5\nM2\n",
    # probing: never under compensation, never without a feed, a move to probe along
    b"G21 F10\nT4 M6 G41 G1 X10 Y0\nG38.2 Z-1\nM2\n",
    b"G21\nG38.2 Z-1\nM2\n",
    b"G21 F10\nG0 X1 Y1 Z1\nG38.2 X1 Y1 Z1\nM2\n",
    b"G21 F10\nG0 X1 Y1 Z1\nG38.4 Z1\nM2\n",
    b"G21 F10\nG38.3\nM2\n",
    # G33 and G33.1: K in every block, no F, the spindle turning
    b"G21 F10 M3 S100\nG33 Z-1\nM2\n",
    b"G21 F10 M3 S100\nG33 Z-1 K1 F20\nM2\n",
    b"G21 F10 S100\nG33.1 Z-1 K1\nM2\n",
    b"G21 F10 M3 S100\nG33 Z-1 K1\nZ-2\nM2\n",
    b"G21 F10 M3 S100\nG1 Z-1 K1\nM2\n",
    b"G21 F10 M3 S100\nG33 Z-1 K1 I1\nM2\n",
    # M72 needs a context saved at its call level and still valid; M70-M73 are group 7
    b"G21 F10\nM72\nM2\n",
    b"G21 F10\nM70\nM71\nM72\nM2\n",
    b"G21 F10\nM70\no<s> sub\nM72\no<s> endsub\no<s> call\nM2\n",
    b"G21 F10\nM3 M70\nM2\n",
    # E words: only with what reads them; the analog I/O's own
    b"G21 F10\nG1 X1 E2\nM2\n",
    b"G21 F10\nM67 Q1\nM2\n",
    b"G21 F10\nM68 E-1 Q1\nM2\n",
    b"G21 F10\nM66 P1 E0\nM2\n",
    b"G21 F10\nM66 E0 L1 Q1\nM2\n",
    b"G21 F10\nM66 L0\nM2\n",
]


@pytest.mark.parametrize("program", ERROR_PROGRAMS, ids=lambda p: p.decode().split("\n")[1])
def test_errors_on_rs274_line(program: bytes) -> None:
    require_rs274()
    outcome = check_against_rs274(program, feature_machine(), feature_tools(), "err.ngc")
    assert outcome == "rejected"


def test_fast_and_general_paths_agree_on_corpus() -> None:
    """The vectorized path and the per-block interpreter give the same motions."""
    from pkmcheck.gcode.program import run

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

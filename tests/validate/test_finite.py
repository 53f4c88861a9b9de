"""Nothing non-finite reaches a check or a report: motions holding an overflowed value
are refused at their line, never called valid."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pkmcheck.errors import GcodeError
from pkmcheck.gcode.motions import InterpretedProgram, MotionKind
from pkmcheck.kinematics import preset
from pkmcheck.report import lambda_text
from pkmcheck.validate import validate_program
from tests.support.bruteforce import make_motions

from .test_bruteforce import iso


def program(rows: list[dict[str, object]]) -> InterpretedProgram:
    motions = make_motions(rows)
    return InterpretedProgram(motions, (), len(rows), "mm")


OK = {"kind": MotionKind.LINE, "start": (0.0, 0.0, 0.0), "end": (1.0, 0.0, 0.0)}


@pytest.mark.parametrize(
    "bad",
    [
        {"end": (math.inf, 0.0, 0.0)},
        {"start": (1.0, -math.inf, 0.0)},
        {"end": (1.0, 0.0, math.nan)},
        {"feed": math.inf},
        {"inverse_time": math.inf},
        {"work_offset": (0.0, math.inf, 0.0)},
        # finite ends whose difference overflows: the path length is infinite
        {"start": (-1.7e308, 0.0, 0.0), "end": (1.7e308, 0.0, 0.0)},
        {"kind": MotionKind.ARC, "center": (math.nan, 0.0, 0.0), "direction": 1},
        {"kind": MotionKind.ARC, "center": (1.5, math.inf, 0.0), "direction": -1},
        {"feed": -math.inf},
    ],
)
def test_non_finite_motion_is_an_error_at_its_line(bad: dict[str, object]) -> None:
    row = {**OK, "start": (1.0, 0.0, 0.0), "end": (2.0, 0.0, 0.0), **bad}
    prog = program([OK, row])
    with pytest.raises(GcodeError) as err:
        validate_program(prog, iso())
    assert err.value.line == 2  # the second motion's line (make_motions numbers them 1..N)
    assert "not a finite number" in str(err.value)


@pytest.mark.parametrize("column", ["work_offset", "inverse_time", "feed"])
def test_a_column_kept_as_one_value_is_checked(column: str) -> None:
    # the interpreter keeps a column that does not change as one broadcast value; an
    # overflow there is in every motion, the first one is named
    import dataclasses

    motions = make_motions([OK, {**OK, "start": (1.0, 0.0, 0.0), "end": (2.0, 0.0, 0.0)}])
    shape = getattr(motions, column).shape
    bad = np.broadcast_to(np.full(shape[1:], math.inf), shape)
    prog = InterpretedProgram(dataclasses.replace(motions, **{column: bad}), (), 2, "mm")
    with pytest.raises(GcodeError) as err:
        validate_program(prog, iso())
    assert err.value.line == 1


def test_finite_program_still_validates() -> None:
    report = validate_program(program([OK]), iso())
    assert report.ok
    assert report.summary.lam is not None and all(math.isfinite(x) for x in report.summary.lam)


def test_lambda_text_near_a_singularity() -> None:
    """Above 1e6 the text says so instead of printing 15 digits; JSON keeps the number."""
    assert lambda_text(0.72624) == "0.7262"
    assert lambda_text(999_999.0) == "999999.0000"
    assert lambda_text(104321402494148.6) == ">1e6"
    assert lambda_text(1.49e-8) == "0.0000"
    m = preset("isotropic")
    assert np.isfinite(m.lambda_bounds).all()


def test_a_huge_finite_coordinate_is_refused_at_its_line_without_a_warning() -> None:
    """A straight move to X = 10^200 (finite; its length's square overflows) is refused
    at its line and column, and numpy's overflow inside the length computation stays
    silent: the answer is the error, not a RuntimeWarning first."""
    import warnings

    from pkmcheck.gcode import interpret

    machine = preset("isotropic")
    source = "G21 G90\nG1 X10 Y10 F100\nG1 X1" + "0" * 200 + "\nM2\n"
    parsed = interpret(source, machine)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(GcodeError) as err:
            validate_program(parsed, machine)
    assert err.value.diagnostics[0].line == 3

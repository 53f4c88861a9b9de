"""Program ↔ machine ↔ table: hand-derived values and round trips."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.frames import (
    ProgramFrame,
    carrier_sign,
    machine_to_program,
    machine_to_table,
    table_to_machine,
)
from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset

coords = st.floats(-1e3, 1e3, allow_nan=False)


def test_table_point_of_a_table_carrier() -> None:
    machine = preset("isotropic").model_copy(update={"table_origin": (300.0, 50.0)})
    assert carrier_sign(machine) == -1.0
    # moving the part +X moves the table -X
    np.testing.assert_allclose(machine_to_table(machine, np.array([[10.0, -5.0, 7.0]])),
                               [[290.0, 55.0]])
    tool = machine.model_copy(update={"carrier": "tool"})
    np.testing.assert_allclose(machine_to_table(tool, np.array([[10.0, -5.0]])), [[310.0, 45.0]])


def test_unresolved_machine_is_refused() -> None:
    machine = preset("isotropic").model_copy(update={"table_origin": None})
    with pytest.raises(ValueError, match="table_origin"):
        machine_to_table(machine, np.zeros((1, 2)))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(coords, coords), min_size=1, max_size=8),
       st.sampled_from(["table", "tool"]), coords, coords)
def test_table_round_trip(xy: list[tuple[float, float]], carrier: str, ox: float,
                          oy: float) -> None:
    machine = preset("isotropic").model_copy(
        update={"table_origin": (ox, oy), "carrier": carrier}
    )
    pts = np.array(xy)
    np.testing.assert_allclose(table_to_machine(machine, machine_to_table(machine, pts)), pts,
                               atol=1e-9)


def test_rotated_frame_by_hand() -> None:
    frame = ProgramFrame(np.array([100.0, 20.0, 3.0]), 90.0)
    # R(90°)(10, 0) + (100, 20) = (100, 30)
    np.testing.assert_allclose(frame.to_machine_xy(np.array([[10.0, 0.0]])), [[100.0, 30.0]],
                               atol=1e-12)
    np.testing.assert_allclose(frame.to_program_xy(np.array([[100.0, 30.0, 9.0]])),
                               [[10.0, 0.0]], atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(coords, coords), min_size=1, max_size=8), coords, coords,
       st.floats(-360, 360))
def test_program_round_trip(xy: list[tuple[float, float]], ox: float, oy: float,
                            rot: float) -> None:
    frame = ProgramFrame(np.array([ox, oy, 0.0]), rot)
    pts = np.array(xy)
    np.testing.assert_allclose(frame.to_program_xy(frame.to_machine_xy(pts)), pts, atol=1e-9)


def test_machine_to_program_undoes_the_interpreter() -> None:
    # each motion in its own frame: G55 shifted, G54 rotated by 30°
    machine = preset("isotropic")
    text = ("G21 G90\nG10 L2 P1 X10 Y5 R30\nG10 L2 P2 X-20 Y0\n"
            "G54 G0 X1 Y2 Z3\nG55 G0 X4 Y5 Z6\nM2\n")
    m = interpret(text, machine).motions
    got = machine_to_program(m, None, m.end)
    np.testing.assert_allclose(got, [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], atol=1e-9)
    np.testing.assert_allclose(machine_to_program(m, np.array([1, 0]), m.end[::-1]),
                               [[4.0, 5.0, 6.0], [1.0, 2.0, 3.0]], atol=1e-9)
    frame = ProgramFrame.of_motion(m, 0)
    np.testing.assert_allclose(frame.to_machine_xy(np.array([[1.0, 2.0]])), m.end[:1, :2],
                               atol=1e-9)

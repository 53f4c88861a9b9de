"""The machine parsed once (:class:`pkmcheck.mechanisms.parsed.Machine`): its frame is the
description's, and a consumer handed it computes what it computes from the description."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pkmcheck.frames import machine_to_table, table_to_machine
from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.mechanisms import Machine, machine_of
from pkmcheck.trajectory import joint_trajectory
from pkmcheck.validate import validate_program
from pkmcheck.validate.machine_numbers import make_setup, parse_machine
from pkmcheck.zone import resolve_machine

_POINTS = arrays(np.float64, (5, 2), elements=st.floats(-500.0, 500.0))


@pytest.mark.parametrize("carrier", ["table", "tool"])
@settings(max_examples=25, deadline=None)
@given(xy=_POINTS)
def test_the_frame_is_the_description_s_both_ways(carrier: str, xy: np.ndarray) -> None:
    description = resolve_machine(preset("biglide")).model_copy(update={"carrier": carrier})
    m = machine_of(description)
    p = m.to_table(xy)
    # the same doubles as the frame functions on the description, and back again
    assert np.array_equal(p, machine_to_table(description, xy))
    assert np.array_equal(m.to_machine(p), table_to_machine(description, p))
    np.testing.assert_allclose(m.to_machine(p), xy, atol=1e-9)


def test_parse_machine_resolves_once_and_keeps_a_machine() -> None:
    description = preset("isotropic")  # joint limits and table origin left to the zone
    m = parse_machine(description)
    assert isinstance(m, Machine) and parse_machine(m) is m
    assert m.description == resolve_machine(description)
    lo, hi = m.description.joint_limits or ((0.0, 0.0), (0.0, 0.0))
    assert m.limits.tolist() == [list(lo), list(hi), list(m.description.z_travel)]
    # the validator's numbers come from the Machine, the kernel's rails included
    st_ = make_setup(m)
    assert st_.table_origin is m.table_origin and st_.limits is m.limits


def test_a_parsed_machine_gives_the_description_s_report_and_trajectory() -> None:
    description = preset("biglide")
    m = parse_machine(description)
    text = "G21 G90 G0 X0 Y0 Z5\nG1 X30 Y10 F900\nG2 X60 Y10 I15 J0\nG1 X500 Y0\nM2\n"
    program = interpret(text, description)
    by_description = validate_program(program, description)
    by_machine = validate_program(program, m)
    assert by_description.violations  # X500 leaves the zone: the headline is drawn too
    assert by_machine.model_dump_json() == by_description.model_dump_json()
    a = joint_trajectory(program.motions, m.description)
    b = joint_trajectory(program.motions, m)
    assert np.array_equal(a.joints, b.joints, equal_nan=True) and np.array_equal(a.t_s, b.t_s)

"""One declaration of a check's inputs: every front end reads exactly the inputs of
:data:`pkmcheck.request.INPUTS`, by the same parsers, and the pipeline takes the request."""

from __future__ import annotations

import argparse

import pytest

from pkmcheck.cli.main import build_parser
from pkmcheck.errors import OptionError
from pkmcheck.kinematics.machine import preset
from pkmcheck.pipeline import check, check_program, fit
from pkmcheck.request import (
    INPUTS,
    Budgets,
    CheckRequest,
    PlacementRequest,
    inputs_of,
    read_args,
    read_form,
)
from pkmcheck_service.schemas import FitForm, FitRequest, ValidateForm, ValidateRequest

PROGRAM = "G21 G90\nG0 X0 Y0 Z2\nG1 X30 Y10 F600\nG2 X0 Y0 I-15 J-5\nM2\n"


def _names(route: str) -> set[str]:
    return {i.name for i in inputs_of(route)}  # type: ignore[arg-type]


def test_the_http_bodies_and_forms_have_the_declared_inputs_and_the_program() -> None:
    assert set(ValidateRequest.model_fields) == _names("check") | {"program"}
    assert set(ValidateForm.model_fields) == _names("check") | {"program"}
    # a fit's body and form hold ``ini`` (inherited) only to refuse it with a sentence:
    # the placement search does not time the program
    assert set(FitRequest.model_fields) == _names("fit") | {"program", "ini"}
    assert set(FitForm.model_fields) == _names("fit") | {"program", "ini"}
    # a JSON body's defaults are the declaration's
    for i in inputs_of("fit"):
        assert FitRequest.model_fields[i.name].default == i.default, i.name


def _options(command: str) -> set[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {flag for a in sub.choices[command]._actions for flag in a.option_strings}


@pytest.mark.parametrize(("command", "route", "extra"), [
    # validate takes --nearest and --margin for its suggestion; fit has no tolerance
    ("validate", "check", {"nearest", "margin"}),
    ("fit", "fit", set()),
])
def test_the_commands_options_are_the_declared_flags(command: str, route: str,
                                                     extra: set[str]) -> None:
    declared = {i.flag for i in INPUTS if i.flag and (route in i.routes or i.name in extra)}
    if command == "fit":
        declared.discard("--tolerance")
    assert declared <= _options(command)


def test_a_form_and_the_command_line_read_the_same_values_by_the_same_parsers() -> None:
    form = read_form({"offset": "[10, -2.5, 0]", "initial_position": "0,0,5",
                      "tolerance": "0.01", "nearest": "yes", "margin": " 2 "}, "fit")
    args = build_parser().parse_args(["fit", "p.ngc", "--offset", "10,-2.5,0", "--initial",
                                      "0,0,5", "--nearest", "--margin", "2"])
    cli = read_args(args, "fit")
    assert cli == {k: v for k, v in form.items() if k in cli}
    assert form["offset"] == (10.0, -2.5, 0.0) and form["margin"] == 2.0
    assert form["tolerance"] == 0.01 and form["nearest"] is True
    # absent fields are the declared defaults
    assert read_form({}, "check") == {i.name: i.default for i in inputs_of("check")}


@pytest.mark.parametrize(("fields", "name", "message"), [
    ({"offset": "1,2"}, "offset", "expected three numbers X,Y,Z in mm, got '1,2'"),
    ({"tolerance": "0"}, "tolerance", "expected a length of at least 0.0001 mm"),
    ({"trajectory": "maybe"}, "trajectory", "expected true or false, got 'maybe'"),
    ({"format": "pdf"}, "format", "expected json, csv, gcode (trajectory), svg or png"),
    ({"rotate": "1"}, "rotate", "unknown field"),  # a fit's field on a validation
])
def test_a_bad_form_field_is_named(fields: dict[str, str], name: str, message: str) -> None:
    with pytest.raises(OptionError) as caught:
        read_form(fields, "check")
    assert caught.value.option == name and message in caught.value.detail


@pytest.mark.parametrize(("argv", "option", "message"), [
    (["--initial", "1,2,x"], "--initial", "expected three numbers X,Y,Z in mm, got '1,2,x'"),
    # a form may send a JSON array's brackets, the command line X,Y,Z as it always took
    (["--offset", "[1,2,3]"], "--offset", "got '[1,2,3]'"),
    (["--tolerance", "1e-9"], "--tolerance", "at least 0.0001 mm, got 1e-09"),
])
def test_the_command_line_names_its_option(argv: list[str], option: str,
                                           message: str) -> None:
    args = build_parser().parse_args(["validate", "p.ngc", *argv])
    with pytest.raises(OptionError) as caught:
        read_args(args, "check")
    assert caught.value.option == option and message in caught.value.detail


def test_check_program_is_check_of_its_request() -> None:
    machine = preset("isotropic")
    request = CheckRequest(program=PROGRAM, machine=machine, offset=(-20.0, 5.0, 0.0),
                           tolerance=0.01, report_trajectory=True, export="csv")
    by_request = check(request)
    by_keywords = check_program(PROGRAM, machine, offset=(-20.0, 5.0, 0.0), tolerance=0.01,
                                report_trajectory=True, export="csv")
    assert by_request.report == by_keywords.report
    assert by_request.exported == by_keywords.exported is not None
    assert by_request.report.machine.work_offsets["G54"] == (-20.0, 5.0, 0.0)


def test_a_requests_budget_bounds_its_program() -> None:
    from pkmcheck.errors import GcodeError

    request = CheckRequest(program=PROGRAM, budgets=Budgets(max_motions=2,
                                                            settings={"max_motions": "N"}))
    bound = r":4:1: .*more than 2 motions by line 4 \(the bound is set by N:"
    with pytest.raises(GcodeError, match=bound):
        check(request)


def test_fit_of_a_placement_request_moves_the_part_into_the_zone() -> None:
    # 400 mm to the side is off the isotropic table; the search brings it back
    placement = fit(PlacementRequest(program=PROGRAM, machine=preset("isotropic"),
                                     offset=(400.0, 0.0, 0.0)))
    assert placement.result.fits and placement.result.report.ok
    assert placement.result.shift is not None and placement.result.shift[0] < -300.0

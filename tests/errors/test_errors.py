"""The error hierarchy: errors pickle whole, and the one translation of pydantic errors."""

from __future__ import annotations

import pickle

import pytest
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from pkmcheck.errors import (
    Diagnostic,
    GcodeError,
    MachineError,
    OptionError,
    PkmcheckError,
    SourceError,
    ToolTableError,
    from_validation_error,
)
from pkmcheck.kinematics import machine_from_mapping, preset

ERRORS: list[PkmcheckError] = [
    PkmcheckError("something is wrong"),
    MachineError("legs.0.length", "expected a positive length", source="m.json"),
    MachineError("", "not valid JSON"),
    OptionError("--offset", "expected three numbers"),
    GcodeError([Diagnostic(3, 7, "unknown word Q", "p.ngc"), Diagnostic(9, 1, "no M2")]),
    ToolTableError([Diagnostic(1, 2, "duplicate tool 1", "t.tbl")]),
]


@pytest.mark.parametrize("exc", ERRORS, ids=lambda e: type(e).__name__)
def test_errors_pickle_whole(exc: PkmcheckError) -> None:
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is type(exc)
    assert str(back) == str(exc)
    assert back.args == exc.args
    assert back.__dict__ == exc.__dict__
    if isinstance(exc, SourceError):
        assert isinstance(back, SourceError)
        assert back.diagnostics == exc.diagnostics and back.line == exc.line


class _Leg(BaseModel):
    model_config = ConfigDict(extra="forbid")
    length: float = Field(gt=0)


class _Doc(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    legs: list[_Leg] = []


def _error(data: object) -> ValidationError:
    validate = _Doc.model_validate_json if isinstance(data, bytes) else _Doc.model_validate
    with pytest.raises(ValidationError) as info:
        validate(data)  # type: ignore[operator]
    return info.value


def test_translation_names_the_field() -> None:
    err = from_validation_error(_error({"name": "a", "legs": [{"length": -1}]}))
    assert isinstance(err, OptionError)
    assert err.option == "legs.0.length"
    assert err.detail == "Input should be greater than 0"
    err = from_validation_error(_error({"legs": []}))
    assert (err.option, err.detail) == ("name", "this field is required")  # type: ignore[union-attr]
    err = from_validation_error(_error({"name": "a", "colour": 1}), unknown_field="no such field")
    assert (err.option, err.detail) == ("colour", "no such field")  # type: ignore[union-attr]
    err = from_validation_error(_error(b"{not json"), whole="body")
    assert err.option == "body" and err.detail.startswith("not valid JSON: ")  # type: ignore[union-attr]
    err = from_validation_error(
        _error({"legs": []}), field=lambda loc: "X_" + "_".join(map(str, loc))
    )
    assert str(err) == "option 'X_name': this field is required"


def test_machine_errors() -> None:
    err = from_validation_error(_error({"name": "a", "legs": [{}]}), machine_source="m.toml")
    assert isinstance(err, MachineError)
    assert str(err) == "m.toml: field 'legs.0.length': this field is required"
    data = preset("isotropic").model_dump(mode="json")
    data["colour"] = "red"
    with pytest.raises(MachineError) as info:
        machine_from_mapping(data, name="m.json")
    assert info.value.field == "colour" and "DESIGN" not in str(info.value)
    assert str(info.value).startswith("m.json: field 'colour': unknown field")

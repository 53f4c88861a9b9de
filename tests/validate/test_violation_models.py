"""The violations the validation writes from columns (without pydantic's per-object
validation) equal their validated selves, and the report's events, headline and counts
read from the writer's columns equal those read from the models."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pkmcheck import validate
from pkmcheck.events import group_events
from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.report import KINDS, Report, Violation
from pkmcheck.validate import make_report, validate_program
from pkmcheck.validate.layout import layout
from pkmcheck.validate.violations import fmt, violation_models
from pkmcheck.verdict import headline
from pkmcheck.violation_columns import ViolationList, columns_of
from pkmcheck.zone import resolve_machine

SAMPLES = Path(__file__).resolve().parents[2] / "samples"
#: far-pocket leaves the isotropic machine's zone with every kind but Z; then Z below
#: its travel (−150 mm)
PROGRAM = (SAMPLES / "far-pocket.ngc").read_bytes().replace(b"M30", b"G1 Z-160 F500\nM30")


@pytest.fixture(scope="module", params=["isotropic", "orthoglide"])
def validated(request: pytest.FixtureRequest) -> tuple[Report, list[Violation]]:
    """The report of :data:`PROGRAM` and the violations its writer handed on."""
    machine = resolve_machine(preset(request.param))
    written: list[list[Violation]] = []

    def keep(*args: Any, **kwargs: Any) -> Report:
        written.append(args[3])
        return make_report(*args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(validate, "make_report", keep)
        report = validate_program(interpret(PROGRAM, machine, name="p.ngc"), machine)
    return report, written[0]


@pytest.fixture
def report(validated: tuple[Report, list[Violation]]) -> Report:
    return validated[0]


def test_every_kind_is_written_as_its_validated_model(report: Report) -> None:
    expected = set(KINDS) if report.machine.name == "isotropic" else set(KINDS) - {"z_limit"}
    assert set(report.summary.by_kind) == expected
    # counted per kind in the order the kinds first come, errors apart
    assert list(report.summary.by_kind.items()) == list(Counter(
        v.kind for v in report.violations).items())
    assert report.summary.errors == sum(v.severity == "error" for v in report.violations)
    for v in report.violations:
        again = Violation.model_validate_json(v.model_dump_json(by_alias=True))
        assert again == v and again.model_dump_json() == v.model_dump_json()
        assert again.model_fields_set == v.model_fields_set
    # the whole report, validated from its JSON: equal objects, the same bytes
    parsed = Report.model_validate_json(report.to_json())
    assert parsed == report and parsed.to_json() == report.to_json()


def test_the_writers_columns_are_the_models(validated: tuple[Report, list[Violation]]
                                            ) -> None:
    """Events, headline and counts from the writer's columns and from the models alone
    (a plain list: its columns read from the models) are the same."""
    report, written = validated
    plain = list(written)
    assert isinstance(written, ViolationList) and not isinstance(plain, ViolationList)
    assert plain == report.violations
    a, b = columns_of(written), columns_of(plain)
    names = np.array(a.kinds, dtype=object)[a.kind]
    assert names.tolist() == np.array(b.kinds, dtype=object)[b.kind].tolist()
    assert names.tolist() == [v.kind for v in plain]
    for field in ("error", "axis", "motion", "line", "worst", "limit", "p_from", "p_to"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert group_events(plain) == group_events(written) == report.events
    z = report.summary.joints["rho3"] if report.summary.joints else None
    assert headline(plain, report.events, None, (-150.0, 150.0), z) == headline(
        written, report.events, None, (-150.0, 150.0), z)


def test_messages_of_every_row_in_both_number_forms() -> None:
    """Every margin row's message, with numbers printed ``%.4f`` and ``%.6g`` (below
    1e-3, from 1e6, negative), is its check's template filled by ``str.format``."""
    lay = layout()
    rows = np.repeat(np.arange(lay.n_sub), 4)
    n = rows.size
    kind = lay.kind_of_sub[rows]
    worst = np.tile([12.5, 4e-4, -2.5e6, 0.0], lay.n_sub)
    limit = np.tile([3.25, 1e7, -0.125, 1e-5], lay.n_sub)
    feed, held = np.full(n, 1200.0), np.tile([950.0, 1e-4, 3e6, 600.0], lay.n_sub)
    s0, s1 = np.linspace(0.0, 0.5, n), np.linspace(0.5, 1.0, n)
    points = np.arange(3.0 * n).reshape(n, 3)
    got = violation_models(lay, kind, rows, np.arange(n) + 7, np.arange(n), s0, s1, points,
                           points + 1.0, worst, limit, feed, held)
    for r, v in enumerate(got):
        check, margin = lay.checks[int(kind[r])], lay.margins[int(rows[r])]
        side = "" if check.sides is None or margin.side is None else check.sides[margin.side]
        what = check.message.format(
            axis=margin.axis, leg=int(margin.axis[-1]) if margin.axis else 2, side=side,
            worst=fmt(worst[r]), limit=fmt(limit[r]), bound=float(limit[r]),
            feed=fmt(feed[r]), max_feed=fmt(held[r]))
        speed = check.kind == "joint_speed"
        assert v == Violation.model_validate({
            "kind": check.kind, "severity": check.severity, "line": r + 7, "motion": r,
            "s": (s0[r], s1[r]), "from": tuple(points[r]), "to": tuple(points[r] + 1.0),
            "worst": worst[r], "limit": limit[r], "axis": margin.axis,
            "message": f"{what} (s = {s0[r]:.6f}..{s1[r]:.6f} of the motion)",
            "max_feed": held[r] if speed else None,
        })
        assert v.model_dump_json() == Violation.model_validate_json(v.model_dump_json()
                                                                    ).model_dump_json()

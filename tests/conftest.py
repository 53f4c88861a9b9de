"""Options of the whole suite."""

from __future__ import annotations

from collections.abc import Iterator

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--slow", action="store_true", default=False,
        help="run the long random runs in full (ten times the CI-sized examples)",
    )


@pytest.fixture(autouse=True, scope="session")
def _motions_have_no_jumps() -> Iterator[None]:
    """Every program any test interprets: each motion starts where the one before ended
    (``tests.support.chain``)."""
    from pkmcheck.gcode import program
    from tests.support.chain import chained_run

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(program, "run", chained_run(program.run))
        yield

"""Options of the whole suite."""

from __future__ import annotations

import compileall
import os
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--slow", action="store_true", default=False,
        help="run the long random runs in full (ten times the CI-sized examples)",
    )


def pytest_configure(config: pytest.Config) -> None:
    """Bytecode for the interpreters the suite starts, written once by the controller.

    The suite starts a few hundred Python processes beside its workers (servers and
    their worker pools, the CLI, LinuxCNC's driver, Dask's scheduler and workers, fresh
    interpreters for start-up checks), each importing the package. Under
    ``PYTHONDONTWRITEBYTECODE`` (where the environment sets it) each compiled every module from
    source again, some 0.8 s a process; the bytecode is compiled here once (``compileall``
    writes it whatever that setting, and an interpreter under it still reads it), and the
    workers and what they start write what is missing (``__pycache__`` is ignored by
    git)."""
    if hasattr(config, "workerinput"):  # a pytest-xdist worker: the controller did it
        return
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    for folder in ("src", "service", "tests"):
        compileall.compile_dir(ROOT / folder, quiet=1)


@pytest.fixture(autouse=True, scope="session")
def _motions_have_no_jumps() -> Iterator[None]:
    """Every program any test interprets: each motion starts where the one before ended
    (``tests.support.chain``)."""
    from pkmcheck.gcode import program
    from tests.support.chain import chained_run

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(program, "run", chained_run(program.run))
        yield

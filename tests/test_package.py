"""The package: its public API, and what importing the core loads."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys

import pytest

import pkmcheck


def test_every_public_name_is_its_home_module_object() -> None:
    assert sorted(pkmcheck.__all__) == sorted(["__version__", *pkmcheck._HOME])
    for name in pkmcheck.__all__:
        if name == "__version__":
            continue
        value = getattr(pkmcheck, name)
        home = importlib.import_module(pkmcheck._HOME[name])
        assert getattr(home, name) is value, name
        assert name in dir(pkmcheck)
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        pkmcheck.nothing_here  # noqa: B018


def test_the_api_checks_a_program() -> None:
    checked = pkmcheck.check_program("G21 G90\nG0 X10 Y5 Z2\nM2\n", pkmcheck.preset("isotropic"))
    assert isinstance(checked.report, pkmcheck.Report)
    assert checked.report.ok and checked.report.program.motions == 1
    with pytest.raises(pkmcheck.GcodeError):
        pkmcheck.interpret("G1 X1 Q\n", pkmcheck.preset("isotropic"))


def _loaded_after(code: str) -> set[str]:
    run = subprocess.run(
        [sys.executable, "-c", f"{code}\nimport sys\nprint('\\n'.join(sys.modules))"],
        capture_output=True, text=True, check=True, timeout=120,
    )
    return set(run.stdout.split())


#: Top-level modules the numeric core must not load: HTTP, plotting, argparse.
FORBIDDEN = {
    "argparse", "matplotlib", "fastapi", "starlette", "uvicorn", "httpx", "h11", "anyio",
    "multipart", "prometheus_client", "pkmcheck_service", "http",
}


def test_importing_the_core_loads_no_http_plotting_or_argparse() -> None:
    mods = _loaded_after(
        "import pkmcheck, pkmcheck.gcode, pkmcheck.kinematics, pkmcheck.zone, pkmcheck.validate"
        "\nimport pkmcheck.pipeline, pkmcheck.trajectory, pkmcheck.formats, pkmcheck.frames"
    )
    assert "pkmcheck.validate" in mods and "numpy" in mods  # the imports did run
    top = {m.split(".")[0] for m in mods}
    assert not top & FORBIDDEN, sorted(top & FORBIDDEN)
    assert not {m for m in mods if m.startswith(("pkmcheck.plot", "pkmcheck.cli"))}


def test_importing_the_package_loads_nothing_heavy() -> None:
    mods = _loaded_after("import pkmcheck\npkmcheck.__version__")
    assert not {"numpy", "pydantic", "scipy"} & mods


def test_a_small_validation_loads_only_what_it_uses() -> None:
    # cutter compensation, canned cycles, TOML, thread pools (large programs), the
    # trajectory and the export formats are loaded by the programs and options that
    # use them, not by every validation (each costs milliseconds of start-up)
    mods = _loaded_after(
        "import pkmcheck\n"
        "checked = pkmcheck.check_program('G21 G90\\nG0 X10 Y5 Z2\\nG1 X12 F600\\nM2\\n',"
        " pkmcheck.preset('isotropic'))\n"
        "assert checked.report.ok"
    )
    assert "pkmcheck.validate" in mods and "pkmcheck.gcode.program" in mods
    unused = {
        "pkmcheck.gcode.compensation.compensator", "pkmcheck.gcode.cycles", "tomllib",
        "concurrent.futures", "pkmcheck.trajectory", "pkmcheck.formats",
    }
    assert not unused & mods, sorted(unused & mods)
    # and the program that uses them loads them
    mods = _loaded_after(
        "import pkmcheck\n"
        "checked = pkmcheck.check_program('G21 G90\\nG0 X10 Y5 Z2\\nG42.1 D2\\nG1 X20 F600\\n"
        "G40\\nG81 X12 Y5 Z-1 R1 F100\\nG80\\nM2\\n', pkmcheck.preset('isotropic'))"
    )
    assert {"pkmcheck.gcode.compensation.compensator", "pkmcheck.gcode.cycles"} <= mods


def test_the_kinematics_package_names_are_their_home_module_objects() -> None:
    import pkmcheck.kinematics as kin

    for name in kin.__all__:
        assert getattr(kin, name) is getattr(importlib.import_module(kin._HOME[name]), name)
    assert sorted(kin.__all__) == sorted(kin._HOME)
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        kin.nothing_here  # noqa: B018


def test_interpreting_on_a_built_in_machine_loads_no_pydantic() -> None:
    # `pkmcheck motions` reads a preset's setup from its JSON: the interpreter needs
    # neither pydantic nor the machine's models (0.25 s of a 10⁶-line program's 0.82 s)
    mods = _loaded_after(
        "import sys\n"
        "from pkmcheck.cli.main import main\n"
        "open('p.ngc', 'w').write('G21 G90\\nG0 X10 Y5 Z2\\nG55 G1 X12 F600\\nM2\\n')\n"
        "assert main(['motions', 'p.ngc', '--summary']) == 0\n"
        "import os; os.remove('p.ngc')"
    )
    assert "pkmcheck.gcode.program" in mods and "numpy" in mods
    assert not {m for m in mods if m.startswith(("pydantic", "pkmcheck.kinematics.machine"))}


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="counts /proc/self/task")
def test_a_command_runs_without_blas_threads_unless_told() -> None:
    # numpy's OpenBLAS starts a spinning thread per core at import; the commands that
    # make no large products (all but fit and serve) ask for none, and a user's
    # setting is kept
    code = (
        "import os\n"
        "from pkmcheck.cli.main import main\n"
        "open('p.ngc', 'w').write('G21 G90\\nG0 X10 Y5 Z2\\nG1 X12 F600\\nM2\\n')\n"
        "assert main(['motions', 'p.ngc', '--summary']) == 0\n"
        "os.remove('p.ngc')\n"
        "print(os.environ['OPENBLAS_NUM_THREADS'], len(os.listdir('/proc/self/task')))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    for given, expected in ((None, "1 1"), ("2", "2 2")):
        if given is not None:
            env["OPENBLAS_NUM_THREADS"] = given
        run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, timeout=120, env=env)
        assert run.stdout.split("\n")[-2] == expected, run.stdout


def _hugepage_advice_after(code: str, given: str | None) -> str:
    """What numpy's huge-page switch was after ``code`` ran in a fresh interpreter (its
    private setter answers the value it replaces), ``NUMPY_MADVISE_HUGEPAGE`` set to
    ``given`` (``None``: unset)."""
    env = {k: v for k, v in os.environ.items() if k != "NUMPY_MADVISE_HUGEPAGE"}
    if given is not None:
        env["NUMPY_MADVISE_HUGEPAGE"] = given
    probe = (code + "\nfrom numpy._core import multiarray\n"
             "print(multiarray._set_madvise_hugepage(True))\n")
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True, timeout=120, env=env)
    return run.stdout.split("\n")[-2]


def test_a_command_turns_numpys_huge_page_advice_off_unless_told() -> None:
    # numpy advises huge pages on its large arrays, and a long program's first touches
    # then compact memory (pkmcheck.process); the commands turn it off, a user's
    # setting is kept
    code = (
        "import os\n"
        "from pkmcheck.cli.main import main\n"
        "open('h.ngc', 'w').write('G21 G90\\nG0 X10 Y5 Z2\\nG1 X12 F600\\nM2\\n')\n"
        "assert main(['motions', 'h.ngc', '--summary']) == 0\n"
        "os.remove('h.ngc')\n"
    )
    assert _hugepage_advice_after("import numpy", None) == "True"  # numpy's default here
    assert _hugepage_advice_after(code, None) == "False"
    assert _hugepage_advice_after(code, "1") == "True"


def test_a_worker_process_turns_the_advice_off_unless_told() -> None:
    code = "from pkmcheck.process import prefer_small_pages\nprint(prefer_small_pages())\n"
    assert _hugepage_advice_after(code, None) == "False"
    assert _hugepage_advice_after(code, "1") == "True"
    assert _hugepage_advice_after(code, "0") == "False"

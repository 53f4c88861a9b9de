"""The generic paving's cost (a morphology without compiled kernels), printed.

Validates, in process, the interpreter benchmark's surfacing program
(:func:`bench_interpreter.generate`, ``--lines`` lines) and the 28-line
``samples/pocket-mm.ngc`` on two machines the compiled kernels do not serve:

- ``skewed``: the toy morphology of the tests (``tests/mechanisms/toy.py``, two slides at
  60°), carrying the tool, joint limits ±100 mm;
- ``ppp-generic``: the ``ppp`` preset with its kernel hidden, so that the generic paving
  certifies it (``tests/mechanisms/test_generic_paving.py`` does the same to the 2-PRR).

For each it prints the median wall time of ``--repeat`` validations (the program
interpreted and the machine parsed once, before), with the generic fast pass and with it
turned off (every motion paved, the same report: checked here), and the violations
found.

    python benchmarks/bench_generic.py [--lines N] [--repeat K]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the toy lives in the tests

from bench_interpreter import generate
from tests.mechanisms.toy import toy_machine
from tests.support.hidden import NoKernel

from pkmcheck.gcode import interpret
from pkmcheck.kinematics import MachineDescription, preset
from pkmcheck.mechanisms import Mechanism, Morphology, PppMechanism, register_morphology
from pkmcheck.validate import generic, validate_program
from pkmcheck.validate.machine_numbers import parse_machine

REPO = Path(__file__).resolve().parents[1]


def _hidden_ppp(description: MachineDescription) -> Mechanism:
    return NoKernel(PppMechanism.from_description(description))  # type: ignore[return-value]


register_morphology(Morphology("ppp-generic", _hidden_ppp, legs=0, explicit_limits=True))


def _machines() -> dict[str, MachineDescription]:
    ppp = preset("ppp")
    return {
        "skewed": toy_machine(),
        "ppp-generic": ppp.model_copy(update={"morphology": "ppp-generic",
                                              "table_origin": (0.0, 0.0)}),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    programs = {
        f"surfacing, {args.lines:,} lines": generate(args.lines).decode(),
        "pocket-mm.ngc": (REPO / "samples" / "pocket-mm.ngc").read_text(),
    }
    fast = generic._fast

    def no_fast(run: generic._Run) -> np.ndarray:
        return np.zeros(len(run.curves), dtype=bool)

    print(f"{'machine':<12} {'program':<26} {'motions':>8} {'fast pass':>10} "
          f"{'no fast pass':>12} {'violations':>10}")
    for name, description in _machines().items():
        machine = parse_machine(description)
        for what, text in programs.items():
            program = interpret(text, description)
            times: dict[str, list[float]] = {"on": [], "off": []}
            reports: dict[str, set[str]] = {"on": set(), "off": set()}
            for _ in range(args.repeat):  # alternated
                for label, hook in (("on", fast), ("off", no_fast)):
                    generic._fast = hook  # type: ignore[assignment]
                    t = time.perf_counter()
                    report = validate_program(program, machine)
                    times[label].append(time.perf_counter() - t)
                    reports[label].add(report.model_dump_json())
            generic._fast = fast
            if reports["on"] != reports["off"]:
                raise SystemExit(f"{name}, {what}: the fast pass changed the report")
            on, off = (statistics.median(times[k]) * 1e3 for k in ("on", "off"))
            print(f"{name:<12} {what:<26} {len(program.motions):>8} {on:>7.1f} ms "
                  f"{off:>9.1f} ms {len(report.violations):>10}")

if __name__ == "__main__":
    main()

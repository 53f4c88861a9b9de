"""The cost per violation of writing a large report's violations and of assembling the
report from them, the numeric searches left out: the 1,000,000-line program of
``bench_interpreter.generate`` (a) as generated on the ``orthoglide`` preset (some 42,000
violations, written by the generic writer) and (b) placed ``G10 L2 P1 Y70`` on the planar
``isotropic`` preset (some 43,000 joint-limit violations, written by the closed-form
path's writer).

Each program is validated once with the writers' and the report's inputs kept; then, run
by run alternated, medians of CPU seconds printed per stage and per violation:

- the writer alone: ``write_violations`` with the worst-value search's result kept, and
  ``report_violations`` with the worst points and their quantities kept (the messages,
  the models, the entry and exit points);
- ``make_report``: the summary counts, the events and the headline.

    python benchmarks/bench_violation_report.py [--lines N] [--repeat K]
"""

from __future__ import annotations

import argparse
import gc
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_interpreter import generate

import pkmcheck.validate as validate
import pkmcheck.validate.spatial as spatial
import pkmcheck.validate.violations as violations
from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.zone import resolve_machine

Call = tuple[tuple[Any, ...], dict[str, Any], Any]


def _kept(calls: dict[str, Call], name: str, f: Callable[..., Any]) -> Callable[..., Any]:
    """``f``, keeping its first call's arguments and result as ``calls[name]``."""
    def run(*args: Any, **kwargs: Any) -> Any:
        out = f(*args, **kwargs)
        calls.setdefault(name, (args, kwargs, out))
        return out
    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    data = generate(args.lines)
    iso, orth = resolve_machine(preset("isotropic")), resolve_machine(preset("orthoglide"))
    calls: dict[str, Call] = {}
    write, report, make = spatial.write_violations, validate.report_violations, validate.make_report
    worst_points, point_quantities = violations.worst_points, violations.point_quantities
    spatial.write_violations = _kept(calls, "write", write)
    validate.report_violations = _kept(calls, "report", report)
    violations.worst_points = _kept(calls, "worst_points", worst_points)
    violations.point_quantities = _kept(calls, "point_quantities", point_quantities)
    try:
        validate.make_report = _kept(calls, "make (a)", make)
        validate.validate_program(interpret(data, orth, name="bench.ngc"), orth)
        validate.make_report = _kept(calls, "make (b)", make)
        validate.validate_program(interpret(b"G10 L2 P1 Y70\n" + data, iso, name="bench.ngc"),
                                  iso)
    finally:
        spatial.write_violations, validate.report_violations = write, report
        validate.make_report = make
    w_args, _, _ = calls["write"]
    worsts = w_args[3](w_args[0], w_args[2])  # the search, once
    violations.worst_points = lambda *_: calls["worst_points"][2]
    violations.point_quantities = lambda *_: calls["point_quantities"][2]
    r_args, r_kwargs, _ = calls["report"]
    stages: dict[str, Callable[[], object]] = {
        "(a) orthoglide write_violations": lambda: write(
            w_args[0], w_args[1], w_args[2], lambda *_: worsts, *w_args[4:]),
        "(a) orthoglide make_report": lambda: make(*calls["make (a)"][0], **calls["make (a)"][1]),
        "(b) isotropic report_violations": lambda: report(*r_args, **r_kwargs),
        "(b) isotropic make_report": lambda: make(*calls["make (b)"][0], **calls["make (b)"][1]),
    }
    n = {"(a)": len(calls["make (a)"][0][3]), "(b)": len(calls["make (b)"][0][3])}
    cpu: dict[str, list[float]] = {k: [] for k in stages}
    gc.collect()
    gc.disable()  # as validate_program runs
    try:
        for _ in range(args.repeat):
            for name, stage in stages.items():
                c0 = time.process_time()
                stage()
                cpu[name].append(time.process_time() - c0)
    finally:
        gc.enable()
        violations.worst_points, violations.point_quantities = worst_points, point_quantities
    print(f"lines: {args.lines:,}  violations: (a) {n['(a)']:,}  (b) {n['(b)']:,}  "
          f"(medians of {args.repeat} alternated runs, CPU)")
    for name in stages:
        c = statistics.median(cpu[name])
        print(f"  {name:36s} {c * 1e3:8.1f} ms  {c / n[name[:3]] * 1e6:6.2f} µs per violation")


if __name__ == "__main__":
    main()

"""Design sweeps: which leg length, rail placement and λ bounds give the largest useful
table with the most even speeds, and place the most programs.

- :mod:`.grid`: the ranges of parameters and the designs they make from base machines;
- :mod:`.evaluate`: one design's zone, inscribed square, λ ranges and fitted programs;
- :mod:`.pareto`: the non-dominated designs;
- :mod:`.sweep`: the designs evaluated on Dask, and the table;
- :mod:`.plot`: the Pareto front drawn (imports matplotlib: not re-exported here).
"""

from __future__ import annotations

from pkmcheck.design.evaluate import DesignResult, ProgramSet, evaluate_design, evaluate_designs
from pkmcheck.design.grid import (
    MAX_DESIGNS,
    PARAMETERS,
    Design,
    ParameterRange,
    build_designs,
    parse_range,
)
from pkmcheck.design.pareto import pareto_front
from pkmcheck.design.sweep import COLUMNS, Sweep, run_sweep

__all__ = [
    "COLUMNS",
    "MAX_DESIGNS",
    "PARAMETERS",
    "Design",
    "DesignResult",
    "ParameterRange",
    "ProgramSet",
    "Sweep",
    "build_designs",
    "evaluate_design",
    "evaluate_designs",
    "pareto_front",
    "parse_range",
    "run_sweep",
]

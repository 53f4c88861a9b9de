"""A sweep over designs on Dask, and its table.

:func:`run_sweep` sends the programs to every worker once, then one task per chunk of
designs (:func:`pkmcheck.design.evaluate.evaluate_designs`), and gathers the results in
the designs' order; :func:`pareto_front` marks the designs no other beats on both the
inscribed square's side and the λ ratio over it.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pkmcheck.arrays import BoolArray
from pkmcheck.design.evaluate import NO_PROGRAMS, DesignResult, ProgramSet, evaluate_designs
from pkmcheck.design.grid import Design
from pkmcheck.design.pareto import pareto_front

if TYPE_CHECKING:
    import distributed

__all__ = ["COLUMNS", "Sweep", "run_sweep"]

#: The columns of ``designs.csv``, in order (lengths mm, angles degrees, areas mm²).
COLUMNS = (
    "design", "base", "length1_mm", "length2_mm", "rail_distance_mm", "rail_bearing_deg",
    "rail2_x_mm", "rail2_y_mm", "rail_angle_deg", "lambda_min", "lambda_max", "status",
    "zone_side_mm", "square_side_mm", "square_center_x_mm", "square_center_y_mm", "square_area_mm2",
    "lambda_low", "lambda_high", "lambda_ratio", "lambda_workspace_low",
    "lambda_workspace_high", "programs_fit", "programs", "pareto",
)


@dataclass(frozen=True, eq=False)
class Sweep:
    """The results of a sweep, in the designs' order, and its Pareto front.

    Attributes
    ----------
    results
        One per design.
    front : (N,) bool
        The non-dominated designs (inscribed square's side against λ ratio), among
        those whose zone is verified.
    programs
        The names of the programs placed on every design.
    """

    results: tuple[DesignResult, ...]
    front: BoolArray
    programs: tuple[str, ...]

    @classmethod
    def of(cls, results: Sequence[DesignResult], programs: Sequence[str] = ()) -> Sweep:
        """The sweep of ``results``, its front computed among the designs whose zone is
        verified (an unverified square is not a table to build on)."""
        side = np.array([r.square_side if r.status == "ok" else math.nan for r in results])
        ratio = np.array([r.lambda_ratio for r in results])
        return cls(tuple(results), pareto_front(side, ratio), tuple(programs))

    def rows(self) -> list[dict[str, object]]:
        """The table: one dict per design, keyed by :data:`COLUMNS`."""
        out: list[dict[str, object]] = []
        for r, on_front in zip(self.results, self.front, strict=True):
            d = r.design
            o2 = d.machine.legs[1].rail_origin
            out.append({
                "design": d.machine.name, "base": d.base,
                "length1_mm": d.length[0], "length2_mm": d.length[1],
                "rail_distance_mm": d.rail_distance, "rail_bearing_deg": d.rail_bearing_deg,
                "rail2_x_mm": o2[0], "rail2_y_mm": o2[1],
                "rail_angle_deg": d.rail_angle_deg,
                "lambda_min": d.lambda_bounds[0], "lambda_max": d.lambda_bounds[1],
                "status": r.status, "zone_side_mm": r.zone_side,
                "square_side_mm": r.square_side,
                "square_center_x_mm": r.square_center[0],
                "square_center_y_mm": r.square_center[1],
                "square_area_mm2": r.square_side * r.square_side,
                "lambda_low": r.lambda_inscribed[0], "lambda_high": r.lambda_inscribed[1],
                "lambda_ratio": r.lambda_ratio,
                "lambda_workspace_low": r.lambda_workspace[0],
                "lambda_workspace_high": r.lambda_workspace[1],
                "programs_fit": len(r.programs_fit), "programs": len(self.programs),
                "pareto": bool(on_front),
            })
        return out

    def to_csv(self) -> str:
        """``designs.csv``: a header of :data:`COLUMNS`, one line per design; floats with
        ``repr``'s 17 digits (they read back to the same double), NaN as empty."""
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
        writer.writeheader()
        for row in self.rows():
            writer.writerow({k: "" if isinstance(v, float) and math.isnan(v) else v
                             for k, v in row.items()})
        return buf.getvalue()


def run_sweep(
    designs: Sequence[Design],
    client: distributed.Client,
    programs: ProgramSet = NO_PROGRAMS,
    *,
    chunk: int = 1,
) -> Sweep:
    """Evaluate every design on the cluster of ``client``.

    Parameters
    ----------
    designs
        From :func:`pkmcheck.design.build_designs`.
    client
        A Dask client (:func:`pkmcheck.batch.cluster.open_client`).
    programs
        Placed on every design with :func:`pkmcheck.fit.fit_program`; they must
        interpret (check them first: a worker's error would stop the sweep).
    chunk
        Designs per task, ≥ 1 (a zone takes about a second: one is fine-grained enough
        and spreads the work evenly).

    Returns
    -------
    Sweep

    Notes
    -----
    Dask's workers return freed memory to the system at once (``MALLOC_TRIM_THRESHOLD_``),
    which doubles a zone's CPU time; ``pkmcheck design`` first has them keep it
    (``client.run(pkmcheck.cli.common.keep_freed_memory)``), and a caller should too.
    """
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    if not designs:
        return Sweep.of([], [n for n, _ in programs.programs])
    # once to every worker, not once per task
    shared = client.scatter(programs, broadcast=True, hash=False)  # type: ignore[no-untyped-call]
    parts = [list(designs[i:i + chunk]) for i in range(0, len(designs), chunk)]
    futures = client.map(evaluate_designs, parts, programs=shared, pure=False)
    gathered: list[list[DesignResult]] = client.gather(futures)  # type: ignore[no-untyped-call]
    results = [r for part in gathered for r in part]
    return Sweep.of(results, [n for n, _ in programs.programs])

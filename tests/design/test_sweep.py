"""``pkmcheck design`` end to end on a LocalCluster of two processes: the table, the CSV,
the picture, the paper's comparison as points of the sweep, and the fitted programs."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.cli.main import main
from pkmcheck.design import Sweep, build_designs, evaluate_design
from pkmcheck.design.plot import FRONT_COLOR, pareto_figure
from pkmcheck.fit import fit_program
from pkmcheck.kinematics.machine import preset
from tests.design.test_pareto import brute_force_front

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = ROOT / "samples" / "pocket-mm.ngc"


@dataclass(frozen=True)
class Swept:
    status: int
    stdout: str
    out: Path
    rows: list[dict[str, str]]


@pytest.fixture(scope="module")
def swept(tmp_path_factory: pytest.TempPathFactory) -> Swept:
    """Two bases, two leg lengths each (the presets' own 400 mm among them), one program:
    four designs, two of which are the presets themselves."""
    out = tmp_path_factory.mktemp("design")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        status = main(["design", "--machine", "isotropic", "--machine", "biglide",
                       "--length", "300:400:2", "--workers", "2", "--out", str(out),
                       str(PROGRAM)])
    with (out / "designs.csv").open(encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    return Swept(status, buf.getvalue(), out, rows)


def test_every_design_is_a_row(swept: Swept) -> None:
    assert swept.status == 0
    assert [r["design"] for r in swept.rows] == ["isotropic-0", "isotropic", "biglide-2",
                                                 "biglide"]
    assert [float(r["length1_mm"]) for r in swept.rows] == [300.0, 400.0, 300.0, 400.0]
    # the rails are the bases' own: 400·√2 mm apart, rail 2 along Y or X
    for r in swept.rows:
        assert float(r["rail_distance_mm"]) == pytest.approx(400 * math.sqrt(2), abs=1e-9)
    assert [float(r["rail_angle_deg"]) for r in swept.rows] == [90.0, 90.0, 0.0, 0.0]
    assert {r["status"] for r in swept.rows} == {"ok"}
    # shorter legs, smaller table (the rails unchanged)
    side = [float(r["square_side_mm"]) for r in swept.rows]
    assert side[0] < side[1] and side[2] < side[3]
    for r in swept.rows:
        assert float(r["square_area_mm2"]) == pytest.approx(float(r["square_side_mm"]) ** 2)
        ratio = float(r["lambda_high"]) / float(r["lambda_low"])
        assert float(r["lambda_ratio"]) == pytest.approx(ratio, rel=1e-15)


def test_the_papers_comparison_is_a_point_of_the_sweep(
    swept: Swept, capsys: pytest.CaptureFixture[str]
) -> None:
    """The rows of the unchanged presets hold exactly what ``pkmcheck compare`` prints."""
    assert main(["compare", "--format", "json"]) == 0
    compared = {m["machine"]: m for m in json.loads(capsys.readouterr().out)["machines"]}
    rows = {r["design"]: r for r in swept.rows}
    for name in ("isotropic", "biglide"):
        row, ref = rows[name], compared[name]
        assert float(row["zone_side_mm"]) == ref["useful_zone"]["side"]
        assert float(row["square_side_mm"]) == ref["inscribed_square"]["side"]
        assert [float(row["square_center_x_mm"]), float(row["square_center_y_mm"])] == \
            ref["inscribed_square"]["center"]
        assert [float(row["lambda_low"]), float(row["lambda_high"])] == \
            ref["lambda_range"]["inscribed_square"]
        assert [float(row["lambda_workspace_low"]), float(row["lambda_workspace_high"])] == \
            ref["lambda_range"]["useful_workspace"]
    # and the line of the table shows the figures compare's table shows
    for name in ("isotropic", "biglide"):
        ref = compared[name]
        line = next(ln for ln in swept.stdout.splitlines() if ln[2:].split()[0] == name)
        assert f"{ref['useful_zone']['side']:.1f}" in line
        assert f"{ref['inscribed_square']['side']:.1f}" in line
        lo, hi = ref["lambda_range"]["inscribed_square"]
        assert f"{lo:.3f}-{hi:.3f}" in line


def test_programs_fit_as_pkmcheck_fit_says(swept: Swept) -> None:
    """The count of the presets' rows is ``fit``'s own answer on the same machine."""
    source = PROGRAM.read_bytes()
    rows = {r["design"]: r for r in swept.rows}
    for name in ("isotropic", "biglide"):
        expected = fit_program(source, preset(name), name=str(PROGRAM)).fits
        assert int(rows[name]["programs_fit"]) == int(expected)
    assert {int(r["programs"]) for r in swept.rows} == {1}
    # the pocket fits the isotropic table, not the biglide's much smaller one
    assert int(rows["isotropic"]["programs_fit"]) == 1
    assert int(rows["biglide"]["programs_fit"]) == 0


def test_front_column_is_the_brute_force_front(swept: Swept) -> None:
    side = np.array([float(r["square_side_mm"]) for r in swept.rows])
    ratio = np.array([float(r["lambda_ratio"]) for r in swept.rows])
    marked = np.array([r["pareto"] == "True" for r in swept.rows])
    np.testing.assert_array_equal(marked, brute_force_front(side, ratio))
    stars = [ln[2:].split()[0] for ln in swept.stdout.splitlines() if ln.startswith("* ")]
    assert stars == [r["design"] for r in swept.rows if r["pareto"] == "True"]


def test_plot_written_with_the_front(swept: Swept) -> None:
    svg = (swept.out / "pareto.svg").read_bytes()
    assert svg.startswith(b"<?xml") and b"<svg" in svg[:2000]
    assert FRONT_COLOR.encode() in svg


def test_figure_draws_the_front_designs() -> None:
    """The front's markers are at the non-dominated designs' (ratio, side), the others
    grey (the presets: shipped zones, no cluster needed)."""
    results = [evaluate_design(d) for d in build_designs(
        [preset("isotropic"), preset("biglide")], [])]
    sweep = Sweep.of(results)
    fig = pareto_figure(sweep)
    ax = fig.axes[0]
    red = [c for c in ax.collections
           if np.allclose(c.get_facecolor()[0][:3], _rgb(FRONT_COLOR))]
    assert len(red) == 1
    expected = [(r.lambda_ratio, r.square_side) for r, f in zip(results, sweep.front,
                                                                strict=True) if f]
    got = sorted(map(tuple, red[0].get_offsets().tolist()))
    np.testing.assert_allclose(got, sorted(expected))


def _rgb(color: str) -> tuple[float, float, float]:
    return tuple(int(color[i:i + 2], 16) / 255 for i in (1, 3, 5))  # type: ignore[return-value]

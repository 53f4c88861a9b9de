"""The validation picture: what it draws, that it stays light, and its simplification."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.formats import render_figure as render
from pkmcheck.gcode import interpret
from pkmcheck.kinematics import preset
from pkmcheck.plot.pictures import program_figure
from pkmcheck.plot.toolpath import simplify_polyline
from pkmcheck.validate import validate_program

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def _distance_to_polyline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Each point's distance to the nearest segment of ``poly`` (NaN rows break it)."""
    a, b = poly[:-1], poly[1:]
    drawn = ~np.isnan(a).any(axis=1) & ~np.isnan(b).any(axis=1)
    a, b = a[drawn], b[drawn]
    ab = b - a
    t = np.einsum("pk,sk->ps", points, ab) - np.einsum("sk,sk->s", a, ab)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip(t / np.einsum("sk,sk->s", ab, ab), 0.0, 1.0)
    t = np.nan_to_num(t)
    nearest = a[None] + t[:, :, None] * ab[None]
    to_segments = np.min(np.linalg.norm(points[:, None, :] - nearest, axis=2), axis=1,
                         initial=np.inf)
    # a run of one vertex is drawn as that point
    vertices = poly[~np.isnan(poly).any(axis=1)]
    to_vertices = np.min(np.linalg.norm(points[:, None, :] - vertices[None], axis=2), axis=1)
    return np.minimum(to_segments, to_vertices)


@settings(max_examples=120, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(3, 400),
    roughness=st.sampled_from([0.01, 0.2, 1.0, 5.0]),
)
def test_simplified_polyline_stays_within_tolerance(seed: int, n: int, roughness: float) -> None:
    rng = np.random.default_rng(seed)
    walk = np.cumsum(rng.normal(0, roughness, (n, 2)) + [0.3, 0.0], axis=0)
    tol = 0.5
    out = simplify_polyline(walk, tol)
    assert out.shape[0] <= n
    np.testing.assert_array_equal(out[0], walk[0])
    np.testing.assert_array_equal(out[-1], walk[-1])
    assert _distance_to_polyline(walk, out).max() <= tol + 1e-9


@settings(max_examples=120, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 2000), side=st.integers(2, 6))
def test_a_path_that_retraces_itself_stays_within_tolerance(seed: int, n: int,
                                                            side: int) -> None:
    # vertices on a few lattice points (0.8 px apart, jittered by less than a tenth of
    # a pixel), NaN separators among them: most segments retrace an earlier one
    rng = np.random.default_rng(seed)
    walk = rng.integers(0, side, (n, 2)) * 0.8 + rng.uniform(-0.05, 0.05, (n, 2))
    walk[rng.random(n) < 0.05] = np.nan
    out = simplify_polyline(walk, 0.5, retraced=True)
    finite = walk[~np.isnan(walk[:, 0])]
    assert _distance_to_polyline(finite, out).max() <= 0.5 + 1e-9
    assert np.isfinite(out).all(axis=1).sum() <= finite.shape[0]


def test_a_dense_zigzag_is_drawn_whole_in_few_vertices() -> None:
    # 200,000 passes across 240 px, 0.004 px apart (a raster finish seen whole): every
    # pass within half a pixel of the drawing, the drawing a few thousand vertices, its
    # extent the zig-zag's (it once came out a triangle, simplified at 2048 px)
    i = np.arange(200_000)
    zigzag = np.stack([np.where(i % 2, 120.0, -120.0), -60.0 + (i % 30_000) * 0.004], axis=1)
    assert simplify_polyline(zigzag, 0.5).shape[0] > 190_000  # no vertex to spare
    out = simplify_polyline(zigzag, 0.5, retraced=True)
    assert out.shape[0] < 10_000
    drawn = out[~np.isnan(out[:, 0])]
    np.testing.assert_allclose(drawn.min(axis=0), zigzag.min(axis=0), atol=0.5)
    np.testing.assert_allclose(drawn.max(axis=0), zigzag.max(axis=0), atol=0.5)
    sample = zigzag[::97]
    assert _distance_to_polyline(sample, out).max() <= 0.5 + 1e-9


def test_a_raster_of_a_hundred_thousand_passes_is_drawn_as_it_is_cut() -> None:
    # 120,000 G1 passes across a 120 mm square, 0.01 mm apart: the picture's feed path
    # is over the vertex cap until the retraced passes are dropped; drawn, it spans the
    # square (coarsened to fit the cap it came out a triangle)
    body = "".join(f"G1 X{60 if i % 2 else -60} Y{-60 + i * 0.001:.3f}\n"
                   for i in range(120_000))
    machine = preset("isotropic")
    program = interpret(f"G21 G90 G0 X-60 Y-60\nG1 F3000\n{body}M2\n", machine)
    figure = program_figure(validate_program(program, machine), program)
    (feed,) = [line for line in figure.axes[0].lines if line.get_label() == "feed"]
    xy = np.asarray(feed.get_xydata())
    xy = xy[~np.isnan(xy[:, 0])]
    assert xy.shape[0] < 10_000
    # within a pixel (about 2.5 mm) of the square's corners
    np.testing.assert_allclose(xy.min(axis=0), [-60.0, -60.0], atol=2.5)
    np.testing.assert_allclose(xy.max(axis=0), [60.0, 60.0], atol=2.5)
    for corner in ([-60, -60], [60, -60], [-60, 60], [60, 60]):
        assert np.hypot(*(xy - corner).T).min() < 2.5, corner


def test_a_path_too_dense_to_draw_within_half_a_pixel_says_so() -> None:
    # 60,000 random moves across the table, none retracing another: over the vertex cap
    # at half a pixel, so the path is coarsened, and its legend entry says how far
    rng = np.random.default_rng(5)
    xy = rng.uniform(-60, 60, (60_000, 2))
    body = "".join(f"G1 X{x:.3f} Y{y:.3f}\n" for x, y in xy.tolist())
    machine = preset("isotropic")
    program = interpret(f"G21 G90 G0 X0 Y0\nG1 F3000\n{body}M2\n", machine)
    figure = program_figure(validate_program(program, machine), program)
    labels = [str(line.get_label()) for line in figure.axes[0].lines]
    (feed,) = [label for label in labels if label.startswith("feed")]
    assert re.fullmatch(r"feed \(drawn within (\d+\.?\d*) px\)", feed), labels
    # long random moves leave little to drop: coarsened far (0.5 + 1 + 2 + ... px)
    assert float(feed.split("within ")[1].split(" px")[0]) > 0.5
    assert b"feed (drawn within" in render(figure, "svg")


def test_nan_separators_are_kept() -> None:
    line = np.stack([np.linspace(0, 100, 200), np.zeros(200)], axis=1)
    runs = np.concatenate([line, [[np.nan, np.nan]], line + [0, 50]])
    out = simplify_polyline(runs, 0.5)
    assert np.isnan(out[:, 0]).sum() == 1
    # a straight run keeps little more than its two ends
    assert out.shape[0] <= 12


def _figure_svg(name: str) -> tuple[str, object]:
    machine = preset("isotropic")
    program = interpret((SAMPLES / name).read_bytes(), machine, name=name)
    report = validate_program(program, machine)
    return render(program_figure(report, program), "svg").decode(), report


def test_violations_are_drawn_with_ids_and_the_verdict() -> None:
    svg, report = _figure_svg("line-dips-out.ngc")
    assert len(report.violations) == 1  # type: ignore[attr-defined]
    assert 'id="violation-0"' in svg
    assert 'id="violation-0-joint"' in svg
    assert "L7" in svg  # the line number beside the stretch (text is drawn as glyphs too)
    assert "INVALID" in svg


def test_a_program_without_motions_is_drawn_in_grey_not_green() -> None:
    svg, report = _figure_svg("no-motion.ngc")
    assert report.verdict == "no_motion"  # type: ignore[attr-defined]
    assert "NO MOTION: nothing was checked" in svg
    assert "VALID" not in svg.replace("INVALID", "")
    # the title's colour: neither the valid green nor the failed red
    assert "#57606a" in svg and "#1a7f37" not in svg and "#b42318" not in svg


def test_large_program_stays_light() -> None:
    # a 200,000-move raster over the table: the picture must not grow with the motions
    n_rows, per_row = 200, 1000
    x = np.tile(np.linspace(-150, 150, per_row), n_rows)
    y = np.repeat(np.linspace(-150, 150, n_rows), per_row)
    z = -1 + 0.3 * np.sin(x / 9) * np.cos(y / 13)
    body = "\n".join(f"X{a:.4f} Y{b:.4f} Z{c:.4f}" for a, b, c in zip(x, y, z, strict=True))
    text = f"G21 G90 G17\nG0 X-150 Y-150 Z5\nG1 F2000 Z-1\n{body}\nG0 Z5\nM2\n"
    machine = preset("isotropic")
    program = interpret(text, machine)
    assert len(program.motions) > 200_000
    report = validate_program(program, machine)
    svg = render(program_figure(report, program), "svg")
    assert len(svg) < 2_000_000
    # one element per line style and panel, not one per motion
    assert len(re.findall(rb"<path ", svg)) < 400


def test_cli_plot(tmp_path: Path) -> None:
    out = tmp_path / "arc.png"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pkmcheck.cli",
            "validate",
            str(SAMPLES / "arc-bulges-out.ngc"),
            "--plot",
            str(out),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 1  # the arc bulges out: a violation of severity error
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "pkmcheck.cli",
            "validate",
            str(SAMPLES / "arc-bulges-out.ngc"),
            "--plot",
            str(tmp_path / "arc.gif"),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert bad.returncode == 2
    assert "expected a file name ending in .svg or .png" in bad.stderr


def _lines(ax: object, label: str) -> list[np.ndarray]:
    return [
        np.column_stack([line.get_xdata(), line.get_ydata()]).astype(float)
        for line in ax.get_lines()  # type: ignore[attr-defined]
        if line.get_label() == label
    ]


def test_rotated_program_is_drawn_in_program_coordinates() -> None:
    # G10 L2 P1 R30 rotates G54 by 30°: the program's X axis is drawn along X, and the
    # machinable region is the zone seen from that rotated frame
    from pkmcheck.frames import ProgramFrame
    from pkmcheck.mechanisms import machine_of
    from pkmcheck.zone import useful_zone

    machine = preset("isotropic")
    text = "G21 G90\nG10 L2 P1 X0 Y0 R30\nG54\nG0 X0 Y0 Z5\nG1 X50 Y0 F600\nG1 X50 Y20\nM2\n"
    program = interpret(text, machine)
    report = validate_program(program, machine)
    fig = program_figure(report, program)
    ax = fig.axes[0]
    (feed,) = _lines(ax, "feed")
    finite = feed[np.isfinite(feed).all(axis=1)]
    np.testing.assert_allclose(finite[0], [0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(finite[-1], [50.0, 20.0], atol=1e-6)
    assert np.abs(finite[:, 1][finite[:, 0] < 49.9]).max() < 1e-6  # the X50 line stays on Y0
    (region,) = _lines(ax, "machinable region")
    frame = ProgramFrame.of_motion(program.motions, 0)
    assert frame.rotation_deg == 30.0
    np.testing.assert_allclose(
        frame.program_xy_to_table(machine_of(report.machine), region),
        useful_zone(report.machine).boundary,
        atol=1e-9,
    )


def test_text_drawn_as_it_is_and_pictures_bounded() -> None:
    # A machine name that matplotlib would read as mathematics with an unknown macro,
    # and a program with thousands of violating stretches: the SVG is drawn, says the
    # name as it is, and stays a few MB.
    from pkmcheck.plot.pictures import zone_figure

    machine = preset("isotropic").model_copy(update={"name": r"$\undefinedmacro$"})
    out = "\n".join(f"G1 X{300 if i % 2 else 0} Y{(i % 7) * 10} F3000" for i in range(4000))
    program = interpret(f"G21 G90 G0 X0 Y0\n{out}\nM2\n", machine)
    report = validate_program(program, machine)
    assert len(report.violations) > 1000
    svg = render(program_figure(report, program), "svg")
    assert len(svg) < 5_000_000
    assert b"undefinedmacro" in svg and b"the first 1000 violations drawn" in svg
    assert b"violation-999" in svg and b"violation-1000" not in svg
    assert b"undefinedmacro" in render(zone_figure(machine), "svg")

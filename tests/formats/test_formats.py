"""The registry of formats: suffixes, media types, names, and the messages that list them."""

from __future__ import annotations

import pytest

from pkmcheck.errors import OptionError
from pkmcheck.formats import (
    FORMATS,
    format_from_path,
    format_named,
    formats_of,
    media_types,
)


@pytest.mark.parametrize(
    ("path", "kind", "name"),
    [
        ("out.json", "trajectory", "json"),
        ("OUT.CSV", "trajectory", "csv"),
        ("a/b.ngc", "trajectory", "gcode"),
        ("b.nc", "trajectory", "gcode"),
        ("z.svg", "plot", "svg"),
        ("z.Png", "plot", "png"),
    ],
)
def test_format_from_path(path: str, kind: str, name: str) -> None:
    assert format_from_path(path, kind, "--x").name == name  # type: ignore[arg-type]


def test_format_from_path_messages() -> None:
    with pytest.raises(OptionError) as exc:
        format_from_path("t.txt", "trajectory", "--trajectory")
    assert str(exc.value) == (
        "option '--trajectory': expected a file name ending in .json, .csv or .ngc, got 't.txt'"
    )
    with pytest.raises(OptionError) as exc:
        format_from_path("p.svg.gz", "plot", "--plot")
    assert str(exc.value) == (
        "option '--plot': expected a file name ending in .svg or .png, got 'p.svg.gz'"
    )


def test_names_and_media_types() -> None:
    assert [f.name for f in formats_of("trajectory")] == ["json", "csv", "gcode"]
    assert media_types("plot") == {"image/svg+xml": "svg", "image/png": "png"}
    assert media_types("trajectory")["text/x-gcode"] == "gcode"
    for f in FORMATS:
        assert format_named(f.name).kind == f.kind
        assert format_named(f.name, f.kind) is f
    with pytest.raises(OptionError) as exc:
        format_named("pdf")
    assert str(exc.value) == (
        "option 'format': expected json, csv, gcode (trajectory), svg or png (plot), got 'pdf'"
    )
    with pytest.raises(OptionError, match="expected svg or png for a plot, got 'json'"):
        format_named("json", "plot")


def test_every_trajectory_format_exports_by_its_declared_exporter_and_nothing_else() -> None:
    import typing

    import pkmcheck.trajectory
    from pkmcheck.formats import PlotFormat, TrajectoryFormat, export_trajectory
    from pkmcheck.kinematics.machine import preset
    from pkmcheck.pipeline import check_program

    assert all((f.exporter is None) == (f.kind == "plot") for f in FORMATS)
    # the literals the service's schemas use are the registry's names
    assert typing.get_args(TrajectoryFormat) == tuple(f.name for f in formats_of("trajectory"))
    assert typing.get_args(PlotFormat) == tuple(f.name for f in formats_of("plot"))
    traj = check_program("G0 X0 Y0\nG1 X5 F600\nM2\n", preset("isotropic"),
                         trajectory=True).trajectory
    assert traj is not None
    for f in formats_of("trajectory"):
        assert f.exporter is not None
        exporter = getattr(pkmcheck.trajectory, f.exporter)
        assert export_trajectory(traj, f.name) == "".join(exporter(traj))
    csv = export_trajectory(traj, "csv").splitlines()
    assert len(csv) == 1 + len(traj.t_s) and csv[0] == "t_s,line,x,y,z,rho1,rho2,rho3"

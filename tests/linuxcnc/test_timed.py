"""pkmcheck's planner model against LinuxCNC's real controller (tests/support/lcnc.py).

The ``--sim`` configurations of the isotropic and biglide machines, their joints
limited to 100 mm/s and 1000 mm/s² (the axes keep 250 mm/s and 2000 mm/s²), run programs
in exact stop (G61.1): sharp corners, rapids, small fast arcs and a full circle, a G93
move, corners of the zone where the velocity factors are large. LinuxCNC samples its
commanded joints every servo period (``joint.N.coarse-pos-cmd``, the inverse kinematics
of the planner's output); their first and second differences are its joint velocities
and accelerations. pkmcheck,
reading the same INI, must give the cycle time within 1 % + 10 ms, each motion's joint
peaks within 5 %, and the same (line, joint, kind) over the limits, while LinuxCNC
itself raises no error (in world mode it does not hold the joints to their limits).
A program of straight moves in G64 at three P values is held to the blend model
(:mod:`pkmcheck.planner.chain`): its cycle time, path speed, moves' times and the joints'
peaks on its lines and blend arcs. Junctions with an arc (blend arcs in one plane, a
helix's parabolic blend) and G61's corners (:mod:`pkmcheck.planner.arc_blends`) are held
to their cycle time and path speed; a mixed program and a corpus program to their joint
peaks per line.
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import pairwise
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pytest

from pkmcheck.cli.main import main
from pkmcheck.pipeline import check_program
from tests.support.lcnc import FloatArray, Run, install_kinematics, require_linuxcnc, run_program

if TYPE_CHECKING:
    from pkmcheck.arrays import IntArray
    from pkmcheck.kinematics.machine import MachineDescription
    from pkmcheck.planner.timeline import Timeline
    from pkmcheck.report import Timing

pytestmark = pytest.mark.slow

#: the joints' limits written into the configuration's [JOINT_0] and [JOINT_1]
JOINT_VELOCITY = 100.0
JOINT_ACCELERATION = 1000.0
#: LinuxCNC's servo period in the generated configuration, s
PERIOD = 1e-3
AXES = ("rho1", "rho2", "rho3")
#: below these a peak is compared absolutely (mm/s, mm/s²): a joint barely moving
FLOOR_V, FLOOR_A = 0.5, 20.0

PROGRAMS = {
    "corners": ("isotropic", """\
G21 G90 G17 G94 G61.1
G0 X0 Y0 Z5
G1 Z0 F1200
G1 X120 F9000
G1 Y120
G1 X-120 Y100
G2 X-110 Y90 I0 J-10 F6000
G3 X-100 Y80 I0 J-10 F5400
G0 X150 Y-120
G1 X170 Y-170 F12000
G93 G1 X100 Y-100 F20
G94 G0 X0 Y0 Z5
M2
"""),
    # the biglide machine (both rails along X): a full circle of radius 5 at its arc
    # limit, rapids to two corners of its square, a sharp triangle, a quarter arc
    "circles": ("biglide", """\
G21 G90 G17 G94 G61.1
G0 X0 Y0 Z2
G1 X40 Y0 F9000
G2 X40 Y0 I-5 J0
G0 X-50 Y-50
G1 X50 Y-45 F7200
G1 X-45 Y50
G3 X-50 Y45 I0 J-5 F3000
G0 X0 Y0 Z5
M2
"""),
}


@pytest.fixture(scope="module")
def configs(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., Path]:
    """The ``--sim`` configuration of a machine with the joints' limits lowered (made
    once per machine and acceleration limit)."""
    require_linuxcnc()
    made: dict[tuple[str, float], Path] = {}

    def config(machine: str, acceleration: float = JOINT_ACCELERATION) -> Path:
        if (machine, acceleration) in made:
            return made[machine, acceleration]
        cfg = tmp_path_factory.mktemp("timed") / machine
        assert main(["linuxcnc", "--machine", machine, "--out", str(cfg), "--sim"]) == 0
        install_kinematics(cfg)
        ini = cfg / "pkmcheck.ini"
        section, out = "", []
        for line in ini.read_text().splitlines():
            if line.startswith("["):
                section = line
            if section in ("[JOINT_0]", "[JOINT_1]"):
                if line.startswith("MAX_VELOCITY = "):
                    line = f"MAX_VELOCITY = {JOINT_VELOCITY}"
                elif line.startswith("MAX_ACCELERATION = "):
                    line = f"MAX_ACCELERATION = {acceleration}"
            out.append(line)
        ini.write_text("\n".join(out) + "\n")
        made[machine, acceleration] = cfg
        return cfg

    return config


def segments(run: Run) -> list[tuple[int, int, int]]:
    """``(line, first, last)`` sample of each motion LinuxCNC ran. Every motion ends at
    rest (exact stop); ``motion.program-line`` changes a few periods after that, so the
    boundary is the slowest sample just before each change between two lines (line 0
    is LinuxCNC at rest, before and after the program); a motion is named by the line
    in its middle."""
    speed = np.sqrt((np.diff(run.world, axis=0) ** 2).sum(axis=1))
    moving = np.flatnonzero(speed > 0)
    changes = np.flatnonzero((np.diff(run.line) != 0) & (run.line[:-1] != 0)
                             & (run.line[1:] != 0)) + 1
    bounds = [int(moving[0])]
    bounds += [int(c - 8 + np.argmin(speed[c - 8:c + 1])) for c in changes]
    bounds.append(int(moving[-1]) + 1)
    return [(int(run.line[(b + e) // 2]), b, e)
            for b, e in pairwise(bounds)]


def path_speed(run: Run) -> tuple[float, FloatArray]:
    """LinuxCNC's cycle time (s, from the first to the last period the tool moves) and
    its path speed over each of those periods (mm/s, the world position's differences:
    compare a model at mid-period)."""
    moving = np.flatnonzero(np.abs(np.diff(run.world, axis=0)).max(axis=1) > 0)
    world = run.world[moving[0]:moving[-1] + 2, :3]
    speed: FloatArray = np.sqrt((np.diff(world, axis=0) ** 2).sum(axis=1)) / PERIOD
    return float(moving[-1] - moving[0] + 1) * PERIOD, speed


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_planner_model_matches_linuxcnc(name: str, configs: Callable[..., Path],
                                        tmp_path: Path) -> None:
    machine, text = PROGRAMS[name]
    config = configs(machine)
    program = tmp_path / f"{name}.ngc"
    program.write_text(text)
    report = check_program(text, machine, ini=(config / "pkmcheck.ini").read_text()).report
    timing = report.timing
    assert report.ok and timing is not None
    assert timing.dynamics.joint_max_velocity[:2] == (JOINT_VELOCITY, JOINT_VELOCITY)
    run = run_program(config, program, tmp_path / "run")
    assert run.result["errors"] == [], run.output[-3000:]
    assert run.result["finished"] and run.result["overruns"] == 0
    assert (np.diff(run.tags) == 1).all()
    # the cycle: from the first sample that moves to the last
    cycle, _ = path_speed(run)
    assert timing.cycle_time_s == pytest.approx(cycle, rel=0.01, abs=0.010)
    segs = segments(run)
    assert [s[0] for s in segs] == timing.line  # one segment per motion, in order
    vel = np.diff(run.coarse, axis=0) / PERIOD
    acc = np.diff(run.coarse, n=2, axis=0) / PERIOD**2
    over_lcnc: set[tuple[int, str, str]] = set()
    for i, (line, first, last) in enumerate(segs):
        assert (last - first) * PERIOD == pytest.approx(timing.duration_s[i], abs=0.003)
        v = np.abs(vel[first + 1:last - 1]).max(axis=0)
        a = np.abs(acc[first + 1:last - 2]).max(axis=0)
        for j, axis in enumerate(AXES):
            pv, pa = timing.peak_velocity[axis][i], timing.peak_acceleration[axis][i]
            assert v[j] == pytest.approx(pv, rel=0.05, abs=FLOOR_V), (line, axis)
            assert a[j] == pytest.approx(pa, rel=0.05, abs=FLOOR_A), (line, axis)
            if j < 2:
                if v[j] > JOINT_VELOCITY:
                    over_lcnc.add((line, axis, "joint_velocity"))
                if a[j] > JOINT_ACCELERATION:
                    over_lcnc.add((line, axis, "joint_acceleration"))
    # each violation groups consecutive motions: one (line, joint, kind) per motion
    over_pkm = {(timing.line[m], t.axis, t.kind) for t in timing.violations
                for m in range(t.motions[0], t.motions[1] + 1)}
    assert over_pkm == over_lcnc
    assert len(over_pkm) >= 10  # the program does exceed the joints' limits


def polygon(r: float, sides: int) -> str:
    return "\n".join(f"G1 X{r * np.cos(2 * np.pi * k / sides):.4f} "
                     f"Y{r * np.sin(2 * np.pi * k / sides):.4f}" for k in range(1, sides + 1))


#: sharp corners at 150 mm/s, then a 24-gon of radius 30 (7.8 mm sides, 15° turns) at
#: 100 mm/s, all in G64 P (the first rapid in exact stop)
BLENDED = """\
G21 G90 G17 G94 G61.1
G0 X30 Y0 Z0
G64 P{p}
G1 X120 Y0 F9000
G1 X120 Y120
G1 X-120 Y100
G1 X-100 Y-100
G1 X30 Y0 F6000
{polygon}
M2
"""
#: ``[DISPLAY]MAX_FEED_OVERRIDE`` of the generated configuration: blend arcs are sized
#: for the fastest feed the operator may dial
MAX_FEED_SCALE = 1.2


@pytest.mark.parametrize("p", [0.01, 0.05, 1.0])
def test_line_blends_match_linuxcnc(p: float, configs: Callable[..., Path],
                                    tmp_path: Path) -> None:
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner import plan
    from pkmcheck.planner.blend import ARC
    from pkmcheck.planner.chain import blended_motions
    from pkmcheck.planner.model import plan_timeline
    from pkmcheck.timing import effective_feeds

    config = configs("isotropic")
    text = BLENDED.format(p=p, polygon=polygon(30.0, 24))
    program = tmp_path / "blended.ngc"
    program.write_text(text)
    checked = check_program(text, "isotropic", ini=(config / "pkmcheck.ini").read_text())
    report, motions = checked.report, checked.program.motions
    timing = report.timing
    assert timing is not None and timing.model == "blend"
    assert timing.dynamics.max_feed_override == MAX_FEED_SCALE  # read from [DISPLAY]
    n = len(motions)
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, report.machine.rapid_rate, curves.length)
    chain = blended_motions(motions, curves, timing.dynamics, feeds)
    assert (chain.blends.kind[1:] == ARC).all()  # every G64 corner gets its arc
    timeline = plan_timeline(motions, curves, timing.dynamics, feeds)
    run = run_program(config, program, tmp_path / "run")
    assert run.result["errors"] == [] and run.result["finished"], run.output[-3000:]
    cycle, speed = path_speed(run)
    assert timing.cycle_time_s == pytest.approx(cycle, rel=0.01, abs=0.010)
    assert timing.cycle_time_s == pytest.approx(cycle, abs=0.003)  # the agreement reached
    exact = plan(motions, curves, timing.dynamics, feeds).total
    assert exact > cycle + 0.5  # exact stop would be an upper bound
    # the path speed at every servo period (mid-period against LinuxCNC's differences;
    # a period's shift on a 2000 mm/s² ramp is 2 mm/s)
    model = timeline.speed_at((np.arange(speed.size) + 0.5) * PERIOD)
    assert np.abs(speed - model).max() < 1.5
    # each motion's time between LinuxCNC's line changes (a constant lag apart), but
    # the first feed move's (its start is the rapid's stop) and the last's
    changes = np.flatnonzero(np.diff(run.line) != 0) + 1
    assert [int(run.line[c]) for c in changes[:-1]] == motions.line.tolist()
    lcnc = np.diff(changes[:-1]) * PERIOD  # motions 0 to n − 2
    # the polygon's sides to 4 ms; the sharp corners' moves to 4 ms at P0.01, 20 ms
    # at P1, where LinuxCNC's line signal around their 2–4 mm blend arcs is not the
    # model's attribution (the speeds above agree; so around the last side's arc)
    durations = np.asarray(timing.duration_s)
    assert n == durations.size
    assert durations[7:-2] == pytest.approx(lcnc[7:-1], abs=0.004)
    assert durations[2:7] == pytest.approx(lcnc[2:7], abs=0.004 if p < 0.1 else 0.020)
    # the joints' peaks over the program, blend arcs included
    vel = np.abs(np.diff(run.coarse, axis=0) / PERIOD).max(axis=0)
    acc = np.abs(np.diff(run.coarse, n=2, axis=0) / PERIOD**2).max(axis=0)
    pv = [max(timing.peak_velocity[a]) for a in AXES[:2]]
    pa = [max(timing.peak_acceleration[a]) for a in AXES[:2]]
    assert pv == pytest.approx(vel[:2], rel=0.01)
    # the certified acceleration peaks are the model's at every instant; where a blend
    # arc begins the joints' acceleration steps (the arc's normal acceleration sets in at
    # once), and LinuxCNC's second differences of 1 ms samples average the step over two
    # periods: the model's peak is never below the controller's (measured: ρ_2 2196
    # against 2038 mm/s² at P0.05) ...
    for model_peak, lcnc_peak in zip(pa, acc[:2], strict=True):
        assert 0.95 * lcnc_peak <= model_peak <= 1.10 * lcnc_peak
    # ... and the model's own trajectory sampled every period and differentiated alike
    # is within 5 % of it
    joints, _ = model_joints(timeline, report.machine, motions.line)
    sampled = np.abs(np.diff(joints, n=2, axis=0) / PERIOD**2).max(axis=0)
    print(f"P{p}: acceleration peaks {acc[:2]}, sampled model {sampled[:2]}, certified {pa}")
    assert sampled[:2] == pytest.approx(acc[:2], rel=0.05)


#: A feed drop where a line turns down a shallow ramp in Z (gsender's KB-17 test, lines
#: 103–104, in mm): at G64 P0.001 the blend arc is 0.11 mm long, entered at 33.9 mm/s
#: (F2032) and too short to slow to the ramp's 21.2 mm/s (F1270) at its 1000 mm/s²;
#: twice, down and up
FEED_DROP = """\
G21 G90 G17 G94 G64 P0.001 Q0.001
G0 X-60 Y0 Z0
G1 X-25.4 F2032
G1 X0 Z-1.778 F1270
G1 X60 F2032
G1 X85.4 Z0 F1270
G1 X120 F2032
M2
"""


def test_a_feed_drop_after_a_short_blend_arc_brakes_on_into_the_next_line(
        configs: Callable[..., Path], tmp_path: Path) -> None:
    """LinuxCNC brakes all along the arc at its acceleration, leaves it faster than the
    ramp's feed and brakes on into the ramp: the model follows it period by period (a
    model ending the arc at the ramp's feed runs the rest of the program 11 ms late:
    20 mm/s off at the next stop, 10 ms on the cycle)."""
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner.model import plan_timeline
    from pkmcheck.timing import effective_feeds

    config = configs("isotropic")
    program = tmp_path / "feed-drop.ngc"
    program.write_text(FEED_DROP)
    checked = check_program(FEED_DROP, "isotropic",
                            ini=(config / "pkmcheck.ini").read_text())
    report, motions = checked.report, checked.program.motions
    timing = report.timing
    assert timing is not None and timing.model == "blend"
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, report.machine.rapid_rate, curves.length)
    timeline = plan_timeline(motions, curves, timing.dynamics, feeds)
    p = timeline.pieces
    # the arcs' pieces cover their length at their speeds (no piece runs past its curve)
    assert p.d1 - p.d0 == pytest.approx(p.v0 * p.duration + 0.5 * p.a * p.duration**2,
                                        abs=1e-9)
    arcs = p.curve >= timeline.motions
    braking = arcs & (p.a < 0)
    assert braking.sum() == 2  # one brake per feed drop, on its arc
    assert (p.v1[braking] > 21.17).all()  # left faster than the ramp's feed
    run = run_program(config, program, tmp_path / "run")
    assert run.result["errors"] == [] and run.result["finished"], run.output[-3000:]
    cycle, speed = path_speed(run)
    assert timing.cycle_time_s == pytest.approx(cycle, abs=0.003)
    model = timeline.speed_at((np.arange(speed.size) + 0.5) * PERIOD)
    assert np.abs(speed - model).max() < 1.5
    # LinuxCNC's path acceleration stays within the segments' (the arc's 1000, the
    # lines' 2000 and the ramp's 2005 mm/s²): it brakes on rather than jumps
    assert (np.abs(np.diff(speed)) / PERIOD).max() < 2010.0


#: Below it a line's velocity peak is compared absolutely, mm/s: a period of a 2000 mm/s²
#: ramp, what a sample across a line change carries
MIXED_FLOOR_V = 2.0
#: The periods left out either side of a line change when peaks are taken per line:
#: LinuxCNC's ``motion.program-line`` changes 0 to 3 periods off the junction it
#: reports (measured on the pocket against the model's junctions), and at a junction
#: the joints' acceleration steps (an arc's normal acceleration sets in or ends)
LINE_GUARD = 4

#: A two-turn helix (the first turn in G64 P0.05, tangent to the second, which stops in
#: G61), two moves in G61 (exact path), a dwell, then a CAM-like pocket in G64 P0.01:
#: lines into tangent arcs (tangent carry-through), a sharp corner (a line-line blend
#: arc) into small fast arcs at 150 mm/s, a rapid blended into the last line
POCKET = """\
G21 G90 G17 G94 G61.1
G0 X0 Y-10 Z2
G1 Z0 F1200
G64 P0.05
G2 X0 Y-10 Z-4 I0 J-15 F4800
G61 G2 X0 Y-10 Z-8 I0 J-15
G1 X0 Y-20 F5400
G1 X0 Y-10
G4 P0.3
G64 P0.01 G1 X0 Y0 Z0
G1 X40 Y0
G3 X60 Y20 I0 J20
G1 X60 Y60
G3 X40 Y80 I-20 J0
G1 X-40 Y80
G3 X-60 Y60 I0 J-20
G1 X-60 Y20
G3 X-40 Y0 I20 J0
G1 X-10 Y0
G1 X-10 Y-30 F9000
G3 X0 Y-40 I10 J0
G1 X20 Y-40
G3 X30 Y-30 I0 J10
G1 X30 Y-22
G0 X0 Y0 Z5
M2
"""

#: A real CAM program (FreeCAD's profile with tangent arcs, inches, 2.3 mm/s) from the
#: corpus, its tool change and tool length lines left out (the generated configuration's
#: tool table has no tool 1); its M5 and M3 hold the queue between two rapids
CORPUS_PROGRAM = "freecad__test_linuxcnc_imperial_ref.ngc"


def corpus_program() -> str:
    from tests.support.references import CORPUS, require

    path = CORPUS / CORPUS_PROGRAM
    require(path.is_file(), f"the G-code corpus ({CORPUS_PROGRAM})", "../shared/gcode-corpus")
    lines = path.read_text(encoding="latin-1").splitlines(keepends=True)
    return "".join(line for line in lines if not line.startswith(("M6 ", "G43 ")))


#: name: (machine, program, at least this many (line, joint) over the velocity limit,
#: the lines whose peaks are not held). The corpus's first rapids (lines 21–23, 90° from
#: Y to Z, then into the feed): LinuxCNC blends that corner with a 1 mm arc at
#: 41.6 mm/s, as if it had no P (the quarter of the 2 mm move), the model with the
#: start-up P0.001 inch (a 0.06 mm arc): the model's line 21 is 36 ms longer and the
#: acceleration peaks differ (ρ_2 on line 22: 1728 against 0 mm/s² once the guard
#: periods are left out)
MIXED: dict[str, tuple[str, Callable[[], str], int, frozenset[int]]] = {
    "pocket": ("isotropic", lambda: POCKET, 3, frozenset()),
    "corpus-profile": ("isotropic", corpus_program, 0, frozenset({21, 22, 23})),
}


def per_line_peaks(joints: FloatArray, line: npt.NDArray[np.int64]
                   ) -> dict[int, tuple[FloatArray, FloatArray]]:
    """The joints' velocity and acceleration peaks per source line from samples every
    servo period (first and second differences), the :data:`LINE_GUARD` periods either
    side of each line change left out (a blend's samples are the neighbours' as much as
    the line's)."""
    vel = np.abs(np.diff(joints, axis=0)) / PERIOD
    # a second difference belongs to the sample at its centre
    acc = np.concatenate([np.zeros((1, 3)), np.abs(np.diff(joints, n=2, axis=0)) / PERIOD**2])
    change = np.flatnonzero(np.diff(line) != 0) + 1
    keep = np.ones(line.size, bool)
    for c in change.tolist():  # the few line changes, not the samples
        keep[max(c - LINE_GUARD, 0):c + LINE_GUARD] = False
    out: dict[int, tuple[FloatArray, FloatArray]] = {}
    for ln in np.unique(line[keep]).tolist():
        k = np.flatnonzero(keep & (line == ln))
        kv, ka = k[k < vel.shape[0]], k[k < acc.shape[0]]
        out[ln] = (vel[kv].max(axis=0) if kv.size else np.zeros(3),
                   acc[ka].max(axis=0) if ka.size else np.zeros(3))
    return out


def line_peaks(run: Run, first_line: int) -> dict[int, tuple[FloatArray, FloatArray]]:
    """LinuxCNC's joint velocity and acceleration peaks per source line
    (:func:`per_line_peaks`): its samples attributed by ``motion.program-line`` taken
    back by its lag (from when the tool starts moving to when the first motion's line
    shows)."""
    moving = np.flatnonzero(np.abs(np.diff(run.world, axis=0)).max(axis=1) > 0)
    shown = int(np.flatnonzero(run.line == first_line)[0])
    lag = max(shown - int(moving[0]), 0)
    line = np.concatenate([run.line[lag:], np.full(lag, run.line[-1])])
    return per_line_peaks(run.coarse, line)


def model_joints(timeline: Timeline, machine: MachineDescription, lines: IntArray
                 ) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """The model's trajectory sampled as LinuxCNC's is, every servo period from its
    start: the joints ``(K, 3)`` (mm; a planar machine's ρ_1, ρ_2 and Z) and the source
    line of the piece running (``lines`` per motion; in a dwell the line before it)."""
    from pkmcheck.mechanisms.parsed import machine_of

    p, curves = timeline.pieces, timeline.curves
    t = np.arange(int(np.ceil(timeline.total / PERIOD)) + 3) * PERIOD
    k = np.clip(np.searchsorted(p.t0, t, side="right") - 1, 0, len(p) - 1)
    tau = np.clip(t - p.t0[k], 0.0, p.duration[k])
    d = np.minimum(p.d0[k] + p.v0[k] * tau + 0.5 * p.a[k] * tau**2, p.d1[k])
    c = p.curve[k]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(curves.length[c] > 0, d / curves.length[c], 0.0)
    xyz = curves.points(c, np.clip(s, 0.0, 1.0))
    parsed = machine_of(machine)
    rho, _ = parsed.mechanism.inverse_kinematics(parsed.to_table(xyz))
    if parsed.spatial is None:  # a planar machine's third joint is its Z slide
        rho = np.concatenate([rho, xyz[:, 2:3]], axis=1)
    return rho, lines[p.motion[k]]


#: (line, joint, kind): a joint's peak of a kind (``joint_velocity``, ``joint_acceleration``)
#: on a source line
Over = tuple[int, str, str]


def assert_line_peaks_agree(name: str, timing: Timing,
                            lcnc: dict[int, tuple[FloatArray, FloatArray]],
                            sampled: dict[int, tuple[FloatArray, FloatArray]],
                            held: list[int], limits: tuple[float, float],
                            limited: tuple[str, ...], velocity_only: frozenset[int] = frozenset()
                            ) -> tuple[set[Over], set[Over]]:
    """LinuxCNC's joint peaks per line (:func:`line_peaks`) against the report's
    certified velocity peaks and the sampled model's acceleration peaks
    (:func:`per_line_peaks` of :func:`model_joints`) on the ``held`` lines (on the
    ``velocity_only`` ones, velocity only): within 5 %, the same (line, joint, kind)
    over the ``limits`` (mm/s, mm/s²) of the ``limited`` joints, and the report's
    certified violations naming every one LinuxCNC ran over, and on velocity no other.
    The (line, joint, kind) over in LinuxCNC and in the report."""
    over_lcnc: set[Over] = set()
    over_sampled: set[Over] = set()
    worst = [0.0, 0.0]
    bad: list[tuple[int, str, str, float, float]] = []
    lines = np.asarray(timing.line)
    for ln in held:
        k = lines == ln
        for j, axis in enumerate(AXES):
            pv = max(np.asarray(timing.peak_velocity[axis])[k])
            peaks = {"joint_velocity": (lcnc[ln][0][j], pv, MIXED_FLOOR_V, limits[0]),
                     "joint_acceleration": (lcnc[ln][1][j], sampled[ln][1][j], FLOOR_A,
                                            limits[1])}
            if ln in velocity_only:
                del peaks["joint_acceleration"]
            for i, (kind, (theirs, ours, floor, limit)) in enumerate(peaks.items()):
                if ours > floor:
                    worst[i] = max(worst[i], abs(theirs / ours - 1))
                if theirs != pytest.approx(ours, rel=0.05, abs=floor):
                    bad.append((ln, axis, kind, float(theirs), float(ours)))
                if axis in limited and theirs > limit:
                    over_lcnc.add((ln, axis, kind))
                if axis in limited and ours > limit:
                    over_sampled.add((ln, axis, kind))
    print(f"{name}: {len(held)} lines, velocity peaks within {worst[0]:.2%}, acceleration "
          f"peaks within {worst[1]:.2%}")
    assert bad == [], "\n".join(map(str, bad))
    assert over_sampled == over_lcnc
    # the report's certified peaks bound the sampled ones (a violation groups
    # consecutive motions: one (line, joint, kind) per motion)
    over_pkm = {(timing.line[m], t.axis, t.kind) for t in timing.violations
                for m in range(t.motions[0], t.motions[1] + 1) if timing.line[m] in held}
    assert over_lcnc <= over_pkm
    assert {o for o in over_pkm if o[2] == "joint_velocity"} == {
        o for o in over_lcnc if o[2] == "joint_velocity"}
    print(f"{name}: over the limits {sorted(over_lcnc)}; the report's certified "
          f"acceleration peaks also over on {sorted(over_pkm - over_lcnc)}")
    return over_lcnc, over_pkm

@pytest.mark.parametrize("name", sorted(MIXED))
def test_mixed_programs_match_linuxcnc(name: str, configs: Callable[..., Path],
                                       tmp_path: Path) -> None:
    """The cycle time to 1 % + 10 ms; per line, on the lines not next to a blend arc
    (LinuxCNC's line signal puts a blend arc's samples with the next line, the model
    with the line before): the joints' velocity peaks (certified) and acceleration
    peaks (the model's trajectory sampled every period, as LinuxCNC's) to 5 %, the
    (line, joint, kind) over the limits alike, and the report's certified violations
    naming all of them (docs/timing.md)."""
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner.blend import ARC
    from pkmcheck.planner.chain import blended_motions
    from pkmcheck.planner.model import plan_timeline
    from pkmcheck.timing import effective_feeds

    machine, source, least_over, unheld = MIXED[name]
    text = source()
    config = configs(machine)
    program = tmp_path / f"{name}.ngc"
    program.write_text(text)
    checked = check_program(text, machine, ini=(config / "pkmcheck.ini").read_text())
    report, motions = checked.report, checked.program.motions
    timing = report.timing
    assert report.ok and timing is not None and timing.model == "blend"
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, report.machine.rapid_rate, curves.length)
    arcs = np.flatnonzero(blended_motions(motions, curves, timing.dynamics, feeds
                                          ).blends.kind == ARC)
    near_arc = set(motions.line[arcs].tolist()) | set(motions.line[arcs + 1].tolist())
    # in real time: under libfaketime the task's dwell (counted on its clock, in its
    # cycles) is 20-90 ms longer from run to run
    run = run_program(config, program, tmp_path / "run", speed=1)
    assert run.result["errors"] == [] and run.result["finished"], run.output[-3000:]
    cycle, _ = path_speed(run)
    print(f"{name}: LinuxCNC {cycle:.3f} s, pkmcheck {timing.cycle_time_s:.3f} s")
    assert timing.cycle_time_s == pytest.approx(cycle, rel=0.01, abs=0.010)
    lines = np.asarray(timing.line)
    lcnc = line_peaks(run, int(lines[0]))
    # the model's own trajectory sampled and differentiated as LinuxCNC's is: the
    # certified peaks are instantaneous, LinuxCNC's 1 ms second differences average a
    # ramp of a period or two (at 2.3 mm/s the corpus's ramps last about 1 ms)
    timeline = plan_timeline(motions, curves, timing.dynamics, feeds)
    sampled = per_line_peaks(*model_joints(timeline, report.machine, motions.line))
    # a zero-length motion is not queued by LinuxCNC: no samples, no peaks
    ran = set(lines[np.asarray(timing.duration_s) > 0].tolist())
    held = [ln for ln in np.unique(lines).tolist()
            if ln not in near_arc and ln in ran and ln not in unheld]
    assert len(held) >= 9
    over_lcnc, _ = assert_line_peaks_agree(
        name, timing, lcnc, sampled, held, (JOINT_VELOCITY, JOINT_ACCELERATION), AXES[:2])
    assert len({o for o in over_lcnc if o[2] == "joint_velocity"}) >= least_over


#: Junctions with an arc, at 100 mm/s (80 on the helix) on the isotropic machine, each
#: after a rapid in exact stop: name: (program, the junctions' kinds, the agreement
#: reached on the cycle time (s), on the path speed at every period (mm/s)). A helix
#: into a line at its 2.4° pitch (no blend arc out of one plane: a parabolic blend,
#: whose two superposed motions the model times as one carried through: 10.5 mm/s
#: apart during the blend), a line into a half circle and on into a tangent line at
#: P0.01, P0.1 and P1 (a line–arc blend arc, sized between the tangents: 4.9 mm/s apart
#: on P1's 2.4 mm arc, where the circle's curvature counts), an arc into a line and an
#: arc into an arc (their blend arcs), two moves in G61 meeting at 90° (no blend, both
#: at 90 % of their acceleration)
CURVED: dict[str, tuple[str, list[str], float, float]] = {
    "helix-line": ("G64 P0.05\nG2 X0 Y-10 Z-4 I0 J-15 F4800\nG1 X0 Y10 Z-4.85\n",
                   ["parabolic"], 0.015, 11.0),
    **{f"line-arc-p{p}": (f"G64 P{p}\nG1 X0 Y0 F6000\nG2 X20 Y0 I10 J0\nG1 X20 Y-40\n",
                          ["arc", "tangent"], 0.003, 5.5 if p == "1" else 1.5)
       for p in ("0.01", "0.1", "1")},
    "arc-line": ("G64 P0.1\nG1 X-20 Y0 F6000\nG2 X0 Y0 I10 J0\nG1 X0 Y-40\n",
                 ["arc", "tangent"], 0.003, 1.5),
    "arc-arc": ("G64 P0.1\nG2 X0 Y0 I10 J0 F6000\nG2 X0 Y-20 I0 J-10\n", ["arc"], 0.003,
                1.5),
    "g61-corner": ("G61\nG1 X0 Y0 F6000\nG1 X0 Y40\n", ["stop"], 0.003, 1.5),
}
#: where each program's first motion starts (the rapid's end)
CURVED_START = {"helix-line": "X0 Y-10", "arc-arc": "X-20 Y0"}


@pytest.mark.parametrize("name", sorted(CURVED))
def test_arc_blends_match_linuxcnc(name: str, configs: Callable[..., Path],
                                   tmp_path: Path) -> None:
    """The junctions involving an arc (arc_blends) and G61's corners: the kinds the
    model picks, the cycle time to 1 % + 10 ms (and the agreement reached), the path
    speed at every period, and on the G61 corner the 90 % of the acceleration."""
    from pkmcheck.curves import curves_from_motions
    from pkmcheck.planner.blend import ARC, PARABOLIC, STOP, TANGENT
    from pkmcheck.planner.chain import blended_motions
    from pkmcheck.planner.model import plan_timeline
    from pkmcheck.timing import effective_feeds

    body, kinds, reached, speed_reached = CURVED[name]
    text = (f"G21 G90 G17 G94 G61.1\nG0 {CURVED_START.get(name, 'X-40 Y0')} Z0\n"
            f"{body}M2\n")
    config = configs("isotropic")
    program = tmp_path / f"{name}.ngc"
    program.write_text(text)
    checked = check_program(text, "isotropic", ini=(config / "pkmcheck.ini").read_text())
    report, motions = checked.report, checked.program.motions
    timing = report.timing
    assert timing is not None and timing.model == "blend"
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, report.machine.rapid_rate, curves.length)
    chain = blended_motions(motions, curves, timing.dynamics, feeds)
    names = {STOP: "stop", TANGENT: "tangent", ARC: "arc", PARABOLIC: "parabolic"}
    assert [names[int(c)] for c in chain.blends.kind[1:]] == kinds
    run = run_program(config, program, tmp_path / "run")
    assert run.result["errors"] == [] and run.result["finished"], run.output[-3000:]
    cycle, speed = path_speed(run)
    print(f"{name}: LinuxCNC {cycle:.4f} s, pkmcheck {timing.cycle_time_s:.4f} s")
    assert timing.cycle_time_s == pytest.approx(cycle, rel=0.01, abs=0.010)
    assert timing.cycle_time_s == pytest.approx(cycle, abs=reached)
    timeline = plan_timeline(motions, curves, timing.dynamics, feeds)
    model = timeline.speed_at((np.arange(speed.size) + 0.5) * PERIOD)
    print(f"{name}: path speed within {np.abs(speed - model).max():.2f} mm/s")
    assert np.abs(speed - model).max() < speed_reached
    if name == "g61-corner":
        # both moves ramp at 1800 mm/s² in LinuxCNC (its speed's differences) and the model
        first = int(timeline.pieces.t0[timeline.pieces.motion == 1][0] / PERIOD) + 3
        ramps = np.abs(np.diff(speed[first:])) / PERIOD
        assert np.median(ramps[ramps > 100]) == pytest.approx(1800.0, rel=0.01)
        assert chain.acceleration[1:].tolist() == pytest.approx([1800.0, 1800.0])

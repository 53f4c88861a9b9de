"""The joints' certified peaks under the planner (``certified_joint_peaks``) against dense
sampling of the joints' rates along every piece of the timeline: random custom machines
and random motions (lines, rapids, arcs in any plane, helices, full turns), the presets on
arcs, a helix and a spline, and closed forms on the serial machine. Seeded."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.curves import curves_from_motions
from pkmcheck.dynamics import default_dynamics
from pkmcheck.gcode.motions import Motions
from pkmcheck.kinematics import MachineDescription, preset
from pkmcheck.pipeline import check_program
from pkmcheck.planner import plan
from pkmcheck.planner.joints import (
    PEAK_RTOL,
    WINDOW_S,
    JointPeaks,
    certified_joint_peaks,
)
from pkmcheck.planner.rates import rates_at
from pkmcheck.planner.timeline import INSTANT_S, Pieces, Timeline, timeline_of_plan
from pkmcheck.timing import effective_feeds
from tests.support.bruteforce import make_motions
from tests.validate.test_random_machines import random_machine, random_rows

#: Instants sampled per piece by the oracle.
DENSE = 1500


def _timeline(motions: Motions, machine: MachineDescription) -> Timeline:
    curves = curves_from_motions(motions)
    feeds = effective_feeds(motions, machine.rapid_rate, curves.length)
    return timeline_of_plan(plan(motions, curves, default_dynamics(machine), feeds), curves)


def _dense(timeline: Timeline, machine: MachineDescription
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Motion, time and ``|ρ̇|, |ρ̈|`` ``(K, 6)`` at DENSE instants of every piece, from
    the piece's own speed law (``d = d_0 + v_0 τ + a τ²/2``) and the closed-form rates;
    a piece of at most ``INSTANT_S`` is an instant, not a stretch the machine runs."""
    p = timeline.pieces
    real = p.duration > INSTANT_S
    p = Pieces(**{f.name: getattr(p, f.name)[real] for f in dataclasses.fields(p)})
    u = np.linspace(0.0, 1.0, DENSE)
    tau = p.duration[:, None] * u
    dist = p.d0[:, None] + p.v0[:, None] * tau + 0.5 * p.a[:, None] * tau**2
    curve = np.repeat(p.curve, DENSE)
    length = timeline.curves.length[curve]
    s = np.where(length > 0, np.clip(dist.ravel() / np.where(length > 0, length, 1), 0, 1), 0)
    speed = np.maximum(p.v0[:, None] + p.a[:, None] * tau, 0.0).ravel()
    vel, acc = rates_at(timeline.curves, machine, curve, s, speed, np.repeat(p.a, DENSE),
                        length)
    return (np.repeat(p.motion, DENSE), (p.t0[:, None] + tau).ravel(),
            np.abs(np.concatenate([vel, acc], axis=1)))


def _check(timeline: Timeline, machine: MachineDescription, lim: np.ndarray,
           got: JointPeaks) -> int:
    """Every promise of ``got`` against dense sampling; the number of (motion, joint,
    kind) over their limits."""
    assert got.upper is not None
    motion, t, val = _dense(timeline, machine)
    over_count = 0
    for m in range(timeline.motions):
        rows = motion == m
        v = val[rows]
        if not rows.any():  # instants only (a motion that does not move): nothing runs
            assert (got.upper[m] == 0).all() and (got.peaks[m] == 0).all(), m
            continue
        if not np.isfinite(v).all():  # out of reach: no bound promised
            continue
        dense_max = v.max(axis=0)
        # the upper bounds hold every sampled value; the attained values are below them
        assert (dense_max <= got.upper[m] * (1 + 1e-9) + 1e-9).all(), m
        assert (got.peaks[m] <= got.upper[m] * (1 + 1e-12) + 1e-12).all(), m
        for q in range(6):
            if got.upper[m, q] <= lim[q]:  # proven under: nowhere over, no window
                assert dense_max[q] <= lim[q] * (1 + 1e-9)
                assert np.isnan(got.windows[m, 2 * q])
                continue
            over_count += 1
            # over the limit: the peak to PEAK_RTOL, attained at least as high as sampled
            assert got.upper[m, q] - got.peaks[m, q] <= PEAK_RTOL * got.peaks[m, q] * 1.000001
            assert dense_max[q] <= got.peaks[m, q] * (1 + PEAK_RTOL) * (1 + 1e-9)
            hot = t[rows][v[:, q] > lim[q]]
            if hot.size and got.peaks[m, q] > lim[q] * (1 + 10 * PEAK_RTOL):
                start, end = got.windows[m, 2 * q], got.windows[m, 2 * q + 1]
                step = np.diff(t[rows]).max()
                # the window holds every sampled instant over the limit, to WINDOW_S
                assert start <= hot.min() + 1e-9 and end >= hot.max() - 1e-9, (m, q)
                assert start >= hot.min() - WINDOW_S - step, (m, q)
                assert end <= hot.max() + WINDOW_S + step, (m, q)
    return over_count


@settings(max_examples=6, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**20))
def test_certified_peaks_hold_dense_sampling_on_random_machines(seed: int) -> None:
    rng = np.random.default_rng(seed)
    machine = random_machine(rng)
    rows = random_rows(rng, float(rng.choice([5.0, 20.0, 80.0])), 5)
    motions = make_motions(rows)
    timeline = _timeline(motions, machine)
    # limits around the sampled peaks, so that some motions are over and some under
    _, _, val = _dense(timeline, machine)
    finite = np.isfinite(val).all(axis=1)
    lim = np.median(val[finite], axis=0) * rng.uniform(0.5, 2.0, 6) + 1e-3
    got = certified_joint_peaks(timeline, machine, lim[:3], lim[3:])
    _check(timeline, machine, lim, got)


@pytest.mark.parametrize("name", ["isotropic", "biglide"])
def test_certified_peaks_on_arcs_a_helix_and_a_spline(name: str) -> None:
    source = ("G21 G90 G0 X-20 Y10\nG1 X25 Y-15 F3000\nG2 X5 Y5 I-10 J10 F2400\n"
              "G3 X5 Y5 Z-3 I0 J-8 F1800\nG5 I10 J0 P-10 Q5 X-25 Y20\nG0 X0 Y0 Z0\nM2\n")
    checked = check_program(source, name)
    machine, motions = checked.report.machine, checked.program.motions
    timeline = _timeline(motions, machine)
    _, _, val = _dense(timeline, machine)
    lim = np.array([60.0, 60.0, 30.0, 900.0, 900.0, 900.0])
    got = certified_joint_peaks(timeline, machine, lim[:3], lim[3:])
    assert _check(timeline, machine, lim, got) >= 6
    # under limits nowhere reached every motion is proven under, nothing refined past the
    # pieces: the attained values are the pieces' ends, the bounds above every sample
    big = np.full(6, 1e9)
    free = certified_joint_peaks(timeline, machine, big[:3], big[3:])
    assert np.isnan(free.windows).all()
    assert _check(timeline, machine, big, free) == 0
    assert val.max() <= 1e9


def test_serial_machine_closed_forms() -> None:
    """On the serial machine ρ = P: X100 at 150 mm/s (a = 2000 mm/s², ramps of 75 ms over
    5.625 mm, cruise 0.5917 s) has ρ̇_1 = 150 exactly, over a 100 mm/s limit from
    t = 50 ms to the symmetric instant before the end; its ρ̈_1 = ±2000 on the ramps, over
    1500 from the start to the end."""
    machine = preset("ppp")
    checked = check_program("G21 G90 G1 X100 F9000\nM2\n", machine)
    timeline = _timeline(checked.program.motions, checked.report.machine)
    got = certified_joint_peaks(timeline, checked.report.machine,
                                np.array([100.0, 100.0, 100.0]),
                                np.array([1500.0, 1500.0, 1500.0]))
    assert got.peaks[0] == pytest.approx([150.0, 0.0, 0.0, 2000.0, 0.0, 0.0], abs=1e-9)
    assert got.upper is not None
    assert got.upper[0] == pytest.approx(got.peaks[0], abs=1e-9)
    total = 2 * 0.075 + (100.0 - 150.0 * 0.075) / 150.0
    assert timeline.total == pytest.approx(total)
    start, end = got.velocity_over[0, 0]
    assert start == pytest.approx(0.05, abs=WINDOW_S)
    assert end == pytest.approx(total - 0.05, abs=WINDOW_S)
    assert start <= 0.05 and end >= total - 0.05  # never later, never earlier
    assert got.acceleration_over[0, 0] == pytest.approx([0.0, total], abs=1e-12)
    assert np.isnan(got.velocity_over[0, 1:]).all()
    assert math.isnan(got.acceleration_over[0, 2, 0])


def test_a_peak_not_proven_within_its_limit_is_reported_with_its_bound() -> None:
    """The upper bound decides: a joint whose attained peak is under its limit but whose
    bound is over it is a warning naming both; ``max_feed`` comes from the bound."""
    from pkmcheck.timed import timed_violations

    checked = check_program("G21 G90 G1 X10 F600\nG1 X20\nM2\n", "isotropic")
    motions = checked.program.motions
    dyn = default_dynamics(checked.report.machine).model_copy(
        update={"joint_max_velocity": (10.0, 10.0, 10.0)})
    peaks = np.zeros((2, 6))
    upper = np.zeros((2, 6))
    peaks[1, 0], upper[1, 0] = 9.995, 10.005  # within PEAK_RTOL of the limit, either side
    windows = np.full((2, 12), np.nan)
    windows[1, :2] = (1.1, 1.9)
    got = timed_violations(motions, JointPeaks(peaks, windows, upper), dyn,
                           np.array([10.0, 10.0]))
    assert len(got) == 1
    v = got[0]
    assert (v.kind, v.axis, v.line, v.worst, v.t_start_s, v.t_end_s) == (
        "joint_velocity", "rho1", 2, 9.995, 1.1, 1.9)
    assert "reaches 9.995 mm/s, up to 10" in v.message and "not proven within" in v.message
    assert v.max_feed == pytest.approx(10.0 * 60.0 * 10.0 / 10.005)


def test_a_motion_that_only_cruises_accelerates_no_joint() -> None:
    """A chain of collinear G64 lines at 10 mm/s on the serial machine (ρ = P): the first
    line ramps up at 2000 mm/s² for 5 ms, the last, the queue's drained end, down at
    half that, and every line between runs at constant speed, so its ρ̈ is 0 exactly.
    The trapezoids of those lines have ramps of no duration, and such a ramp carries no
    acceleration: given the segment's, it made every line peak at 2000 mm/s² and one
    warning of 7.8 s over a 1000 mm/s² joint limit out of a 5 ms ramp."""
    source = "G21 G90 G64\nG1 X0 Y0 F600\n" + "".join(f"X{2 * k}\n" for k in range(1, 41))
    timing = check_program(source + "M2\n", "ppp",
                           ini="[JOINT_0]\nMAX_ACCELERATION = 1000\n").report.timing
    assert timing is not None
    assert timing.line == list(range(2, 43))
    assert timing.peak_velocity is not None and timing.peak_acceleration is not None
    # line 2 does not move (the tool is at X0 Y0 already)
    assert timing.peak_velocity["rho1"] == pytest.approx([0.0] + [10.0] * 40, abs=1e-9)
    assert timing.peak_acceleration["rho1"] == pytest.approx(
        [0.0, 2000.0] + [0.0] * 38 + [1000.0], abs=1e-9)
    (over,) = timing.violations  # the last line's 1000 mm/s² is at the limit, not over
    assert (over.kind, over.axis, over.line, over.last_line) == (
        "joint_acceleration", "rho1", 3, 3)
    assert (over.t_start_s, over.t_end_s) == pytest.approx((0.0, 10.0 / 2000.0), abs=1e-9)


def test_a_cruising_parallel_machine_s_joints_accelerate_as_the_ik_does() -> None:
    """Off the isotropic point, the joints of a parallel machine accelerate along a line
    run at constant speed (ρ̈ = v² H): the certified peaks of the chain's cruising lines
    hold the largest central second difference of the inverse kinematics along each, to
    ``UNDER_RTOL``, some 0.07–0.2 mm/s² at 10 mm/s where the segments' own 2000 mm/s² had
    been taken."""
    from pkmcheck.frames import machine_to_table
    from pkmcheck.mechanisms.parsed import kinematics_for
    from pkmcheck.planner.joints import UNDER_RTOL

    step = np.array([0.5, 0.3])
    source = "G21 G90 G17 G64\nG0 X10 Y40\nG1 F600 X11 Y40\n" + "".join(
        f"X{11 + k * step[0]:.3f} Y{40 + k * step[1]:.3f}\n" for k in range(1, 60))
    checked = check_program(source + "M2\n", "isotropic", ini="[TRAJ]\n")
    timing, machine = checked.report.timing, checked.report.machine
    assert timing is not None and timing.peak_acceleration is not None
    kin = kinematics_for(machine)
    v = 10.0  # mm/s along the chain, its lines' direction
    h = 1e-3  # s
    for m in range(10, 50):  # lines 14 … 53, far from the chain's ends
        start = np.array([11.0, 40.0]) + m * step
        t = np.linspace(h, np.linalg.norm(step) / v - h, 200)
        along = step / np.linalg.norm(step)
        rho = [kin.inverse_kinematics(machine_to_table(
            machine, start + np.outer((t + d) * v, along)))[0] for d in (-h, 0.0, h)]
        second = np.abs((rho[2] - 2 * rho[1] + rho[0]) / h**2).max(axis=0)
        for i, axis in enumerate(("rho1", "rho2")):
            peak = timing.peak_acceleration[axis][m + 2]
            assert peak == pytest.approx(second[i], rel=UNDER_RTOL + 1e-4), (m, axis)
            assert peak < 1.0


def test_an_instant_at_a_jump_of_curvature_is_no_peak() -> None:
    """LinuxCNC's 3D_Chips sample, timed on ``isotropic``: where a blend arc ends at its
    peak speed, its cruise and its ramp down last no time, and the next curve has another
    curvature; evaluated on their own (the arc's centripetal term, no tangential
    acceleration) those instants gave 46 of its 1,215 segments a joint acceleration more
    than 1 % over anything the machine runs. The instants are left out: every attained
    peak is within 1 % of the densely sampled rates of the pieces that last."""
    from pkmcheck.planner.naivecam import queued_timeline
    from tests.support.references import CORPUS, require

    path = CORPUS / "linuxcnc__3D_Chips.ngc"
    require(path.is_file(), str(path), "../shared/gcode-corpus beside the repository")
    checked = check_program(path.read_bytes(), "isotropic")
    machine, motions = checked.report.machine, checked.program.motions
    curves = curves_from_motions(motions)
    timeline, _ = queued_timeline(motions, curves, default_dynamics(machine),
                                  effective_feeds(motions, machine.rapid_rate, curves.length),
                                  None)
    p = timeline.pieces
    # the segments with an instant on an arc, sampled densely (the others' pieces meet
    # end to end on one curve, where an instant is its neighbours' value)
    hit = np.unique(p.motion[(p.duration <= INSTANT_S) & timeline.curves.is_arc[p.curve]])
    assert timeline.motions == 1215 and hit.size >= 46
    big = np.full(3, 1e12)
    got = certified_joint_peaks(timeline, machine, big, big, under_rtol=0.01)
    keep = np.isin(p.motion, hit)
    sampled = dataclasses.replace(timeline, pieces=Pieces(
        **{f.name: getattr(p, f.name)[keep] for f in dataclasses.fields(p)}))
    motion, _, val = _dense(sampled, machine)
    dense = np.zeros((timeline.motions, 6))
    np.maximum.at(dense, motion, val)
    assert (got.peaks[hit, 3:5] <= dense[hit, 3:5] * 1.01 + 1e-9).all()

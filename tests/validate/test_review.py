"""Adversarial review of the certified engine against brute force (:mod:`.bruteforce`).

Random custom 2-PRR machines (any rail origins and angles, unequal legs, working and
assembly modes −1, explicit joint limits, narrow or very wide λ bounds, carrier tool or
table), chains of short moves for the fast pass (tile edges, zero-length and Z-only
moves, tiny XY extents), arcs of radius 1e-3 to 1e4 mm, multi-turn helices, G18/G19,
radius mismatches, G93 and rapids, interpreted programs with G55, G92 and G10 L2 R.
Everything is seeded; the file runs in well under a minute.

Regressions found by this review:

- a straight move leaving a leg's reach: ρ (ν clipped to the reach) has a kink there
  whose value the end points do not show, so a joint-limit stretch just before the reach
  limit was proven valid and never reported;
- ``max_feed`` of a joint-speed warning came from 33 coarse samples, so on a sharp peak
  it was above the feed the actuators can hold.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as hst

from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import PLANE_AXES, InterpretedProgram, MotionKind, Motions
from pkmcheck.kinematics import MachineDescription, preset
from pkmcheck.report import KINDS, Report
from pkmcheck.validate import validate_program
from tests.support.bruteforce import (
    PARALLEL_THRESHOLD,
    curve,
    make_motions,
    mechanism,
    path_length,
    predicates,
    stretches,
    subtract,
)

from .test_bruteforce import ENTRY_TOL_MM, T0, compare, feed_of, iso, machine_xy

#: Containment slack for random motions: the engine accepts violations shallower than
#: its decision band ε = 1e-9 (module docstring of pkmcheck.validate); at the crossing
#: angles of these motions that is a few nm of path at most.
SLACK_MM = 1e-5

ALL = tuple(KINDS)
NO_JOINTS = ("unreachable", "serial_singularity", "z_limit")


def validate(machine: MachineDescription, rows: list[dict[str, object]]) -> tuple[Report, Motions]:
    motions = make_motions(rows)
    return validate_program(InterpretedProgram(motions, (), len(rows), "mm"), machine), motions


def covers(
    report: Report, motions: Motions, i: int, kind: str, samples: int
) -> list[tuple[float, float]]:
    """Every true stretch of ``kind`` lies in a reported one (the no-miss half of
    :func:`compare`, for motions that also leave the reach). Inside a reported
    ``unreachable`` stretch the engine reports nothing else (the mechanism does not exist
    there; brute force's ν is clipped), so the truth is cut by those stretches first."""
    preds = predicates(report.machine, motions, i, feed_of(report.machine, motions, i))
    ell = path_length(motions, i)
    tol = SLACK_MM / ell if ell > 0 else 0.0
    got = [v.s for v in report.violations if v.motion == i and v.kind == kind]
    cut = sorted(v.s for v in report.violations if v.motion == i and v.kind == "unreachable")
    truth = [
        (a, b) for a, b in subtract(stretches(preds[kind], samples), cut) if b - a > 2 * tol
    ]
    for t0, t1 in truth:
        hit = [g for g in got if g[0] <= t0 + tol and g[1] >= t1 - tol]
        assert hit, (kind, (t0, t1), got)
    return truth


def check_motion(report: Report, motions: Motions, i: int, samples: int) -> None:
    """:func:`compare` on every kind where the legs reach; on a motion that leaves the
    reach, compare what brute force can judge and the coverage of the joint limits."""
    found = compare(report, motions, i, kinds=("unreachable",), samples=samples, slack_mm=SLACK_MM)
    if not found["unreachable"]:
        compare(report, motions, i, kinds=ALL, samples=samples, slack_mm=SLACK_MM)
        return
    compare(report, motions, i, kinds=NO_JOINTS, samples=samples, slack_mm=SLACK_MM)
    covers(report, motions, i, "joint_limit", samples)


# --- random custom machines ---------------------------------------------------------------


def random_machine(rng: np.random.Generator) -> MachineDescription:
    """A random 2-PRR whose table origin is a reachable, non-singular posture; joint limits
    around its joints, λ bounds around its λ (or very wide: singularities bind first)."""
    base = preset("isotropic")
    while True:
        legs = tuple(
            leg.model_copy(
                update={
                    "rail_origin": (float(rng.uniform(-300, 300)), float(rng.uniform(-300, 300))),
                    "rail_angle_deg": float(rng.uniform(-180, 180)),
                    "length": float(rng.uniform(150, 600)),
                    "working_mode": int(rng.choice([-1, 1])),
                }
            )
            for leg in base.legs
        )
        probe = base.model_copy(
            update={
                "legs": legs,
                "joint_limits": ((-1e4, 1e4), (-1e4, 1e4)),
                "table_origin": (0.0, 0.0),
            }
        )
        p0 = rng.uniform(-300, 300, 2)
        ps = mechanism(probe, p0[None, :])
        det = float(ps.det[0])
        if not (ps.reach[0] <= 1.0).all() or abs(det) < 0.05:
            continue
        lam = ps.lam[0]
        rho = ps.joints[0]
        w = rng.uniform(5, 300, 2)
        return probe.model_copy(
            update={
                "assembly_mode": int(np.sign(det)) * (1 if rng.random() < 0.9 else -1),
                "lambda_bounds": (1e-3, 1e3)
                if rng.random() < 0.4
                else (float(lam[0] * rng.uniform(0.5, 0.99)), float(lam[1] * rng.uniform(1.01, 2))),
                "joint_limits": (
                    (float(rho[0] - w[0] * rng.uniform(0.2, 1)), float(rho[0] + w[0])),
                    (float(rho[1] - w[1]), float(rho[1] + w[1] * rng.uniform(0.2, 1))),
                ),
                "table_origin": (float(p0[0]), float(p0[1])),
                "carrier": str(rng.choice(["table", "tool"])),
                "z_travel": (-float(rng.uniform(1, 50)), float(rng.uniform(1, 50))),
                "max_joint_speed": tuple(float(x) for x in rng.uniform(1000, 30000, 3)),
            }
        )


def random_rows(rng: np.random.Generator, size: float, n: int) -> list[dict[str, object]]:
    """A chain of ``n`` random lines, rapids, G93 lines and arcs (any plane, turns, full
    circles) within ``size`` mm of program zero."""
    rows: list[dict[str, object]] = []
    p = np.array([*rng.uniform(-size, size, 2), rng.uniform(-30, 30)])
    for _ in range(n):
        kind = str(rng.choice(["line", "rapid", "arc", "arc", "g93"]))
        q = np.array([*rng.uniform(-size, size, 2), rng.uniform(-30, 30)])
        if rng.random() < 0.3:
            q = p + rng.normal(0, size / 20, 3)
        row: dict[str, object] = {
            "start": tuple(p),
            "end": tuple(q),
            "feed": float(rng.uniform(100, 20000)),
        }
        if kind == "rapid":
            row["kind"] = MotionKind.RAPID
        elif kind == "g93":
            row.update(kind=MotionKind.LINE, inverse_time=float(rng.uniform(1, 500)))
        elif kind == "arc":
            plane = int(rng.choice([0, 0, 1, 2]))
            a, b, nrm = PLANE_AXES[plane]
            c = np.empty(3)
            mid, d = 0.5 * (p + q), q - p
            t = rng.normal(0, 1)
            c[a], c[b], c[nrm] = mid[a] - t * d[b], mid[b] + t * d[a], p[nrm]
            if rng.random() < 0.2:  # a full circle (helical)
                q = p.copy()
                q[nrm] += rng.uniform(-5, 5)
                c[a] = p[a] + rng.uniform(-size / 3, size / 3)
                c[b] = p[b] + rng.uniform(-size / 3, size / 3)
            row.update(
                kind=MotionKind.ARC,
                end=tuple(q),
                center=tuple(c),
                plane=plane,
                direction=int(rng.choice([-1, 1])),
                turns=int(rng.choice([0, 0, 0, 1, 3])),
            )
        else:
            row["kind"] = MotionKind.LINE
        rows.append(row)
        p = q
    return rows


@pytest.mark.parametrize("seed", range(8))
def test_random_custom_machines_match_brute_force(seed: int) -> None:
    rng = np.random.default_rng(1000 + seed)
    machine = random_machine(rng)
    rows = random_rows(rng, float(rng.choice([20.0, 80.0, 200.0])), 3)
    report, motions = validate(machine, rows)
    for i in range(len(rows)):
        check_motion(report, motions, i, samples=40_000)


# --- regressions --------------------------------------------------------------------------


def test_line_leaving_the_reach_reports_the_joint_limit_before_it() -> None:
    """Leg 1 of the isotropic design: ρ_1 = Px − √(L² − Py²). Px 300 → 200 while Py goes
    300 → 450 (out of reach at Py = 400, s = 2/3): ρ_1 climbs steeply to Px = 233.3 at
    the reach limit, above the upper limit 220 from Py ≈ 399.77 on, 0.27 mm of path
    before the serial-singularity stretch, while both end values (35.4 and 200) are
    below it. The engine used to prove the whole move valid for joint limits."""
    m = iso(joint_limits=((-250.0, 220.0), (-1000.0, 1000.0)), lambda_bounds=(1e-3, 1e3))
    rows = [
        {
            "kind": MotionKind.LINE,
            "start": (*machine_xy(300.0, 300.0), 0.0),
            "end": (*machine_xy(200.0, 450.0), 0.0),
        }
    ]
    report, motions = validate(m, rows)
    compare(report, motions, 0, kinds=NO_JOINTS, samples=200_000)
    (truth,) = covers(report, motions, 0, "joint_limit", 200_000)
    serial = [v for v in report.violations if v.kind == "serial_singularity"]
    assert serial and serial[0].s[0] > truth[0] + 1e-3
    (v,) = [v for v in report.violations if v.kind == "joint_limit"]
    ell = path_length(motions, 0)
    assert (truth[0] - v.s[0]) * ell <= ENTRY_TOL_MM
    assert v.axis == "rho1" and v.limit == 220.0


@pytest.mark.parametrize("py", [390.0, 399.9])
def test_max_feed_is_a_feed_the_actuators_hold(py: float) -> None:
    """An arc whose top passes near leg 1's serial singularity: |ρ̇_1| per unit feed has a
    sharp peak there. max_feed must be max_joint_speed / that peak (the engine used to
    take it from 33 coarse samples: up to 0.06 % too high)."""
    m = iso(
        joint_limits=((-1e4, 1e4), (-1e4, 1e4)),
        lambda_bounds=(1e-3, 1e3),
        max_joint_speed=(1000.0, 1e9, 1e9),
    )
    cx, cy = machine_xy(300.0, py - 50.0)
    rows = [
        {
            "kind": MotionKind.ARC,
            "start": (cx - 50.0, cy, 0.0),
            "end": (cx + 50.0, cy, 0.0),
            "center": (cx, cy, 0.0),
            "direction": 1,
            "feed": 1000.0,
        }
    ]
    report, motions = validate(m, rows)
    ell = path_length(motions, 0)
    speed = [v for v in report.violations if v.kind == "joint_speed"]
    assert len(speed) == 2
    for v in speed:
        s = np.linspace(v.s[0], v.s[1], 400_001)
        pts = curve(motions, 0, s)
        dp = -np.gradient(pts[:, :2], s, axis=0) / ell  # table velocity per unit feed
        inv = mechanism(report.machine, np.asarray(T0)[None, :] - pts[:, :2]).inverse_jacobian
        peak = np.abs(np.einsum("nij,nj->ni", inv, dp)[:, 0]).max()
        hold = 1000.0 / peak
        assert v.max_feed is not None
        assert v.max_feed <= hold * (1 + 1e-7)
        assert v.max_feed == pytest.approx(hold, rel=1e-6)
        assert v.worst == pytest.approx(1000.0 * peak, rel=1e-6)


# --- the fast pass on random machines -----------------------------------------------------


def _walk(rng: np.random.Generator, n: int, size: float) -> np.ndarray:
    """A random walk of short moves (1 µm to 3 mm), with zero-length and Z-only moves."""
    pts = [np.zeros(3)]
    d = np.array([1.0, 0.0])
    for _ in range(n):
        p = pts[-1].copy()
        r = rng.random()
        if r < 0.05:
            pass
        elif r < 0.1:
            p[2] += rng.uniform(-1, 1)
        else:
            d = d + rng.normal(0, 0.3, 2)
            d /= np.linalg.norm(d)
            p[:2] += 10 ** rng.uniform(-3, 0.5) * d
            p[2] += rng.normal(0, 0.05)
            if np.linalg.norm(p[:2]) > size:
                d = -p[:2] / np.linalg.norm(p[:2])
        if abs(p[2]) > 2.2:  # wander around the Z travel (±2 in the tests), not away
            p[2] = math.copysign(2.2, p[2]) - (p[2] - math.copysign(2.2, p[2]))
        pts.append(p)
    return np.array(pts)


@pytest.mark.parametrize("seed", range(4))
def test_fast_pass_chains_on_random_machines(seed: int) -> None:
    """Chains of short moves wandering across joint, λ, Z and speed limits of random
    machines, a third of their vertices snapped onto the fast pass's tile lines: no motion
    that brute force finds violating (400 samples each) goes unreported, every reported
    motion does violate, and a sample of them matches brute force exactly."""
    rng = np.random.default_rng(77 + seed)
    machine = random_machine(rng).model_copy(update={"z_travel": (-2.0, 2.0)})
    size = (0.5, 5.0, 30.0, 30.0)[seed]
    pts = _walk(rng, 700, size)
    if seed == 3:  # one excursion 3 m away: a huge XY extent, tiles of ~12 mm
        pts = np.insert(pts, 350, [[3000.0, -1000.0, 0.0], pts[349]], axis=0)
    x0, y0 = pts[:, 0].min(), pts[:, 1].min()
    h = max(np.ptp(pts[:, 0]), np.ptp(pts[:, 1]), 1e-3) / 256  # the fast pass's tile
    snap = rng.random(len(pts)) < 0.3
    pts[snap, 0] = x0 + np.round((pts[snap, 0] - x0) / h) * h
    pts[snap, 1] = y0 + np.round((pts[snap, 1] - y0) / h) * h
    rows: list[dict[str, object]] = [
        {
            "kind": MotionKind.LINE if rng.random() < 0.7 else MotionKind.RAPID,
            "start": tuple(pts[k]),
            "end": tuple(pts[k + 1]),
            "feed": float(rng.uniform(50, 1500)),
        }
        for k in range(len(pts) - 1)
    ]
    report, motions = validate(machine, rows)
    flagged = {(v.motion, v.kind) for v in report.violations}
    s = np.linspace(0.0, 1.0, 400)
    truth = set()
    for i in range(len(rows)):
        ell = float(np.linalg.norm(pts[i + 1] - pts[i]))
        preds = predicates(machine, motions, i, feed_of(machine, motions, i), ell=ell)
        kinds = NO_JOINTS if preds["unreachable"](s).any() else ALL
        truth |= {(i, k) for k in kinds if preds[k](s).any()}
    assert truth, "the walk should cross some limit"
    assert truth <= flagged
    accepted = set(range(len(rows))) - {i for i, _ in flagged}
    assert len(accepted) > 20  # valid moves too: the fast pass had work to do
    # reported where 400 samples saw nothing (a stretch between samples), and a sample of
    # the rest: exactly brute force's stretches
    odd = {i for i, _ in flagged - truth}
    for i in sorted(odd | set(sorted({i for i, _ in flagged})[::25])):
        check_motion(report, motions, i, samples=20_000)


# --- arcs -----------------------------------------------------------------------------------

WIDE = iso(joint_limits=((-120.0, 150.0), (-60.0, 220.0)), lambda_bounds=(0.6, 1.6))


@settings(
    max_examples=14, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(
    log_r=hst.floats(-3.0, 4.0),
    start_angle=hst.floats(-math.pi, math.pi),
    sweep_frac=hst.floats(0.0, 1.0),
    turns=hst.integers(0, 3),
    plane=hst.sampled_from([0, 0, 1, 2]),
    direction=hst.sampled_from([-1, 1]),
    mismatch=hst.floats(-1e-6, 1e-6),
    rise=hst.floats(-40.0, 40.0),
    px=hst.floats(200.0, 500.0),
    py=hst.floats(-200.0, 150.0),
)
def test_arcs_of_any_radius_match_brute_force(
    log_r: float,
    start_angle: float,
    sweep_frac: float,
    turns: int,
    plane: int,
    direction: int,
    mismatch: float,
    rise: float,
    px: float,
    py: float,
) -> None:
    """Arcs of radius 1 µm to 10 m through a point of the table (huge ones over a short
    sweep), full circles and helices with P turns, start angles across ±π, a relative
    radius mismatch between start and end (accepted by the interpreter)."""
    r = 10.0**log_r
    a, b, nrm = PLANE_AXES[plane]
    start = np.array([*machine_xy(px, py), 0.0])
    c = start.copy()
    c[a] -= r * math.cos(start_angle)
    c[b] -= r * math.sin(start_angle)
    # sweep: at most ~300 mm of arc, or a full turn when that is shorter
    span = min(2 * math.pi, 300.0 / r) * sweep_frac
    end_angle = start_angle + direction * span
    r1 = r * (1.0 + mismatch)
    end = start.copy()
    end[a] = c[a] + r1 * math.cos(end_angle)
    end[b] = c[b] + r1 * math.sin(end_angle)
    end[nrm] = start[nrm] + rise
    rows: list[dict[str, object]] = [
        {
            "kind": MotionKind.ARC,
            "start": tuple(start),
            "end": tuple(end),
            "center": tuple(c),
            "plane": plane,
            "direction": direction,
            "turns": turns,
            "feed": 3000.0,
        }
    ]
    m = WIDE.model_copy(
        update={"z_travel": (-25.0, 25.0), "max_joint_speed": (2500.0, 2500.0, 1500.0)}
    )
    report, motions = validate(m, rows)
    check_motion(report, motions, 0, samples=60_000)


# --- G93, rapids, singularities with wide λ bounds ------------------------------------------


def test_g93_and_rapid_joint_speeds() -> None:
    """Inverse-time feeds: the speed is ℓ × F (the move takes 1/F min); rapids run at the
    rapid rate. Both against brute force, with max_feed = the feed the joints hold."""
    m = iso(max_joint_speed=(3500.0, 4000.0, 800.0))
    a = (*machine_xy(300.0, -60.0), 0.0)
    b = (*machine_xy(420.0, 60.0), -30.0)
    c = (*machine_xy(300.0, 60.0), 0.0)
    rows: list[dict[str, object]] = [
        {"kind": MotionKind.LINE, "start": a, "end": b, "inverse_time": 30.0},
        {"kind": MotionKind.RAPID, "start": b, "end": c},
        {"kind": MotionKind.LINE, "start": c, "end": a, "inverse_time": 40.0},
    ]
    report, motions = validate(m, rows)
    for i in range(3):
        found = compare(report, motions, i, samples=200_000)
        assert found["joint_speed"]
    for v in report.violations:
        if v.kind == "joint_speed":
            assert v.max_feed is not None
            feed = feed_of(m, motions, v.motion)
            # at max_feed the worst joint exactly reaches its maximum
            ax = ("rho1", "rho2", "rho3").index(v.axis or "")
            assert v.worst * v.max_feed / feed == pytest.approx(m.max_joint_speed[ax], rel=1e-9)


def test_serial_and_parallel_singularities_bind_before_lambda() -> None:
    """λ bounds (1e-3, 1e3): the serial (|cos| < 0.01) and parallel (δ < 0.01) thresholds
    bind first; a line approaching leg 1's reach limit without leaving it, and an arc
    crossing the parallel-singular circle |ν| = 1, ν_1 ν_2 < 0, and back."""
    m = iso(joint_limits=((-1e4, 1e4), (-1e4, 1e4)), lambda_bounds=(1e-3, 1e3))
    py_max = 400.0 * math.sqrt(1 - 0.5e-4)  # |ν_1| = 0.999975: serial, reachable
    cx, cy = machine_xy(80.0, -240.0)
    rows: list[dict[str, object]] = [
        {
            "kind": MotionKind.RAPID,
            "start": (*machine_xy(250.0, 350.0), 0.0),
            "end": (*machine_xy(250.0, py_max), 0.0),
        },
        {
            "kind": MotionKind.ARC,
            "start": (cx + 3.0, cy, 0.0),
            "end": (cx + 3.0, cy, 0.0),
            "center": (cx, cy, 0.0),
            "direction": 1,
        },
    ]
    report, motions = validate(m, rows)
    f0 = compare(report, motions, 0, samples=400_000)
    assert len(f0["serial_singularity"]) == 1 and not f0["unreachable"] and not f0["lambda_min"]
    f1 = compare(report, motions, 1, samples=400_000)
    assert len(f1["parallel_singularity"]) >= 1


def test_unreachable_stretch_in_the_middle_of_an_arc() -> None:
    """A G17 arc whose bulge leaves leg 1's reach (Py > 400) between reachable ends."""
    m = iso(joint_limits=((-1e4, 1e4), (-1e4, 1e4)), lambda_bounds=(1e-3, 1e3))
    cx, cy = machine_xy(300.0, 380.0)
    rows: list[dict[str, object]] = [
        {
            "kind": MotionKind.ARC,
            "start": (cx + 30.0, cy, 0.0),
            "end": (cx - 30.0, cy, 0.0),
            "center": (cx, cy, 0.0),
            "direction": -1,  # machine cw from +X: through machine −Y, i.e. table +Py
        }
    ]
    report, motions = validate(m, rows)
    found = compare(report, motions, 0, kinds=NO_JOINTS, samples=400_000)
    (t,) = found["unreachable"]
    assert 0.0 < t[0] < t[1] < 1.0


# --- interpreted programs: offsets, G92, rotation, carrier tool -----------------------------


def test_interpreted_program_with_offsets_rotation_and_tool_carrier() -> None:
    """G55 with a G10 L2 R30 rotation, G92, helices with P, G18/G19 arcs, G93, a rapid
    leaving the joint limits; carrier tool and a table origin of our own. Every motion
    against brute force, and every reported point back to machine coordinates."""
    m = iso(
        carrier="tool",
        table_origin=(330.0, -20.0),
        work_offsets={"G54": (0.0, 0.0, 0.0), "G55": (12.5, -7.25, 3.0)},
        joint_limits=((-120.0, 100.0), (-150.0, 60.0)),
        max_joint_speed=(3000.0, 3000.0, 1000.0),
    )
    src = b"""G21 G90 G17
G10 L2 P2 X12.5 Y-7.25 Z3 R30
G55
G0 X0 Y0 Z0
G92 X5 Y5
G1 F800 X60 Y10 Z-2
G2 X60 Y-50 I0 J-30 P2 Z-5
G54
G91 G18 G3 X-40 Z0 I-20 K0
G19 G2 Y40 Z0 J20 K0
G90 G17 G55
G93 G1 X-40 Y-30 F2
G94 G0 X10 Y100
"""
    prog = interpret(src, m)
    motions = prog.motions
    assert motions.xy_rotation is not None
    report = validate_program(prog, m)
    assert report.violations
    for i in range(len(motions)):
        compare(report, motions, i, samples=100_000, slack_mm=SLACK_MM)
    for v in report.violations:
        th = math.radians(float(motions.xy_rotation[v.motion]))
        rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        off = motions.work_offset[v.motion]
        for prog_pt, s in ((v.from_, v.s[0]), (v.to, v.s[1])):
            want = curve(motions, v.motion, np.array([s]))[0]
            got = np.array([*(rot @ np.asarray(prog_pt[:2])), prog_pt[2]]) + off
            np.testing.assert_allclose(got, want, atol=1e-9)


# --- paths running along a limit, 1 µm inside or outside ------------------------------------


def _margin(machine: MachineDescription, kind: str):  # type: ignore[no-untyped-def]
    """The signed margin (> 0 valid) of ``kind`` at table points, from the oracle."""
    lo, hi = machine.lambda_bounds
    lim = machine.joint_limits
    assert lim is not None

    def g(p: np.ndarray) -> np.ndarray:
        ps = mechanism(machine, np.atleast_2d(p))
        return {
            "lambda_max": lambda: hi - ps.lam[:, 1],
            "lambda_min": lambda: ps.lam[:, 0] - lo,
            "parallel_singularity": lambda: machine.assembly_mode * ps.det - PARALLEL_THRESHOLD,
            "joint_limit": lambda: lim[0][1] - ps.joints[:, 0],
        }[kind]()

    return g


@pytest.mark.parametrize("offset", [1e-3, -1e-3], ids=["1um-inside", "1um-outside"])
@pytest.mark.parametrize(
    ("kind", "bounds", "p_in", "p_out"),
    [
        ("lambda_max", (1 / 3, 3.0), (400.0, 0.0), (80.0, -240.0)),
        ("lambda_min", (1 / 3, 3.0), (400.0, 0.0), (400.0, 390.0)),
        ("parallel_singularity", (1e-3, 1e3), (400.0, 0.0), (80.0, -240.0)),
        ("joint_limit", (1 / 3, 3.0), (400.0, 0.0), (600.0, 100.0)),
    ],
)
def test_arc_along_a_limit(
    kind: str,
    bounds: tuple[float, float],
    p_in: tuple[float, float],
    p_out: tuple[float, float],
    offset: float,
) -> None:
    """A 4 mm arc on the osculating circle of the limit curve, shifted 1 µm inside (no
    report: the promise of no false alarm) or outside (one stretch, the whole arc): the
    engine must resolve a margin that stays ~1 µm over the whole motion."""
    m = iso(joint_limits=((-1000.0, 150.0), (-1000.0, 1000.0)), lambda_bounds=bounds)
    g = _margin(m, kind)
    a, b = np.array(p_in), np.array(p_out)
    for _ in range(80):  # the limit curve between p_in and p_out
        c = 0.5 * (a + b)
        a, b = (c, b) if g(c)[0] > 0 else (a, c)
    pb, h = 0.5 * (a + b), 1e-2
    ex, ey = np.array([h, 0.0]), np.array([0.0, h])
    grad = np.array([(g(pb + ex) - g(pb - ex))[0], (g(pb + ey) - g(pb - ey))[0]]) / (2 * h)
    hess = (
        np.array(
            [
                [(g(pb + ex) - 2 * g(pb) + g(pb - ex))[0], 0.0],
                [0.0, (g(pb + ey) - 2 * g(pb) + g(pb - ey))[0]],
            ]
        )
        / h**2
    )
    hess[0, 1] = hess[1, 0] = (
        g(pb + ex + ey) - g(pb + ex - ey) - g(pb - ex + ey) + g(pb - ex - ey)
    )[0] / (4 * h * h)
    nrm = grad / np.linalg.norm(grad)  # towards the valid side
    tan = np.array([-nrm[1], nrm[0]])
    k = -(tan @ hess @ tan) / np.linalg.norm(grad)  # the limit curve bends towards k·nrm
    radius = 1.0 / abs(k)
    on = pb + offset * nrm
    centre = on + math.copysign(radius, k) * nrm
    phi = math.atan2(*(on - centre)[::-1])
    half = 2.0 / radius
    ends = [
        centre + radius * np.array([math.cos(phi + d), math.sin(phi + d)]) for d in (-half, half)
    ]
    rows: list[dict[str, object]] = [
        {
            "kind": MotionKind.ARC,
            "start": (*machine_xy(*ends[0]), 0.0),
            "end": (*machine_xy(*ends[1]), 0.0),
            "center": (*machine_xy(*centre), 0.0),
            "direction": 1,  # table ccw is machine ccw too (P = T0 − M turns by π)
            "feed": 100.0,
        }
    ]
    report, motions = validate(m, rows)
    found = compare(report, motions, 0, samples=200_000)
    assert found[kind] == ([] if offset > 0 else [(0.0, 1.0)])


@pytest.mark.parametrize("depth", [2e-4, -1e-3], ids=["dips-0.2um", "kept-1um-inside"])
def test_micro_helix_with_turns_dipping_under_a_joint_limit(depth: float) -> None:
    """A helix of radius 2 µm, P6 (six turns), about a table point where ρ_1 = Px − √(L² −
    Py²) changes by ~1 along Px: each turn dips ``depth`` below the lower limit once."""
    cx, cy = machine_xy(300.0, 0.0)
    r = 2e-3
    rho_c = 300.0 - 400.0  # ρ_1 at the centre; its minimum on the circle: rho_c − r
    m = iso(joint_limits=((rho_c - r + depth, 260.0), (-100.0, 380.0)))
    rows: list[dict[str, object]] = [
        {
            "kind": MotionKind.ARC,
            "start": (cx, cy + r, 0.0),  # table point (300, −r): ρ_1 rises first
            "end": (cx, cy + r, -1.0),
            "center": (cx, cy, 0.0),
            "direction": 1,
            "turns": 5,
        }
    ]
    report, motions = validate(m, rows)
    found = compare(report, motions, 0, samples=1_000_000)
    assert len(found["joint_limit"]) == (6 if depth > 0 else 0)

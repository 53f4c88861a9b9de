"""The certified engine against brute force (10⁶ samples per motion and bisection) on
motions built to be hard: interior joint extrema, arc bulges, sub-µm grazes, near
singular postures, λ crossings, rapids."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from pkmcheck.gcode.motions import PLANE_AXES, InterpretedProgram, MotionKind, Motions
from pkmcheck.kinematics import MachineDescription, preset
from pkmcheck.report import KINDS, Report
from pkmcheck.validate import validate_program
from tests.support.bruteforce import make_motions, path_length, predicates, stretches, subtract

T0 = (373.0, 87.0)  # table origin of the test machines: P = T0 − (X, Y)
ENTRY_TOL_MM = 1e-3  # entry and exit points are promised to 1 µm
#: The validator's refinement floor: an undecided piece this short (mm of path) is counted
#: as violating (module docstring of pkmcheck.validate).
FLOOR_MM = 1e-4


def iso(**update: object) -> MachineDescription:
    """The isotropic geometry with explicit limits (no zone computation in these tests)."""
    base: dict[str, object] = {
        "joint_limits": ((-250.0, 260.0), (-100.0, 380.0)),
        "table_origin": T0,
    }
    base.update(update)
    return preset("isotropic").model_copy(update=base)


def machine_xy(px: float, py: float) -> tuple[float, float]:
    """Machine X, Y that put the table point at (px, py) (carrier: table)."""
    return T0[0] - px, T0[1] - py


def run(machine: MachineDescription, rows: list[dict[str, object]]) -> tuple[Report, Motions]:
    motions = make_motions(rows)
    report = validate_program(InterpretedProgram(motions, (), len(rows), "mm"), machine)
    return report, motions


def feed_of(machine: MachineDescription, motions: Motions, i: int) -> float:
    """The speed along the path, mm/min: the rapid rate for rapids, ``ℓ × F`` for G93
    inverse-time moves (the move takes ``1/F`` min), the feed otherwise."""
    if motions.kind[i] == MotionKind.RAPID:
        return machine.rapid_rate
    inv = float(motions.inverse_time[i])
    if math.isfinite(inv):
        return inv * path_length(motions, i)
    return float(motions.feed[i])


def compare(
    report: Report,
    motions: Motions,
    i: int,
    kinds: tuple[str, ...] = KINDS,
    samples: int = 1_000_000,
    slack_mm: float = 0.0,
    scale: float | None = None,
    path: Callable[[float, float], float] | None = None,
) -> dict[str, list[tuple[float, float]]]:
    """Assert that the report's stretches of motion ``i`` are brute force's, per kind:
    same number, each containing the true one, entry and exit within 1 µm of path.

    ``slack_mm`` (path mm) relaxes the containment by the engine's decision band (a
    violation shallower than ε = 1e-9 is accepted by design): random motions cross
    limits at any depth, so their ends may sit a few nm inside the true ones. Where the
    path speed along ``s`` varies (splines), ``scale`` (mm of path per unit of ``s``, at
    most) replaces the length in that slack and ``path(a, b)`` measures the mm of path
    between two parameters."""
    machine = report.machine
    preds = predicates(machine, motions, i, feed_of(machine, motions, i))
    ell = path_length(motions, i) if scale is None else scale
    tol = slack_mm / ell if ell > 0 else 0.0

    def span(a: float, b: float) -> float:
        return (b - a) * ell if path is None else path(a, b)

    found: dict[str, list[tuple[float, float]]] = {}
    # inside a reported unreachable stretch only unreachable and z_limit are reported: the
    # other kinds' truth is cut by the reported stretch (itself checked against the truth)
    cut = sorted(v.s for v in report.violations if v.motion == i and v.kind == "unreachable")
    # the quantities that blow up at a reach limit (λ_1 → 0, joint speeds → ∞) violate on
    # a stretch next to it that may be shorter than the samples' spacing: sample there too
    edges = [e for span in stretches(preds["unreachable"], samples) for e in span]
    near = [e + sign * 10.0**-k for e in edges for k in range(3, 14) for sign in (-1, 1)]
    for kind in kinds:
        truth = stretches(preds[kind], samples, extra=near)
        if kind not in ("unreachable", "z_limit"):
            truth = subtract(truth, cut)
        got = sorted(v.s for v in report.violations if v.motion == i and v.kind == kind)
        # a still undecided piece shorter than the refinement floor (0.1 µm of path) is
        # reported as violating by design: such a sliver with no truth in it is no miss
        got = [g for g in got if span(g[0], g[1]) > FLOOR_MM
               or any(t0 < g[1] and t1 > g[0] for t0, t1 in truth)]
        assert len(got) == len(truth), (kind, got, truth)
        for (g0, g1), (t0, t1) in zip(got, truth, strict=True):
            assert g0 <= t0 + 1e-12 + tol and g1 >= t1 - 1e-12 - tol, (kind, (g0, g1), (t0, t1))
            assert span(g0, t0) <= ENTRY_TOL_MM, (kind, span(g0, t0))
            assert span(t1, g1) <= ENTRY_TOL_MM, (kind, span(t1, g1))
        found[kind] = truth
    return found


# --- a line whose joint passes a limit only between valid end points --------------------

# Vertical table line Px = 300, Py ∈ [−40, 40]: ρ_1 = Px − √(L² − Py²) has its minimum
# −100 mm at Py = 0 and is −97.995 mm at both ends.
LINE_A = machine_xy(300.0, -40.0)
LINE_B = machine_xy(300.0, 40.0)
RHO1_MIN = 300.0 - 400.0


@pytest.mark.parametrize(
    ("depth", "violated"),
    [(0.1, True), (5e-4, True), (-1e-3, False)],
    ids=["0.1mm-deep", "graze-0.5um-deep", "kept-1um-inside"],
)
@pytest.mark.parametrize("kind", [MotionKind.LINE, MotionKind.RAPID])
def test_line_interior_joint_extremum(depth: float, violated: bool, kind: MotionKind) -> None:
    m = iso(joint_limits=((RHO1_MIN + depth, 260.0), (-100.0, 380.0)))
    rows = [{"kind": kind, "start": (*LINE_A, 0.0), "end": (*LINE_B, 0.0)}]
    report, motions = run(m, rows)
    found = compare(report, motions, 0)
    assert bool(found["joint_limit"]) is violated
    viol = [v for v in report.violations if v.kind == "joint_limit"]
    assert len(viol) == int(violated)
    if violated:
        v = viol[0]
        assert v.axis == "rho1"
        assert v.worst == pytest.approx(RHO1_MIN, abs=1e-9)
        assert v.limit == RHO1_MIN + depth
        # symmetric about Py = 0, i.e. s = 1/2; entry where √(L² − Py²) = L − depth
        py = math.sqrt(400.0**2 - (400.0 - depth) ** 2)
        assert v.s[0] == pytest.approx(0.5 - py / 80.0, abs=1e-3 / 80.0)
        assert v.s[1] == pytest.approx(0.5 + py / 80.0, abs=1e-3 / 80.0)
        assert v.from_[1] == pytest.approx(T0[1] + py, abs=1e-3)
        assert not report.ok
    assert report.summary.joints is not None
    assert report.summary.joints["rho1"][0] == pytest.approx(RHO1_MIN, abs=1e-6)
    assert report.summary.margin_mm == pytest.approx(-depth, abs=1e-6)


# --- arcs whose bulge leaves the zone with both end points inside -----------------------


def test_g17_arc_bulge_joint_limit() -> None:
    # Circle of radius 40 about the table point (300, 0), through (260, 0) where
    # ρ_1 = 260 − 400 = −140 (its minimum on the arc); ends at (300, ±40): −97.995.
    cx, cy = machine_xy(300.0, 0.0)
    rows = [
        {
            "kind": MotionKind.ARC,
            "start": (cx, cy - 40.0, 0.0),
            "end": (cx, cy + 40.0, 0.0),
            "center": (cx, cy, 0.0),
            "direction": 1,
        }
    ]
    for depth, violated in ((20.0, True), (5e-4, True), (-1e-3, False)):
        m = iso(joint_limits=((-140.0 + depth, 260.0), (-100.0, 380.0)))
        report, motions = run(m, rows)
        found = compare(report, motions, 0)
        assert bool(found["joint_limit"]) is violated
        if violated:
            (v,) = [v for v in report.violations if v.kind == "joint_limit"]
            assert v.worst == pytest.approx(-140.0, abs=1e-7)


def test_g18_helix_bulge_z_and_g19_arc() -> None:
    # G18: (Z, X) plane; from X=+50 to X=−50 about X=0, Z=0 counter-clockwise: through
    # Z = −50 (below z_min = −20), with a Y rise of 10 mm (helix).
    cx, cy = machine_xy(330.0, 0.0)
    rows = [
        {
            "kind": MotionKind.ARC,
            "start": (cx + 50.0, cy, 0.0),
            "end": (cx - 50.0, cy + 10.0, 0.0),
            "center": (cx, cy, 0.0),
            "plane": 1,
            "direction": 1,
        },
        {  # G19: (Y, Z) plane, clockwise, 1.25 turns: z bulges to ±30
            "kind": MotionKind.ARC,
            "start": (cx - 50.0, cy + 10.0, 0.0),
            "end": (cx - 50.0, cy - 20.0, 30.0),
            "center": (cx - 50.0, cy - 20.0, 0.0),
            "plane": 2,
            "direction": -1,
            "turns": 1,
        },
    ]
    m = iso(z_travel=(-20.0, 25.0))
    report, motions = run(m, rows)
    f0 = compare(report, motions, 0)
    f1 = compare(report, motions, 1)
    assert len(f0["z_limit"]) == 1
    assert len(f1["z_limit"]) >= 2
    (v,) = [v for v in report.violations if v.kind == "z_limit" and v.motion == 0]
    assert v.worst == pytest.approx(-50.0, abs=1e-6)
    assert v.axis == "rho3"


# --- near a singular posture --------------------------------------------------------------

# Isotropic design: u_1 = (1, 0), u_2 = (0, 1), so δ = β_1 β_2 + ν_1 ν_2 vanishes on
# ν_1² + ν_2² = 1 with ν_1 ν_2 < 0: ν = (−0.6, 0.8) is P = (80, −240).
P_SING = (80.0, -240.0)


@pytest.mark.parametrize("offset", [0.05, -0.08])
def test_line_within_01mm_of_parallel_singularity(offset: float) -> None:
    # gradient of δ at P_SING: the line runs along the singular curve's tangent, offset
    # by `offset` mm along its normal
    normal = np.array([0.8, 0.6])  # radial direction of the circle |ν| = 1 in P-space
    tangent = np.array([-0.6, 0.8])
    p0 = np.array(P_SING) + offset * normal - 30.0 * tangent
    p1 = np.array(P_SING) + offset * normal + 30.0 * tangent
    rows = [
        {
            "kind": MotionKind.RAPID,
            "start": (*machine_xy(*p0), 0.0),
            "end": (*machine_xy(*p1), 0.0),
        }
    ]
    wide = iso(
        joint_limits=((-1000.0, 1000.0), (-1000.0, 1000.0)),
        lambda_bounds=(1e-3, 1e3),
    )
    report, motions = run(wide, rows)
    found = compare(report, motions, 0)
    assert len(found["parallel_singularity"]) == 1
    default = iso(joint_limits=((-1000.0, 1000.0), (-1000.0, 1000.0)))
    report, motions = run(default, rows)
    found = compare(report, motions, 0)
    assert found["lambda_max"] and found["parallel_singularity"]


def test_lambda_crossing_inside_a_motion() -> None:
    # wide explicit joint limits; λ bounds tight around the isotropic posture P* = (400, 0)
    m = iso(
        joint_limits=((-1000.0, 1000.0), (-1000.0, 1000.0)),
        lambda_bounds=(0.9, 1.15),
    )
    rows = [
        {
            "kind": MotionKind.LINE,
            "start": (*machine_xy(400.0, 0.0), 0.0),
            "end": (*machine_xy(250.0, -150.0), -5.0),
        },
        {
            "kind": MotionKind.RAPID,
            "start": (*machine_xy(250.0, -150.0), -5.0),
            "end": (*machine_xy(450.0, 60.0), 0.0),
        },
        {
            "kind": MotionKind.ARC,
            "start": (*machine_xy(450.0, 60.0), 0.0),
            "end": (*machine_xy(450.0, 60.0), 0.0),
            "center": (*machine_xy(400.0, 60.0), 0.0),
            "direction": -1,
        },
    ]
    report, motions = run(m, rows)
    for i in range(3):
        found = compare(report, motions, i)
        assert found["lambda_min"] or found["lambda_max"]
    lam = report.summary.lam
    assert lam is not None and lam[0] == pytest.approx(0.71198, abs=1e-4) and lam[1] > 1.6


def test_rapid_joint_speed_two_stretches() -> None:
    # ρ̇_1 = q_1 ṗ_y with q_1 = Py/√(L² − Py²): |ρ̇_1| > 1000 mm/min only near both ends
    m = iso(max_joint_speed=(1000.0, 20000.0, 15000.0))
    rows = [{"kind": MotionKind.RAPID, "start": (*LINE_A, 0.0), "end": (*LINE_B, 0.0)}]
    report, motions = run(m, rows)
    found = compare(report, motions, 0)
    assert len(found["joint_speed"]) == 2
    speed = [v for v in report.violations if v.kind == "joint_speed"]
    assert all(v.severity == "warning" for v in speed)
    assert report.ok  # warnings only
    # the feed the actuators hold: 1000 / max|q_1| with |Py| = 40 at the ends
    q_end = 40.0 / math.sqrt(400.0**2 - 40.0**2)
    for v in speed:
        assert v.axis == "rho1"
        assert v.max_feed == pytest.approx(1000.0 / q_end, rel=1e-6)
        assert v.worst == pytest.approx(15000.0 * q_end, rel=1e-6)


def test_unreachable_and_serial() -> None:
    rows = [
        {
            "kind": MotionKind.LINE,
            "start": (*machine_xy(300.0, 350.0), 0.0),
            "end": (*machine_xy(300.0, 450.0), 0.0),
        }
    ]
    report, motions = run(iso(), rows)
    found = compare(report, motions, 0, kinds=("unreachable", "serial_singularity"))
    assert found["unreachable"][0][0] == pytest.approx(0.5, abs=1e-8)
    (v,) = [v for v in report.violations if v.kind == "unreachable"]
    assert v.worst == pytest.approx(450.0, abs=1e-6) and v.limit == 400.0


# --- random motions ---------------------------------------------------------------------

MACHINES = {
    "iso-tight": iso(lambda_bounds=(0.7, 1.4), joint_limits=((-150.0, 100.0), (-50.0, 200.0))),
    "biglide": preset("biglide").model_copy(
        update={"joint_limits": ((-100.0, 100.0), (-100.0, 100.0)), "table_origin": (281.0, 275.0)}
    ),
    "ppp": preset("ppp").model_copy(update={"table_origin": (0.0, 0.0)}),
}

#: Random motions per run, in batches (one validation each, one machine of
#: :data:`MACHINES` per batch): fixed seeds, CI-sized; ``--slow`` runs ten times as many.
BATCHES = 30
BATCHES_SLOW = 300
PER_BATCH = 8
#: Random motions (batch, index) the validator gets wrong today, with the reason: they
#: must still fail (remove the entry when the validator is fixed). None at present; the
#: sliver spiral arcs of batches 12 and 27 (index 7) were here until the joint speeds were
#: divided by the path speed along the spiral (test_sliver_spiral_arc_joint_speed...).
KNOWN_WRONG: dict[tuple[int, int], str] = {}


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "random_batch" in metafunc.fixturenames:
        n = BATCHES_SLOW if metafunc.config.getoption("--slow") else BATCHES
        metafunc.parametrize("random_batch", range(n))


def random_motion(rng: np.random.Generator) -> dict[str, object]:
    """A random line or arc near the tables of :data:`MACHINES`, often leaving the reach or
    crossing a limit: arcs of any sweep (a sliver to three turns) either way, in any plane,
    about any centre, radius 0.01 to 300 mm, with a radius change (spiral) and a rise."""
    z0 = rng.uniform(-20.0, 20.0)
    if rng.random() < 0.35:
        a = (*rng.uniform(-150.0, 150.0, 2), z0)
        b = (*rng.uniform(-150.0, 150.0, 2), rng.uniform(-20.0, 20.0))
        return {"kind": MotionKind.LINE, "start": a, "end": b,
                "feed": float(10 ** rng.uniform(2.0, 4.5))}
    plane = int(rng.choice([0, 0, 1, 2]))
    ia, ib, inrm = PLANE_AXES[plane]
    radius = float(10 ** rng.uniform(-2.0, math.log10(300.0)))
    centre = np.empty(3)
    centre[[ia, ib]] = rng.uniform(-150.0, 150.0, 2)
    direction = int(rng.choice([-1, 1]))
    turns = int(rng.choice([0, 0, 0, 1, 2]))
    # the sweep of the partial turn: a sliver, a quarter, up to a full circle
    partial = float(rng.choice([10 ** rng.uniform(-6.0, 0.0), rng.uniform(0.0, 1.0), 1.0]))
    partial = min(max(partial, 1e-6), 1.0) * 2 * math.pi
    theta0 = rng.uniform(-math.pi, math.pi)
    theta1 = theta0 + direction * partial
    change = float(rng.choice([0.0, 0.0, rng.uniform(-1e-3, 1e-3) * radius]))
    start, end = np.empty(3), np.empty(3)
    start[[ia, ib]] = centre[[ia, ib]] + radius * np.array([math.cos(theta0), math.sin(theta0)])
    end[[ia, ib]] = centre[[ia, ib]] + (radius + change) * np.array(
        [math.cos(theta1), math.sin(theta1)])
    start[inrm] = z0 if inrm == 2 else rng.uniform(-150.0, 150.0)
    end[inrm] = start[inrm] + float(rng.choice([0.0, rng.uniform(-20.0, 20.0)]))
    centre[inrm] = start[inrm]
    return {
        "kind": MotionKind.ARC, "start": tuple(start), "end": tuple(end), "center": tuple(centre),
        "plane": plane, "direction": direction, "turns": turns,
        "feed": float(10 ** rng.uniform(2.0, 4.5)),
    }


def test_random_motions_match_brute_force(random_batch: int) -> None:
    """Random motions on one of :data:`MACHINES`, joined by rapids, every kind of every
    motion against brute force; where a part of a motion is out of reach, the truth of
    the kinds that need the legs is cut by the reported unreachable stretches (themselves
    checked against brute force)."""
    name = sorted(MACHINES)[random_batch % len(MACHINES)]
    rows: list[dict[str, object]] = []
    mine: list[int] = []
    for j in range(PER_BATCH):
        row = random_motion(np.random.default_rng([2026, random_batch, j]))
        if rows:
            rows.append({"kind": MotionKind.RAPID, "start": rows[-1]["end"], "end": row["start"]})
        mine.append(len(rows))
        rows.append(row)
    report, motions = run(MACHINES[name], rows)
    for i in range(len(rows)):
        j = mine.index(i) if i in mine else -1
        if (random_batch, j) in KNOWN_WRONG:
            with pytest.raises(AssertionError):
                compare(report, motions, i, samples=20_000, slack_mm=1e-5)
            continue
        compare(report, motions, i, samples=20_000, slack_mm=1e-5)


# --- validator errors found by the random motions ------------------------------------------


def test_sliver_spiral_arc_joint_speed_is_at_most_the_feed_on_ppp() -> None:
    """On the serial machine ρ = P: no joint moves faster than the feed along the path. A
    38 mm arc of 3e-5 rad whose end radius is 0.02 mm longer (an arc LinuxCNC accepts):
    the path is 0.02003 mm long, each joint's speed at most the 10,000 mm/min feed (it was
    once taken as 38 × 3e-5 = 0.00114 mm long, and the joints as 17 times too fast)."""
    r, th, dr = 38.0, 3e-5, 0.02
    row = {
        "kind": MotionKind.ARC, "start": (r, 0.0, 0.0),
        "end": ((r + dr) * math.cos(th), (r + dr) * math.sin(th), 0.0),
        "center": (0.0, 0.0, 0.0), "direction": 1, "feed": 10_000.0,
    }
    report, motions = run(MACHINES["ppp"], [row])
    assert path_length(motions, 0) == pytest.approx(math.hypot(dr, (r + dr / 2) * th), rel=1e-3)
    assert not [v for v in report.violations if v.kind == "joint_speed"]


def test_lambda_min_stretch_next_to_the_reach_limit_on_biglide() -> None:
    """A full circle of radius 137 mm on the biglide test machine that leaves leg 1's
    reach (random case (0, 3)): its stretches against brute force (the λ_min stretch
    next to the reach limit was once reported from a piece boundary, 9.8 mm early)."""
    row = random_motion(np.random.default_rng([2026, 0, 3]))
    report, motions = run(MACHINES["biglide"], [row])
    compare(report, motions, 0, samples=200_000, slack_mm=1e-5)

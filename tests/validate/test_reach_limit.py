"""Motions that cross a leg's reach limit (|ν_i| = 1), against brute force.

Lines and arcs that leave the reach, enter it, pass through it, or graze it 0.1 µm inside
or outside, on the isotropic and biglide geometries (the biglide's two rails lie on one
line: both legs reach their limit at the same point), on ``samples/wide-limits.json``
and on random custom machines with wide joint and λ limits (where λ and the
singularities bind next to the reach). Per kind: the reported stretches are brute
force's (10⁶ samples and bisection) over the reachable part, each entry and exit within
1 µm; the worst value is within 1e-6 of the brute-force extreme where that extreme is
finite (and at least as extreme as every sample where it blows up at the reach limit or
at a parallel singularity).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pkmcheck.checks import PARALLEL_THRESHOLD, SERIAL_THRESHOLD
from pkmcheck.gcode.motions import MotionKind, Motions
from pkmcheck.kinematics import MachineDescription, load_machine, preset
from pkmcheck.mechanisms import kinematics_for
from pkmcheck.report import KINDS, Report, Violation
from tests.support.bruteforce import curve, path_length, predicates, stretches, subtract

from .test_bruteforce import ENTRY_TOL_MM, T0, feed_of, iso, machine_xy, run

WIDE = ((-1e4, 1e4), (-1e4, 1e4))
ISO = iso(joint_limits=WIDE)
BIGLIDE = preset("biglide").model_copy(update={"joint_limits": WIDE, "table_origin": T0})
WIDE_LIMITS = load_machine(
    str(Path(__file__).resolve().parents[2] / "samples" / "wide-limits.json")
)


def line(p: tuple[float, float], q: tuple[float, float], feed: float = 3000.0) -> dict[str, object]:
    """A line between table points ``p`` and ``q`` (machine X, Y from :func:`machine_xy`)."""
    return {
        "kind": MotionKind.LINE,
        "start": (*machine_xy(*p), 0.0),
        "end": (*machine_xy(*q), 0.0),
        "feed": feed,
    }


def arc(
    centre: tuple[float, float], radius: float, a0: float, a1: float, direction: int
) -> dict[str, object]:
    """A G17 arc of the table point on the circle ``centre``, ``radius`` from angle ``a0``
    to ``a1`` (degrees, table frame). The table point moves opposite to the machine XY,
    so a table-frame angle ``a`` is machine-frame ``a + 180°``, same turning sense."""
    cx, cy = machine_xy(*centre)
    pa = (cx - radius * math.cos(math.radians(a0)), cy - radius * math.sin(math.radians(a0)), 0.0)
    pb = (cx - radius * math.cos(math.radians(a1)), cy - radius * math.sin(math.radians(a1)), 0.0)
    return {
        "kind": MotionKind.ARC,
        "start": pa,
        "end": pb,
        "center": (cx, cy, 0.0),
        "direction": direction,
        "feed": 3000.0,
    }


def compare(
    report: Report, motions: Motions, i: int, samples: int = 1_000_000, slack_mm: float = 0.0
) -> None:
    """Every kind's reported stretches of motion ``i`` are brute force's over the reachable
    part: same number, each containing the true one (to ``slack_mm``), entry and exit
    within 1 µm of path.

    The oracle's reach test (``|n| ≤ L``) and its inverse kinematics disagree within
    ~1e-11 of the limit (NaN postures at points it calls reachable, hence "violated"):
    true stretches shorter than 1 nm that end on the reported reach limit are that
    rounding, not a violation, and are dropped."""
    machine = report.machine
    preds = predicates(machine, motions, i, feed_of(machine, motions, i))
    ell = path_length(motions, i)
    tol = slack_mm / ell
    cut = sorted(v.s for v in report.violations if v.motion == i and v.kind == "unreachable")
    ends = [e for c in cut for e in c]
    for kind in KINDS:
        truth = stretches(preds[kind], samples)
        if kind not in ("unreachable", "z_limit"):
            truth = subtract(truth, cut)
            truth = [
                (a, b)
                for a, b in truth
                if (b - a) * ell > 1e-6
                or not any(abs(e - a) < 1e-12 or abs(e - b) < 1e-12 for e in ends)
            ]
        got = sorted(v.s for v in report.violations if v.motion == i and v.kind == kind)
        assert len(got) == len(truth), (kind, got, truth)
        for (g0, g1), (t0, t1) in zip(got, truth, strict=True):
            assert g0 <= t0 + 1e-12 + tol and g1 >= t1 - 1e-12 - tol, (kind, (g0, g1), (t0, t1))
            assert (t0 - g0) * ell <= ENTRY_TOL_MM, (kind, (t0 - g0) * ell)
            assert (g1 - t1) * ell <= ENTRY_TOL_MM, (kind, (g1 - t1) * ell)


# --- brute-force worst values ------------------------------------------------------------


def _quantity(machine: MachineDescription, motions: Motions, i: int, kind: str, v: Violation):
    """Brute-force badness of ``v``'s kind along motion ``i`` as a function of s (larger is
    worse), and its relation to ``v.worst`` (sign)."""
    kin = kinematics_for(machine)
    t0 = np.asarray(machine.table_origin)
    ell = path_length(motions, i)
    feed = feed_of(machine, motions, i)
    axis = v.axis
    leg = 0 if axis == "rho1" else 1

    def post(s: np.ndarray):  # type: ignore[no-untyped-def]
        m = curve(motions, i, s)
        return kin.postures(t0[None, :] - m[:, 0:2]), m

    def f(s: np.ndarray) -> np.ndarray:
        ps, m = post(s)
        if kind == "unreachable":
            _, n = kin.rail_coordinates(t0[None, :] - m[:, 0:2])  # type: ignore[union-attr]
            return np.abs(n[:, leg])
        if kind == "serial_singularity":
            _, n = kin.rail_coordinates(t0[None, :] - m[:, 0:2])  # type: ignore[union-attr]
            return -np.sqrt(np.maximum(1.0 - (n[:, leg] / kin.leg_lengths[leg]) ** 2, 0.0))  # type: ignore[union-attr]
        if kind == "joint_limit":
            rho = ps.joints[:, leg]
            return rho if v.worst > v.limit else -rho
        if kind == "lambda_min":
            return -ps.amplification_factors[:, 0]
        if kind == "lambda_max":
            return ps.amplification_factors[:, 1]
        if kind == "parallel_singularity":
            return -machine.assembly_mode * ps.normalized_det_a
        # joint_speed of the reported axis
        h = 1e-9
        lo, hi = np.clip(s - h, 0, 1), np.clip(s + h, 0, 1)
        dm = (curve(motions, i, hi) - curve(motions, i, lo)) / (hi - lo)[:, None]
        pdot = -dm[:, 0:2] * (feed / ell)
        sp = np.abs(np.einsum("nij,nj->ni", ps.inverse_jacobian, pdot))
        return sp[:, 0 if axis == "rho1" else 1]

    if kind == "joint_limit":
        return f, (1.0 if v.worst > v.limit else -1.0)
    return f, (
        -1.0 if kind in ("serial_singularity", "lambda_min", "parallel_singularity") else 1.0
    )


def brute_extreme(
    f, reach, a: float, b: float, n: int = 50_001, zooms: int = 2
) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """Largest ``f`` over reachable points of [a, b]: dense samples, then ``zooms`` zooms."""
    lo, hi = a, b
    best, where = -np.inf, a
    for _ in range(1 + zooms):
        s = np.linspace(lo, hi, n)
        s = s[reach(s)]
        if s.size == 0:
            break
        v = f(s)
        v = np.where(np.isfinite(v), v, -np.inf)
        j = int(np.argmax(v))
        if v[j] > best:
            best, where = float(v[j]), float(s[j])
        step = (hi - lo) / (n - 1)
        lo, hi = max(a, where - 2 * step), min(b, where + 2 * step)
    return best, where


def check_worst(report: Report, motions: Motions, i: int) -> None:
    """Every stretch's worst value is brute force's extreme over the stretch, to 1e-6,
    wherever that extreme is finite; elsewhere at least as extreme as every sample."""
    machine = report.machine
    preds = predicates(machine, motions, i, feed_of(machine, motions, i))
    un = preds["unreachable"]
    ell = path_length(motions, i)
    for v in report.violations:
        if v.motion != i:
            continue
        assert math.isfinite(v.worst), v
        f, sign = _quantity(machine, motions, i, v.kind, v)
        legless = v.kind in ("unreachable", "z_limit")
        if v.kind == "z_limit":
            continue  # Z is affine along these motions: covered elsewhere

        def reach(s: np.ndarray, legless: bool = legless) -> np.ndarray:
            return np.ones(s.size, dtype=bool) if legless else ~un(s)

        a, b = v.s
        best, _ = brute_extreme(f, reach, a, b)
        if best == -np.inf:
            # no sample of the mechanism: a sliver within the decision band ε of the reach
            # limit, where brute force already calls the leg out of reach
            assert (b - a) * ell <= 1e-3, (v.kind, v.s)
            continue
        got = sign * v.worst
        # where the stretch touches the reach limit, λ_1, β and the speeds blow up there
        near_edge = not legless and bool(
            un(np.array([max(0.0, a - 2e-3 / ell), min(1.0, b + 2e-3 / ell)])).any()
        )
        unbounded = near_edge and v.kind in ("lambda_min", "serial_singularity", "joint_speed")
        if v.kind == "lambda_max":
            s = np.linspace(a, b, 200_001)
            s = s[reach(s)]
            ps = kinematics_for(machine).postures(
                np.asarray(machine.table_origin)[None, :] - curve(motions, i, s)[:, 0:2]
            )
            d = ps.normalized_det_a
            unbounded = bool((np.sign(d[1:]) != np.sign(d[:-1])).any())
        tol = 1e-6 * max(
            abs(best),
            1.0 if v.kind in ("joint_limit", "parallel_singularity", "serial_singularity") else 0.0,
        )
        if unbounded:
            # the extreme is at the limit itself (speeds → ∞, λ_1 and β → 0): as extreme as
            # the dense samples kept 1 µm away from the limit (λ_1, β to 1e-6 absolute)
            edge = un(np.array([max(0.0, a - 2e-3 / ell), min(1.0, b + 2e-3 / ell)]))
            a1 = a + 1e-3 / ell if edge[0] else a
            b1 = b - 1e-3 / ell if edge[1] else b
            coarse, _ = brute_extreme(f, reach, a1, b1, zooms=0)
            tol = 1e-6 if v.kind != "joint_speed" else 1e-6 * abs(coarse)
            assert got >= coarse - tol, (v.kind, v.s, got, coarse)
        else:
            assert got >= best - tol - 1e-12, (v.kind, v.s, got, best)
            assert got <= best + tol + 1e-9, (v.kind, v.s, got, best)
        if v.kind == "joint_speed":
            assert v.max_feed is not None and v.max_feed > 0
            assert v.worst * v.max_feed / feed_of(machine, motions, i) == pytest.approx(
                v.limit, rel=1e-9
            )


def check(
    machine: MachineDescription,
    row: dict[str, object],
    samples: int = 1_000_000,
    slack_mm: float = 0.0,
) -> Report:
    report, motions = run(machine, [row])
    compare(report, motions, 0, samples=samples, slack_mm=slack_mm)
    check_worst(report, motions, 0)
    return report


# --- the cases -----------------------------------------------------------------------------

CASES = {
    # leg 1 reaches |P_y| = 400: leave, enter, pass through the reach
    "line-leaves": (ISO, line((330.0, 300.0), (380.0, 460.0))),
    "line-enters": (ISO, line((250.0, 470.0), (330.0, 350.0))),
    "line-through": (ISO, line((300.0, 450.0), (340.0, -420.0))),
    # both legs' reach at once (rails on one line)
    "biglide-line-leaves": (BIGLIDE, line((280.0, 300.0), (300.0, 440.0))),
    "biglide-line-through": (BIGLIDE, line((250.0, 430.0), (330.0, -430.0))),
    # arcs: out and back in, and grazes 0.1 µm inside / outside the reach
    "arc-out-and-back": (ISO, arc((300.0, 300.0), 150.0, -30.0, 210.0, 1)),
    "arc-graze-inside": (ISO, arc((300.0, 300.0), 100.0 - 1e-4, 0.0, 180.0, 1)),
    "arc-graze-outside": (ISO, arc((300.0, 300.0), 100.0 + 1e-4, 0.0, 180.0, 1)),
    "biglide-arc-out-and-back": (BIGLIDE, arc((280.0, 330.0), 120.0, 200.0, -20.0, -1)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_crossing_the_reach_matches_brute_force(case: str) -> None:
    machine, row = CASES[case]
    # a graze crosses the reach at a shallow angle: the decision band ε = 1e-9 of 1 − ν²
    # is ~0.15 µm of path there (a violation shallower than ε is accepted by design)
    report = check(machine, row, slack_mm=5e-4 if "graze" in case else 0.0)
    kinds = {v.kind for v in report.violations}
    if "graze-inside" not in case:
        assert "unreachable" in kinds
    else:
        assert "unreachable" not in kinds
        assert {"lambda_min", "serial_singularity"} <= kinds  # λ_1 → 0 next to the reach


def test_wide_limits_lines_across_the_reach() -> None:
    """On the wide-limit sample machine λ_2 > 3 binds next to the reach: 8 lines across
    leg 1's or leg 2's reach limit, every kind against brute force."""
    m = WIDE_LIMITS
    rng = np.random.default_rng(20261215)
    hits = 0
    for _ in range(8):
        # machine X, Y: leg 2 reaches |X| <= 400, leg 1 |Y| <= 400 (table origin (400, 0))
        a = rng.uniform(-250.0, 250.0, 2)
        b = rng.uniform(-250.0, 250.0, 2)
        axis = int(rng.integers(2))
        b[axis] = float(rng.choice([-1.0, 1.0])) * rng.uniform(405.0, 480.0)
        row = {
            "kind": MotionKind.LINE,
            "start": (a[0], a[1], 0.0),
            "end": (b[0], b[1], 0.0),
            "feed": 2000.0,
        }
        report, motions = run(m, [row])
        compare(report, motions, 0, samples=200_000, slack_mm=1e-5)
        check_worst(report, motions, 0)
        hits += any(v.kind == "unreachable" for v in report.violations)
    assert hits >= 4


def random_machine(rng: np.random.Generator) -> MachineDescription:
    """A custom 2-PRR with random rails, legs and modes, wide joint and λ limits."""
    legs = []
    for i in range(2):
        legs.append(
            {
                "rail_origin": [
                    float(rng.uniform(-50, 50)) + 400.0 * i,
                    float(rng.uniform(-50, 50)) - 400.0 * i,
                ],
                "rail_angle_deg": float(rng.uniform(-20, 20)) + 90.0 * i,
                "length": float(rng.uniform(300, 500)),
                "working_mode": 1,
            }
        )
    base = preset("isotropic").model_dump()
    base.update(
        name="random",
        legs=legs,
        joint_limits=[[-1e4, 1e4], [-1e4, 1e4]],
        lambda_bounds=[float(rng.uniform(0.1, 0.4)), float(rng.uniform(2.0, 6.0))],
        table_origin=list(T0),
    )
    return MachineDescription.model_validate(base)


@pytest.mark.parametrize("seed", [0, 2])
def test_random_machines_across_the_reach(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = random_machine(rng)
    for k in range(4):
        # from well inside to well beyond a reach limit, straight or on an arc
        p = (float(rng.uniform(250, 350)), float(rng.uniform(-100, 100)))
        ang = float(rng.uniform(0, 2 * math.pi))
        q = (p[0] + 500 * math.cos(ang), p[1] + 500 * math.sin(ang))
        if k % 2:
            row = line(p, q)
        else:
            row = arc(
                ((p[0] + q[0]) / 2, (p[1] + q[1]) / 2),
                250.0,
                math.degrees(ang) + 180,
                math.degrees(ang),
                1,
            )
        report, motions = run(m, [row])
        compare(report, motions, 0, samples=200_000, slack_mm=1e-5)
        check_worst(report, motions, 0)


def test_every_kind_is_seen() -> None:
    """The cases above exercise every kind that needs the mechanism next to the reach."""
    seen: set[str] = set()
    for machine, row in CASES.values():
        report, _ = run(machine, [row])
        seen |= {v.kind for v in report.violations}
    assert {
        "unreachable",
        "serial_singularity",
        "lambda_min",
        "lambda_max",
        "parallel_singularity",
    } <= seen
    assert set(seen) <= set(KINDS)
    assert PARALLEL_THRESHOLD == 0.01 and SERIAL_THRESHOLD == 0.01

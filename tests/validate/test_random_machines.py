"""Random custom 2-PRR machines against the brute-force oracle: any rail origins and
angles, unequal legs, working and assembly modes −1, explicit joint limits, narrow or very
wide λ bounds, carrier tool or table; random motions, and chains of short moves for the
fast pass (tile edges, zero-length and Z-only moves, tiny XY extents). Seeded."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pkmcheck.gcode.motions import PLANE_AXES, MotionKind
from pkmcheck.kinematics import MachineDescription, preset
from tests.support.bruteforce import (
    mechanism,
    predicates,
)
from tests.validate.checks import (
    ALL,
    NO_JOINTS,
    check_motion,
    validate,
)
from tests.validate.test_bruteforce import feed_of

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

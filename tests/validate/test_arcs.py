"""Arcs and helices against the brute-force oracle: radius 1e-3 to 1e4 mm, multi-turn
helices, G18/G19, radius mismatches, arcs running along a limit 1 µm inside or outside,
micro helices dipping under a joint limit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as hst

from pkmcheck.gcode.motions import PLANE_AXES, MotionKind
from pkmcheck.kinematics import MachineDescription
from tests.support.bruteforce import (
    PARALLEL_THRESHOLD,
    mechanism,
)
from tests.validate.checks import (
    WIDE,
    check_motion,
    validate,
)
from tests.validate.test_bruteforce import compare, iso, machine_xy

# --- arcs -----------------------------------------------------------------------------------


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

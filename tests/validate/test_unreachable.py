"""Motions leaving the reach of a leg, against the brute-force oracle
(:mod:`tests.support.bruteforce`).

Inside an ``unreachable`` stretch the mechanism does not exist: only ``unreachable`` and
``z_limit`` are reported there, every other stretch is trimmed to the reachable part of
its motion, and worst values, ``max_feed`` and the summary's extremes are real values of
the mechanism at reachable points (never the 1e±50 of ν clipped to the reach).

At the reach limit a leg is perpendicular to its rail (a serial singularity): λ_1 → 0,
joint speeds → ∞ and ρ_i has an infinite slope there. Every worst value equals the
oracle's extreme over the reported stretch (to 1e-6, relative for λ and speeds), or for a
quantity that blows up at a reach limit the stretch ends on, is at least as extreme; the
summary's λ extremes are finite and at least as extreme as a dense grid, its ρ
ranges equal the oracle's over the reachable closure (with the limiting leg's ρ = t at the
reach limit) to 1e-6 plus the rounding of √(L² − n²) there.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import MotionKind, Motions
from pkmcheck.kinematics import MachineDescription, preset
from pkmcheck.pipeline import machine_for_request
from pkmcheck.report import KINDS, Report
from pkmcheck.validate import validate_program
from tests.support.bruteforce import (
    EDGE_TOL_MM,
    SERIAL_THRESHOLD,
    curve,
    mechanism,
    path_length,
    predicates,
    reach_limit,
    stretches,
    subtract,
    table_points,
)
from tests.validate.checks import NO_JOINTS, covers, validate
from tests.validate.test_bruteforce import compare, iso, machine_xy

ENTRY_TOL_MM = 1e-3  # entry and exit points are promised to 1 µm
FEED = 1000.0
FAR = "G21 G90\nG0 X0 Y0 Z0\nG1 X-900 Y0 F1000\nM2\n"
# a full circle through X = -500: leg 2 leaves its reach around s = 0.36 and is back at 0.64
ARC = "G21 G90\nG0 X-100 Y0 Z0\nG2 X-100 Y0 I-200 J0 F1000\nM2\n"
LEGLESS = ("unreachable", "z_limit")
#: What vanishes at a reach limit (λ_1 ≈ |cos β| = √(1 − ν²)) is, at a point within the
#: validator's decision band (ε = 1e-9 mm) of the limit, at most √(2ε/L), L = 400 mm.
EDGE_ZERO = math.sqrt(2 * 1e-9 / 400.0)


def run(text: str) -> tuple[Report, Motions]:
    machine = preset("isotropic")
    program = interpret(text, machine)
    return validate_program(program, machine), program.motions


def values(machine: MachineDescription, motions: Motions, i: int, s: np.ndarray) -> dict:
    """Brute-force quantities at reachable points ``s`` of motion ``i`` (others dropped)."""
    reach = ~predicates(machine, motions, i, FEED)["unreachable"](s)
    s = s[reach]
    m = curve(motions, i, s)
    ps = mechanism(machine, table_points(machine, m[:, 0:2]))
    assert machine.carrier == "table"  # the table moves opposite to the motion
    h = 1e-9
    lo, hi = np.clip(s - h, 0, 1), np.clip(s + h, 0, 1)
    dm = (curve(motions, i, hi) - curve(motions, i, lo)) / (hi - lo)[:, None]
    ell = path_length(motions, i)
    pdot = -dm[:, 0:2] * (FEED / ell if ell > 0 else 0.0)
    speed = np.abs(np.einsum("nij,nj->ni", ps.inverse_jacobian, pdot))
    return {
        "s": s,
        "rho": ps.joints,
        "lam1": ps.lam[:, 0],
        "lam2": ps.lam[:, 1],
        "delta": machine.assembly_mode * ps.det,
        "cos": ps.cosines,
        "speed": speed,
    }


def check(text: str, n_split: int) -> None:
    report, motions = run(text)
    machine = report.machine
    i = len(motions) - 1
    preds = predicates(machine, motions, i, FEED)
    tol = ENTRY_TOL_MM / path_length(motions, i)
    unreach = stretches(preds["unreachable"])
    assert unreach and not (unreach[0][0] == 0.0 and unreach[-1][1] == 1.0)
    edges = [e for span in unreach for e in span if 0.0 < e < 1.0]
    splits = 0
    for kind in KINDS:
        want = stretches(preds[kind])
        if kind not in LEGLESS:
            want = subtract(want, unreach)
        got = [v for v in report.violations if v.kind == kind and v.motion == i]
        assert len(got) == len(want), (kind, [v.s for v in got], want)
        for v, (a, b) in zip(got, want, strict=True):
            assert abs(v.s[0] - a) <= tol and abs(v.s[1] - b) <= tol, (kind, v.s, (a, b))
        if kind in LEGLESS:
            continue
        # no stretch of a leg-dependent kind overlaps an unreachable one
        for v in got:
            for u0, u1 in [w.s for w in report.violations if w.kind == "unreachable"]:
                assert v.s[1] <= u0 or v.s[0] >= u1, (kind, v.s, (u0, u1))
        splits += sum(
            1 for v, w in itertools.pairwise(got)
            if any(v.s[1] <= u0 and w.s[0] >= u1 for u0, u1 in unreach)
            or any(abs(v.s[1] - u0) < tol and abs(w.s[0] - u1) < tol for u0, u1 in unreach)
        )
        for v in got:
            # the worst value is the extreme over the reported stretch (its ends are the
            # certified 1 µm ones): the oracle's, to the validator's 1e-6
            q = values(machine, motions, i, np.linspace(v.s[0], v.s[1], 400_001))
            assert q["s"].size
            assert math.isfinite(v.worst) and abs(v.worst) < 1e20, (kind, v.worst)
            assert "e+5" not in v.message and "e-5" not in v.message, v.message
            # at a reach limit λ_1 and |cos| go to 0 and the speeds to ∞: there the worst
            # is at least as extreme as every sample (the limit's value is rounding)
            at_edge = any(abs(e - x) <= tol for e in edges for x in v.s)
            if kind == "lambda_min":
                lam1 = q["lam1"].min()
                assert 0.0 <= v.worst <= max(lam1 * (1 + 1e-6), EDGE_ZERO) if at_edge else \
                    v.worst == pytest.approx(lam1, rel=1e-6)
            elif kind == "serial_singularity":
                cos = np.abs(q["cos"]).min()
                assert 0.0 <= v.worst <= max(cos * (1 + 1e-6), EDGE_ZERO) if at_edge else \
                    v.worst == pytest.approx(cos, rel=1e-6)
                assert v.worst < SERIAL_THRESHOLD
            elif kind == "joint_speed":
                assert v.axis is not None
                ax = int(v.axis[-1]) - 1
                fastest = q["speed"][:, ax].max()
                assert v.worst >= fastest * (1 - 1e-6) if at_edge else \
                    v.worst == pytest.approx(fastest, rel=1e-6)
                assert v.max_feed is not None and math.isfinite(v.max_feed) and v.max_feed > 0
                vmax = machine.max_joint_speed[ax]
                assert v.max_feed == pytest.approx(FEED * vmax / v.worst, rel=1e-6)
            elif kind == "joint_limit":
                assert v.axis is not None
                ax = int(v.axis[-1]) - 1
                rho = q["rho"][:, ax]
                ext = rho.max() if v.worst > v.limit else rho.min()
                assert v.worst == pytest.approx(ext, abs=1e-6)
            elif kind == "lambda_max":
                if (np.diff(np.sign(q["delta"])) != 0).any():
                    # a parallel singularity crossed inside: λ_2 is unbounded, any sample
                    # near the crossing is as good as another
                    assert v.worst > 1e3
                else:
                    assert v.worst == pytest.approx(q["lam2"].max(), rel=1e-6)
            elif kind == "parallel_singularity":
                assert v.worst == pytest.approx(q["delta"].min(), abs=1e-6)
    assert splits >= n_split
    # the summary: extremes over the reachable parts of every motion, which reach up to
    # the reach limits (where the limiting leg's ρ is its t)
    s = report.summary
    assert s.lam is not None and s.joints is not None
    lam1, lam2 = s.lam
    at_limit = [reach_limit(machine, motions, i, e)[1] for e in edges]
    rho_lo = np.min([m.joints[0] for m in at_limit], axis=0)
    rho_hi = np.max([m.joints[0] for m in at_limit], axis=0)
    l1, l2 = np.inf, -np.inf
    for k in range(len(motions)):
        q = values(machine, motions, k, np.linspace(0.0, 1.0, 1_000_001))
        if q["s"].size:
            rho_lo = np.minimum(rho_lo, q["rho"].min(axis=0))
            rho_hi = np.maximum(rho_hi, q["rho"].max(axis=0))
            # λ_1 → 0 at the reach limit: as deep as a dense grid, not the edge points
            l1, l2 = min(l1, float(q["lam1"].min())), max(l2, float(q["lam2"].max()))
    assert 0.0 < lam1 <= l1 * (1 + 1e-6)
    assert math.isfinite(lam2) and lam2 >= l2 * (1 - 1e-6)
    for ax in range(2):
        lo, hi = s.joints[f"rho{ax + 1}"]
        # the validator's 1e-6, plus the rounding of √(L² − n²) at the reach limit
        assert lo == pytest.approx(rho_lo[ax], abs=1e-6 + EDGE_TOL_MM)
        assert hi == pytest.approx(rho_hi[ax], abs=1e-6 + EDGE_TOL_MM)


def test_far_line_leaves_the_reach() -> None:
    check(FAR, n_split=0)


def test_arc_leaves_and_reenters_the_reach() -> None:
    check(ARC, n_split=1)


def test_far_line_summary_and_messages() -> None:
    report, _ = run(FAR)
    lam = report.summary.lam
    assert lam is not None
    assert lam[0] > 1e-20
    assert report.summary.joints is not None
    assert report.summary.joints["rho1"][1] < 500.0  # not the clipped 882.9 mm at X = -900
    kinds = {v.kind for v in report.violations}
    assert "unreachable" in kinds


def test_wholly_unreachable_program_says_so() -> None:
    machine = machine_for_request(preset("isotropic"), initial_position=(-900.0, 0.0, 0.0))
    text = "G21 G90\nG0 X-900 Y0 Z0\nG1 X-950 Y0 F1000\nM2\n"
    report = validate_program(interpret(text, machine), machine)
    assert {v.kind for v in report.violations} <= {"unreachable", "z_limit"}
    lam = report.summary.lam
    assert lam is not None and lam[0] >= 0.0 and not (0.0 < lam[0] < 1e-20)
    assert any("reach of both legs" in n.message for n in report.notices)


def test_parallel_singularity_exit_next_to_the_reach_limit() -> None:
    """A 1000 mm line from far out of reach (corpus ``ugs__square.nc``, motion 20): the
    parallel singularity between the reach limit and δ = 0.01 ends at s ≈ 0.514285 (it
    was once reported to a piece boundary, s = 33/64, 1.3 mm too far)."""
    report, motions = run("G21 G90\nG0 X0 Y1000 Z30\nG1 X0 Y0 F10000\nM2\n")
    compare(report, motions, 1, samples=400_000)


# --- reach limits of custom machines -------------------------------------------------------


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

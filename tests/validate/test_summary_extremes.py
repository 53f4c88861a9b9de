"""The summary's joint ranges and λ range against brute force: random machines and chains
of lines and arcs (any plane, turns, full circles, small and large), seeded.

The summary's extremes are certified to 1e-6 by a branch and bound that starts from a grid
around each motion's best sampled point; brute force samples every motion densely and
polishes each sampled extreme by golden-section search, so its values are attained values
within far less than 1e-6 of the true extremes of smooth functions. Two sides are checked:
no extreme is missed (the summary is at least as extreme as brute force, to 1e-6), and
none is invented (it is attained: no more extreme than brute force, to 1e-6). Programs
that come within 1 % of a reach limit or near a parallel singularity are skipped (ρ's
slope and λ_2 blow up there; their tests are in test_reach_limit and test_singularities).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as hs

import pkmcheck.validate.extremes as extremes
from pkmcheck.gcode.motions import MotionKind
from pkmcheck.kinematics import MachineDescription
from tests.support.bruteforce import EDGE_TOL_MM, curve, make_motions, mechanism, table_points
from tests.validate.checks import validate
from tests.validate.test_bruteforce import iso
from tests.validate.test_random_machines import random_machine, random_rows

SAMPLES = 20_001
TOL = 1e-6


def _values(machine: MachineDescription, motions: object, i: int, s: np.ndarray) -> np.ndarray:
    """``(n, 5)``: ρ_1, ρ_2, z, λ_1, λ_2 of motion ``i`` at fractions ``s``, and the
    worst reach ``(n,)`` appended as column 5 and ``|det|`` as column 6."""
    xyz = curve(motions, i, s)  # type: ignore[arg-type]
    mech = mechanism(machine, table_points(machine, xyz[:, :2]))
    return np.column_stack(
        [mech.joints, xyz[:, 2], mech.lam, mech.reach.max(axis=1), np.abs(mech.det)]
    )


def _polish(f: object, a: float, b: float) -> float:
    """Golden-section minimum of ``f`` on ``[a, b]`` (60 steps)."""
    g = (np.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)  # type: ignore[operator]
    for _ in range(60):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)  # type: ignore[operator]
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)  # type: ignore[operator]
    return float(min(fc, fd))


def brute_extremes(machine: MachineDescription, motions: object, n: int) -> np.ndarray | None:
    """``(8,)``: min and max of ρ_1, ρ_2, z, then min λ_1 and max λ_2 over the program;
    ``None`` if it comes near a reach limit or a parallel singularity."""
    s = np.linspace(0.0, 1.0, SAMPLES)
    step = s[1]
    best = np.full(8, np.inf)
    cols, senses = (0, 0, 1, 1, 2, 2, 3, 4), (1, -1, 1, -1, 1, -1, 1, -1)
    for i in range(n):
        v = _values(machine, motions, i, s)
        if v[:, 5].max() > 0.99 or v[:, 6].min() < 0.05:
            return None
        for j, (col, sense) in enumerate(zip(cols, senses, strict=True)):
            k = int(np.argmin(sense * v[:, col]))

            def f(t: float, col: int = col, sense: int = sense, i: int = i) -> float:
                return float(sense * _values(machine, motions, i, np.array([t]))[0, col])

            lo, hi = max(0.0, s[k] - step), min(1.0, s[k] + step)
            best[j] = min(best[j], sense * v[k, col], _polish(f, lo, hi))
    return best * np.array(senses, dtype=float)


def reported(report: object) -> np.ndarray:
    summary = report.summary  # type: ignore[attr-defined]
    j, lam = summary.joints, summary.lam
    return np.array([*j["rho1"], *j["rho2"], *j["rho3"], lam[0], lam[1]], dtype=float)


def check(machine: MachineDescription, rows: list[dict[str, object]]) -> bool:
    motions = make_motions(rows)
    truth = brute_extremes(machine, motions, len(rows))
    if truth is None:
        return False
    report, _ = validate(machine, rows)
    got = reported(report)
    scale = np.maximum(1.0, np.abs(truth))
    lows = np.array([True, False, True, False, True, False, True, False])
    # no extreme missed: a low is at most the brute-force low (+ tol), a high at least
    missed = np.where(lows, got - truth, truth - got) > TOL * scale
    # none invented: an attained value is never beyond the true extreme
    invented = np.where(lows, truth - got, got - truth) > TOL * scale
    assert not missed.any() and not invented.any(), (got, truth)
    return True


def test_pocket_of_arcs_on_the_isotropic_machine() -> None:
    """Full circles and half circles around the table origin: the extremes lie inside
    the arcs, where the first enclosures are loose."""
    machine = iso()
    rows: list[dict[str, object]] = []
    p = np.array([30.0, 0.0, -1.0])
    for r in (30.0, 55.0, 80.0):
        q = np.array([r, 0.0, -1.0])
        rows.append({"kind": MotionKind.LINE, "start": tuple(p), "end": tuple(q)})
        rows.append(
            {
                "kind": MotionKind.ARC,
                "start": tuple(q),
                "end": tuple(q),
                "center": (0.0, 0.0, -1.0),
                "direction": -1,
            }
        )
        p = q
    rows.append(
        {
            "kind": MotionKind.ARC,
            "start": tuple(p),
            "end": (-80.0, 0.0, -3.0),
            "center": (0.0, 0.0, -1.0),
            "direction": 1,
        }
    )
    assert check(machine, rows)


@pytest.mark.parametrize("seed", range(12))
def test_random_machines_and_programs(seed: int) -> None:
    rng = np.random.default_rng(7000 + seed)
    tried = 0
    while True:
        machine = random_machine(rng)
        rows = random_rows(rng, float(rng.choice([5.0, 20.0, 60.0])), int(rng.integers(1, 6)))
        tried += 1
        if check(machine, rows):
            return
        assert tried < 40, "no program far enough from the reach limits and singularities"


def _near_singular_tangent(machine: MachineDescription) -> tuple[np.ndarray, np.ndarray]:
    """A point of the isotropic machine's parallel-singular curve (machine XY, on the line
    Y = −200, by bisection of det's sign) and the curve's unit normal there (det's
    gradient, by central differences)."""

    def det(xy: np.ndarray) -> float:
        return float(mechanism(machine, table_points(machine, np.atleast_2d(xy))).det[0])

    a, b = -320.0, -290.0
    for _ in range(80):
        c = 0.5 * (a + b)
        if np.sign(det(np.array([c, -200.0]))) == np.sign(det(np.array([a, -200.0]))):
            a = c
        else:
            b = c
    p = np.array([a, -200.0])
    h = 1e-4
    g = np.array(
        [
            det(p + [h, 0.0]) - det(p - [h, 0.0]),
            det(p + [0.0, h]) - det(p - [0.0, h]),
        ]
    )
    return p, g / np.linalg.norm(g)


@pytest.mark.parametrize("gap_mm", [1e-2, 1e-3])
def test_line_grazing_a_parallel_singularity(gap_mm: float) -> None:
    """λ_2 peaks sharply (λ_2 ≈ 10⁴–10⁵) where a line runs tangent to the singular curve
    ``gap_mm`` away from it, off the samples' grid (s = 0.685): the summary's maximum is
    within 1e-6 relative of brute force's."""
    machine = iso()
    p, n = _near_singular_tangent(machine)
    t = np.array([-n[1], n[0]])
    for side in (1.0, -1.0):
        q = p + side * gap_mm * n
        a, b = q - 137.0 * t, q + 63.0 * t
        s = np.linspace(0.0, 1.0, 20_001)
        det = mechanism(
            machine, table_points(machine, a[None, :] + s[:, None] * (b - a)[None, :])
        ).det
        if np.all(np.sign(det) == np.sign(det[0])):
            break
    else:
        raise AssertionError("both sides cross the singular curve")
    rows: list[dict[str, object]] = [
        {"kind": MotionKind.LINE, "start": (*a, 0.0), "end": (*b, 0.0)}
    ]
    motions = make_motions(rows)
    assert brute_extremes(machine, motions, 1) is None  # |det| < 0.05: check() skips it
    s = np.linspace(0.0, 1.0, SAMPLES)
    v = _values(machine, motions, 0, s)
    k = int(np.argmax(v[:, 4]))

    def f(x: float) -> float:
        return -float(_values(machine, motions, 0, np.array([x]))[0, 4])

    peak = -_polish(f, s[max(k - 1, 0)], s[min(k + 1, SAMPLES - 1)])
    assert peak > 1e3 / gap_mm * 0.1  # a sharp peak indeed
    report, _ = validate(machine, rows)
    lam = report.summary.lam
    assert lam is not None
    assert lam[1] == pytest.approx(peak, rel=1e-6)


@given(hs.lists(hs.floats(0.0, 1.0), min_size=0, max_size=20))
def test_the_starting_grid_partitions_every_motion(centres: list[float]) -> None:
    """The pieces of each candidate tile [0, 1] exactly: contiguous, in order, from 0 to 1,
    with the centre an edge and the pieces next to it the finest."""
    c = np.array(centres)
    own, a, b = extremes._grid_around(c)
    assert own.size == a.size == b.size and (own.size > 0) == (c.size > 0)
    for k, x in enumerate(c):
        ak, bk = a[own == k], b[own == k]
        assert ak[0] == 0.0 and bk[-1] == 1.0
        assert np.all(bk > ak) and np.array_equal(ak[1:], bk[:-1])
        assert x in ak or x in bk
        width = bk - ak
        j = int(np.flatnonzero((ak == x) | (bk == x))[0])
        assert width[j] <= extremes._GRID_FINEST * (1 + 1e-12)


def test_the_summary_is_certified_without_the_sampling(monkeypatch: pytest.MonkeyPatch) -> None:
    """The sampled minima only choose the starting partition and tighten the inner bound:
    with them replaced by nothing found and every grid centred at s = 0, the branch and
    bound alone still reaches brute force's extremes to 1e-6."""

    def nothing(pb: object, m: np.ndarray, *args: object) -> tuple[np.ndarray, np.ndarray]:
        return np.full(m.size, np.inf), np.zeros(m.size)

    monkeypatch.setattr(extremes, "_sampled_minima", nothing)
    test_pocket_of_arcs_on_the_isotropic_machine()
    test_joint_ranges_of_a_program_mostly_out_of_reach()
    for seed in range(4):
        test_random_machines_and_programs(seed)


def test_joint_ranges_of_a_program_mostly_out_of_reach() -> None:
    """Twenty lines between points 400 mm from the isotropic machine's table origin, some
    leaving the legs' reach: the summary's joint ranges are those of the reachable parts,
    whose extremes lie on the reach limits (where ρ has an infinite slope). Brute force:
    the reachable samples and every reach edge bisected to the last bit; the values agree
    to the conditioning of ρ at a reach limit (EDGE_TOL_MM)."""
    machine = iso()
    pts = [
        (400.0 * np.cos(2 * np.pi * k / 20), 400.0 * np.sin(2 * np.pi * k / 20), 0.0)
        for k in range(21)
    ]
    rows: list[dict[str, object]] = [
        {"kind": MotionKind.LINE, "start": a, "end": b} for a, b in itertools.pairwise(pts)
    ]
    motions = make_motions(rows)
    s = np.linspace(0.0, 1.0, SAMPLES)
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    edges = 0
    for i in range(len(rows)):
        v = _values(machine, motions, i, s)
        inside = v[:, 5] < 1.0
        if inside.any():
            lo = np.minimum(lo, v[inside, 0:2].min(axis=0))
            hi = np.maximum(hi, v[inside, 0:2].max(axis=0))
        for k in np.flatnonzero(inside[:-1] != inside[1:]):
            a, b = s[k], s[k + 1]  # a reachable, b not (or the other way round)
            a_in = bool(inside[k])
            for _ in range(80):
                mid = 0.5 * (a + b)
                if _values(machine, motions, i, np.array([mid]))[0, 5] < 1.0:
                    a, b = (mid, b) if a_in else (a, mid)
                else:
                    a, b = (a, mid) if a_in else (mid, b)
            e = _values(machine, motions, i, np.array([a if a_in else b]))[0]
            assert e[5] < 1.0
            lo, hi = np.minimum(lo, e[0:2]), np.maximum(hi, e[0:2])
            edges += 1
    assert edges >= 4
    report, _ = validate(machine, rows)
    assert report.summary.by_kind["unreachable"] >= 2
    joints = report.summary.joints
    assert joints is not None
    tol = EDGE_TOL_MM + TOL
    for j, name in enumerate(("rho1", "rho2")):
        assert joints[name][0] == pytest.approx(lo[j], abs=tol), name
        assert joints[name][1] == pytest.approx(hi[j], abs=tol), name


def test_the_pavings_problem_is_searched_when_it_holds_every_candidate(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A small program's summary searches the paving's problem (no second one is built),
    and finds exactly what a problem of its own candidates gives: rows depend on their
    own motion only. Three programs: arcs and lines in reach, lines leaving the reach
    (the unreachable stretches' branch), a random chain."""
    machine = iso()
    programs = [
        [
            {"kind": MotionKind.LINE, "start": (0.0, 0.0, 0.0), "end": (60.0, 0.0, 0.0)},
            {"kind": MotionKind.ARC, "start": (60.0, 0.0, 0.0), "end": (60.0, 0.0, -2.0),
             "center": (30.0, 0.0, 0.0), "direction": 1, "turns": 1},
            {"kind": MotionKind.LINE, "start": (60.0, 0.0, -2.0), "end": (-50.0, 40.0, 0.0)},
        ],
        [
            {"kind": MotionKind.LINE, "start": a, "end": b}
            for a, b in itertools.pairwise(
                [(400.0 * np.cos(k / 3), 400.0 * np.sin(k / 3), 0.0) for k in range(8)]
            )
        ],
        random_rows(np.random.default_rng(7), 150.0, 12),
    ]
    choose = extremes._candidate_problem
    searched: list[bool] = []  # per search: the paving's problem, or one of its own

    def spy(*args: object) -> tuple[object, object, object]:
        given = args[4]
        out = choose(*args)  # type: ignore[arg-type]
        searched.append(given is not None and out[0] is given[1])  # type: ignore[index]
        return out

    monkeypatch.setattr(extremes, "_candidate_problem", spy)
    reused = [validate(machine, rows)[0] for rows in programs]
    assert len(searched) == len(programs) and all(searched)

    def own(*args: object) -> object:
        out = choose(*args[:4], None)  # type: ignore[arg-type]
        searched.append(False)
        return out

    monkeypatch.setattr(extremes, "_candidate_problem", own)
    for rows, report in zip(programs, reused, strict=True):
        alone = validate(machine, rows)[0]
        assert report.summary == alone.summary
    assert searched.count(False) == len(programs)


def test_the_pavings_problem_is_declined_when_a_candidate_is_not_in_it() -> None:
    """``_candidate_problem`` reuses the paving's problem only when every candidate is one
    of its motions, and then maps each candidate to its row there."""
    machine = iso()
    rows = [
        {"kind": MotionKind.LINE, "start": (10.0 * k, 0.0, 0.0), "end": (10.0 * k + 10, 0.0, 0.0)}
        for k in range(6)
    ]
    _, motions = validate(machine, rows)
    from pkmcheck.curves import Paths
    from pkmcheck.validate.machine_numbers import make_setup, parse_machine

    st = make_setup(parse_machine(machine))
    paths = Paths.of(motions)
    feeds = np.full(len(rows), 600.0)
    rest = np.array([1, 3, 5])
    pb = extremes.make_problem(st, paths.curves(rest), feeds[rest])
    got, row, ids = extremes._candidate_problem(st, paths, feeds, np.array([3, 5]), (rest, pb))
    assert got is pb and row.tolist() == [1, 2] and ids is rest
    for union in ([2, 3], [4, 5], [0]):
        got, row, ids = extremes._candidate_problem(st, paths, feeds, np.array(union), (rest, pb))
        assert got is not pb and len(got.curves) == len(union)
        assert row.tolist() == list(range(len(union))) and ids.tolist() == union
    # a candidate past the paving's last motion
    short = np.array([1, 3])
    pb = extremes.make_problem(st, paths.curves(short), feeds[short])
    got, row, ids = extremes._candidate_problem(st, paths, feeds, np.array([3, 5]), (short, pb))
    assert got is not pb and ids.tolist() == [3, 5]


def test_the_pavings_problem_maps_each_candidate_to_its_row(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With the paving's problem over a strict, non-prefix subset of the motions (its rows
    are not the motions' indices) and unreachable stretches to leave out, the branch and
    bound finds exactly what it finds on a problem of its own."""
    from pkmcheck.curves import Paths
    from pkmcheck.timing import effective_feeds
    from pkmcheck.validate.fastpass import fast_pass
    from pkmcheck.validate.machine_numbers import make_setup, parse_machine, resolve
    from pkmcheck.validate.pave import Records, merge_stretches, pave, unreachable_of

    machine = iso()
    far = [(500.0 * np.cos(k / 2.5), 500.0 * np.sin(k / 2.5), 0.0) for k in range(5)]
    rows: list[dict[str, object]] = []
    for k, (a, b) in enumerate(itertools.pairwise(far)):
        # a chord leaving the reach, then a short line near the middle of the table
        # that no search needs (its bounds cannot beat the chords' values)
        rows.append({"kind": MotionKind.LINE, "start": a, "end": b})
        rows.append({"kind": MotionKind.LINE, "start": (k, 0.0, 0.0), "end": (k, 1.0, 0.0)})
    rows[2] = {**rows[2], "kind": MotionKind.ARC, "direction": 1,
               "center": tuple((np.array(rows[2]["start"]) + rows[2]["end"]) / 2)}
    motions = make_motions(rows)
    resolved = resolve(machine)
    st = make_setup(parse_machine(resolved))
    paths = Paths.of(motions)
    feeds = effective_feeds(motions, resolved.rapid_rate, paths.length)
    fast = fast_pass(st, paths, feeds)  # under 512 motions: the vertices only
    rest = np.arange(1, len(rows))  # every motion but the first: rows are index − 1
    pb = extremes.make_problem(st, paths.curves(rest), feeds[rest])
    rec, first_q, _ = pave(pb)
    un = unreachable_of(merge_stretches(rec))
    un = Records(un.kind, rest[un.motion], un.s0, un.s1)
    assert un.kind.size  # stretches to leave out, on motions whose row is not their index
    choose = extremes._candidate_problem
    unions: list[np.ndarray] = []

    def spy(*args: object) -> tuple[object, object, object]:
        out = choose(*args)  # type: ignore[arg-type]
        if args[4] is not None:
            assert out[0] is pb
            unions.append(np.asarray(args[3]))
        return out

    monkeypatch.setattr(extremes, "_candidate_problem", spy)
    reused = extremes.global_extremes(
        st, paths, feeds, fast, rest, first_q, unreachable=un, rest_problem=pb
    )
    # some motions of the paving are not candidates: rows and candidates differ
    (union,) = unions
    assert 0 < union.size < rest.size
    alone = extremes.global_extremes(st, paths, feeds, fast, rest, first_q, unreachable=un)
    for a, b in zip(reused, alone, strict=True):
        np.testing.assert_array_equal(a, b)

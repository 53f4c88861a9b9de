"""The compiled fast pass (``_enclose.c``'s ``fast_block``) against its numpy form
(:func:`pkmcheck.validate.fastpass._fast_block`).

The block's arithmetic is ``+ - * /``, ``sqrt``, ``floor`` and ``hypot`` in the numpy
expressions' order: which motions are accepted, and the block of tiles of each, must be
the same exactly; the extremes seen agree to the last bits of ``hypot`` (numpy may use its
own), held to 1e-12 relative. Compared on the corpus on every preset, on random machines
with walks across their limits, on chains cut into many blocks (whose first motion reads
the previous block's end), and on motions that are not chained.
"""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

import numpy as np
import pytest

import pkmcheck.validate.fastpass as fastpass
from pkmcheck.curves import Paths
from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import Motions
from pkmcheck.kinematics import preset
from pkmcheck.kinematics.machine import MachineDescription
from pkmcheck.timing import effective_feeds
from pkmcheck.validate.fastpass import Fast, fast_pass
from pkmcheck.validate.layout import setup_params
from pkmcheck.validate.machine_numbers import make_setup, parse_machine
from pkmcheck.zone import resolve_machine
from tests.support.bruteforce import make_motions
from tests.support.references import corpus_files, require
from tests.validate.test_random_machines import _walk, random_machine, random_rows

COMPILED = fastpass._compiled_block


def require_compiled() -> None:
    require(COMPILED is not None, "the compiled fast pass pkmcheck.validate._enclose",
            "setup.py builds it when a C compiler and Python's headers are installed")


@contextmanager
def numpy_block() -> Iterator[None]:
    fastpass._compiled_block = None
    try:
        yield
    finally:
        fastpass._compiled_block = COMPILED


def fast_of(machine: MachineDescription, motions: Motions, threads: int = 1) -> Fast:
    """The fast pass of ``motions`` on ``machine``, as the validation runs it."""
    resolved = resolve_machine(machine)
    paths = Paths.of(motions)
    args = (make_setup(parse_machine(resolved)), paths,
            effective_feeds(motions, resolved.rapid_rate, paths.length))
    if threads == 1:
        return fast_pass(*args)
    with ThreadPoolExecutor(threads) as pool:
        return fast_pass(*args, pool)


def both(machine: MachineDescription, motions: Motions, threads: int = 1) -> tuple[Fast, Fast]:
    """The fast pass of ``motions`` compiled and in numpy; checks they agree."""
    compiled = fast_of(machine, motions, threads)
    with numpy_block():
        reference = fast_of(machine, motions, threads)
    np.testing.assert_array_equal(compiled.accepted, reference.accepted)
    np.testing.assert_array_equal(compiled.cell, reference.cell)
    for a, b in ((compiled.seen_lo, reference.seen_lo), (compiled.seen_hi, reference.seen_hi)):
        np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b))
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=0.0)
    np.testing.assert_array_equal(compiled.lam1_lo, reference.lam1_lo)
    return compiled, reference


@pytest.mark.parametrize("name", ["isotropic", "biglide", "ppp"])
def test_the_fast_pass_agrees_on_the_corpus(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    require_compiled()
    # blocks of 4,099 motions: the large programs are cut into many, on two threads
    monkeypatch.setattr(fastpass, "_FAST_BLOCK", 4099)
    machine = preset(name)
    compared = accepted = 0
    for path in corpus_files():
        try:
            program = interpret(path.read_bytes(), machine, name=path.name)
        except GcodeError:
            continue
        if len(program.motions) < fastpass._FAST_MIN_MOTIONS:
            continue
        fast, _ = both(machine, program.motions, threads=2)
        compared += 1
        accepted += int(fast.accepted.sum())
    assert compared >= 15 and accepted > 50_000, (compared, accepted)


@pytest.mark.parametrize("seed", range(6))
def test_the_fast_pass_agrees_on_random_machines(
        seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    # walks of short moves across the joint, lambda, Z and speed limits of random
    # machines (the brute-force tests' walks), in blocks of 97 motions
    require_compiled()
    monkeypatch.setattr(fastpass, "_FAST_BLOCK", 97)
    rng = np.random.default_rng(600 + seed)
    machine = random_machine(rng).model_copy(update={"z_travel": (-2.0, 2.0)})
    pts = _walk(rng, 1500, (0.5, 12.0, 30.0, 30.0, 80.0, 2.0)[seed])
    rows: list[dict[str, object]] = [
        {"start": tuple(pts[k]), "end": tuple(pts[k + 1]), "feed": float(rng.uniform(50, 3000))}
        for k in range(len(pts) - 1)
    ]
    fast, _ = both(machine, make_motions(rows), threads=1 + seed % 2)
    assert 0 < fast.accepted.sum() < len(rows)


@pytest.mark.parametrize("seed", range(3))
def test_the_fast_pass_agrees_on_motions_that_are_not_chained(seed: int) -> None:
    # a walk whose every third motion starts a little off the previous end, and random
    # lines, rapids and arcs among them: both vertices of every motion are read (on the
    # PPP too, whose rho is t)
    require_compiled()
    rng = np.random.default_rng(600 + seed)
    machine = random_machine(rng).model_copy(update={"z_travel": (-2.0, 2.0)})
    pts = _walk(rng, 3000, 30.0)
    rows: list[dict[str, object]] = [
        {"start": tuple(pts[k] + (rng.normal(0, 1e-3, 3) if k % 3 == 0 else 0.0)),
         "end": tuple(pts[k + 1]), "feed": float(rng.uniform(50, 3000))}
        for k in range(len(pts) - 1)
    ]
    rows[::50] = random_rows(rng, 30.0, len(rows[::50]))
    motions = make_motions(rows)
    assert not Paths.of(motions).chained
    for described in (machine, preset("ppp")):
        fast, _ = both(described, motions)
        assert 0 < fast.accepted.sum() < len(rows)


def test_an_accepted_line_s_interior_extreme_of_rho_is_folded_in(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # short lines across leg 1's rail axis (the table's y = 0 on the isotropic machine),
    # where rho_1 = t - L sqrt(1 - nu^2) is least inside the line, not at its ends; a far
    # rapid makes the tiles large enough for them to be accepted. The extremes seen must
    # be the interior ones, compiled as in numpy.
    require_compiled()
    machine = preset("isotropic")
    ox, oy = resolve_machine(machine).table_origin or (0.0, 0.0)
    rows: list[dict[str, object]] = []
    here = (ox - 350.0, oy + 0.5, 0.0)  # table (350, -0.5): carrier "table", P = origin - xy
    for k in range(600):
        top = (ox - 350.0 - 0.01 * k, oy - 0.5, 0.0)
        rows.append({"start": here, "end": top, "feed": 600.0})
        here = (top[0] - 0.005, oy + 0.5 - 0.002 * (k % 3), 0.0)
        rows.append({"start": top, "end": here, "feed": 600.0})
    rows.append({"start": here, "end": (ox - 560.0, oy + 40.0, 0.0), "kind": 0})
    motions = make_motions(rows)
    fast, _ = both(machine, motions)
    assert fast.accepted[:-1].mean() > 0.9
    with numpy_block():
        monkeypatch.setattr(fastpass, "_line_crit",
                            lambda st, i, v0, der: np.full_like(v0[0], np.nan))
        ends_only = fast_of(machine, motions)
    # the interior points lower rho_1's least value below every vertex's
    assert fast.seen_lo[0] < ends_only.seen_lo[0] - 1e-5, (fast.seen_lo, ends_only.seen_lo)


def test_the_compiled_block_refuses_inputs_that_would_read_outside_its_buffers() -> None:
    require_compiled()
    assert COMPILED is not None
    st = make_setup(parse_machine(resolve_machine(preset("isotropic"))))
    n = 10
    start, end = np.zeros((n, 3)), np.ones((n, 3))
    is_arc, ok = np.zeros(n, np.uint8), np.ones(4, np.uint8)
    vec, qmax = np.ones(n), np.zeros((2, 4))
    grid = np.zeros(26)
    grid[24:26] = 2.0  # nx, ny
    accepted, cell, seen = np.zeros(n, np.uint8), np.zeros(n, np.int32), np.zeros((2, 5))
    params = setup_params(st)

    def call(**kw: object) -> None:
        args = dict(params=params, grid=grid, start=start, end=end, is_arc=is_arc, length=vec,
                    feeds=vec, ok=ok, qmax=qmax, a0=0, a1=n, chained=True, accepted=accepted,
                    cell=cell, seen=seen)
        args.update(kw)
        COMPILED(*args.values())

    call()
    with pytest.raises(ValueError, match="start must be an aligned array of 30 items"):
        call(start=np.zeros((n - 1, 3)))
    with pytest.raises(ValueError, match="qmax"):
        call(qmax=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="cell"):
        call(cell=np.zeros(n, np.int64))
    with pytest.raises(IndexError, match="out of range"):
        call(a1=n + 1)
    with pytest.raises(IndexError, match="out of range"):
        call(ok=np.ones(5, np.uint8), qmax=np.zeros((2, 5)))
    with pytest.raises(TypeError):
        call(accepted=bytes(n))  # read-only

"""The compiled enclosures (``pkmcheck.validate._enclose``) against the numpy functions of
:mod:`pkmcheck.validate.enclose` they replace where a C compiler was there at install time.

The same expressions in the same order of operations give the same doubles, except where
numpy computes ``cos``, ``sin``, ``atan2``, ``hypot`` or ``pow`` with its own routines
rather than the C library's (its SIMD loops, on this machine's AVX-512): the last bit of
those may differ, so values are held to 1e-12 relative (1e-15 measured), NaN and
infinities exactly. Every call the validation makes is compared on the corpus and on
random machines; each piece of the compiled loop is the same function of its inputs, so
a difference would be a slip in the translation.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest

import pkmcheck.validate.enclose as enclose_module
import pkmcheck.validate.extremes as extremes_module
from pkmcheck.curves import Paths
from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import MotionKind
from pkmcheck.kinematics import preset
from pkmcheck.timing import effective_feeds
from pkmcheck.validate import validate_program
from pkmcheck.validate.enclose import Problem, enclose, make_problem, point_values
from pkmcheck.validate.setup import make_setup, resolve
from pkmcheck.zone import resolve_machine
from tests.support.bruteforce import make_motions
from tests.support.references import corpus_files, require
from tests.validate.test_enclose_parts import _pieces, _problem
from tests.validate.test_random_machines import random_machine, random_rows

# (the package's ``pave`` is the function: the module by its full name)
pave_module = importlib.import_module("pkmcheck.validate.pave")

#: Largest relative difference allowed between the two (see the module docstring).
REL = 1e-12

COMPILED = enclose_module._compiled
COMPILED_POINTS = enclose_module._compiled_points


def require_compiled() -> None:
    """Fail in CI, else skip, when the compiled enclosures were not built (setup.py builds
    them wherever a C compiler and Python's headers are: CI's machine has both)."""
    require(COMPILED is not None and COMPILED_POINTS is not None,
            "the compiled enclosures pkmcheck.validate._enclose",
            "setup.py builds them when a C compiler and Python's headers are installed")


@contextmanager
def numpy_only() -> Iterator[None]:
    """The numpy functions, the compiled ones set aside meanwhile."""
    enclose_module._compiled = enclose_module._compiled_points = None
    try:
        yield
    finally:
        enclose_module._compiled = COMPILED
        enclose_module._compiled_points = COMPILED_POINTS


def assert_same(compiled: np.ndarray, reference: np.ndarray, what: str) -> None:
    assert compiled.shape == reference.shape, what
    nan = np.isnan(reference)
    np.testing.assert_array_equal(np.isnan(compiled), nan, err_msg=what)
    inf = np.isinf(reference)
    np.testing.assert_array_equal(compiled[inf], reference[inf], err_msg=what)
    finite = ~nan & ~inf
    c, r = compiled[finite], reference[finite]
    rel = np.abs(c - r) / np.maximum(1.0, np.abs(r))
    assert rel.size == 0 or rel.max() <= REL, (what, float(rel.max()))


def both(
    fn: Callable[..., tuple[np.ndarray, ...]], *args: Any, **kw: Any
) -> tuple[np.ndarray, ...]:
    """``fn`` compiled and in numpy, compared; returns numpy's result."""
    compiled = fn(*args, **kw)
    with numpy_only():
        reference = fn(*args, **kw)
    for k, (c, r) in enumerate(zip(compiled, reference, strict=True)):
        assert_same(c, r, f"{fn.__name__} {kw} output {k}")
    return reference


def _spiral_problem(seed: int) -> tuple[Problem, np.random.Generator]:
    """:func:`_problem`'s chains with every arc's end moved off its circle (up to 0.1 mm,
    as LinuxCNC accepts): spiral arcs, whose radius changes along the motion."""
    rng = np.random.default_rng(1000 + seed)
    machine = random_machine(rng)
    rows = random_rows(rng, 60.0, 12)
    for row in rows:
        if row["kind"] == MotionKind.ARC:
            end = np.array(row["end"], dtype=float)
            end[:2] += rng.uniform(-0.1, 0.1, 2)
            row["end"] = tuple(end)
    motions = make_motions(rows)
    resolved = resolve(machine)
    paths = Paths.of(motions)
    feeds = effective_feeds(motions, resolved.rapid_rate, paths.length)
    every = np.arange(len(paths))
    return make_problem(make_setup(resolved), paths.curves(every), feeds), rng


@pytest.mark.parametrize("spiral", [False, True])
@pytest.mark.parametrize("seed", range(12))
def test_the_enclosures_agree_on_random_machines(seed: int, spiral: bool) -> None:
    # random 2-PRR machines and chains of lines and arcs (or spiral arcs), some beyond the
    # reach; pieces wide and narrow, in every mode the validation calls: whole motions
    # (first round), refinement pieces with the mean-value forms, the summary's (no
    # speeds), points
    require_compiled()
    pb, rng = _spiral_problem(seed) if spiral else _problem(seed)
    if spiral:
        assert pb.any_spiral
    n = len(pb.curves)
    whole = (None, np.zeros(n), np.ones(n))
    m, s0, s1 = _pieces(pb, rng, 400)
    for flags in ({"first": True}, {}):
        both(enclose, pb, *whole, **flags)
    both(enclose, pb, m, s0, s1)
    both(enclose, pb, m, s0, s1, speeds=False)
    both(enclose, pb, m, s0, s0, points=True)
    both(point_values, pb, m, s0)


def test_the_random_pieces_reach_every_branch() -> None:
    # what the comparison above covers: arcs, pieces beyond and across the reach, pieces
    # with ρ's critical point inside, pieces with the mean-value forms
    require_compiled()
    seen = {"arc": 0, "out": 0, "across": 0, "crit": 0}
    for seed in range(16):
        pb, rng = _problem(seed)
        m, s0, s1 = _pieces(pb, rng, 400)
        g_lo, g_hi, _, _ = enclose(pb, m, s0, s1)
        seen["arc"] += int(pb.curves.is_arc[m].sum())
        seen["out"] += int((g_hi[0] < 0).sum() + (g_hi[1] < 0).sum())
        seen["across"] += int(((g_lo[0] < 0) & (g_hi[0] > 0)).sum())
        crit = pb.crit[:, m]
        seen["crit"] += int(((crit > s0) & (crit < s1)).sum())
    assert min(seen.values()) > 0, seen


def _validate_corpus(machine_name: str, limit_motions: int) -> int:
    """Validate the corpus programs of up to ``limit_motions`` motions on a preset; returns
    how many were validated."""
    machine = resolve_machine(preset(machine_name))
    files = [p for p in corpus_files() if p.suffix in {".nc", ".ngc", ".gcode"}]
    validated = 0
    for path in files:
        try:
            program = interpret(path.read_bytes(), machine, name=path.name)
        except GcodeError:
            continue
        if len(program.motions) > limit_motions:
            continue
        validate_program(program, machine)
        validated += 1
    return validated


@pytest.mark.parametrize(
    ("name", "limit"), [("isotropic", 10**7), ("ppp", 10**7), ("biglide", 5_000)]
)
def test_the_enclosures_agree_on_the_corpus(
    name: str, limit: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    # every call of the validation of real programs (CAM output, controller samples) on
    # the presets: the 2-PRR isotropic machine, the biglide (rails on one line, both legs
    # at their reach at once) and the serial PPP; on the biglide the programs of up to
    # 5,000 motions (its refinement makes millions of pieces of the largest)
    require_compiled()
    calls = {"enclose": 0, "points": 0, "pieces": 0}

    def compared_enclose(pb: Problem, *args: Any, **kw: Any) -> tuple[np.ndarray, ...]:
        calls["enclose"] += 1
        calls["pieces"] += args[1].size
        return both(enclose, pb, *args, **kw)

    def compared_points(pb: Problem, *args: Any) -> tuple[np.ndarray, ...]:
        calls["points"] += 1
        return both(point_values, pb, *args)

    for module in (pave_module, extremes_module):
        monkeypatch.setattr(module, "enclose", compared_enclose)
    monkeypatch.setattr(extremes_module, "point_values", compared_points)
    programs = _validate_corpus(name, limit)
    assert programs >= 20
    assert calls["enclose"] > 100 and calls["points"] > 10 and calls["pieces"] > 100_000, calls


def test_the_compiled_enclosure_refuses_inputs_that_would_read_outside_its_buffers() -> None:
    require_compiled()
    assert COMPILED is not None and COMPILED_POINTS is not None
    pb, _ = _problem(0)
    fam, arcs, is_arc, crit, params = pb.packed
    n = len(pb.curves)
    s = np.zeros(3)
    out = np.empty((42, 3))
    with pytest.raises(IndexError, match="motion index out of range"):
        COMPILED(fam, arcs, is_arc, crit, np.array([0, n, 1]), s, s, None, params, 0, out)
    with pytest.raises(IndexError, match="motion index out of range"):
        COMPILED_POINTS(fam, arcs, is_arc, np.array([-1, 0, 1]), s, params, np.empty((7, 3)))
    with pytest.raises(ValueError, match="out must be an aligned array of 126 items"):
        COMPILED(fam, arcs, is_arc, crit, np.array([0, 1, 2]), s, s, None, params, 0,
                 np.empty((41, 3)))
    with pytest.raises(ValueError, match="one piece per motion"):
        COMPILED(fam, arcs, is_arc, crit, None, s, s, None, params, 0, out)
    with pytest.raises(ValueError, match="params must be"):
        COMPILED(fam, arcs, is_arc, crit, np.array([0, 1, 2]), s, s, None, params[:-1], 0, out)

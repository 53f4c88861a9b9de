"""The compiled enclosures (``pkmcheck.validate._enclose``) against the numpy functions of
:mod:`pkmcheck.validate.enclose` they replace where a C compiler was there at install time.

The same expressions in the same order of operations give the same doubles, except where
numpy computes ``cos``, ``sin``, ``atan2`` or ``pow`` with its own routines rather than
the C library's (its SIMD loops, on this machine's AVX-512): the last bit of those may
differ, so in this process values are held to 1e-12 relative (2e-14 measured), NaN and
infinities exactly. With numpy's SIMD loops set aside (``NPY_DISABLE_CPU_FEATURES``, in a
subprocess) numpy calls the C library too, and the two must agree bit for bit, the sign
of zeros included: there a slip in the order of operations would show. Every call the
validation makes is compared on the corpus, on random machines, and on made-up problems
full of zeros, infinities and NaN.
"""

from __future__ import annotations

import functools
import importlib
import os
import platform
import subprocess
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pkmcheck.validate.enclose as enclose_module
import pkmcheck.validate.extremes as extremes_module
import pkmcheck.validate.points as points_module
import pkmcheck.validate.worst as worst_module
from pkmcheck.curves import Curves, Family
from pkmcheck.errors import GcodeError
from pkmcheck.gcode import interpret
from pkmcheck.gcode.motions import MotionKind
from pkmcheck.kinematics import preset
from pkmcheck.validate import validate_program
from pkmcheck.validate.enclose import enclose
from pkmcheck.validate.machine_numbers import Setup
from pkmcheck.validate.points import point_values
from pkmcheck.validate.problem import Problem
from pkmcheck.zone import resolve_machine
from tests.support.references import corpus_files, require
from tests.validate.test_enclose_parts import _pieces, _problem, problem_of
from tests.validate.test_random_machines import random_machine, random_rows

# (the package's ``pave`` is the function: the module by its full name)
pave_module = importlib.import_module("pkmcheck.validate.pave")

REPO = Path(__file__).resolve().parents[2]

#: Largest relative difference allowed between the two (see the module docstring).
REL = 1e-12

COMPILED = enclose_module._compiled
COMPILED_POINTS = points_module._compiled_points


def require_compiled() -> None:
    """Fail in CI, else skip, when the compiled enclosures were not built (setup.py builds
    them wherever a C compiler and Python's headers are: CI's machine has both)."""
    require(COMPILED is not None and COMPILED_POINTS is not None,
            "the compiled enclosures pkmcheck.validate._enclose",
            "setup.py builds them when a C compiler and Python's headers are installed")


@contextmanager
def numpy_only() -> Iterator[None]:
    """The numpy functions, the compiled ones set aside meanwhile."""
    enclose_module._compiled = points_module._compiled_points = None
    try:
        yield
    finally:
        enclose_module._compiled = COMPILED
        points_module._compiled_points = COMPILED_POINTS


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
    return problem_of(machine, rows), rng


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

    for module in (pave_module, extremes_module, worst_module):
        monkeypatch.setattr(module, "enclose", compared_enclose)
    monkeypatch.setattr(extremes_module, "point_values", compared_points)
    programs = _validate_corpus(name, limit)
    assert programs >= 20
    assert calls["enclose"] > 100 and calls["points"] > 10 and calls["pieces"] > 100_000, calls


#: numpy's SIMD loops set aside: numpy then computes cos, sin, atan2, hypot and pow with
#: the C library, as ``_enclose.c`` does.
SCALAR_NUMPY = {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"}
_SPECIAL = (0.0, -0.0, 1.0, -1.0, 0.5, 1e-8, 2.0, 1e300, np.inf, -np.inf, np.nan)


def _made_up_problem(seed: int) -> Problem:
    """A problem no machine makes: random family coefficients (a tenth of them zeros of
    either sign, ±1, huge, infinite or NaN; Z at −0.0 one time in three), ν rows around
    the reach, arcs and spirals,
    critical points inside and outside the pieces, serial one time in four, either
    working mode and assembly mode."""
    rng = np.random.default_rng(seed)
    n = 40

    def values(shape: tuple[int, ...]) -> np.ndarray:
        x = rng.normal(0, 1, shape) * 10 ** rng.uniform(-3, 2, shape)
        odd = rng.random(shape) < 0.1
        x[odd] = rng.choice(_SPECIAL, int(odd.sum()))
        return x

    st = Setup(
        serial=seed % 4 == 3, carrier=1.0, table_origin=np.zeros(2),
        origins=np.zeros((2, 2)), dirs=np.eye(2), lengths=rng.uniform(0.5, 100, 2),
        modes=rng.choice([-1.0, 1.0], 2), tau=float(rng.choice([-1.0, 1.0])),
        s12=float(rng.uniform(-1, 1)), c12=float(rng.uniform(-1, 1)),
        limits=np.sort(rng.normal(0, 50, (3, 2)), axis=1),
        lam_bounds=(float(rng.uniform(0, 0.5)), float(rng.uniform(1, 5))),
        vmax=rng.uniform(1, 1000, 3),
    )
    rows = values((4, 5, n))
    rows[0, :2] = rng.uniform(-1.2, 1.2, (2, n))  # ν about the reach: kinks, mean values
    rows[1, :2] = rng.uniform(-2, 2, (2, n))
    if seed % 3 == 0:  # Z at −0.0 (a path at Z-0): ties of −0.0 and 0.0 in every range
        rows[:2, 4] = -0.0
        rows[2:, 4] = 0.0
    fam = Family(a=rows[0], b=rows[1], p=rows[2], q=rows[3], rows=rows)
    is_arc = rng.random(n) < 0.5
    dr = np.where(is_arc & (rng.random(n) < 0.5), rng.uniform(-0.5, 0.5, n), 0.0)
    zero = np.zeros((n, 3))
    curves = Curves(
        zero, rng.normal(size=(n, 3)), zero, zero, np.where(is_arc, rng.uniform(0, 2, n), 0.0),
        dr, np.where(is_arc, rng.uniform(-10, 10, n), 0.0),
        np.where(is_arc, rng.uniform(-20, 20, n), 0.0), np.ones(n), is_arc,
    )
    crit = np.where(rng.random((2, n)) < 0.6, rng.uniform(-0.2, 1.2, (2, n)), np.nan)
    crit[:, is_arc] = np.nan
    fol = np.where(rng.random(n) < 0.1, 0.0, rng.uniform(0, 100, n))
    return Problem(st, curves, fam, fol, crit, rng.uniform(1, 1000, n), curves.spiral)


def _identical(compiled: np.ndarray, reference: np.ndarray) -> bool:
    same = (compiled == reference) & (np.signbit(compiled) == np.signbit(reference))
    return bool((same | (np.isnan(compiled) & np.isnan(reference))).all())


def bit_for_bit() -> None:
    """Run in a subprocess with :data:`SCALAR_NUMPY`: every enclosure and point value of
    the random, spiral and made-up problems and of the isotropic corpus validations, both
    ways, compared bit for bit; prints ``compared N differing M``."""
    import warnings

    warnings.simplefilter("ignore")  # the made-up problems overflow and divide by zero
    np.seterr(all="ignore")
    counts = {"compared": 0, "differing": 0}

    def compare(fn: Callable[..., tuple[np.ndarray, ...]], *args: Any, **kw: Any
                ) -> tuple[np.ndarray, ...]:
        compiled = fn(*args, **kw)
        with numpy_only():
            reference = fn(*args, **kw)
        for c, r in zip(compiled, reference, strict=True):
            counts["compared"] += 1
            if not _identical(c, r):
                counts["differing"] += 1
                print(f"differs: {fn.__name__} {kw} seed-dependent shape {c.shape}")
        return reference

    problems = [_problem(k)[0] for k in range(8)] + [_spiral_problem(k)[0] for k in range(8)]
    problems += [_made_up_problem(k) for k in range(60)]
    for k, pb in enumerate(problems):
        rng = np.random.default_rng(k)
        n = len(pb.curves)
        m, s0, s1 = _pieces(pb, rng, 300)
        compare(enclose, pb, None, np.zeros(n), np.ones(n), first=True)
        compare(enclose, pb, None, s0[:n], s1[:n])
        compare(enclose, pb, m, s0, s1)
        compare(enclose, pb, m, s0, s1, first=True)
        compare(enclose, pb, m, s0, s1, speeds=False)
        compare(enclose, pb, m, s0, s0, points=True)
        compare(point_values, pb, m, s0)
    for module in (pave_module, extremes_module, worst_module):
        module.enclose = functools.partial(compare, enclose)  # type: ignore[attr-defined]
    extremes_module.point_values = functools.partial(compare, point_values)  # type: ignore[attr-defined]
    _validate_corpus("isotropic", 10**7)
    print(f"compared {counts['compared']} differing {counts['differing']}")


def test_the_enclosures_agree_bit_for_bit_with_numpys_scalar_loops() -> None:
    require_compiled()
    if platform.machine() not in ("x86_64", "AMD64"):
        # numpy's minimum and maximum order -0.0 and 0.0 otherwise elsewhere (ARM's
        # instructions), and its feature names are x86's
        pytest.skip("the bit-for-bit comparison is made on x86-64 (numpy's tie rules)")
    env = {**os.environ, **SCALAR_NUMPY}
    done = subprocess.run(
        [sys.executable, "-c",
         "import tests.validate.test_compiled_enclose as t; t.bit_for_bit()"],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=600, check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    last = done.stdout.strip().splitlines()[-1]
    compared, differing = int(last.split()[1]), int(last.split()[3])
    assert differing == 0 and compared > 2000, done.stdout[-3000:]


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

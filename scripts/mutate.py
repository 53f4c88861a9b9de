#!/usr/bin/env python3
"""Mutation testing: would the test suite notice a plausible one-line bug?

Every mutant below is a (place, original snippet, replacement) triple with the tests that
should catch it. For each one the script copies the tree to a temporary folder (the working
tree is never touched), replaces the snippet there, runs the tests with the copy first on
``PYTHONPATH`` and reports the mutant

- ``killed``: the tests failed (what a mutant should do);
- ``survived``: the tests passed: a wrong answer the suite does not notice;
- ``error``: the snippet is not found exactly once in its place (the code moved on: update
  the mutant), the tests fail without the mutant (baseline), or pytest could not run them.
  An error never counts as killed.

It prints one line per mutant and the kill rate, killed / (killed + survived), and exits
non-zero when a mutant survives or errs.

Usage::

    .venv/bin/python scripts/mutate.py            # every mutant
    .venv/bin/python scripts/mutate.py -k g2g3    # the mutants whose name contains g2g3
    .venv/bin/python scripts/mutate.py --list     # the mutants and whether each applies

A *place* is a file or a folder of the repository: the snippet is searched in every
``.py`` file there, so a module split into a package of the same name keeps its mutants.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

KIN = "src/pkmcheck/kinematics"
GCODE = "src/pkmcheck/gcode"
VALIDATE = "src/pkmcheck/validate"  # validate.py or the validate/ package
CHECKS = "src/pkmcheck/checks"  # the checks declared once, with their thresholds

T_KIN = ("tests/kinematics", "tests/support/test_oracle.py")
T_DIFF = ("tests/gcode/test_differential.py",)
T_GCODE = ("tests/gcode",)
T_VALIDATE = ("tests/validate/test_fastpath.py", "tests/validate/test_bruteforce.py")
T_UPLOAD = ("tests/service/test_upload_limit.py",)


@dataclass(frozen=True)
class Mutant:
    """One plausible bug: ``original`` replaced by ``replacement`` in ``place``."""

    name: str
    place: str
    original: str
    replacement: str
    tests: tuple[str, ...]


MUTANTS: list[Mutant] = [
    # -- kinematics --------------------------------------------------------------------
    Mutant("ik-sign", KIN, "joints = t - u_dot_v", "joints = t + u_dot_v", T_KIN),
    Mutant("ik-working-mode-ignored", KIN,
           "u_dot_v = self.working_modes[None, :] * np.sqrt(radicand)",
           "u_dot_v = np.sqrt(radicand)", T_KIN),
    Mutant("det-a-sign", KIN, "det_a = vx[:, 0] * vy[:, 1] - vy[:, 0] * vx[:, 1]",
           "det_a = vx[:, 0] * vy[:, 1] + vy[:, 0] * vx[:, 1]", T_KIN),
    Mutant("lambda-order", KIN, "lam = 1.0 / sv[:, ::-1]", "lam = 1.0 / sv", T_KIN),
    Mutant("singular-value-small", KIN,
           "small_sq = np.where(big_sq > 0, det * det / big_sq, 0.0)",
           "small_sq = np.where(big_sq > 0, det * det / (2.0 * big_sq), 0.0)", T_KIN),
    Mutant("fk-assembly-side", KIN,
           "p = c1 + along[:, None] * ex + (self.assembly_mode * h)[:, None] * perp",
           "p = c1 + along[:, None] * ex - (self.assembly_mode * h)[:, None] * perp", T_KIN),
    # -- interpreter: arithmetic ---------------------------------------------------------
    Mutant("g91-general-wrong-way", GCODE,
           "t[i] = st.pos[i] + v if st.incremental else v",
           "t[i] = st.pos[i] - v if st.incremental else v", T_DIFF),
    Mutant("g91-fast-wrong-way", GCODE,
           "pos[1:, a] = np.cumsum(np.concatenate(([st.pos[a]], d)))[1:]",
           "pos[1:, a] = np.cumsum(np.concatenate(([st.pos[a]], -d)))[1:]", T_DIFF),
    Mutant("g2g3-general-swapped", GCODE,
           "st.plane, 1 if motion == 30 else -1,", "st.plane, -1 if motion == 30 else 1,",
           T_DIFF),
    Mutant("g2g3-fast-swapped", GCODE,
           "np.where(mode[mv[arc_rows]] == 3.0, 1, -1)",
           "np.where(mode[mv[arc_rows]] == 3.0, -1, 1)", T_DIFF),
    Mutant("arc-turns-off-by-one", GCODE, "                turns - 1)",
           "                turns)", T_DIFF),
    Mutant("r-arc-side", GCODE,
           "if (motion == 20 and radius > 0) or (motion == 30 and radius < 0):",
           "if (motion == 20 and radius < 0) or (motion == 30 and radius > 0):", T_DIFF),
    Mutant("inch-scale", GCODE, "MM_PER_INCH = 25.4", "MM_PER_INCH = 25.0", T_DIFF),
    Mutant("g92-sign", GCODE, "st.g92[i] = st.pos[i] + st.g92[i] - v",
           "st.g92[i] = st.pos[i] - st.g92[i] - v", T_DIFF),
    Mutant("rotation-direction", GCODE, "x, y = c * x - s * y, s * x + c * y",
           "x, y = c * x + s * y, -s * x + c * y", T_DIFF),
    Mutant("tool-offset-sign", GCODE, "return (x + o[0] + t[0], y + o[1] + t[1], z + o[2] + t[2])",
           "return (x + o[0] - t[0], y + o[1] - t[1], z + o[2] - t[2])", T_DIFF),
    Mutant("g93-feed-scaled", GCODE, "st.feed = f if st.inverse_time else f * sc",
           "st.feed = f * sc", T_DIFF),
    # -- interpreter: tolerances -------------------------------------------------------------
    Mutant("arc-tolerance-10x", GCODE, "ARC_TOL_MM = 2 * 0.01 * math.sqrt(2)",
           "ARC_TOL_MM = 10 * 2 * 0.01 * math.sqrt(2)", T_GCODE),
    Mutant("arc-tolerance-inch-10x", GCODE,
           "ARC_TOL_INCH_AS_MM = 2 * 0.001 * math.sqrt(2) * MM_PER_INCH",
           "ARC_TOL_INCH_AS_MM = 10 * 2 * 0.001 * math.sqrt(2) * MM_PER_INCH", T_GCODE),
    Mutant("arc-relative-tolerance-10x", GCODE, "ARC_REL_TOL = 0.001", "ARC_REL_TOL = 0.01",
           T_GCODE),
    Mutant("radius-tolerance-10x", GCODE, "RADIUS_TOL_MM = 0.00005 * MM_PER_INCH",
           "RADIUS_TOL_MM = 0.0005 * MM_PER_INCH", T_GCODE),
    # -- validator: margins and thresholds -------------------------------------------------
    Mutant("lambda-max-margin-wrong-bound", VALIDATE,
           "g_lo[9], g_hi[9] = (lam_max * lam_max) * small_lo - 1.0, "
           "(lam_max * lam_max) * small_hi - 1.0",
           "g_lo[9], g_hi[9] = (lam_min * lam_min) * small_lo - 1.0, "
           "(lam_min * lam_min) * small_hi - 1.0", T_VALIDATE),
    Mutant("lambda-max-fast-pass-wrong-bound", VALIDATE,
           "ok &= (lam_max * lam_max) * small_lo - 1.0 >= eps",
           "ok &= (lam_min * lam_min) * small_lo - 1.0 >= eps", T_VALIDATE),
    Mutant("lambda-min-margin-wrong-bound", VALIDATE,
           "g_lo[8], g_hi[8] = 1.0 - (lam_min * lam_min) * big_hi, "
           "1.0 - (lam_min * lam_min) * big_lo",
           "g_lo[8], g_hi[8] = 1.0 - (lam_max * lam_max) * big_hi, "
           "1.0 - (lam_max * lam_max) * big_lo", T_VALIDATE),
    Mutant("serial-threshold-2x", CHECKS, "SERIAL_THRESHOLD = 0.01", "SERIAL_THRESHOLD = 0.02",
           T_VALIDATE),
    Mutant("parallel-threshold-2x", CHECKS, "PARALLEL_THRESHOLD = 0.01",
           "PARALLEL_THRESHOLD = 0.02", T_VALIDATE),
    Mutant("fast-pass-joint-upper-limit-dropped", VALIDATE,
           "ok &= (r_lo - lim[i, 0] >= eps) & (lim[i, 1] - r_hi >= eps)",
           "ok &= r_lo - lim[i, 0] >= eps", T_VALIDATE),
    # (dropping the fast pass's reach check is an equivalent mutant: its serial-singularity
    # check, 1 − β_min² − ν² ≥ 0, implies 1 − ν² ≥ 0)
    # -- service limits ---------------------------------------------------------------------
    Mutant("upload-limit-declared-ge", "service/middleware.py",
           "if declared is not None and declared > self.limit:",
           "if declared is not None and declared >= self.limit:", T_UPLOAD),
    Mutant("upload-limit-counted-ge", "service/middleware.py",
           "if received > self.limit:", "if received >= self.limit:", T_UPLOAD),
]


def files_of(root: Path, place: str) -> list[Path]:
    """The ``.py`` files of ``place`` under ``root``: the file itself (``x.py`` or ``x``
    given without suffix) and every file of a folder of that name."""
    base = root / place
    out = []
    for cand in dict.fromkeys((base, base.with_suffix(".py"))):
        if cand.is_file():
            out.append(cand)
    if base.is_dir():
        out.extend(sorted(base.rglob("*.py")))
    return out


def locate(root: Path, mutant: Mutant) -> tuple[Path | None, str]:
    """The one file holding the snippet, or ``None`` and why not."""
    hits = []
    for path in files_of(root, mutant.place):
        count = path.read_text().count(mutant.original)
        hits.extend([path] * count)
    if not hits:
        return None, f"snippet not found in {mutant.place}"
    if len(hits) > 1:
        return None, f"snippet found {len(hits)} times in {mutant.place}"
    return hits[0], ""


def copy_tree(dest: Path) -> Path:
    """Copy the repository's files (tracked and untracked, not ignored) to ``dest/repo``;
    ``dest/shared`` points at the real ``../shared`` (the corpus)."""
    names = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=REPO, check=True, capture_output=True,
    ).stdout.decode().split("\0")
    repo = dest / "repo"
    for name in filter(None, names):
        src = REPO / name
        if not src.is_file():
            continue  # deleted in the working tree
        target = repo / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, target)
    shared = (REPO / ".." / "shared").resolve()
    if shared.exists():
        (dest / "shared").symlink_to(shared)
    # the installed names of the two packages, pointing into the copy
    path_dir = repo / ".mutate-path"
    path_dir.mkdir()
    (path_dir / "pkmcheck").symlink_to(repo / "src" / "pkmcheck")
    (path_dir / "pkmcheck_service").symlink_to(repo / "service")
    return repo


def run_tests(repo: Path, tests: tuple[str, ...], timeout: float) -> tuple[str, str, float]:
    """Run ``tests`` in the copy: (``passed``/``failed``/``timeout``/``broken``, the first
    failing test or pytest's last line, seconds)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(repo / ".mutate-path"), str(repo)])
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    start = time.monotonic()
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
             "--no-header", "-o", "addopts=", *tests],
            cwd=repo, env=env, capture_output=True, text=True, timeout=timeout, check=False,
        )
    except subprocess.TimeoutExpired:
        return "timeout", f"no answer in {timeout:.0f} s", time.monotonic() - start
    seconds = time.monotonic() - start
    lines = proc.stdout.strip().splitlines()
    failed = [ln for ln in lines if ln.startswith(("FAILED ", "ERROR "))]
    last = failed[0] if failed else (lines[-1] if lines else proc.stderr.strip()[-200:])
    if proc.returncode == 0:
        return "passed", last, seconds
    if proc.returncode == 1:
        return "failed", last, seconds
    return "broken", f"pytest exit {proc.returncode}: {last}", seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-k", dest="select", default="",
                        help="only the mutants whose name or place has this")
    parser.add_argument("--list", action="store_true", help="list the mutants and stop")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per test run")
    parser.add_argument("--no-baseline", action="store_true",
                        help="do not first check that each test selection passes unmutated")
    args = parser.parse_args(argv)
    chosen = [m for m in MUTANTS if args.select in m.name or args.select in m.place]
    if args.list:
        for m in chosen:
            path, why = locate(REPO, m)
            where = path.relative_to(REPO) if path else f"ERROR: {why}"
            print(f"{m.name:40s} {where}  [{' '.join(m.tests)}]")
        return 0
    killed = survived = errors = 0
    with tempfile.TemporaryDirectory(prefix="pkmcheck-mutate-") as tmp:
        repo = copy_tree(Path(tmp))
        baseline: dict[tuple[str, ...], tuple[str, str]] = {}
        for m in chosen:
            path, why = locate(repo, m)
            verdict, detail, seconds = "error", why, 0.0
            if path is not None and not args.no_baseline and m.tests not in baseline:
                state, last, _ = run_tests(repo, m.tests, args.timeout)
                baseline[m.tests] = (state, last)
            base_state, base_last = baseline.get(m.tests, ("passed", ""))
            if path is not None and base_state != "passed":
                verdict, detail = "error", f"the tests fail unmutated: {base_last}"
            elif path is not None:
                text = path.read_text()
                path.write_text(text.replace(m.original, m.replacement, 1))
                try:
                    state, detail, seconds = run_tests(repo, m.tests, args.timeout)
                finally:
                    path.write_text(text)
                verdict = {"failed": "killed", "timeout": "killed", "passed": "survived"}.get(
                    state, "error")
                if state == "timeout":
                    detail = f"(timeout) {detail}"
            killed += verdict == "killed"
            survived += verdict == "survived"
            errors += verdict == "error"
            detail = re.sub(r"\s+", " ", detail)[:110]
            print(f"{verdict:8s} {m.name:38s} {seconds:6.1f} s  {detail}", flush=True)
    decided = killed + survived
    rate = 100.0 * killed / decided if decided else 0.0
    print(f"\nkill rate {killed}/{decided} = {rate:.0f} % ({survived} survived, "
          f"{errors} errors, {len(chosen)} mutants)")
    return 0 if survived == 0 and errors == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())

"""Start-up of the command line: ``pkmcheck --help`` and each command's imports.

Runs ``pkmcheck --help`` (the console script next to this Python, else
``python -m pkmcheck.cli``) ``--repeat`` times in fresh processes and prints the median
wall time beside that of a bare ``python -c pass``, then how many modules building the parser
loads (every command pays it before it imports what it uses).

    python benchmarks/bench_startup.py [--repeat K]

The target is ``pkmcheck --help`` ≤ 120 ms.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from fresh import user_env


def _median_ms(argv: list[str], repeat: int) -> float:
    times = []
    env = user_env()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=env)  # writes bytecode
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=env)
        times.append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=21)
    args = ap.parse_args()
    script = Path(sys.executable).with_name("pkmcheck")
    help_argv = [str(script), "--help"] if script.exists() else [
        sys.executable, "-m", "pkmcheck.cli", "--help"]
    if not script.exists() and shutil.which("pkmcheck"):
        help_argv = ["pkmcheck", "--help"]
    bare = _median_ms([sys.executable, "-c", "pass"], args.repeat)
    helped = _median_ms(help_argv, args.repeat)
    print(f"python -c pass: {bare:.0f} ms   pkmcheck --help: {helped:.0f} ms  (target 120 ms)")
    code = (
        "import sys\nfrom pkmcheck.cli.main import build_parser\nbuild_parser().format_help()\n"
        "print(len(sys.modules), sorted({'numpy', 'pydantic', 'scipy', 'matplotlib'}"
        " & set(sys.modules)))"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    count, heavy = run.stdout.strip().split(" ", 1)
    print(f"  the parser loads {count} modules; of numpy, pydantic, scipy, matplotlib: {heavy}")

if __name__ == "__main__":
    main()

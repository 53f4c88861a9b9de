"""Peak memory of a long program's validation, in chunks and whole.

For each length (default 2,500,000 and 20,000,000 lines) a zig-zag program of short G1
lines inside the isotropic machine's table is written to the system's temporary folder
(``--keep`` leaves it there), then validated in fresh processes, each measured by
``wait4`` (peak RSS, wall time):

- ``cli chunked``: ``pkmcheck validate --format json`` as installed (chunks of
  ``--chunk``, default 1,048,576 motions);
- ``worker chunked``: what a service worker runs for ``POST /v1/validate``
  (``check_program`` in chunks of 250,000 motions, ``PKMCHECK_CHUNK_MOTIONS``'s default,
  one validation thread);
- with ``--whole``, the same two with one chunk for the whole program (the validation
  before chunks); their reports are compared with the chunked ones byte for byte;
- with ``--ini FILE``, every run times the program as well (``--ini``, the ``ini`` of
  ``POST /v1/validate``): the planner model and the certified joint peaks, in windows of
  65,536 motions beside the chunks (``pkmcheck.planner.chunks``).

    python benchmarks/bench_memory.py [--lines 2500000,20000000] [--whole] [--keep]
                                      [--ini FILE]

A whole 20,000,000-line program needs about 8 GB: ``--whole`` with it only on a machine
that has them.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: the service worker's validation of FILE (its defaults: chunks of 250,000 motions,
#: the report's bound of 50,000,000, one thread), its report to OUT
WORKER = """
import sys
from pkmcheck.pipeline import check_program
chunk = int(sys.argv[3]) or None
ini = open(sys.argv[4]).read() if len(sys.argv) > 4 else None
report = check_program(open(sys.argv[1], "rb").read(), "isotropic", name="program",
                       partial=True, chunk=chunk, max_motions=50_000_000, workers=1,
                       ini=ini).report
open(sys.argv[2], "w").write(report.to_json())
"""


def write_program(path: Path, lines: int) -> None:
    """``lines`` lines: a preamble, G1 lines zig-zagging across 120 mm while Y climbs
    0.01 mm a line over 120 mm and back (a period of 24,000 lines, written at once), M2."""
    period = "".join(
        f"G1 X{60.0 if i % 2 else -60.0:.1f} Y{-60.0 + (i % 12000) * 0.01:.2f}\n"
        for i in range(24000)
    )
    body = lines - 4
    with path.open("w") as out:
        out.write("G21 G90 G17\nG0 X0 Y0 Z5\nG1 Z-1 F3000\n")
        for _ in range(body // 24000):
            out.write(period)
        out.write(period[: _prefix(period, body % 24000)])
        out.write("M2\n")


def _prefix(text: str, lines: int) -> int:
    """The length of the first ``lines`` lines of ``text``."""
    at = 0
    for _ in range(lines):
        at = text.index("\n", at) + 1
    return at


def measured(cmd: list[str], out: Path | None = None) -> tuple[float, float]:
    """Wall time (s) and peak RSS (MiB) of ``cmd`` in a fresh process (its standard
    output to ``out``)."""
    start = time.perf_counter()
    with open(out if out is not None else os.devnull, "wb") as sink:
        proc = subprocess.Popen(cmd, stdout=sink)
        _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) not in (0, 1):
        raise SystemExit(f"{cmd[:4]} failed: status {status}")
    return wall, usage.ru_maxrss / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", default="2500000,20000000")
    ap.add_argument("--chunk", type=int, default=1_048_576, help="the CLI's chunk")
    ap.add_argument("--whole", action="store_true", help="also validate in one piece")
    ap.add_argument("--keep", action="store_true", help="keep the programs written")
    ap.add_argument("--ini", help="a LinuxCNC INI: time the program too")
    args = ap.parse_args()
    tmp = Path(tempfile.gettempdir())
    print(f"{'lines':>12} {'run':<16} {'wall s':>8} {'peak MiB':>9} {'B/line':>7}  same report")
    for lines in (int(v) for v in args.lines.split(",")):
        path = tmp / f"pkmcheck-bench-memory-{lines}.ngc"
        if not path.exists():
            write_program(path, lines)
        runs = [("cli chunked", args.chunk, "cli"), ("worker chunked", 250_000, "worker")]
        if args.whole:
            runs += [("cli whole", 10**12, "cli"), ("worker whole", 0, "worker")]
        reports: dict[str, bytes] = {}
        try:
            for label, chunk, kind in runs:
                out = tmp / f"pkmcheck-bench-memory-{lines}-{kind}-{chunk}.json"
                if kind == "cli":
                    cmd = [sys.executable, "-m", "pkmcheck.cli", "validate", "--format", "json",
                           "--jobs", "1", "--chunk", str(chunk), str(path)]
                    wall, peak = measured(cmd + (["--ini", args.ini] if args.ini else []), out)
                else:
                    wall, peak = measured([sys.executable, "-c", WORKER, str(path), str(out),
                                           str(chunk), *([args.ini] if args.ini else [])])
                text = out.read_bytes()
                out.unlink()
                same = ""
                if kind in reports:
                    same = "yes" if reports[kind] == text else "NO"
                else:
                    reports[kind] = text
                print(f"{lines:>12,} {label:<16} {wall:>8.2f} {peak:>9.0f} "
                      f"{peak * 2**20 / lines:>7.0f}  {same}", flush=True)
        finally:
            if not args.keep:
                path.unlink()


if __name__ == "__main__":
    main()

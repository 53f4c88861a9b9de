"""The speed targets in one run: start-up, a small program in process and over HTTP, the
1,000,000-line program end to end beside LinuxCNC's ``rs274``, and its peak memory.

Each row is measured here as its own benchmark measures it (``bench_startup.py``,
``bench_validate.py``, ``bench_service.py``, ``bench_motions.py`` print more detail) and
printed with its target and whether it is met:

- ``pkmcheck --help``: median of 11 fresh processes (≤ 120 ms);
- ``validate`` of ``samples/pocket-mm.ngc`` in process: median of 50 ``validate_program``
  calls, the machine resolved once (≤ 5 ms);
- ``POST /v1/validate`` of it, one client: p50 over 5 s back to back, ``pkmcheck serve``
  with 2 worker processes (≤ 10 ms);
- 8 clients on it: validations/s over 5 s (≥ 150/s);
- ``pkmcheck validate --format json`` of the 1M-line program: fresh process, wall time,
  beside ``rs274`` interpreting the same file (≥ 4 × rs274); ``rs274``, this and the next
  row run in turn three times, and the medians are compared;
- ``pkmcheck motions --summary`` of it: the same (≥ 6 × rs274);
- peak memory of that validation: the validating process's peak RSS per source line
  (≤ 300 bytes), the largest of the runs.

    python benchmarks/bench_speed.py [--lines N] [--no-service] [--repeat K]

On a machine shared with other work the wall-clock rows vary; the CPU time of the large
validation is printed beside it, and the last column is the share of CPU time the
hypervisor gave to other guests during each row (``/proc/stat``'s steal; the two HTTP
rows share one reading, as do the three rows of the large program): with 40 % stolen,
the two cores deliver about 1.2 cores' worth. With ``rs274`` installed and the default
``--lines``, a last line compares rs274's time with its time on the machine the targets
were set on. The HTTP rows' load generator is the
light one of ``bench_service.py`` (asyncio streams; httpx would spend about 1 ms of
the same cores a request).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import socket
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_interpreter import generate
from bench_language import rs274_seconds
from bench_service import cpu_ticks, raw_phase, start_server, steal_share
from bench_validate import pocket_ms
from fresh import fresh_process

REPO = Path(__file__).resolve().parents[1]
SAMPLES = REPO / "samples"
CLI = [sys.executable, "-m", "pkmcheck.cli"]
#: rs274's time on the 1,000,000-line program on the 2-core machine where the targets
#: were set (and pkmcheck's times before this work were measured), s.
REFERENCE_RS274_S = 3.68


def help_ms() -> float:
    times = [fresh_process([*CLI, "--help"])[0] for _ in range(11)]
    return 1e3 * statistics.median(times)


def service_rows() -> tuple[float, float]:
    """One client's p50 (ms) and eight clients' validations/s."""
    body = json.dumps(
        {
            "program": (SAMPLES / "pocket-mm.ngc").read_text(),
            "tools": (SAMPLES / "tools.tbl").read_text(),
        }
    ).encode()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = start_server(port, 2, None)
    url = f"http://127.0.0.1:{port}"
    try:
        asyncio.run(raw_phase(url, body, 2, 2.0))  # warm both workers
        one = asyncio.run(raw_phase(url, body, 1, 5.0))
        eight = asyncio.run(raw_phase(url, body, 8, 5.0))
    finally:
        server.terminate()
        server.wait(timeout=30)
    return 1e3 * one["p50"], eight["rps"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lines", type=int, default=1_000_000)
    ap.add_argument("--no-service", action="store_true", help="skip the two HTTP rows")
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of rs274 and of each command, in turn (medians; default 3)")
    args = ap.parse_args()
    rows: list[tuple[str, str, str, bool, str]] = []

    last = [cpu_ticks()]

    def lap() -> str:
        """The steal since the previous lap."""
        now = cpu_ticks()
        share = steal_share(last[0], now)
        last[0] = now
        return share

    ms = help_ms()
    rows.append(("pkmcheck --help", f"{ms:.0f} ms", "≤ 120 ms", ms <= 120, lap()))
    ms = pocket_ms()[0]
    rows.append(("validate pocket-mm.ngc in process", f"{ms:.2f} ms", "≤ 5 ms", ms <= 5, lap()))
    if not args.no_service:
        p50, rps = service_rows()
        steal = lap()
        rows.append(("POST /v1/validate, 1 client, p50", f"{p50:.1f} ms", "≤ 10 ms", p50 <= 10,
                     steal))
        rows.append(("8 clients", f"{rps:.0f} validations/s", "≥ 150/s", rps >= 150, steal))

    data = generate(args.lines)
    nlines = data.count(b"\n")
    # rs274 and both commands in turn, three times: the ratios compare medians taken
    # over the same stretch of time (on a shared machine the speed drifts by tens of
    # per cent within a minute)
    refs: list[float] = []
    validations: list[tuple[float, float, int]] = []
    summaries: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.ngc"
        path.write_bytes(data)
        for _ in range(args.repeat):
            timed = rs274_seconds(data)
            if timed is not None:
                refs.append(timed[0])
            validations.append(fresh_process([*CLI, "validate", str(path), "--format", "json"]))
            summaries.append(fresh_process([*CLI, "motions", str(path), "--summary"])[0])
    steal = lap()
    ref = statistics.median(refs) if refs else None
    wall = statistics.median(v[0] for v in validations)
    cpu = statistics.median(v[1] for v in validations)
    peak = max(v[2] for v in validations)
    summary = statistics.median(summaries)
    for what, took, factor in (
        (f"validate --format json, {nlines:,} lines", wall, 4.0),
        ("motions --summary of it", summary, 6.0),
    ):
        if ref is None:
            rows.append((what, f"{took:.2f} s (no rs274)", f"≥ {factor:g}× rs274", False, steal))
        else:
            rows.append(
                (
                    what,
                    f"{took:.2f} s = {ref / took:.1f}× rs274 ({ref:.2f} s)",
                    f"≥ {factor:g}× rs274",
                    ref / took >= factor,
                    steal,
                )
            )
    per_line = peak / nlines
    rows.append(
        (
            "peak memory of that validation",
            f"{peak / 2**20:.0f} MiB = {per_line:.0f} B/line (CPU {cpu:.2f} s)",
            "≤ 300 B/line",
            per_line <= 300,
            steal,
        )
    )
    width = [max(len(r[i]) for r in rows) for i in range(3)]
    print(f"{'':<{width[0]}}  {'':<{width[1]}}  {'target':<{width[2]}}  {'':<7}  steal")
    for what, now, target, met, stolen in rows:
        print(
            f"{what:<{width[0]}}  {now:<{width[1]}}  {target:<{width[2]}}  "
            f"{'met' if met else 'NOT met':<7}  {stolen}"
        )
    if ref is not None and args.lines == 1_000_000:
        # the absolute targets (ms, requests/s) were set on a machine where rs274 took
        # REFERENCE_RS274_S on this program: its time here says how fast this one is
        print(
            f"rs274 took {ref:.2f} s here, {REFERENCE_RS274_S:.2f} s on the machine the "
            f"targets were set on: this machine runs at {REFERENCE_RS274_S / ref:.0%} of "
            "its speed"
        )
    from pkmcheck.gcode import words

    print(
        "word scan: "
        + ("compiled (pkmcheck.gcode._wordscan)" if words._compiled is not None else
           "numpy passes (the compiled scan was not built: no C compiler at install)")
    )


if __name__ == "__main__":
    main()

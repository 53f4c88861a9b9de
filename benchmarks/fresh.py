"""Commands timed in fresh processes as a user's machine runs them.

An installed package runs from its compiled bytecode (pip writes it at install time; a
checkout writes ``__pycache__`` on first import). Where the environment forbids writing
bytecode (``PYTHONDONTWRITEBYTECODE``, set in some containers and sandboxes), every
fresh process would compile pkmcheck's sources again, about 0.1 s that no installed copy
pays: :func:`user_env` lifts it for the benchmarks' children and :func:`fresh_process`
runs the command once untimed so that the bytecode exists.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

#: Runs its arguments as a command and prints its exit status, wall and CPU seconds and
#: peak RSS: the RSS of the command's own process, not of the benchmark's other children
#: (``ru_maxrss`` of a direct child also counts the forking parent's pages).
_WRAPPER = """
import json, resource, subprocess, sys, time
t = time.perf_counter()
p = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
wall = time.perf_counter() - t
r = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps([p.returncode, wall, r.ru_utime + r.ru_stime, r.ru_maxrss * 1024,
                  p.stderr.decode(errors="replace")[:500]]))
"""

_warmed: set[tuple[str, ...]] = set()


def user_env() -> dict[str, str]:
    """This process's environment, bytecode caching allowed."""
    return {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def fresh_process(cmd: list[str]) -> tuple[float, float, int]:
    """Wall and CPU seconds and peak RSS (bytes) of ``cmd`` run once in a new process
    (exit status 0 or 1 expected; the first call for a command also runs it untimed)."""
    key = tuple(cmd[:4])
    runs = 1 if key in _warmed else 2
    _warmed.add(key)
    for _ in range(runs):
        out = subprocess.run(
            [sys.executable, "-c", _WRAPPER, *cmd],
            capture_output=True,
            text=True,
            check=True,
            env=user_env(),
        )
    code, wall, cpu, peak, err = json.loads(out.stdout)
    if code not in (0, 1):
        sys.exit(f"{' '.join(cmd[:5])} failed: {err}")
    return float(wall), float(cpu), int(peak)

"""Task functions that kill their worker, for the batch tests (imported by the workers).

``crash-always`` in a program's name: the task ends its worker process every time it
runs; ``crash-once``: the first time only. Each death is a line of ``PROGRAM.deaths``
beside the program (the workers share this host's disk).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from pkmcheck.batch.task import PairResult, check_pair
from pkmcheck.kinematics.machine import MachineDescription


def crashing_check(source: bytes, program: str, machine: MachineDescription | str,
                   offset: Sequence[float] | None) -> PairResult:
    """:func:`~pkmcheck.batch.task.check_pair`, but the worker dies as the name says."""
    name = Path(program).name
    if "crash-always" in name or (
        "crash-once" in name and not Path(program + ".deaths").exists()
    ):
        # one line a death, beside the program: the test counts them
        with open(program + ".deaths", "a", encoding="utf-8") as log:
            log.write(f"{os.getpid()}\n")
        os._exit(70)
    return check_pair(source, program, machine, offset)

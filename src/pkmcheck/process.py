"""What a pkmcheck process (the CLI, a service worker, a batch worker) sets for itself,
and what the library sets on the threads it starts.

The library's functions never change the process they run in; its entry points call
:func:`prefer_small_pages` once, before the first check.

- :func:`prefer_small_pages`: numpy's advice to back large arrays with transparent huge
  pages turned off.
- :func:`yield_to_other_threads`: a thread of the library's own, whose work is not what
  the check waits for last, scheduled after the others.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable
from typing import cast

__all__ = ["BACKGROUND_NICE", "HUGEPAGE_VARIABLE", "prefer_small_pages",
           "yield_to_other_threads"]

#: numpy's own switch for its huge-page advice, read when numpy is imported
#: (``numpy/__init__.py``, ``hugepage_setup``): a user who sets it is obeyed.
HUGEPAGE_VARIABLE = "NUMPY_MADVISE_HUGEPAGE"


def prefer_small_pages() -> bool:
    """Turn off numpy's ``madvise(MADV_HUGEPAGE)`` on its large arrays for this process,
    unless :data:`HUGEPAGE_VARIABLE` is set (then its value stands).

    numpy advises the kernel to back every array of 4 MiB or more with transparent huge
    pages. Where the kernel's ``transparent_hugepage/defrag`` is ``madvise`` (the
    kernel's default, and Debian's), a fault in such an array compacts memory on the spot
    until a 2 MiB page is free, and a check of a long program allocates and frees
    hundreds of MiB of them. On the 10⁶-line benchmark program, on a two-core virtual
    machine, the timed check took 1.03 s of wall time and 4.16 s of system time over 5+5
    checks with the advice, and 0.74 s and 1.04 s without it (the untimed check 0.38 s
    and 0.30 s); the arrays and every result are the same.

    Returns
    -------
    bool
        Whether the advice is now off (``False``: the variable asks for it, or this numpy
        has no switch).
    """
    if os.environ.get(HUGEPAGE_VARIABLE) is not None:
        return os.environ[HUGEPAGE_VARIABLE].strip() == "0"
    import importlib

    try:  # numpy 2: numpy._core; numpy 1.26: numpy.core (its private switch, both)
        multiarray = importlib.import_module("numpy._core.multiarray")
    except ImportError:  # pragma: no cover - numpy 1.26
        multiarray = importlib.import_module("numpy.core.multiarray")
    setter = getattr(multiarray, "_set_madvise_hugepage", None)
    if setter is None:  # pragma: no cover - a numpy without the switch
        return False
    cast(Callable[[bool], bool], setter)(False)
    return True


#: How much lower than the process's threads a background thread is scheduled: a nice
#: value added to its own (Linux's scheduler gives a thread of nice +10 about a tenth of
#: the CPU time of one of nice 0 when both wait for one core).
BACKGROUND_NICE = 10


def yield_to_other_threads() -> bool:
    """Schedule the calling thread after the process's others (Linux: its own nice value
    raised by :data:`BACKGROUND_NICE`; the threads it then starts inherit it).

    Call it first thing on a thread the library started for work that is not what its
    caller waits for last: a timed check runs the validation, the planner and the
    certified peaks on three threads, and on two cores the planner, which ends last,
    lost a third of its core to the other two. It only ever lowers the priority (which
    needs no privilege), and the thread ends with its work.

    Returns
    -------
    bool
        Whether the priority was lowered (``False`` off Linux, where a thread has no
        nice value of its own, or where the system refuses).
    """
    if not sys.platform.startswith("linux"):
        return False
    tid = threading.get_native_id()
    try:
        os.setpriority(os.PRIO_PROCESS, tid,
                       min(os.getpriority(os.PRIO_PROCESS, tid) + BACKGROUND_NICE, 19))
    except OSError:  # a sandbox without the call: the thread keeps its priority
        return False
    return True

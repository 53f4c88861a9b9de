"""The trajectory tolerance a request may ask for, and its check.

Below the pipeline and the validation alike (both check a request's tolerance), so that
neither imports the other for it.
"""

from __future__ import annotations

import math

from pkmcheck.errors import OptionError

__all__ = ["DEFAULT_TOLERANCE_MM", "MAX_TOLERANCE_MM", "MIN_TOLERANCE_MM", "check_tolerance"]

#: Trajectory tolerance when a request sets none, mm (1 µm).
DEFAULT_TOLERANCE_MM = 0.001
#: Smallest accepted trajectory tolerance, mm (0.1 µm, below any machine's resolution): the
#: number of trajectory points grows as ``1 / sqrt(tolerance)`` and memory with it, so a
#: tolerance of 1e-9 mm in a 1 kB request must not become gigabytes.
MIN_TOLERANCE_MM = 1e-4
#: Largest accepted trajectory tolerance, mm: beyond a metre the joint trajectory would be
#: the end points alone, which is not what anyone asking for a tolerance means.
MAX_TOLERANCE_MM = 1e3


def check_tolerance(
    value: float | str, option: str = "tolerance", *, floor: float = MIN_TOLERANCE_MM
) -> float:
    """The trajectory tolerance of a request, checked: ``floor ≤ value < 1000`` mm, > 0.

    Parameters
    ----------
    value
        The tolerance in mm, or its text (a form field).
    option
        How the request named it, for the error (``"tolerance"``, ``"--tolerance"``).
    floor
        Smallest accepted tolerance, mm (0: any positive value; default
        ``MIN_TOLERANCE_MM``).

    Raises
    ------
    OptionError
        Naming ``option`` when ``value`` is not a number in that range.
    """
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not (math.isfinite(number) and number > 0 and number >= floor and number < MAX_TOLERANCE_MM):
        expected = "a positive length in mm" if floor <= 0 else f"a length of at least {floor:g} mm"
        raise OptionError(option, f"expected {expected}, got {value!r}")
    return number

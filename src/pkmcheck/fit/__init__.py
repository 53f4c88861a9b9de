"""Placement: the G54 work offset (and optionally rotation) at which a program runs.

Rooms: :mod:`~pkmcheck.fit.place` (the search from a program to its report),
:mod:`~pkmcheck.fit.grid` (margins of machine points on the mechanism, rasters,
erosion), :mod:`~pkmcheck.fit.search` (the raster search and its refinement),
:mod:`~pkmcheck.fit.region` (the valid region's polygon) and :mod:`~pkmcheck.fit.reason`
(why a program fits nowhere).
"""

from __future__ import annotations

# the package's names are the placement search's own (``place.__all__``)
from pkmcheck.fit.place import *  # noqa: F403
from pkmcheck.fit.place import __all__ as __all__

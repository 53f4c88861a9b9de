"""The compiled passes of the G64 chain (``_chain.c``), one handle read at call time by
the planner's modules (:mod:`pkmcheck.planner.chain`, :mod:`pkmcheck.planner.limits`).

The tests set :data:`compiled_chain` to ``None`` to run numpy's functions alone, which
give the same bits.
"""

from __future__ import annotations

from typing import Any

__all__ = ["compiled_chain"]


def _compiled() -> Any:
    """The chain's compiled passes (``_chain.c``), built at install time where a C
    compiler and Python's headers are; ``None`` elsewhere."""
    try:
        from pkmcheck.planner import _chain  # type: ignore[attr-defined]
    except ImportError:
        return None
    return _chain


#: The compiled junctions, look-ahead, trapezoids, pieces and straight limits of the
#: chain, or None.
compiled_chain: Any = _compiled()

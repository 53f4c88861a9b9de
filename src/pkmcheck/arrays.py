"""The array types of the numeric core (numpy arrays of one dtype, any shape).

Shapes and units are stated where the arrays are used (``(N, 3)`` machine points, mm...).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["BoolArray", "FloatArray", "Int8Array", "IntArray"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
Int8Array = npt.NDArray[np.int8]

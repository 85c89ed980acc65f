"""Elementary functions with the same bits on every CPU.

numpy's float64 ``log``, ``exp``, ``arctan`` and ``arctan2`` run numpy's own SIMD code where the
CPU has it (AVX-512) and the C library's elsewhere; the two differ in the last bit of some
results. A MuJoCo episode amplifies one such bit into a different trajectory, so the same seed
would give different episodes on different machines. These ufuncs evaluate the C library's
functions (``math.log`` … as numba compiles them, element by element) on every CPU, and accept
numpy's arguments (broadcasting, ``out=``): each is the plain numpy ufunc that numba compiles
(``DUFunc.ufunc``, no Python wrapper around the call), with its one float64 loop. numpy's ``sin``,
``cos``, ``sqrt`` and ``hypot`` already equal the C library's on every CPU
(``tests/test_planner_kernels.py``).

Only the simulation's and the planners' hot paths need them; plotting and reports keep numpy's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import vectorize

__all__ = ["arctan2", "exp", "log"]


@vectorize(["float64(float64)"], cache=True)
def _log(x: float) -> float:  # pragma: no cover - compiled
    """Natural logarithm, ``ln x`` (``-inf`` at 0, NaN below: compiled, ``math.log`` follows C)."""
    return math.log(x)


@vectorize(["float64(float64)"], cache=True)
def _exp(x: float) -> float:  # pragma: no cover - compiled
    """``e^x``."""
    return math.exp(x)


@vectorize(["float64(float64, float64)"], cache=True)
def _arctan2(y: float, x: float) -> float:  # pragma: no cover - compiled
    """The angle of (x, y) in (−π, π] (rad), as ``math.atan2(y, x)``."""
    return math.atan2(y, x)


#: ``ln x``, the C library's, element by element (a numpy ufunc).
log: np.ufunc = _log.ufunc
#: ``e^x``, the C library's, element by element (a numpy ufunc).
exp: np.ufunc = _exp.ufunc
#: ``atan2(y, x)``, the C library's, element by element (a numpy ufunc).
arctan2: np.ufunc = _arctan2.ufunc

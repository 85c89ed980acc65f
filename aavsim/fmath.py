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
from typing import Any

import numpy as np

__all__ = ["arctan2", "exp", "log"]

#: The ufuncs once built (numba compiles or loads them on first use: ``aavsim --help`` and
#: ``aavsim planners`` never import numba).
_UFUNCS: dict[str, np.ufunc] = {}


def _build() -> None:
    from numba import vectorize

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

    _UFUNCS.update(log=_log.ufunc, exp=_exp.ufunc, arctan2=_arctan2.ufunc)
    globals().update(_UFUNCS)  # later look-ups are plain module attributes


def __getattr__(name: str) -> Any:
    """``log`` (``ln x``), ``exp`` (``e^x``) and ``arctan2`` (``atan2(y, x)``): the C library's,
    element by element, as numpy ufuncs (built on first access)."""
    if name in __all__:
        if not _UFUNCS:
            _build()
        return _UFUNCS[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


log: np.ufunc
exp: np.ufunc
arctan2: np.ufunc

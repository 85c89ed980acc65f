"""Random distance tables for greedy's coordinate descent, shared by the tests that check it."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np


def descent_cases(trials: int, max_n: int, max_g: int, max_m: int
                  ) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``trials`` tables (D (N, G, M) distances, tie keys (N, G), start indices (N,)) with N < max_n
    vehicles, G < max_g controls, M < max_m targets; every third one with exact ties (as for the
    braking controls of a stopped vehicle). Seeded: the same tables every run."""
    rng = np.random.default_rng(5)
    for trial in range(trials):
        n, g, m = int(rng.integers(1, max_n)), int(rng.integers(2, max_g)), int(rng.integers(1, max_m))
        D = rng.uniform(0.0, 50.0, (n, g, m))
        if trial % 3 == 0:
            D = np.round(D / 10.0) * 10.0
        yield D, rng.uniform(0.0, 1.0, (n, g)), rng.integers(0, g, n)

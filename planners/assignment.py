"""The joint assignment g of vehicles to remaining targets, chosen on a pair-cost table.

For a fixed assignment the NBO objective (18) is a sum of independent per-vehicle terms, so

    min_{g,u} J = min_g Σ_i c[i, g(i)],   c[i, j] = min_u J_i(j, u),

and g is chosen exactly on the pair table c. When N ≤ M every vehicle gets a distinct target
(``linear_sum_assignment``). When N > M the covering variant: every remaining target gets a
distinct vehicle and the other N − M (spare) vehicles take their cheapest target, solved exactly
as one square assignment on the table augmented with N − M "free" columns of cost
``min_j c[i, j]``. Small tables are enumerated.
"""

from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from aavsim.errors import PlannerError
from planners import objectives

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


#: Enumerate the feasible assignments when there are at most this many candidate maps (M^N).
_ENUMERATE_MAX = 4096


@lru_cache(maxsize=32)
def feasible_assignments(n: int, m: int) -> IntArray:
    """All feasible assignments (K, N) for N vehicles and M targets (see :func:`choose_assignment`).

    N ≤ M: injective maps (distinct targets); N > M: surjective maps (every target covered).
    """
    maps = np.array(list(itertools.product(range(m), repeat=n)), dtype=np.int64).reshape(-1, n)
    if n <= m:
        ok = np.array([len(set(r)) == n for r in maps.tolist()], dtype=bool)
    else:
        ok = np.array([len(set(r)) == m for r in maps.tolist()], dtype=bool)
    out: IntArray = maps[ok]
    out.setflags(write=False)
    return out


def _small(n: int, m: int) -> bool:
    return m > 0 and m**n <= _ENUMERATE_MAX


#: How vehicles beyond one per remaining target are used (see :func:`choose_assignment`).
SPARE_RULES = ("cheapest", "hardest")


def choose_assignment(costs: FloatArray, spare: str = "cheapest") -> IntArray:
    """The assignment g minimising Σ_i costs[i, g(i)] (see the module docstring).

    N ≤ M: distinct targets per vehicle. N > M: every target covered by a distinct vehicle, and
    the N − M spare vehicles placed by ``spare``:

    - ``"cheapest"``: each spare on its cheapest target (the exact minimum of the sum, eq 18);
    - ``"hardest"``: the covering vehicles as for ``"cheapest"``, then the spares doubled up on
      the hardest victims: the targets are taken in decreasing order of their covering vehicle's
      cost (the victim the plan expects to reach last first), cyclically, and each takes the
      remaining spare with the lowest cost to it. A second vehicle on the victim that is
      reached last shortens the average rescue time most when one vehicle's plan fails.

    Small tables are enumerated; larger ones are solved with ``linear_sum_assignment``
    (augmented with free columns when N > M).
    """
    n, m = costs.shape
    if m == 0:
        raise PlannerError("no remaining targets to assign")
    if n > m and spare == "hardest":
        return _hardest(costs, _covering(costs))
    if _small(n, m):
        maps = feasible_assignments(n, m)
        if objectives.COMPILED:
            kern = objectives.kernels()
            return maps[kern.first_argmin(kern.table_totals(np.ascontiguousarray(costs, dtype=float), maps))].copy()
        totals = costs[np.arange(n), maps].sum(axis=1)
        return maps[int(np.argmin(totals))].copy()
    if n <= m:
        from scipy.optimize import linear_sum_assignment  # scipy loads only when a table is large

        rows, cols = linear_sum_assignment(costs)
        g = np.empty(n, dtype=np.int64)
        g[rows] = cols
        return g
    g = _covering(costs)
    spare_rows = g < 0
    g[spare_rows] = np.argmin(costs[spare_rows], axis=1)
    return g


def _covering(costs: FloatArray) -> IntArray:
    """N > M: the exact covering assignment with spares free (−1 for the spare vehicles)."""
    n, m = costs.shape
    free = np.repeat(costs.min(axis=1, keepdims=True), n - m, axis=1)
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(np.concatenate([costs, free], axis=1))
    g = np.empty(n, dtype=np.int64)
    g[rows] = cols
    g[g >= m] = -1
    return g


def _hardest(costs: FloatArray, g: IntArray) -> IntArray:
    """Place the spare vehicles (g = −1) on the hardest victims, see :func:`choose_assignment`."""
    m = costs.shape[1]
    cover = np.empty(m, dtype=np.int64)
    cover[g[g >= 0]] = np.flatnonzero(g >= 0)
    order = np.argsort(-costs[cover, np.arange(m)], kind="stable")
    spares = list(np.flatnonzero(g < 0))
    k = 0
    while spares:
        j = int(order[k % m])
        best = min(spares, key=lambda i: (costs[i, j], i))
        g[best] = j
        spares.remove(best)
        k += 1
    return g


def assignment_regret(costs: FloatArray) -> FloatArray:
    """For each pair (i, j): the optimal table cost with g(i) = j forced, minus the optimum.

    A pair whose regret exceeds what its cost could still improve cannot enter the optimal
    assignment; NBO spends its samples on the others.
    """
    n, m = costs.shape
    if _small(n, m):
        maps = feasible_assignments(n, m)
        if objectives.COMPILED:
            regret: FloatArray = objectives.kernels().regret_small(np.ascontiguousarray(costs, dtype=float), maps)
            return regret
        totals = costs[np.arange(n), maps].sum(axis=1)  # (K,)
        forced = np.full((n, m), np.inf)
        for i in range(n):
            np.minimum.at(forced[i], maps[:, i], totals)
        out: FloatArray = forced - totals.min()
        return out
    best = costs[np.arange(n), choose_assignment(costs)].sum()
    big = costs.max() * (n + 1) + 1.0
    out = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            trial = costs.copy()
            trial[i] = big
            trial[i, j] = costs[i, j]
            out[i, j] = trial[np.arange(n), choose_assignment(trial)].sum() - best
    return out

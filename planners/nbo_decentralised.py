"""``nbo-decentralised``: every vehicle solves its own part of NBO (the paper's future work).

Each vehicle i optimises only its own row of the pair table, ``c[i, j] = min_u J_i(j, u)`` for
every remaining target j (the same continuous optimiser and objective as :mod:`planners.nbo`),
and picks its own target given what the *other* vehicles announced at the previous step
(their target and pair cost), never their current computation:

    j*(i) = argmin_j  c[i, j] + B · 1{some k ≠ i announced j with cost < c[i, j]}

with B larger than any pair cost: a vehicle takes the cheapest target that no other vehicle
claimed more cheaply; when every target is claimed more cheaply (more vehicles than victims),
it takes its own cheapest. It then announces ``(j*(i), c[i, j*(i)])``. Two vehicles that pick the
same unclaimed target in one step see each other's claim at the next step, and the dearer one
moves on (a one-round auction per step). At the first step nothing is announced, so every
vehicle starts on its own cheapest target.

The vehicles' rows are computed one after another here (one process), and timed separately:
``Plan.info["vehicle_ms"]`` (wall) and ``["vehicle_cpu_ms"]`` (CPU) are each vehicle's own
planning time, what it would spend on board; the step's time on a real team is their maximum.
With the option ``stall_escape`` (off by default, as in ``nbo``) a vehicle whose chosen plan
stalls takes the escape of :meth:`planners.nbo.NBOPlanner.escape_stalls` (its own state and
target only, so it is decentralised too); that step is not in the vehicles' times.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from planners.base import Belief, Plan, register
from planners.nbo import FloatArray, IntArray, NBOConfig, NBOPlanner, PairTable, idle_plan, make_plan


def decentralised_choice(costs: FloatArray, announced: dict[int, tuple[int, float]],
                         ids: IntArray) -> IntArray:
    """Each vehicle's target given the others' announcements (see the module docstring).

    Args:
        costs: (N, M) pair costs, row i computed by vehicle i.
        announced: vehicle → (target id, pair cost) announced at the previous step.
        ids: (M,) target ids of the table's columns.

    Returns:
        (N,) column index chosen by each vehicle.
    """
    n, m = costs.shape
    big = float(np.abs(costs).max()) * 2.0 + 1.0
    col = {int(t): j for j, t in enumerate(ids)}
    g = np.empty(n, dtype=np.int64)
    for i in range(n):
        claim = np.full(m, np.inf)
        for k, (tid, cost) in announced.items():
            if k != i and tid in col:
                claim[col[tid]] = min(claim[col[tid]], cost)
        penal = costs[i] + big * (claim < costs[i])
        g[i] = int(np.argmin(penal))
    return g


class DecentralisedNBOPlanner(NBOPlanner):
    """Decentralised NBO; see the module docstring. Options are :class:`NBOConfig` fields."""

    name = "nbo-decentralised"
    config_class = NBOConfig

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        self._announced: dict[int, tuple[int, float]] = {}

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: forget the warm starts and the announcements."""
        super().reset(rng)
        self._announced = {}

    def plan(self, belief: Belief) -> Plan:
        """Every vehicle's own plan given the others' last announcements."""
        n, m, h = belief.n_vehicles, belief.n_targets, self.config.horizon
        if m == 0:
            return idle_plan(belief, h)
        costs = np.empty((n, m))
        useq = np.empty((n, m, h, 2))
        paths = np.empty((n, m, h + 1, 2))
        vehicle_ms, vehicle_cpu_ms = [], []
        tpaths = self.target_paths(belief)
        for i in range(n):
            t0, c0 = time.perf_counter(), time.process_time()
            row = np.array([i], dtype=np.int64)
            table = self.optimise_pairs(belief, row)
            costs[i], useq[i], paths[i], tpaths = table.costs[0], table.controls[0], table.vehicle_paths[0], \
                table.target_paths
            self.remember(belief, table.controls, row)
            vehicle_ms.append((time.perf_counter() - t0) * 1e3)
            vehicle_cpu_ms.append((time.process_time() - c0) * 1e3)
        g = decentralised_choice(costs, self._announced, belief.target_ids)
        rows = np.arange(n)
        self._announced = {i: (int(belief.target_ids[g[i]]), float(costs[i, g[i]])) for i in range(n)}
        esc = self.escape_stalls(belief, PairTable(costs, useq, tpaths, paths), g)
        if esc.stalled.size:
            useq[rows, g] = esc.controls
            self.remember(belief, useq[esc.stalled], esc.stalled)
        return make_plan(belief, esc.controls, g, tpaths, float(esc.costs.sum()),
                         {"pair_costs": costs, "vehicle_ms": vehicle_ms, "vehicle_cpu_ms": vehicle_cpu_ms,
                          "stalled": esc.stalled}, esc.paths)


register("nbo-decentralised")(DecentralisedNBOPlanner)

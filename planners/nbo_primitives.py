"""``nbo-primitives``: this project's fast NBO variant, eq (18) minimised over motion primitives.

The same objective, nominal belief, pair decomposition and assignment as :mod:`planners.nbo`,
but the controls are searched only over the first population of :class:`planners.nbo.NBOPlanner`
(constant, turn-then-straight and turn-then-brake primitives plus each pair's previous plan
shifted by one step), with no continuous refinement, with an assignment tie-break that keeps
last step's assignment (matched by target id) while its table cost is within
``assignment_tie_tol`` of the optimum, and with the stall escape on
(:meth:`planners.nbo.NBOPlanner.escape_stalls`): a vehicle whose best plan ends stopped without
closing on its victim takes the primitive that a pursuit cost-to-go ranks best instead, until a
pursuit reaches the victim within the horizon.

Why it exists. In water a vehicle turns at most ≈ 0.058 rad per step and the distance
cost-to-go (17) ignores heading and closing speed, so the continuous minimum of (18) is often a
badly oriented end state that the next (noisy) step undoes; full-rate turn-then-brake manoeuvres,
and not flipping between near-equal assignments whose vehicles then each have to turn, rescued
faster in this project's Monte Carlo (``benchmarks/planners.md`` gives the measured comparison
with ``nbo``). The stall escape exists because that argmin has an absorbing state: a vehicle
stopped in the water facing away from its victim, for which every turn first moves away, stays
stopped while the current carries both downstream (``benchmarks/planners.md``, "Stalls"). It is
therefore not the paper's method: the plan is the argmin of (18) over a fixed finite family, the
tie-break may depart from that argmin by up to the tolerance, and a stalled vehicle's plan is
not (18)'s argmin at all.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from aavsim.config import spec
from planners.base import Belief, Plan, register
from planners.nbo import FloatArray, IntArray, NBOConfig, NBOPlanner, idle_plan, make_plan


@dataclass(frozen=True)
class NBOPrimitivesConfig(NBOConfig):
    """:class:`planners.nbo.NBOConfig` with the primitive search as the default.

    Attributes:
        iterations: CEM iterations (default 0: primitives and warm start only).
        polish_iterations: polish steps (default 0).
        assignment_tie_tol: keep last step's assignment (by target id) while its table cost is
            within this of the optimum (objective units: indicator steps or metres); 0 turns the
            tie-break off.
        stall_escape: on by default here (off in ``nbo``): a vehicle whose plan stalls is
            given the pursuit-scored escape of :meth:`planners.nbo.NBOPlanner.escape_stalls`.
    """

    samples: int = spec(128, lo=1, hi=10_000, why_hi="rollout memory")
    iterations: int = spec(0, lo=0, hi=1000, why_hi="planning time")
    polish_iterations: int = spec(0, lo=0, hi=1000, why_hi="planning time")
    assignment_tie_tol: float = spec(0.5, lo=0.0)
    stall_escape: bool = True


class NBOPrimitivesPlanner(NBOPlanner):
    """Primitive-search NBO with assignment hysteresis and the stall escape; see the module docstring."""

    name = "nbo-primitives"
    config_class = NBOPrimitivesConfig
    config: NBOPrimitivesConfig

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        self._prev_assignment: IntArray | None = None

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: forget the warm start and the previous assignment."""
        super().reset(rng)
        self._prev_assignment = None

    @property
    def previous_assignment(self) -> IntArray | None:
        """Target ids of last step's assignment, per vehicle (None at the start of an episode)."""
        return self._prev_assignment

    def keep_previous(self, belief: Belief, costs: FloatArray, g: IntArray,
                      prev: IntArray | None) -> IntArray:
        """Tie-break: keep the assignment ``prev`` (target ids per vehicle) instead of the
        optimum ``g`` when it is still feasible and its table cost is within the tolerance."""
        tol = self.config.assignment_tie_tol
        if tol <= 0.0 or prev is None or prev.shape[0] != g.shape[0]:
            return g
        ids = belief.target_ids.tolist()
        if any(int(t) not in ids for t in prev):
            return g
        cand = np.array([ids.index(int(t)) for t in prev], dtype=np.int64)
        n, m = costs.shape
        if len(set(cand.tolist())) != min(n, m):
            return g
        rows = np.arange(n)
        if costs[rows, cand].sum() <= costs[rows, g].sum() + tol:
            return cand
        return g

    def plan(self, belief: Belief) -> Plan:
        """This step's plan (receding horizon: apply ``controls``, re-plan next step)."""
        n = belief.n_vehicles
        if belief.n_targets == 0:
            return idle_plan(belief, self.config.horizon)
        table = self.optimise_pairs(belief)
        costs = table.costs
        g = self.keep_previous(belief, costs, self.assign(belief, costs), self._prev_assignment)
        esc = self.escape_stalls(belief, table, g)
        table.controls[np.arange(n), g] = esc.controls
        self.remember(belief, table.controls)
        self._prev_assignment = belief.target_ids[g].astype(np.int64)
        return make_plan(belief, esc.controls, g, table.target_paths, float(esc.costs.sum()),
                         {"pair_costs": costs, "stalled": esc.stalled}, esc.paths)


register("nbo-primitives")(NBOPrimitivesPlanner)

"""Nominal belief-state optimisation (NBO), section 4.1 of the paper: eq (18) minimised over
continuous controls for every vehicle and over the assignment g.

Nominal belief. Targets evolve with zero noise, eq (16): ``ξ̂_{t+1} = F ξ̂_t`` (option
``target_motion="current"``: advected by the estimated river current instead); the river
reference depth keeps its estimate (zero-noise eq 4); the vehicles move by the kinematic model
(19)/(21) under that nominal river, giving the nominal positions ŝ_t.

Objective. For an assignment g (vehicle i → remaining target g(i)) and normalised controls
u^i_0 … u^i_{H−1} ∈ [−1, 1]² (scaled at each step to the box of the vehicle's medium, so every
plan is feasible), eq (18) is ``J(g, u) = Σ_i J_i(g(i), u^i)`` with the per-pair term of
:func:`planners.objectives.pair_objective` (indicator sum (15) + cost-to-go: eq (17)'s distance
by default, option ``ectg="intercept-time"``). H = 6 by default.

Exact decomposition. For fixed g, J is a sum of independent per-vehicle terms, so
``min_{g,u} J = min_g Σ_i c[i, g(i)]`` with ``c[i, j] = min_u J_i(j, u)``: the pair table c is
filled by optimising every vehicle–target pair on its own (all pairs at once, one numpy array),
and g is the exact minimiser on the table (:func:`planners.assignment.choose_assignment`).

Continuous optimiser per pair (the paper used fmincon; the indicator has zero gradient almost
everywhere, so a gradient solver alone stalls on its plateaus). Every candidate is scored with
the exact J_i, and the best-so-far is always kept, so each stage can only lower the objective:

1. a first population shared by all pairs: motion primitives (constant controls; turn-then-
   straight and turn-then-brake manoeuvres) and each pair's previous plan shifted by one step;
2. pruning: a pair whose forced-assignment regret on the table of step 1 exceeds
   ``prune_margin`` cannot realistically enter the optimal assignment and keeps its step-1 plan;
3. cross-entropy iterations (CEM) on the remaining pairs: Gaussian samples around the elite
   mean;
4. polish: projected-gradient steps on the smooth cost-to-go (forward differences, all 2H points
   in one rollout) with a line search whose step lengths are scored by the exact J_i.

There is no tie-break: the plan is the argmin of (18) over what was searched. Receding horizon:
only the first control of the chosen plan is applied; the next step re-plans.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim.config import spec
from aavsim.errors import ConfigError
from planners._options import build_config
from planners.assignment import SPARE_RULES, assignment_regret, choose_assignment
from planners.base import Belief, Plan, register
from planners.objectives import ECTG_CHOICES, pair_objective
from planners.rollout import TARGET_MOTIONS, nominal_targets, rollout, scale_controls

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class NBOConfig:
    """NBO settings (the randomness comes only from the generator given to ``reset``).

    Attributes:
        horizon: H, number of optimised controls (steps of T seconds).
        ectg: cost-to-go of (18): ``distance`` (eq 17, the paper's) or ``intercept-time``
            (closing time at the water speed cap + heading error ÷ turn rate, in steps).
        target_motion: victims' nominal motion: ``constant-velocity`` (eq 16, the paper's) or
            ``current`` (advected by the estimated river current).
        spare_vehicles: how vehicles beyond one per victim are placed (``cheapest``: the exact
            minimum of (18); ``hardest``: doubled up on the victims reached last), see
            :func:`planners.assignment.choose_assignment`.
        samples: Gaussian candidates per pair per CEM iteration.
        iterations: CEM iterations after the first (primitive + warm-start) population.
        elites: candidates per pair kept to refit the sampling distribution.
        init_std: initial standard deviation of the normalised controls.
        min_std: floor of the standard deviation.
        smoothing: weight of the new elite statistics in the CEM update (0..1].
        warm_start: reuse the previous plan shifted by one step.
        prune_margin: after the first population, a pair whose forced-assignment regret
            (:func:`planners.assignment.assignment_regret`) exceeds this (objective units) is
            not refined further.
        polish_iterations: projected-gradient + line-search steps after the CEM.
        brake_primitives: add the turn-then-full-brake primitives (see :func:`primitives`).
    """

    horizon: int = spec(6, lo=1, hi=100, why_hi="rollout memory")
    ectg: str = spec("distance", choices=ECTG_CHOICES)
    target_motion: str = spec("constant-velocity", choices=TARGET_MOTIONS)
    spare_vehicles: str = spec("cheapest", choices=SPARE_RULES)
    samples: int = spec(48, lo=1, hi=10_000, why_hi="rollout memory")
    iterations: int = spec(1, lo=0, hi=1000, why_hi="planning time")
    elites: int = spec(12, lo=1, hi=10_000, why_hi="rollout memory")
    init_std: float = spec(0.6, lo=0.0, lo_open=True)
    min_std: float = spec(0.05, lo=0.0)
    smoothing: float = spec(0.8, lo=0.0, hi=1.0, lo_open=True)
    warm_start: bool = True
    prune_margin: float = spec(8.0, lo=0.0)
    polish_iterations: int = spec(1, lo=0, hi=1000, why_hi="planning time")
    brake_primitives: bool = True


def primitives(h: int, brake: bool = True) -> FloatArray:
    """Motion primitives (K, H, 2): constant controls and turn-for-t-steps-then-straight.

    With ``brake``, also turn-for-t-steps-then-full-brake (u_f = ±1, u_φ = ±1 for t = 1 … H−1
    steps, then u = (−1, 0)): in water a vehicle turns only while accelerating or braking, so
    these turn toward the target and stop on its predicted path instead of overshooting it.
    """
    prims = [np.tile([uf, up], (h, 1)) for uf in (-1.0, 0.0, 0.5, 1.0)
             for up in (-1.0, -0.5, 0.0, 0.5, 1.0)]
    for t in range(1, h):
        for up in (-1.0, 1.0):
            tails = [(1.0, 1.0, 0.0), (-1.0, 1.0, 0.0)]
            if brake:
                tails += [(1.0, -1.0, 0.0), (-1.0, -1.0, 0.0)]
            for head_f, tail_f, tail_phi in tails:
                seq = np.tile([tail_f, tail_phi], (h, 1))
                seq[:t] = [head_f, up]
                prims.append(seq)
    return np.array(prims, dtype=float)


#: Forward-difference step of the polish gradient (normalised control units).
_FD_STEP = 1e-6
#: Line-search step lengths of the polish (normalised control units, along the max-norm
#: normalised descent direction).
_LINE_STEPS = np.array([0.5, 0.25, 0.12, 0.06, 0.03, 0.015, 0.007, 0.003])


@dataclass(frozen=True)
class PairProblem:
    """The vehicle–target pairs being optimised (P pairs)."""

    vehicle: IntArray
    target: IntArray
    paths: FloatArray


class NBOPlanner:
    """The NBO planner; see the module docstring. Options are :class:`NBOConfig` fields."""

    name = "nbo"
    config_class: type[NBOConfig] = NBOConfig

    def __init__(self, **options: Any) -> None:
        self.config = build_config(self.config_class, options, self.name)
        if self.config.elites > self.config.samples:
            raise ConfigError(f"planner {self.name}", "elites",
                              f"expected at most samples ({self.config.samples}), "
                              f"got {self.config.elites}")
        h = self.config.horizon
        self._prims = primitives(h, self.config.brake_primitives)
        self._fd_basis = np.vstack([np.zeros((1, 2 * h)), np.eye(2 * h)]).reshape(-1, h, 2)
        self._rng = np.random.default_rng(0)
        self._warm: dict[tuple[int, int], FloatArray] = {}

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: take the planner stream and forget the warm start."""
        self._rng = rng
        self._warm = {}

    def target_paths(self, belief: Belief) -> FloatArray:
        """Nominal target positions ξ̂_0 … ξ̂_{H+1}, (M, H+2, 2), by ``target_motion``."""
        return nominal_targets(belief.model, belief.target_means, self.config.horizon + 1,
                               self.config.target_motion, belief.depth_ref_m)

    def score(self, belief: Belief, pairs: PairProblem, u: FloatArray) -> FloatArray:
        """Exact J_i of candidates u (P, C, H, 2) → (P, C)."""
        return pair_objective(belief, pairs.vehicle, pairs.paths, u, self.config.ectg)

    def _first_population(self, belief: Belief, pairs: PairProblem) -> FloatArray:
        """Primitives for every pair plus its shifted previous plan (zeros when none)."""
        npair, h = pairs.vehicle.shape[0], self.config.horizon
        warm = np.zeros((npair, 1, h, 2))
        if self.config.warm_start:
            ids = belief.target_ids
            for k in range(npair):
                prev = self._warm.get((int(pairs.vehicle[k]), int(ids[pairs.target[k]])))
                if prev is not None:
                    warm[k, 0] = prev
        prims = np.broadcast_to(self._prims, (npair, *self._prims.shape))
        return np.concatenate([prims, warm], axis=1)

    def optimise_pairs(self, belief: Belief, vehicles: IntArray | None = None
                       ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Optimise every vehicle–target pair (of ``vehicles`` only, when given).

        Returns:
            costs (N', M) exact pair objectives, controls (N', M, H, 2) normalised, and the
            nominal target paths (M, H+2, 2), for the N' vehicles optimised.
        """
        h = self.config.horizon
        rows = np.arange(belief.n_vehicles) if vehicles is None else np.asarray(vehicles, dtype=np.int64)
        n, m = rows.shape[0], belief.n_targets
        tpaths = self.target_paths(belief)
        tj = np.tile(np.arange(m), n)
        pairs = PairProblem(np.repeat(rows, m), tj, tpaths[tj])
        first = self._first_population(belief, pairs)
        score = self.score(belief, pairs, first)
        best_i = np.argmin(score, axis=1)
        idx = np.arange(first.shape[0])
        best_u, best_s = first[idx, best_i], score[idx, best_i]
        keep = np.flatnonzero(assignment_regret(best_s.reshape(n, m)).ravel() <= self.config.prune_margin)
        if keep.size and (self.config.iterations or self.config.polish_iterations):
            sub = PairProblem(pairs.vehicle[keep], pairs.target[keep], pairs.paths[keep])
            best_u[keep], best_s[keep] = self._refine(belief, sub, best_u[keep], best_s[keep])
        return best_s.reshape(n, m), best_u.reshape(n, m, h, 2), tpaths

    def _refine(self, belief: Belief, pairs: PairProblem, u: FloatArray, s: FloatArray
                ) -> tuple[FloatArray, FloatArray]:
        """CEM then polish of the pairs, never worse than the start (exact scoring)."""
        c = self.config
        kp = u.shape[0]
        rows = np.arange(kp)
        mean, std = u.copy(), np.full(u.shape, c.init_std)
        for _ in range(c.iterations):
            noise = self._rng.standard_normal((kp, c.samples, *u.shape[1:]))
            cand = np.clip(mean[:, None] + std[:, None] * noise, -1.0, 1.0)
            cand[:, 0] = u
            score = self.score(belief, pairs, cand)
            elite = np.argpartition(score, c.elites - 1, axis=1)[:, : c.elites]
            eu = cand[rows[:, None], elite]  # (P', E, H, 2)
            mean = (1.0 - c.smoothing) * mean + c.smoothing * eu.mean(axis=1)
            std = np.maximum((1.0 - c.smoothing) * std + c.smoothing * eu.std(axis=1), c.min_std)
            bi = np.argmin(score, axis=1)
            better = score[rows, bi] < s
            u = np.where(better[:, None, None], cand[rows, bi], u)
            s = np.where(better, score[rows, bi], s)
        for _ in range(c.polish_iterations):
            u, s = self._polish(belief, pairs, u, s)
        return u, s

    def _polish(self, belief: Belief, pairs: PairProblem, u: FloatArray, score: FloatArray
                ) -> tuple[FloatArray, FloatArray]:
        """One projected-gradient step with a line search, scored with the exact objective.

        The gradient (forward differences, all 2H points in one rollout) only sees the smooth
        cost-to-go; the line search picks the best of a few step lengths by the exact J_i, so a
        step is taken only when it really improves.
        """
        kp, h = u.shape[0], u.shape[1]
        probe = u[:, None] + _FD_STEP * self._fd_basis[None]  # (P, 2H+1, H, 2)
        vals = self.score(belief, pairs, probe)
        grad = ((vals[:, 1:] - vals[:, :1]) / _FD_STEP).reshape(kp, h, 2)
        scale = np.maximum(np.abs(grad).max(axis=(1, 2)), 1e-12)
        direction = -grad / scale[:, None, None]
        cand = np.clip(u[:, None] + _LINE_STEPS[None, :, None, None] * direction[:, None], -1.0, 1.0)
        vals = self.score(belief, pairs, cand)
        bi = np.argmin(vals, axis=1)
        rows = np.arange(kp)
        better = vals[rows, bi] < score
        return (np.where(better[:, None, None], cand[rows, bi], u),
                np.where(better, vals[rows, bi], score))

    def assign(self, belief: Belief, costs: FloatArray) -> IntArray:
        """The assignment on the pair table (the exact minimiser, spares by ``spare_vehicles``)."""
        return choose_assignment(costs, self.config.spare_vehicles)

    def remember(self, belief: Belief, useq: FloatArray, vehicles: IntArray | None = None) -> None:
        """Keep every pair's plan shifted by one step as next step's warm start."""
        if not self.config.warm_start:
            return
        rows = np.arange(belief.n_vehicles) if vehicles is None else vehicles
        shifted = np.concatenate([useq[:, :, 1:], useq[:, :, -1:]], axis=2)
        ids = belief.target_ids
        if vehicles is None:
            self._warm = {}
        for a, i in enumerate(rows):
            for j in range(belief.n_targets):
                self._warm[(int(i), int(ids[j]))] = shifted[a, j]

    def plan(self, belief: Belief) -> Plan:
        """This step's NBO plan (receding horizon: apply ``controls``, re-plan next step)."""
        n = belief.n_vehicles
        if belief.n_targets == 0:
            return idle_plan(belief, self.config.horizon)
        costs, useq, tpaths = self.optimise_pairs(belief)
        g = self.assign(belief, costs)
        self.remember(belief, useq)
        return make_plan(belief, useq[np.arange(n), g], g, tpaths,
                         float(costs[np.arange(n), g].sum()), {"pair_costs": costs})


def idle_plan(belief: Belief, horizon: int) -> Plan:
    """Zero controls when no target remains."""
    n = belief.n_vehicles
    traj = rollout(belief.model, belief.vehicles, np.zeros((n, horizon + 1, 2)), belief.depth_ref_m)
    return Plan(controls=scale_controls(belief.model, belief.vehicles, np.zeros((n, 2)), belief.depth_ref_m),
                assignment=np.zeros(n, dtype=np.int64), nominal_paths=traj[..., :2].copy(),
                target_paths=np.zeros((0, horizon + 2, 2)), objective=0.0)


def make_plan(belief: Belief, chosen: FloatArray, g: IntArray, tpaths: FloatArray, objective: float,
              info: dict[str, Any]) -> Plan:
    """The Plan of chosen normalised sequences (N, H, 2): first controls and nominal paths."""
    n = belief.n_vehicles
    seq = np.concatenate([chosen, np.zeros((n, 1, 2))], axis=1)
    traj = rollout(belief.model, belief.vehicles, seq, belief.depth_ref_m)
    controls = scale_controls(belief.model, belief.vehicles, chosen[:, 0], belief.depth_ref_m)
    return Plan(controls=controls, assignment=g, nominal_paths=traj[..., :2].copy(),
                target_paths=tpaths, objective=objective,
                info={**info, "normalised_controls": chosen})


register("nbo")(NBOPlanner)

"""Nominal belief-state optimisation (NBO), section 4.1 of the paper, fast.

Nominal belief. Targets evolve with zero noise, eq (16): ``ξ̂_{t+1} = F ξ̂_t``; the river
reference depth keeps its estimate (zero-noise eq 4); the vehicles move by the kinematic model
(19)/(21) under that nominal river, giving the nominal positions ŝ_t.

Objective. For an assignment g (vehicle i → remaining target g(i)) and normalised controls
u^i_0 … u^i_{H−1} ∈ [−1, 1]² (scaled at each step to the box of the vehicle's medium, so every
plan is feasible), eq (18) is::

    J(g, u) = Σ_i J_i(g(i), u^i)
    J_i(j, u) = Σ_{k=1}^{H} 1{‖ŝ^i_{k+1} − ξ̂^j_{k+1}‖ > d_thresh}  +  ‖ŝ^i_{H+1} − ξ̂^j_{H+1}‖

that is, the paper's indicator sum (15) over the horizon plus the distance cost-to-go (17), with
the scored positions taken one step later than printed: by eq (19) ŝ_{k+1} does not depend on
a_k, so (DESIGN.md) each optimised control a_k is scored at the first position it moves, ŝ_{k+2}
(the constant term for ŝ_1 is dropped). H = 6 by default.

Exact joint optimum. For fixed g, J is a sum of independent per-vehicle terms, so

    min_{g,u} J = min_g Σ_i c[i, g(i)],   c[i, j] = min_u J_i(j, u),

the pair table c is filled by optimising every vehicle–target pair on its own (all pairs at
once), and g is chosen on the table: ``linear_sum_assignment`` when N ≤ M (distinct targets),
and when N > M the covering variant (every remaining target gets a distinct vehicle, the other
N − M vehicles take their cheapest target), solved exactly as one square assignment on the table
augmented with N − M "free" columns of cost ``min_j c[i, j]``.

Optimiser per pair. The indicator has zero gradient almost everywhere, so the controls are found
by sampling, every candidate scored with the exact J_i:

1. a first population shared by all pairs: motion primitives (constant controls;
   turn-then-straight and turn-then-brake manoeuvres) and each pair's previous plan shifted by
   one step (warm start). By default (``iterations = polish_iterations = 0``) the search stops
   here: the plan is the exact-(18) minimiser over this family (see :class:`NBOConfig`);
2. pruning: a pair whose forced-assignment regret on the table of step 1 (the optimal table cost
   with that pair forced, minus the optimum) exceeds ``prune_margin`` cannot realistically enter
   the optimal assignment and keeps its step-1 plan;
3. cross-entropy iterations (CEM) on the remaining pairs: Gaussian samples around the elite
   mean, the best-so-far always kept;
4. polish: a projected-gradient step on the smooth cost-to-go (forward differences, all 2H
   points in one rollout) with a line search whose step lengths are scored by the exact J_i, so
   the exact objective never gets worse.

Every rollout is one numpy array over pairs × candidates, stepped H+1 times; there is no Python
loop over candidates or pairs. (The loop in :func:`assignment_regret` is over the N·M entries of
the small cost table, not over candidates.)

Assignment tie-break: when last step's assignment (matched by target id) is still feasible and
its table cost is within ``assignment_tie_tol`` of the optimum, it is kept.

Receding horizon: only the first control of the chosen plan is applied; the next step re-plans.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim.errors import ConfigError
from planners._options import build_config
from planners.assignment import assignment_regret, choose_assignment
from planners.base import Belief, Plan, register
from planners.objectives import pair_objective
from planners.rollout import nominal_targets, rollout, scale_controls

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class NBOConfig:
    """NBO settings (the randomness comes only from the generator given to ``reset``).

    Attributes:
        horizon: H, number of optimised controls (steps of T seconds).
        samples: Gaussian candidates per pair per CEM iteration.
        iterations: CEM iterations after the first (primitive + warm-start) population. The
            default 0 searches the motion primitives and the warm start only: in the Monte Carlo
            of ``benchmarks/paper.py`` every continuous refinement (CEM, polish) lowered the
            per-step objective (18) but lengthened the rescue times (Scenario III, seeds 0–99:
            NBO/greedy 0.91 with ``iterations=1, polish_iterations=1``, 0.73 with 0/0), because
            it trades full-rate turning and braking for small final-distance gains that the next
            (noisy) step undoes. Set 1 and ``polish_iterations=1`` for the lower objective.
        elites: candidates per pair kept to refit the sampling distribution.
        init_std: initial standard deviation of the normalised controls.
        min_std: floor of the standard deviation.
        smoothing: weight of the new elite statistics in the CEM update (0..1].
        warm_start: reuse the previous plan shifted by one step.
        prune_margin: after the first population, a pair whose forced-assignment regret
            (:func:`assignment_regret`) exceeds this (objective units) is not refined further.
        polish_iterations: projected-gradient + line-search steps after the CEM (exact scoring;
            default 0, see ``iterations``).
        brake_primitives: add the turn-then-full-brake primitives (see :func:`_primitives`).
        assignment_tie_tol: tie-break of the assignment (objective units, i.e. indicator steps
            or metres): keep last step's assignment (by target id) while its table cost is within
            this of the optimum, instead of flipping between near-equal assignments whose
            vehicles then each have to turn (≤ 0.058 rad/step in water). The objective itself is
            unchanged; a tiny value (1e-9) keeps only exact ties.
    """

    horizon: int = 6
    samples: int = 128
    iterations: int = field(default=0, metadata={"min": 0})
    elites: int = 12
    init_std: float = 0.6
    min_std: float = 0.05
    smoothing: float = 0.8
    warm_start: bool = True
    prune_margin: float = 8.0
    polish_iterations: int = field(default=0, metadata={"min": 0})
    brake_primitives: bool = True
    assignment_tie_tol: float = 0.5


def _primitives(h: int, brake: bool = True) -> FloatArray:
    """Motion primitives (K, H, 2): constant controls and turn-for-t-steps-then-straight.

    With ``brake``, also turn-for-t-steps-then-full-brake (u_f = ±1, u_φ = ±1 for t = 1 … H−1
    steps, then u = (−1, 0)): in water a vehicle turns only while accelerating or braking, so
    these pivot toward the target and stop on its predicted path instead of overshooting it.
    """
    prims = []
    for uf in (-1.0, 0.0, 0.5, 1.0):
        for up in (-1.0, -0.5, 0.0, 0.5, 1.0):
            prims.append(np.tile([uf, up], (h, 1)))
    for t in range(1, h):
        for up in (-1.0, 1.0):
            seq = np.tile([1.0, 0.0], (h, 1))
            seq[:t] = [1.0, up]
            prims.append(seq)
            seq = np.tile([1.0, 0.0], (h, 1))
            seq[:t] = [-1.0, up]
            prims.append(seq)
            if brake:
                for uf in (1.0, -1.0):
                    seq = np.tile([-1.0, 0.0], (h, 1))
                    seq[:t] = [uf, up]
                    prims.append(seq)
    return np.array(prims, dtype=float)


#: Forward-difference step of the polish gradient (normalised control units).
_FD_STEP = 1e-6
#: Line-search step lengths of the polish (normalised control units, along the max-norm
#: normalised descent direction).
_LINE_STEPS = np.array([0.5, 0.25, 0.12, 0.06, 0.03, 0.015, 0.007, 0.003])


@register("nbo")
class NBOPlanner:
    """The NBO planner; see the module docstring. Options are :class:`NBOConfig` fields."""

    name = "nbo"

    def __init__(self, **options: Any) -> None:
        self.config = build_config(NBOConfig, options, self.name)
        if self.config.elites > self.config.samples:
            raise ConfigError(f"planner {self.name}", "elites",
                              f"expected at most samples ({self.config.samples}), "
                              f"got {self.config.elites}")
        self._prims = _primitives(self.config.horizon, self.config.brake_primitives)
        h = self.config.horizon
        self._fd_basis = np.vstack([np.zeros((1, 2 * h)), np.eye(2 * h)]).reshape(-1, h, 2)
        self._rng = np.random.default_rng(0)
        self._warm: dict[tuple[int, int], FloatArray] = {}
        self._prev_assignment: IntArray | None = None

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: take the planner stream and forget the warm start."""
        self._rng = rng
        self._warm = {}
        self._prev_assignment = None

    def optimise_pairs(self, belief: Belief) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Optimise every vehicle–target pair.

        Returns:
            costs (N, M) exact pair objectives, controls (N, M, H, 2) normalised, and the nominal
            target paths (M, H+2, 2).
        """
        c = self.config
        h = c.horizon
        n, m = belief.n_vehicles, belief.n_targets
        tpaths = nominal_targets(belief.model, belief.target_means, h + 1)
        vi = np.repeat(np.arange(n), m)
        tj = np.tile(np.arange(m), n)
        npair = n * m
        tp = tpaths[tj]
        ids = belief.target_ids
        warm = np.zeros((npair, 1, h, 2))
        has_warm = np.zeros(npair, dtype=bool)
        if c.warm_start:
            for k in range(npair):
                prev = self._warm.get((int(vi[k]), int(ids[tj[k]])))
                if prev is not None:
                    warm[k, 0] = prev
                    has_warm[k] = True
        # First population: primitives + warm start, shared by all pairs.
        first = np.concatenate([np.broadcast_to(self._prims, (npair, *self._prims.shape)), warm],
                               axis=1)
        score = pair_objective(belief, vi, tp, first)
        best_i = np.argmin(score, axis=1)
        best_u = first[np.arange(npair), best_i]
        best_s = score[np.arange(npair), best_i]
        # Refine only the pairs that could still enter the optimal assignment.
        keep = np.flatnonzero(assignment_regret(best_s.reshape(n, m)).ravel() <= c.prune_margin)
        kp = keep.size
        rows = np.arange(kp)
        k_vi, k_tp = vi[keep], tp[keep]
        k_u, k_s = best_u[keep], best_s[keep]
        mean = k_u.copy()
        std = np.full((kp, h, 2), c.init_std)
        for _ in range(c.iterations):
            noise = self._rng.standard_normal((kp, c.samples, h, 2))
            cand = np.clip(mean[:, None] + std[:, None] * noise, -1.0, 1.0)
            cand[:, 0] = k_u
            score = pair_objective(belief, k_vi, k_tp, cand)
            elite = np.argpartition(score, c.elites - 1, axis=1)[:, : c.elites]
            eu = cand[rows[:, None], elite]  # (P', E, H, 2)
            mean = (1.0 - c.smoothing) * mean + c.smoothing * eu.mean(axis=1)
            std = np.maximum((1.0 - c.smoothing) * std + c.smoothing * eu.std(axis=1), c.min_std)
            bi = np.argmin(score, axis=1)
            better = score[rows, bi] < k_s
            k_u = np.where(better[:, None, None], cand[rows, bi], k_u)
            k_s = np.where(better, score[rows, bi], k_s)
        for _ in range(c.polish_iterations):
            k_u, k_s = self._polish(belief, k_vi, k_tp, k_u, k_s)
        best_u[keep], best_s[keep] = k_u, k_s
        return best_s.reshape(n, m), best_u.reshape(n, m, h, 2), tpaths

    def _polish(self, belief: Belief, vi: IntArray, tp: FloatArray, u: FloatArray,
                score: FloatArray) -> tuple[FloatArray, FloatArray]:
        """One projected-gradient step with a line search, scored with the exact objective.

        The gradient (forward differences, all 2H points in one rollout) only sees the smooth
        cost-to-go; the line search picks the best of a few step lengths by the exact J_i, so a
        step is taken only when it really improves.
        """
        kp, h = u.shape[0], u.shape[1]
        probe = u[:, None] + _FD_STEP * self._fd_basis[None]  # (P, 2H+1, H, 2)
        vals = pair_objective(belief, vi, tp, probe)
        grad = ((vals[:, 1:] - vals[:, :1]) / _FD_STEP).reshape(kp, h, 2)
        scale = np.maximum(np.abs(grad).max(axis=(1, 2)), 1e-12)
        direction = -grad / scale[:, None, None]
        cand = np.clip(u[:, None] + _LINE_STEPS[None, :, None, None] * direction[:, None],
                       -1.0, 1.0)
        vals = pair_objective(belief, vi, tp, cand)
        bi = np.argmin(vals, axis=1)
        rows = np.arange(kp)
        better = vals[rows, bi] < score
        return (np.where(better[:, None, None], cand[rows, bi], u),
                np.where(better, vals[rows, bi], score))

    def _keep_previous(self, belief: Belief, costs: FloatArray, g: IntArray) -> IntArray:
        """Tie-break: keep last step's assignment when its table cost is within the tolerance."""
        tol = self.config.assignment_tie_tol
        prev = self._prev_assignment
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
        """This step's NBO plan (receding horizon: apply ``controls``, re-plan next step)."""
        c = self.config
        h = c.horizon
        n, m = belief.n_vehicles, belief.n_targets
        model, d_ref = belief.model, belief.depth_ref_m
        if m == 0:
            u0 = np.zeros((n, 2))
            traj = rollout(model, belief.vehicles, np.zeros((n, h + 1, 2)), d_ref)
            return Plan(controls=scale_controls(model, belief.vehicles, u0, d_ref),
                        assignment=np.zeros(n, dtype=np.int64), nominal_paths=traj[..., :2].copy(),
                        target_paths=np.zeros((0, h + 2, 2)), objective=0.0)
        costs, useq, tpaths = self.optimise_pairs(belief)
        g = choose_assignment(costs)
        g = self._keep_previous(belief, costs, g)
        rows = np.arange(n)
        chosen = useq[rows, g]  # (N, H, 2)
        if c.warm_start:
            shifted = np.concatenate([useq[:, :, 1:], useq[:, :, -1:]], axis=2)
            ids = belief.target_ids
            self._warm = {(i, int(ids[j])): shifted[i, j] for i in range(n) for j in range(m)}
        self._prev_assignment = belief.target_ids[g].astype(np.int64)
        seq = np.concatenate([chosen, np.zeros((n, 1, 2))], axis=1)
        traj = rollout(model, belief.vehicles, seq, d_ref)
        controls = scale_controls(model, belief.vehicles, chosen[:, 0], d_ref)
        return Plan(controls=controls, assignment=g, nominal_paths=traj[..., :2].copy(),
                    target_paths=tpaths, objective=float(costs[rows, g].sum()),
                    info={"pair_costs": costs, "normalised_controls": chosen})

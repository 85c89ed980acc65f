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
only the first control of the chosen plan is applied; the next step re-plans. The option
``stall_escape`` (off by default here, on in ``nbo-primitives``) replaces a plan that ends stopped
without closing on its victim by a pursuit-scored primitive (:meth:`NBOPlanner.escape_stalls`);
with it the plan is no longer the argmin of (18).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from aavsim.config import spec
from aavsim.errors import ConfigError
from planners import objectives
from planners._options import build_config
from planners.assignment import SPARE_RULES, assignment_regret, choose_assignment
from planners.base import Belief, Plan, register
from planners.objectives import (
    ECTG_CHOICES,
    RADIUS_CHOICES,
    candidate_paths,
    indicator_radius,
    pair_targets,
    path_objective,
    paths_and_distance,
)
from planners.rollout import TARGET_MOTIONS, nominal_targets, rollout, scale_controls

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class NBOConfig:
    """NBO settings (the randomness comes only from the generator given to ``reset``).

    Attributes:
        horizon: H, number of optimised controls (steps of T seconds).
        ectg: cost-to-go of (18): ``distance`` (eq 17, the paper's), ``intercept-time``
            (closing time at the water speed cap + heading error ÷ turn rate, in steps) or
            ``pursuit`` (the steps a simple pursuit on the kinematic model needs from the end of
            the plan, :func:`planners.objectives.pursuit_time`).
        target_motion: victims' nominal motion: ``constant-velocity`` (eq 16, the paper's) or
            ``current`` (advected by the estimated river current).
        radius: the indicator's radius in (15): ``nominal`` (d_thresh, the paper's) or
            ``confident`` (shrunk by the track's predicted position uncertainty,
            :func:`planners.objectives.indicator_radius`).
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
        stall_escape: replace a vehicle's plan that stalls (ends slower than
            :data:`STALL_SPEED_MPS` and closes on its target by less than :data:`STALL_CLOSING_M`
            over the horizon, outside d_thresh) by the argmin of the indicator sum plus the
            ``pursuit`` cost-to-go over the primitives, until a pursuit reaches the target within
            the horizon (:meth:`NBOPlanner.escape_stalls`).
    """

    horizon: int = spec(6, lo=1, hi=100, why_hi="rollout memory")
    ectg: str = spec("distance", choices=ECTG_CHOICES)
    target_motion: str = spec("constant-velocity", choices=TARGET_MOTIONS)
    spare_vehicles: str = spec("cheapest", choices=SPARE_RULES)
    radius: str = spec("nominal", choices=RADIUS_CHOICES)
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
    stall_escape: bool = False


#: A plan stalls when its vehicle ends the horizon slower than this (m/s) ...
STALL_SPEED_MPS = 0.5
#: ... having closed on its target by less than this over the horizon (m), outside d_thresh.
STALL_CLOSING_M = 1.0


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
    radius: FloatArray | None = None  # (H+2, P, 1) indicator radius, None: d_thresh

    @cached_property
    def targets_xy(self) -> tuple[FloatArray, FloatArray]:
        """The pairs' target paths as the (H+2, P, 1) ``tx, ty`` of the objective (contiguous)."""
        tx, ty = pair_targets(self.paths)
        return np.ascontiguousarray(tx), np.ascontiguousarray(ty)


class PairTable(NamedTuple):
    """Every optimised vehicle–target pair's best plan (N' vehicles, M targets).

    Attributes:
        costs: (N', M) exact pair objectives J_i(j, u*).
        controls: (N', M, H, 2) the normalised plans u*.
        target_paths: (M, H+2, 2) nominal target positions ξ̂_0 … ξ̂_{H+1} (m).
        vehicle_paths: (N', M, H+1, 2) nominal positions ŝ_1 … ŝ_{H+1} under u* (m).
    """

    costs: FloatArray
    controls: FloatArray
    target_paths: FloatArray
    vehicle_paths: FloatArray


class Escapes(NamedTuple):
    """The plans applied after :meth:`NBOPlanner.escape_stalls` (N vehicles).

    Attributes:
        controls: (N, H, 2) normalised plans.
        paths: (N, H+1, 2) their nominal positions ŝ_1 … ŝ_{H+1} (m).
        costs: (N,) their pair objectives J_i (the planner's own cost-to-go).
        stalled: indices of the vehicles whose plan stalled, or whose escape holds, and was
            re-chosen by the pursuit score (the re-chosen plan may be the same one).
    """

    controls: FloatArray
    paths: FloatArray
    costs: FloatArray
    stalled: IntArray


#: Scores (P, C) of candidates with their positions p, q (H+1, P, C).
Scored = tuple[FloatArray, FloatArray, FloatArray]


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
        self._escaping: dict[int, int] = {}

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: take the planner stream and forget the warm start."""
        self._rng = rng
        self._warm = {}
        self._escaping = {}

    def target_paths(self, belief: Belief) -> FloatArray:
        """Nominal target positions ξ̂_0 … ξ̂_{H+1}, (M, H+2, 2), by ``target_motion``."""
        return nominal_targets(belief.model, belief.target_means, self.config.horizon + 1,
                               self.config.target_motion, belief.depth_ref_m)

    def score(self, belief: Belief, pairs: PairProblem, u: FloatArray) -> Scored:
        """Exact J_i of candidates u (P, C, H, 2) → (P, C), and their positions (H+1, P, C)."""
        tx, ty = pairs.targets_xy
        if self.config.ectg == "distance":
            full, P, Q = paths_and_distance(belief, belief.vehicles[pairs.vehicle], u, tx, ty, pairs.radius)
            return full[:, 0], P, Q
        P, Q, th, v = candidate_paths(belief, belief.vehicles[pairs.vehicle], u)
        return path_objective(belief, P, Q, th, tx, ty, self.config.ectg, v, pairs.radius), P, Q

    def _radius(self, belief: Belief) -> FloatArray | None:
        """(M, H+2) indicator radius per target and step, or None for d_thresh."""
        if self.config.radius == "nominal":
            return None
        return indicator_radius(belief, self.config.horizon + 1)

    def _warm_plans(self, belief: Belief, rows: IntArray) -> FloatArray:
        """Each pair's previous plan shifted by one step, (N', M, H, 2) (zeros when none)."""
        m, h = belief.n_targets, self.config.horizon
        warm = np.zeros((rows.shape[0], m, h, 2))
        if self.config.warm_start and self._warm:
            ids = [int(t) for t in belief.target_ids]
            for a, i in enumerate(rows.tolist()):
                for j, t in enumerate(ids):
                    prev = self._warm.get((i, t))
                    if prev is not None:
                        warm[a, j] = prev
        return warm

    def _first_population(self, belief: Belief, rows: IntArray, tpaths: FloatArray
                          ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Score the primitives plus each pair's shifted previous plan.

        A vehicle's rollout does not depend on its target, so each vehicle rolls out the
        primitives and its M warm starts once, (N', K+M) candidates, scored against every
        target; pair (i, j) keeps the primitives and its own warm start (K+1 candidates).

        Returns:
            The (P, K+1) scores of the P = N'·M pairs' candidates (the K primitives, then the
            pair's warm start); each pair's best candidate (P, H, 2), its score (P,) and its
            positions p, q (H+1, P).
        """
        n, m, k = rows.shape[0], belief.n_targets, self._prims.shape[0]
        warm = self._warm_plans(belief, rows)
        cand = np.concatenate([np.broadcast_to(self._prims, (n, *self._prims.shape)), warm], axis=1)
        tx = tpaths[:, :, 0].T[:, None, :]  # (H+2, 1, M)
        ty = tpaths[:, :, 1].T[:, None, :]
        radius = self._radius(belief)
        r = None if radius is None else radius.T[:, None, :]
        if self.config.ectg == "distance":
            full, P, Q = paths_and_distance(belief, belief.vehicles[rows], cand, tx, ty, r)
        else:
            P, Q, th, v = candidate_paths(belief, belief.vehicles[rows], cand)
            full = path_objective(belief, P[:, :, None], Q[:, :, None], th[:, None], tx[..., None], ty[..., None],
                                  self.config.ectg, v[:, None], None if r is None else r[..., None])
        if objectives.COMPILED:
            c = np.ascontiguousarray
            out: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray] = objectives.kernels().first_select(
                c(full), c(cand), P, Q, k)
            return out
        cols = np.arange(m)
        score = np.concatenate([full[:, :, :k], full[:, cols, k + cols][:, :, None]], axis=2).reshape(n * m, k + 1)
        best = np.argmin(score, axis=1)
        pair = np.arange(n * m)
        veh, tgt = np.divmod(pair, m)
        col = np.where(best < k, best, k + tgt)
        return score, cand[veh, col], score[pair, best], P[:, veh, col], Q[:, veh, col]

    def optimise_pairs(self, belief: Belief, vehicles: IntArray | None = None) -> PairTable:
        """Optimise every vehicle–target pair (of ``vehicles`` only, when given).

        Returns:
            The :class:`PairTable` of the N' vehicles optimised.
        """
        h = self.config.horizon
        rows = np.arange(belief.n_vehicles) if vehicles is None else np.asarray(vehicles, dtype=np.int64)
        n, m = rows.shape[0], belief.n_targets
        tpaths = self.target_paths(belief)
        _, best_u, best_s, bp, bq = self._first_population(belief, rows, tpaths)
        keep = np.flatnonzero(assignment_regret(best_s.reshape(n, m)).ravel() <= self.config.prune_margin)
        if keep.size and (self.config.iterations or self.config.polish_iterations):
            tj = keep % m  # pair index = vehicle · M + target
            radius = self._radius(belief)
            sub = PairProblem(rows[keep // m], tj, tpaths[tj],
                              None if radius is None else radius[tj].T[:, :, None])
            best_u[keep], best_s[keep], bp[:, keep], bq[:, keep] = self._refine(
                belief, sub, best_u[keep], (best_s[keep], bp[:, keep], bq[:, keep]))
        paths = np.stack([bp.T, bq.T], axis=-1).reshape(n, m, h + 1, 2)
        return PairTable(best_s.reshape(n, m), best_u.reshape(n, m, h, 2), tpaths, paths)

    @staticmethod
    def _keep_better(u: FloatArray, best: Scored, cand: FloatArray, scored: Scored
                     ) -> tuple[FloatArray, Scored]:
        """Per pair, the best of ``cand`` (P, C, H, 2) where it is strictly better than ``u``."""
        if objectives.COMPILED:
            c = np.ascontiguousarray
            nu, s, p, q = objectives.kernels().keep_better(
                c(u), c(best[0]), c(best[1]), c(best[2]), c(cand), c(scored[0]), c(scored[1]), c(scored[2]))
            return nu, (s, p, q)
        score, P, Q = scored
        rows = np.arange(u.shape[0])
        bi = np.argmin(score, axis=1)
        better = score[rows, bi] < best[0]
        return (np.where(better[:, None, None], cand[rows, bi], u),
                (np.where(better, score[rows, bi], best[0]), np.where(better, P[:, rows, bi], best[1]),
                 np.where(better, Q[:, rows, bi], best[2])))

    def _refine(self, belief: Belief, pairs: PairProblem, u: FloatArray, best: Scored
                ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """CEM then polish of the pairs, never worse than the start (exact scoring).

        ``best`` is the start's scores (P,) and positions p, q (H+1, P); returns the refined
        plans, scores and positions.
        """
        c = self.config
        kp = u.shape[0]
        rows = np.arange(kp)
        mean, std = u.copy(), np.full(u.shape, c.init_std)
        for it in range(c.iterations):
            noise = self._rng.standard_normal((kp, c.samples, *u.shape[1:]))
            if objectives.COMPILED:
                cand = objectives.kernels().cem_candidates(mean, std, noise, u)
            else:
                cand = np.clip(mean[:, None] + std[:, None] * noise, -1.0, 1.0)
                cand[:, 0] = u
            scored = self.score(belief, pairs, cand)
            if it + 1 < c.iterations:  # the last iteration's elite statistics would go unused
                elite = np.argpartition(scored[0], c.elites - 1, axis=1)[:, : c.elites]
                eu = cand[rows[:, None], elite]  # (P', E, H, 2)
                mean = (1.0 - c.smoothing) * mean + c.smoothing * eu.mean(axis=1)
                std = np.maximum((1.0 - c.smoothing) * std + c.smoothing * eu.std(axis=1), c.min_std)
            u, best = self._keep_better(u, best, cand, scored)
        for _ in range(c.polish_iterations):
            u, best = self._polish(belief, pairs, u, best)
        return u, *best

    def _polish(self, belief: Belief, pairs: PairProblem, u: FloatArray, best: Scored
                ) -> tuple[FloatArray, Scored]:
        """One projected-gradient step with a line search, scored with the exact objective.

        The gradient (forward differences, all 2H points in one rollout) only sees the smooth
        cost-to-go; the line search picks the best of a few step lengths by the exact J_i, so a
        step is taken only when it really improves.
        """
        kp, h = u.shape[0], u.shape[1]
        probe = u[:, None] + _FD_STEP * self._fd_basis[None]  # (P, 2H+1, H, 2)
        vals = self.score(belief, pairs, probe)[0]
        if objectives.COMPILED:
            cand = objectives.kernels().line_candidates(np.ascontiguousarray(u), vals, _FD_STEP, _LINE_STEPS)
            return self._keep_better(u, best, cand, self.score(belief, pairs, cand))
        grad = ((vals[:, 1:] - vals[:, :1]) / _FD_STEP).reshape(kp, h, 2)
        scale = np.maximum(np.abs(grad).max(axis=(1, 2)), 1e-12)
        direction = -grad / scale[:, None, None]
        cand = np.clip(u[:, None] + _LINE_STEPS[None, :, None, None] * direction[:, None], -1.0, 1.0)
        return self._keep_better(u, best, cand, self.score(belief, pairs, cand))

    def escape_stalls(self, belief: Belief, table: PairTable, g: IntArray) -> Escapes:
        """The chosen plans with every stalled one replaced by its escape (``stall_escape``).

        A vehicle i on target j = g(i) whose chosen plan ends at a nominal speed below
        :data:`STALL_SPEED_MPS`, outside d_thresh of ξ̂^j_{H+1}, and with
        ``‖ŝ_{H+1} − ξ̂^j_{H+1}‖ > ‖s_0 − ξ̂^j_0‖ − STALL_CLOSING_M`` is waiting for a victim that
        does not come: eq (17)'s distance cost-to-go, blind to heading, ranks staying put above
        any turn that first moves away (in water a vehicle turns at most ≈ 0.058 rad per step,
        and only while it accelerates or brakes), so the vehicle would drift on, stopped, for as
        long as the victim recedes. Its plan becomes the argmin, over the primitives and the
        chosen plan, of the indicator sum (15) plus :func:`planners.objectives.pursuit_time`,
        which charges a stopped, badly oriented end state the steps it needs to turn.

        The escape holds: at the next steps the vehicle's plan is chosen the same way while it
        keeps the same target and a pursuit from its current state needs more than H steps
        (``pursuit_time(s_0) > H``); then the horizon of (18) sees the rescue and the distance
        plan takes over again. Without the hold the two scores alternate (accelerate, brake,
        accelerate, …) and the vehicle chases its victim at half speed. The assignment is kept;
        each vehicle's test and escape use only its own state and target.
        """
        n = belief.n_vehicles
        rows = np.arange(n)
        chosen = table.controls[rows, g].copy()
        paths = table.vehicle_paths[rows, g].copy()
        costs = table.costs[rows, g].copy()
        none = np.zeros(0, dtype=np.int64)
        if not self.config.stall_escape or n == 0:
            return Escapes(chosen, paths, costs, none)
        tp = table.target_paths[g]  # (N, H+2, 2)
        stalled = self._escapes_now(belief, chosen, paths, tp, belief.target_ids[g])
        if stalled.size == 0:
            return Escapes(chosen, paths, costs, none)
        k = stalled.size
        cand = np.concatenate([np.broadcast_to(self._prims, (k, *self._prims.shape)), chosen[stalled, None]], axis=1)
        P, Q, th, v = candidate_paths(belief, belief.vehicles[stalled], cand)
        tx, ty = pair_targets(tp[stalled])
        radius = self._radius(belief)
        r = None if radius is None else radius[g[stalled]].T[:, :, None]
        best = np.argmin(objectives.path_objective(belief, P, Q, th, tx, ty, "pursuit", v, r), axis=1)
        pick = np.arange(k)
        chosen[stalled] = cand[pick, best]
        paths[stalled] = np.stack([P[:, pick, best].T, Q[:, pick, best].T], axis=-1)
        own = objectives.path_objective(belief, P[:, pick, best][:, :, None], Q[:, pick, best][:, :, None],
                                        th[pick, best][:, None], tx, ty, self.config.ectg,
                                        v[pick, best][:, None], r)
        costs[stalled] = own[:, 0]
        return Escapes(chosen, paths, costs, stalled)

    def _escapes_now(self, belief: Belief, chosen: FloatArray, paths: FloatArray, tp: FloatArray,
                     tids: IntArray) -> IntArray:
        """The vehicles that escape this step (:meth:`escape_stalls`): those whose chosen plan
        (N, H, 2), with positions (N, H+1, 2), stalls against its target's path tp (N, H+2, 2),
        and those whose escape holds; remembers them with their target ids ``tids``."""
        n = belief.n_vehicles
        _, _, _, v_end = candidate_paths(belief, belief.vehicles, chosen[:, None])
        d0 = np.hypot(*(belief.vehicles[:, :2] - tp[:, 0]).T)
        d_end = np.hypot(*(paths[:, -1] - tp[:, -1]).T)
        mask = (v_end[:, 0] < STALL_SPEED_MPS) & (d_end > belief.rescue_radius_m) & (d_end > d0 - STALL_CLOSING_M)
        if self._escaping:
            held = np.array([i for i in range(n) if not mask[i] and self._escaping.get(i) == int(tids[i])],
                            dtype=np.int64)
            if held.size:
                s0, t = belief.vehicles[held], tp[held]
                t_now = objectives.pursuit_time(belief, (s0[:, 0], s0[:, 1], s0[:, 2], s0[:, 3]),
                                                (t[:, 0, 0], t[:, 0, 1]),
                                                (t[:, 1, 0] - t[:, 0, 0], t[:, 1, 1] - t[:, 0, 1]))
                mask[held[t_now > self.config.horizon]] = True
        self._escaping = {int(i): int(tids[i]) for i in np.flatnonzero(mask)}
        return np.flatnonzero(mask).astype(np.int64)

    def assign(self, belief: Belief, costs: FloatArray) -> IntArray:
        """The assignment on the pair table (the exact minimiser, spares by ``spare_vehicles``)."""
        return choose_assignment(costs, self.config.spare_vehicles)

    def remember(self, belief: Belief, useq: FloatArray, vehicles: IntArray | None = None) -> None:
        """Keep every pair's plan shifted by one step as next step's warm start."""
        if not self.config.warm_start:
            return
        rows = np.arange(belief.n_vehicles) if vehicles is None else vehicles
        shifted = np.concatenate([useq[:, :, 1:], useq[:, :, -1:]], axis=2)
        ids = [int(t) for t in belief.target_ids]
        if vehicles is None:
            self._warm = {}
        for a, i in enumerate(np.asarray(rows).tolist()):
            for j, t in enumerate(ids):
                self._warm[(i, t)] = shifted[a, j]

    def plan(self, belief: Belief) -> Plan:
        """This step's NBO plan (receding horizon: apply ``controls``, re-plan next step)."""
        n = belief.n_vehicles
        if belief.n_targets == 0:
            return idle_plan(belief, self.config.horizon)
        table = self.optimise_pairs(belief)
        g = self.assign(belief, table.costs)
        esc = self.escape_stalls(belief, table, g)
        table.controls[np.arange(n), g] = esc.controls
        self.remember(belief, table.controls)
        return make_plan(belief, esc.controls, g, table.target_paths, float(esc.costs.sum()),
                         {"pair_costs": table.costs, "stalled": esc.stalled}, esc.paths)


def idle_plan(belief: Belief, horizon: int) -> Plan:
    """Zero controls when no target remains."""
    n = belief.n_vehicles
    traj = rollout(belief.model, belief.vehicles, np.zeros((n, horizon + 1, 2)), belief.depth_ref_m)
    return Plan(controls=scale_controls(belief.model, belief.vehicles, np.zeros((n, 2)), belief.depth_ref_m),
                assignment=np.zeros(n, dtype=np.int64), nominal_paths=traj[..., :2].copy(),
                target_paths=np.zeros((0, horizon + 2, 2)), objective=0.0)


def make_plan(belief: Belief, chosen: FloatArray, g: IntArray, tpaths: FloatArray, objective: float,
              info: dict[str, Any], paths: FloatArray | None = None) -> Plan:
    """The Plan of chosen normalised sequences (N, H, 2): first controls and nominal paths.

    ``paths`` (N, H+1, 2) are the chosen plans' positions ŝ_1 … ŝ_{H+1} when already rolled out
    (:class:`PairTable`); otherwise they are rolled out here (then a zero control).
    """
    n, h = chosen.shape[0], chosen.shape[1]
    nominal = np.empty((n, h + 2, 2))
    nominal[:, 0] = belief.vehicles[:, :2]
    if paths is None:
        seq = np.concatenate([chosen, np.zeros((n, 1, 2))], axis=1)
        nominal[:, 1:] = rollout(belief.model, belief.vehicles, seq, belief.depth_ref_m)[:, 1:, :2]
    else:
        nominal[:, 1:] = paths
    controls = scale_controls(belief.model, belief.vehicles, chosen[:, 0], belief.depth_ref_m)
    return Plan(controls=controls, assignment=g, nominal_paths=nominal,
                target_paths=tpaths, objective=objective,
                info={**info, "normalised_controls": chosen})


register("nbo")(NBOPlanner)

"""Reference NBO solver the way the paper solved it: a gradient NLP solver per assignment.

The paper ran MATLAB ``fmincon`` on objective (18). This module does the same with
``scipy.optimize.minimize(method="SLSQP")`` over the same decision variables as
:mod:`planners.nbo` (normalised controls u_0 … u_{H−1} ∈ [−1, 1]² per vehicle, box bounds) and
the same objective per assignment. The indicator of (15) has zero gradient almost everywhere, so
SLSQP minimises the smooth surrogate (logistic indicator of temperature τ)::

    J̃_i(j, u) = Σ_{k=1}^{H} σ((‖ŝ^i_{k+1} − ξ̂^j_{k+1}‖ − d_thresh) / τ) + ‖ŝ^i_{H+1} − ξ̂^j_{H+1}‖

with forward-difference gradients (as fmincon's default; all 2H+1 points of one gradient in one
batched rollout), from a few starting
sequences; every result is then scored with the exact (18) and the best start kept. For a fixed
assignment (18) is a sum of independent per-vehicle terms, so each vehicle–target pair is solved
on its own and the assignment is chosen on the exact pair table, as in NBO.

Used only by the benchmark and the tests as the peer NBO is compared against; not registered
for episodes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from aavsim import fmath
from aavsim.config import spec
from planners._options import build_config
from planners.assignment import choose_assignment
from planners.base import Belief, Plan
from planners.objectives import ECTG_CHOICES, intercept_time, pair_objective, pair_rollout
from planners.rollout import nominal_targets, rollout, scale_controls

FloatArray = NDArray[np.float64]

#: Starting sequences (normalised (u_f, u_φ), held over the horizon): rest, straight on,
#: straight on turning right, straight on turning left.
_STARTS = ((0.0, 0.0), (1.0, 0.0), (1.0, 0.5), (1.0, -0.5))
#: Forward-difference step of the gradient (normalised control units).
_FD_STEP = 1e-6


@dataclass(frozen=True)
class ReferenceConfig:
    """Settings of the reference solver.

    Attributes:
        horizon: H, number of optimised controls.
        starts: how many of the starting sequences to run per pair (1–4), plus the previous
            plan shifted when ``warm_start``.
        temperature_m: τ of the logistic surrogate of the indicator (m).
        max_iterations: SLSQP iteration limit per start.
        tolerance: SLSQP ``ftol``.
        warm_start: also start from the previous step's plan shifted by one step.
        ectg: the cost-to-go (as :class:`planners.nbo.NBOConfig`).
    """

    horizon: int = spec(6, lo=1, hi=100, why_hi="rollout memory")
    starts: int = spec(4, lo=1, hi=4)
    temperature_m: float = spec(1.0, lo=0.0, lo_open=True)
    max_iterations: int = spec(100, lo=1, hi=100_000, why_hi="planning time")
    tolerance: float = spec(1e-6, lo=0.0, lo_open=True)
    warm_start: bool = True
    ectg: str = spec("distance", choices=ECTG_CHOICES[:2])


class ReferencePlanner:
    """SLSQP reference solver of the NBO objective; same interface as the planners."""

    name = "reference"

    def __init__(self, **options: Any) -> None:
        self.config = build_config(ReferenceConfig, options, self.name)
        self._warm: dict[tuple[int, int], FloatArray] = {}

    def reset(self, rng: np.random.Generator) -> None:
        """Deterministic solver: only forgets the warm start."""
        self._warm = {}

    def _solve_pair(self, belief: Belief, i: int, tpath: FloatArray, warm: FloatArray | None
                    ) -> tuple[float, FloatArray]:
        c = self.config
        h = c.horizon
        vi = np.array([i])
        tp = tpath[None]
        radius, tau = belief.rescue_radius_m, c.temperature_m

        eye = np.vstack([np.zeros(2 * h), _FD_STEP * np.eye(2 * h)])

        def surrogate_batch(x: FloatArray) -> FloatArray:
            d, th, off = pair_rollout(belief, vi, tp, x.reshape(1, -1, h, 2))
            z = np.clip((d[0] - radius) / tau, -50.0, 50.0)
            ctg = d[0, :, -1] if c.ectg == "distance" else intercept_time(belief, d[0, :, -1], th[0], off[0])
            out: FloatArray = np.sum(1.0 / (1.0 + fmath.exp(-z)), axis=-1) + ctg
            return out

        def fun(x: FloatArray) -> tuple[float, FloatArray]:
            # value and forward-difference gradient from one batched rollout
            vals = surrogate_batch(x[None, :] + eye)
            return float(vals[0]), (vals[1:] - vals[0]) / _FD_STEP

        starts = [np.tile(s, (h, 1)) for s in _STARTS[: max(1, min(c.starts, len(_STARTS)))]]
        if warm is not None:
            starts.append(warm)
        best_val, best_u = np.inf, starts[0]
        for x0 in starts:
            res = minimize(fun, x0.ravel(), jac=True, method="SLSQP", bounds=[(-1.0, 1.0)] * (2 * h),
                           options={"maxiter": c.max_iterations, "ftol": c.tolerance})
            u = np.clip(res.x, -1.0, 1.0).reshape(h, 2)
            val = float(pair_objective(belief, vi, tp, u[None, None], c.ectg)[0, 0])
            if val < best_val:
                best_val, best_u = val, u
        return best_val, best_u

    def plan(self, belief: Belief) -> Plan:
        """The reference plan for ``belief`` (slow: one SLSQP run per pair and start)."""
        c = self.config
        h = c.horizon
        n, m = belief.n_vehicles, belief.n_targets
        model, d_ref = belief.model, belief.depth_ref_m
        tpaths = nominal_targets(model, belief.target_means, h + 1)
        if m == 0:
            traj = rollout(model, belief.vehicles, np.zeros((n, h + 1, 2)), d_ref)
            return Plan(controls=np.zeros((n, 2)), assignment=np.zeros(n, dtype=np.int64),
                        nominal_paths=traj[..., :2].copy(), target_paths=tpaths, objective=0.0)
        ids = belief.target_ids
        costs = np.empty((n, m))
        useq = np.empty((n, m, h, 2))
        for i in range(n):
            for j in range(m):
                warm = self._warm.get((i, int(ids[j]))) if c.warm_start else None
                costs[i, j], useq[i, j] = self._solve_pair(belief, i, tpaths[j], warm)
        g = choose_assignment(costs)
        rows = np.arange(n)
        chosen = useq[rows, g]
        if c.warm_start:
            shifted = np.concatenate([useq[:, :, 1:], useq[:, :, -1:]], axis=2)
            self._warm = {(i, int(ids[j])): shifted[i, j] for i in range(n) for j in range(m)}
        traj = rollout(model, belief.vehicles, np.concatenate([chosen, np.zeros((n, 1, 2))], 1),
                       d_ref)
        return Plan(controls=scale_controls(model, belief.vehicles, chosen[:, 0], d_ref),
                    assignment=g, nominal_paths=traj[..., :2].copy(), target_paths=tpaths,
                    objective=float(costs[rows, g].sum()), info={"pair_costs": costs})

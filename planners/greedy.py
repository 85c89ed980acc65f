"""The paper's greedy baseline, eq (22), optimised properly over each vehicle's control box.

Symmetric-distance cost of the nominal positions (eq 22, the second sum over the M targets)::

    J(a) = Σ_i min_j ‖ŝ^i − ξ̂^j‖ + Σ_j min_i ‖ŝ^i − ξ̂^j‖

By eq (19) the position at k+1 does not depend on a_k, so (docs/DESIGN.md) the scored positions are
the first ones the control moves: ŝ^i = position at k+2 under a_k then a zero control, against
the nominal targets ξ̂^j = F² ξ^j (eq 16). With the river current of eq (21) at the fixed
position s^i_{k+1}, ŝ^i = s^i_{k+1} + T v_{k+1}(a)(cos θ_{k+1}(a), sin θ_{k+1}(a)) + T w(s^i_{k+1}).

Optimisation (the min-terms couple the vehicles):

1. a dense grid of normalised controls (u_f, u_φ) ∈ [−1, 1]² per vehicle, scaled to the box
   of the medium the vehicle is in, all vehicles × grid points in one array;
2. coordinate descent over vehicles on the grid (each vehicle's best response to the others'
   current choices, exact), from two starts (nearest-target and stand-alone optimum);
   exact ties (e.g. every braking control of a stopped vehicle scores the same) are broken
   toward the target: the smallest heading error toward the vehicle's nearest target after the
   step, then the smallest |steering| (:func:`heading_tie_key`);
3. local refinement: a finer grid around each vehicle's choice, coordinate descent again,
   repeated with the cell halving.

The result is never worse than any point of the grid with the other vehicles held fixed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim import fmath
from aavsim.config import spec
from planners import objectives
from planners._options import build_config
from planners.base import Belief, Plan, register
from planners.objectives import candidate_paths, kernels
from planners.rollout import nominal_targets, rollout, scale_controls

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class GreedyConfig:
    """Settings of the greedy optimiser.

    Attributes:
        grid_accel: grid points over the normalised acceleration u_f ∈ [−1, 1].
        grid_steer: grid points over the normalised steering u_φ ∈ [−1, 1].
        refine_levels: local refinement rounds (the search cell halves each round).
        refine_points: points per axis of each local refinement grid.
        sweeps: maximum coordinate-descent sweeps over the vehicles per round.
    """

    grid_accel: int = spec(25, lo=2, hi=1000, why_hi="rollout memory")
    grid_steer: int = spec(25, lo=2, hi=1000, why_hi="rollout memory")
    refine_levels: int = spec(4, lo=0, hi=100, why_hi="planning time")
    refine_points: int = spec(7, lo=3, hi=1000, why_hi="rollout memory")
    sweeps: int = spec(8, lo=1, hi=1000, why_hi="planning time")


#: Objective values within this (m) of each other are ties, broken by :func:`heading_tie_key`.
TIE_TOL_M = 1e-9


def _argmin_tie(obj: FloatArray, tie: FloatArray) -> int:
    """Index of the minimum of ``obj``; among ties (within :data:`TIE_TOL_M`), the least ``tie``."""
    near = obj <= obj.min() + TIE_TOL_M
    return int(np.argmin(np.where(near, tie, np.inf)))


def _coordinate_descent(D: FloatArray, tie: FloatArray, idx: IntArray, sweeps: int,
                        Dmin: FloatArray | None = None) -> tuple[IntArray, float]:
    """Minimise eq (22) over one candidate per vehicle.

    Sweeps over the vehicles, each taking its best response to the others' current choices,
    until a sweep changes nothing (or ``sweeps`` sweeps). A vehicle is not re-evaluated when no
    choice has changed since its own last evaluation (the result would be the same), so the
    descent ends as soon as every vehicle has confirmed its choice.

    Args:
        D: (N, G, M) distance of vehicle i's candidate g to target j.
        tie: (N, G) tie-break key of each candidate (lower preferred among equal objectives).
        idx: (N,) starting choice.
        sweeps: maximum sweeps.
        Dmin: ``D.min(axis=2)`` when already computed.

    Returns:
        The choice and its eq (22) value.
    """
    n, m = D.shape[0], D.shape[2]
    idx = idx.copy()
    rows = np.arange(n)
    others = [np.delete(rows, i) for i in range(n)]
    dmin = D.min(axis=2) if Dmin is None else Dmin
    # Σ_j min(D[i, g, j], m_oth[j]) over the targets: with fewer than 8 targets numpy sums a
    # row left to right, so summing the rows of the transposed table gives the same floats
    # (8 or more: pairwise summation, the table is used as it is).
    Dt = np.ascontiguousarray(D.transpose(0, 2, 1)) if m < 8 else None
    no_target = np.full(D.shape[2], np.inf)
    last_change = -1  # position (sweep · N + i) of the last change; −1: none yet
    for s in range(sweeps):
        for i in range(n):
            if s and last_change <= s * n + i - n:
                break  # every vehicle has been evaluated since the last change
            o = others[i]
            if o.shape[0]:
                m_oth = D[o, idx[o]].min(axis=0)
                const = dmin[o, idx[o]].sum()
            else:
                m_oth, const = no_target, 0.0
            if Dt is None:
                closer = np.minimum(D[i], m_oth).sum(axis=1)
            else:
                closer = np.minimum(Dt[i], m_oth[:, None]).sum(axis=0)
            obj = dmin[i] + closer + const
            best = _argmin_tie(obj, tie[i])
            now = idx[i]
            if obj[best] < obj[now] - TIE_TOL_M or (obj[best] <= obj[now] + TIE_TOL_M
                                                     and tie[i, best] < tie[i, now] - 1e-12):
                idx[i] = best
                last_change = s * n + i
        else:
            if last_change < s * n:
                break  # a full sweep without a change
            continue
        break
    cur = D[rows, idx]
    return idx, float(cur.min(axis=1).sum() + cur.min(axis=0).sum())


def heading_tie_key(traj: FloatArray, targets: FloatArray, u: FloatArray) -> FloatArray:
    """Tie-break key of candidates: heading error toward the nearest target, then |steering|.

    ``|wrap(β − θ_{k+1})| + 10⁻³ |u_φ|`` with β the bearing from the candidate's scored position
    (k+2) to its nearest nominal target: among controls with the same eq (22) value (e.g. every
    braking control of a stopped vehicle), the one that leaves the vehicle facing its target,
    and among those the straightest. (Without it the first grid point, full brake with full
    right steering, wins every tie.)

    Args:
        traj: (N, G, 3, 4) states k … k+2 of each candidate.
        targets: (M, 2) nominal target positions at k+2.
        u: (N, G, 2) the normalised candidates.
    """
    pos = traj[:, :, 2, :2]
    d = np.linalg.norm(pos[:, :, None, :] - targets[None, None], axis=-1)
    return _tie_key(pos[..., 0], pos[..., 1], traj[:, :, 1, 3], d, targets, u)


def _tie_key(px: FloatArray, py: FloatArray, th1: FloatArray, d: FloatArray, targets: FloatArray,
             u: FloatArray) -> FloatArray:
    """:func:`heading_tie_key` from the scored positions (N, G), headings θ_{k+1} (N, G) and the
    distances d (N, G, M) to the targets."""
    near = targets[np.argmin(d, axis=2)]  # (N, G, 2)
    bearing = fmath.arctan2(near[..., 1] - py, near[..., 0] - px)
    err = np.abs((bearing - th1 + np.pi) % (2.0 * np.pi) - np.pi)
    out: FloatArray = err + 1e-3 * np.abs(u[..., 1])
    return out


def target_distances(px: FloatArray, py: FloatArray, targets: FloatArray) -> FloatArray:
    """Euclidean distances (..., M) of positions (...) to targets (M, 2), in metres."""
    dx = px[..., None] - targets[:, 0]
    dy = py[..., None] - targets[:, 1]
    out: FloatArray = np.sqrt(dx * dx + dy * dy)
    return out


class GreedyPlanner:
    """Greedy one-step planner of eq (22); see the module docstring."""

    name = "greedy"

    def __init__(self, **options: Any) -> None:
        self.config = build_config(GreedyConfig, options, self.name)
        c = self.config
        uf, up = np.meshgrid(np.linspace(-1.0, 1.0, c.grid_accel),
                             np.linspace(-1.0, 1.0, c.grid_steer), indexing="ij")
        self._grid = np.stack([uf.ravel(), up.ravel()], axis=-1)  # (G, 2)
        r = np.linspace(-1.0, 1.0, c.refine_points)
        lf, lp = np.meshgrid(r, r, indexing="ij")
        self._local = np.stack([lf.ravel(), lp.ravel()], axis=-1)  # (R, 2)

    def reset(self, rng: np.random.Generator) -> None:
        """Greedy is deterministic; the stream is unused."""

    def _candidates(self, belief: Belief, u: FloatArray, tgt: FloatArray
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Candidates u (N, G, 2) then a zero control: distances (N, G, M) of their k+2 positions
        to the targets, tie keys (N, G), and the positions p, q (2, N, G) at k+1, k+2."""
        P, Q, th1, _ = candidate_paths(belief, belief.vehicles, u[:, :, None, :])
        D = target_distances(P[1], Q[1], tgt)
        return D, _tie_key(P[1], Q[1], th1, D, tgt, u), P, Q

    def _descend_compiled(self, belief: Belief, u: FloatArray, tgt: FloatArray, centre: int, period: int
                          ) -> tuple[IntArray, float, FloatArray, FloatArray]:
        """:meth:`_candidates` and the descents of :meth:`optimise` on them by the compiled
        kernels (:func:`planners._compiled.greedy_descent`; ``centre`` < 0: the grid's two
        starts, else a refinement from candidate ``centre``; ``period``: the grid's steering
        points, repeated over the candidates): the choice, its value, and the positions p, q
        (2, N, G) at k+1, k+2."""
        kern = kernels()
        kc = objectives.constants_array(belief.model.constants)
        s0 = np.ascontiguousarray(belief.vehicles, dtype=float)
        u1 = u.reshape(u.shape[0], u.shape[1], 1, 2)
        grid = belief.model.grid
        if grid is None:
            P, SQ, DEP, LOG, th1, _ = kern.rollout_planar(kc, s0, u1, float(belief.depth_ref_m), period)
            fmath.log(LOG, out=LOG)
            Q, D, dy, dx = kern.greedy_targets(kc, s0, SQ, DEP, LOG, P, tgt)
        else:  # a grid terrain: the current moves p too, so one kernel rolls out (p, q)
            P, Q, th1, _ = kern.rollout_grid(kc, grid.layers, grid.geometry, s0, np.ascontiguousarray(u1),
                                             float(belief.depth_ref_m))
            D, dy, dx = kern.nearest_targets(P[1], Q[1], tgt)
        idx, val, found = kern.greedy_descent(D, fmath.arctan2(dy, dx), th1, u, self.config.sweeps, centre)
        assert found
        return idx, val, P, Q

    def _optimise_compiled(self, belief: Belief, tgt: FloatArray) -> tuple[FloatArray, float, FloatArray]:
        """:meth:`optimise` by the compiled kernels (the same floats)."""
        n, c = belief.n_vehicles, self.config
        rows = np.arange(n)
        u = np.broadcast_to(self._grid, (n, *self._grid.shape)).copy()
        best_idx, best_val, P, Q = self._descend_compiled(belief, u, tgt, -1, c.grid_steer)
        u_best = u[rows, best_idx]  # (N, 2)
        pos = np.stack([P[:, rows, best_idx], Q[:, rows, best_idx]], axis=-1).transpose(1, 0, 2)
        half = 1.0 / max(c.grid_accel - 1, c.grid_steer - 1, 1)
        centre = self._local.shape[0] // 2
        refine = kernels().refine_candidates
        for _ in range(c.refine_levels):
            cand = refine(u_best, half, self._local)
            idx, val, P, Q = self._descend_compiled(belief, cand, tgt, centre, c.refine_points)
            if val <= best_val:
                u_best, best_val = cand[rows, idx], val
                pos = np.stack([P[:, rows, idx], Q[:, rows, idx]], axis=-1).transpose(1, 0, 2)
            half *= 0.5
        return u_best, best_val, pos

    def optimise(self, belief: Belief, tgt: FloatArray | None = None
                 ) -> tuple[FloatArray, float, FloatArray]:
        """Normalised controls (N, 2) minimising eq (22), the value reached, and the nominal
        positions (N, 2, 2) at k+1, k+2 under them (``tgt``: the (M, 2) targets at k+2)."""
        n = belief.n_vehicles
        c = self.config
        if tgt is None:
            tgt = nominal_targets(belief.model, belief.target_means, 2)[:, 2]  # (M, 2)
        if objectives.COMPILED:
            return self._optimise_compiled(belief, np.ascontiguousarray(tgt, dtype=float))
        u = np.broadcast_to(self._grid, (n, *self._grid.shape)).copy()
        D, tie, P, Q = self._candidates(belief, u, tgt)
        dmin = D.min(axis=2)
        starts = [dmin, dmin + D.sum(axis=2)]
        best_idx, best_val = None, np.inf
        for s in starts:
            s0 = np.array([_argmin_tie(s[i], tie[i]) for i in range(n)], dtype=np.int64)
            idx, val = _coordinate_descent(D, tie, s0, c.sweeps, dmin)
            if val < best_val:
                best_idx, best_val = idx, val
        assert best_idx is not None
        rows = np.arange(n)
        u_best = u[rows, best_idx]  # (N, 2)
        pos = np.stack([P[:, rows, best_idx], Q[:, rows, best_idx]], axis=-1).transpose(1, 0, 2)
        half = 1.0 / max(c.grid_accel - 1, c.grid_steer - 1, 1)
        centre = np.full(n, self._local.shape[0] // 2, dtype=np.int64)
        for _ in range(c.refine_levels):
            cand = np.clip(u_best[:, None, :] + half * self._local[None], -1.0, 1.0)
            D, tie, P, Q = self._candidates(belief, cand, tgt)
            idx, val = _coordinate_descent(D, tie, centre, c.sweeps)
            if val <= best_val:
                u_best, best_val = cand[rows, idx], val
                pos = np.stack([P[:, rows, idx], Q[:, rows, idx]], axis=-1).transpose(1, 0, 2)
            half *= 0.5
        return u_best, best_val, pos

    def plan(self, belief: Belief) -> Plan:
        """This step's greedy controls, with the nearest-target assignment at k+1."""
        n, m = belief.n_vehicles, belief.n_targets
        model, d_ref = belief.model, belief.depth_ref_m
        tpaths = nominal_targets(model, belief.target_means, 2)
        nominal = np.empty((n, 3, 2))
        nominal[:, 0] = belief.vehicles[:, :2]
        if m == 0:
            u = np.zeros((n, 2))
            value = 0.0
            seq = np.stack([u, np.zeros_like(u)], axis=1)  # (N, 2, 2)
            nominal[:, 1:] = rollout(model, belief.vehicles, seq, d_ref)[:, 1:, :2]
            assignment = np.zeros(n, dtype=np.int64)
        else:
            u, value, nominal[:, 1:] = self.optimise(belief, tpaths[:, 2])
            d1 = np.linalg.norm(nominal[:, 1, None] - tpaths[None, :, 1], axis=-1)
            assignment = np.argmin(d1, axis=1).astype(np.int64)
        controls = scale_controls(model, belief.vehicles, u, d_ref)
        return Plan(controls=controls, assignment=assignment, nominal_paths=nominal,
                    target_paths=tpaths, objective=value, info={"normalised_controls": u})


register("greedy")(GreedyPlanner)

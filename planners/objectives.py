"""The objectives the planners minimise, apart from the optimisers (eqs 15, 17, 18 and 22).

NBO, eq (18), per vehicle–target pair (vehicle i on target j, normalised controls u)::

    J_i(j, u) = Σ_{k=1}^{H} 1{‖ŝ^i_{k+1} − ξ̂^j_{k+1}‖ > d_thresh}  +  ‖ŝ^i_{H+1} − ξ̂^j_{H+1}‖

the indicator sum (15) over the horizon plus the distance cost-to-go (17) (or, as an option, an
intercept-time cost-to-go aware of heading and closing speed, :func:`intercept_time`), with the scored
positions taken one step later than printed: by eq (19) ŝ_{k+1} does not depend on a_k, so each
optimised control a_k is scored at the first position it moves, ŝ_{k+2} (the constant term for
ŝ_1 is dropped). For an assignment g the objective is ``Σ_i J_i(g(i), u^i)``.

Greedy, eq (22): the symmetric distance of the nominal positions one move ahead::

    J(a) = Σ_i min_j ‖ŝ^i − ξ̂^j‖ + Σ_j min_i ‖ŝ^i − ξ̂^j‖
"""

from __future__ import annotations

from functools import lru_cache
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim import fmath
from aavsim.world import KinematicConstants, across_bank, medium_any, medium_kernel, step_normalised_rollout
from planners.base import Belief

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


#: The cost-to-go choices of :func:`pair_objective`.
ECTG_CHOICES = ("distance", "intercept-time", "pursuit")

#: Longest pursuit simulated by the ``pursuit`` cost-to-go (steps of T).
PURSUIT_STEPS = 40
#: Steering gain of the pursuit (normalised steering per radian of heading error).
PURSUIT_GAIN = 3.0
#: Heading error (rad) beyond which the pursuit brakes while turning, above this speed (m/s).
PURSUIT_BRAKE_RAD = np.pi / 4.0
PURSUIT_BRAKE_SPEED_MPS = 0.5
#: Longest lead of the pursuit's aim point (steps ahead of the target's nominal position).
PURSUIT_MAX_LEAD = 0.0


#: Whether the planners' hot paths run the compiled kernels of :mod:`planners._compiled` (the
#: same floats as the numpy reference, which runs when this is false).
COMPILED = True

_KERNELS: list[ModuleType] = []


def compiled_rollout(belief: Belief) -> bool:
    """Whether the rollouts of ``belief`` run the compiled kernels: :data:`COMPILED`, on the
    paper's V (their analytic terrain); a grid terrain runs the world's kernels (its lookups
    compiled in :mod:`aavsim.terrain`)."""
    return COMPILED and belief.model.grid is None


def kernels() -> ModuleType:
    """:mod:`planners._compiled`, imported on first use (importing numba takes a while)."""
    if not _KERNELS:
        from planners import _compiled

        _KERNELS.append(_compiled)
    return _KERNELS[0]


@lru_cache(maxsize=64)
def constants_array(k: KinematicConstants) -> FloatArray:
    """The kernels' view of the step's constants (read-only, cached per world)."""
    out = np.array(k, dtype=float)
    out.setflags(write=False)
    return out


def candidate_paths(belief: Belief, state0: FloatArray, u: FloatArray
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Nominal positions of candidate plans: one batched rollout of eqs (19)/(21).

    Args:
        belief: the current belief (river estimate, world model).
        state0: (V, 4) start states (p, q, v, θ) of the V rolled-out vehicles (or pairs).
        u: (V, C, H, 2) normalised control sequences u_0 … u_{H−1}, then a zero control.

    Returns:
        p, q: (H+1, V, C) positions ŝ_1 … ŝ_{H+1} (m), step-major so that every stored step is
        one contiguous block; the (V, C) final heading θ_{H+1} (rad) and speed v_{H+1} (m/s;
        the last move is under zero control, so θ and v do not change in it).
    """
    if compiled_rollout(belief):
        return _compiled_paths(belief, state0, u)
    grid = belief.model.grid
    if COMPILED and grid is not None:
        out: tuple[FloatArray, FloatArray, FloatArray, FloatArray] = kernels().rollout_grid(
            constants_array(belief.model.constants), grid.layers, grid.geometry,
            np.ascontiguousarray(state0, dtype=float), np.ascontiguousarray(u, dtype=float), float(belief.depth_ref_m))
        return out
    return candidate_paths_numpy(belief, state0, u)


def _planar_rollout(belief: Belief, state0: FloatArray, u: FloatArray) -> tuple[Any, ...]:
    """The first kernel of a compiled rollout (:func:`planners._compiled.rollout_planar`) and
    ``fmath.log`` of the depths (in place): ``(kern, constants, state0, P, SQ, DEP, LOG, θ, v)``
    for the q kernel that follows."""
    kern = kernels()
    kc = constants_array(belief.model.constants)
    s0 = np.ascontiguousarray(state0, dtype=float)
    P, SQ, DEP, LOG, th, v = kern.rollout_planar(kc, s0, np.ascontiguousarray(u, dtype=float),
                                                 float(belief.depth_ref_m))
    fmath.log(LOG, out=LOG)
    return kern, kc, s0, P, SQ, DEP, LOG, th, v


def _compiled_paths(belief: Belief, state0: FloatArray, u: FloatArray
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`candidate_paths` by :func:`planners._compiled.rollout_planar` and
    :func:`~planners._compiled.rollout_q`, with ``fmath.log`` of the depths between them."""
    kern, kc, s0, P, SQ, DEP, LOG, th, v = _planar_rollout(belief, state0, u)
    return P, kern.rollout_q(kc, s0, SQ, DEP, LOG), th, v


def candidate_paths_numpy(belief: Belief, state0: FloatArray, u: FloatArray
                          ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The numpy reference of :func:`candidate_paths` (the world's kernels, step by step)."""
    h = u.shape[2]
    consts, d_ref, grid = belief.model.constants, belief.depth_ref_m, belief.model.grid
    P = np.empty((h + 1, *u.shape[:2]))
    Q = np.empty_like(P)
    p, q, v, th = (state0[:, None, c] for c in range(4))
    if grid is not None:
        p, q, v, th = (np.broadcast_to(a, u.shape[:2]) for a in (p, q, v, th))
    wet = None
    for k in range(h):
        p, q, v, th, wet = step_normalised_rollout(consts, p, q, v, th, u[:, :, k, 0], u[:, :, k, 1], d_ref, grid,
                                                   wet)
        P[k], Q[k] = p, q
    # the last move, under zero control: only the position changes (eqs 19/21 with f = 0)
    if grid is None:
        wet_h, w = medium_kernel(consts, p, d_ref)
    else:
        wet_h, wx, wy = medium_any(consts, grid, p, q, d_ref)
    v = across_bank(consts, v, wet_h, wet)
    vT = v * consts.step_s
    if grid is None:
        p = p + vT * np.cos(th)
        q = q + vT * np.sin(th)
        q -= w * consts.step_s
    else:
        p, q = p + vT * np.cos(th) + wx * consts.step_s, q + vT * np.sin(th) + wy * consts.step_s
    P[h], Q[h] = p, q
    return P, Q, th, v


def path_objective(belief: Belief, P: FloatArray, Q: FloatArray, th: FloatArray, tx: FloatArray,
                   ty: FloatArray, ectg: str = "distance", v: FloatArray | None = None,
                   radius: FloatArray | None = None) -> FloatArray:
    """Exact J_i of rolled-out candidates against nominal target paths.

    Args:
        belief: the current belief.
        P, Q: (H+1, ...) positions ŝ_1 … ŝ_{H+1} from :func:`candidate_paths` (m).
        th: final headings θ_{H+1}, broadcasting with ``P[0]`` (rad).
        tx, ty: (H+2, ...) nominal target positions ξ̂_0 … ξ̂_{H+1}, broadcasting with ``P`` (m).
        ectg: the cost-to-go, see :func:`pair_objective`.
        v: final speeds like ``th`` (m/s), needed by ``ectg="pursuit"``.
        radius: (H+2, ...) the indicator's radius per target and step, like ``tx`` (m); None:
            d_thresh (eq 15).

    Returns:
        The indicator count (15) over ŝ_2 … ŝ_{H+1} plus the cost-to-go, shape of ``P[0]``
        broadcast with the targets.
    """
    d = np.hypot(P[1:] - tx[2:], Q[1:] - ty[2:])
    count = (d > (belief.rescue_radius_m if radius is None else radius[2:])).sum(axis=0)
    if ectg == "distance":
        out: FloatArray = count + d[-1]
        return out
    if ectg == "pursuit":
        if v is None:
            raise ValueError("the pursuit cost-to-go needs the final speeds v")
        return count + pursuit_time(belief, (P[-1], Q[-1], v, th), (tx[-1], ty[-1]),
                                    (tx[-1] - tx[-2], ty[-1] - ty[-2]))
    offset = np.stack([tx[-1] - P[-1], ty[-1] - Q[-1]], axis=-1)
    return count + intercept_time(belief, d[-1], th, offset)


@lru_cache(maxsize=16)
def _one_radius(radius_m: float) -> FloatArray:
    """The (1, 1, 1) radius array of :func:`distance_objective` (read-only, cached)."""
    out = np.full((1, 1, 1), radius_m)
    out.setflags(write=False)
    return out


def distance_objective(belief: Belief, P: FloatArray, Q: FloatArray, tx: FloatArray, ty: FloatArray,
                       radius: FloatArray | None = None) -> FloatArray:
    """:func:`path_objective` with eq (17)'s distance cost-to-go for rows of candidates against
    rows of targets: P, Q (H+1, V, C); tx, ty, radius (H+2, B, T) with B = V (row v against its
    own T targets) or B = 1 (every row against the same T); returns (V, T, C)."""
    if COMPILED:
        r = _one_radius(belief.rescue_radius_m) if radius is None else np.ascontiguousarray(radius)
        out: FloatArray = kernels().distance_objective(P, Q, np.ascontiguousarray(tx), np.ascontiguousarray(ty), r)
        return out
    return path_objective(belief, P[:, :, None], Q[:, :, None], np.zeros(()), tx[..., None], ty[..., None],
                          radius=None if radius is None else radius[..., None])


def paths_and_distance(belief: Belief, state0: FloatArray, u: FloatArray, tx: FloatArray, ty: FloatArray,
                       radius: FloatArray | None = None) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`candidate_paths` then :func:`distance_objective`: the (V, T, C) objectives and the
    positions p, q (H+1, V, C) (compiled: two kernels with ``fmath.log`` between them)."""
    if not compiled_rollout(belief):
        P, Q, _, _ = candidate_paths(belief, state0, u)
        return distance_objective(belief, P, Q, tx, ty, radius), P, Q
    kern, kc, s0, P, SQ, DEP, LOG, _, _ = _planar_rollout(belief, state0, u)
    r = _one_radius(belief.rescue_radius_m) if radius is None else np.ascontiguousarray(radius)
    Q, out = kern.q_and_distance(kc, s0, SQ, DEP, LOG, P, np.ascontiguousarray(tx), np.ascontiguousarray(ty), r)
    return out, P, Q


def pair_targets(target_paths: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(P, H+2, 2) per-pair target paths as the (H+2, P, 1) ``tx, ty`` of :func:`path_objective`."""
    return target_paths[:, :, 0].T[:, :, None], target_paths[:, :, 1].T[:, :, None]


def pair_rollout(belief: Belief, vehicle_idx: IntArray, target_paths: FloatArray,
                 u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Nominal vehicle–target distances of candidate plans and the final vehicle states.

    Args:
        belief: the current belief (vehicle states, river estimate, world model).
        vehicle_idx: (P,) vehicle of each pair.
        target_paths: (P, H+2, 2) nominal target positions ξ̂_0 … ξ̂_{H+1} of each pair's target.
        u: (P, C, H, 2) normalised control sequences u_0 … u_{H−1}.

    Returns:
        (P, C, H) distances ‖ŝ_{k+1} − ξ̂_{k+1}‖, k = 1 … H, in metres; the (P, C) final heading
        θ_{H+1} (rad); and the (P, C, 2) offset ξ̂_{H+1} − ŝ_{H+1} (m).
    """
    # s_1 does not depend on u_0; s_2 … s_{H+1} are scored
    P, Q, th, _ = candidate_paths(belief, belief.vehicles[vehicle_idx], u)
    tx, ty = pair_targets(target_paths)
    d = np.hypot(P[1:] - tx[2:], Q[1:] - ty[2:])
    offset = np.stack([tx[-1] - P[-1], ty[-1] - Q[-1]], axis=-1)
    return np.moveaxis(d, 0, -1), th, offset


def pair_distances(belief: Belief, vehicle_idx: IntArray, target_paths: FloatArray,
                   u: FloatArray) -> FloatArray:
    """The (P, C, H) distances of :func:`pair_rollout` (the last one is eq 17's cost-to-go)."""
    return pair_rollout(belief, vehicle_idx, target_paths, u)[0]


def intercept_time(belief: Belief, distance_m: FloatArray, heading_rad: FloatArray,
                   offset_m: FloatArray) -> FloatArray:
    """Heading- and closing-speed-aware cost-to-go, in steps of T.

    ``t = max(d − d_thresh, 0) / (v_max,water T) + |wrap(β − θ)| / ω_water``: the time to close the
    distance at the water speed cap plus the time to turn onto the bearing β of the target at the
    fastest turn of eq (19) in water, ``ω = 2 f_max T² L sin φ_max / (W² + L²)`` per step.
    """
    k = belief.model.constants
    bearing = fmath.arctan2(offset_m[..., 1], offset_m[..., 0])
    err = np.abs((bearing - heading_rad + np.pi) % (2.0 * np.pi) - np.pi)
    omega = k.turn_gain_s2pm * k.accel_water_mps2 * np.sin(k.steer_water_rad) * k.turn_factor_water
    close = np.maximum(distance_m - belief.rescue_radius_m, 0.0) / (k.speed_water_mps * k.step_s)
    out: FloatArray = close + err / omega
    return out


def pursuit_time(belief: Belief, state: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
                 target: tuple[FloatArray, FloatArray], velocity: tuple[FloatArray, FloatArray]
                 ) -> FloatArray:
    """Pursuit cost-to-go: the steps a simple pursuit needs from the end of the plan, in steps.

    From the plan's final nominal state (p, q, v, θ) the vehicle drives at full throttle and
    steers toward the target's nominal position ``min(d / v_max,water, PURSUIT_MAX_LEAD)`` steps
    ahead (the lead is 0 by default: the vehicle and the victim drift with the same current, so
    pursuing the victim's present position is the intercept course in the water's frame), with
    normalised steering ``u_φ = −clip(g · wrap(β − θ), −1, 1)`` (g = :data:`PURSUIT_GAIN`; eq 19
    turns clockwise for positive steering under drive); facing more than
    :data:`PURSUIT_BRAKE_RAD` away above :data:`PURSUIT_BRAKE_SPEED_MPS`, it brakes while turning
    (braking turns the other way). On the planner's kinematic model; the target moves on at its
    nominal velocity. The cost is the (linearly interpolated) step at which the distance first
    falls to d_thresh; after :data:`PURSUIT_STEPS` steps without, that many plus the remaining
    distance at the water speed cap. Unlike eq (17) it charges a badly oriented or stopped end
    state the time it really needs to turn (0.058 rad per step in water).

    Compiled (:func:`planners._compiled.pursuit_time`, one element at a time) unless
    ``COMPILED`` is false; :func:`pursuit_time_numpy` is the reference it is tested bit-identical
    against.

    Args:
        belief: the current belief (river estimate, world model, rescue radius).
        state: final (p, q, v, θ), broadcasting with each other and the target (m, m/s, rad).
        target: the target's nominal position (x, y) at the same time (m).
        velocity: the target's nominal velocity (m per step).
    """
    if compiled_rollout(belief):
        shape = np.broadcast_shapes(*(np.shape(a) for a in (*state, *target, *velocity)))
        flat = [np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), shape)).ravel()
                for a in (*state, *target, *velocity)]
        out: FloatArray = kernels().pursuit_time(
            constants_array(belief.model.constants), float(belief.depth_ref_m), float(belief.rescue_radius_m),
            *flat, PURSUIT_STEPS, PURSUIT_GAIN, PURSUIT_BRAKE_RAD, PURSUIT_BRAKE_SPEED_MPS, PURSUIT_MAX_LEAD)
        return out.reshape(shape)
    return pursuit_time_numpy(belief, state, target, velocity)


def pursuit_time_numpy(belief: Belief, state: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
                       target: tuple[FloatArray, FloatArray], velocity: tuple[FloatArray, FloatArray]
                       ) -> FloatArray:
    """The numpy reference of :func:`pursuit_time` (all elements step by step together)."""
    k, d_ref, r = belief.model.constants, belief.depth_ref_m, belief.rescue_radius_m
    shape = np.broadcast_shapes(*(np.shape(a) for a in (*state, *target, *velocity)))
    p, q, v, th = (np.broadcast_to(a, shape).copy() for a in state)
    tx, ty = target
    vx, vy = velocity
    close_step = k.speed_water_mps * k.step_s
    prev = np.hypot(p - tx, q - ty)
    done = prev <= r
    t = np.zeros(shape)
    wet = None
    for step in range(1, PURSUIT_STEPS + 1):
        lead = (step - 1) + np.minimum(prev / close_step, PURSUIT_MAX_LEAD)
        err = fmath.arctan2(ty + vy * lead - q, tx + vx * lead - p) - th
        err = (err + np.pi) % (2.0 * np.pi) - np.pi
        steer = np.clip(PURSUIT_GAIN * err, -1.0, 1.0)
        # facing away and moving: brake while steering (eq 19 turns the other way under braking)
        brake = (np.abs(err) > PURSUIT_BRAKE_RAD) & (v > PURSUIT_BRAKE_SPEED_MPS)
        p, q, v, th, wet = step_normalised_rollout(k, p, q, v, th, np.where(brake, -1.0, 1.0),
                                                   np.where(brake, steer, -steer), d_ref, belief.model.grid, wet)
        d = np.hypot(p - (tx + vx * step), q - (ty + vy * step))
        hit = ~done & (d <= r)
        frac = np.clip((prev - r) / np.maximum(prev - d, 1e-9), 0.0, 1.0)
        t = np.where(hit, step - 1 + frac, t)
        done |= hit
        prev = d
        if done.all():
            return t
    res: FloatArray = np.where(done, t, PURSUIT_STEPS + (prev - r) / close_step)
    return res


#: The indicator radius choices of :func:`indicator_radius`.
RADIUS_CHOICES = ("nominal", "confident")


def indicator_radius(belief: Belief, steps: int, z: float = 1.0) -> FloatArray:
    """Indicator radius per target and step that accounts for the track's uncertainty, (M, steps+1).

    ``r_k = max(d_thresh − z σ_k, d_thresh / 2)`` with σ_k the largest standard deviation of the
    predicted position, ``Σ_k = F^k Σ_0 F^kᵀ`` (the belief's covariance carried by eq 5's F without
    process noise, position block): a step counts as "within reach" in (15) only when the vehicle
    would be within d_thresh of most of the victim's likely positions, not just of its mean.
    """
    from aavsim.world import target_transition

    F = target_transition(belief.model.step_s)
    cov = np.asarray(belief.target_covs, dtype=float)
    out = np.empty((cov.shape[0], steps + 1))
    for k in range(steps + 1):
        pp = cov[:, 0, 0]
        qq = cov[:, 2, 2]
        pq = cov[:, 0, 2]
        half = 0.5 * (pp + qq)
        lam = half + np.sqrt(np.maximum(half * half - (pp * qq - pq * pq), 0.0))
        out[:, k] = np.maximum(belief.rescue_radius_m - z * np.sqrt(lam), 0.5 * belief.rescue_radius_m)
        cov = F @ cov @ F.T
    return out


def pair_objective(belief: Belief, vehicle_idx: IntArray, target_paths: FloatArray,
                   u: FloatArray, ectg: str = "distance") -> FloatArray:
    """Exact J_i(j, u): the indicator count (15) plus the cost-to-go, shape (P, C).

    ``ectg="distance"`` is eq (17), the final distance in metres (the paper's); ``"intercept-time"``
    is :func:`intercept_time` and ``"pursuit"`` :func:`pursuit_time`, both in steps. Arguments
    otherwise as :func:`pair_rollout`.
    """
    P, Q, th, v = candidate_paths(belief, belief.vehicles[vehicle_idx], u)
    return path_objective(belief, P, Q, th, *pair_targets(target_paths), ectg, v)


def symmetric_distance(positions: FloatArray, targets: FloatArray) -> float:
    """Eq (22) for vehicle positions (N, 2) and target positions (M, 2), metres."""
    if targets.shape[0] == 0 or positions.shape[0] == 0:
        return 0.0
    d = np.linalg.norm(positions[:, None, :] - targets[None, :, :], axis=-1)
    return float(d.min(axis=1).sum() + d.min(axis=0).sum())

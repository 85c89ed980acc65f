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

import numpy as np
from numpy.typing import NDArray

from aavsim.world import medium_kernel, step_normalised_kernel
from planners.base import Belief

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


#: The cost-to-go choices of :func:`pair_objective`.
ECTG_CHOICES = ("distance", "intercept-time")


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
    s0 = belief.vehicles[vehicle_idx]
    h = u.shape[2]
    model, d_ref = belief.model, belief.depth_ref_m
    consts = model.constants
    p, q, v, th = (s0[:, None, c] for c in range(4))
    # s_1 does not depend on u_0: step once, then score s_2 … s_{H+1}.
    p, q, v, th = step_normalised_kernel(consts, p, q, v, th, u[:, :, 0, 0], u[:, :, 0, 1], d_ref)
    out = np.empty((*u.shape[:2], h))
    tx, ty = target_paths[:, :, 0, None], target_paths[:, :, 1, None]  # (P, H+2, 1)
    for k in range(1, h):
        p, q, v, th = step_normalised_kernel(consts, p, q, v, th, u[:, :, k, 0], u[:, :, k, 1], d_ref)
        out[:, :, k - 1] = np.hypot(p - tx[:, k + 1], q - ty[:, k + 1])
    # the last move, under zero control: only the position changes (eqs 19/21 with f = 0)
    _, w = medium_kernel(consts, p, d_ref)
    vT = v * consts.step_s
    p = p + vT * np.cos(th)
    q = q + vT * np.sin(th)
    q -= w * consts.step_s
    out[:, :, h - 1] = np.hypot(p - tx[:, h + 1], q - ty[:, h + 1])
    offset = np.stack([tx[:, h + 1] - p, ty[:, h + 1] - q], axis=-1)
    return out, th, offset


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
    bearing = np.arctan2(offset_m[..., 1], offset_m[..., 0])
    err = np.abs((bearing - heading_rad + np.pi) % (2.0 * np.pi) - np.pi)
    omega = k.turn_gain_s2pm * k.accel_water_mps2 * np.sin(k.steer_water_rad)
    close = np.maximum(distance_m - belief.rescue_radius_m, 0.0) / (k.speed_water_mps * k.step_s)
    out: FloatArray = close + err / omega
    return out


def pair_objective(belief: Belief, vehicle_idx: IntArray, target_paths: FloatArray,
                   u: FloatArray, ectg: str = "distance") -> FloatArray:
    """Exact J_i(j, u): the indicator count (15) plus the cost-to-go, shape (P, C).

    ``ectg="distance"`` is eq (17), the final distance in metres (the paper's); ``"intercept-time"``
    is :func:`intercept_time`, in steps. Arguments otherwise as :func:`pair_rollout`.
    """
    d, th, offset = pair_rollout(belief, vehicle_idx, target_paths, u)
    count = (d > belief.rescue_radius_m).sum(axis=-1)
    if ectg == "distance":
        out: FloatArray = count + d[..., -1]
        return out
    return count + intercept_time(belief, d[..., -1], th, offset)


def symmetric_distance(positions: FloatArray, targets: FloatArray) -> float:
    """Eq (22) for vehicle positions (N, 2) and target positions (M, 2), metres."""
    if targets.shape[0] == 0 or positions.shape[0] == 0:
        return 0.0
    d = np.linalg.norm(positions[:, None, :] - targets[None, :, :], axis=-1)
    return float(d.min(axis=1).sum() + d.min(axis=0).sum())

"""Shared helpers of the planners: a fast vectorised kinematic rollout and the nominal belief.

The rollout is eqs (19)/(21) of :mod:`aavsim.world` with controls given in *normalised* units
``u = (u_f, u_φ) ∈ [−1, 1]²``, scaled at every step by the control box of the medium the vehicle
is in at that step::

    f = u_f · f_max(medium(s_k)),   φ = u_φ · φ_max(medium(s_k))

so every control a planner produces is inside the land/water bounds by construction. The step
itself is inlined (no intermediate clipping) for speed; it equals
:meth:`aavsim.world.WorldModel.step_vehicles` on the scaled controls (tested).

Nominal belief (eq 16): targets evolve by ``ξ_{k+1} = F ξ_k`` (zero noise) and the river
reference depth stays at its estimate (the zero-noise random walk eq (4)).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aavsim.world import WorldModel, target_transition

FloatArray = NDArray[np.float64]


def medium_limits(model: WorldModel) -> FloatArray:
    """``[[f_max, φ_max, v_max]_land, [..]_water]`` (m/s², rad, m/s), shape (2, 3)."""
    lnd, wat = model.vehicle.land, model.vehicle.water
    return np.array([[lnd.max_accel_mps2, lnd.max_steer_rad, lnd.max_speed_mps],
                     [wat.max_accel_mps2, wat.max_steer_rad, wat.max_speed_mps]])


@lru_cache(maxsize=64)
def model_constants(model: WorldModel) -> tuple[float, ...]:
    """Scalars of the step, cached per (frozen, hashable) model."""
    ter, riv, veh = model.terrain, model.river, model.vehicle
    lim = medium_limits(model)
    T = model.step_s
    L, W = veh.wheelbase_m, veh.track_m
    return (ter.slope_west, ter.slope_east, riv.c1_mps, riv.c2, lim[0, 0], lim[1, 0],
            lim[0, 1], lim[1, 1], lim[0, 2], lim[1, 2], T, 2.0 * T * T * L / (W * W + L * L))


def step_normalised(model: WorldModel, p: FloatArray, q: FloatArray, v: FloatArray,
                    th: FloatArray, uf: ArrayLike, uphi: ArrayLike, d_ref: float
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """One kinematic step (eqs 19/21) of arrays of vehicles under normalised controls.

    Args:
        model: the planner's world model.
        p, q: positions (m); v: speed (m/s); th: heading (rad); any common shape.
        uf, uphi: normalised controls in [−1, 1], broadcasting with ``p``.
        d_ref: nominal river reference depth (m).

    Returns:
        The next ``(p, q, v, θ)``.
    """
    return step_fast(model_constants(model), p, q, v, th, uf, uphi, d_ref)


def step_fast(consts: tuple[float, ...], p: FloatArray, q: FloatArray, v: FloatArray,
              th: FloatArray, uf: ArrayLike, uphi: ArrayLike, d_ref: float
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`step_normalised` with the model's scalars from :func:`model_constants`."""
    sw, se, c1, c2, fl, fw, pl, pw, vl, vw, T, kturn = consts
    z = np.abs(p) * sw if sw == se else np.where(p < 0.0, -sw * p, se * p)
    depth = d_ref - z
    wet = depth > 0.0
    # eq (1) with the clip at 0; 0 on land (depth <= 0)
    w = np.log(np.maximum(depth, 1e-300))
    w += c2
    w *= c1
    np.maximum(w, 0.0, out=w)
    w *= wet
    f = np.multiply(uf, np.where(wet, fw, fl))
    phi = np.multiply(uphi, np.where(wet, pw, pl))
    vT = v * T
    p1 = p + vT * np.cos(th)
    q1 = q + vT * np.sin(th)
    q1 -= w * T
    v1 = v + f * T * np.cos(phi)
    np.minimum(np.maximum(v1, 0.0, out=v1), np.where(wet, vw, vl), out=v1)
    th1 = th - kturn * f * np.sin(phi)
    return p1, q1, v1, th1


def scale_controls(model: WorldModel, state: ArrayLike, u: ArrayLike, d_ref: float) -> FloatArray:
    """Physical ``(f, φ)`` (m/s², rad) of normalised controls ``u`` (..., 2) at states (..., 4)."""
    b = model.control_bounds(state, d_ref)
    return np.asarray(u, dtype=float) * b[..., :2]


def rollout(model: WorldModel, state0: ArrayLike, u: ArrayLike, d_ref: float) -> FloatArray:
    """Nominal vehicle trajectory under normalised control sequences.

    Args:
        model: the planner's world model.
        state0: (..., 4) start states (p, q, v, θ).
        u: (..., H, 2) normalised control sequences, broadcasting with ``state0[..., None, :]``.
        d_ref: nominal river reference depth (m).

    Returns:
        (..., H+1, 4) states s_0 … s_H.
    """
    s0 = np.asarray(state0, dtype=float)
    uu = np.asarray(u, dtype=float)
    h = uu.shape[-2]
    shape = np.broadcast_shapes(s0.shape[:-1], uu.shape[:-2])
    out = np.empty((*shape, h + 1, 4))
    p, q, v, th = (np.broadcast_to(s0[..., c], shape) for c in range(4))
    out[..., 0, 0], out[..., 0, 1], out[..., 0, 2], out[..., 0, 3] = p, q, v, th
    consts = model_constants(model)
    for k in range(h):
        p, q, v, th = step_fast(consts, p, q, v, th, uu[..., k, 0], uu[..., k, 1], d_ref)
        out[..., k + 1, 0], out[..., k + 1, 1], out[..., k + 1, 2], out[..., k + 1, 3] = p, q, v, th
    return out


def nominal_targets(model: WorldModel, means: ArrayLike, steps: int) -> FloatArray:
    """Eq (16): zero-noise target positions ξ̂_0 … ξ̂_steps, shape (M, steps+1, 2) in metres."""
    x = np.asarray(means, dtype=float)
    F = target_transition(model.step_s)
    out = np.empty((x.shape[0], steps + 1, 2))
    cur = x
    out[:, 0] = cur[:, [0, 2]]
    for k in range(steps):
        cur = cur @ F.T
        out[:, k + 1] = cur[:, [0, 2]]
    return out

"""The planners' nominal model: vectorised kinematic rollouts and the nominal belief (eq 16).

The rollout is eqs (19)/(21) of :mod:`aavsim.world` (its kernels, not a copy) with controls given
in *normalised* units ``u = (u_f, u_φ) ∈ [−1, 1]²``, scaled at every step by the control box of the
medium the vehicle is in at that step::

    f = u_f · f_max(medium(s_k)),   φ = u_φ · φ_max(medium(s_k))

so every control a planner produces is inside the land/water bounds by construction.

Nominal belief (eq 16): targets evolve by ``ξ_{k+1} = F ξ_k`` (zero noise) and the river
reference depth stays at its estimate (the zero-noise random walk eq (4)).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aavsim.world import (
    KinematicConstants,
    WorldModel,
    medium_any,
    medium_kernel,
    step_normalised_kernel,
    step_normalised_rollout,
    target_transition,
)

FloatArray = NDArray[np.float64]

__all__ = ["TARGET_MOTIONS", "KinematicConstants", "nominal_targets", "rollout", "scale_controls", "step_fast",
           "step_normalised"]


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
    return step_normalised_kernel(model.constants, p, q, v, th, uf, uphi, d_ref, model.grid)


#: :func:`step_normalised` with the model's :class:`~aavsim.world.KinematicConstants` given.
step_fast = step_normalised_kernel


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
    consts = model.constants
    wet = None
    for k in range(h):
        p, q, v, th, wet = step_normalised_rollout(consts, p, q, v, th, uu[..., k, 0], uu[..., k, 1], d_ref,
                                                   model.grid, wet)
        out[..., k + 1, 0], out[..., k + 1, 1], out[..., k + 1, 2], out[..., k + 1, 3] = p, q, v, th
    return out


@lru_cache(maxsize=8)
def _transition_t(step_s: float) -> FloatArray:
    """Fᵀ of eq (5) (read-only, cached: the nominal belief applies it every planning step)."""
    out = np.ascontiguousarray(target_transition(step_s).T)
    out.setflags(write=False)
    return out


#: The victims' nominal motion choices of :func:`nominal_targets`.
TARGET_MOTIONS = ("constant-velocity", "current")


def nominal_targets(model: WorldModel, means: ArrayLike, steps: int, motion: str = "constant-velocity",
                    d_ref: float | None = None) -> FloatArray:
    """Nominal (zero-noise) target positions ξ̂_0 … ξ̂_steps, shape (M, steps+1, 2) in metres.

    ``motion="constant-velocity"`` is eq (16) with eq (5)'s F: ``ξ̂_{k+1} = F ξ̂_k`` (the paper's).
    ``"current"`` advects each victim by the planner's river model at the estimated reference depth
    ``d_ref``: ``(p, q)_{k+1} = (p, q)_k + T · (w^x, w^y)(p_k, q_k)`` with eq (1)'s current
    ``(0, −w)`` (a victim on dry ground stays put).
    """
    x = np.asarray(means, dtype=float)
    out = np.empty((x.shape[0], steps + 1, 2))
    out[:, 0] = x[:, ::2]  # (p, q)
    if motion == "current":
        if d_ref is None:
            raise ValueError("target motion 'current' needs the reference depth d_ref")
        k = model.drift_constants
        pos = out[:, 0].copy()
        for s in range(steps):
            if model.grid is None:
                _, w = medium_kernel(k, pos[:, 0], d_ref)
                pos[:, 1] -= w * k.step_s
            else:
                _, wx, wy = medium_any(k, model.grid, pos[:, 0], pos[:, 1], d_ref)
                pos[:, 0] += wx * k.step_s
                pos[:, 1] += wy * k.step_s
            out[:, s + 1] = pos
        return out
    Ft = _transition_t(model.step_s)
    cur = x
    for s in range(steps):
        cur = cur @ Ft
        out[:, s + 1] = cur[:, ::2]
    return out

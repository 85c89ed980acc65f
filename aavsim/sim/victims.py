"""Victims moved in numpy, for the ``paper`` and ``current`` victim factors.

Both draw their noise from the world stream in the same amount and order (one standard normal
per state component per victim per step, eq 5's draws, before the river's eq 4 draw), so for a
seed the river walks the same whichever of the two moves the victims.

``paper`` (eq 5): the constant-velocity model with white-noise acceleration q_a::

    ξ_{k+1} = F ξ_k + w_k,   w_k ~ N(0, Q(q_a, T))

``current``: carried by the true surface current c(p, q, d_ref) (eq 1,
:func:`aavsim.world.current_velocity`) plus the turbulent perturbation u of
:class:`aavsim.drift.Turbulence` (the process the MuJoCo victims follow)::

    (p, q)_{k+1} = (p, q)_k + (c((p, q)_k, d_ref) + u_k)·T
    u_{k+1}      = a·u_k + sqrt(q_a·τ/2·(1 − a²))·ξ_k,   a = exp(−T/τ)

with ξ_k the velocity components of the step's eq (5) draws; the reported velocity is
c((p, q)_{k+1}, d_ref) + u_{k+1}. In both, a victim strands on dry land
(:func:`aavsim.sim.truth.strand_on_land`) and a victim no longer in the problem is frozen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario, TerrainConfig
from aavsim.drift import Turbulence

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class NumpyVictims(Protocol):
    """Victims moved outside any physics scene.

    Attributes:
        terrain: the valley they move in.
    """

    terrain: TerrainConfig

    def states(self) -> FloatArray:
        """(M, 4) true (p_m, ṗ_mps, q_m, q̇_mps)."""
        ...

    def step(self, active: BoolArray, d_ref_m: float, rng: np.random.Generator) -> None:
        """Advance one period T under the river level ``d_ref_m`` at its start."""


def strand_on_land(model: world.WorldModel, before: FloatArray, after: FloatArray,
                   d_ref: float) -> FloatArray:
    """Victims do not walk on land: they move only while they are in the water.

    The constant-velocity model (5) lets a drifting victim's velocity random-walk until it
    leaves the river sideways and keeps going over dry ground. Physically it strands at the bank:
    a victim whose new position is dry keeps that position with zero velocity, and one that is
    already on dry land stays put (it floats off again if the river rises over it). The MuJoCo
    world does the same through bed contact.
    """
    dry_before = ~world.in_river(model.terrain, before[:, world.TP], before[:, world.TQ], d_ref)
    dry_after = ~world.in_river(model.terrain, after[:, world.TP], after[:, world.TQ], d_ref)
    out = after.copy()
    out[dry_after, world.TPD] = 0.0
    out[dry_after, world.TQD] = 0.0
    stay = before.copy()
    stay[:, [world.TPD, world.TQD]] = 0.0
    return np.where(dry_before[:, None], stay, out)


@dataclass(frozen=True)
class Eq5Step:
    """:func:`aavsim.world.target_step` with its matrices built once per episode, the same bits.

    ``target_step`` computes ``x Fᵀ + rng.multivariate_normal(0, Q, size)`` and numpy's
    ``multivariate_normal`` (``method="svd"``) draws ``ξ = rng.standard_normal((…, 4))`` and
    returns ``0 + ξ (U √s)ᵀ`` with ``U, s`` the SVD of Q; F, Q and that factor depend only on
    T and q_a, so this keeps them instead of rebuilding them (and the SVD) every period. The
    draws and the arithmetic are the same (``tests/test_victims.py`` compares the bits).

    Attributes:
        transition: F of eq (5).
        factor: ``U √s`` of Q = U_targ's SVD, ``None`` without noise (q_a = 0).
    """

    transition: FloatArray
    factor: FloatArray | None

    @classmethod
    def of(cls, step_s: float, accel_noise_m2ps3: float) -> Eq5Step:
        """The step for period ``step_s`` and noise density ``accel_noise_m2ps3``."""
        factor = None
        if accel_noise_m2ps3 > 0.0:
            u, s, _ = np.linalg.svd(world.target_process_noise(step_s, accel_noise_m2ps3).astype(np.double))
            factor = u * np.sqrt(s)
        return cls(world.target_transition(step_s), factor)

    def __call__(self, state: FloatArray, rng: np.random.Generator) -> FloatArray:
        """Eq (5) for states (…, 4), drawing from ``rng`` as ``target_step`` does."""
        x = np.asarray(state, dtype=float)
        out: FloatArray = x @ self.transition.T
        if self.factor is not None:
            xi = rng.standard_normal([*x.shape[:-1], 4]).reshape(-1, 4)
            noise = np.zeros(4) + xi @ self.factor.T
            out = out + noise.reshape(x.shape)
        return out


class PaperVictims:
    """Eq (5) victims (the ``paper`` factor), starting with the local current's velocity."""

    def __init__(self, scenario: Scenario, d_ref_m: float) -> None:
        self._s = scenario
        self.terrain = scenario.terrain
        self._model = world.WorldModel.truth(scenario)
        self._x = world.initial_target_states(scenario, d_ref_m)
        self._eq5 = Eq5Step.of(scenario.episode.step_s, scenario.target_motion.accel_noise_m2ps3)

    def states(self) -> FloatArray:
        return self._x.copy()

    def step(self, active: BoolArray, d_ref_m: float, rng: np.random.Generator) -> None:
        # Noise is drawn for every victim, active or not, so the world stream's draws never
        # depend on what the planner did.
        moved = self._eq5(self._x, rng)
        moved = strand_on_land(self._model, self._x, moved, d_ref_m)
        self._x = np.where(np.asarray(active)[:, None], moved, self._x)


class CurrentVictims:
    """Victims carried by the true current plus turbulence (the ``current`` factor).

    Args:
        scenario: the scenario (terrain, river, q_a = ``target_motion.accel_noise_m2ps3``).
        d_ref_m: the river level at the start.
        turbulence: the perturbation's parameters (default: q_a of the scenario and the
            default correlation time of :mod:`aavsim.drift`).
    """

    def __init__(self, scenario: Scenario, d_ref_m: float, turbulence: Turbulence | None = None) -> None:
        self._s = scenario
        self.terrain = scenario.terrain
        self._model = world.WorldModel.truth(scenario)
        self.turbulence = turbulence or Turbulence(scenario.target_motion.accel_noise_m2ps3)
        self._x = world.initial_target_states(scenario, d_ref_m)
        self._u = np.zeros((scenario.n_targets, 2))

    def states(self) -> FloatArray:
        return self._x.copy()

    @property
    def perturbation_mps(self) -> FloatArray:
        """(M, 2) the turbulent velocity u of each victim (m/s)."""
        return self._u.copy()

    def step(self, active: BoolArray, d_ref_m: float, rng: np.random.Generator) -> None:
        s, x = self._s, self._x
        dt = s.episode.step_s
        xi = np.zeros((x.shape[0], 2))
        if s.target_motion.accel_noise_m2ps3 > 0.0:  # the same draws as eq (5)
            xi = rng.standard_normal((x.shape[0], 4))[:, [world.TPD, world.TQD]]
        pos = world.target_positions(x)
        cur = world.current_velocity(s.terrain, s.river, pos[:, 0], pos[:, 1], d_ref_m)
        new_pos = pos + (cur + self._u) * dt
        turb = self.turbulence
        u_new = turb.decay(dt) * self._u + turb.step_sigma_mps(dt) * xi
        vel = world.current_velocity(s.terrain, s.river, new_pos[:, 0], new_pos[:, 1], d_ref_m) + u_new
        moved = np.column_stack([new_pos[:, 0], vel[:, 0], new_pos[:, 1], vel[:, 1]])
        moved = strand_on_land(self._model, x, moved, d_ref_m)
        act = np.asarray(active)[:, None]
        self._x = np.where(act, moved, x)
        self._u = np.where(act, u_new, self._u)


def make_victims(kind: str, scenario: Scenario, d_ref_m: float) -> NumpyVictims:
    """``paper`` or ``current`` victims (``mujoco`` victims live in the physics scene)."""
    return CurrentVictims(scenario, d_ref_m) if kind == "current" else PaperVictims(scenario, d_ref_m)

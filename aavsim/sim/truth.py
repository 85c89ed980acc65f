"""The true world an episode runs in, at either fidelity, behind one small interface.

:class:`Truth` is what the episode runner needs from a fidelity: true vehicle and target states,
the true river, one period of motion under the planner's commands, and geometric line of sight.
:class:`KinematicTruth` is the paper's world (eqs 4, 5, 19, 21); the MuJoCo world
(:mod:`aavsim.physics`) implements the same protocol.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario
from aavsim.errors import UnknownNameError

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
#: Called by :meth:`Truth.step` after each internal (physics) sub-step with the sim time in s.
SubstepCallback = Callable[[float], None]

FIDELITIES = ("kinematic", "mujoco")


class PhysicsScene(Protocol):
    """What output (Rerun bridge, video) needs from a physics world: its MuJoCo model and data
    (``mujoco.MjModel``/``mujoco.MjData``) and the arena that built them
    (:class:`aavsim.physics.arena.Arena`: body names, cameras). Typed ``Any`` so that this layer
    does not import mujoco."""

    @property
    def model(self) -> Any: ...

    @property
    def data(self) -> Any: ...

    @property
    def arena(self) -> Any: ...


class Truth(Protocol):
    """One fidelity's true world.

    Attributes:
        fidelity: ``"kinematic"`` or ``"mujoco"``.
        sim_time_s: simulated time since the start, in seconds.
        scene: the physics scene behind this world, or ``None`` when there is none.
    """

    fidelity: str
    sim_time_s: float

    @property
    def scene(self) -> PhysicsScene | None: ...

    def vehicle_states(self) -> FloatArray:
        """(N, 4) true (p_m, q_m, v_mps, θ_rad); v is the speed over ground along the heading."""
        ...

    def vehicle_poses(self) -> FloatArray:
        """(N, 7) position (x, y, z) m and orientation quaternion (w, x, y, z), for logging."""
        ...

    def target_states(self) -> FloatArray:
        """(M, 4) true (p_m, ṗ_mps, q_m, q̇_mps) of every target (rescued ones included)."""
        ...

    def depth_ref(self) -> float:
        """True river depth d_ref at the reference point, in metres."""
        ...

    def step(self, controls: FloatArray, active: BoolArray, sunk: BoolArray,
             on_substep: SubstepCallback | None = None) -> None:
        """Advance one period T under per-vehicle commands (N, 2) = (f_mps2, φ_rad).

        Args:
            controls: the planner's commands for this period.
            active: (M,) targets still in the problem (rescued or lost ones are frozen/removed).
            sunk: (M,) targets under water this period (the line-of-sight model).
            on_substep: called after every internal sub-step with the sim time (s).

        Raises:
            aavsim.errors.PhysicsError: the simulation diverged; the episode ends with its reason.
        """

    def line_of_sight(self, vehicle: int, targets: NDArray[np.int64]) -> BoolArray:
        """Geometric line of sight from a vehicle's sensor to targets (terrain only; sinking is
        handled by the sensing model). Always true at kinematic fidelity."""
        ...

    def close(self) -> None:
        """Release resources (renderers, models)."""


class KinematicTruth:
    """The paper's world: eq (4) river walk, eq (5) targets, eqs (19)/(21) vehicles.

    Vehicles move under the *true* river (the planner uses its estimate). Victims strand on
    dry land (:func:`strand_on_land`) instead of walking out of the valley.
    """

    fidelity = "kinematic"
    scene: PhysicsScene | None = None

    def __init__(self, scenario: Scenario, rng: np.random.Generator) -> None:
        self.scenario = scenario
        self.model = world.WorldModel.truth(scenario)
        self._rng = rng
        self._d_ref = scenario.river.depth_ref_m
        self._vehicles = world.initial_vehicle_states(scenario)
        self._targets = world.initial_target_states(scenario, self._d_ref)
        self.sim_time_s = 0.0

    def vehicle_states(self) -> FloatArray:
        return self._vehicles.copy()

    def vehicle_poses(self) -> FloatArray:
        v = self._vehicles
        z = self.model.elevation(v[:, world.P])
        z = np.maximum(z, self._d_ref)  # floating on the surface in the river
        half = 0.5 * v[:, world.THETA]
        return np.column_stack([v[:, world.P], v[:, world.Q], z, np.cos(half),
                                np.zeros_like(half), np.zeros_like(half), np.sin(half)])

    def target_states(self) -> FloatArray:
        return self._targets.copy()

    def depth_ref(self) -> float:
        return self._d_ref

    def step(self, controls: FloatArray, active: BoolArray, sunk: BoolArray,
             on_substep: SubstepCallback | None = None) -> None:
        s = self.scenario
        self._vehicles = self.model.step_vehicles(self._vehicles, controls, self._d_ref)
        # The world stream draws target noise for every target, active or not, so the
        # sequence of draws never depends on what the planner did.
        moved = world.target_step(self._targets, s.episode.step_s, s.target_motion.accel_noise_m2ps3,
                                  self._rng)
        moved = strand_on_land(self.model, self._targets, moved, self._d_ref)
        self._targets = np.where(np.asarray(active)[:, None], moved, self._targets)
        self._d_ref = world.depth_ref_walk(self._d_ref, s.river.depth_walk_var_m2, self._rng)
        self.sim_time_s += s.episode.step_s
        if on_substep is not None:
            on_substep(self.sim_time_s)

    def line_of_sight(self, vehicle: int, targets: NDArray[np.int64]) -> BoolArray:
        return np.ones(len(targets), dtype=bool)

    def close(self) -> None:
        pass


def strand_on_land(model: world.WorldModel, before: FloatArray, after: FloatArray,
                   d_ref: float) -> FloatArray:
    """Victims do not walk on land: eq (5) moves a victim only while it is in the water.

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


def make_truth(fidelity: str, scenario: Scenario, rng: np.random.Generator, **options: object) -> Truth:
    """Build the true world of ``fidelity`` for ``scenario``.

    ``options`` go to the fidelity (e.g. the MuJoCo world's timestep or controller gains).

    Raises:
        UnknownNameError: unknown fidelity.
    """
    if fidelity == "kinematic":
        return KinematicTruth(scenario, rng)
    if fidelity == "mujoco":
        from aavsim.physics import MujocoTruth  # imported only when asked for

        return MujocoTruth(scenario, rng, **options)
    raise UnknownNameError("fidelity", fidelity, FIDELITIES)

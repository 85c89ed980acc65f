"""The true world an episode runs in, for any combination of its factors, behind one interface.

:class:`Truth` is what the episode runner needs from the true world: true vehicle and target
states, the true river, one period of motion under the planner's commands, and geometric line of
sight. Which world is built follows its :class:`~aavsim.sim.factors.Factors` (:func:`make_truth`):

- ``kinematic`` vehicles: :class:`KinematicTruth`, the paper's river and vehicles (eqs 4, 19,
  21) with numpy victims (``paper`` eq 5 or ``current``, :mod:`aavsim.sim.victims`);
- ``mujoco`` vehicles with ``mujoco`` victims: the MuJoCo world (:mod:`aavsim.physics`);
- ``mujoco`` vehicles with numpy victims: :class:`CompositeTruth`, the vehicles and river of a
  MuJoCo world built without victims (``victims_in_scene=False``) and the victims of the numpy
  model.

Every world draws from the world stream in the same order each period: the victims' eq (5)
draws (also when nothing uses them), then the river's eq (4) draw.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from aavsim import terrain, world
from aavsim.config import Scenario, TerrainConfig
from aavsim.errors import UnknownNameError
from aavsim.sim.factors import PRESETS, Factors, check
from aavsim.sim.victims import NumpyVictims, make_victims, strand_on_land
from aavsim.terrain import TerrainGrid

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
#: Called by :meth:`Truth.step` after each internal (physics) sub-step with the sim time in s.
SubstepCallback = Callable[[float], None]

#: The ``--fidelity`` presets (see :mod:`aavsim.sim.factors`).
FIDELITIES = tuple(PRESETS)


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

    @property
    def sim_time_s(self) -> float: ...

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

    def line_of_sight_all(self, targets: NDArray[np.int64]) -> BoolArray:
        """(N, K) :meth:`line_of_sight` from every vehicle at once."""
        ...

    def sight_split(self, targets: NDArray[np.int64]) -> tuple[BoolArray, BoolArray]:
        """:meth:`line_of_sight_all`'s two parts: (N, K) whether the terrain leaves each line
        clear, and (K,) whether each victim is at the surface (always, for numpy victims)."""
        ...

    def diagnostics(self) -> dict[str, Any] | None:
        """Physics diagnostics of the episode so far (peak contact force and acceleration,
        warnings, timestep), or ``None`` when the world has no physics."""
        ...

    def close(self) -> None:
        """Release resources (renderers, models)."""


class PointSightTruth(Truth, Protocol):
    """A world that can also test the terrain line of sight to arbitrary points (victims it does
    not carry itself)."""

    def line_of_sight_points(self, vehicle: int, points_m: FloatArray) -> BoolArray:
        """(K,) whether the terrain leaves the segment from the vehicle's sensor to each of the
        points (K, 3) (m) clear."""
        ...


class KinematicTruth:
    """The paper's world: eq (4) river walk, eqs (19)/(21) vehicles, numpy victims.

    Vehicles move under the *true* river (the planner uses its estimate). Victims are ``paper``
    (eq 5) or ``current`` (:mod:`aavsim.sim.victims`); either strands on dry land
    (:func:`strand_on_land`) instead of walking out of the valley.
    """

    fidelity = "kinematic"
    scene: PhysicsScene | None = None

    def __init__(self, scenario: Scenario, rng: np.random.Generator, victims: str = "paper") -> None:
        self.scenario = scenario
        self.model = world.WorldModel.truth(scenario)
        self._rng = rng
        self._d_ref = scenario.river.depth_ref_m
        self._vehicles = world.initial_vehicle_states(scenario)
        self.victims: NumpyVictims = make_victims(victims, scenario, self._d_ref)
        self.sim_time_s = 0.0

    def vehicle_states(self) -> FloatArray:
        return self._vehicles.copy()

    def vehicle_poses(self) -> FloatArray:
        v = self._vehicles
        if self.scenario.terrain.grid is None:
            z = self.model.elevation(v[:, world.P], v[:, world.Q])
            z = np.maximum(z, self._d_ref)  # floating on the surface in the river
        else:
            z = surface_points(self.scenario.terrain, v[:, world.P], v[:, world.Q], self._d_ref)[:, 2]
        half = 0.5 * v[:, world.THETA]
        return np.column_stack([v[:, world.P], v[:, world.Q], z, np.cos(half),
                                np.zeros_like(half), np.zeros_like(half), np.sin(half)])

    def target_states(self) -> FloatArray:
        return self.victims.states()

    def depth_ref(self) -> float:
        return self._d_ref

    def step(self, controls: FloatArray, active: BoolArray, sunk: BoolArray,
             on_substep: SubstepCallback | None = None) -> None:
        s = self.scenario
        self._vehicles = self.model.step_vehicles(self._vehicles, controls, self._d_ref)
        self.victims.step(active, self._d_ref, self._rng)
        self._d_ref = world.depth_ref_walk(self._d_ref, s.river.depth_walk_var_m2, self._rng)
        self.sim_time_s += s.episode.step_s
        if on_substep is not None:
            on_substep(self.sim_time_s)

    def line_of_sight(self, vehicle: int, targets: NDArray[np.int64]) -> BoolArray:
        return self.line_of_sight_all(targets)[vehicle]

    def line_of_sight_all(self, targets: NDArray[np.int64]) -> BoolArray:
        """(N, K) terrain line of sight from each vehicle's mast to each victim's top at the
        surface (:func:`aavsim.terrain.line_of_sight` through the known grid; on the V's two
        planes the space above the terrain is convex and every line is clear)."""
        n = self.scenario.n_vehicles
        idx = np.asarray(targets, dtype=np.int64)
        grid = self.scenario.terrain.grid
        if grid is None or not idx.size:
            return np.ones((n, idx.size), dtype=bool)
        x = self.victims.states()[idx]
        return self._sight(grid, surface_points(self.scenario.terrain, x[:, world.TP], x[:, world.TQ], self._d_ref))

    def sight_split(self, targets: NDArray[np.int64]) -> tuple[BoolArray, BoolArray]:
        return self.line_of_sight_all(targets), np.ones(len(targets), dtype=bool)

    def line_of_sight_points(self, vehicle: int, points_m: FloatArray) -> BoolArray:
        """(K,) terrain line of sight from vehicle ``vehicle``'s mast to points (K, 3) (m)."""
        pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
        grid = self.scenario.terrain.grid
        if grid is None:
            return np.asarray(pts[:, 2] >= self.model.elevation(pts[:, 0], pts[:, 1]), dtype=bool)
        return self._sight(grid, pts)[vehicle]

    def _sight(self, grid: TerrainGrid, pts: FloatArray) -> BoolArray:
        """(N, K) the terrain march from every vehicle's mast to points (K, 3)."""
        n, k = self.scenario.n_vehicles, len(pts)
        mast = self.vehicle_poses()[:, :3] + np.array([0.0, 0.0, self.scenario.sensor.mast_height_m])
        a = np.repeat(mast, k, axis=0)
        b = np.tile(pts, (n, 1))
        return terrain.line_of_sight(grid, a, b).reshape(n, k)

    def diagnostics(self) -> dict[str, Any] | None:
        return None

    def close(self) -> None:
        pass


class CompositeTruth:
    """Vehicles and river from one world, victims from a numpy victim model.

    Each period the victims move first under the river level at its start, drawing from the
    world stream, then the vehicles' world steps (and draws the river's eq 4 step): the order of
    :class:`KinematicTruth`. The vehicles' world must hold no victims; it is stepped with empty
    ``active``/``sunk`` arrays.

    Line of sight (used with ``ray`` sensing) is the vehicles' world's terrain test to each
    victim's point at the surface: (p, q, max(z_terrain(p, q), d_ref)).

    Args:
        vehicles: the world that moves the vehicles and the river (e.g. a MuJoCo world built
            with ``victims_in_scene=False``).
        victims: the victims.
        rng: the world stream (the victims' draws).
    """

    def __init__(self, vehicles: PointSightTruth, victims: NumpyVictims, rng: np.random.Generator) -> None:
        self.vehicles = vehicles
        self.victims = victims
        self.fidelity = vehicles.fidelity
        self._terrain = victims.terrain
        self._rng = rng
        self._none = np.zeros(0, dtype=bool)
        self._n = vehicles.vehicle_states().shape[0]

    @property
    def sim_time_s(self) -> float:
        return self.vehicles.sim_time_s

    @property
    def scene(self) -> PhysicsScene | None:
        return self.vehicles.scene

    def vehicle_states(self) -> FloatArray:
        return self.vehicles.vehicle_states()

    def vehicle_poses(self) -> FloatArray:
        return self.vehicles.vehicle_poses()

    def target_states(self) -> FloatArray:
        return self.victims.states()

    def depth_ref(self) -> float:
        return self.vehicles.depth_ref()

    def step(self, controls: FloatArray, active: BoolArray, sunk: BoolArray,
             on_substep: SubstepCallback | None = None) -> None:
        self.victims.step(active, self.vehicles.depth_ref(), self._rng)
        self.vehicles.step(controls, self._none, self._none, on_substep)

    def line_of_sight(self, vehicle: int, targets: NDArray[np.int64]) -> BoolArray:
        return self.vehicles.line_of_sight_points(vehicle, self._surface_points(targets))

    def line_of_sight_all(self, targets: NDArray[np.int64]) -> BoolArray:
        pts = self._surface_points(targets)
        return np.array([self.vehicles.line_of_sight_points(i, pts) for i in range(self._n)],
                        dtype=bool).reshape(self._n, len(pts))

    def sight_split(self, targets: NDArray[np.int64]) -> tuple[BoolArray, BoolArray]:
        return self.line_of_sight_all(targets), np.ones(len(targets), dtype=bool)

    def _surface_points(self, targets: NDArray[np.int64]) -> FloatArray:
        """(K, 3) each victim's point at the surface (:func:`surface_points`)."""
        x = self.victims.states()[np.asarray(targets, dtype=np.int64)]
        return surface_points(self._terrain, x[:, world.TP], x[:, world.TQ], self.depth_ref())

    def diagnostics(self) -> dict[str, Any] | None:
        return self.vehicles.diagnostics()

    def close(self) -> None:
        self.vehicles.close()


def surface_points(terrain_cfg: TerrainConfig, p: FloatArray, q: FloatArray, d_ref: float) -> FloatArray:
    """(K, 3) points (p, q) on the water surface, or the ground where dry
    (:func:`aavsim.world.surface_height`)."""
    return np.column_stack([p, q, world.surface_height(terrain_cfg, p, q, d_ref)])


def make_truth(factors: Factors | str, scenario: Scenario, rng: np.random.Generator,
               **options: object) -> Truth:
    """Build the true world of ``factors`` (or of a ``--fidelity`` preset's name) for ``scenario``.

    ``options`` go to the MuJoCo world (e.g. its timestep or controller gains). The sensing
    factor is the sensors' business (:class:`aavsim.sim.sensing.Sensors`), not the world's.

    Raises:
        UnknownNameError: an unknown preset or factor value.
        ConfigError: a combination that cannot exist (:func:`aavsim.sim.factors.check`).
    """
    if isinstance(factors, str):
        if factors not in PRESETS:
            raise UnknownNameError("fidelity", factors, FIDELITIES)
        factors = PRESETS[factors]
    check(factors)
    if factors.vehicles == "kinematic":
        return KinematicTruth(scenario, rng, factors.victims)
    from aavsim.physics import MujocoTruth  # imported only when asked for

    if factors.victims == "mujoco":
        return MujocoTruth(scenario, rng, **options)
    vehicles = MujocoTruth(scenario, rng, victims_in_scene=False, **options)
    return CompositeTruth(vehicles, make_victims(factors.victims, scenario, vehicles.depth_ref()), rng)


__all__ = ["FIDELITIES", "CompositeTruth", "KinematicTruth", "PhysicsScene", "PointSightTruth", "Truth",
           "make_truth", "strand_on_land"]

"""The planner interface: a :class:`Belief` in, a :class:`Plan` out, planners found by name.

The registry holds the built-in planners (registered by ``planners/__init__.py`` importing their
modules, which use :func:`register`), plugins loaded with ``--plugin`` (which call
:func:`register` too), and the planners of installed distributions, read from the
``aavsim.planners`` entry-point group. This module imports no planner.

A planner sees the task only through the belief and the kinematic :class:`~aavsim.world.WorldModel`
it carries (the planner's view of the world, which may differ from the truth under model
mismatch). It never sees MuJoCo, the true state, or the recorder.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from aavsim.errors import UnknownNameError
from aavsim.world import WorldModel

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Belief:
    """What the planner knows at one step (built from the trackers, never from the truth).

    Attributes:
        vehicles: (N, 4) vehicle states (p_m, q_m, v_mps, θ_rad); fully observed (section 3.2).
        target_means: (M, 4) track means (p_m, ṗ_mps, q_m, q̇_mps) of the *remaining* targets.
        target_covs: (M, 4, 4) track covariances.
        target_ids: (M,) scenario index of each remaining target.
        depth_ref_m: river-depth estimate ξ^riv at the reference point.
        depth_ref_var_m2: its variance P^riv.
        model: the kinematic world as the planner models it.
        rescue_radius_m: d_thresh.
        step: the episode step k.
    """

    vehicles: FloatArray
    target_means: FloatArray
    target_covs: FloatArray
    target_ids: NDArray[np.int64]
    depth_ref_m: float
    depth_ref_var_m2: float
    model: WorldModel
    rescue_radius_m: float
    step: int = 0

    @property
    def n_vehicles(self) -> int:
        return int(self.vehicles.shape[0])

    @property
    def n_targets(self) -> int:
        return int(self.target_means.shape[0])


@dataclass(frozen=True)
class Plan:
    """A planner's decision for one step.

    Attributes:
        controls: (N, 2) this step's (f_mps2, φ_rad) per vehicle, inside the medium's box.
        assignment: (N,) index into the belief's remaining targets for each vehicle.
        nominal_paths: (N, K, 2) predicted (p, q) of each vehicle from now (index 0) through every
            position the plan scores (NBO: K = H + 2, s_0 … s_{H+1}; greedy: K = 3).
        target_paths: (M, K, 2) nominal (zero-noise, eq 16) target positions at the same times.
        objective: the planner's own objective value for this plan (eq 18 for NBO, eq 22 greedy).
        info: anything else worth logging (timings, iterations).
    """

    controls: FloatArray
    assignment: NDArray[np.int64]
    nominal_paths: FloatArray
    target_paths: FloatArray
    objective: float
    info: dict[str, Any] = field(default_factory=dict)


class Planner(Protocol):
    """What every planner implements."""

    name: str

    def reset(self, rng: np.random.Generator) -> None:
        """Start a new episode; ``rng`` is the planner's own stream (its only randomness)."""

    def plan(self, belief: Belief) -> Plan:
        """Return this step's plan for ``belief``."""
        ...


PlannerFactory = Callable[..., Planner]
#: Entry-point group through which an installed distribution adds planners
#: (``[project.entry-points."aavsim.planners"]  name = "module:Factory"``).
ENTRY_POINT_GROUP = "aavsim.planners"
_REGISTRY: dict[str, PlannerFactory] = {}


def register(name: str) -> Callable[[PlannerFactory], PlannerFactory]:
    """Class decorator: make a planner constructible by ``make_planner(name, **options)``."""

    def deco(factory: PlannerFactory) -> PlannerFactory:
        _REGISTRY[name] = factory
        return factory

    return deco


def _entry_points() -> dict[str, Any]:
    """The ``aavsim.planners`` entry points of the installed distributions, by name."""
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def planner_names() -> list[str]:
    """Registered planner names: the built-ins, ``register``-ed plugins and entry points."""
    return sorted(set(_REGISTRY) | set(_entry_points()))


def is_builtin(name: str) -> bool:
    """Whether ``name`` is registered by a module of this package (not by a plugin)."""
    module = getattr(_REGISTRY.get(name), "__module__", None) or ""
    return module == "planners" or module.startswith("planners.")


def make_planner(name: str, **options: Any) -> Planner:
    """Construct the planner registered as ``name``; options go to its config dataclass.

    A name not registered in this process is looked up in the ``aavsim.planners`` entry-point
    group and its factory loaded (and registered) on first use.

    Raises:
        UnknownNameError: no planner of that name.
    """
    if name not in _REGISTRY:
        ep = _entry_points().get(name)
        if ep is None:
            raise UnknownNameError("planner", name, planner_names())
        _REGISTRY[name] = ep.load()
    return _REGISTRY[name](**options)

"""One episode stepped from outside, one planning period T per call: the runner's pieces (the
true world, the rescue task's rules, the sensors, the tracker, the history) without its loop.

:func:`aavsim.sim.episode.run_episode` owns the loop when a planner drives; an environment
hands the controls in from an agent instead. :class:`EpisodeStepper` builds the same pieces
(:class:`~aavsim.sim.task.RescueTask`, :class:`~aavsim.sim.sensing.Sensors`,
:class:`~aavsim.sim.history.History`) from the same three streams
(:func:`aavsim.sim.episode.streams`) and plays them in the runner's order, so the same seed and
the same controls give the same episode, and a planner run through it reproduces ``run_episode``
(and ``aavsim run --seed``) exactly.

One :meth:`EpisodeStepper.step` (k → k+1)::

    sunk_k   <- line-of-sight model                 (sensor stream)
    truth    <- one period under the controls       (world stream; physics with mujoco vehicles)
    task     <- rescues and losses at time k+1
    z_k+1    <- eqs (2), (3) at the new true state  (sensor stream)
    tracks   <- Kalman predict (+ update where observed)
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario
from aavsim.errors import AavsimError
from aavsim.sim.episode import EpisodeResult, StepRecord, belief_of, streams
from aavsim.sim.factors import FACTOR_NAMES, Factors, resolve
from aavsim.sim.history import History
from aavsim.sim.sensing import Sensors
from aavsim.sim.task import RescueTask
from aavsim.sim.tracking import Tracker
from aavsim.sim.truth import make_truth
from planners.base import Belief, Plan

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: The true world's factor names (each selects one part of the truth; None keeps the preset's).
FACTORS = FACTOR_NAMES


@dataclass(frozen=True)
class StepOutcome:
    """What one period changed."""

    rescued: tuple[int, ...]  # targets rescued in this step (scenario indices)
    lost: tuple[int, ...]  # targets lost off the map in this step
    events: tuple[str, ...]
    failed: bool  # the world failed; the episode is over (see ``EpisodeStepper.reason``)


class EpisodeStepper:
    """An episode advanced one period at a time by controls given from outside.

    Args:
        scenario: the scenario.
        fidelity: a preset name (``"kinematic"``, ``"mujoco"``) or the :class:`Factors`.
        seed: fixes every random draw (the same streams as :func:`~aavsim.sim.episode.run_episode`).
        max_steps: the episode limit (None: the scenario's ``episode.max_steps``).
        factors: factor name → selection overriding the preset's (see :data:`FACTORS`).
        fidelity_options: options of the MuJoCo world (e.g. its timestep).
        label: the ``planner`` field of the summary.

    Raises:
        UnknownNameError, ConfigError: an unknown preset or factor, or factors that cannot go
            together.
    """

    def __init__(self, scenario: Scenario, fidelity: str | Factors, seed: int, *,
                 max_steps: int | None = None, factors: Mapping[str, str | None] | None = None,
                 fidelity_options: Mapping[str, Any] | None = None, label: str = "agent") -> None:
        self._t_wall = time.perf_counter()
        f = dict(factors or {})
        self.factors = fidelity if isinstance(fidelity, Factors) else resolve(
            fidelity, vehicles=f.get("vehicles"), victims=f.get("victims"), sensing=f.get("sensing"))
        self.scenario, self.seed, self.label = scenario, int(seed), label
        self.rngs = streams(self.seed)
        self.limit = int(max_steps if max_steps is not None else scenario.episode.max_steps)
        self.truth = make_truth(self.factors, scenario, self.rngs["world"], **dict(fidelity_options or {}))
        self.model = world.WorldModel.planner_view(scenario)
        self.sensors = Sensors(scenario, self.rngs["sensor"], ray=self.factors.sensing == "ray")
        self.targets = self.truth.target_states()
        self.tracker = Tracker(scenario, self.sensors.first_fixes(self.targets))
        self.task = RescueTask(scenario, self.limit)
        self.vehicles = self.truth.vehicle_states()
        self.history = History(self.vehicles, self.targets, self.task.active, self.truth.depth_ref(),
                               self.tracker.river.mean)
        self.k = 0
        self.status = "ok"
        self.reason: str | None = None

    @property
    def active(self) -> BoolArray:
        """(M,) victims still in the problem."""
        return self.task.active

    @property
    def done(self) -> bool:
        """All targets rescued or lost, the limit reached, or the world failed."""
        return self.status != "ok" or not self.task.running(self.k)

    def belief(self) -> Belief:
        """What a planner knows now (built from the tracks, never from the truth)."""
        return belief_of(self.scenario, self.model, self.vehicles, self.tracker, self.task.active, self.k)

    def control_bounds(self) -> FloatArray:
        """(N, 2) ``(f_max_mps2, φ_max_rad)`` of the medium at each vehicle's position, by the
        planner's view of the world and the d_ref estimate (what a planner bounds itself by)."""
        return self.model.control_bounds(self.vehicles, self.tracker.river.mean)[:, :2]

    def step(self, controls: FloatArray) -> StepOutcome:
        """Advance one period under ``controls`` (N, 2) = (f_mps2, φ_rad)."""
        truth, task = self.truth, self.task
        sunk = self.sensors.sink()
        try:
            truth.step(np.asarray(controls, dtype=float), task.active, sunk, None)
        except AavsimError as exc:
            self.status, self.reason = "failed", f"{type(exc).__name__}: {exc}"
            return StepOutcome((), (), (), True)
        vehicles, targets = truth.vehicle_states(), truth.target_states()
        if not (np.all(np.isfinite(vehicles)) and np.all(np.isfinite(targets))):
            self.k += 1
            self.status, self.reason = "failed", f"non-finite state at step {self.k}"
            return StepOutcome((), (), (), True)
        self.k += 1
        self.vehicles, self.targets = vehicles, targets
        before = task.active.copy()
        events = task.update(self.k, vehicles, targets)
        visible, fixes, depth_obs = self.sensors.observe(truth, sunk, task.active)
        self.tracker.step(fixes, depth_obs)
        self.history.add_state(vehicles, targets, task.active, truth.depth_ref(), self.tracker.river.mean)
        self.last_sunk, self.last_visible, self.last_fixes = sunk, visible, fixes
        left = np.flatnonzero(before & ~task.active)
        rescued = tuple(int(j) for j in left if task.rescued_by[j] >= 0)
        lost = tuple(int(j) for j in left if task.rescued_by[j] < 0)
        return StepOutcome(rescued, lost, events, False)

    def record(self, plan: Plan, plan_target_ids: NDArray[np.int64], outcome: StepOutcome,
               planner_ms: float = 0.0) -> StepRecord:
        """The step's :class:`~aavsim.sim.episode.StepRecord`, for observers (Rerun, video)."""
        t, tr = self.truth, self.tracker
        return StepRecord(
            step=self.k, sim_time_s=t.sim_time_s, vehicles=self.vehicles, vehicle_poses=t.vehicle_poses(),
            targets=self.targets, active=self.task.active.copy(), rescued_by=self.task.rescued_by.copy(),
            sunk=self.last_sunk, observed=np.asarray(self.last_visible.any(axis=0), dtype=bool),
            fixes=self.last_fixes, track_means=tr.means(), track_covs=tr.covs(),
            depth_ref_true_m=t.depth_ref(), depth_ref_est_m=tr.river.mean, depth_ref_var_m2=tr.river.var,
            plan=plan, plan_target_ids=plan_target_ids, planner_ms=planner_ms, events=outcome.events)

    def result(self) -> EpisodeResult:
        """The episode's result so far (its :meth:`~EpisodeResult.summary` is ``summary.json``)."""
        task = self.task
        return EpisodeResult(
            scenario=self.scenario.name, planner=self.label, fidelity=self.factors.fidelity,
            seed=self.seed, status=self.status, reason=self.reason, steps=self.k,
            n_targets=self.scenario.n_targets, rescue_times=list(task.rescue_times), max_steps=self.limit,
            wall_s=time.perf_counter() - self._t_wall, rescue_points=list(task.rescue_points),
            lost=list(task.lost), factors=self.factors, physics=self.truth.diagnostics(),
            **self.history.arrays())

    @property
    def rescued_by(self) -> NDArray[np.int64]:
        """(M,) rescuing vehicle, −1 while not rescued."""
        return self.task.rescued_by

    @property
    def rescue_points(self) -> list[dict[str, Any]]:
        """``{"target", "vehicle", "step", "p_m", "q_m"}`` per rescue so far."""
        return self.task.rescue_points

    def close(self) -> None:
        """Release the true world (renderers, MuJoCo)."""
        self.truth.close()

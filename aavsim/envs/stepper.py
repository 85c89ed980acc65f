"""One episode stepped from outside, one planning period T per call: the runner's pieces
(truth, sinking, sensing, tracking, the rescue rules) without its loop.

:func:`aavsim.sim.episode.run_episode` owns the loop when a planner drives; an environment
hands the controls in from an agent instead. :class:`EpisodeStepper` draws from the same three
streams (:func:`aavsim.sim.episode.streams`) in the same order as the runner, so the same seed
and the same controls give the same episode, and a planner run through it reproduces
``run_episode`` (and ``aavsim run --seed``) exactly.

One :meth:`EpisodeStepper.step` (k → k+1)::

    sunk_k   <- line-of-sight model                 (sensor stream)
    truth    <- one period under the controls       (world stream; physics at mujoco)
    rescues  <- true vehicle within d_thresh of a true remaining victim (time k+1)
    lost     <- a victim off the map
    z_k+1    <- eqs (2), (3) at the new true state  (sensor stream)
    tracks   <- Kalman predict (+ update where observed)
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario
from aavsim.errors import AavsimError, ConfigError
from aavsim.sim import sensing
from aavsim.sim.episode import EpisodeResult, StepRecord, _belief, _visibility, streams
from aavsim.sim.factors import PRESETS
from aavsim.sim.tracking import Tracker
from aavsim.sim.truth import Truth, make_truth
from planners.base import Belief, Plan

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: The true world's factor names (each selects one part of the truth; None keeps the fidelity's).
FACTORS = ("vehicles", "victims", "sensing")


def build_truth(fidelity: str, scenario: Scenario, rng: np.random.Generator,
                factors: Mapping[str, str | None], options: Mapping[str, Any]) -> Truth:
    """:func:`~aavsim.sim.truth.make_truth` with the factor selections that were given.

    Raises:
        ConfigError: a factor was given but this build's true world does not take it.
    """
    given = {k: v for k, v in factors.items() if v is not None}
    accepted = inspect.signature(make_truth).parameters
    for name in given:
        if name not in accepted:
            raise ConfigError("aavsim/Rescue-v0", name,
                              f"this build selects the true world by fidelity only; leave {name} unset")
    return make_truth(fidelity, scenario, rng, **given, **dict(options))


@dataclass(frozen=True)
class StepOutcome:
    """What one period changed."""

    rescued: tuple[int, ...]  # targets rescued in this step (scenario indices)
    lost: tuple[int, ...]  # targets lost off the map in this step
    events: tuple[str, ...]
    failed: bool  # the physics failed; the episode is over (see ``EpisodeStepper.reason``)


class EpisodeStepper:
    """An episode advanced one period at a time by controls given from outside.

    Args:
        scenario: the scenario.
        fidelity: ``"kinematic"`` or ``"mujoco"``.
        seed: fixes every random draw (the same streams as :func:`~aavsim.sim.episode.run_episode`).
        max_steps: the episode limit (None: the scenario's ``episode.max_steps``).
        factors: factor name → selection (see :data:`FACTORS`).
        fidelity_options: options of the true world (e.g. the MuJoCo timestep).
        label: the ``planner`` field of the summary.
    """

    def __init__(self, scenario: Scenario, fidelity: str, seed: int, *, max_steps: int | None = None,
                 factors: Mapping[str, str | None] | None = None,
                 fidelity_options: Mapping[str, Any] | None = None, label: str = "agent") -> None:
        self._t_wall = time.perf_counter()
        self.scenario, self.fidelity, self.seed, self.label = scenario, fidelity, int(seed), label
        self.rngs = streams(self.seed)
        self.limit = int(max_steps if max_steps is not None else scenario.episode.max_steps)
        self.truth = build_truth(fidelity, scenario, self.rngs["world"], factors or {},
                                 fidelity_options or {})
        self.model = world.WorldModel.planner_view(scenario)
        m = scenario.n_targets
        self._sink = sensing.SinkProcess(m, scenario.sensor, self.rngs["sensor"])
        targets0 = self.truth.target_states()
        first = sensing.observe_targets(targets0, np.ones((1, m), dtype=bool), scenario.sensor,
                                        self.rngs["sensor"])[0]
        self.tracker = Tracker(scenario, first)
        self.vehicles = self.truth.vehicle_states()
        self.targets = targets0
        self.active = np.ones(m, dtype=bool)
        self.rescued_by = np.full(m, -1, dtype=np.int64)
        self.rescue_times: list[int | None] = [None] * m
        self.lost: list[int] = []
        self.rescue_points: list[dict[str, Any]] = []
        self.k = 0
        self.status = "ok"
        self.reason: str | None = None
        self._paths: list[tuple[FloatArray, FloatArray, BoolArray, float, float]] = [
            (self.vehicles, targets0, self.active.copy(), self.truth.depth_ref(), self.tracker.river.mean)]

    @property
    def done(self) -> bool:
        """All targets rescued or lost, the limit reached, or the physics failed."""
        return self.status != "ok" or self.k >= self.limit or not self.active.any()

    def belief(self) -> Belief:
        """What a planner knows now (built from the tracks, never from the truth)."""
        return _belief(self.scenario, self.model, self.vehicles, self.tracker, self.active, self.k)

    def control_bounds(self) -> FloatArray:
        """(N, 2) ``(f_max_mps2, φ_max_rad)`` of the medium at each vehicle's position, by the
        planner's view of the world and the d_ref estimate (what a planner bounds itself by)."""
        return self.model.control_bounds(self.vehicles, self.tracker.river.mean)[:, :2]

    def step(self, controls: FloatArray) -> StepOutcome:
        """Advance one period under ``controls`` (N, 2) = (f_mps2, φ_rad)."""
        sunk = self._sink.step()
        try:
            self.truth.step(np.asarray(controls, dtype=float), self.active, sunk, None)
        except AavsimError as exc:
            self.status, self.reason = "failed", f"{type(exc).__name__}: {exc}"
            return StepOutcome((), (), (), True)
        self.k += 1
        vehicles, targets = self.truth.vehicle_states(), self.truth.target_states()
        if not (np.all(np.isfinite(vehicles)) and np.all(np.isfinite(targets))):
            self.status, self.reason = "failed", f"non-finite state at step {self.k}"
            return StepOutcome((), (), (), True)
        self.vehicles, self.targets = vehicles, targets
        rescued, lost, events = self._apply_rules()
        visible = _visibility(self.truth, sunk, self.active, self.scenario.n_vehicles)
        fixes = sensing.observe_targets(targets, visible, self.scenario.sensor, self.rngs["sensor"])
        depth_obs = sensing.observe_depth(vehicles, self.truth.depth_ref(), self.scenario.terrain,
                                          self.scenario.sensor, self.rngs["sensor"])
        self.tracker.step(fixes, depth_obs)
        self._paths.append((vehicles, targets, self.active.copy(), self.truth.depth_ref(),
                            self.tracker.river.mean))
        self.last_sunk, self.last_visible, self.last_fixes = sunk, visible, fixes
        return StepOutcome(tuple(rescued), tuple(lost), tuple(events), False)

    def _apply_rules(self) -> tuple[list[int], list[int], list[str]]:
        """The rescue task's rules at time k: rescue within d_thresh (the nearest vehicle), loss
        off the map."""
        s, k = self.scenario, self.k
        (q_south, q_north), (p_west, p_east) = s.terrain.q_range_m, s.terrain.p_range_m
        pos = world.target_positions(self.targets)
        d = np.linalg.norm(self.vehicles[:, None, [world.P, world.Q]] - pos[None, :, :], axis=-1)
        rescued: list[int] = []
        lost: list[int] = []
        events: list[str] = []
        for j in np.flatnonzero(self.active):
            close = np.flatnonzero(d[:, j] <= s.episode.rescue_radius_m)
            if close.size:
                i = int(close[np.argmin(d[close, j])])
                self.active[j], self.rescued_by[j], self.rescue_times[j] = False, i, k
                self.rescue_points.append({"target": int(j), "vehicle": i, "step": k,
                                           "p_m": float(pos[j, 0]), "q_m": float(pos[j, 1])})
                rescued.append(int(j))
                events.append(f"target {j} rescued by vehicle {i} at step {k}")
            elif not (q_south <= self.targets[j, world.TQ] <= q_north
                      and p_west <= self.targets[j, world.TP] <= p_east):
                self.active[j] = False
                self.lost.append(int(j))
                lost.append(int(j))
                events.append(f"target {j} lost off the map at step {k}")
        return rescued, lost, events

    def record(self, plan: Plan, plan_target_ids: NDArray[np.int64], outcome: StepOutcome,
               planner_ms: float = 0.0) -> StepRecord:
        """The step's :class:`~aavsim.sim.episode.StepRecord`, for observers (Rerun, video)."""
        return StepRecord(
            step=self.k, sim_time_s=self.truth.sim_time_s, vehicles=self.vehicles,
            vehicle_poses=self.truth.vehicle_poses(), targets=self.targets, active=self.active.copy(),
            rescued_by=self.rescued_by.copy(), sunk=self.last_sunk,
            observed=np.asarray(self.last_visible.any(axis=0), dtype=bool), fixes=self.last_fixes,
            track_means=self.tracker.means(), track_covs=self.tracker.covs(),
            depth_ref_true_m=self.truth.depth_ref(), depth_ref_est_m=self.tracker.river.mean,
            depth_ref_var_m2=self.tracker.river.var, plan=plan, plan_target_ids=plan_target_ids,
            planner_ms=planner_ms, events=outcome.events)

    def result(self) -> EpisodeResult:
        """The episode's result so far (its :meth:`~EpisodeResult.summary` is ``summary.json``)."""
        v, t, a, d_true, d_est = zip(*self._paths, strict=True)
        return EpisodeResult(
            scenario=self.scenario.name, planner=self.label, fidelity=self.fidelity, seed=self.seed,
            status=self.status, reason=self.reason, steps=self.k, n_targets=self.scenario.n_targets,
            rescue_times=list(self.rescue_times), max_steps=self.limit, planner_ms=[],
            wall_s=time.perf_counter() - self._t_wall, vehicle_paths=np.array(v),
            target_paths=np.array(t), active=np.array(a), rescue_points=list(self.rescue_points),
            lost=list(self.lost), nominal_paths=[], assignments=[], objectives=[],
            depth_ref_true=np.array(d_true), depth_ref_est=np.array(d_est),
            factors=PRESETS[self.fidelity], physics=self.truth.diagnostics())

    def close(self) -> None:
        """Release the true world (renderers, MuJoCo)."""
        self.truth.close()

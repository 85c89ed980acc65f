"""The episode runner: truth, sensing, tracking and planning stepped at the period T.

One step k (T seconds)::

    belief_k   <- vehicle states (fully observed) + tracks of the remaining targets
    plan_k     <- planner(belief_k)                      (timed: planner ms/step)
    sunk_k     <- line-of-sight model                    (sensor stream)
    truth      <- one period under plan_k.controls       (world stream; physics at mujoco)
    rescues    <- true vehicle within d_thresh of a true remaining victim (time k+1)
    lost       <- a victim off the map (past the south edge, in practice)
    z_k+1      <- eqs (2), (3) at the new true state     (sensor stream)
    tracks     <- Kalman predict (+ update where observed)

The episode ends when every target is rescued or lost, or after ``max_steps``. A target never
rescued counts as ``max_steps`` in the average rescue time (censored).

One seed fixes everything: :func:`streams` splits it into independent generators for the world,
the sensors and the planner, so changing the planner does not change the world's noise.
Observers (Rerun, video) see every step but never change it.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario
from aavsim.errors import AavsimError
from aavsim.sim.factors import Factors, resolve
from aavsim.sim.history import History
from aavsim.sim.sensing import Sensors
from aavsim.sim.task import RescueTask
from aavsim.sim.tracking import Tracker
from aavsim.sim.truth import SubstepCallback, Truth, make_truth
from planners.base import Belief, Plan, Planner, make_planner

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

STREAMS = ("world", "sensor", "planner")


def streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators for the world, the sensors and the planner, all from ``seed``."""
    children = np.random.SeedSequence(seed).spawn(len(STREAMS))
    return {name: np.random.default_rng(ss) for name, ss in zip(STREAMS, children, strict=True)}


@dataclass(frozen=True)
class StepRecord:
    """Everything that happened in one step, for observers and the result.

    Arrays over targets have one row per scenario target (M); rows of targets no longer in
    the problem keep their last value. ``plan`` indexes only the targets that were remaining
    (``plan_target_ids`` maps them to scenario indices).
    """

    step: int
    sim_time_s: float
    vehicles: FloatArray  # (N, 4) true state after the step
    vehicle_poses: FloatArray  # (N, 7) true 3D pose after the step
    targets: FloatArray  # (M, 4) true target states after the step
    active: BoolArray  # (M,) still in the problem after the step
    rescued_by: NDArray[np.int64]  # (M,) rescuing vehicle, -1 if not rescued (cumulative)
    sunk: BoolArray  # (M,) under water during the step
    observed: BoolArray  # (M,) at least one fix this step
    fixes: FloatArray  # (N, M, 2) this step's fixes, NaN where none
    track_means: FloatArray  # (M, 4) after the update
    track_covs: FloatArray  # (M, 4, 4)
    depth_ref_true_m: float
    depth_ref_est_m: float
    depth_ref_var_m2: float
    plan: Plan
    plan_target_ids: NDArray[np.int64]
    planner_ms: float
    events: tuple[str, ...] = ()
    #: (M,) surfaced victims the terrain hid from every vehicle this step (``ray`` sensing)
    hidden: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=bool))


@dataclass(frozen=True)
class EpisodeStart:
    """What observers get before the first step.

    ``fidelity`` is the kind of world that moves the vehicles (``"kinematic"`` or ``"mujoco"``:
    whether there is a physics scene to show); ``factors`` says what else the world models.
    """

    scenario: Scenario
    planner: str
    fidelity: str
    seed: int
    truth: Truth
    vehicles: FloatArray
    vehicle_poses: FloatArray
    targets: FloatArray
    depth_ref_true_m: float
    factors: Factors = field(default_factory=Factors)


class Observer:
    """Base class of episode observers (Rerun recorder, video writer); every hook is a no-op.

    An observer must not change the episode: an episode run with and without observers gives
    the same result. Hooks, in order: :meth:`on_start`, then per step :meth:`on_substep` (after
    every physics sub-step, only when :attr:`wants_substeps`) and :meth:`on_step`, then
    :meth:`on_end`; :meth:`close` instead of ``on_end`` when the episode raises.
    """

    #: Whether :meth:`on_substep` is called (it costs a Python call per physics step).
    wants_substeps: bool = False

    def on_start(self, start: EpisodeStart) -> None:
        """Before the first step."""

    def on_substep(self, sim_time_s: float, truth: Truth) -> None:
        """After every physics sub-step (sim time in s)."""

    def on_step(self, record: StepRecord, truth: Truth) -> None:
        """After every planning step."""

    def on_end(self, result: EpisodeResult) -> None:
        """After the last step."""

    def close(self) -> None:
        """Release what the observer holds when the episode raises."""


@dataclass
class EpisodeResult:
    """The outcome of one episode. :meth:`summary` is the ``summary.json`` contract.

    ``fidelity`` is the preset's name of ``factors`` (``"kinematic"``, ``"mujoco"``) or
    ``"custom"``; ``physics`` the physics diagnostics (``None`` without physics).
    """

    scenario: str
    planner: str
    fidelity: str
    seed: int
    status: str
    reason: str | None
    steps: int
    n_targets: int
    rescue_times: list[int | None]
    max_steps: int
    planner_ms: list[float]
    wall_s: float
    vehicle_paths: FloatArray  # (K+1, N, 4) true states, k = 0..K
    target_paths: FloatArray  # (K+1, M, 4)
    active: BoolArray  # (K+1, M)
    rescue_points: list[dict[str, Any]]  # {"target", "vehicle", "step", "p_m", "q_m"}
    lost: list[int]
    nominal_paths: list[FloatArray]  # per step (N, H+1, 2)
    assignments: list[NDArray[np.int64]]  # per step (N,) scenario target index
    objectives: list[float]
    depth_ref_true: FloatArray  # (K+1,)
    depth_ref_est: FloatArray  # (K+1,)
    factors: Factors = field(default_factory=Factors)
    physics: dict[str, Any] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def rescued(self) -> int:
        return sum(t is not None for t in self.rescue_times)

    @property
    def avg_rescue_time(self) -> float:
        times = [self.max_steps if t is None else t for t in self.rescue_times]
        return float(np.mean(times)) if times else float("nan")

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` mapping (docs/DESIGN.md's keys, in that order, then extras)."""
        ms = np.asarray(self.planner_ms, dtype=float)
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "planner": self.planner,
            "fidelity": self.fidelity,
            **self.factors.as_dict(),
            "seed": self.seed,
            "status": self.status,
            "reason": self.reason,
            "steps": self.steps,
            "n_targets": self.n_targets,
            "rescued": self.rescued,
            "rescue_times": list(self.rescue_times),
            "avg_rescue_time": round(self.avg_rescue_time, 6),
            "planner_ms": {
                "median": round(float(np.median(ms)), 3) if ms.size else None,
                "p95": round(float(np.percentile(ms, 95)), 3) if ms.size else None,
            },
            "wall_s": round(self.wall_s, 3),
            "lost": list(self.lost),
        }
        if self.physics is not None:
            out["physics"] = self.physics
        out.update(self.extra)
        return out


#: Summary keys that hold timings (they differ between identical runs).
TIMING_KEYS = ("planner_ms", "wall_s")


def belief_of(scenario: Scenario, model: world.WorldModel, vehicles: FloatArray, tracker: Tracker,
              active: BoolArray, step: int) -> Belief:
    """What a planner sees at step ``step``: the vehicle states (fully observed) and the tracks
    of the victims still in the problem (``active``), with the river estimate and the planner's
    world model (the runner and the environments build it the same way)."""
    ids = np.flatnonzero(active).astype(np.int64)
    return Belief(
        vehicles=vehicles,
        target_means=tracker.means()[ids],
        target_covs=tracker.covs()[ids],
        target_ids=ids,
        depth_ref_m=tracker.river.mean,
        depth_ref_var_m2=tracker.river.var,
        model=model,
        rescue_radius_m=scenario.episode.rescue_radius_m,
        step=step,
    )


def _substep_callback(observers: Sequence[Observer], truth: Truth) -> SubstepCallback | None:
    hooks = [ob.on_substep for ob in observers if ob.wants_substeps]
    if not hooks:
        return None

    def on_substep(t: float) -> None:
        for hook in hooks:
            hook(t, truth)

    return on_substep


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
        try:
            self.model = world.WorldModel.planner_view(scenario)
            self.sensors = Sensors(scenario, self.rngs["sensor"], ray=self.factors.sensing == "ray")
            self.targets = self.truth.target_states()
            self.tracker = Tracker(scenario, self.sensors.first_fixes(self.targets))
            self.task = RescueTask(scenario, self.limit)
            self.vehicles = self.truth.vehicle_states()
            self.history = History(self.vehicles, self.targets, self.task.active, self.truth.depth_ref(),
                                   self.tracker.river.mean)
        except BaseException:
            self.truth.close()  # a half-built episode releases its world (MuJoCo, renderers)
            raise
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

    def step(self, controls: FloatArray, on_substep: SubstepCallback | None = None) -> StepOutcome:
        """Advance one period under ``controls`` (N, 2) = (f_mps2, φ_rad); ``on_substep`` is
        called after every physics sub-step (observers that sample the physics)."""
        truth, task = self.truth, self.task
        sunk = self.sensors.sink()
        try:
            truth.step(np.asarray(controls, dtype=float), task.active, sunk, on_substep)
        except AavsimError as exc:
            self.status, self.reason = "failed", f"{type(exc).__name__}: {exc}"
            return StepOutcome((), (), (), True)
        vehicles, targets = truth.vehicle_states(), truth.target_states()
        if not (np.isfinite(vehicles).all() and np.isfinite(targets).all()):
            self.k += 1
            self.status, self.reason = "failed", f"non-finite state at step {self.k}"
            return StepOutcome((), (), (), True)
        self.k += 1
        self.vehicles, self.targets = vehicles, targets
        before = task.active.copy()
        events = task.update(self.k, vehicles, targets)
        visible, fixes, depth_obs = self.sensors.observe(truth, sunk, task.active, vehicles, targets)
        self.tracker.step(fixes, depth_obs)
        self.history.add_state(vehicles, targets, task.active, truth.depth_ref(), self.tracker.river.mean)
        self.last_sunk, self.last_visible, self.last_fixes = sunk, visible, fixes
        left = np.flatnonzero(before & ~task.active).tolist()
        by = task.rescued_by.tolist()
        rescued = tuple(j for j in left if by[j] >= 0)
        lost = tuple(j for j in left if by[j] < 0)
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
            plan=plan, plan_target_ids=plan_target_ids, planner_ms=planner_ms, events=outcome.events,
            hidden=self.sensors.hidden.copy())

    def result(self) -> EpisodeResult:
        """The episode's result so far (its :meth:`~EpisodeResult.summary` is ``summary.json``)."""
        task = self.task
        return EpisodeResult(
            scenario=self.scenario.name, planner=self.label, fidelity=self.factors.fidelity,
            seed=self.seed, status=self.status, reason=self.reason, steps=self.k,
            n_targets=self.scenario.n_targets, rescue_times=list(task.rescue_times), max_steps=self.limit,
            wall_s=time.perf_counter() - self._t_wall, rescue_points=list(task.rescue_points),
            lost=list(task.lost), factors=self.factors, physics=self.truth.diagnostics(),
            extra=self._sight_counts(),
            **self.history.arrays())

    def _sight_counts(self) -> dict[str, int]:
        """With ``ray`` sensing, the victim-steps (and vehicle–victim pair-steps) the terrain hid."""
        if self.factors.sensing != "ray":
            return {}
        return {"hidden_by_terrain": self.sensors.hidden_steps,
                "pairs_hidden_by_terrain": self.sensors.hidden_pair_steps}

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


def _play_step(stepper: EpisodeStepper, planner: Planner, observers: Sequence[Observer],
               on_substep: SubstepCallback | None) -> None:
    """One planning step k -> k+1: plan on the belief (timed), move the world, tell observers."""
    belief = stepper.belief()
    t0 = time.perf_counter()
    plan = planner.plan(belief)
    ms = (time.perf_counter() - t0) * 1e3
    outcome = stepper.step(plan.controls, on_substep)
    if outcome.failed:
        return
    stepper.history.add_plan(plan, belief.target_ids, ms)
    if observers:  # the record is for observers only
        record = stepper.record(plan, belief.target_ids, outcome, ms)
        for ob in observers:
            ob.on_step(record, stepper.truth)


def _planner(planner: str | Planner, options: Mapping[str, Any] | None,
             rng: np.random.Generator) -> Planner:
    pl = make_planner(planner, **dict(options or {})) if isinstance(planner, str) else planner
    pl.reset(rng)
    return pl


def run_episode(
    scenario: Scenario,
    planner: str | Planner = "nbo",
    fidelity: str | Factors = "kinematic",
    seed: int = 0,
    *,
    vehicles: str | None = None,
    victims: str | None = None,
    sensing: str | None = None,
    planner_options: Mapping[str, Any] | None = None,
    fidelity_options: Mapping[str, Any] | None = None,
    observers: Sequence[Observer] = (),
    max_steps: int | None = None,
) -> EpisodeResult:
    """Run one episode and return its result.

    Args:
        scenario: the scenario (see :func:`aavsim.config.load_scenario`).
        planner: a registered planner name or a planner instance.
        fidelity: a preset name (``"kinematic"``, ``"mujoco"``) or the :class:`Factors`.
        seed: fixes every random draw of the episode.
        vehicles, victims, sensing: override the preset's factor (:mod:`aavsim.sim.factors`).
        planner_options, fidelity_options: keyword options of the planner's config (when given by
            name) and of the MuJoCo world (e.g. its timestep).
        observers: recorders that watch the episode.
        max_steps: override of ``scenario.episode.max_steps`` (for short runs).

    Returns:
        The result; a physics failure gives ``status="failed"`` and its ``reason``.
    Raises:
        UnknownNameError, ConfigError: an unknown factor, or factors that cannot go together.
    """
    factors = fidelity if isinstance(fidelity, Factors) else resolve(
        fidelity, vehicles=vehicles, victims=victims, sensing=sensing)
    pl = _planner(planner, planner_options, streams(seed)["planner"])
    name = getattr(pl, "name", type(pl).__name__)
    stepper = EpisodeStepper(scenario, factors, seed, max_steps=max_steps,
                             fidelity_options=fidelity_options, label=name)
    truth = stepper.truth
    try:
        start = EpisodeStart(scenario, name, truth.fidelity, seed, truth, truth.vehicle_states(),
                             truth.vehicle_poses(), truth.target_states(), truth.depth_ref(), factors)
        for ob in observers:
            ob.on_start(start)
        on_substep = _substep_callback(observers, truth)  # observers choose in on_start
        while not stepper.done:
            _play_step(stepper, pl, observers, on_substep)
        result = stepper.result()
        for ob in observers:
            ob.on_end(result)
        return result
    except BaseException:
        # An episode that raises still releases what its observers hold (video writer, GL).
        for ob in observers:
            ob.close()
        raise
    finally:
        truth.close()

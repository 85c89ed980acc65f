"""``aavsim/Rescue-v0``: the flood-rescue task as a Gymnasium environment.

One :meth:`RescueEnv.step` is one planning period T of the episode (the runner's step; see
:mod:`aavsim.envs.stepper`), at either fidelity. The agent sees what a planner's belief holds
and commands every vehicle; the true world, the sensors and the trackers are the simulator's.

Observation (a ``Dict`` with fixed shapes for the scenario, N vehicles, M targets; float64):

- ``vehicles`` (N, 4): (p_m, q_m, v_mps, θ_rad), fully observed;
- ``track_means`` (M, 4): each target's Kalman mean (p_m, ṗ_mps, q_m, q̇_mps), zeros once the
  target is out of the problem;
- ``track_covs`` (M, 4, 4): the track covariances (zeros once out of the problem);
- ``depth_ref`` (2,): the d_ref estimate (m) and its variance (m²);
- ``remaining`` (M,) int8: 1 while the target is neither rescued nor lost.

Float entries are bounded by ``±OBS_BOUND`` (a large finite box).

Action (N, 2) in [−1, 1]: per vehicle (acceleration, steering), scaled to the medium's bounds
at the vehicle's position, ``f = a₀·f_max``, ``φ = a₁·φ_max``, with the land or water bounds of
:func:`aavsim.world.control_bounds` chosen by the d_ref estimate (what a planner knows). Values
outside [−1, 1] are clipped.

Reward: every victim still waiting during the period costs 1, so the step's reward is
``−(victims unrescued at the start of the step)``: the victims still unrescued after the step
plus those rescued in it. A victim lost off the map costs the rest of the episode limit at
once, ``−(max_steps − k)``. The return is then exactly ``−Σ_j t_j``, minus the paper's total
rescue time with an unrescued victim counted as ``max_steps`` — ``−M ·`` the summary's
``avg_rescue_time``.

Episode end: ``terminated`` when every victim is rescued or lost; ``truncated`` at
``max_steps`` or when the physics fails (``info["status"] == "failed"``, ``info["reason"]``).
``info`` carries ``step``, ``events`` and ``rescued`` every step, and the ``summary``
(``summary.json``'s mapping) at the end.

``reset(seed=s)`` gives the same episode as ``aavsim run --seed s`` (the same world, sensor and
planner streams): :class:`~aavsim.envs.policy.PlannerPolicy` driving the environment reproduces
``run_episode`` exactly. ``render_mode="rgb_array"`` returns the MuJoCo scene from the chase
camera with the overlays of :mod:`aavsim.output.video` (mujoco fidelity only).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from aavsim.config import Scenario, load_scenario
from aavsim.envs.stepper import EpisodeStepper, StepOutcome
from aavsim.errors import ConfigError
from aavsim.sim.factors import resolve
from planners.base import Belief

FloatArray = NDArray[np.float64]
ENV_ID = "aavsim/Rescue-v0"
_EPISODES = itertools.count()


#: Bound of every float observation entry: a large finite box (Gymnasium's checker asks for finite
#: bounds); no state of an episode comes near it (m, m/s, rad, m²).
OBS_BOUND = 1.0e6


def _box(shape: tuple[int, ...]) -> spaces.Box:
    return spaces.Box(low=-OBS_BOUND, high=OBS_BOUND, shape=shape, dtype=np.float64)


class RescueEnv(gym.Env[dict[str, Any], FloatArray]):
    """The rescue task (see the module docstring for spaces, reward and episode end).

    Args:
        scenario: a built-in scenario name (``"I"``, ``"II"``, ``"III"``), a path to a scenario
            ``.toml``, or a :class:`~aavsim.config.Scenario`.
        fidelity: a preset, ``"kinematic"`` or ``"mujoco"``.
        vehicles, victims, sensing: the true world's factors overriding the preset's
            (:mod:`aavsim.sim.factors`; None: the preset's).
        max_steps: the episode limit (None: the scenario's ``episode.max_steps``).
        render_mode: None or ``"rgb_array"`` (mujoco fidelity).
        render_width, render_height: frame size in pixels for ``rgb_array``.
        fidelity_options: options of the true world (e.g. ``{"timestep_s": 0.01}``).

    Raises:
        ConfigError, UnknownNameError: an unknown scenario, preset, factor or render mode,
            factors that cannot go together, or ``rgb_array`` without a physics scene.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}  # noqa: RUF012 (gymnasium's API)

    def __init__(self, scenario: str | Path | Scenario = "I", fidelity: str = "kinematic", *,
                 vehicles: str | None = None, victims: str | None = None, sensing: str | None = None,
                 max_steps: int | None = None, render_mode: str | None = None,
                 render_width: int = 640, render_height: int = 360,
                 fidelity_options: Mapping[str, Any] | None = None) -> None:
        from aavsim.errors import UnknownNameError

        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(str(scenario))
        self.factors = resolve(fidelity, vehicles=vehicles, victims=victims, sensing=sensing)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise UnknownNameError("render mode", str(render_mode), self.metadata["render_modes"])
        if render_mode == "rgb_array" and not self.factors.physics_scene:
            raise ConfigError(ENV_ID, "render_mode", "rgb_array needs fidelity='mujoco' or "
                                                     "vehicles='mujoco' (there is no physics scene to render)")
        if max_steps is not None and (not isinstance(max_steps, int) or max_steps < 1):
            raise ConfigError(ENV_ID, "max_steps", f"expected an integer >= 1, got {max_steps!r}")
        self.fidelity, self.render_mode = fidelity, render_mode
        self.max_steps = max_steps
        self.fidelity_options = dict(fidelity_options or {})
        self.render_size = (int(render_width), int(render_height))
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.scenario.episode.step_s}
        n, m = self.scenario.n_vehicles, self.scenario.n_targets
        self.observation_space = spaces.Dict({
            "vehicles": _box((n, 4)), "track_means": _box((m, 4)), "track_covs": _box((m, 4, 4)),
            "depth_ref": _box((2,)), "remaining": spaces.MultiBinary(m)})
        self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(n, 2), dtype=np.float64)
        self.stepper: EpisodeStepper | None = None
        self.episode_id = -1
        self._frames: Any = None

    # -- gymnasium API ---------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start an episode; ``seed`` is ``aavsim run --seed`` (None: drawn from the env's
        generator, itself seeded by the first seeded reset)."""
        super().reset(seed=seed)
        episode_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        self._close_episode()
        self.stepper = EpisodeStepper(self.scenario, self.factors, episode_seed, max_steps=self.max_steps,
                                      fidelity_options=self.fidelity_options)
        self.episode_id = next(_EPISODES)
        return self._observation(), {"step": 0, "seed": episode_seed, "events": [], "rescued": 0}

    def step(self, action: FloatArray) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        st = self._stepper()
        if st.done:
            raise ConfigError(ENV_ID, "step", "the episode is over; call reset()")
        waiting = int(st.active.sum())
        outcome: StepOutcome = st.step(self.controls(action))
        reward = -float(waiting) - float(len(outcome.lost) * (st.limit - st.k))
        terminated = not st.active.any() and not outcome.failed
        truncated = not terminated and st.done
        info: dict[str, Any] = {"step": st.k, "events": list(outcome.events),
                                "rescued": int((st.rescued_by >= 0).sum()), "status": st.status}
        if st.reason:
            info["reason"] = st.reason
        if st.done:
            info["summary"] = st.result().summary()
        return self._observation(), reward, terminated, truncated, info

    def render(self) -> NDArray[np.uint8] | None:
        """The MuJoCo scene with overlays (``rgb_array`` at mujoco fidelity), else None."""
        if self.render_mode != "rgb_array":
            return None
        st = self._stepper()
        scene = st.truth.scene
        if scene is None:  # pragma: no cover - refused in __init__
            return None
        from aavsim.output.video import FrameRenderer, Overlay

        if self._frames is None:
            w, h = self.render_size
            self._frames = FrameRenderer(scene, self.scenario, width=w, height=h)
        points = np.full((self.scenario.n_targets, 2), np.nan)
        for pt in st.rescue_points:
            points[pt["target"]] = (pt["p_m"], pt["q_m"])
        overlay = Overlay.from_tracks(st.tracker.means(), st.tracker.covs(), st.active, points,
                                      self.scenario.n_vehicles)
        return np.asarray(self._frames.render(overlay, f"t = {st.truth.sim_time_s:.0f} s   step {st.k}"))

    def close(self) -> None:
        self._close_episode()
        super().close()

    # -- for policies ----------------------------------------------------------------------
    def belief(self) -> Belief:
        """The planner's belief at the current step (what the observation encodes)."""
        return self._stepper().belief()

    @property
    def planner_rng(self) -> np.random.Generator:
        """The episode's planner stream: what ``run_episode`` hands its planner's ``reset``."""
        return self._stepper().rngs["planner"]

    def controls(self, action: FloatArray) -> FloatArray:
        """(N, 2) physical controls (f_mps2, φ_rad) of a normalised action (clipped to [−1, 1])."""
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(self.action_space.shape), -1.0, 1.0)
        return np.asarray(a * self._stepper().control_bounds(), dtype=np.float64)

    def action_of(self, controls: FloatArray) -> FloatArray:
        """The normalised action whose :meth:`controls` are ``controls`` (N, 2), to the last bit
        where one exists (each element tried at its quotient and the two neighbouring floats)."""
        b = self._stepper().control_bounds()
        c = np.asarray(controls, dtype=np.float64)
        a = np.clip(np.divide(c, b, out=np.zeros_like(c), where=b > 0), -1.0, 1.0)
        for cand in (np.nextafter(a, np.inf), np.nextafter(a, -np.inf)):
            cand = np.clip(cand, -1.0, 1.0)
            fix = (a * b != c) & (cand * b == c)
            a = np.where(fix, cand, a)
        return a

    # -- helpers ---------------------------------------------------------------------------
    def _stepper(self) -> EpisodeStepper:
        if self.stepper is None:
            raise ConfigError(ENV_ID, "reset", "call reset() before step(), render() or belief()")
        return self.stepper

    def _observation(self) -> dict[str, Any]:
        st = self._stepper()
        on = st.active
        means = np.where(on[:, None], st.tracker.means(), 0.0)
        covs = np.where(on[:, None, None], st.tracker.covs(), 0.0)
        return {"vehicles": np.asarray(st.vehicles, dtype=np.float64),
                "track_means": np.asarray(means, dtype=np.float64),
                "track_covs": np.asarray(covs, dtype=np.float64),
                "depth_ref": np.array([st.tracker.river.mean, st.tracker.river.var], dtype=np.float64),
                "remaining": on.astype(np.int8)}

    def _close_episode(self) -> None:
        if self._frames is not None:
            self._frames.close()
            self._frames = None
        if self.stepper is not None:
            self.stepper.close()
            self.stepper = None

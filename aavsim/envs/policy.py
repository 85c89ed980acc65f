"""Any registered planner as a policy of :class:`~aavsim.envs.rescue.RescueEnv`, so that an
agent and NBO (or greedy) are compared on the same environment and the same seeds.

A :class:`PlannerPolicy` reads the environment's belief (the same one its observation encodes),
asks the planner for a plan, and returns the normalised action whose scaled controls are the
plan's controls to the last bit. On the first call of an episode it resets the planner with the
episode's planner stream, as :func:`~aavsim.sim.episode.run_episode` does, so a planner driven
through the environment gives exactly the ``run_episode`` episode of the same seed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from aavsim.envs.rescue import RescueEnv
from planners.base import Plan, Planner, make_planner

FloatArray = NDArray[np.float64]
#: A policy: (observation, info) → normalised action (N, 2).
Policy = Callable[[dict[str, Any], dict[str, Any]], FloatArray]


def _core(env: gym.Env[Any, Any]) -> RescueEnv:
    core = env.unwrapped
    if not isinstance(core, RescueEnv):
        raise TypeError(f"expected an aavsim/Rescue-v0 environment, got {type(core).__name__}")
    return core


class PlannerPolicy:
    """A planner acting through the environment.

    Args:
        env: the environment (wrappers allowed; the rescue env is found by ``env.unwrapped``).
        planner: a registered planner name (``aavsim planners``) or a planner instance.
        **options: the planner's config options when given by name (e.g. ``horizon=4``).

    Attributes:
        last_plan: the plan behind the last action (for logging).
    """

    def __init__(self, env: gym.Env[Any, Any], planner: str | Planner = "nbo", **options: Any) -> None:
        self.env = _core(env)
        self.planner = make_planner(planner, **options) if isinstance(planner, str) else planner
        self.name = str(getattr(self.planner, "name", type(self.planner).__name__))
        self._episode = -2
        self.last_plan: Plan | None = None

    def __call__(self, observation: dict[str, Any], info: dict[str, Any] | None = None) -> FloatArray:
        env = self.env
        if env.episode_id != self._episode:
            self.planner.reset(env.planner_rng)
            self._episode = env.episode_id
        self.last_plan = self.planner.plan(env.belief())
        return env.action_of(self.last_plan.controls)


def run_policy(env: gym.Env[Any, Any], policy: Policy, seed: int) -> dict[str, Any]:
    """Run one episode of ``env`` from ``reset(seed=seed)`` under ``policy``.

    Returns:
        The episode's summary (``summary.json``'s mapping), with ``return`` (the sum of rewards)
        added.
    """
    obs, info = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        total += float(reward)
        if terminated or truncated:
            return {**info["summary"], "return": total}

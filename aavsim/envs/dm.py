"""A ``dm_env`` adapter of :class:`~aavsim.envs.rescue.RescueEnv`, for dm_control-style agents.

``reset()`` starts episode i (counting from 0) with seed ``seed + i``; ``step()`` after the last
step of an episode starts the next one, as ``dm_env`` prescribes. Rewards and observations are
the Gymnasium environment's; the discount is 1 until the last step, where a terminated episode
gives 0 and a truncated one (the limit, or a physics failure) keeps 1.
"""

from __future__ import annotations

from typing import Any

import dm_env
import gymnasium as gym
import numpy as np
from dm_env import specs

from aavsim.envs.rescue import RescueEnv


def _spec(name: str, space: gym.Space[Any]) -> specs.Array:
    if isinstance(space, gym.spaces.MultiBinary):
        return specs.BoundedArray(space.shape, np.int8, 0, 1, name=name)
    assert isinstance(space, gym.spaces.Box)
    if np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)):
        return specs.BoundedArray(space.shape, space.dtype, space.low, space.high, name=name)
    return specs.Array(space.shape, space.dtype, name=name)


class DmEnvAdapter(dm_env.Environment):
    """``dm_env.Environment`` over a rescue environment.

    Args:
        env: a :class:`RescueEnv` (or ``gymnasium.make("aavsim/Rescue-v0", ...)``).
        seed: the first episode's seed.
    """

    def __init__(self, env: gym.Env[Any, Any], seed: int = 0) -> None:
        if not isinstance(env.unwrapped, RescueEnv):
            raise TypeError(f"expected an aavsim/Rescue-v0 environment, got {type(env.unwrapped).__name__}")
        self.env = env
        self.seed = int(seed)
        self.episodes = 0
        self._need_reset = True
        self.last_info: dict[str, Any] = {}

    def reset(self) -> dm_env.TimeStep:
        obs, self.last_info = self.env.reset(seed=self.seed + self.episodes)
        self.episodes += 1
        self._need_reset = False
        return dm_env.restart(obs)

    def step(self, action: Any) -> dm_env.TimeStep:
        if self._need_reset:
            return self.reset()
        obs, reward, terminated, truncated, self.last_info = self.env.step(np.asarray(action))
        if terminated:
            self._need_reset = True
            return dm_env.termination(float(reward), obs)
        if truncated:
            self._need_reset = True
            return dm_env.truncation(float(reward), obs)
        return dm_env.transition(float(reward), obs)

    def observation_spec(self) -> dict[str, specs.Array]:
        space = self.env.observation_space
        assert isinstance(space, gym.spaces.Dict)
        return {k: _spec(k, s) for k, s in space.spaces.items()}

    def action_spec(self) -> specs.BoundedArray:
        space = self.env.action_space
        assert isinstance(space, gym.spaces.Box)
        return specs.BoundedArray(space.shape, space.dtype, space.low, space.high, name="action")

    def reward_spec(self) -> specs.Array:
        return specs.Array((), np.float64, name="reward")

    def close(self) -> None:
        self.env.close()

"""Environments for learning agents: the rescue task as Gymnasium ``aavsim/Rescue-v0``
(registered when this package is imported) and a ``dm_env`` adapter.

    import gymnasium as gym
    import aavsim.envs

    env = gym.make("aavsim/Rescue-v0", scenario="I", fidelity="kinematic")

:class:`~aavsim.envs.policy.PlannerPolicy` runs any registered planner as a policy of the same
environment; :mod:`aavsim.envs.stepper` is the episode stepped one period at a time.
"""

from __future__ import annotations

import gymnasium as gym

from aavsim.envs.dm import DmEnvAdapter
from aavsim.envs.policy import PlannerPolicy, Policy, run_policy
from aavsim.envs.rescue import ENV_ID, RescueEnv
from aavsim.envs.stepper import FACTORS, EpisodeStepper

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="aavsim.envs.rescue:RescueEnv")

__all__ = ["ENV_ID", "FACTORS", "DmEnvAdapter", "EpisodeStepper", "PlannerPolicy", "Policy", "RescueEnv",
           "run_policy"]

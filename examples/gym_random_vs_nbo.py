"""The Gymnasium environment ``aavsim/Rescue-v0``: a random policy against NBO acting through it.

The return is minus the total rescue time (an unrescued victim counts as the episode limit).

    python examples/gym_random_vs_nbo.py [--scenario I] [--episodes 3] [--max-steps 300]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import aavsim.envs  # noqa: F401  (registers aavsim/Rescue-v0)
from aavsim.envs import PlannerPolicy, run_policy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default="I")
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--max-steps", type=int, default=300)
    args = ap.parse_args()
    env = gym.make("aavsim/Rescue-v0", scenario=args.scenario, fidelity="kinematic", max_steps=args.max_steps)
    rng = np.random.default_rng(0)
    space = env.action_space

    def random_policy(obs, info):  # type: ignore[no-untyped-def]
        return rng.uniform(space.low, space.high)

    for label, policy in (("random", random_policy), ("nbo", PlannerPolicy(env, "nbo"))):
        returns = [run_policy(env, policy, seed)["return"] for seed in range(args.episodes)]
        print(f"{label:<7} mean return {np.mean(returns):.1f} over {args.episodes} episodes")
    env.close()


if __name__ == "__main__":
    main()

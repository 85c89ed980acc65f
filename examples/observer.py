"""An observer watches an episode without changing it: here, each victim's closest approach.

    python examples/observer.py [--scenario III] [--seed 0] [--max-steps 300]
"""

from __future__ import annotations

import argparse

import numpy as np

from aavsim.config import load_scenario
from aavsim.sim import Observer, run_episode


class ClosestApproach(Observer):
    """The nearest any vehicle came to each victim (m)."""

    def on_start(self, start):  # type: ignore[no-untyped-def]
        self.best = np.full(start.scenario.n_targets, np.inf)

    def on_step(self, record, truth):  # type: ignore[no-untyped-def]
        gap = np.hypot(record.vehicles[:, None, 0] - record.targets[None, :, 0],
                       record.vehicles[:, None, 1] - record.targets[None, :, 2])
        self.best = np.minimum(self.best, gap.min(axis=0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default="III")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-steps", type=int, default=None)
    args = ap.parse_args()
    watch = ClosestApproach()
    result = run_episode(load_scenario(args.scenario), "nbo", "kinematic", args.seed, observers=[watch],
                         max_steps=args.max_steps)
    print(f"average rescue time {result.avg_rescue_time:.1f} steps; rescue times {result.rescue_times}")
    print("closest approach per victim (m):", " ".join(f"{b:.1f}" for b in watch.best))


if __name__ == "__main__":
    main()

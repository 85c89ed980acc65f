"""A planner of your own: a class with ``reset(rng)`` and ``plan(belief) -> Plan``, registered by
name and run like the built-ins; a campaign loads it with
``aavsim campaign --plugin examples/planner_plugin.py --planners pursuit,greedy``.

    python examples/planner_plugin.py [--scenario I] [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np

from aavsim.config import load_scenario
from aavsim.sim import run_episode
from planners.base import Belief, Plan, register


@register("pursuit")
class PursuitPlanner:
    """Full throttle, steering each vehicle at target i mod M's track mean."""

    name = "pursuit"

    def reset(self, rng: np.random.Generator) -> None:
        """Deterministic: the stream is unused."""

    def plan(self, belief: Belief) -> Plan:
        n, m = belief.n_vehicles, belief.n_targets
        assign = (np.arange(n) % m).astype(np.int64)
        veh = belief.vehicles
        tgt = belief.target_means[assign][:, [0, 2]]
        bearing = np.arctan2(tgt[:, 1] - veh[:, 1], tgt[:, 0] - veh[:, 0])
        err = np.angle(np.exp(1j * (bearing - veh[:, 3])))
        bounds = belief.model.control_bounds(veh, belief.depth_ref_m)  # (f_max, φ_max, v_max) of the medium
        controls = np.column_stack([bounds[:, 0], np.clip(-err, -bounds[:, 1], bounds[:, 1])])  # φ > 0 turns right
        return Plan(controls=controls, assignment=assign, nominal_paths=np.repeat(veh[:, None, :2], 2, axis=1),
                    target_paths=np.repeat(belief.target_means[:, None, [0, 2]], 2, axis=1), objective=0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default="I")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    for name in ("pursuit", "greedy"):
        r = run_episode(scenario, name, "kinematic", args.seed)
        print(f"{name:<8} average rescue time {r.avg_rescue_time:.1f} steps, rescued {r.rescued}/{scenario.n_targets}")


if __name__ == "__main__":
    main()

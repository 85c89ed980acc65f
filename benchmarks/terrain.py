"""Speed of the general world's kinematic episodes, as ratios against the paper's V in one process.

    python benchmarks/terrain.py [--seeds 0 1 2 3] [--max-steps 80] [--rounds 3]

For each planner, the CPU per episode step (``time.process_time``) of kinematic episodes on
``I`` and ``III`` (the analytic V), on ``I`` as a grid (the same V sampled on a 1 m grid with its
river along p = 0: the grid's own cost on the same episode), and on the grid scenarios
``meander``, ``floodplain`` and ``heightmap`` (3 vehicles each); rounds alternate the scenarios
so that the host's drift falls on all of them. Prints the medians over rounds and each one's
ratio to the V scenario with as many vehicles (``I`` or ``III``).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from aavsim.config import load_scenario, with_overrides
from aavsim.sim.episode import run_episode


def scenarios() -> dict[str, object]:
    """The scenarios compared, by label (the grid world's scenarios load their grids once here)."""
    v = load_scenario("I")
    v_grid = dataclasses.replace(with_overrides(v, {"river.centreline_m": [[0.0, 150.0], [0.0, -400.0]]}),
                                 name="I-grid")
    return {"I": v, "I as a grid": v_grid, "III": load_scenario("III"), "meander": load_scenario("meander"),
            "floodplain": load_scenario("floodplain"), "heightmap": load_scenario("heightmap")}


def cost_per_step(scenario: object, planner: str, seeds: list[int], max_steps: int) -> float:
    """CPU milliseconds per episode step over the seeds."""
    t0, steps = time.process_time(), 0
    for seed in seeds:
        r = run_episode(scenario, planner, "kinematic", seed, max_steps=max_steps)  # type: ignore[arg-type]
        steps += r.steps
    return 1000.0 * (time.process_time() - t0) / max(steps, 1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    ap.add_argument("--max-steps", type=int, default=80)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--planners", nargs="+", default=["greedy", "nbo"])
    args = ap.parse_args()
    scen = scenarios()
    for planner in args.planners:  # warm up: compile and load every kernel once
        for s in scen.values():
            run_episode(s, planner, "kinematic", 0, max_steps=3)  # type: ignore[arg-type]
    print("| planner | scenario | CPU ms per step (median of rounds) | ratio to the V of its size (I: 2 vehicles, "
          "III: 3) |")
    print("| --- | --- | --- | --- |")
    for planner in args.planners:
        got: dict[str, list[float]] = {k: [] for k in scen}
        for _ in range(args.rounds):
            for label, s in scen.items():
                got[label].append(cost_per_step(s, planner, args.seeds, args.max_steps))
        for label, xs in got.items():
            m = statistics.median(xs)
            ref = "III" if scen[label].n_vehicles == 3 else "I"  # type: ignore[attr-defined]
            print(f"| {planner} | {label} | {m:.3f} | {m / statistics.median(got[ref]):.2f} ({ref}) |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

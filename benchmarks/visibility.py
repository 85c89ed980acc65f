"""How long MuJoCo victims stay out of sight, against the paper's sinking model (not CI).

The ``ray`` sensing factor sees a victim only when the top of its body is within
``SURFACE_TOLERANCE_M`` of the surface and the terrain does not block the line. This script
drifts each scenario's victims in the MuJoCo world (vehicles parked on their banks, controls
zero, the sinking process of :mod:`aavsim.sim.sensing` driving the victims' buoyancy loss) and
counts, per victim-step:

- ``sunk``: the paper's sinking process has the victim under (what ``paper`` sensing hides);
- ``hidden, not sunk``: the ``ray`` sensor does not see it although the paper's process has it
  surfaced (the resurfacing time after a sink, or anything else that keeps the body under);
- per sink event, the steps until the victim is seen again (the paper's sink lasts
  ``sink_steps``, mean 2 steps for [1, 3]).

Usage (from the repository root)::

    MUJOCO_GL=egl python benchmarks/visibility.py --scenarios I II III --seeds 100 101 102 103 104 --steps 120
"""

from __future__ import annotations

import argparse

import numpy as np

from aavsim.config import load_scenario
from aavsim.physics.mujoco_truth import MujocoTruth
from aavsim.sim.sensing import SinkProcess


def _episode(name: str, seed: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """(steps, M) sunk and seen-by-vehicle-0 flags for one scenario and seed."""
    s = load_scenario(name)
    rng = np.random.default_rng(seed)
    truth = MujocoTruth(s, np.random.default_rng(rng.integers(2**63)))
    sink = SinkProcess(s.n_targets, s.sensor, np.random.default_rng(rng.integers(2**63)))
    m = s.n_targets
    active = np.ones(m, dtype=bool)
    sunk_all, seen_all = np.zeros((steps, m), bool), np.zeros((steps, m), bool)
    targets = np.arange(m, dtype=np.int64)
    try:
        for k in range(steps):
            sunk = sink.step()
            truth.step(np.zeros((s.n_vehicles, 2)), active, sunk)
            seen = np.zeros(m, dtype=bool)
            for i in range(s.n_vehicles):
                seen |= truth.line_of_sight(i, targets)
            sunk_all[k], seen_all[k] = sunk, seen
    finally:
        truth.close()
    return sunk_all, seen_all


def _return_times(sunk: np.ndarray, seen: np.ndarray) -> list[int]:
    """Per sink event (a step where a victim starts sinking), steps until it is seen again."""
    out = []
    for j in range(sunk.shape[1]):
        for k in range(1, sunk.shape[0]):
            if sunk[k, j] and not sunk[k - 1, j]:
                after = np.flatnonzero(seen[k:, j])
                if after.size:
                    out.append(int(after[0]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["I", "II", "III"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[100, 101, 102, 103, 104])
    ap.add_argument("--steps", type=int, default=120)
    a = ap.parse_args()
    print("| scenario | seeds | victim-steps | sunk (paper) | hidden, not sunk (ray) | "
          "steps from a sink to the next sighting: mean / p90 (paper: the sink itself) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name in a.scenarios:
        sunk_l, seen_l, ret = [], [], []
        for seed in a.seeds:
            sunk, seen = _episode(name, seed, a.steps)
            sunk_l.append(sunk)
            seen_l.append(seen)
            ret += _return_times(sunk, seen)
        sunk, seen = np.concatenate(sunk_l), np.concatenate(seen_l)
        lo, hi = load_scenario(name).sensor.sink_steps
        print(f"| {name} | {a.seeds[0]}–{a.seeds[-1]} | {sunk.size} | {sunk.mean():.1%} | "
              f"{(~seen & ~sunk).mean():.1%} | {np.mean(ret):.1f} / {np.quantile(ret, 0.9):.0f} "
              f"(paper {0.5 * (lo + hi):.1f}) |", flush=True)


if __name__ == "__main__":
    main()

"""How far the victims move from the nominal belief's prediction, per kind of victim (by hand).

    python benchmarks/predictability.py [--scenarios I II III] [--seeds 100 … 119] [--steps 60]

NBO scores a plan on the nominal belief: every victim moves on at its tracked velocity for the
horizon (eq 16 with F constant-velocity, H = 6 steps of T = 1 s), greedy on one step. This
measures, in the same world (MuJoCo vehicles, paper sensing) with only the victims changed
(``current``: numpy, carried by the current with eq 5's turbulence; ``mujoco``: floating bodies),
the error of that prediction h steps ahead:

- *model*: the true state at t extrapolated at constant velocity, against the true position at
  t + h (how far the victims' own motion departs from the constant-velocity model);
- *belief*: the track mean at t (after the step's update) extrapolated the same way, against the
  true position at t + h (what the planner sees: tracking error included).

Only victims still in the problem at t and t + h count; the planner is ``greedy`` for every
world (victims do not react to it; it only decides when they leave the problem). Prints the RMS
error (m) per scenario, victim kind and h, and the ratio mujoco / current.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from aavsim.config import load_scenario
from aavsim.sim.episode import Observer, StepRecord, run_episode

HORIZONS = (1, 3, 6)


class _Keep(Observer):
    """Keeps every step's true target states, track means and the active flags."""

    def __init__(self) -> None:
        self.true: list[np.ndarray] = []
        self.means: list[np.ndarray] = []
        self.active: list[np.ndarray] = []

    def on_step(self, record: StepRecord, truth: Any) -> None:
        self.true.append(record.targets.copy())
        self.means.append(record.track_means.copy())
        self.active.append(record.active.copy())


def errors(keep: _Keep, h: int, step_s: float) -> tuple[list[float], list[float]]:
    """Squared prediction errors h steps ahead: (model, belief), over every counted victim-step."""
    model: list[float] = []
    belief: list[float] = []
    for t in range(len(keep.true) - h):
        ok = keep.active[t] & keep.active[t + h]
        for src, out in ((keep.true[t], model), (keep.means[t], belief)):
            pred = src[ok][:, [0, 2]] + h * step_s * src[ok][:, [1, 3]]
            err = pred - keep.true[t + h][ok][:, [0, 2]]
            out.extend((err**2).sum(axis=1).tolist())
    return model, belief


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["I", "II", "III"])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(100, 120)))
    ap.add_argument("--steps", type=int, default=60)
    a = ap.parse_args()
    print("| scenario | h (steps) | model RMS, current / mujoco (m) | ratio "
          "| belief RMS, current / mujoco (m) | ratio | victim-steps, current / mujoco |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for sc in a.scenarios:
        s = load_scenario(sc)
        sq: dict[tuple[str, int], tuple[list[float], list[float]]] = {}
        for victims in ("current", "mujoco"):
            for seed in a.seeds:
                keep = _Keep()
                run_episode(s, "greedy", "mujoco", seed, victims=victims, sensing="paper",
                            max_steps=a.steps, observers=[keep])
                for h in HORIZONS:
                    m, b = errors(keep, h, s.episode.step_s)
                    acc = sq.setdefault((victims, h), ([], []))
                    acc[0].extend(m)
                    acc[1].extend(b)
        for h in HORIZONS:
            (mc, bc), (mm, bm) = sq[("current", h)], sq[("mujoco", h)]
            rms = [float(np.sqrt(np.mean(x))) if x else float("nan") for x in (mc, mm, bc, bm)]
            print(f"| {sc} | {h} | {rms[0]:.2f} / {rms[1]:.2f} | {rms[1] / rms[0]:.2f} | "
                  f"{rms[2]:.2f} / {rms[3]:.2f} | {rms[3] / rms[2]:.2f} | {len(mc)} / {len(mm)} |", flush=True)


if __name__ == "__main__":
    main()

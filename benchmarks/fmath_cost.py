"""What :mod:`aavsim.fmath` (the C library's log, exp and atan2) costs against numpy's own (by hand).

    python benchmarks/fmath_cost.py [--seed 0]

A whole-episode A/B cannot measure it: numpy's functions differ in the last bit on AVX-512
machines, so the two runs follow different trajectories. Instead, each episode is run once with
every ``fmath`` call's arguments recorded; both implementations are then timed on exactly those
calls (best of three, in this process), and the difference is given as a share of the episode's
CPU time. Prints one line per scenario × planner × fidelity.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from aavsim import fmath
from aavsim.config import load_scenario
from aavsim.sim.episode import run_episode

NAMES = ("log", "exp", "arctan2")
CELLS = (("I", "mujoco"), ("III", "mujoco"), ("III", "kinematic"))


def _install(fns: dict[str, Callable[..., Any]]) -> None:
    for name in NAMES:
        setattr(fmath, name, fns[name])


def _recorded_calls(scenario: str, planner: str, fidelity: str, seed: int,
                    own: dict[str, Callable[..., Any]]) -> list[tuple[str, list[np.ndarray]]]:
    calls: list[tuple[str, list[np.ndarray]]] = []

    def recorder(name: str) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            calls.append((name, [np.array(a, copy=True) for a in args]))
            return own[name](*args, **kwargs)
        return call

    _install({name: recorder(name) for name in NAMES})
    try:
        run_episode(load_scenario(scenario), planner, fidelity, seed)
    finally:
        _install(own)
    return calls


def _replay_s(calls: list[tuple[str, list[np.ndarray]]], fns: dict[str, Callable[..., Any]]) -> float:
    t = time.perf_counter()
    for name, args in calls:
        fns[name](*args)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    own = {name: getattr(fmath, name) for name in NAMES}
    plain: dict[str, Callable[..., Any]] = {"log": np.log, "exp": np.exp, "arctan2": np.arctan2}
    for scenario, fidelity in CELLS:
        for planner in ("nbo", "greedy"):
            run_episode(load_scenario(scenario), planner, fidelity, a.seed + 1, max_steps=5)  # builds, compiles
            t = time.process_time()
            run_episode(load_scenario(scenario), planner, fidelity, a.seed)
            episode_s = time.process_time() - t
            calls = _recorded_calls(scenario, planner, fidelity, a.seed, own)
            best = {k: min(_replay_s(calls, fns) for _ in range(3)) for k, fns in (("fmath", own), ("numpy", plain))}
            print(f"{scenario} {planner} {fidelity}: episode {episode_s * 1e3:.0f} ms CPU, {len(calls)} calls; "
                  f"fmath {best['fmath'] * 1e3:.2f} ms, numpy {best['numpy'] * 1e3:.2f} ms "
                  f"(×{best['fmath'] / best['numpy']:.1f}): "
                  f"{100 * (best['fmath'] - best['numpy']) / episode_s:+.1f} % of the episode")


if __name__ == "__main__":
    main()

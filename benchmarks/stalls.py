"""How often vehicles stall in the river: stopped, far from their victim, for many steps (by hand).

    python benchmarks/stalls.py [--scenarios I II III] [--seeds 0 … 29] [--jobs 2] [--out FILE]

A vehicle-step is *stalled* when the vehicle is in the river (the true depth at its position is
positive), its speed through the water is below 0.1 m/s, the victim its plan is assigned to is
still in the problem and more than 10 m away, and this has held for at least 10 consecutive
steps (the count includes those 10). This is the absorbing state of a short-horizon plan with
eq (17)'s distance cost-to-go: stopped facing away from a victim, every turn first moves away
(in water a vehicle turns at most ≈ 0.058 rad per step, and only while accelerating or braking),
so (18)'s argmin keeps braking while the current carries vehicle and victim downstream
(``planners.nbo.NBOPlanner.escape_stalls`` is the escape ``nbo-primitives`` uses).

Worlds (``--worlds``): ``paper`` (kinematic vehicles, eq 5 victims), ``current`` (MuJoCo
vehicles, numpy victims carried by the current, paper sensing) and ``floating`` (MuJoCo vehicles
and floating MuJoCo victims, paper sensing): the ladder's world without the vehicles' physics and
the two worlds that differ only in the victims. Planners (``--planners``): registered names, or
``name:option=value`` for one option (``nbo-primitives:stall_escape=false`` is the variant
without the escape). Prints a markdown table: per scenario, world and planner the mean average
rescue time, the stalled vehicle-steps summed over the seeds and the episodes with any.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from aavsim import world
from aavsim.config import load_scenario, parse_value
from aavsim.sim.episode import Observer, StepRecord, run_episode

#: A stalled vehicle moves slower than this through the water (m/s) ...
STALL_SPEED_MPS = 0.1
#: ... while its victim is farther than this (m) ...
STALL_DISTANCE_M = 10.0
#: ... for at least this many consecutive steps.
STALL_STEPS = 10

WORLDS = {
    "paper": {"vehicles": "kinematic", "victims": "paper", "sensing": "paper"},
    "current": {"vehicles": "mujoco", "victims": "current", "sensing": "paper"},
    "floating": {"vehicles": "mujoco", "victims": "mujoco", "sensing": "paper"},
}


class _Stalls(Observer):
    """Counts the stalled vehicle-steps of one episode (see the module docstring)."""

    def __init__(self, scenario: Any) -> None:
        self.s = scenario
        self.run = np.zeros(scenario.n_vehicles, dtype=np.int64)
        self.stalled = 0

    def on_step(self, record: StepRecord, truth: Any) -> None:
        v, t = record.vehicles, record.targets
        ids = record.plan_target_ids
        if not ids.size:  # nothing left to rescue
            self.run[:] = 0
            return
        g = ids[record.plan.assignment]
        far = record.active[g] & (np.hypot(*(v[:, :2] - t[g][:, [0, 2]]).T) > STALL_DISTANCE_M)
        wet = world.in_river(self.s.terrain, v[:, 0], v[:, 1], record.depth_ref_true_m)
        self.run = np.where(wet & (np.abs(v[:, 2]) < STALL_SPEED_MPS) & far, self.run + 1, 0)
        self.stalled += STALL_STEPS * int((self.run == STALL_STEPS).sum()) + int((self.run > STALL_STEPS).sum())


def parse_planner(spec: str) -> tuple[str, dict[str, Any]]:
    """``name`` or ``name:option=value`` (the value as on the command line,
    :func:`aavsim.config.parse_value`)."""
    name, _, opt = spec.partition(":")
    if not opt:
        return name, {}
    key, _, raw = opt.partition("=")
    return name, {key: parse_value(raw)}


def episode(job: tuple[str, str, str, int]) -> tuple[str, str, str, int, float, int]:
    """One episode: (scenario, world, planner spec, seed, average rescue time, stalled steps)."""
    sc, wname, spec, seed = job
    s = load_scenario(sc)
    name, options = parse_planner(spec)
    obs = _Stalls(s)
    r = run_episode(s, name, "kinematic", seed, planner_options=options or None, observers=[obs],
                    **WORLDS[wname])
    return sc, wname, spec, seed, float(r.summary()["avg_rescue_time"]), obs.stalled


def table(rows: Sequence[tuple[str, str, str, int, float, int]]) -> str:
    """The markdown table of :func:`episode` results."""
    cells: dict[tuple[str, str, str], list[tuple[float, int]]] = {}
    for sc, w, p, _, art, st in rows:
        cells.setdefault((sc, w, p), []).append((art, st))
    out = ["| scenario | world | planner | seeds | mean average rescue time | stalled vehicle-steps | "
           "episodes with a stall |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for (sc, w, p), vals in cells.items():
        art = np.array([a for a, _ in vals])
        st = np.array([x for _, x in vals])
        out.append(f"| {sc} | {w} | {p} | {len(vals)} | {art.mean():.1f} | {int(st.sum())} | "
                   f"{int((st > 0).sum())}/{len(vals)} |")
    return "\n".join(out) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["I", "II", "III"])
    ap.add_argument("--worlds", nargs="+", default=list(WORLDS), choices=list(WORLDS))
    ap.add_argument("--planners", nargs="+",
                    default=["greedy", "nbo", "nbo-primitives:stall_escape=false", "nbo-primitives"])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(30)))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=None, help="also write the table to this file")
    a = ap.parse_args(argv)
    jobs = [(sc, w, p, s) for sc in a.scenarios for w in a.worlds for p in a.planners for s in a.seeds]
    with ProcessPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(episode, jobs, chunksize=4))
    text = table(rows)
    print(text)
    if a.out:
        with open(a.out, "w", encoding="utf-8") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

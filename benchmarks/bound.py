"""How fast could any planner rescue? A lower bound and a clairvoyant oracle, kinematic world.

For each scenario and seed the true victim trajectories and river level are reproduced exactly
as an episode draws them (the world stream; victims do not depend on the vehicles). Then, per
vehicle–victim pair:

- **bound** (a lower bound on any planner's rescue time of that victim by that vehicle): a
  relaxed vehicle that may point anywhere at any time (no steering limit), with the model's
  speed limits (land: from rest, +f_max,land T per step up to v_max,land; water: at most
  v_max,water) and the current's drift counted only where it helps. It drives on land to any
  point of the bank of its side (the bank at the narrowest river of the episode so far), then
  through the water; the victim's true position at step n must be within the rescue radius.
  The pair bound is the first n at which that is possible. Each victim's bound is the minimum
  over vehicles, and the scenario bound the mean over victims (victims that no vehicle can
  reach before the episode limit count as the limit, as in the average rescue time).
- **oracle** (achievable in the kinematic world, not a bound): each vehicle knows the victim's
  future true positions and drives full throttle toward an aim point, a fixed future position
  of its victim or a lead point a fixed number of steps ahead, steering in proportion to the
  heading error; the best of these ~300 manoeuvres per pair, then the best assignment of
  distinct vehicles to victims (vehicles do not interact in the kinematic world).
- **perfect information** (``--perfect``): the planners in episodes whose sensors are exact
  (σ = 1 mm, no sinking, river depth variance 10⁻⁶ m²), on the same true worlds.
- **best achieved**: per seed, the least of the oracle and of every planner episode on that
  seed (with ``--mc`` and ``--perfect``): an achievable average rescue time (by a selector that
  knows in advance which is best), so an upper estimate of the clairvoyant optimum. The ratio
  that any planner could reach against greedy is, seed by seed, at best the bound's and, in
  practice, no better than the best achieved unless a planner beats everything measured here.

Run::

    python benchmarks/bound.py --first-seed 100 --seeds 50 --mc /tmp/mc100/planners_mc.json

``--mc`` (the ``planners_mc.json`` of ``benchmarks/paper.py`` on the same seeds, repeatable,
``PATH#LABEL`` to tell option runs apart) adds the planners' average rescue times and the paired
ratios to greedy. Writes
``benchmarks/results/planner_bound.md``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paper import make_scenario, mean_ci, ratio_ci  # benchmarks/ is not a package

from aavsim import world
from aavsim.config import Scenario
from aavsim.sim.episode import run_episode, streams
from aavsim.sim.truth import KinematicTruth
from aavsim.world import step_normalised_kernel

RESULTS = Path(__file__).resolve().parent / "results"


def true_world(s: Scenario, seed: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Victim positions (steps+1, M, 2) and river levels d_ref (steps+1,) of the episode ``seed``."""
    truth = KinematicTruth(s, streams(seed)["world"])
    m = len(s.targets)
    pos, dref = [truth.target_states()[:, [0, 2]]], [truth.depth_ref()]
    zero = np.zeros((len(s.vehicles), 2))
    for _ in range(steps):
        truth.step(zero, np.ones(m, dtype=bool), np.zeros(m, dtype=bool))
        pos.append(truth.target_states()[:, [0, 2]])
        dref.append(truth.depth_ref())
    return np.array(pos), np.array(dref)


def land_reach(s: Scenario, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Largest distance (m) a vehicle starting at rest covers on land by each step, and its
    largest speed (m/s) at each step, both (steps+1,)."""
    lnd, T = s.vehicle.land, s.episode.step_s
    out, speed = np.zeros(steps + 1), np.zeros(steps + 1)
    for k in range(steps):
        out[k + 1] = out[k] + speed[k] * T
        speed[k + 1] = min(speed[k] + lnd.max_accel_mps2 * T, lnd.max_speed_mps)
    return out, speed


def pair_bound(s: Scenario, start: np.ndarray, victim: np.ndarray, dref: np.ndarray) -> int:
    """First step n at which the relaxed vehicle can be within the rescue radius (see the module).

    Path budget: the land profile up to the step k that reaches the entry point B, its overshoot
    past B in that step, one more step at up to the land speed (eq 19 caps the speed by the
    medium the step starts in, so the first step that starts in the water may still carry the
    land speed), then v_max,water per step.
    """
    steps = victim.shape[0] - 1
    side = 1.0 if start[0] > 0 else -1.0
    slope = s.terrain.slope_east if side > 0 else s.terrain.slope_west
    wat, T, r = s.vehicle.water, s.episode.step_s, s.episode.rescue_radius_m
    reach, speed = land_reach(s, steps)
    qb = np.arange(-400.0, 150.5, 0.5)  # bank entry points along the valley (m)
    for n in range(1, steps + 1):
        bank = float(np.min(dref[: n + 1])) / slope  # the narrowest river so far: the least water
        px, qx = victim[n]
        if side * px >= bank:  # the victim is on land on the vehicle's side: land only
            if np.hypot(px - start[0], qx - start[1]) - r <= reach[n]:
                return n
            continue
        land = np.hypot(side * bank - start[0], qb - start[1])  # (B,)
        k = np.searchsorted(reach, land)  # the step that reaches each entry point
        ok = k <= n
        if not ok.any():
            continue
        kk = np.minimum(k, n)
        budget = (reach[kk] - land) + np.where(n > kk, speed[kk] * T, 0.0) \
            + wat.max_speed_mps * T * np.maximum(n - kk - 1, 0)
        wmax = float(world.surface_speed_kernel(s.river.c1_mps, s.river.c2, np.array(float(np.max(dref[: n + 1])))))
        drift = wmax * (n - kk) * T  # the current only pushes south, at most w_max per step in water
        dq = qx - qb  # own motion needed in q, less the drift where it helps (victim to the south)
        own_q = np.where(dq < 0.0, np.maximum(-dq - drift, 0.0), dq)
        need = np.hypot(abs(px - side * bank), own_q) - r
        if np.any(ok & (need <= budget)):
            return n
    return steps + 1


def oracle_pairs(s: Scenario, victims: np.ndarray, dref: np.ndarray) -> np.ndarray:
    """(N, M) first step at which vehicle i reaches victim j with the best clairvoyant manoeuvre."""
    model = world.WorldModel.truth(s)
    k, r = model.constants, s.episode.rescue_radius_m
    steps = victims.shape[0] - 1
    s0 = world.initial_vehicle_states(s)
    n, m = s0.shape[0], victims.shape[1]
    aims = [("fixed", a) for a in range(0, 121, 2)] + [("lead", a) for a in range(0, 41, 2)]
    gains = np.array([1.0, 3.0, 10.0])
    c = len(aims) * gains.size
    kind = np.repeat(np.array([a[0] == "lead" for a in aims]), gains.size)
    ahead = np.repeat(np.array([a[1] for a in aims]), gains.size)
    gain = np.tile(gains, len(aims))
    st = np.broadcast_to(s0[:, None, None, :], (n, m, c, 4)).copy()
    p, q, v, th = (st[..., i] for i in range(4))
    first = np.full((n, m, c), steps + 1)
    jj = np.arange(m)[None, :, None]
    for step in range(steps):
        t_aim = np.where(kind, np.minimum(step + ahead, steps), np.minimum(ahead, steps))
        aim = victims[t_aim[None, None, :], jj]  # (1, M, C, 2)
        err = np.arctan2(aim[..., 1] - q, aim[..., 0] - p) - th
        err = (err + np.pi) % (2.0 * np.pi) - np.pi
        u_phi = -np.clip(gain * err, -1.0, 1.0)  # eq (19): a positive steer turns clockwise
        p, q, v, th = step_normalised_kernel(k, p, q, v, th, 1.0, u_phi, float(dref[step]))
        d = np.hypot(p - victims[step + 1, :, 0][None, :, None], q - victims[step + 1, :, 1][None, :, None])
        first = np.where((first > steps) & (d <= r), step + 1, first)
    return first.min(axis=2)


def assign_mean(times: np.ndarray, cap: int) -> float:
    """Least mean over victims of times[g(j), j] with distinct vehicles g(j), each capped at ``cap``."""
    n, m = times.shape
    t = np.minimum(times, cap)
    return min(float(np.mean([t[g[j], j] for j in range(m)])) for g in itertools.permutations(range(n), m))


def evaluate(name: str, seeds: Sequence[int]) -> dict[int, dict[str, float]]:
    """Per seed: the scenario bound, the per-victim best oracle, and the assigned oracle."""
    s = make_scenario(name)
    cap = s.episode.max_steps
    out = {}
    for seed in seeds:
        victims, dref = true_world(s, seed, cap)
        s0 = world.initial_vehicle_states(s)
        lb = np.array([[pair_bound(s, s0[i], victims[:, j], dref) for j in range(victims.shape[1])]
                       for i in range(s0.shape[0])])
        orc = oracle_pairs(s, victims, dref)
        out[seed] = {"bound": float(np.minimum(lb.min(axis=0), cap).mean()),
                     "oracle_each": float(np.minimum(orc.min(axis=0), cap).mean()),
                     "oracle": assign_mean(orc, cap)}
    return out


def perfect_information(name: str, planners: Sequence[str], seeds: Sequence[int]) -> dict[str, list[float]]:
    """Average rescue times of ``planners`` with exact sensors (see the module docstring)."""
    import dataclasses

    base = make_scenario(name)
    s = dataclasses.replace(base, sensor=dataclasses.replace(base.sensor, target_sigma_m=1e-3, sink_prob=0.0,
                                                             depth_var_m2=1e-6))
    return {f"{p} (perfect information)": [run_episode(s, p, "kinematic", sd).avg_rescue_time for sd in seeds]
            for p in planners}


def report(names: Sequence[str], seeds: Sequence[int], mc: list[dict[str, Any]] | None,
           perfect: Sequence[str] = ()) -> list[str]:
    """Markdown table: bound, oracles and planners with paired ratios to greedy."""
    lines = ["| scenario | quantity | mean | 95 % CI | ratio to greedy [95 % CI] |", "| --- | --- | --- | --- | --- |"]
    for name in names:
        res = evaluate(name, seeds)
        rows: dict[str, list[float]] = {k: [res[sd][k] for sd in seeds] for k in ("bound", "oracle", "oracle_each")}
        for r in mc or []:
            if r["scenario"] == name and r["fidelity"] == "kinematic" and r["seed"] in res:
                label = r["planner"] + r.get("label", "")
                rows.setdefault(label, [float("nan")] * len(seeds))[list(seeds).index(r["seed"])] = \
                    r["avg_rescue_time"]
        rows.update(perfect_information(name, perfect, seeds))
        achieved = [k for k in rows if k not in ("bound", "oracle_each")]
        rows["best achieved"] = list(np.min([rows[k] for k in achieved], axis=0))
        greedy = rows.get("greedy")
        for key, vals in rows.items():
            m, lo, hi = mean_ci(vals)
            ratio = "–"
            if greedy is not None and key != "greedy":
                rr, rlo, rhi = ratio_ci(vals, greedy)
                ratio = f"{rr:.2f} [{rlo:.2f}, {rhi:.2f}]"
            lines.append(f"| {name} | {key} | {m:.1f} | [{lo:.1f}, {hi:.1f}] | {ratio} |")
            print(lines[-1])
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """Compute and write the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="spare,I,II,III")
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--mc", action="append", default=[],
                    help="planners_mc.json of benchmarks/paper.py on the same seeds, PATH or PATH#LABEL "
                         "(LABEL is appended to the planner names); repeatable")
    ap.add_argument("--perfect", default="", help="planners to run with exact sensors, e.g. greedy,nbo")
    ap.add_argument("--out", type=Path, default=RESULTS / "planner_bound.md")
    args = ap.parse_args(argv)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    mc: list[dict[str, Any]] = []
    for item in args.mc:
        path, _, label = item.partition("#")
        mc += [{**r, "label": label} for r in json.loads(Path(path).read_text(encoding="utf-8"))]
    lines = report([n for n in args.scenarios.split(",") if n], seeds, mc, [p for p in args.perfect.split(",") if p])
    head = ["# Rescue-time bound and clairvoyant oracle (kinematic world)", "",
            f"Seeds {seeds[0]}–{seeds[-1]}; see `benchmarks/bound.py` for the definitions. Command: "
            f"`python benchmarks/bound.py {' '.join(argv or [])}`", ""]
    args.out.write_text("\n".join(head + lines) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""What calibration recovers: calibrated scenario files, and the paired ladder comparison.

    python benchmarks/calibration.py make [--scenarios I,II,III,spare] [--seed 0]
    python benchmarks/calibration.py compare --paper DIR [--paper DIR ...] --calibrated DIR [...]
                                             [--kinematic DIR ...] [--out FILE.md]

``make`` runs ``aavsim calibrate`` on each scenario and writes the scenario with its fitted
``[planner_model]`` table to ``benchmarks/scenarios/calibrated/<name>.toml`` (named
``<name>-cal``; the true world is the scenario's own), and the fits to
``benchmarks/results/calibration.json`` and ``calibration.md``.

``compare`` reads campaigns' ``results.csv`` (the scenario's model, the calibrated model and,
optionally, the rung below the physics vehicle: kinematic vehicles with the current-driven
victims) and prints, per scenario × world × planner: the mean average rescue time with each
model, the paired difference calibrated − scenario's model with a 95 % bootstrap interval (the
same seeds), and, on the physics-vehicle rung, the share of that rung's cost the calibration
recovers: ``(scenario's − calibrated) / (scenario's − kinematic rung)``.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from aavsim import calibrate  # noqa: E402
from aavsim.config import load_scenario  # noqa: E402

SOURCES = {"spare": ROOT / "benchmarks" / "scenarios" / "spare.toml"}
OUT_DIR = ROOT / "benchmarks" / "scenarios" / "calibrated"
RESULTS = ROOT / "benchmarks" / "results"
PLANNERS = ("nbo", "nbo-primitives", "nbo-decentralised", "greedy")
VEHICLE_RUNG = ("mujoco", "mujoco", "paper")
BELOW = ("kinematic", "current", "paper")


def _source(name: str) -> Path:
    return SOURCES.get(name, ROOT / "aavsim" / "scenarios" / f"{name}.toml")


def make(names: list[str], seed: int) -> None:
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    fits, lines = {}, ["# Calibration of the planner's vehicle model", "",
                       f"`python benchmarks/calibration.py make --scenarios {','.join(names)} --seed {seed}` "
                       "(each is `aavsim calibrate --scenario S --seed N`). Parameters with their 95 % "
                       "cluster-robust intervals; prediction errors (RMSE) on held-out manoeuvres (seed N+1) and "
                       "NBO MuJoCo episodes (seeds N+1000, N+1001), before (the scenario's model) → after.", ""]
    for name in names:
        s = load_scenario(_source(name))
        c = calibrate.calibrate(s, seed)
        text = _source(name).read_text(encoding="utf-8")
        text = re.sub(r'^name = ".*"$', f'name = "{s.name}-cal"', text, count=1, flags=re.M)
        (OUT_DIR / f"{name}.toml").write_text(text.rstrip() + "\n\n" + calibrate.table_toml(c), encoding="utf-8")
        fits[name] = c.as_json()
        lines += [f"## {name}", "", "```", calibrate.report(c), "```", ""]
        print(calibrate.report(c), flush=True)
    (RESULTS / "calibration.json").write_text(json.dumps(fits, indent=1), encoding="utf-8")
    (RESULTS / "calibration.md").write_text("\n".join(lines), encoding="utf-8")


def _rows(dirs: list[str]) -> dict[tuple[str, str, tuple[str, str, str]], dict[int, float]]:
    out: dict[tuple[str, str, tuple[str, str, str]], dict[int, float]] = defaultdict(dict)
    for d in dirs:
        with open(Path(d) / "results.csv", encoding="utf-8") as f:
            for r in csv.DictReader(f):
                if r["status"] != "ok":
                    continue
                name = Path(r["scenario"]).stem if r["scenario"].endswith(".toml") else r["scenario"]
                key = (name.removesuffix("-cal"), r["planner"], (r["vehicles"], r["victims"], r["sensing"]))
                out[key][int(r["seed"])] = float(r["avg_rescue_time"])
    return out


def _paired(a: dict[Any, float], b: dict[Any, float], resamples: int = 4000) -> tuple[float, float, float, int]:
    seeds = sorted(set(a) & set(b))
    d = np.array([b[s] - a[s] for s in seeds])
    rng = np.random.default_rng(20261224)
    boot = d[rng.integers(0, d.size, (resamples, d.size))].mean(axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return float(d.mean()), float(lo), float(hi), d.size


def _recovered(pa: dict[Any, float], ca: dict[Any, float], below: dict[Any, float] | None) -> tuple[str, str]:
    """The rung's cost over the kinematic rung below and the share of it calibration recovers."""
    if not below:
        return "–", "–"
    common = sorted(set(pa) & set(ca) & set(below))
    cost = float(np.mean([pa[s] - below[s] for s in common]))
    gain = float(np.mean([pa[s] - ca[s] for s in common]))
    return f"{cost:+.1f}", (f"{gain / cost:.0%}" if abs(cost) > 1.0 else "–")


def _order(key: tuple[str, str, tuple[str, str, str]]) -> tuple[str, tuple[str, str, str], int]:
    return key[0], key[2], PLANNERS.index(key[1]) if key[1] in PLANNERS else 9


def compare(paper: list[str], cal: list[str], kinematic: list[str]) -> str:
    """The per-cell table and, per world × planner, the same pooled over the scenarios."""
    pa, ca, ki = _rows(paper), _rows(cal), _rows(kinematic)
    head = ("| {} | world | planner | n | scenario's model | calibrated | calibrated − scenario's [95 % CI] "
            "| rung cost | recovered |")
    lines = [head.format("scenario"), "|---|---|---|---|---|---|---|---|---|"]
    pooled: dict[tuple[tuple[str, str, str], str], list[dict[Any, float]]] = defaultdict(lambda: [{}, {}, {}])
    for key in sorted((k for k in ca if k in pa), key=_order):
        scen, planner, world = key
        mean, lo, hi, n = _paired(pa[key], ca[key])
        seeds = sorted(set(pa[key]) & set(ca[key]))
        below = ki.get((scen, planner, BELOW)) if world[0] == "mujoco" and world[2] == "paper" else None
        cost, rec = _recovered(pa[key], ca[key], below)
        mp, mc = np.mean([pa[key][s] for s in seeds]), np.mean([ca[key][s] for s in seeds])
        lines.append(f"| {scen} | {'/'.join(world)} | {planner} | {n} | {mp:.1f} | {mc:.1f} | "
                     f"{mean:+.1f} [{lo:+.1f}, {hi:+.1f}] | {cost} | {rec} |")
        for i, src in enumerate((pa[key], ca[key], below or {})):
            pooled[(world, planner)][i].update({(scen, s): v for s, v in src.items()})
    lines += ["", head.format("pooled over"), "|---|---|---|---|---|---|---|---|---|"]
    for (world, planner), (p_, c_, b_) in sorted(pooled.items(), key=lambda kv: (kv[0][0], PLANNERS.index(kv[0][1]))):
        mean, lo, hi, n = _paired(p_, c_)
        seeds = sorted(set(p_) & set(c_))
        cost, rec = _recovered(p_, c_, b_ or None)
        lines.append(f"| scenarios | {'/'.join(world)} | {planner} | {n} | {np.mean([p_[s] for s in seeds]):.1f} | "
                     f"{np.mean([c_[s] for s in seeds]):.1f} | {mean:+.1f} [{lo:+.1f}, {hi:+.1f}] | {cost} | {rec} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    mk = sub.add_parser("make")
    mk.add_argument("--scenarios", default="I,II,III,spare")
    mk.add_argument("--seed", type=int, default=0)
    cp = sub.add_parser("compare")
    cp.add_argument("--paper", action="append", required=True)
    cp.add_argument("--calibrated", action="append", required=True)
    cp.add_argument("--kinematic", action="append", default=[])
    cp.add_argument("--out", type=Path)
    args = ap.parse_args()
    if args.cmd == "make":
        make(args.scenarios.split(","), args.seed)
        return
    table = compare(args.paper, args.calibrated, args.kinematic)
    print(table)
    if args.out:
        args.out.write_text(table + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()

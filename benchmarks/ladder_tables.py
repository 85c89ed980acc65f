"""Markdown tables for the README from a fidelity-ladder campaign's ``summary.json`` (and an
optional second campaign run in one other world, e.g. MuJoCo vehicles with numpy victims).

    python benchmarks/ladder_tables.py LADDER_DIR [--extra DIR] [--rungs-of-planners ...]

Prints: per world (the ladder's first and last rung, and the extra world) mean average rescue
time [95 % CI] per scenario × planner with the ratio to greedy, and the ladder's paired changes.
Also: the ratio of each planner to greedy paired by seed with a 95 % bootstrap interval, from
``results.csv`` (the same seeds run for every planner).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

PLANNERS = ("nbo", "nbo-primitives", "nbo-decentralised", "greedy")


def _fmt_ci(mean: float, ci: list[float]) -> str:
    return f"{mean:.1f} [{ci[0]:.1f}, {ci[1]:.1f}]"


def paired_ratio(rows: list[dict[str, str]], world: tuple[str, str, str], scenario: str, planner: str,
                 resamples: int = 4000, seed: int = 20130101) -> tuple[float, float, float] | None:
    """mean(planner)/mean(greedy) over the seeds both ran, with a paired bootstrap 95 % interval."""
    def by_seed(p: str) -> dict[str, float]:
        return {r["seed"]: float(r["avg_rescue_time"]) for r in rows
                if (r["vehicles"], r["victims"], r["sensing"]) == world and r["scenario"] == scenario
                and r["planner"] == p and r["status"] == "ok"}
    a, g = by_seed(planner), by_seed("greedy")
    seeds = sorted(set(a) & set(g))
    if not seeds:
        return None
    x, y = np.array([a[s] for s in seeds]), np.array([g[s] for s in seeds])
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(seeds), size=(resamples, len(seeds)))
    ratios = x[idx].mean(axis=1) / y[idx].mean(axis=1)
    return float(x.mean() / y.mean()), float(np.percentile(ratios, 2.5)), float(np.percentile(ratios, 97.5))


def world_table(cells: list[dict], rows: list[dict[str, str]], world: tuple[str, str, str]) -> str:
    scen = list(dict.fromkeys(c["scenario"] for c in cells))
    out = ["| scenario | " + " | ".join(PLANNERS) + " | ratio to greedy, paired by seed: " +
           ", ".join(PLANNERS[:-1]) + " |", "|---|" + "---|" * (len(PLANNERS) + 1)]
    for s in scen:
        got = {c["planner"]: c for c in cells if c["scenario"] == s
               and (c["vehicles"], c["victims"], c["sensing"]) == world}
        if not got:
            continue
        means = [(_fmt_ci(got[p]["mean"], got[p]["ci95"]) if p in got else "–") for p in PLANNERS]
        ratios = []
        for p in PLANNERS[:-1]:
            r = paired_ratio(rows, world, s, p)
            ratios.append("–" if r is None else (f"**{r[0]:.2f}** [{r[1]:.2f}, {r[2]:.2f}]" if r[2] < 1.0
                                                   else f"{r[0]:.2f} [{r[1]:.2f}, {r[2]:.2f}]"))
        out.append(f"| {Path(s).stem} | " + " | ".join(means) + " | " + "; ".join(ratios) + " |")
    return "\n".join(out)


def ladder_table(ladder: list[dict]) -> str:
    out = ["| scenario | planner | paper world | victims `current`: Δ | + vehicles and victims `mujoco`: Δ "
           "| + sensing `ray`: Δ | mujoco world |", "|---|---|---|---|---|---|---|"]
    for entry in ladder:
        r = entry["rungs"]
        def delta(x: dict) -> str:
            c = x["change"]
            if c is None:
                return "–"
            text = f"{c['mean']:+.1f} [{c['ci95'][0]:+.1f}, {c['ci95'][1]:+.1f}]"
            return f"**{text}**" if c["ci95"][0] > 0 or c["ci95"][1] < 0 else text
        out.append(f"| {Path(entry['scenario']).stem} | {entry['planner']} | {_fmt_ci(r[0]['mean'], r[0]['ci95'])} | "
                   f"{delta(r[1])} | {delta(r[2])} | {delta(r[3])} | {_fmt_ci(r[3]['mean'], r[3]['ci95'])} |")
    return "\n".join(out)


def rescue_rates(cells: list[dict], world: tuple[str, str, str]) -> str:
    by = defaultdict(list)
    for c in cells:
        if (c["vehicles"], c["victims"], c["sensing"]) == world:
            by[c["planner"]].append(f"{round(100 * c['rescue_rate'])}")
    return "; ".join(f"{p} {'/'.join(v)} %" for p, v in by.items())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("ladder", type=Path)
    ap.add_argument("--extra", type=Path, default=None)
    args = ap.parse_args()
    summary = json.loads((args.ladder / "summary.json").read_text())
    with (args.ladder / "results.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    cells = summary["cells"]
    worlds = {"paper world (kinematic)": ("kinematic", "paper", "paper"),
              "victims current": ("kinematic", "current", "paper"),
              "vehicles + victims mujoco, paper sensing": ("mujoco", "mujoco", "paper"),
              "mujoco world": ("mujoco", "mujoco", "ray")}
    if args.extra is not None:
        extra = json.loads((args.extra / "summary.json").read_text())
        with (args.extra / "results.csv").open(newline="", encoding="utf-8") as f:
            rows += list(csv.DictReader(f))
        cells = cells + extra["cells"]
        worlds["vehicles mujoco, victims current, paper sensing"] = ("mujoco", "current", "paper")
    for name, w in worlds.items():
        print(f"\n### {name}\n\n{world_table(cells, rows, w)}\n\nrescue rates: {rescue_rates(cells, w)}")
    print(f"\n### ladder\n\n{ladder_table(summary['ladder'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

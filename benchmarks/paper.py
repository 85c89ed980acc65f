"""The paper's Monte Carlo comparison (section 5, Figs 9–11) at kinematic fidelity.

Scenarios I–III × {nbo, greedy} × the same seeds (0–49 by default). Prints per scenario the mean
and median average rescue time, the rescue rate (runs in which every victim was rescued), the
NBO/greedy ratio of the means beside the paper's (36/64, 45/62, 48/76), and writes
``benchmarks/results/paper.md`` and the cumulative-frequency plots ``cdf_<scenario>.png``.

Run by hand (a few minutes on one core)::

    /work/venv/bin/python benchmarks/paper.py                 # 50 seeds, all scenarios
    /work/venv/bin/python benchmarks/paper.py --seeds 5 --scenarios I --out /tmp/p
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from aavsim.config import load_scenario
from aavsim.sim.episode import run_episode

#: The paper's average rescue times of Figs 3–8 (steps).
PAPER = {"I": {"nbo": 36.0, "greedy": 64.0}, "II": {"nbo": 45.0, "greedy": 62.0},
         "III": {"nbo": 48.0, "greedy": 76.0}}
RESULTS = Path(__file__).resolve().parent / "results"


def _one(job: tuple[str, str, int, dict[str, Any], int | None]) -> dict[str, Any]:
    scenario, planner, seed, options, max_steps = job
    r = run_episode(load_scenario(scenario), planner, "kinematic", seed, planner_options=options,
                    max_steps=max_steps)
    return {"scenario": scenario, "planner": planner, "seed": seed,
            "avg_rescue_time": r.avg_rescue_time, "rescued": r.rescued,
            "n_targets": r.n_targets, "steps": r.steps,
            "planner_ms_median": float(np.median(r.planner_ms)) if r.planner_ms else None}


def _stats(rows: list[dict[str, Any]]) -> dict[str, float]:
    av = np.array([r["avg_rescue_time"] for r in rows])
    full = sum(r["rescued"] == r["n_targets"] for r in rows)
    ms = [r["planner_ms_median"] for r in rows if r["planner_ms_median"] is not None]
    return {"mean": float(av.mean()), "median": float(np.median(av)), "full": full,
            "runs": len(rows), "ms": float(np.median(ms)) if ms else float("nan")}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the comparison; returns 0 when it ran (targets are reported, not enforced)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50, help="seeds 0..N-1 (default 50)")
    ap.add_argument("--scenarios", default="I,II,III")
    ap.add_argument("--planners", default="nbo,greedy")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--nbo-options", default="{}", help='JSON options for nbo, e.g. {"horizon": 8}')
    ap.add_argument("--max-steps", type=int, default=None,
                    help="episode limit override (smoke runs only; default: the scenario's)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    scenarios = [s for s in args.scenarios.split(",") if s]
    planners = [p for p in args.planners.split(",") if p]
    nbo_options = json.loads(args.nbo_options)
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = [(sc, pl, seed, nbo_options if pl == "nbo" else {}, args.max_steps)
            for sc in scenarios for pl in planners for seed in range(args.seeds)]
    t0 = time.perf_counter()
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            rows = list(ex.map(_one, jobs, chunksize=4))
    else:
        rows = [_one(j) for j in jobs]
    wall = time.perf_counter() - t0

    from aavsim.output.plots import plot_cdf

    lines = [
        "# NBO vs greedy, kinematic Monte Carlo (paper section 5, Figs 9–11)",
        "",
        f"Seeds 0–{args.seeds - 1}, the same seeds for every planner. Average rescue time in "
        "steps (an unrescued victim counts as 300). *All rescued* = runs in which every victim "
        "was rescued. Ratio = NBO mean / greedy mean; the paper's ratio is of its single runs "
        "(Figs 3–8).",
        "",
        f"Command: `python benchmarks/paper.py --seeds {args.seeds} --scenarios "
        f"{args.scenarios}" + (f" --nbo-options '{args.nbo_options}'" if nbo_options else "")
        + f"` ({wall:.0f} s wall, {args.jobs} process(es)).",
        "",
        "| scenario | planner | mean | median | all rescued | planner ms (median) | paper |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    ratio_lines = ["", "| scenario | NBO/greedy (ours) | NBO/greedy (paper) |", "| --- | --- | --- |"]
    print(f"{'scen':5} {'planner':8} {'mean':>7} {'median':>7} {'all-resc':>9} {'ms':>6} paper")
    for sc in scenarios:
        by_pl: dict[str, list[float]] = {}
        stats: dict[str, dict[str, float]] = {}
        for pl in planners:
            sel = [r for r in rows if r["scenario"] == sc and r["planner"] == pl]
            stats[pl] = _stats(sel)
            by_pl[pl] = [r["avg_rescue_time"] for r in sel]
            st = stats[pl]
            paper = PAPER.get(sc, {}).get(pl)
            print(f"{sc:5} {pl:8} {st['mean']:7.1f} {st['median']:7.1f} "
                  f"{st['full']:4d}/{st['runs']:<4d} {st['ms']:6.2f} {paper}")
            lines.append(f"| {sc} | {pl} | {st['mean']:.1f} | {st['median']:.1f} | "
                         f"{st['full']}/{st['runs']} | {st['ms']:.2f} | {paper} |")
        if "nbo" in stats and "greedy" in stats:
            ratio = stats["nbo"]["mean"] / stats["greedy"]["mean"]
            pr = PAPER[sc]["nbo"] / PAPER[sc]["greedy"] if sc in PAPER else float("nan")
            print(f"{sc:5} NBO/greedy mean ratio {ratio:.2f} (paper {pr:.2f}); target <= 0.80")
            ratio_lines.append(f"| {sc} | {ratio:.2f} | {pr:.2f} |")
        plot_cdf(by_pl, args.out / f"cdf_{sc}.png",
                 f"Scenario {sc}, kinematic, {args.seeds} runs",
                 paper=PAPER.get(sc))
    (args.out / "paper.md").write_text("\n".join(lines + ratio_lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out / 'paper.md'} ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    sys.exit(main())

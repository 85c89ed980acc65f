"""Monte Carlo of every planner (the paper's section 5, Figs 9–11, extended): rescue times.

Scenarios I–III and ``spare`` (three vehicles, two victims, a noisier sensor: more vehicles than
victims, not one of the paper's) × planners × fidelities × the same seeds for every planner.
Prints and writes ``benchmarks/results/planners_mc.md`` (or ``--out``) with, per scenario,
fidelity and planner: the mean average rescue time (steps; an unrescued victim counts as the
step limit) with its 95 % confidence interval (Student t), the ratio of means to the greedy
baseline with a 95 % paired-bootstrap interval over seeds, the share of runs with every victim
rescued, and the median / p95 planner ms per step; and a JSON file of every run.

Run by hand (nice, one core)::

    python benchmarks/paper.py --seeds 50 --mujoco-seeds 0                  # kinematic only
    python benchmarks/paper.py --seeds 50 --mujoco-seeds 50 --jobs 2         # the full table
    python benchmarks/paper.py --seeds 50 --pivot-model --out /tmp/pivot     # the model deviation off
    python benchmarks/paper.py --first-seed 100 --seeds 20                   # other seeds

``--pivot-model`` runs the kinematic model (world and planners) without the consistency fix of
:func:`aavsim.world.applied_speed`: a stopped vehicle that brakes while steered turns by eq (19)
with the commanded acceleration, as before the fix, to measure what the deviation changes.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from aavsim import world
from aavsim.config import Scenario, TargetStart, load_scenario
from aavsim.sim.episode import run_episode

#: The paper's average rescue times of Figs 3–8 (steps).
PAPER = {"I": {"nbo": 36.0, "greedy": 64.0}, "II": {"nbo": 45.0, "greedy": 62.0},
         "III": {"nbo": 48.0, "greedy": 76.0}}
RESULTS = Path(__file__).resolve().parent / "results"
PLANNERS = ("nbo", "nbo-primitives", "nbo-decentralised", "greedy")


def scenario_spare() -> Scenario:
    """More vehicles than victims: III's three vehicles, two victims, a noisier sensor (σ = 2 m)."""
    base = load_scenario("III")
    return dataclasses.replace(base, name="spare", targets=(TargetStart(-15.0, 90.0), TargetStart(20.0, 60.0)),
                               sensor=dataclasses.replace(base.sensor, target_sigma_m=2.0),
                               source="<benchmark spare>")


def make_scenario(name: str) -> Scenario:
    """A named scenario: I–III from the package, ``spare`` from :func:`scenario_spare`."""
    return scenario_spare() if name == "spare" else load_scenario(name)


def _pivot_applied_speed(v: Any, f: Any, phi: Any, v_max: Any, step_s: float) -> tuple[Any, Any]:
    """The model before the consistency fix: the commanded f turns the vehicle even at rest."""
    raw = v + np.multiply(f, step_s * np.cos(phi))
    v1 = np.minimum(np.maximum(raw, 0.0), v_max)
    return v1, np.broadcast_to(np.asarray(f, dtype=float), v1.shape)


Job = tuple[str, str, str, int, dict[str, Any], bool, int | None]


def _one(job: Job) -> dict[str, Any]:
    scenario, planner, fidelity, seed, options, pivot, max_steps = job
    if pivot:
        world.applied_speed = _pivot_applied_speed
    r = run_episode(make_scenario(scenario), planner, fidelity, seed, planner_options=options,
                    max_steps=max_steps)
    ms = np.asarray(r.planner_ms, dtype=float)
    return {"scenario": scenario, "planner": planner, "fidelity": fidelity, "seed": seed,
            "avg_rescue_time": float(r.avg_rescue_time), "rescued": r.rescued, "n_targets": r.n_targets,
            "steps": r.steps, "status": r.status, "ms_median": float(np.median(ms)) if ms.size else None,
            "ms_p95": float(np.percentile(ms, 95)) if ms.size else None}


def mean_ci(x: Sequence[float]) -> tuple[float, float, float]:
    """Mean and its 95 % Student-t confidence interval."""
    a = np.asarray(x, dtype=float)
    m = float(a.mean())
    if a.size < 2:
        return m, float("nan"), float("nan")
    half = float(stats.t.ppf(0.975, a.size - 1) * a.std(ddof=1) / np.sqrt(a.size))
    return m, m - half, m + half


def ratio_ci(x: Sequence[float], y: Sequence[float], draws: int = 4000) -> tuple[float, float, float]:
    """mean(x) / mean(y) over paired seeds and its 95 % paired-bootstrap interval (fixed stream)."""
    a, b = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    rng = np.random.default_rng(12345)
    idx = rng.integers(0, a.size, (draws, a.size))
    boot = a[idx].mean(axis=1) / b[idx].mean(axis=1)
    return float(a.mean() / b.mean()), float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))


def table(rows: list[dict[str, Any]]) -> list[str]:
    """Markdown table of the runs: one line per scenario × fidelity × planner."""
    out = ["| scenario | fidelity | planner | runs | mean | 95 % CI | ratio to greedy [95 % CI] "
           "| all rescued | ms/step median | ms/step p95 | paper |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    keys = sorted({(r["scenario"], r["fidelity"]) for r in rows}, key=lambda k: (k[1] != "kinematic", k))
    for sc, fid in keys:
        sel = [r for r in rows if r["scenario"] == sc and r["fidelity"] == fid]
        base = {r["seed"]: r["avg_rescue_time"] for r in sel if r["planner"] == "greedy"}
        for pl in [p for p in PLANNERS if any(r["planner"] == p for r in sel)]:
            mine = sorted((r for r in sel if r["planner"] == pl), key=lambda r: r["seed"])
            m, lo, hi = mean_ci([r["avg_rescue_time"] for r in mine])
            ratio = "–"
            if pl != "greedy" and all(r["seed"] in base for r in mine):
                rr, rlo, rhi = ratio_ci([r["avg_rescue_time"] for r in mine], [base[r["seed"]] for r in mine])
                ratio = f"{rr:.2f} [{rlo:.2f}, {rhi:.2f}]"
            full = sum(r["rescued"] == r["n_targets"] for r in mine)
            ms = [r["ms_median"] for r in mine if r["ms_median"] is not None]
            p95 = [r["ms_p95"] for r in mine if r["ms_p95"] is not None]
            paper = PAPER.get(sc, {}).get("nbo" if pl == "nbo" else pl, "–") if fid == "kinematic" else "–"
            out.append(f"| {sc} | {fid} | {pl} | {len(mine)} | {m:.1f} | [{lo:.1f}, {hi:.1f}] | {ratio} | "
                       f"{full}/{len(mine)} | {np.median(ms):.2f} | {np.median(p95):.2f} | {paper} |")
    return out


def _jobs(args: argparse.Namespace) -> list[Job]:
    options = json.loads(args.planner_options)
    seeds = {"kinematic": args.seeds, "mujoco": args.mujoco_seeds}
    return [(sc, pl, fid, seed, options.get(pl, {}), args.pivot_model, args.max_steps)
            for fid in args.fidelities.split(",") if fid and seeds[fid] > 0
            for sc in args.scenarios.split(",") if sc
            for pl in args.planners.split(",") if pl
            for seed in range(args.first_seed, args.first_seed + seeds[fid])]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the Monte Carlo; returns 0 when it ran (targets are reported, not enforced)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50, help="kinematic seeds per cell (default 50)")
    ap.add_argument("--mujoco-seeds", type=int, default=10, help="mujoco seeds per cell (default 10)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--scenarios", default="I,II,III,spare")
    ap.add_argument("--planners", default=",".join(PLANNERS))
    ap.add_argument("--fidelities", default="kinematic,mujoco")
    ap.add_argument("--planner-options", default="{}", help='JSON per planner, e.g. {"nbo": {"horizon": 8}}')
    ap.add_argument("--pivot-model", action="store_true", help="the model without the no-pivot fix")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--max-steps", type=int, default=None, help="episode limit (smoke runs only)")
    ap.add_argument("--plots", action="store_true", help="cumulative-frequency plots per cell")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    jobs = _jobs(args)
    t0 = time.perf_counter()
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            rows = list(ex.map(_one, jobs, chunksize=2))
    else:
        rows = [_one(j) for j in jobs]
    wall = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    cmd = "python benchmarks/paper.py " + " ".join(argv if argv is not None else sys.argv[1:])
    lines = ["# Planners Monte Carlo", "", f"Command: `{cmd}` ({wall:.0f} s wall, {args.jobs} process(es), "
             f"{len(rows)} episodes; statuses: {sorted({r['status'] for r in rows})}).", "", *table(rows)]
    (args.out / "planners_mc.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (args.out / "planners_mc.json").write_text(json.dumps(rows, indent=0), encoding="utf-8")
    print("\n".join(lines))
    if args.plots:
        plots(rows, args.out)
    return 0


def plots(rows: list[dict[str, Any]], out: Path) -> None:
    """``cdf_<fidelity>_<scenario>.png``: cumulative frequency of average rescue times per planner."""
    from aavsim.output.plots import plot_cdf

    for sc, fid in sorted({(r["scenario"], r["fidelity"]) for r in rows}):
        sel = [r for r in rows if r["scenario"] == sc and r["fidelity"] == fid]
        by_pl = {pl: [r["avg_rescue_time"] for r in sel if r["planner"] == pl] for pl in PLANNERS}
        by_pl = {k: v for k, v in by_pl.items() if v}
        runs = max(len(v) for v in by_pl.values())
        plot_cdf(by_pl, out / f"cdf_{fid}_{sc}.png", f"Scenario {sc}, {fid}, {runs} runs",
                 paper=PAPER.get(sc) if fid == "kinematic" else None)


if __name__ == "__main__":
    sys.exit(main())

"""Campaign benchmark (run by hand; minutes, not a test).

Measures, on the paper's comparison grid (scenarios I–III × planners × ``--runs`` seeds,
kinematic):

1. wall time of ``aavsim campaign`` with ``--workers 1`` and ``--workers 2``, and the speed-up;
2. the same grid on a local Ray (2 CPUs): Ray's overhead versus local processes;
3. peak RSS of the campaign process tree (parent + workers), sampled every 0.25 s during the
   2-worker run, reported at each quarter of the campaign (it should stay flat);
4. at mujoco fidelity (when ``aavsim.physics.MujocoTruth`` exists): wall time with 2 workers.

Each run is the CLI in a subprocess (``python -m aavsim campaign``), so the times include
interpreter start-up and imports, as a user sees them. Writes ``benchmarks/results/campaign.md``
and copies the 2-worker run's CDF plots beside it.

Usage::

    python benchmarks/campaign.py                      # everything, 50 runs
    python benchmarks/campaign.py --runs 5 --skip-ray  # a quick look
    python benchmarks/campaign.py --mujoco-runs 5      # mujoco grid on 5 seeds only
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


@dataclass
class Run:
    """One timed campaign."""

    label: str
    wall_s: float
    rc: int
    out: Path
    load: tuple[float, float] = (0.0, 0.0)  # 1-min load average at start and end
    cpu_s: float = 0.0  # user + system CPU of the reaped process tree
    rss_mb: list[tuple[int, float]] = field(default_factory=list)  # (rows done, tree RSS MB)


def _tree_rss_mb(proc: psutil.Process) -> float:
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.Error:
            pass
    return total / 2**20


def _rows_done(out: Path) -> int:
    try:
        return max(0, (out / "results.csv").read_bytes().count(b"\n") - 1)
    except FileNotFoundError:
        return 0


def run_campaign(label: str, out: Path, argv: list[str], sample_rss: bool = False) -> Run:
    """Run ``aavsim campaign`` fresh into ``out`` and time it."""
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, "-m", "aavsim", "campaign", *argv, "--out", str(out), "--quiet"]
    print(f"[{label}] {' '.join(cmd[1:])}", flush=True)
    load0 = os.getloadavg()[0]
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    run = Run(label, 0.0, 0, out, load=(load0, 0.0))
    stop = threading.Event()

    def sample() -> None:
        ps = psutil.Process(proc.pid)
        while not stop.is_set():
            try:
                run.rss_mb.append((_rows_done(out), _tree_rss_mb(ps)))
            except psutil.Error:
                return
            stop.wait(0.25)

    sampler = threading.Thread(target=sample, daemon=True)
    if sample_rss:
        sampler.start()
    run.rc = proc.wait()
    run.wall_s = time.perf_counter() - t0
    run.load = (load0, os.getloadavg()[0])
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    run.cpu_s = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    stop.set()
    if sample_rss:
        sampler.join()
    print(f"[{label}] {run.wall_s:.1f} s, exit {run.rc}", flush=True)
    return run


def _rss_table(run: Run, total: int) -> str:
    lines = ["| episodes done | peak tree RSS so far (MB) | RSS in this quarter (MB, max) |",
             "|---|---|---|"]
    peak = 0.0
    for q in (1, 2, 3, 4):
        lo, hi = total * (q - 1) // 4, total * q // 4
        vals = [mb for done, mb in run.rss_mb if lo <= done < hi or (q == 4 and done >= hi)]
        if vals:
            peak = max(peak, *vals)
            lines.append(f"| {lo}–{hi} | {peak:.0f} | {max(vals):.0f} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--planners", default="nbo,greedy")
    ap.add_argument("--work", type=Path, default=Path("/tmp/aavsim-bench-campaign"))
    ap.add_argument("--mujoco-runs", type=int, default=None,
                    help="seeds of the mujoco grid (default: --runs; ~13 s per episode)")
    ap.add_argument("--skip-ray", action="store_true")
    ap.add_argument("--skip-mujoco", action="store_true")
    ap.add_argument("--skip-serial", action="store_true")
    a = ap.parse_args()
    grid = ["--scenarios", "I,II,III", "--planners", a.planners, "--runs", str(a.runs),
            "--fidelity", "kinematic"]
    total = 3 * len(a.planners.split(",")) * a.runs
    runs: dict[str, Run] = {}
    if not a.skip_serial:
        runs["w1"] = run_campaign("local, 1 worker", a.work / "w1", [*grid, "--workers", "1"])
    runs["w2"] = run_campaign("local, 2 workers", a.work / "w2", [*grid, "--workers", "2"],
                              sample_rss=True)
    if not a.skip_ray:
        runs["ray"] = run_campaign("Ray (local, 2 CPUs)", a.work / "ray",
                                   [*grid, "--backend", "ray", "--workers", "2"])
    mujoco = False
    if not a.skip_mujoco:
        try:
            from aavsim.physics import MujocoTruth  # noqa: F401
            mujoco = True
        except ImportError as exc:
            print(f"mujoco fidelity unavailable: {exc}")
        if mujoco:
            mj_runs = a.mujoco_runs or a.runs
            mj = ["--scenarios", "I,II,III", "--planners", a.planners, "--runs", str(mj_runs),
                  "--fidelity", "mujoco", "--workers", "2"]
            runs["mj"] = run_campaign("mujoco, local, 2 workers", a.work / "mj", mj)

    w2 = runs["w2"]
    md = ["# Campaign benchmark", "",
          f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
          "(shared with other work while measured), Python "
          f"{platform.python_version()}. Command: `python benchmarks/campaign.py"
          f"{' '.join(sys.argv[1:]) and ' ' + ' '.join(sys.argv[1:])}`.", "",
          f"Grid: scenarios I, II, III × planners {a.planners} × {a.runs} seeds = {total} episodes, "
          "kinematic fidelity; wall time of the whole `aavsim campaign` command (start-up, imports, "
          "summary and plots included).", "",
          "| backend | workers | wall time (s) | episodes/s | speed-up vs 1 worker "
          "| CPU time (s) | cores obtained (CPU / wall) | load average (start → end) |",
          "|---|---|---|---|---|---|---|---|"]
    base = runs["w1"].wall_s if "w1" in runs else None
    for key, workers in (("w1", 1), ("w2", 2), ("ray", 2)):
        if key in runs:
            r = runs[key]
            sp = f"{base / r.wall_s:.2f}×" if base else "–"
            cpu = f"{r.cpu_s:.0f} | {r.cpu_s / r.wall_s:.2f}" if key != "ray" else "– | –"
            md.append(f"| {r.label} | {workers} | {r.wall_s:.1f} | {total / r.wall_s:.2f} | {sp} "
                      f"| {cpu} | {r.load[0]:.1f} → {r.load[1]:.1f} |")
    md += ["", "CPU time counts the campaign process and its local worker processes (Ray's "
               "workers are not children of the command, so it is not given for Ray). "
               "\"Cores obtained\" below the worker count means the machine was busy with other work: "
               "the wall times and speed-ups are then a lower bound of what an idle machine gives; "
               "CPU time per episode does not depend on the load as much."]
    if "w1" in runs:
        per_ep = runs["w1"].cpu_s / total
        md += ["", f"CPU per episode (1 worker): {per_ep:.2f} s, so an idle 2-core machine needs about "
                   f"{per_ep * total / 2:.0f} s for this grid with 2 workers."]
    if "ray" in runs:
        over = runs["ray"].wall_s - w2.wall_s
        md += ["", f"Ray overhead versus local processes on the same grid: {over:+.1f} s "
                   f"({100 * over / w2.wall_s:+.0f} %), Ray start-up included."]
    md += ["", f"Memory over the {total}-episode 2-worker campaign (parent + workers, sampled every "
               "0.25 s):", "", _rss_table(w2, total)]
    if mujoco:
        r = runs["mj"]
        n_mj = 3 * len(a.planners.split(",")) * (a.mujoco_runs or a.runs)
        md += ["", f"Mujoco fidelity, scenarios I–III × {a.planners} × {a.mujoco_runs or a.runs} "
                   f"seeds = {n_mj} episodes, 2 workers: {r.wall_s:.1f} s ({r.wall_s / 60:.1f} min, "
                   f"{r.wall_s / n_mj:.1f} s per episode, exit {r.rc}); the full "
                   f"{total}-episode grid extrapolates to {r.wall_s / n_mj * total / 60:.0f} min."]
        if (r.out / "summary.md").exists():
            md += ["", "Mujoco-fidelity summary:", "",
                   *(r.out / "summary.md").read_text(encoding="utf-8").splitlines()[4:]]
    else:
        md += ["", "Mujoco fidelity: not measured (`aavsim.physics.MujocoTruth` was not available "
                   "when this ran)."]
    summary = w2.out / "summary.md"
    if summary.exists():
        md += ["", "## Kinematic comparison (the 2-worker run's `summary.md`)", "",
               *summary.read_text(encoding="utf-8").splitlines()[2:]]
    for png in sorted(w2.out.glob("cdf_*.png")):
        shutil.copy(png, RESULTS / f"campaign_{png.name}")
        md += ["", f"![{png.stem}](campaign_{png.name})"]
    if "w1" in runs and "ray" in runs:
        same = all(_same_rows(runs["w1"].out, runs[k].out) for k in ("w2", "ray"))
        md += ["", f"Rows identical (timing columns excluded) across 1 worker, 2 workers and Ray: "
                   f"{'yes' if same else 'NO'}."]
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "campaign.md").write_text("\n".join(md) + "\n", encoding="utf-8")
    print("\n".join(md))
    return 0 if all(r.rc == 0 for r in runs.values()) else 1


def _same_rows(a: Path, b: Path) -> bool:
    import csv

    def rows(p: Path) -> list[tuple[tuple[str, str], ...]]:
        with (p / "results.csv").open(newline="", encoding="utf-8") as f:
            return sorted(tuple(sorted((k, v) for k, v in r.items()
                                       if k not in ("wall_s", "planner_ms_median")))
                          for r in csv.DictReader(f))

    return rows(a) == rows(b)


if __name__ == "__main__":
    raise SystemExit(main())

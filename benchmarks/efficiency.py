"""Campaign efficiency benchmark (Σ episode CPU / (wall × workers); run by hand, minutes, not a test).

For a kinematic campaign of the paper grid (I–III × nbo, greedy × ``--runs`` seeds) and a
MuJoCo campaign (I–III × nbo, greedy × ``--mujoco-runs`` seeds, 60 episodes by default), with
2 local workers and, with ``--ray-two-node``, on a two-node Ray cluster started on this machine
(``ray start --head --num-cpus 1``, then a second ``ray start --address`` with one CPU; stopped
afterwards with ``ray stop``), prints:

- wall time of the whole ``aavsim campaign`` command, Σ episode CPU (``time.process_time`` around
  each episode in its worker) and the efficiency Σ episode CPU / (wall × workers);
- where the rest of the workers' time went: interpreter start and CLI imports, building the
  grid, backend start and store open, the kernel warm-up, the pool start (fork and worker
  initialiser), time inside episodes without CPU (the machine was busy), gaps between a worker's
  episodes (results going back, the next episode coming), the tail (one worker done, the other
  still running), ``results.csv`` close and rewrite, summary and plots, exit;
- the load average at start and end of each run (other work on the machine lowers the ratio:
  the episodes then wait for a CPU, counted as "in episodes, no CPU").

Each campaign is the CLI in a subprocess with the code of this checkout (``PYTHONPATH`` is set
to it) and ``AAVSIM_CAMPAIGN_TIMING`` naming a file for the campaign's timing record
(:mod:`aavsim.campaign.timing`). The result replaces the "Efficiency" section of
``benchmarks/results/campaign.md``.

Usage::

    python benchmarks/efficiency.py                    # local, 2 workers
    python benchmarks/efficiency.py --ray-two-node     # and on a two-node Ray cluster
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
RAY_PORT = 6390
RAY_ADDRESS = f"127.0.0.1:{RAY_PORT}"
GRID = ["--scenarios", "I,II,III", "--planners", "nbo,greedy"]


@dataclass
class Run:
    """One timed campaign and its timing record."""

    label: str
    workers: int
    wall_s: float
    rc: int
    out: Path
    popen: float  # epoch seconds
    exited: float
    load: tuple[float, float]
    record: dict[str, Any] = field(default_factory=dict)


def child_env(timing: Path) -> dict[str, str]:
    """This checkout first on the path, the timing record asked for, headless MuJoCo."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path, "AAVSIM_CAMPAIGN_TIMING": str(timing),
            "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


def run_campaign(label: str, out: Path, argv: list[str], workers: int) -> Run:
    """Run ``aavsim campaign`` fresh into ``out``; time it and read its timing record."""
    shutil.rmtree(out, ignore_errors=True)
    record = out.with_suffix(".timing.json")
    record.unlink(missing_ok=True)
    cmd = [sys.executable, "-m", "aavsim", "campaign", *argv, "--workers", str(workers),
           "--out", str(out), "--quiet"]
    print(f"[{label}] {' '.join(cmd[1:])}", flush=True)
    load0 = os.getloadavg()[0]
    popen = time.time()
    rc = subprocess.run(cmd, stdout=subprocess.DEVNULL, env=child_env(record), check=False).returncode
    exited = time.time()
    run = Run(label, workers, exited - popen, rc, out, popen, exited, (load0, os.getloadavg()[0]))
    if record.exists():
        run.record = json.loads(record.read_text(encoding="utf-8"))
    print(f"[{label}] {run.wall_s:.1f} s, exit {rc}", flush=True)
    return run


def interpreter_start_s() -> tuple[float, float]:
    """Median wall of ``python -c pass`` and of ``python -c 'import aavsim.cli'`` (3 each)."""
    def median(code: str) -> float:
        walls = []
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], env=child_env(Path(os.devnull)), check=True)
            walls.append(time.perf_counter() - t0)
        return statistics.median(walls)

    return median("pass"), median("import aavsim.cli")


def per_worker(run: Run) -> dict[str, float]:
    """Worker-seconds of ``wall × workers`` not spent on episode CPU, by where they went."""
    rec, m = run.record, run.record["marks"]
    by_pid: dict[int, list[dict[str, Any]]] = {}
    for e in rec["episodes"]:
        by_pid.setdefault(e["pid"], []).append(e)
    lost = dict.fromkeys(("pool start", "in episodes, no CPU", "between episodes", "tail"), 0.0)
    ready = m.get("warmed", m["dispatch"])
    for eps in by_pid.values():
        eps.sort(key=lambda e: e["start"])
        lost["pool start"] += eps[0]["start"] - ready
        lost["in episodes, no CPU"] += sum(e["end"] - e["start"] - e["cpu_s"] for e in eps)
        lost["between episodes"] += sum(b["start"] - a["end"] for a, b in itertools.pairwise(eps))
        lost["tail"] += m["dispatched"] - eps[-1]["end"]
    w = run.workers
    if len(by_pid) < w:
        lost["workers without an episode"] = (w - len(by_pid)) * run.wall_s
    phases = {"interpreter start + CLI imports": m["main"] - run.popen,
              "build the grid": m["built"] - m["main"],
              "backend start + store open": m["dispatch"] - m["built"],
              "kernel warm-up (parent)": m.get("warmed", m["dispatch"]) - m["dispatch"],
              "results.csv close + rewrite": m["rewritten"] - m["dispatched"],
              "summary + plots": m["outputs"] - m["rewritten"],
              "print + exit": run.exited - m["outputs"]}
    out = {k: v * min(w, len(by_pid)) for k, v in phases.items()}
    out.update(lost)
    return out


def efficiency(run: Run) -> dict[str, float]:
    """Wall, Σ episode CPU and their ratio, and the wall an idle machine would give (projected)."""
    cpu = sum(e["cpu_s"] for e in run.record["episodes"])
    return {"wall_s": run.wall_s, "cpu_s": cpu, "ratio": cpu / (run.wall_s * run.workers),
            "episodes": len(run.record["episodes"]), "idle_wall_s": idle_wall_s(run, cpu)}


def idle_wall_s(run: Run, episode_cpu: float) -> float:
    """The command's wall time on an idle machine, projected from CPU times: the parent's serial
    phases take their CPU time (start-up until ``main`` and the exit are taken as measured: they
    are short), the workers' span is (Σ episode CPU + the parent's CPU meanwhile) / workers plus
    what the pool start and the tail measured, and nothing waits for a CPU inside an episode.
    Indicative only: CPU times on a busy machine are themselves a little higher (shared caches)."""
    m, c = run.record["marks"], run.record.get("marks_cpu") or {}
    if not c:
        return float("nan")
    lost = per_worker(run)
    ready = "warmed" if "warmed" in c else "dispatch"
    serial = (m["main"] - run.popen) + (c[ready] - c["main"]) + (c["outputs"] - c["dispatched"]) \
        + (run.exited - m["outputs"])
    workers = min(run.workers, len({e["pid"] for e in run.record["episodes"]})) or 1
    waited = sum(max(0.0, i["end"] - i["start"] - i["cpu_s"]) for i in run.record["inits"])  # start-up off CPU
    span = ((episode_cpu + c["dispatched"] - c[ready]) / run.workers
            + (lost["pool start"] - waited + lost["tail"]) / workers)
    return serial + span


def run_table(runs: list[Run]) -> list[str]:
    lines = ["| campaign | episodes | workers | wall (s) | Σ episode CPU (s) | Σ CPU / (wall × workers) "
             "| load average (start → end) | exit | projected idle wall (s) | projected ratio |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        if not r.record:
            lines.append(f"| {r.label} | – | {r.workers} | {r.wall_s:.1f} | – | – | "
                         f"{r.load[0]:.1f} → {r.load[1]:.1f} | {r.rc} | – | – |")
            continue
        e = efficiency(r)
        lines.append(f"| {r.label} | {e['episodes']} | {r.workers} | {e['wall_s']:.2f} | {e['cpu_s']:.2f} "
                     f"| **{e['ratio']:.2f}** | {r.load[0]:.1f} → {r.load[1]:.1f} | {r.rc} "
                     f"| {e['idle_wall_s']:.2f} | {e['cpu_s'] / (e['idle_wall_s'] * r.workers):.2f} |")
    return lines


def breakdown_table(runs: list[Run]) -> list[str]:
    """Worker-seconds lost per phase, each run a column (with its share of wall × workers)."""
    runs = [r for r in runs if r.record]
    parts = {r.label: per_worker(r) for r in runs}
    names = list(dict.fromkeys(k for p in parts.values() for k in p))
    lines = ["| worker-seconds lost to | " + " | ".join(r.label for r in runs) + " |",
             "|---|" + "---|" * len(runs)]
    for name in names:
        cells = []
        for r in runs:
            v = parts[r.label].get(name)
            cells.append("–" if v is None else f"{v:.2f} ({100 * v / (r.wall_s * r.workers):.1f} %)")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    total = [f"{sum(parts[r.label].values()):.2f} (check: wall × workers − Σ CPU = "
             f"{r.wall_s * r.workers - efficiency(r)['cpu_s']:.2f})" for r in runs]
    lines.append("| **total** | " + " | ".join(total) + " |")
    return lines


def detail_lines(runs: list[Run]) -> list[str]:
    """Per-run details the tables do not show: worker start-up, row writes, parent CPU."""
    lines = []
    for r in (r for r in runs if r.record):
        rec = r.record
        inits = ", ".join(f"{i['end'] - i['start']:.2f} s wall / {i['cpu_s']:.2f} s CPU"
                          for i in rec["inits"]) or "none recorded"
        io = rec.get("io") or {}
        lines.append(f"- {r.label}: worker start-up {inits}; parent recording rows {rec['handle_s']:.2f} s "
                     f"(writes {io.get('write_s', 0):.2f} s, of which {int(io.get('fsyncs', 0))} fsyncs "
                     f"{io.get('fsync_s', 0):.2f} s); parent CPU {rec.get('parent_cpu_s', 0):.2f} s.")
    return lines


class RayTwoNode:
    """``ray start --head`` (1 CPU) and a second node (1 CPU) on this machine; ``ray stop`` after."""

    def __init__(self) -> None:
        env = child_env(Path(os.devnull))
        ray = [sys.executable, "-m", "ray.scripts.scripts"]
        subprocess.run([*ray, "start", "--head", "--num-cpus", "1", "--port", str(RAY_PORT),
                        "--include-dashboard=false"], env=env, check=True, stdout=subprocess.DEVNULL)
        subprocess.run([*ray, "start", "--address", RAY_ADDRESS, "--num-cpus", "1"], env=env,
                       check=True, stdout=subprocess.DEVNULL)
        self.ray = ray

    def close(self) -> None:
        subprocess.run([*self.ray, "stop"], env=child_env(Path(os.devnull)), check=False,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def same_rows(a: Path, b: Path) -> bool:
    import csv

    def rows(p: Path) -> list[tuple[tuple[str, str], ...]]:
        with (p / "results.csv").open(newline="", encoding="utf-8") as f:
            return sorted(tuple(sorted((k, v) for k, v in r.items() if k not in ("wall_s", "planner_ms_median")))
                          for r in csv.DictReader(f))

    return rows(a) == rows(b)


def run_all(a: argparse.Namespace) -> list[Run]:
    kin = [*GRID, "--runs", str(a.runs), "--fidelity", "kinematic"]
    mj = [*GRID, "--runs", str(a.mujoco_runs), "--fidelity", "mujoco"]
    n_kin, n_mj = 6 * a.runs, 6 * a.mujoco_runs
    # Unmeasured: fills the kernel caches of this checkout (a first run compiles them).
    for fid in ("kinematic", "mujoco"):
        run_campaign(f"prime {fid}", a.work / f"prime_{fid}", [*GRID, "--runs", "1", "--fidelity", fid], 1)
    runs = [run_campaign(f"kinematic {n_kin}, local", a.work / "kin_local", kin, 2)]
    if not a.skip_mujoco:
        runs.append(run_campaign(f"mujoco {n_mj}, local", a.work / "mj_local", mj, 2))
    if a.ray_two_node:
        cluster = RayTwoNode()
        try:
            ray = ["--backend", "ray", "--ray-address", RAY_ADDRESS]
            runs.append(run_campaign(f"kinematic {n_kin}, Ray 2 nodes", a.work / "kin_ray", [*kin, *ray], 2))
            if not a.skip_mujoco:
                runs.append(run_campaign(f"mujoco {n_mj}, Ray 2 nodes", a.work / "mj_ray", [*mj, *ray], 2))
        finally:
            cluster.close()
    return runs


def report(a: argparse.Namespace, runs: list[Run], start: tuple[float, float], loads: list[float]) -> list[str]:
    md = ["## Efficiency", "",
          f"Command: `python benchmarks/efficiency.py{' ' + ' '.join(sys.argv[1:]) if sys.argv[1:] else ''}` "
          f"({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {os.cpu_count()} cores). Load average "
          f"(1, 5, 15 min) at start {loads[0]:.2f}, {loads[1]:.2f}, {loads[2]:.2f}; at end "
          "{:.2f}, {:.2f}, {:.2f}.".format(*os.getloadavg()), "",
          "Efficiency = Σ episode CPU (`time.process_time` around each episode in its worker) / "
          "(wall of the whole command × workers). Target ≥ 0.85.", "", *run_table(runs), "",
          "Where the rest went, in worker-seconds (a phase when no worker runs an episode costs its wall "
          "× workers), and as a share of wall × workers:", "", *breakdown_table(runs), "",
          f"Interpreter start (`python -c pass`) {start[0]:.2f} s; with the CLI's imports "
          f"(`import aavsim.cli`) {start[1]:.2f} s.", "", *detail_lines(runs)]
    if len(runs) > 2:
        pairs = [(runs[0], runs[2])] + ([(runs[1], runs[3])] if len(runs) > 3 else [])
        same = all(same_rows(x.out, y.out) for x, y in pairs)
        md += ["", f"Rows identical (timing columns excluded) between local and Ray: {'yes' if same else 'NO'}."]
    return md


def write_section(md: list[str]) -> None:
    """Replace (or append) the "## Efficiency" section of ``campaign.md``."""
    path = RESULTS / "campaign.md"
    text = path.read_text(encoding="utf-8") if path.exists() else "# Campaign benchmark\n"
    head, sep, rest = text.partition("\n## Efficiency\n")
    tail = ""
    if sep:
        nxt = rest.find("\n## ")
        tail = rest[nxt:] if nxt >= 0 else ""
    path.write_text(head.rstrip("\n") + "\n\n" + "\n".join(md) + "\n" + tail, encoding="utf-8")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=50, help="seeds of the kinematic grid (default 50: 300 episodes)")
    ap.add_argument("--mujoco-runs", type=int, default=10, help="seeds of the mujoco grid (default 10: 60 episodes)")
    ap.add_argument("--ray-two-node", action="store_true", help="also on a two-node Ray cluster on this machine")
    ap.add_argument("--skip-mujoco", action="store_true")
    ap.add_argument("--no-write", action="store_true", help="print only; leave campaign.md as it is")
    ap.add_argument("--work", type=Path, default=Path("/tmp/aavsim-bench-efficiency"))
    a = ap.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)
    loads = list(os.getloadavg())
    start = interpreter_start_s()
    runs = run_all(a)
    md = report(a, runs, start, loads)
    print("\n".join(md))
    if not a.no_write:
        write_section(md)
    return 0 if all(r.rc == 0 for r in runs) else 1


if __name__ == "__main__":
    raise SystemExit(main())

"""Planning-step benchmark: our NBO against the SLSQP reference solver on fixed belief states.

Belief states are recorded once from NBO episodes (Scenario III, and an 8-vehicle × 8-target
scenario) and kept as small fixtures in ``benchmarks/results/belief_states_<set>.npz``. Each
set is a few consecutive stretches of an episode, so both solvers warm-start as they would in a
run. For every state, in one process and on one pinned core, it times one planning step of each
solver and records the exact objective (18) each reaches; then prints the median / p95 ms, the
mean objective, the speed ratio, and how often NBO's objective is no worse than the reference's.
Writes ``benchmarks/results/planner.md``.

Run by hand::

    /work/venv/bin/python benchmarks/planner.py                 # default sizes (a few minutes)
    /work/venv/bin/python benchmarks/planner.py --record        # re-record the fixtures
    /work/venv/bin/python benchmarks/planner.py --reference-states 0 --numpy-reference
                                                                # compiled kernels vs numpy
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import dataclasses
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from aavsim.config import Scenario, TargetStart, VehicleStart, load_scenario
from aavsim.sim.episode import run_episode
from aavsim.world import WorldModel
from planners.assignment import choose_assignment
from planners.base import Belief, Plan, make_planner
from planners.reference import ReferencePlanner

RESULTS = Path(__file__).resolve().parent / "results"
_FIELDS = ("vehicles", "target_means", "target_covs", "target_ids")


#: Planners measured against the reference (name, registered planner, options): the paper's
#: method (``nbo``: continuous minimisation of eq 18) and the primitive-search variant.
NBO_VARIANTS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("nbo", "nbo", {}),
    ("nbo-primitives", "nbo-primitives", {}),
    ("nbo-decentralised", "nbo-decentralised", {}),
)


def scenario_8x8() -> Scenario:
    """8 vehicles (4 per bank) and 8 victims spread over the river, from Scenario III."""
    base = load_scenario("III")
    vehicles = tuple(VehicleStart(side * 60.0, -12.0 * k, 0.0 if side < 0 else np.pi)
                     for side in (-1.0, 1.0) for k in range(4))
    targets = tuple(TargetStart(p, q) for p, q in
                    [(-30, 110), (-15, 95), (0, 80), (15, 65), (30, 50), (-20, 60), (10, 105),
                     (20, 90)])
    return dataclasses.replace(base, name="8x8", vehicles=vehicles, targets=targets,
                               source="<benchmark 8x8>")


def scenario_grid(n: int, m: int) -> Scenario:
    """n vehicles (alternating banks) and m victims spread over the river, from Scenario III."""
    base = load_scenario("III")
    vehicles = tuple(VehicleStart(60.0 * (1 if k % 2 else -1), -10.0 * (k // 2), np.pi if k % 2 else 0.0)
                     for k in range(n))
    rng = np.random.default_rng(7)
    targets = tuple(TargetStart(float(p), float(q)) for p, q in
                    zip(rng.uniform(-35.0, 35.0, m), rng.uniform(40.0, 140.0, m), strict=True))
    return dataclasses.replace(base, name=f"{n}x{m}", vehicles=vehicles, targets=targets,
                               source=f"<benchmark {n}x{m}>")


def make_scenario(name: str) -> Scenario:
    """I–III, ``spare`` (``benchmarks/paper.py``), ``8x8`` and ``<n>x<m>`` grids."""
    if name == "8x8":
        return scenario_8x8()
    if name == "spare":
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from paper import scenario_spare  # benchmarks/ is not a package

        return scenario_spare()
    if "x" in name:
        n, m = (int(x) for x in name.split("x"))
        return scenario_grid(n, m)
    return load_scenario(name)


class _Recorder:
    """Wraps a planner and keeps the beliefs it is given."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.name = inner.name
        self.beliefs: list[Belief] = []

    def reset(self, rng: np.random.Generator) -> None:
        self.inner.reset(rng)

    def plan(self, belief: Belief) -> Plan:
        self.beliefs.append(belief)
        plan: Plan = self.inner.plan(belief)
        return plan


def record_states(name: str, seeds: Sequence[int], steps: int, path: Path) -> None:
    """Run NBO episodes of scenario ``name`` and save the first ``steps`` beliefs of each."""
    rows: dict[str, list[Any]] = {k: [] for k in (*_FIELDS, "episode", "step", "depth_ref_m",
                                                  "depth_ref_var_m2")}
    for e, seed in enumerate(seeds):
        rec = _Recorder(make_planner("nbo"))
        run_episode(make_scenario(name), rec, "kinematic", seed, max_steps=steps)
        for b in rec.beliefs:
            for k in _FIELDS:
                rows[k].append(getattr(b, k))
            rows["episode"].append(e)
            rows["step"].append(b.step)
            rows["depth_ref_m"].append(b.depth_ref_m)
            rows["depth_ref_var_m2"].append(b.depth_ref_var_m2)
    n = max(len(x) for x in rows["target_ids"])
    count = np.array([len(x) for x in rows["target_ids"]])
    pad = {k: np.zeros((len(count), n, *rows[k][0].shape[1:])) for k in _FIELDS[1:]}
    for k in _FIELDS[1:]:
        for r, x in enumerate(rows[k]):
            pad[k][r, : len(x)] = x
    np.savez_compressed(path, scenario=name, vehicles=np.array(rows["vehicles"]),
                        target_means=pad["target_means"], target_covs=pad["target_covs"],
                        target_ids=pad["target_ids"].astype(np.int64), n_targets=count,
                        episode=np.array(rows["episode"]), step=np.array(rows["step"]),
                        depth_ref_m=np.array(rows["depth_ref_m"]),
                        depth_ref_var_m2=np.array(rows["depth_ref_var_m2"]))


def load_states(path: Path) -> tuple[list[Belief], list[int]]:
    """Beliefs of a fixture and the episode index of each (for warm-start chains)."""
    z = np.load(path)
    sc = make_scenario(str(z["scenario"]))
    model = WorldModel.planner_view(sc)
    out = []
    for r in range(z["vehicles"].shape[0]):
        m = int(z["n_targets"][r])
        out.append(Belief(vehicles=z["vehicles"][r], target_means=z["target_means"][r, :m],
                          target_covs=z["target_covs"][r, :m], target_ids=z["target_ids"][r, :m],
                          depth_ref_m=float(z["depth_ref_m"][r]),
                          depth_ref_var_m2=float(z["depth_ref_var_m2"][r]), model=model,
                          rescue_radius_m=sc.episode.rescue_radius_m, step=int(z["step"][r])))
    return out, [int(e) for e in z["episode"]]


def run_solver(planner: Any, beliefs: Sequence[Belief], episodes: Sequence[int],
               budget_s: float = float("inf")) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time one planning step per belief (resetting at episode boundaries).

    Returns:
        Wall ms, CPU ms (this process) and the objective of each state solved; stops early
        (after at least one state) once ``budget_s`` seconds of wall time are spent.
    """
    ms: list[float] = []
    cpu: list[float] = []
    obj: list[float] = []
    last = None
    t_start = time.perf_counter()
    for b, e in zip(beliefs, episodes, strict=True):
        if ms and time.perf_counter() - t_start > budget_s:
            break
        if e != last:
            planner.reset(np.random.default_rng(1000 + e))
            last = e
        t0, c0 = time.perf_counter(), time.process_time()
        plan = planner.plan(b)
        ms.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
        obj.append(plan.objective)
    return np.array(ms), np.array(cpu), np.array(obj)


def _pin_one_core() -> tuple[str, set[int] | None]:
    """Pin this process to one core; returns a description and the previous affinity."""
    try:
        before = set(os.sched_getaffinity(0))
        core = max(before)
        os.sched_setaffinity(0, {core})
        return f"pinned to core {core} (shared with other work)", before
    except (AttributeError, OSError):  # pragma: no cover - non-Linux
        return "not pinned", None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; returns 0 when it ran (targets are reported, not enforced)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", default="III,8x8", help="state sets (I, II, III, spare, 8x8, <n>x<m>)")
    ap.add_argument("--scaling", default="", help="decentralised scaling: team sizes, e.g. 3,8,16,32")
    ap.add_argument("--record", action="store_true", help="re-record the fixtures")
    ap.add_argument("--record-seeds", type=int, default=3)
    ap.add_argument("--record-first-seed", type=int, default=0, help="first recorded seed")
    ap.add_argument("--record-steps", type=int, default=30)
    ap.add_argument("--reference-states", type=int, default=30,
                    help="states per set solved by the slow reference (the first ones)")
    ap.add_argument("--reference-budget-s", type=float, default=300.0,
                    help="wall-time budget of the reference per set (default 300 s)")
    ap.add_argument("--reference-max-iterations", type=int, default=100,
                    help="SLSQP iterations per start (default 100; smaller only for smoke runs)")
    ap.add_argument("--repeats", type=int, default=3, help="NBO timing repeats (min per state)")
    ap.add_argument("--numpy-reference", action="store_true",
                    help="also time every planner on its numpy reference (compiled kernels off)")
    ap.add_argument("--fixtures", type=Path, default=RESULTS)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    pin, before = _pin_one_core()
    try:
        return _run(args, argv, pin)
    finally:
        if before is not None:
            os.sched_setaffinity(0, before)


def _row(name: str, solver: str, ms: np.ndarray, cpu: np.ndarray, obj: np.ndarray) -> str:
    med, p95 = float(np.median(ms)), float(np.percentile(ms, 95))
    cmed, cp95 = float(np.median(cpu)), float(np.percentile(cpu, 95))
    print(f"{name:5} {solver:40} n={len(ms):3d} wall median {med:9.2f} ms p95 {p95:9.2f}"
          f" | cpu median {cmed:9.2f} p95 {cp95:9.2f} | mean objective {obj.mean():8.3f}")
    return f"| {name} | {solver} | {len(ms)} | {med:.2f} | {p95:.2f} | {cmed:.2f} | {cp95:.2f} | {obj.mean():.3f} |"


def _run_set(name: str, args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """Table rows and reference-comparison rows of one state set."""
    fx = args.fixtures / f"belief_states_{name}.npz"
    if args.record or not fx.exists():
        fx.parent.mkdir(parents=True, exist_ok=True)
        first = args.record_first_seed
        record_states(name, range(first, first + args.record_seeds), args.record_steps, fx)
    beliefs, episodes = load_states(fx)
    lines, summary = [], []
    k = min(args.reference_states, len(beliefs))
    if k:
        ref = run_solver(ReferencePlanner(max_iterations=args.reference_max_iterations), beliefs[:k],
                         episodes[:k], args.reference_budget_s)
        k = len(ref[0])
        lines.append(_row(name, "reference", *ref))
    for label, planner, options in NBO_VARIANTS:
        nbo = make_planner(planner, **options)
        runs = [run_solver(nbo, beliefs, episodes) for _ in range(max(1, args.repeats))]
        ms, cpu, obj = np.min([r[0] for r in runs], axis=0), np.min([r[1] for r in runs], axis=0), runs[0][2]
        lines.append(_row(name, label, ms, cpu, obj))
        if not k:
            continue
        lines.append(_row(name, f"{label} (same states as ref)", ms[:k], cpu[:k], obj[:k]))
        speed = float(np.median(ref[0]) / np.median(ms[:k]))
        speed_cpu = float(np.median(ref[1]) / np.median(cpu[:k]))
        no_worse = int(np.sum(obj[:k] <= ref[2] + 1e-9))
        diff = float(np.mean(obj[:k] - ref[2]))
        print(f"{name:5} {label}: speed-up x{speed:.0f} wall, x{speed_cpu:.0f} cpu; objective <= "
              f"reference on {no_worse}/{k} states; mean difference - ref {diff:+.3f}")
        summary.append(f"| {name} | {label} | ×{speed:.0f} | ×{speed_cpu:.0f} | {no_worse}/{k} | {diff:+.3f} |")
    return lines, summary


def scaling(sizes: Sequence[int], steps: int = 4) -> list[str]:
    """Joint ``nbo`` against ``nbo-decentralised`` on n × n teams: CPU time per step, agreement.

    The beliefs are recorded from ``steps`` steps of an ``nbo`` episode (seed 0) of
    :func:`scenario_grid` ``(n, n)``; each solver then plans every state with a fresh warm start.
    Agreement = share of vehicles whose decentralised target is the one the joint assignment
    gives on the same pair table (the decentralised choice may put two vehicles on one victim,
    so its (18) sum is not comparable with the joint optimum's).
    """
    out = ["", "| team (vehicles × victims) | nbo CPU median ms/step | nbo-decentralised per-vehicle CPU "
           "median ms | nbo-decentralised total CPU median ms | agreement with the joint assignment |",
           "| --- | --- | --- | --- | --- |"]
    for n in sizes:
        rec = _Recorder(make_planner("nbo"))
        run_episode(scenario_grid(n, n), rec, "kinematic", 0, max_steps=steps)
        joint = run_solver(make_planner("nbo"), rec.beliefs, [0] * len(rec.beliefs))
        dec = make_planner("nbo-decentralised")
        dec.reset(np.random.default_rng(0))
        per, tot, agree = [], [], []
        for b in rec.beliefs:
            c0 = time.process_time()
            plan = dec.plan(b)
            tot.append((time.process_time() - c0) * 1e3)
            per += plan.info["vehicle_cpu_ms"]
            agree.append(np.mean(plan.assignment == choose_assignment(plan.info["pair_costs"])))
        print(f"scaling {n}x{n}: nbo {np.median(joint[1]):.1f} ms; decentralised {np.median(per):.2f} ms "
              f"per vehicle, {np.median(tot):.1f} ms total; agreement {np.mean(agree):.2f}")
        out.append(f"| {n} × {n} | {np.median(joint[1]):.1f} | {np.median(per):.2f} | {np.median(tot):.1f} "
                   f"| {np.mean(agree):.2f} |")
    return out


#: Planners (label, name, options) timed on their compiled kernels against their numpy reference
#: (``--numpy-reference``).
COMPILED_PLANNERS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("greedy", "greedy", {}), ("nbo", "nbo", {}), ("nbo-primitives", "nbo-primitives", {}),
    ("nbo-decentralised", "nbo-decentralised", {}), ("nbo, ectg=pursuit", "nbo", {"ectg": "pursuit"}),
    ("nbo-primitives, ectg=pursuit", "nbo-primitives", {"ectg": "pursuit"}),
)


def numpy_reference(sets: Sequence[str], fixtures: Path, repeats: int) -> list[str]:
    """CPU ms per planning step of each planner on its compiled kernels and on the numpy
    reference (``planners.objectives.COMPILED = False``), interleaved in this process (minimum
    per state over the repeats), and whether both give the same objective on every state."""
    from planners import objectives

    out = ["", "Compiled kernels against the numpy reference (same process, interleaved, minimum "
           "per state over the repeats):", "",
           "| states | planner | compiled CPU median ms | numpy reference CPU median ms | speed-up "
           "| same objective on every state |", "| --- | --- | --- | --- | --- | --- |"]
    for name in sets:
        beliefs, episodes = load_states(fixtures / f"belief_states_{name}.npz")
        for planner, registered, options in COMPILED_PLANNERS:
            cpu: dict[bool, list[np.ndarray]] = {True: [], False: []}
            obj: dict[bool, np.ndarray] = {}
            for _ in range(max(1, repeats)):
                for compiled in (False, True):
                    objectives.COMPILED = compiled
                    try:
                        _, c, obj[compiled] = run_solver(make_planner(registered, **options), beliefs, episodes)
                    finally:
                        objectives.COMPILED = True
                    cpu[compiled].append(c)
            fast, slow = (float(np.median(np.min(cpu[k], axis=0))) for k in (True, False))
            same = bool(np.array_equal(obj[True], obj[False]))
            print(f"{name:5} {planner:28} compiled {fast:.3f} ms, numpy {slow:.3f} ms (x{slow / fast:.1f}), "
                  f"same objectives: {same}")
            out.append(f"| {name} | {planner} | {fast:.3f} | {slow:.3f} | ×{slow / fast:.1f} | {same} |")
    return out


def _run(args: argparse.Namespace, argv: Sequence[str] | None, pin: str) -> int:
    args.out.mkdir(parents=True, exist_ok=True)
    lines = ["# Planning-step benchmark: NBO planners vs the SLSQP reference", "",
             f"One process, {pin}; `OMP_NUM_THREADS=1`. Wall = perf_counter per planning step; "
             "CPU = this process's CPU time (less sensitive to the other work on the core). "
             "Objective = exact eq (18) of the plan each solver returns (lower is better). All "
             "warm-start along each recorded stretch; NBO timings are the minimum over repeats.", "",
             "Command: `python benchmarks/planner.py " + " ".join(argv or []) + "`", "",
             "| states | solver | n | wall median ms | wall p95 ms | CPU median ms | CPU p95 ms "
             "| mean objective |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    summary = ["", "| states | planner | speed-up wall (median ref / median planner) | speed-up CPU "
               "| objective ≤ ref (states) | mean objective planner − ref |",
               "| --- | --- | --- | --- | --- | --- |"]
    for name in [s for s in args.sets.split(",") if s]:
        rows, comp = _run_set(name, args)
        lines += rows
        summary += comp
    sizes = [int(x) for x in args.scaling.split(",") if x]
    extra = scaling(sizes) if sizes else []
    if args.numpy_reference:
        extra += numpy_reference([s for s in args.sets.split(",") if s], args.fixtures, args.repeats)
    (args.out / "planner.md").write_text("\n".join(lines + summary + extra) + "\n", encoding="utf-8")
    print(f"wrote {args.out / 'planner.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""Campaigns: same rows on every backend, resume after SIGKILL, failed episodes, sweeps, summaries.

Budget: all tests here together under 120 s (Ray is started once for the module, 2 CPUs).
Test planners live in a plugin file written to a temporary folder (loaded by ``--plugin`` in
the parent, in pool workers and in Ray tasks).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from aavsim.campaign import grid as campaign
from aavsim.campaign import report as campaign_report
from aavsim.campaign import store
from aavsim.errors import AavsimError, ConfigError

PLUGIN = '''
from __future__ import annotations
import os, time
import numpy as np
from planners.base import Plan, register

class Pursuit:
    """Steers vehicle i at target i mod M with near-full thrust (noisy by the planner's rng)."""
    name = "pursuit"
    delay_s = 0.0
    def __init__(self, **options):
        self.rng = None
    def reset(self, rng):
        self.rng = rng
    def plan(self, belief):
        time.sleep(self.delay_s)
        n, m = belief.n_vehicles, belief.n_targets
        assign = (np.arange(n) % max(m, 1)).astype(np.int64)
        veh = belief.vehicles
        tgt = belief.target_means[assign][:, [0, 2]]
        err = np.angle(np.exp(1j * (np.arctan2(tgt[:, 1] - veh[:, 1], tgt[:, 0] - veh[:, 0])
                                    - veh[:, 3])))
        b = belief.model.control_bounds(veh, belief.depth_ref_m)
        f = b[:, 0] * np.clip(1.0 - 0.2 * self.rng.random(n), 0.0, 1.0)
        return Plan(controls=np.stack([f, np.clip(-err, -b[:, 1], b[:, 1])], axis=1),
                    assignment=assign, nominal_paths=np.repeat(veh[:, None, :2], 2, axis=1),
                    target_paths=np.repeat(belief.target_means[:, None, [0, 2]], 2, axis=1),
                    objective=0.0)

class Slow(Pursuit):
    name = "slow"
    delay_s = 0.03

class Boom(Pursuit):
    name = "boom"
    def plan(self, belief):
        raise RuntimeError(f"boom at step {belief.step}")

class Die(Pursuit):
    name = "die"
    def plan(self, belief):
        if os.environ.get("AAVSIM_TEST_PARENT") != str(os.getpid()):
            os._exit(3)  # a worker process dying mid-episode (segfault, OOM kill)
        return super().plan(belief)

for _cls in (Pursuit, Slow, Boom, Die):
    register(_cls.name)(_cls)
'''

TIMING = set(store.TIMING_COLUMNS)
SMALL = ["--scenarios", "I,II", "--runs", "3", "--max-steps", "25", "--quiet"]


@pytest.fixture(scope="module")
def plugin(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("plugin") / "campaign_test_planners.py"
    path.write_text(PLUGIN, encoding="utf-8")
    return path


def _args(*argv: str | Path) -> campaign.CampaignConfig:
    parser = argparse.ArgumentParser()
    campaign.add_arguments(parser)
    return campaign.CampaignConfig.from_args(parser.parse_args([str(a) for a in argv]))


def _run(out: Path, plugin: Path, *argv: str) -> int:
    return campaign.main(_args(*SMALL, "--plugin", plugin, "--out", out, *argv))


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _comparable(out: Path) -> list[tuple[tuple[str, str], ...]]:
    """Rows without timing columns, order-independent."""
    return sorted(tuple(sorted((k, v) for k, v in r.items() if k not in TIMING)) for r in _rows(out))


@pytest.fixture(scope="module")
def ray_local() -> Iterator[None]:
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_same_rows_with_1_and_2_workers_and_ray(tmp_path: Path, plugin: Path,
                                                ray_local: None) -> None:
    for name, extra in {"w1": ["--workers", "1"], "w2": ["--workers", "2"],
                        "ray": ["--backend", "ray", "--workers", "2"]}.items():
        assert _run(tmp_path / name, plugin, "--planners", "pursuit,greedy", *extra) == 0
    ref = _comparable(tmp_path / "w1")
    assert len(ref) == 2 * 2 * 3
    assert {dict(r)["status"] for r in ref} == {"ok"}
    # The grid is not degenerate: seeds give different outcomes.
    assert len({dict(r)["avg_rescue_time"] for r in ref}) > 1
    assert _comparable(tmp_path / "w2") == ref
    assert _comparable(tmp_path / "ray") == ref


def test_killed_campaign_resumes_without_duplicates_or_torn_rows(tmp_path: Path, plugin: Path) -> None:
    argv = [*SMALL, "--planners", "slow,pursuit", "--workers", "2", "--plugin", str(plugin)]
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "aavsim", "campaign", *argv, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    csv_path = out / "results.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if csv_path.exists() and csv_path.read_text(encoding="utf-8").count("\n") >= 4:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its workers (its own session)
    proc.wait()
    n_before = csv_path.read_text(encoding="utf-8").count("\n") - 1
    assert 3 <= n_before < 12, "the kill must land part-way through the campaign"
    with csv_path.open("a", encoding="utf-8") as f:
        f.write("I,slow,kinematic,2,31.")  # what a SIGKILL in the middle of a write leaves

    assert campaign.main(_args(*argv, "--out", out)) == 0
    lines = csv_path.read_text(encoding="utf-8").splitlines()
    assert len(lines) == 1 + 12
    keys = [tuple(r[c] for c in store.KEY_COLUMNS) for r in _rows(out)]
    assert len(set(keys)) == 12

    assert campaign.main(_args(*argv, "--out", tmp_path / "whole", "--workers", "1")) == 0
    assert _comparable(out) == _comparable(tmp_path / "whole")


def test_rerun_skips_finished_episodes(tmp_path: Path, plugin: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c"
    assert _run(out, plugin, "--planners", "pursuit", "--workers", "1", "--runs", "2") == 0
    assert len(_rows(out)) == 4
    assert _run(out, plugin, "--planners", "pursuit", "--workers", "1") == 0  # 2 -> 3 runs
    assert len(_rows(out)) == 6
    capsys.readouterr()
    assert _run(out, plugin, "--planners", "pursuit", "--workers", "1") == 0
    assert "0 episodes run, 6 already done" in capsys.readouterr().out
    assert len(_rows(out)) == 6


def test_a_campaign_grows_by_a_planner_but_refuses_other_settings(tmp_path: Path, plugin: Path) -> None:
    out = tmp_path / "c"
    assert _run(out, plugin, "--planners", "pursuit", "--workers", "1", "--runs", "1") == 0
    assert _run(out, plugin, "--planners", "slow", "--workers", "1", "--runs", "1") == 0
    assert sorted({r["planner"] for r in _rows(out)}) == ["pursuit", "slow"]
    assert sorted(json.loads((out / "campaign.json").read_text())["planner_options"]) == ["pursuit", "slow"]
    with pytest.raises(ConfigError, match=r"campaign\.json: max_steps changed since its rows were "
                                          r"made \(was 25, now 10\); use another --out$"):
        campaign.main(_args("--scenarios", "I", "--runs", "1", "--max-steps", "10", "--quiet",
                            "--plugin", plugin, "--out", out, "--planners", "pursuit"))


def test_episode_raising_in_worker_is_an_error_row(tmp_path: Path, plugin: Path) -> None:
    out = tmp_path / "c"
    assert _run(out, plugin, "--planners", "boom,pursuit", "--workers", "2") == 0
    rows = _rows(out)
    boom = [r for r in rows if r["planner"] == "boom"]
    assert len(boom) == 6 and len(rows) == 12
    assert {r["status"] for r in boom} == {"error"}
    assert all(r["reason"].startswith("RuntimeError: boom at step 0 (at campaign_test_planners.py:")
               for r in boom)
    assert {r["status"] for r in rows if r["planner"] == "pursuit"} == {"ok"}
    cells = json.loads((out / "summary.json").read_text(encoding="utf-8"))["cells"]
    boom_cell = next(c for c in cells if c["planner"] == "boom" and c["scenario"] == "I")
    assert (boom_cell["n"], boom_cell["n_error"], boom_cell["mean"]) == (3, 3, None)


def test_dead_worker_process_does_not_stop_the_campaign(tmp_path: Path, plugin: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("AAVSIM_TEST_PARENT", str(os.getpid()))
    out = tmp_path / "c"
    assert _run(out, plugin, "--planners", "die,pursuit", "--workers", "2",
                "--scenarios", "I") == 0
    rows = _rows(out)
    assert len(rows) == 6
    die = [r for r in rows if r["planner"] == "die"]
    assert [r["status"] for r in die] == ["error"] * 3
    assert {r["reason"] for r in die} == {"worker process died 2 times running this episode"}
    assert _run(tmp_path / "ref", plugin, "--planners", "pursuit", "--workers", "1",
                "--scenarios", "I") == 0
    pursuit = sorted((r["seed"], r["avg_rescue_time"], r["steps"]) for r in rows
                     if r["planner"] == "pursuit")
    assert pursuit == sorted((r["seed"], r["avg_rescue_time"], r["steps"])
                             for r in _rows(tmp_path / "ref"))


@pytest.mark.parametrize(("sweep", "message"), [
    ("river.c1_mpz=0.3", "--sweep: river.c1_mpz: unknown key; allowed keys: depth_ref_m, c1_mps, "
                         "c2, depth_walk_var_m2, centreline_m, centreline_file"),
    ("river.c1_mps=0.3,fast", "--sweep: river.c1_mps: expected a number, got 'fast'"),
    ("river.c1_mps", "--sweep: river.c1_mps: expected FIELD=V1,V2,... (e.g. river.c1_mps=0.3,0.6)"),
])
def test_bad_sweep_exits_2_before_running_anything(tmp_path: Path, sweep: str, message: str) -> None:
    out = tmp_path / "c"
    proc = subprocess.run([sys.executable, "-m", "aavsim", "campaign", "--planners", "greedy",
                           "--runs", "2", "--sweep", sweep, "--out", str(out)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"aavsim: error: {message}"
    assert not out.exists()


def test_sweep_grid_columns_and_plots(tmp_path: Path, plugin: Path) -> None:
    out = tmp_path / "c"
    assert _run(out, plugin, "--planners", "pursuit", "--workers", "1", "--runs", "2",
                "--scenarios", "I", "--sweep", "river.c1_mps=0.3,0.9",
                "--sweep", "sensor.sink_steps=[1,2],[2,4]") == 0
    rows = _rows(out)
    assert list(rows[0])[:4] == ["river.c1_mps", "sensor.sink_steps", "scenario", "planner"]
    assert sorted({(r["river.c1_mps"], r["sensor.sink_steps"]) for r in rows}) == [
        ("0.3", "[1, 2]"), ("0.3", "[2, 4]"), ("0.9", "[1, 2]"), ("0.9", "[2, 4]")]
    assert len(rows) == 8
    for name in ("cdf_I.png", "sweep_river.c1_mps.png", "sweep_sensor.sink_steps.png",
                 "summary.md", "summary.json"):
        assert (out / name).stat().st_size > 0
    with pytest.raises(ConfigError) as err:
        _run(out, plugin, "--planners", "pursuit", "--scenarios", "I")
    assert str(err.value) == (f"--out {out}: campaign.json: the swept fields changed since its rows "
                              'were made (was ["river.c1_mps", "sensor.sink_steps"], now []); '
                              "use another --out")


def test_robustness_preset_is_one_factor_at_a_time(plugin: Path) -> None:
    camp = campaign.build_campaign(_args("--preset", "robustness", "--scenarios", "I",
                                         "--planners", "pursuit", "--runs", "2",
                                         "--plugin", plugin))
    assert camp.sweep_fields == ("river.c1_mps", "sensor.target_sigma_m", "sensor.sink_prob",
                                 "planner_model.river_c1_factor")  # no vehicle mass at kinematic
    assert len(camp.specs) == (4 + 3 + 4 + 3) * 2
    mismatch = [s for s in camp.specs if s.sweep == (("planner_model.river_c1_factor", 0.7),)]
    assert len(mismatch) == 2
    assert mismatch[0].scenario.planner_model.river_c1_factor == 0.7
    assert mismatch[0].scenario.river.c1_mps == 0.6  # the truth is untouched


def test_robustness_preset_sweeps_vehicle_mass_only_at_mujoco(plugin: Path) -> None:
    camp = campaign.build_campaign(_args("--preset", "robustness", "--scenarios", "I",
                                         "--planners", "pursuit", "--runs", "1",
                                         "--fidelity", "both", "--plugin", plugin))
    mass = [s for s in camp.specs if s.sweep and s.sweep[0][0] == "physics.vehicle_mass_kg"]
    assert sorted((s.fidelity, s.scenario.physics.vehicle_mass_kg) for s in mass) == [
        ("mujoco", 1000.0), ("mujoco", 1500.0), ("mujoco", 2000.0)]
    assert len(camp.specs) == 14 + 17  # kinematic: 4 + 3 + 4 + 3 points; mujoco: + 3 masses


def test_summary_statistics_ratio_and_paper_figures() -> None:
    def row(planner: str, seed: int, t: float, status: str = "ok") -> dict[str, str]:
        return {"scenario": "I", "planner": planner, "fidelity": "kinematic", "seed": str(seed),
                "avg_rescue_time": str(t) if status != "error" else "", "rescued": "2",
                "n_targets": "2", "status": status}

    rows = [row("nbo", i, t) for i, t in enumerate([30.0, 40.0, 50.0])]
    rows += [row("greedy", i, t) for i, t in enumerate([60.0, 60.0, 90.0])]
    rows.append(row("greedy", 3, 0.0, "error"))
    cells = campaign_report.summarise(rows, [])
    # Seeded, and independent of the order the episodes finished in.
    assert cells == campaign_report.summarise(rows[::-1], [])
    greedy, nbo = cells
    assert (nbo["mean"], nbo["median"], nbo["ratio_to_greedy"]) == (40.0, 40.0, 0.571)
    assert (greedy["mean"], greedy["n"], greedy["n_error"]) == (70.0, 4, 1)
    assert (nbo["paper"], greedy["paper"], nbo["paper_ratio_to_greedy"]) == (36.0, 64.0, 0.562)
    lo, hi = nbo["ci95"]
    assert 30.0 <= lo < 40.0 < hi <= 50.0
    md = campaign_report.summary_markdown(cells, [])
    assert ("| I | kinematic | nbo | 3 | 0 | 40.0 | 40.0 | [30.0, 50.0] (small sample, n < 10) | 100 % | 0.57 "
            "| 36 | 0.56 |") in md


def test_ray_backend_without_ray_names_the_extra(tmp_path: Path, plugin: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(AavsimError, match=r"--backend ray needs the optional 'ray' extra: "
                                          r"pip install 'aavsim\[ray\]'"):
        _run(tmp_path / "c", plugin, "--planners", "pursuit", "--backend", "ray")


def test_planner_options_must_name_a_planner_of_the_campaign() -> None:
    with pytest.raises(ConfigError) as err:
        campaign.build_campaign(_args("--planners", "greedy", "--planner-opt", "nbo.horizon=4"))
    assert str(err.value) == ("--planner-opt: nbo.horizon=4: planner 'nbo' is not in --planners "
                              "(greedy)")


def test_bootstrap_interval_is_seeded_and_independent_of_finishing_order() -> None:
    values = [float(i * i) for i in range(12)]  # mean 42.17
    lo, hi = campaign_report.bootstrap_ci(values)
    assert campaign_report.bootstrap_ci(values[::-1]) == (lo, hi)
    assert campaign_report.bootstrap_ci(values[6:] + values[:6]) == (lo, hi)
    assert 15.0 < lo < 42.0 < hi < 70.0


def test_an_error_raised_while_stopping_on_sigterm_still_exits_143(monkeypatch: pytest.MonkeyPatch,
                                                                    tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture[str]) -> None:
    def cut_short(config: object) -> None:
        campaign._SIGTERM_SEEN.append(True)  # as _on_sigterm does
        raise RuntimeError("a call cut short")

    monkeypatch.setattr(campaign, "run_campaign", cut_short)
    config = campaign.CampaignConfig(scenarios="I", planners="greedy", runs=1, out=tmp_path / "c", quiet=True)
    assert campaign.main(config) == 143
    assert capsys.readouterr().err.splitlines() == [
        "aavsim campaign: while stopping on SIGTERM: RuntimeError: a call cut short",
        f"aavsim campaign: interrupted; finished episodes are in {tmp_path / 'c' / 'results.csv'}; "
        "re-run the same command to finish"]

    def fails(config: object) -> None:
        raise RuntimeError("not a stop")

    monkeypatch.setattr(campaign, "run_campaign", fails)
    with pytest.raises(RuntimeError, match="not a stop"):
        campaign.main(config)

"""Campaign efficiency: the timing record, the queued episodes, batched fsyncs, the kernel warm-up.

Kinematic fidelity, a few short episodes of the built-in greedy planner.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from aavsim.campaign import backends, grid, store, timing
from planners import base as planners_base


def _small(out: Path, **kw: Any) -> grid.CampaignConfig:
    values: dict[str, Any] = {"scenarios": "I", "planners": "greedy", "runs": 4, "out": out, "workers": 2,
                              "max_steps": 3, "quiet": True}
    return grid.CampaignConfig(**{**values, **kw})


def test_the_timing_record_has_every_episode_cpu_and_the_phases_in_order(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    record = tmp_path / "timing.json"
    monkeypatch.setenv(timing.ENV, str(record))
    assert grid.main(_small(tmp_path / "c")) == 0
    rec = json.loads(record.read_text(encoding="utf-8"))
    assert (rec["workers"], rec["backend"], len(rec["episodes"])) == (2, "local", 4)
    assert all(e["cpu_s"] > 0 and e["end"] >= e["start"] for e in rec["episodes"])
    pids = {e["pid"] for e in rec["episodes"]}
    assert {i["pid"] for i in rec["inits"]} == pids  # each worker's start-up, sent with its first row
    order = ["main", "built", "opened", "dispatch", "warmed", "dispatched", "rewritten", "outputs", "end"]
    assert [rec["marks"][k] for k in order] == sorted(rec["marks"][k] for k in order)
    assert rec["io"]["fsyncs"] >= 2  # the header, and the rows when the file is closed
    with (tmp_path / "c" / "results.csv").open(newline="", encoding="utf-8") as f:
        assert backends.TIMING_KEY not in next(csv.reader(f))  # not a results.csv column


def test_no_timing_record_without_the_variable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(timing.ENV, raising=False)
    assert grid.main(_small(tmp_path / "c", workers=1, runs=1)) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c"]


def test_each_local_worker_has_its_next_episode_queued(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    camp = grid.build_campaign(_small(tmp_path / "c", runs=8))
    seen: list[int] = []
    submit = backends._Pool.submit

    def spy(self: backends._Pool, spec: backends.EpisodeSpec) -> None:
        submit(self, spec)
        seen.append(len(self.in_flight))

    monkeypatch.setattr(backends._Pool, "submit", spy)
    rows: list[backends.Row] = []
    backends.run_local(camp.specs, 2, rows.append)
    assert max(seen) == 2 * (1 + backends.QUEUED_PER_WORKER)
    assert sorted(r["seed"] for r in rows) == list(range(8))


def test_rows_reach_the_file_at_once_and_fsyncs_are_batched(tmp_path: Path,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    syncs: list[int] = []
    monkeypatch.setattr(store.os, "fsync", lambda fd: syncs.append(fd))
    columns = (*store.KEY_COLUMNS, *store.RESULT_COLUMNS)
    results = store.ResultStore(tmp_path, columns)
    results.open()
    assert len(syncs) == 1  # the header
    for seed in range(50):
        results.append({"scenario": "I", "planner": "greedy", "fidelity": "kinematic", "seed": seed,
                        "status": "ok", "avg_rescue_time": 1.0, "rescued": 1, "n_targets": 1})
    # Every row is in the file (what a SIGKILL of the campaign keeps) before any close...
    assert (tmp_path / store.RESULTS_NAME).read_text(encoding="utf-8").count("\n") == 51
    assert len(syncs) <= 2  # ...but 50 rows within FSYNC_PERIOD_S got at most one fsync
    results.close()
    assert len(syncs) <= 3 and results.io["fsyncs"] == len(syncs)  # closing fsyncs the rest


def test_the_warm_up_covers_each_planner_scenario_and_world_once_built_ins_only(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    camp = grid.build_campaign(grid.CampaignConfig(scenarios="I,II,III", planners="nbo,greedy", runs=3,
                                                   out=tmp_path))
    cover = backends.warm_cover(camp.specs)
    assert [(s.scenario_label, s.planner) for s in cover] == [("I", "nbo"), ("I", "greedy"), ("II", "nbo"),
                                                              ("III", "nbo")]

    class Plugin:
        pass

    monkeypatch.setitem(planners_base._REGISTRY, "plugin-planner", Plugin)
    assert planners_base.is_builtin("greedy") and not planners_base.is_builtin("plugin-planner")
    assert not planners_base.is_builtin("no-such-planner")


def test_summary_modules_are_preloaded_once_the_workers_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(backends, "_PRELOAD", [])
    camp = grid.build_campaign(_small(tmp_path / "c", runs=2))
    backends.run_local(camp.specs, 2, lambda row: None)
    assert len(backends._PRELOAD) == 1
    backends._join_preload()
    assert all(m in sys.modules for m in backends.SUMMARY_MODULES)


def test_the_campaign_command_prints_everything_before_its_fast_exit(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "aavsim", "campaign", "--scenarios", "I", "--planners", "greedy",
                           "--runs", "1", "--max-steps", "3", "--workers", "1", "--quiet",
                           "--out", str(tmp_path / "c")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.rstrip().splitlines()[-1].endswith(f"outputs in {tmp_path / 'c'}")
    assert proc.stdout.startswith("# Campaign summary\n")  # the whole summary, though piped (buffered)

"""`aavsim campaign --preset fidelity-ladder`: rows on every rung, the paired report, the plot."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from aavsim import cli
from aavsim.campaign.report import ladder, paired_change
from aavsim.sim.factors import LADDER

BASE = ["campaign", "--preset", "fidelity-ladder", "--scenarios", "I", "--planners", "greedy",
        "--runs", "2", "--max-steps", "12", "--workers", "1", "--quiet"]


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open(encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_the_ladder_runs_each_seed_on_every_rung_and_reports_paired_changes(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ladder"
    assert cli.main([*BASE, "--out", str(out)]) == 0
    rows = _rows(out)
    worlds = [(r["vehicles"], r["victims"], r["sensing"]) for r in rows]
    assert sorted(set(worlds)) == sorted({tuple(f.as_dict().values()) for _, f in LADDER})
    assert len(rows) == 2 * len(LADDER) and all(r["status"] == "ok" for r in rows)
    assert {r["fidelity"] for r in rows} == {"kinematic", "custom", "mujoco"}
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    (entry,) = summary["ladder"]
    assert [r["rung"] for r in entry["rungs"]] == [name for name, _ in LADDER]
    by_rung = {name: {r["seed"]: float(r["avg_rescue_time"]) for r in rows
                      if (r["vehicles"], r["victims"], r["sensing"]) == tuple(f.as_dict().values())}
               for name, f in LADDER}
    second = entry["rungs"][1]["change"]
    want = sum(by_rung[LADDER[1][0]][s] - by_rung[LADDER[0][0]][s] for s in ("0", "1")) / 2
    assert second["n_paired"] == 2 and second["mean"] == pytest.approx(want, abs=1e-3)
    assert second["ci95"][0] <= second["mean"] <= second["ci95"][1]
    assert "## Fidelity ladder" in (out / "summary.md").read_text(encoding="utf-8")
    assert (out / "ladder_I.png").stat().st_size > 0
    # Resuming runs nothing and gives the same report.
    assert cli.main([*BASE, "--out", str(out)]) == 0
    assert "0 episodes run, 8 already done" in capsys.readouterr().out
    assert json.loads((out / "summary.json").read_text(encoding="utf-8"))["ladder"] == summary["ladder"]


def test_the_ladder_combines_with_a_model_mismatch_sweep(tmp_path: Path) -> None:
    out = tmp_path / "mismatch"
    argv = [*BASE, "--runs", "1", "--max-steps", "6", "--sweep",
            "planner_model.river_c1_factor=0.7,1.3", "--out", str(out)]
    assert cli.main(argv) == 0
    rows = _rows(out)
    assert len(rows) == 2 * len(LADDER)
    entries = json.loads((out / "summary.json").read_text(encoding="utf-8"))["ladder"]
    assert [e["sweep"] for e in entries] == [{"planner_model.river_c1_factor": 0.7},
                                             {"planner_model.river_c1_factor": 1.3}]
    assert all(len(e["rungs"]) == len(LADDER) for e in entries)


def test_paired_change_pairs_by_seed_and_needs_a_common_seed() -> None:
    c = paired_change({"0": 10.0, "1": 20.0, "2": 5.0}, {"1": 26.0, "0": 12.0})
    assert c == {"n_paired": 2, "mean": 4.0, "ci95": [2.0, 6.0]}
    assert paired_change({"0": 1.0}, {"1": 2.0}) is None


def test_no_ladder_section_from_a_single_rung() -> None:
    row = {"scenario": "I", "planner": "nbo", "fidelity": "kinematic", "vehicles": "kinematic",
           "victims": "paper", "sensing": "paper", "seed": "0", "avg_rescue_time": "30",
           "status": "ok"}
    assert ladder([row], []) == []


def test_factor_overrides_are_refused_with_the_ladder(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([*BASE, "--victims", "current", "--out", str(tmp_path / "x")]) == 2
    assert capsys.readouterr().err == ("aavsim: error: --victims: current: cannot be combined with "
                                       "--preset fidelity-ladder (its rungs set every factor)\n")

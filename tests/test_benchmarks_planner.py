"""Smoke runs of the hand-run benchmarks (benchmarks/planner.py, benchmarks/paper.py)."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1] / "benchmarks"


def load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"bench_{name}", ROOT / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_planner_benchmark_records_and_reports(tmp_path: Path) -> None:
    bench = load("planner")
    assert bench.main(["--sets", "III", "--record", "--record-seeds", "1", "--record-steps", "3",
                       "--reference-states", "1", "--reference-max-iterations", "3", "--repeats", "1",
                       "--numpy-reference", "--fixtures", str(tmp_path),
                       "--out", str(tmp_path)]) == 0
    beliefs, episodes = bench.load_states(tmp_path / "belief_states_III.npz")
    assert len(beliefs) == 3 and episodes == [0, 0, 0]
    assert beliefs[0].n_vehicles == 3 and beliefs[0].n_targets == 3
    text = (tmp_path / "planner.md").read_text()
    assert "| III | nbo | 3 |" in text and "| III | reference | 1 |" in text
    assert "| III | nbo (same states as ref) | 1 |" in text
    assert "| III | greedy |" in text and "| True |" in text and "| False |" not in text


def test_shipped_fixtures_load() -> None:
    bench = load("planner")
    for name, n in (("III", 3), ("8x8", 8), ("spare", 3)):
        beliefs, _ = bench.load_states(ROOT / "results" / f"belief_states_{name}.npz")
        assert beliefs and beliefs[0].n_vehicles == n
        assert np.all(np.isfinite(beliefs[0].target_means))


def test_paper_benchmark_smoke(tmp_path: Path) -> None:
    bench = load("paper")
    assert bench.main(["--seeds", "2", "--mujoco-seeds", "0", "--scenarios", "I", "--max-steps", "25",
                       "--planners", "nbo-primitives,greedy", "--plots", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "planners_mc.md").read_text()
    assert "| I | kinematic | nbo-primitives | 2 |" in text and "| I | kinematic | greedy | 2 |" in text
    assert (tmp_path / "cdf_kinematic_I.png").stat().st_size > 1000


def test_confidence_intervals() -> None:
    bench = load("paper")
    m, lo, hi = bench.mean_ci([1.0, 2.0, 3.0])
    assert m == 2.0 and lo == pytest.approx(2.0 - 4.302652729911275 / np.sqrt(3)) and hi == pytest.approx(4 - lo)
    r, rlo, rhi = bench.ratio_ci([2.0, 4.0, 6.0], [4.0, 8.0, 12.0])
    assert r == 0.5 and rlo == rhi == 0.5  # every bootstrap draw has the same ratio

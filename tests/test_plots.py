"""Figures: the trajectory view (Figs 3–8) and the rescue-time CDF (Figs 9–11)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.image import imread

from aavsim.config import load_scenario
from aavsim.output.plots import plot_cdf, plot_trajectories
from aavsim.sim.episode import EpisodeResult, run_episode


def _colour_fraction(img: np.ndarray, colour: str, tol: float = 0.06) -> float:
    """Share of pixels within ``tol`` (per channel) of a matplotlib colour."""
    rgb = img[..., :3]
    return float(np.mean(np.all(np.abs(rgb - np.array(to_rgb(colour))) < tol, axis=-1)))


@pytest.fixture(scope="module")
def episode() -> tuple[EpisodeResult, object]:
    scenario = load_scenario("III")
    return run_episode(scenario, "greedy", "kinematic", seed=0, max_steps=60), scenario


def test_trajectory_plot_is_written_and_shows_every_vehicle(tmp_path: Path, episode) -> None:
    result, scenario = episode
    out = plot_trajectories(result, scenario, tmp_path / "trajectories.png")
    assert out == tmp_path / "trajectories.png" and out.stat().st_size > 20_000
    img = imread(out)
    assert img.shape[1] == 840 and 480 <= img.shape[0] <= 1320  # 7 in wide at 120 dpi
    assert float(img[..., :3].std()) > 0.1  # shaded valley, paths, legend: not a blank canvas
    for i in range(scenario.n_vehicles):  # each vehicle's path in its own colour
        assert _colour_fraction(img, f"C{i}") > 1e-4, f"vehicle {i} path not drawn"
    assert result.rescue_points  # the star markers below must have something to show
    assert _colour_fraction(img, "gold", tol=0.1) > 1e-5


def test_trajectory_plot_of_a_zero_step_episode(tmp_path: Path) -> None:
    scenario = load_scenario("I")
    result = run_episode(scenario, "greedy", "kinematic", seed=1, max_steps=1)
    assert plot_trajectories(result, scenario, tmp_path / "t.png").stat().st_size > 10_000


def test_cdf_plot_draws_each_planner_and_the_paper_marker(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    values = {"nbo": list(rng.normal(40, 5, 50)), "greedy": list(rng.normal(65, 8, 50))}
    out = plot_cdf(values, tmp_path / "cdf_I.png", "Scenario I", paper={"nbo": 36, "greedy": 64})
    img = imread(out)
    assert float(img[..., :3].std()) > 0.05
    assert _colour_fraction(img, "C0") > 1e-3 and _colour_fraction(img, "C1") > 1e-3
    # Without the paper's markers fewer pixels carry the planners' colours.
    bare = imread(plot_cdf(values, tmp_path / "bare.png", "Scenario I"))
    assert _colour_fraction(bare, "C0") < _colour_fraction(img, "C0")


def test_cdf_plot_accepts_a_single_run_and_a_paper_only_planner(tmp_path: Path) -> None:
    out = plot_cdf({"nbo": [38.0]}, tmp_path / "one.png", "one run", paper={"greedy": 64.0})
    img = imread(out)
    assert _colour_fraction(img, "C0") > 1e-4 and _colour_fraction(img, "C1") > 1e-4


def test_campaign_summary_notes_small_samples_beside_intervals() -> None:
    from aavsim.campaign.report import summary_markdown

    cell = {"sweep": {}, "scenario": "I", "world": "kinematic", "planner": "nbo", "n_error": 0,
            "mean": 30.0, "median": 30.0, "ci95": (28.0, 32.0), "rescue_rate": 1.0,
            "ratio_to_greedy": None, "paper": None, "paper_ratio_to_greedy": None}
    small = summary_markdown([{**cell, "n": 2}], [])
    large = summary_markdown([{**cell, "n": 50}], [])
    assert "[28.0, 32.0] (small sample, n < 10)" in small
    assert "[28.0, 32.0] |" in large and "small sample" not in large

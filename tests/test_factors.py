"""The true world's three factors: combinations, refusals, `current` victims' drift, pairing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aavsim import cli, world
from aavsim.config import Scenario, TargetStart, load_scenario, with_overrides
from aavsim.errors import ConfigError
from aavsim.sim.episode import TIMING_KEYS, run_episode
from aavsim.sim.factors import PRESETS, Factors, resolve
from aavsim.sim.truth import CompositeTruth, KinematicTruth
from aavsim.sim.victims import CurrentVictims, PaperVictims
from planners.base import Belief, Plan

#: Every combination that can exist.
RUNNABLE = [Factors("kinematic", v, "paper") for v in ("paper", "current")] + [
    Factors("mujoco", v, s) for v in ("paper", "current", "mujoco") for s in ("paper", "ray")]


def _strip(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}


@pytest.mark.parametrize("factors", RUNNABLE, ids=[f.label() for f in RUNNABLE])
def test_each_combination_runs_is_recorded_and_is_deterministic_per_seed(factors: Factors) -> None:
    s = load_scenario("I")
    a, b = (run_episode(s, "greedy", factors, seed=4, max_steps=12) for _ in range(2))
    assert _strip(a.summary()) == _strip(b.summary())
    np.testing.assert_array_equal(a.target_paths, b.target_paths)
    summary = a.summary()
    assert {k: summary[k] for k in ("vehicles", "victims", "sensing")} == factors.as_dict()
    assert summary["fidelity"] == factors.fidelity
    if factors.vehicles == "kinematic":
        assert "physics" not in summary  # no physics, no diagnostics


def test_presets_and_overrides() -> None:
    assert PRESETS["kinematic"] == Factors("kinematic", "paper", "paper")
    assert PRESETS["mujoco"] == Factors("mujoco", "mujoco", "ray")
    assert resolve("mujoco", sensing="paper") == Factors("mujoco", "mujoco", "paper")
    assert resolve("kinematic", victims="current").fidelity == "custom"
    assert resolve("mujoco", vehicles="mujoco").fidelity == "mujoco"


@pytest.mark.parametrize(("argv", "message"), [
    (["--fidelity", "kinematic", "--victims", "mujoco"],
     "--victims: mujoco: needs a MuJoCo scene; with vehicles kinematic allowed: paper, current"),
    (["--fidelity", "mujoco", "--vehicles", "kinematic"],
     "--victims: mujoco: needs a MuJoCo scene; with vehicles kinematic allowed: paper, current"),
    (["--victims", "river"], "unknown victims 'river'; allowed: paper, current, mujoco"),
])
def test_a_refused_combination_exits_2_with_one_line(argv: list[str], message: str, tmp_path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    for command in (["run", "--out", str(tmp_path / "r")], ["campaign", "--out", str(tmp_path / "c")]):
        assert cli.main([*command, *argv]) == 2
        err = capsys.readouterr().err
        assert err == f"aavsim: error: {message}\n"
    assert not (tmp_path / "r").exists() and not (tmp_path / "c").exists()


def _many_victims(n: int) -> Scenario:
    """A wide, straight river (half-width 500 m at d_ref 5 m) holding ``n`` victims."""
    s = with_overrides(load_scenario("I"), {"terrain.slope_west": 0.01, "terrain.slope_east": 0.01},
                       source="test")
    p = np.linspace(-200.0, 200.0, n)
    return dataclasses.replace(s, targets=tuple(TargetStart(float(x), 0.0) for x in p))


def test_current_victims_drift_with_the_current_and_eq5_variance_growth() -> None:
    """≥ 100 victims × 60 s: the mean velocity is the local current within 2 %, and the spread
    of the velocity about it grows as q_a·t within 15 % (the OU process's 0.906·q_a·t)."""
    s = _many_victims(4000)
    d_ref = s.river.depth_ref_m
    qa, dt = s.target_motion.accel_noise_m2ps3, s.episode.step_s
    vic = CurrentVictims(s, d_ref)
    rng = np.random.default_rng(11)
    start = vic.states()
    active = np.ones(s.n_targets, dtype=bool)
    local = []
    for _ in range(60):
        x = vic.states()
        local.append(world.current_velocity(s.terrain, s.river, x[:, 0], x[:, 2], d_ref))
        vic.step(active, d_ref, rng)
    end = vic.states()
    mean_velocity = (end[:, [0, 2]] - start[:, [0, 2]]).mean(axis=0) / (60 * dt)
    mean_current = np.mean(local, axis=(0, 1))
    assert abs(mean_velocity[1] - mean_current[1]) <= 0.02 * abs(mean_current[1])
    assert abs(mean_velocity[0]) <= 0.02 * abs(mean_current[1])
    here = world.current_velocity(s.terrain, s.river, end[:, 0], end[:, 2], d_ref)
    spread = (end[:, [1, 3]] - here).var(axis=0)
    np.testing.assert_allclose(spread, qa * 60 * dt, rtol=0.15)


def test_paper_and_current_victims_share_the_river_of_a_seed() -> None:
    """Both draw eq (5)'s normals before eq (4)'s, so ladder rungs are paired on the same river."""
    s = load_scenario("III")
    a = run_episode(s, "greedy", "kinematic", seed=3, max_steps=40)
    b = run_episode(s, "greedy", resolve("kinematic", victims="current"), seed=3, max_steps=40)
    k = min(a.steps, b.steps)
    np.testing.assert_array_equal(a.depth_ref_true[: k + 1], b.depth_ref_true[: k + 1])
    assert not np.array_equal(a.target_paths[: k + 1], b.target_paths[: k + 1])


class _Recorder:
    name = "recorder"

    def __init__(self) -> None:
        self.beliefs: list[Belief] = []

    def reset(self, rng: np.random.Generator) -> None:
        pass

    def plan(self, b: Belief) -> Plan:
        self.beliefs.append(b)
        n = b.n_vehicles
        return Plan(np.zeros((n, 2)), np.zeros(n, dtype=np.int64), np.zeros((n, 1, 2)),
                    np.zeros((b.n_targets, 1, 2)), 0.0)


def test_the_planners_belief_depends_on_the_victims_only_through_observations() -> None:
    s = load_scenario("I")
    seen = []
    for victims in ("paper", "current"):
        rec = _Recorder()
        run_episode(s, rec, resolve("kinematic", victims=victims), seed=1, max_steps=3)
        seen.append(rec.beliefs[0])
    a, b = seen  # the same start and sensor noise: the same first belief, and the same model
    np.testing.assert_array_equal(a.target_means, b.target_means)
    np.testing.assert_array_equal(a.target_covs, b.target_covs)
    assert a.model == b.model


class _NoVictims:
    def states(self) -> np.ndarray:
        return np.zeros((0, 4))

    def step(self, active: np.ndarray, d_ref_m: float, rng: np.random.Generator) -> None:
        pass


def test_composite_truth_moves_victims_first_then_the_vehicles_world() -> None:
    """Numpy victims beside another world's vehicles draw exactly what KinematicTruth draws."""
    s = load_scenario("II")
    whole = KinematicTruth(s, np.random.default_rng(7))
    rng = np.random.default_rng(7)
    vehicles = KinematicTruth(s, rng)
    vehicles.victims = _NoVictims()
    parts = CompositeTruth(vehicles, PaperVictims(s, s.river.depth_ref_m), rng)
    ctrl = np.tile([0.5, 0.1], (s.n_vehicles, 1))
    active = np.ones(s.n_targets, dtype=bool)
    for _ in range(5):
        whole.step(ctrl, active, ~active)
        parts.step(ctrl, active, ~active)
    np.testing.assert_array_equal(parts.target_states(), whole.target_states())
    np.testing.assert_array_equal(parts.vehicle_states(), whole.vehicle_states())
    assert parts.depth_ref() == whole.depth_ref() and parts.sim_time_s == whole.sim_time_s
    assert parts.scene is None and parts.diagnostics() is None


def test_python_api_refuses_like_the_cli() -> None:
    with pytest.raises(ConfigError, match=r"^victims: mujoco: needs a MuJoCo scene"):
        run_episode(load_scenario("I"), "greedy", "kinematic", victims="mujoco", max_steps=1)


def test_aavsim_run_takes_the_factor_options_and_records_them(tmp_path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    import json

    out = tmp_path / "run"
    argv = ["run", "--fidelity", "kinematic", "--victims", "current", "--planner", "greedy",
            "--max-steps", "5", "--no-rerun", "--out", str(out)]
    assert cli.main(argv) == 0
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert [summary[k] for k in ("fidelity", "vehicles", "victims", "sensing")] == [
        "custom", "kinematic", "current", "paper"]
    assert "fidelity custom (vehicles kinematic, victims current, sensing paper)" in capsys.readouterr().out


def test_numpy_victims_beside_mujoco_vehicles_follow_the_paper_worlds_draws() -> None:
    """MuJoCo vehicles with ``paper`` victims: the same river and, while every victim remains, the
    same victim paths as the paper world of that seed (only the vehicles differ)."""
    s = load_scenario("I")
    a = run_episode(s, "greedy", "kinematic", seed=2, max_steps=15)
    b = run_episode(s, "greedy", Factors("mujoco", "paper", "paper"), seed=2, max_steps=15)
    k = min(a.steps, b.steps)
    np.testing.assert_array_equal(a.depth_ref_true[: k + 1], b.depth_ref_true[: k + 1])
    both = int(np.argmin(a.active.all(axis=1) & b.active.all(axis=1))) or k
    np.testing.assert_array_equal(a.target_paths[:both], b.target_paths[:both])
    assert not np.array_equal(a.vehicle_paths[1: k + 1], b.vehicle_paths[1: k + 1])


def _drift_statistics(states0: np.ndarray, states: list[np.ndarray], s: Scenario,
                      d_ref: float) -> tuple[float, float, np.ndarray]:
    """Mean along-stream velocity over 60 s, the mean local current along the paths, and the
    variance of the velocity about the local current at the end, per axis."""
    local = [world.current_velocity(s.terrain, s.river, x[:, 0], x[:, 2], d_ref)[:, 1]
             for x in [states0, *states[:-1]]]
    end = states[-1]
    mean_velocity = float((end[:, 2] - states0[:, 2]).mean() / (len(states) * s.episode.step_s))
    here = world.current_velocity(s.terrain, s.river, end[:, 0], end[:, 2], d_ref)
    return mean_velocity, float(np.mean(local)), (end[:, [1, 3]] - here).var(axis=0)


def test_mujoco_victims_have_the_drift_statistics_of_current_victims() -> None:
    """100 floating bodies × 60 s: the velocity spread grows as q_a·t within 15 %, and the mean
    drift is the local current within 2 % plus three standard errors of the mean.

    With eq (5)'s statistics a victim's own displacement over t has a standard deviation of
    sqrt(q_a t³ / 3) ≈ 38 m at 60 s, so the mean along-stream velocity of 100 victims carries a
    sampling error of ≈ 0.06 m/s (≈ 4 % of the current): a bare 2 % bound on 100 victims fails
    by chance about half the time, whatever the physics (the numpy test uses 4000 victims)."""
    from aavsim.physics import MujocoTruth

    s = with_overrides(load_scenario("I"), {"terrain.slope_west": 0.01, "terrain.slope_east": 0.01,
                                            "river.depth_walk_var_m2": 0.0}, source="test")
    s = dataclasses.replace(s, targets=tuple(TargetStart(float(x), 0.0)
                                             for x in np.linspace(-200.0, 200.0, 100)))
    truth = MujocoTruth(s, np.random.default_rng(5))
    start, active, states = truth.target_states(), np.ones(s.n_targets, dtype=bool), []
    for _ in range(60):
        truth.step(np.zeros((s.n_vehicles, 2)), active, ~active)
        states.append(truth.target_states())
    mean_velocity, mean_current, spread = _drift_statistics(start, states, s, s.river.depth_ref_m)
    qa = s.target_motion.accel_noise_m2ps3
    np.testing.assert_allclose(spread, qa * 60 * s.episode.step_s, rtol=0.15)
    per_victim = (states[-1][:, 2] - start[:, 2]) / (len(states) * s.episode.step_s)
    standard_error = float(per_victim.std(ddof=1) / np.sqrt(per_victim.size))
    assert abs(mean_velocity - mean_current) <= 0.02 * abs(mean_current) + 3.0 * standard_error

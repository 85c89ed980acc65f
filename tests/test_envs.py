"""The Gymnasium environment ``aavsim/Rescue-v0`` and its dm_env adapter: Gymnasium's own
checker at both fidelities, the same episode as ``run_episode``/``aavsim run`` for a seed when a
planner drives it, the reward's sum equal to minus the total rescue time, and MuJoCo frames."""

from __future__ import annotations

import warnings
from typing import Any

import dm_env
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import aavsim.envs
from aavsim.config import load_scenario
from aavsim.envs import DmEnvAdapter, PlannerPolicy, RescueEnv, run_policy
from aavsim.errors import ConfigError, UnknownNameError
from aavsim.sim.episode import TIMING_KEYS, run_episode


def _plain(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in summary.items() if k not in (*TIMING_KEYS, "planner", "return")}


def test_registered_on_import_with_fixed_shapes() -> None:
    assert aavsim.envs.ENV_ID in gym.registry
    env = gym.make("aavsim/Rescue-v0", scenario="III", max_steps=5)
    obs, info = env.reset(seed=4)
    assert env.observation_space.contains(obs)
    assert obs["vehicles"].shape == (3, 4) and obs["track_covs"].shape == (3, 4, 4)
    assert env.action_space.shape == (3, 2)
    assert info["seed"] == 4
    env.close()


@pytest.mark.parametrize("fidelity", ["kinematic", "mujoco"])
def test_gymnasium_env_checker_passes(fidelity: str) -> None:
    env = RescueEnv("I", fidelity, max_steps=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a checker warning is a failure too
        check_env(env, skip_render_check=True)
    env.close()


@pytest.mark.parametrize(("fidelity", "steps"), [("kinematic", 300), ("mujoco", 25)])
def test_planner_through_the_env_is_the_run_episode_of_the_seed(fidelity: str, steps: int) -> None:
    s = load_scenario("I")
    expected = run_episode(s, "greedy", fidelity, 7, max_steps=steps).summary()
    env = gym.make("aavsim/Rescue-v0", scenario="I", fidelity=fidelity, max_steps=steps)
    got = run_policy(env, PlannerPolicy(env, "greedy"), seed=7)
    env.close()
    assert _plain(got) == _plain(expected)


def test_return_is_minus_the_total_rescue_time() -> None:
    env = RescueEnv("III", "kinematic", max_steps=60)
    policy = PlannerPolicy(env, "greedy")
    for seed in (0, 1):
        got = run_policy(env, policy, seed)
        assert got["return"] == pytest.approx(-got["n_targets"] * got["avg_rescue_time"])
    # a random agent rescues little in 60 steps: the censored victims count 60 each
    rng = np.random.default_rng(0)
    got = run_policy(env, lambda obs, info: rng.uniform(-1, 1, size=(3, 2)), 0)
    assert got["return"] == pytest.approx(-got["n_targets"] * got["avg_rescue_time"])
    env.close()


def test_terminated_when_all_rescued_truncated_at_the_limit() -> None:
    env = RescueEnv("I", "kinematic", max_steps=300)
    policy = PlannerPolicy(env, "greedy")
    obs, info = env.reset(seed=3)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        done = terminated or truncated
    assert terminated and not truncated and info["summary"]["rescued"] == 2
    assert not obs["remaining"].any() and not obs["track_means"].any()
    with pytest.raises(ConfigError, match=r"^aavsim/Rescue-v0: step: the episode is over; call reset\(\)$"):
        env.step(env.action_space.sample())
    short = RescueEnv("I", "kinematic", max_steps=2)
    short.reset(seed=0)
    short.step(np.zeros((2, 2)))
    _, _, terminated, truncated, info = short.step(np.zeros((2, 2)))
    assert truncated and not terminated and info["summary"]["steps"] == 2


def test_action_scales_to_the_medium_bounds() -> None:
    s = load_scenario("I")
    env = RescueEnv(s, "kinematic")
    env.reset(seed=0)
    c = env.controls(np.array([[1.0, -1.0], [2.0, 0.5]]))  # both vehicles start on land
    land = s.vehicle.land
    assert np.allclose(c, [[land.max_accel_mps2, -land.max_steer_rad], [land.max_accel_mps2,
                                                                        0.5 * land.max_steer_rad]])
    plan = np.array([[0.123456789, -0.3333333], [0.9, 0.6]])
    assert np.array_equal(env.controls(env.action_of(plan)), plan)  # to the last bit


def test_bad_arguments_are_one_line_errors() -> None:
    with pytest.raises(UnknownNameError, match=r"^unknown fidelity 'exact'"):
        RescueEnv("I", "exact")
    with pytest.raises(ConfigError, match=r"^aavsim/Rescue-v0: render_mode: rgb_array needs "
                                          r"fidelity='mujoco' or vehicles='mujoco'"):
        RescueEnv("I", "kinematic", render_mode="rgb_array")
    with pytest.raises(ConfigError, match=r"^aavsim/Rescue-v0: max_steps: expected an integer >= 1, got 0$"):
        RescueEnv("I", max_steps=0)


@pytest.mark.parametrize(("fidelity", "factors", "steps"), [
    ("kinematic", {"victims": "current"}, 40), ("mujoco", {"sensing": "paper"}, 4)])
def test_factor_names_pass_through_to_the_true_world(fidelity: str, factors: dict[str, str],
                                                     steps: int) -> None:
    s = load_scenario("I")
    expected = run_episode(s, "greedy", fidelity, 3, max_steps=steps, **factors).summary()
    env = gym.make("aavsim/Rescue-v0", scenario="I", fidelity=fidelity, max_steps=steps, **factors)
    got = run_policy(env, PlannerPolicy(env, "greedy"), seed=3)
    env.close()
    assert got["fidelity"] == expected["fidelity"] == "custom"
    assert all(got[k] == expected[k] == v for k, v in factors.items())
    assert _plain(got) == _plain(expected)
    with pytest.raises(ConfigError):
        RescueEnv("I", "kinematic", victims="mujoco")  # MuJoCo victims need a MuJoCo scene


def test_rgb_array_frames_at_mujoco_fidelity() -> None:
    env = gym.make("aavsim/Rescue-v0", scenario="I", fidelity="mujoco", max_steps=3,
                   render_mode="rgb_array", render_width=320, render_height=180)
    env.reset(seed=0)
    env.step(np.zeros((2, 2)))
    frame = env.render()
    env.close()
    assert isinstance(frame, np.ndarray) and frame.shape == (180, 320, 3) and frame.dtype == np.uint8
    assert float(frame.astype(float).std()) > 10.0


def test_dm_env_adapter_runs_episodes_with_specs() -> None:
    env = DmEnvAdapter(RescueEnv("I", "kinematic", max_steps=3), seed=5)
    spec = env.observation_spec()
    ts = env.reset()
    assert ts.step_type == dm_env.StepType.FIRST
    for name, value in ts.observation.items():
        spec[name].validate(value)
    steps = [env.step(np.zeros((2, 2))) for _ in range(3)]
    assert steps[-1].last() and steps[-1].discount == 1.0  # truncated at the limit
    assert all(t.reward == -2.0 for t in steps)
    assert env.step(np.zeros((2, 2))).first()  # a step after the last starts episode 2
    assert env.episodes == 2 and env.last_info["seed"] == 6
    env.action_spec().validate(np.zeros((2, 2)))


def test_reset_seed_is_aavsim_run_seed(tmp_path: Any, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from aavsim import cli

    code = cli.main(["run", "--scenario", "II", "--planner", "greedy", "--fidelity", "kinematic",
                     "--seed", "12", "--json", "--no-rerun", "--out", str(tmp_path / "run")])
    assert code == 0
    expected = json.loads(capsys.readouterr().out)
    env = gym.make("aavsim/Rescue-v0", scenario="II")
    got = run_policy(env, PlannerPolicy(env, "greedy"), seed=12)
    env.close()
    assert _plain(got) == _plain(expected)

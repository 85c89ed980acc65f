"""The planners on grid terrains: the compiled rollout equals the numpy reference, and every planner
written against Belief/WorldModel plans on every terrain kind unchanged."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aavsim import world
from aavsim.config import MediumModel, PlannerModelConfig, load_scenario
from aavsim.sim.episode import run_episode
from aavsim.world import WorldModel
from planners import objectives
from planners.base import Belief, Plan, make_planner, planner_names

#: The planners that ship (other tests register plug-ins in the same process).
BUILT_IN = ("nbo", "nbo-primitives", "nbo-decentralised", "greedy")

MEANDER = load_scenario("meander")


class ZeroPlanner:
    """A planner written against Belief/WorldModel only: zero controls, vehicle i on target i mod M."""

    name = "zero"

    def reset(self, rng: np.random.Generator) -> None:
        pass

    def plan(self, belief: Belief) -> Plan:
        n, m = belief.n_vehicles, belief.n_targets
        bounds = belief.model.control_bounds(belief.vehicles, belief.depth_ref_m)
        assert bounds.shape == (n, 3)
        return Plan(controls=np.zeros((n, 2)), assignment=(np.arange(n) % m).astype(np.int64),
                    nominal_paths=np.repeat(belief.vehicles[:, None, :2], 2, axis=1),
                    target_paths=np.repeat(belief.target_means[:, None, [0, 2]], 2, axis=1), objective=0.0)
MODEL = WorldModel.planner_view(MEANDER)
CALIBRATED = WorldModel.planner_view(dataclasses.replace(MEANDER, planner_model=PlannerModelConfig(
    land=MediumModel(0.6, 0.9, 1.1, 5.0), water=MediumModel(1.15, 1.6, 1.2, 2.4), water_current_factor=0.82,
    entry_speed_factor=0.7, exit_speed_factor=1.1)))


def _belief(rng: np.random.Generator, n: int, m: int) -> Belief:
    """Vehicles on the banks and afloat (some stopped), victims in the channel."""
    grid = MEANDER.terrain.grid
    assert grid is not None
    st = grid.centreline_m[rng.integers(0, len(grid.centreline_m), n + m)]
    off = rng.uniform(-80.0, 80.0, n)
    off[0] = 0.0  # one vehicle afloat on the channel
    veh = np.column_stack([st[:n, 0] + off, st[:n, 1],
                           rng.choice([0.0, 1.5, 4.0], n), rng.uniform(-np.pi, np.pi, n)])
    tgt = np.column_stack([st[n:, 0], rng.normal(0.0, 0.3, m), st[n:, 1], rng.uniform(-2.0, -0.5, m)])
    return Belief(vehicles=veh, target_means=tgt, target_covs=np.tile(np.eye(4), (m, 1, 1)),
                  target_ids=np.arange(m), depth_ref_m=float(rng.uniform(2.5, 3.2)), depth_ref_var_m2=0.01,
                  model=MODEL, rescue_radius_m=5.0)


@pytest.mark.parametrize("calibrated", [False, True])
def test_the_compiled_grid_rollout_is_the_numpy_reference_bit_for_bit(calibrated: bool) -> None:
    rng = np.random.default_rng(3)
    model = CALIBRATED if calibrated else MODEL
    for _ in range(5):
        b = dataclasses.replace(_belief(rng, 3, 2), model=model)
        u = rng.uniform(-1.0, 1.0, (3, 64, 6, 2))
        got = objectives.candidate_paths(b, b.vehicles, u)
        want = objectives.candidate_paths_numpy(b, b.vehicles, u)
        for g, w in zip(got, want, strict=True):
            np.testing.assert_array_equal(g, w)
        # the current moves p as well as q on a meander, and some candidates are afloat
        wet = world.in_river(MEANDER.terrain, got[0], got[1], b.depth_ref_m)
        assert wet.any() and not wet.all()


@pytest.mark.parametrize("name", ["nbo", "greedy"])
def test_plans_on_a_grid_are_the_same_compiled_or_not(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(5)
    beliefs = [_belief(rng, 2, 2) for _ in range(3)]
    plans = []
    for compiled in (True, False):
        monkeypatch.setattr(objectives, "COMPILED", compiled)
        planner = make_planner(name)
        planner.reset(np.random.default_rng(0))
        plans.append([planner.plan(b) for b in beliefs])
    for a, b in zip(*plans, strict=True):
        np.testing.assert_array_equal(a.controls, b.controls)
        np.testing.assert_array_equal(a.nominal_paths, b.nominal_paths)


@pytest.mark.parametrize("scenario", ["meander", "floodplain", "heightmap"])
def test_every_planner_runs_on_every_terrain_kind(scenario: str) -> None:
    s = dataclasses.replace(load_scenario(scenario), name=scenario)
    for name in BUILT_IN:
        r = run_episode(s, name, "kinematic", 1, max_steps=8)
        assert r.status == "ok" and r.steps == 8, (name, r.reason)
    r = run_episode(s, ZeroPlanner(), "kinematic", 1, max_steps=8)
    assert r.status == "ok"
    # a zero control leaves a vehicle on land where it started, and carries one afloat downstream
    start = world.initial_vehicle_states(s)
    wet = world.in_river(s.terrain, start[:, 0], start[:, 1], s.river.depth_ref_m)
    moved = np.hypot(*(r.vehicle_paths[-1, :, :2] - start[:, :2]).T)
    assert np.all(moved[~wet] == 0.0)


def test_the_built_in_planners_are_registered() -> None:
    assert set(BUILT_IN) <= set(planner_names())


def test_the_ray_rung_on_a_meander_hides_victims_behind_bluffs() -> None:
    hidden = [run_episode(MEANDER, "greedy", "kinematic", seed, sensing="ray", max_steps=30).summary()
              ["pairs_hidden_by_terrain"] for seed in range(3)]
    assert min(hidden) > 0
    plain = run_episode(MEANDER, "greedy", "kinematic", 0, max_steps=30).summary()
    assert "hidden_by_terrain" not in plain

"""nbo-decentralised: each vehicle's choice given the others' announcements."""

from __future__ import annotations

import numpy as np

from aavsim.config import load_scenario
from aavsim.sim.episode import run_episode
from aavsim.world import WorldModel
from planners.base import Belief, make_planner
from planners.nbo_decentralised import decentralised_choice

IDS = np.array([10, 11, 12])


def test_first_step_every_vehicle_takes_its_cheapest_target() -> None:
    costs = np.array([[1.0, 5.0, 6.0], [2.0, 3.0, 9.0]])
    np.testing.assert_array_equal(decentralised_choice(costs, {}, IDS), [0, 0])


def test_a_target_claimed_more_cheaply_by_another_vehicle_is_left_to_it() -> None:
    costs = np.array([[1.0, 5.0, 6.0], [2.0, 3.0, 9.0]])
    announced = {0: (10, 1.0), 1: (10, 2.0)}  # both went for id 10 last step
    # vehicle 0 keeps it (cheaper); vehicle 1 sees 0's cheaper claim and moves to id 11
    np.testing.assert_array_equal(decentralised_choice(costs, announced, IDS), [0, 1])
    # a vehicle's own announcement never blocks it; rescued targets' claims are ignored
    np.testing.assert_array_equal(decentralised_choice(costs, {0: (10, 0.5), 1: (99, 0.0)}, IDS), [0, 1])


def test_spare_vehicle_takes_its_cheapest_when_everything_is_claimed_cheaper() -> None:
    costs = np.array([[1.0], [4.0]])
    np.testing.assert_array_equal(decentralised_choice(costs, {0: (10, 1.0)}, IDS[:1]), [0, 0])


def test_plans_inside_the_box_and_reports_per_vehicle_time() -> None:
    s = load_scenario("III")
    b = Belief(vehicles=np.array([[-60.0, 0.0, 0.0, 0.0], [60.0, 0.0, 0.0, np.pi]]),
               target_means=np.array([[-20.0, 0.0, 80.0, -1.0], [10.0, 0.0, 60.0, -1.0]]),
               target_covs=np.tile(np.eye(4), (2, 1, 1)), target_ids=np.array([0, 1]),
               depth_ref_m=5.0, depth_ref_var_m2=0.01, model=WorldModel.planner_view(s),
               rescue_radius_m=5.0)
    pl = make_planner("nbo-decentralised")
    pl.reset(np.random.default_rng(0))
    plan = pl.plan(b)
    assert len(plan.info["vehicle_ms"]) == 2
    assert plan.objective == np.sum(plan.info["pair_costs"][np.arange(2), plan.assignment])
    b2 = pl.plan(b)  # second step: the announcements of step one resolve any conflict
    assert len(set(b2.assignment.tolist())) == 2


def test_episode_runs_to_the_end() -> None:
    r = run_episode(load_scenario("I"), "nbo-decentralised", "kinematic", 3, max_steps=60)
    assert r.status == "ok" and r.rescued >= 1
    assert r.summary()["planner"] == "nbo-decentralised"

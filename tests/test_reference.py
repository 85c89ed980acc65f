"""The SLSQP reference solver scores its plans with the exact NBO objective."""

from __future__ import annotations

import numpy as np
import pytest

from aavsim.config import load_scenario
from aavsim.errors import ConfigError
from aavsim.world import WorldModel, control_bounds
from planners.base import Belief
from planners.objectives import pair_objective
from planners.reference import ReferencePlanner

SCEN = load_scenario("III")
MODEL = WorldModel.planner_view(SCEN)


def test_reference_plan_is_exactly_scored_and_beats_coasting() -> None:
    b = Belief(vehicles=np.array([[-80.0, 0.0, 2.0, 0.0], [70.0, 10.0, 0.0, np.pi]]),
               target_means=np.array([[-60.0, 0.0, 0.0, 0.0]]), target_covs=np.eye(4)[None],
               target_ids=np.array([0]), depth_ref_m=5.0, depth_ref_var_m2=0.01, model=MODEL,
               rescue_radius_m=5.0)
    pl = ReferencePlanner(starts=2, max_iterations=30)
    pl.reset(np.random.default_rng(0))
    plan = pl.plan(b)
    np.testing.assert_array_equal(plan.assignment, [0, 0])
    costs = plan.info["pair_costs"]
    assert plan.objective == pytest.approx(costs.sum())
    # coasting east at 2 m/s scores 12 for vehicle 0 (see test_nbo's hand computation)
    assert costs[0, 0] < 12.0
    tp = np.tile([-60.0, 0.0], (1, 8, 1))
    zero = pair_objective(b, np.array([0]), tp, np.zeros((1, 1, 6, 2)))[0, 0]
    assert zero == pytest.approx(12.0)
    lim = control_bounds(b.vehicles, 5.0, SCEN.terrain, SCEN.vehicle)[:, :2]
    assert np.all(np.abs(plan.controls) <= lim + 1e-12)
    # the second call warm-starts from the shifted plan and stays exactly scored
    assert pl.plan(b).objective <= plan.objective + 1e-9


def test_reference_options_are_checked() -> None:
    with pytest.raises(ConfigError) as e:
        ReferencePlanner(temperature_m=0)
    assert str(e.value) == "planner reference: temperature_m: expected a number > 0, got 0"

"""nbo-primitives: the primitive search and its assignment tie-break."""

from __future__ import annotations

import numpy as np

from aavsim.config import load_scenario
from aavsim.world import WorldModel
from planners.base import Belief, make_planner
from planners.nbo_primitives import NBOPrimitivesPlanner

SCEN = load_scenario("III")
MODEL = WorldModel.planner_view(SCEN)


def belief(vehicles: list[list[float]], targets: list[list[float]], ids: list[int]) -> Belief:
    m = len(targets)
    return Belief(vehicles=np.array(vehicles, dtype=float), target_means=np.array(targets, dtype=float),
                  target_covs=np.tile(np.eye(4), (m, 1, 1)), target_ids=np.array(ids, dtype=np.int64),
                  depth_ref_m=5.0, depth_ref_var_m2=0.01, model=MODEL, rescue_radius_m=5.0)


B = belief([[-60.0, 0.0, 0.0, 0.0], [60.0, 0.0, 0.0, np.pi]],
           [[-25.0, 0.0, 80.0, 0.0], [-5.0, 0.0, 60.0, 0.0]], [4, 7])


def test_tie_break_keeps_the_previous_assignment_within_the_tolerance() -> None:
    costs = np.array([[1.0, 1.2], [1.2, 1.0]])  # optimum [0, 1] = 2.0; swapped [1, 0] = 2.4
    optimum = np.array([0, 1])
    previous = np.array([7, 4])  # last step: vehicle 0 → id 7, vehicle 1 → id 4
    for tol, expected in [(0.5, [1, 0]), (0.3, [0, 1]), (0.0, [0, 1])]:
        pl = NBOPrimitivesPlanner(assignment_tie_tol=tol)
        np.testing.assert_array_equal(pl.keep_previous(B, costs, optimum, previous), expected)
    pl = NBOPrimitivesPlanner(assignment_tie_tol=0.5)
    # target id 9 was rescued: take the optimum
    np.testing.assert_array_equal(pl.keep_previous(B, costs, optimum, np.array([7, 9])), [0, 1])


def test_plan_records_the_assignment_by_target_id_and_reset_forgets_it() -> None:
    pl = make_planner("nbo-primitives")
    assert isinstance(pl, NBOPrimitivesPlanner)
    pl.reset(np.random.default_rng(0))
    g = pl.plan(B).assignment
    assert pl.previous_assignment is not None
    np.testing.assert_array_equal(pl.previous_assignment, B.target_ids[g])
    pl.reset(np.random.default_rng(0))
    assert pl.previous_assignment is None


def test_primitive_search_draws_no_random_numbers() -> None:
    a, b = make_planner("nbo-primitives"), make_planner("nbo-primitives")
    a.reset(np.random.default_rng(1))
    b.reset(np.random.default_rng(2))
    np.testing.assert_array_equal(a.plan(B).controls, b.plan(B).controls)

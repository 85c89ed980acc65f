"""Greedy baseline: eq (22) scored at k+2, optimised over the control box."""

from __future__ import annotations

import numpy as np
import pytest
from descent_cases import descent_cases

from aavsim.config import load_scenario
from aavsim.errors import ConfigError
from aavsim.sim.episode import run_episode
from aavsim.world import WorldModel, control_bounds, target_step
from planners.base import Belief, make_planner
from planners.greedy import GreedyPlanner
from planners.objectives import symmetric_distance
from planners.rollout import rollout

SCEN = load_scenario("III")
MODEL = WorldModel.planner_view(SCEN)


def belief(vehicles: np.ndarray, targets: np.ndarray, d_ref: float = 5.0) -> Belief:
    m = targets.shape[0]
    return Belief(vehicles=vehicles, target_means=targets, target_covs=np.tile(np.eye(4), (m, 1, 1)),
                  target_ids=np.arange(m), depth_ref_m=d_ref, depth_ref_var_m2=0.01, model=MODEL,
                  rescue_radius_m=5.0)


def eq22_of_controls(b: Belief, controls: np.ndarray) -> np.ndarray:
    """Eq (22) at k+2 of physical controls (..., N, 2), computed with the world model only."""
    s0 = np.broadcast_to(b.vehicles, (*controls.shape[:-1], 4))
    s1 = MODEL.step_vehicles(s0, controls, b.depth_ref_m)
    s2 = MODEL.step_vehicles(s1, np.zeros_like(controls), b.depth_ref_m)
    tgt = target_step(target_step(b.target_means, 1.0, 0.0), 1.0, 0.0)[:, [0, 2]]
    d = np.linalg.norm(s2[..., :, None, :2] - tgt, axis=-1)  # (..., N, M)
    return d.min(axis=-1).sum(axis=-1) + d.min(axis=-2).sum(axis=-1)


def test_symmetric_distance_hand_value() -> None:
    pos = np.array([[0.0, 0.0], [10.0, 0.0]])
    tgt = np.array([[0.0, 3.0], [0.0, 4.0]])
    # vehicles: min 3 and min sqrt(100 + 9); targets: min 3 and min 4
    assert symmetric_distance(pos, tgt) == pytest.approx(3 + np.sqrt(109) + 3 + 4)


@pytest.fixture(params=["start", "mixed"])
def state(request: pytest.FixtureRequest) -> Belief:
    if request.param == "start":
        veh = np.array([[-60.0, 0.0, 0.0, 0.0], [-60.0, -10.0, 0.0, 0.0], [60.0, 0.0, 0.0, np.pi]])
    else:  # one in the water, two on land, moving
        veh = np.array([[-20.0, 30.0, 2.0, 1.0], [-55.0, 10.0, 4.0, 0.5], [52.0, 20.0, 1.0, 2.5]])
    tgt = np.array([[-15.0, 0.0, 80.0, -1.5], [5.0, 0.3, 70.0, -1.6], [25.0, -0.2, 60.0, -1.3]])
    return belief(veh, tgt)


def test_optimum_beats_random_and_grid_controls(state: Belief) -> None:
    pl = GreedyPlanner()
    plan = pl.plan(state)
    ours = eq22_of_controls(state, plan.controls)
    assert plan.objective == pytest.approx(float(ours), abs=1e-9)
    lim = control_bounds(state.vehicles, state.depth_ref_m, SCEN.terrain, SCEN.vehicle)[:, :2]
    rng = np.random.default_rng(0)
    rand = rng.uniform(-1, 1, (4000, 3, 2)) * lim
    assert ours <= eq22_of_controls(state, rand).min() + 1e-9
    # every vehicle alone on a 15 x 15 grid of its box, the others at the plan's controls
    g = np.stack(np.meshgrid(np.linspace(-1, 1, 15), np.linspace(-1, 1, 15)), -1).reshape(-1, 2)
    for i in range(3):
        trial = np.repeat(plan.controls[None], g.shape[0], axis=0)
        trial[:, i] = g * lim[i]
        assert ours <= eq22_of_controls(state, trial).min() + 1e-9


def test_plan_fields_and_bounds(state: Belief) -> None:
    plan = make_planner("greedy").plan(state)
    lim = control_bounds(state.vehicles, state.depth_ref_m, SCEN.terrain, SCEN.vehicle)[:, :2]
    assert np.all(np.abs(plan.controls) <= lim + 1e-12)
    assert plan.nominal_paths.shape == (3, 3, 2) and plan.target_paths.shape == (3, 3, 2)
    # assignment = nearest target at k+1 (the k+1 positions do not depend on the control)
    d1 = np.linalg.norm(plan.nominal_paths[:, 1, None] - plan.target_paths[None, :, 1], axis=-1)
    np.testing.assert_array_equal(plan.assignment, d1.argmin(axis=1))


def test_greedy_episode_runs() -> None:
    r = run_episode(SCEN, "greedy", "kinematic", 0, max_steps=15)
    assert r.steps == 15 and r.planner == "greedy"
    assert r.nominal_paths[0].shape == (3, 3, 2)


def test_unknown_option_is_a_config_error() -> None:
    with pytest.raises(ConfigError) as e:
        make_planner("greedy", horizon=6)
    assert str(e.value).startswith("planner greedy: horizon: unknown option; allowed: grid_accel")


def test_stopped_vehicle_tie_is_broken_toward_the_target_not_the_first_grid_point() -> None:
    # At rest with the target behind: every braking control leaves the vehicle where it is (eq 22
    # ties exactly). The tie-break takes the straight brake, not full-right-steering (−1, −1).
    s = load_scenario("I")
    b = Belief(vehicles=np.array([[-80.0, 0.0, 0.0, 0.0]]), target_means=np.array([[-95.0, 0.0, 0.0, 0.0]]),
               target_covs=np.eye(4)[None], target_ids=np.array([0]), depth_ref_m=5.0,
               depth_ref_var_m2=0.01, model=WorldModel.planner_view(s), rescue_radius_m=5.0)
    plan = make_planner("greedy").plan(b)
    u = plan.info["normalised_controls"][0]
    assert u[0] <= 0.0 and u[1] == 0.0


def test_tie_key_prefers_the_heading_toward_the_nearest_target() -> None:
    from planners.greedy import heading_tie_key

    # two candidates ending at the same place, one facing the target (θ = 0), one away (θ = π)
    traj = np.zeros((1, 2, 3, 4))
    traj[0, 1, :, 3] = np.pi
    key = heading_tie_key(traj, np.array([[10.0, 0.0], [-50.0, 50.0]]), np.zeros((1, 2, 2)))
    assert key[0, 0] == pytest.approx(0.0) and key[0, 1] == pytest.approx(np.pi)


def _plain_descent(D: np.ndarray, tie: np.ndarray, idx: np.ndarray, sweeps: int) -> np.ndarray:
    """Coordinate descent with full sweeps until a sweep changes nothing (no early stop)."""
    from planners.greedy import TIE_TOL_M

    idx = idx.copy()
    n = D.shape[0]
    for _ in range(sweeps):
        changed = False
        for i in range(n):
            others = np.delete(D[np.arange(n), idx], i, axis=0)
            m_oth = others.min(axis=0) if others.shape[0] else np.full(D.shape[2], np.inf)
            const = others.min(axis=1).sum() if others.shape[0] else 0.0
            obj = D[i].min(axis=1) + np.minimum(D[i], m_oth).sum(axis=1) + const
            near = obj <= obj.min() + TIE_TOL_M
            best = int(np.argmin(np.where(near, tie[i], np.inf)))
            now = idx[i]
            if obj[best] < obj[now] - TIE_TOL_M or (obj[best] <= obj[now] + TIE_TOL_M
                                                     and tie[i, best] < tie[i, now] - 1e-12):
                idx[i], changed = best, True
        if not changed:
            break
    return idx


def test_descent_that_skips_confirmed_vehicles_equals_full_sweeps() -> None:
    from planners.greedy import _coordinate_descent

    for D, tie, idx0 in descent_cases(200, 6, 30, 5):
        n = D.shape[0]
        for sweeps in (1, 2, 8):
            got, val = _coordinate_descent(D, tie, idx0, sweeps)
            np.testing.assert_array_equal(got, _plain_descent(D, tie, idx0, sweeps))
            cur = D[np.arange(n), got]
            assert val == cur.min(axis=1).sum() + cur.min(axis=0).sum()


def test_plan_nominal_paths_are_the_rollout_of_its_controls_bit_for_bit(state: Belief) -> None:
    plan = make_planner("greedy").plan(state)
    u = plan.info["normalised_controls"]
    want = rollout(MODEL, state.vehicles, np.stack([u, np.zeros_like(u)], axis=1), state.depth_ref_m)
    np.testing.assert_array_equal(plan.nominal_paths, want[..., :2])

"""NBO planner: the exact objective (18), the joint assignment, bounds and determinism."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from aavsim.config import load_scenario
from aavsim.errors import ConfigError
from aavsim.world import WorldModel, control_bounds
from planners import assignment, nbo
from planners.assignment import assignment_regret, choose_assignment
from planners.base import Belief, make_planner
from planners.nbo import NBOPlanner
from planners.objectives import candidate_paths, pair_objective, pair_targets, path_objective
from planners.rollout import rollout, scale_controls

SCEN = load_scenario("III")
MODEL = WorldModel.planner_view(SCEN)


def belief(vehicles: list[list[float]], targets: list[list[float]], d_ref: float = 5.0) -> Belief:
    """A belief with vehicles (p, q, v, θ) and targets (p, ṗ, q, q̇)."""
    m = len(targets)
    return Belief(vehicles=np.array(vehicles, dtype=float),
                  target_means=np.array(targets, dtype=float).reshape(m, 4),
                  target_covs=np.tile(np.eye(4), (m, 1, 1)), target_ids=np.arange(m),
                  depth_ref_m=d_ref, depth_ref_var_m2=0.01, model=MODEL, rescue_radius_m=5.0)


def test_objective_equals_hand_computed_value() -> None:
    # On land (z = 0.1·|p| > 5 m for |p| > 50), at 2 m/s due east under zero control: the
    # vehicle is at p = −80 + 2k after k steps. Scored positions are k = 2 … 7 (H = 6).
    b = belief([[-80.0, 0.0, 2.0, 0.0]], [[-60.0, 0.0, 0.0, 0.0], [-70.0, 0.0, 0.0, 0.0]])
    tp = np.stack([np.tile([-60.0, 0.0], (8, 1)), np.tile([-70.0, 0.0], (8, 1))])
    u = np.zeros((2, 1, 6, 2))
    got = pair_objective(b, np.array([0, 0]), tp, u)[:, 0]
    # target at −60: distances 16, 14, 12, 10, 8, 6 → 6 indicators + cost-to-go 6 = 12
    # target at −70: distances 6, 4, 2, 0, 2, 4 → 1 indicator + cost-to-go 4 = 5
    np.testing.assert_allclose(got, [12.0, 5.0])


def test_plan_objective_is_the_exact_objective_of_its_controls() -> None:
    b = belief([[-80.0, 0.0, 2.0, 0.0]], [[-60.0, 0.0, 0.0, 0.0]])
    pl = NBOPlanner()
    pl.reset(np.random.default_rng(0))
    plan = pl.plan(b)
    u = plan.info["normalised_controls"][None]  # (1, 1, H, 2) for the chosen pair
    tp = np.tile([-60.0, 0.0], (1, 8, 1))
    assert plan.objective == pytest.approx(pair_objective(b, np.array([0]), tp, u)[0, 0])
    assert plan.objective < 12.0  # better than coasting (hand value above)
    np.testing.assert_allclose(plan.nominal_paths[0, 0], [-80.0, 0.0])
    assert plan.nominal_paths.shape == (1, 8, 2) and plan.target_paths.shape == (1, 8, 2)


def test_rollout_equals_world_model_step() -> None:
    rng = np.random.default_rng(1)
    s0 = np.column_stack([rng.uniform(-90, 90, 50), rng.uniform(-50, 50, 50),
                          rng.uniform(0, 5, 50), rng.uniform(-np.pi, np.pi, 50)])
    u = rng.uniform(-1, 1, (50, 4, 2))
    got = rollout(MODEL, s0, u, 4.7)
    s = s0
    for k in range(4):
        s = MODEL.step_vehicles(s, scale_controls(MODEL, s, u[:, k], 4.7), 4.7)
        np.testing.assert_allclose(got[:, k + 1], s, atol=1e-12)


def test_obvious_assignment_is_chosen() -> None:
    # Target 0 beside vehicle 2, target 1 beside vehicle 0, target 2 beside vehicle 1.
    b = belief([[-80.0, 0.0, 0.0, 0.0], [-80.0, 100.0, 0.0, 0.0], [80.0, 50.0, 0.0, np.pi]],
               [[78.0, 0.0, 50.0, 0.0], [-78.0, 0.0, 1.0, 0.0], [-78.0, 0.0, 99.0, 0.0]])
    pl = make_planner("nbo")
    pl.reset(np.random.default_rng(0))
    np.testing.assert_array_equal(pl.plan(b).assignment, [1, 2, 0])


def test_more_vehicles_than_targets_covers_every_target() -> None:
    # Both targets are nearest to vehicle 0; the covering assignment still reaches both.
    b = belief([[-80.0, 0.0, 0.0, 0.0], [-80.0, 30.0, 0.0, 0.0], [80.0, 0.0, 0.0, np.pi]],
               [[-75.0, 0.0, 0.0, 0.0], [-75.0, 0.0, 8.0, 0.0]])
    pl = make_planner("nbo")
    pl.reset(np.random.default_rng(0))
    assert set(pl.plan(b).assignment.tolist()) == {0, 1}


@pytest.mark.parametrize("enumerate_max", [4096, 0])  # enumeration, then the lsa path
@pytest.mark.parametrize(("n", "m"), [(3, 3), (4, 2), (2, 4), (5, 3)])
def test_choose_assignment_is_the_exact_optimum(n: int, m: int, enumerate_max: int,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(assignment, "_ENUMERATE_MAX", enumerate_max)
    rng = np.random.default_rng(n * 10 + m)
    for _ in range(20):
        costs = rng.uniform(0, 10, (n, m))
        g = choose_assignment(costs)
        feasible = [a for a in itertools.product(range(m), repeat=n)
                    if (len(set(a)) == n if n <= m else set(a) == set(range(m)))]
        best = min(costs[np.arange(n), list(a)].sum() for a in feasible)
        assert tuple(g) in feasible
        assert costs[np.arange(n), g].sum() == pytest.approx(best)
        regret = assignment_regret(costs)
        for i, j in itertools.product(range(n), range(m)):
            forced = min(costs[np.arange(n), list(a)].sum() for a in feasible if a[i] == j)
            assert regret[i, j] == pytest.approx(forced - best)


def test_controls_inside_the_bounds_of_the_current_medium() -> None:
    rng = np.random.default_rng(2)
    pl = make_planner("nbo")
    pl.reset(np.random.default_rng(0))
    for _ in range(5):
        veh = np.column_stack([rng.uniform(-90, 90, 3), rng.uniform(-50, 50, 3),
                               rng.uniform(0, 3, 3), rng.uniform(-np.pi, np.pi, 3)])
        tgt = np.column_stack([rng.uniform(-40, 40, 3), rng.normal(0, 1, 3),
                               rng.uniform(-60, 60, 3), rng.normal(-1.5, 0.5, 3)])
        b = belief(veh.tolist(), tgt.tolist())
        ctl = pl.plan(b).controls
        lim = control_bounds(veh, 5.0, SCEN.terrain, SCEN.vehicle)
        assert np.all(np.abs(ctl) <= lim[:, :2] + 1e-12)
    wet = control_bounds(np.array([[0.0, 0.0, 0.0, 0.0]]), 5.0, SCEN.terrain, SCEN.vehicle)
    np.testing.assert_allclose(wet[0], [0.4, 0.3, 2.5])


def test_deterministic_for_a_fixed_seed() -> None:
    b = belief([[-60.0, 0.0, 0.0, 0.0], [60.0, 0.0, 0.0, np.pi]],
               [[-25.0, 0.0, 80.0, -1.4], [-5.0, 0.0, 60.0, -1.6]])
    plans = []
    for _ in range(2):
        pl = make_planner("nbo", iterations=1, polish_iterations=1)  # the sampled refinement
        pl.reset(np.random.default_rng(7))
        plans.append([pl.plan(b) for _ in range(3)])
    for a, c in zip(*plans, strict=True):
        np.testing.assert_array_equal(a.controls, c.controls)
        assert a.objective == c.objective


def test_options_are_checked() -> None:
    assert make_planner("nbo", horizon=4).config.horizon == 4  # type: ignore[attr-defined]
    with pytest.raises(ConfigError) as e:
        make_planner("nbo", horizon=0)
    assert str(e.value) == "planner nbo: horizon: expected an integer >= 1 and <= 100, got 0"
    with pytest.raises(ConfigError) as e:
        make_planner("nbo", horizon=100_000)  # would need tens of GB of rollouts
    assert str(e.value) == "planner nbo: horizon: expected an integer in [1, 100] (rollout memory), got 100000"
    with pytest.raises(ConfigError) as e:
        make_planner("nbo", speed=1)
    assert str(e.value).startswith("planner nbo: speed: unknown option; allowed: horizon, ")
    with pytest.raises(ConfigError) as e:
        make_planner("nbo", samples=8, elites=9)
    assert str(e.value) == "planner nbo: elites: expected at most samples (8), got 9"


def test_no_targets_gives_a_zero_plan() -> None:
    b = belief([[-60.0, 0.0, 1.0, 0.0]], [])
    plan = make_planner("nbo").plan(b)
    np.testing.assert_array_equal(plan.controls, [[0.0, 0.0]])
    assert plan.objective == 0.0


def test_turn_then_brake_primitives() -> None:
    with_brake = nbo.primitives(6, brake=True)
    without = nbo.primitives(6, brake=False)
    assert with_brake.shape == (60, 6, 2) and without.shape == (40, 6, 2)
    # turn left at full acceleration for two steps, then brake fully
    seq = np.array([[1.0, -1.0]] * 2 + [[-1.0, 0.0]] * 4)
    assert any(np.array_equal(p, seq) for p in with_brake)
    assert not any(np.array_equal(p, seq) for p in without)


def _two_pair_belief() -> Belief:
    return belief([[-60.0, 0.0, 1.0, 0.3], [60.0, 10.0, 0.5, np.pi]],
                  [[-25.0, 0.0, 80.0, -1.4], [-5.0, 0.0, 60.0, -1.6]])


def test_nbo_is_the_argmin_on_its_pair_table_and_no_worse_than_the_primitives() -> None:
    b = _two_pair_belief()
    cont, prim = make_planner("nbo"), make_planner("nbo-primitives")
    cont.reset(np.random.default_rng(0))
    prim.reset(np.random.default_rng(0))
    pc, pp = cont.plan(b), prim.plan(b)
    costs = pc.info["pair_costs"]
    np.testing.assert_array_equal(pc.assignment, choose_assignment(costs))
    assert pc.objective == pytest.approx(costs[np.arange(2), pc.assignment].sum())
    # the continuous search starts from the primitives and keeps the best-so-far
    assert np.all(costs <= pp.info["pair_costs"] + 1e-12)
    assert pc.objective <= pp.objective + 1e-12


def test_intercept_time_cost_to_go_hand_value() -> None:
    # One vehicle on land heading east at rest, target 40 m due north of its scored end state:
    # closing time (40 − 5) / (v_max,water T) plus a quarter turn at the water turn rate.
    b = belief([[-80.0, 0.0, 0.0, 0.0]], [[-80.0, 0.0, 40.0, 0.0]])
    k = MODEL.constants
    tp = np.tile([-80.0, 40.0], (1, 8, 1))
    u = np.zeros((1, 1, 6, 2))
    got = float(pair_objective(b, np.array([0]), tp, u, "intercept-time")[0, 0])
    omega = k.turn_gain_s2pm * k.accel_water_mps2 * np.sin(k.steer_water_rad)
    assert got == pytest.approx(6 + 35.0 / (k.speed_water_mps * k.step_s) + (np.pi / 2) / omega)
    assert float(pair_objective(b, np.array([0]), tp, u)[0, 0]) == pytest.approx(6 + 40.0)


def test_target_motion_current_advects_victims_with_the_river() -> None:
    from planners.rollout import nominal_targets

    means = np.array([[0.0, 0.3, 50.0, 0.2], [-70.0, 0.0, 10.0, 0.0]])  # in the river; on dry land
    cv = nominal_targets(MODEL, means, 3)
    np.testing.assert_allclose(cv[0, 3], [0.9, 50.6])  # eq (16): the tracked velocity
    cur = nominal_targets(MODEL, means, 3, "current", 5.0)
    w = float(MODEL.current(0.0, None, 5.0)[1])  # (0, −w) at the floor
    np.testing.assert_allclose(cur[0, 3], [0.0, 50.0 + 3 * w])
    np.testing.assert_allclose(cur[1, 3], [-70.0, 10.0])  # stays on dry ground
    pl = make_planner("nbo", target_motion="current")
    b = _two_pair_belief()
    np.testing.assert_allclose(pl.plan(b).target_paths[:, -1, 0], b.target_means[:, 0])


def test_spare_vehicles_double_up_on_the_hardest_victim() -> None:
    # Three vehicles, two victims: covering vehicles 0 → target 0 (cost 2) and 1 → target 1
    # (cost 9); the spare vehicle 2 is cheapest on target 0 but goes to the hardest, target 1.
    costs = np.array([[2.0, 20.0], [30.0, 9.0], [3.0, 12.0]])
    np.testing.assert_array_equal(choose_assignment(costs, "cheapest"), [0, 1, 0])
    np.testing.assert_array_equal(choose_assignment(costs, "hardest"), [0, 1, 1])
    # two spares: the hardest victim first, then cyclically the next hardest
    costs = np.array([[2.0, 20.0], [30.0, 9.0], [3.0, 12.0], [4.0, 11.0]])
    g = choose_assignment(costs, "hardest")
    assert sorted(g.tolist()) == [0, 0, 1, 1]
    assert g[1] == 1 and g[3] == 1  # the cheapest spare on the hardest victim is vehicle 3


def test_options_are_reported_and_checked() -> None:
    pl = make_planner("nbo", ectg="intercept-time", target_motion="current", horizon=8)
    assert (pl.config.ectg, pl.config.target_motion, pl.config.horizon) == ("intercept-time", "current", 8)
    b = _two_pair_belief()
    for h in (3, 8):  # the plan covers s_0 … s_{H+1}
        plan = make_planner("nbo", horizon=h).plan(b)
        assert plan.nominal_paths.shape == (2, h + 2, 2) and plan.target_paths.shape == (2, h + 2, 2)
    defaults = make_planner("nbo").config
    assert (defaults.ectg, defaults.target_motion) == ("distance", "constant-velocity")
    with pytest.raises(ConfigError) as e:
        make_planner("nbo", ectg="time")
    assert str(e.value) == ("planner nbo: ectg: expected one of distance, intercept-time, "
                            "pursuit, got 'time'")


def test_nominal_paths_are_the_rollout_of_the_chosen_controls_bit_for_bit() -> None:
    # The plan's nominal paths come from the scoring rollouts; they must be exactly the world
    # model's rollout of the chosen controls then a zero control (land and water vehicles).
    b = belief([[-60.0, 0.0, 0.0, 0.0], [-30.0, 40.0, 2.0, 0.5], [60.0, 0.0, 0.0, np.pi]],
               [[-15.0, 0.0, 80.0, -1.4], [5.0, 0.0, 70.0, -1.5], [25.0, 0.0, 60.0, -1.3]])
    for name in ("nbo", "nbo-primitives", "nbo-decentralised"):
        pl = make_planner(name)
        pl.reset(np.random.default_rng(3))
        for _ in range(2):  # the second step starts from the warm start
            plan = pl.plan(b)
            u = plan.info["normalised_controls"]
            seq = np.concatenate([u, np.zeros((3, 1, 2))], axis=1)
            want = rollout(MODEL, b.vehicles, seq, b.depth_ref_m)[..., :2]
            np.testing.assert_array_equal(plan.nominal_paths, want)


def test_first_population_scores_equal_the_per_pair_objective() -> None:
    # Each vehicle rolls out the primitives once for every target; the scores must equal the
    # exact (18) of each pair's own candidates.
    b = belief([[-60.0, 0.0, 0.0, 0.0], [-30.0, 40.0, 2.0, 0.5]],
               [[-15.0, 0.0, 80.0, -1.4], [5.0, 0.0, 70.0, -1.5], [25.0, 0.0, 60.0, -1.3]])
    pl = NBOPlanner()
    pl.reset(np.random.default_rng(0))
    pl.plan(b)  # fills the warm starts
    tpaths = pl.target_paths(b)
    score, best_u, best_s, _, _ = pl._first_population(b, np.arange(2), tpaths)
    veh, tgt = np.divmod(np.arange(6), 3)
    warm = pl._warm_plans(b, np.arange(2)).reshape(6, 1, 6, 2)
    first = np.concatenate([np.broadcast_to(pl._prims, (6, *pl._prims.shape)), warm], axis=1)
    np.testing.assert_array_equal(score, pair_objective(b, veh, tpaths[tgt], first))
    np.testing.assert_array_equal(best_u, first[np.arange(6), np.argmin(score, axis=1)])
    np.testing.assert_array_equal(best_s, score.min(axis=1))


def test_pursuit_cost_to_go_charges_a_vehicle_facing_away() -> None:
    from planners.objectives import pursuit_time

    b = belief([[0.0, 0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0, 0.0]])
    one = (np.array([-30.0]), np.array([40.0]), np.array([2.5]))
    facing = pursuit_time(b, (*one, np.array([0.3])), (np.array([0.0]), np.array([50.0])), (0.0, -1.5))
    away = pursuit_time(b, (*one, np.array([np.pi])), (np.array([0.0]), np.array([50.0])), (0.0, -1.5))
    # facing the victim's side at the water speed cap: ~30 m at 2.5 m/s, turning 0.058 rad/step
    assert 5.0 < facing[0] < 20.0
    assert away[0] > facing[0] + 10.0  # a half turn in water takes tens of steps
    inside = pursuit_time(b, (*one, np.array([0.0])), (np.array([-28.0]), np.array([41.0])), (0.0, 0.0))
    assert inside[0] == 0.0  # already within the rescue radius


def test_pursuit_option_plans_and_is_exact_for_its_objective() -> None:
    b = belief([[-60.0, 0.0, 0.0, 0.0]], [[-15.0, 0.0, 80.0, -1.4]])
    pl = make_planner("nbo", ectg="pursuit")
    pl.reset(np.random.default_rng(0))
    plan = pl.plan(b)
    u = plan.info["normalised_controls"][None]
    tp = pl.target_paths(b)  # type: ignore[attr-defined]
    assert plan.objective == pytest.approx(pair_objective(b, np.array([0]), tp, u, "pursuit")[0, 0])
    from planners.reference import ReferencePlanner

    with pytest.raises(ConfigError, match="ectg"):
        ReferencePlanner(ectg="pursuit")


def test_confident_radius_shrinks_with_the_predicted_position_spread() -> None:
    from planners.objectives import indicator_radius

    b = belief([[0.0, 0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    covs = np.array([np.diag([1.0, 0.25, 0.49, 0.0]), np.diag([25.0, 0.0, 1.0, 0.0])])
    b = Belief(vehicles=b.vehicles, target_means=b.target_means, target_covs=covs, target_ids=b.target_ids,
               depth_ref_m=5.0, depth_ref_var_m2=0.01, model=MODEL, rescue_radius_m=5.0)
    r = indicator_radius(b, 3)
    # target 0: var_p = 1 + 0.25 k² (T = 1 s) is the largest; r = 5 − sqrt(var_p)
    np.testing.assert_allclose(r[0], [5.0 - np.sqrt(1.0 + 0.25 * k * k) for k in range(4)])
    np.testing.assert_allclose(r[1], 2.5)  # σ = 5 m: floored at d_thresh / 2
    plan = make_planner("nbo", radius="confident").plan(b)
    assert plan.assignment.shape == (1,)


def _stalled_belief() -> Belief:
    """Scenario II, a vehicle stopped in mid-river (v = 0.01 m/s, heading −1.81 rad: south by
    south-west) with its victim 15 m west, both carried south by the current (a state recorded
    from a MuJoCo episode, rounded): every turn first moves the vehicle away from the victim."""
    s = load_scenario("II")
    cov = np.array([[0.23, 0.07, 0.0, 0.0], [0.07, 0.055, 0.0, 0.0], [0.0, 0.0, 0.23, 0.07],
                    [0.0, 0.0, 0.07, 0.055]])
    return Belief(vehicles=np.array([[4.77, -44.9, 0.01, -1.81]]),
                  target_means=np.array([[-10.4, 0.3, -42.9, -1.0]]), target_covs=cov[None],
                  target_ids=np.array([1]), depth_ref_m=5.77, depth_ref_var_m2=0.01,
                  model=WorldModel.planner_view(s), rescue_radius_m=5.0)


@pytest.mark.parametrize("name", ["nbo", "nbo-primitives", "nbo-decentralised"])
def test_stall_escape_drives_a_vehicle_that_would_wait_for_a_receding_victim(name: str) -> None:
    b = _stalled_belief()
    plans = {}
    for on in (False, True):
        pl = make_planner(name, stall_escape=on)
        pl.reset(np.random.default_rng(0))
        plans[on] = pl.plan(b)
    off, on_ = plans[False], plans[True]
    # Without the escape (18)'s argmin brakes for the whole horizon: the vehicle stays stopped
    # while the gap to the victim does not close.
    u_off = off.info["normalised_controls"][0]
    np.testing.assert_array_equal(u_off[:, 0], -1.0)
    assert off.info["stalled"].size == 0
    gap = np.hypot(*(off.nominal_paths[0, -1] - off.target_paths[0, -1]))
    assert gap > np.hypot(*(b.vehicles[0, :2] - b.target_means[0, [0, 2]])) - nbo.STALL_CLOSING_M
    # With it the vehicle is flagged and its first control drives (turning) instead.
    np.testing.assert_array_equal(on_.info["stalled"], [0])
    u_on = on_.info["normalised_controls"][0]
    assert u_on[0, 0] > 0.0 and u_on[0, 1] != 0.0
    # The replacement is the pursuit-scored argmin, strictly better than the stalled plan there.
    tx, ty = pair_targets(on_.target_paths)
    score = []
    for u in (u_off, u_on):
        P, Q, th, v = candidate_paths(b, b.vehicles, u[None, None])
        score.append(float(path_objective(b, P, Q, th, tx, ty, "pursuit", v)[0, 0]))
    assert score[1] < score[0]
    # The plan's objective is its own (18), and its nominal path the rollout of its controls.
    want = pair_objective(b, np.array([0]), on_.target_paths, u_on[None, None])[0, 0]
    assert on_.objective == pytest.approx(float(want), abs=1e-9)
    seq = np.concatenate([u_on[None], np.zeros((1, 1, 2))], axis=1)
    np.testing.assert_array_equal(on_.nominal_paths, rollout(b.model, b.vehicles, seq, b.depth_ref_m)[..., :2])


def test_stall_escape_leaves_plans_that_close_on_their_victims_alone() -> None:
    b = belief([[-60.0, 0.0, 0.0, 0.0], [-30.0, 40.0, 2.0, 0.5], [60.0, 0.0, 0.0, np.pi]],
               [[-15.0, 0.0, 80.0, -1.4], [5.0, 0.0, 70.0, -1.5], [25.0, 0.0, 60.0, -1.3]])
    for name in ("nbo", "nbo-primitives", "nbo-decentralised"):
        got = []
        for on in (False, True):
            pl = make_planner(name, stall_escape=on)
            pl.reset(np.random.default_rng(3))
            got.append([pl.plan(b) for _ in range(3)])
        for a, c in zip(*got, strict=True):
            assert c.info["stalled"].size == 0
            np.testing.assert_array_equal(a.controls, c.controls)
            assert a.objective == c.objective


def test_stall_escape_defaults_and_checks() -> None:
    assert make_planner("nbo").config.stall_escape is False  # the paper's method
    assert make_planner("nbo-decentralised").config.stall_escape is False
    assert make_planner("nbo-primitives").config.stall_escape is True
    with pytest.raises(ConfigError) as e:
        make_planner("nbo-primitives", stall_escape="yes")
    assert str(e.value) == "planner nbo-primitives: stall_escape: expected true or false, got 'yes'"


def test_stall_escape_holds_until_a_pursuit_reaches_the_victim_within_the_horizon() -> None:
    b = _stalled_belief()
    # Moving at 1 m/s, heading west-south-west: its own plan does not stall, but a pursuit from
    # here needs more than H steps (the current carries it south faster than the victim) ...
    moving = dataclasses.replace(b, vehicles=np.array([[5.0, -45.0, 1.0, -2.6]]))
    # ... and heading west at 2 m/s, a pursuit reaches the victim within H.
    near = dataclasses.replace(b, vehicles=np.array([[5.0, -45.0, 2.0, 3.0]]))
    fresh = make_planner("nbo-primitives")
    fresh.reset(np.random.default_rng(0))
    assert fresh.plan(moving).info["stalled"].size == 0
    pl = make_planner("nbo-primitives")
    pl.reset(np.random.default_rng(0))
    np.testing.assert_array_equal(pl.plan(b).info["stalled"], [0])
    np.testing.assert_array_equal(pl.plan(moving).info["stalled"], [0])  # the escape holds
    assert pl.plan(near).info["stalled"].size == 0  # and ends
    assert pl.plan(moving).info["stalled"].size == 0  # (not re-entered without a stall)
    pl.plan(b)
    pl.reset(np.random.default_rng(0))  # reset forgets it
    assert pl.plan(moving).info["stalled"].size == 0

"""The compiled planner kernels (planners/_compiled.py) give the numpy reference's floats exactly."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from descent_cases import descent_cases

from aavsim import fmath
from aavsim.config import MediumModel, PlannerModelConfig, load_scenario
from aavsim.world import WorldModel
from planners import _compiled as K
from planners import objectives
from planners.base import Belief, make_planner
from planners.greedy import _coordinate_descent

SCEN = load_scenario("III")
MODEL = WorldModel.planner_view(SCEN)
#: A calibrated belief (``aavsim calibrate``'s table): every gain, factor and cap off from 1.
CALIBRATED = WorldModel.planner_view(dataclasses.replace(SCEN, planner_model=PlannerModelConfig(
    land=MediumModel(1.18, 1.23, 0.93, 5.4), water=MediumModel(1.26, 1.45, 0.8, 2.3), water_current_factor=0.95,
    entry_speed_factor=0.8, exit_speed_factor=0.9)))


def _belief(rng: np.random.Generator, n: int, m: int, model: WorldModel = MODEL) -> Belief:
    """Vehicles on both banks and in the river (some stopped, some at speed), victims drifting."""
    veh = np.column_stack([rng.uniform(-70.0, 70.0, n), rng.uniform(-20.0, 120.0, n),
                           rng.choice([0.0, 0.0, 1.5, 4.0, 9.0], n) * rng.uniform(0.5, 1.0, n),
                           rng.uniform(-np.pi, np.pi, n)])
    tgt = np.column_stack([rng.uniform(-35.0, 35.0, m), rng.normal(0.0, 0.3, m), rng.uniform(30.0, 140.0, m),
                           rng.uniform(-2.0, -0.5, m)])
    return Belief(vehicles=veh, target_means=tgt, target_covs=np.tile(np.eye(4), (m, 1, 1)),
                  target_ids=np.arange(m), depth_ref_m=float(rng.uniform(3.0, 7.0)), depth_ref_var_m2=0.01,
                  model=model, rescue_radius_m=5.0)


@pytest.fixture
def reference(monkeypatch: pytest.MonkeyPatch) -> pytest.MonkeyPatch:
    """Run the planners on the numpy reference (``objectives.COMPILED = False``)."""
    monkeypatch.setattr(objectives, "COMPILED", False)
    return monkeypatch


def test_numpy_and_the_c_library_agree_where_the_kernels_rely_on_it() -> None:
    """cos, sin, sqrt, hypot and float % are the same in numpy and in compiled code (numpy's log
    and arctan2 are not on every machine, so the planners take aavsim.fmath's between kernels)."""
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-200.0, 200.0, 50_000), rng.uniform(-200.0, 200.0, 50_000)
    got = K._libm_probe(x, y)
    np.testing.assert_array_equal(got[0], np.cos(x))
    np.testing.assert_array_equal(got[1], np.sin(x))
    np.testing.assert_array_equal(got[2], np.sqrt(np.abs(x)))
    np.testing.assert_array_equal(got[3], np.hypot(x, y))
    np.testing.assert_array_equal(got[4], x % (2.0 * np.pi))


@pytest.mark.parametrize("n", [*range(0, 40), 127, 128, 129, 200, 255, 256, 257, 300, 1000, 4099])
def test_pairwise_sum_is_numpys_sum(n: int) -> None:
    rng = np.random.default_rng(n)
    a = rng.uniform(0.0, 100.0, n + 3) * 10.0 ** rng.uniform(-8, 8, n + 3)
    assert K.pairwise_sum(a, 3, n) == a[3:].sum()
    table = a[3:].reshape(1, n) if n else np.zeros((1, 0))
    assert K.pairwise_sum(a, 3, n) == table.sum(axis=1)[0]


@pytest.mark.parametrize("model", [MODEL, CALIBRATED], ids=["paper", "calibrated"])
@pytest.mark.parametrize("n,m,c,h", [(1, 1, 1, 1), (3, 3, 625, 1), (2, 5, 63, 6), (4, 9, 48, 6), (11, 2, 13, 3)])
def test_candidate_paths_and_objective_are_the_references(n: int, m: int, c: int, h: int, model: WorldModel) -> None:
    rng = np.random.default_rng(n * 100 + c)
    b = _belief(rng, n, m, model)
    u = np.clip(rng.normal(0.0, 0.8, (n, c, h, 2)), -1.0, 1.0)
    u[:, : c // 3] = np.round(u[:, : c // 3])  # full brakes, stops and full turns
    got = objectives.candidate_paths(b, b.vehicles, u)
    want = objectives.candidate_paths_numpy(b, b.vehicles, u)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
    P, Q = got[0], got[1]
    tp = rng.uniform(-50.0, 150.0, (h + 2, 1, m)), rng.uniform(-50.0, 150.0, (h + 2, 1, m))
    radius = rng.uniform(2.0, 6.0, (h + 2, 1, m))
    for r in (None, radius):
        want_obj = objectives.path_objective(b, P[:, :, None], Q[:, :, None], got[2][:, None], tp[0][..., None],
                                             tp[1][..., None], radius=None if r is None else r[..., None])
        np.testing.assert_array_equal(objectives.distance_objective(b, P, Q, *tp, r), want_obj)


@pytest.mark.parametrize("period", [1, 5, 7, 25])
def test_rollout_reusing_the_first_steering_is_the_plain_rollout(period: int) -> None:
    """Steering repeated with the period (grids), or not (random, and signed zeros), gives the
    same floats as the rollout that computes every candidate's steering."""
    rng = np.random.default_rng(period)
    b = _belief(rng, 3, 2)
    kc = objectives.constants_array(b.model.constants)
    steer = np.linspace(-1.0, 1.0, period)
    grid = np.stack(np.broadcast_arrays(rng.uniform(-1, 1, (3, 6, 1)), steer[None, None, :]), axis=-1)
    grid = np.ascontiguousarray(grid.reshape(3, 6 * period, 1, 2))
    rand = np.clip(rng.normal(0.0, 0.8, (3, 6 * period, 1, 2)), -1.0, 1.0)
    rand[:, ::3, 0, 1] = -0.0
    rand[:, 1::3, 0, 1] = 0.0
    for u in (grid, rand):
        for got, want in zip(K.rollout_planar(kc, b.vehicles, u, b.depth_ref_m, period),
                             K.rollout_planar(kc, b.vehicles, u, b.depth_ref_m, 0), strict=True):
            np.testing.assert_array_equal(got, want)


def test_paths_on_a_valley_with_unequal_slopes() -> None:
    terrain = dataclasses.replace(SCEN.terrain, slope_east=SCEN.terrain.slope_west * 1.7)
    b = _belief(np.random.default_rng(3), 3, 2, dataclasses.replace(MODEL, terrain=terrain))
    u = np.clip(np.random.default_rng(4).normal(0.0, 0.8, (3, 40, 4, 2)), -1.0, 1.0)
    for g, w in zip(objectives.candidate_paths(b, b.vehicles, u),
                    objectives.candidate_paths_numpy(b, b.vehicles, u), strict=True):
        np.testing.assert_array_equal(g, w)


def test_tie_keys_are_the_reference() -> None:
    from planners.greedy import _tie_key, target_distances

    rng = np.random.default_rng(8)
    px, py, th1 = (rng.uniform(-80.0, 80.0, (3, 200)) for _ in range(3))
    targets = rng.uniform(-80.0, 80.0, (4, 2))
    u = rng.uniform(-1.0, 1.0, (3, 200, 2))
    D, dy, dx = K.nearest_targets(px, py, targets)
    np.testing.assert_array_equal(D, target_distances(px, py, targets))
    want = _tie_key(px, py, th1, D, targets, u)
    lazy = K.lazy_tie_keys(fmath.arctan2(dy, dx), th1, u)
    got = np.array([[K._tie.py_func(lazy, i, c) for c in range(200)] for i in range(3)])
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("n,m", [(1, 1), (2, 3), (3, 3), (4, 2), (3, 7), (12, 2), (9, 1)])
def test_assignment_tables_are_the_reference(n: int, m: int, reference: pytest.MonkeyPatch) -> None:
    from planners.assignment import assignment_regret, choose_assignment

    rng = np.random.default_rng(n * 10 + m)
    for trial in range(20):
        costs = rng.uniform(0.0, 20.0, (n, m)) * 10.0 ** rng.uniform(-3, 3)
        if trial % 4 == 0:
            costs = np.round(costs)  # ties
        got = {}
        for compiled in (False, True):
            reference.setattr(objectives, "COMPILED", compiled)
            got[compiled] = (assignment_regret(costs), choose_assignment(costs), choose_assignment(costs, "hardest"))
        for a, b in zip(got[False], got[True], strict=True):
            np.testing.assert_array_equal(a, b)


def test_compiled_descent_is_the_reference() -> None:
    for D, tie, idx0 in descent_cases(300, 12, 40, 12):
        dmin, _ = K.min_over_targets(D, False)
        for sweeps in (1, 2, 8):
            want = _coordinate_descent(D, tie, idx0, sweeps)
            got = K.coordinate_descent(D, dmin, K.known_tie_keys(tie), idx0, sweeps)
            np.testing.assert_array_equal(got[0], want[0])
            assert got[1] == want[1]


@pytest.mark.parametrize("seed", range(4))
def test_pursuit_time_is_the_reference(seed: int, reference: pytest.MonkeyPatch) -> None:
    """The compiled pursuit (one element at a time, stopping at its hit) against numpy's (all
    elements together): land and river starts, every heading, targets near and far, moving."""
    rng = np.random.default_rng(seed)
    b = _belief(rng, 1, 1, CALIBRATED if seed % 2 else MODEL)
    n = 3000
    state = (rng.uniform(-80.0, 80.0, n), rng.uniform(-50.0, 50.0, n),
             rng.choice([0.0, 0.3, 1.0, 2.5, 6.0], n), rng.uniform(-4.0, 4.0, n))
    target = (rng.uniform(-40.0, 40.0, (1, n)), rng.uniform(-60.0, 60.0, (1, n)))
    velocity = (rng.normal(0.0, 0.3, (1, n)), rng.uniform(-3.0, 0.5, (1, n)))
    got = objectives.pursuit_time(b, state, target, velocity)
    reference.setattr(objectives, "COMPILED", False)
    want = objectives.pursuit_time(b, state, target, velocity)
    assert got.shape == want.shape == (1, n)
    np.testing.assert_array_equal(got, want)
    assert (want == 0.0).any() and (want > objectives.PURSUIT_STEPS).any()  # hits at once and misses


PLANNERS = [("greedy", {}), ("nbo", {}), ("nbo-primitives", {}), ("nbo-decentralised", {}),
            ("nbo", {"iterations": 3, "radius": "confident", "polish_iterations": 2}),
            ("nbo", {"ectg": "intercept-time", "target_motion": "current"}),
            ("nbo", {"ectg": "pursuit"}), ("nbo-primitives", {"ectg": "pursuit"})]


@pytest.mark.parametrize("planner,options", PLANNERS)
@pytest.mark.parametrize("n,m", [(3, 3), (1, 2), (4, 9), (9, 3)])
def test_plans_are_the_references_bit_for_bit(planner: str, options: dict[str, object], n: int, m: int,
                                              reference: pytest.MonkeyPatch) -> None:
    """Whole planning steps (warm starts and the CEM stream included), compiled against numpy."""
    beliefs = [_belief(np.random.default_rng(10 * n + m + k), n, m) for k in range(3)]
    plans = {}
    for compiled in (False, True):
        reference.setattr(objectives, "COMPILED", compiled)
        pl = make_planner(planner, **options)
        pl.reset(np.random.default_rng(1))
        plans[compiled] = [pl.plan(b) for b in beliefs]
    for a, b in zip(plans[False], plans[True], strict=True):
        np.testing.assert_array_equal(a.controls, b.controls)
        np.testing.assert_array_equal(a.assignment, b.assignment)
        np.testing.assert_array_equal(a.nominal_paths, b.nominal_paths)
        assert a.objective == b.objective


@pytest.mark.parametrize("planner", ["greedy", "nbo", "nbo-primitives"])
def test_plans_on_a_calibrated_model_are_the_references_bit_for_bit(planner: str,
                                                                      reference: pytest.MonkeyPatch) -> None:
    beliefs = [_belief(np.random.default_rng(k), 3, 3, CALIBRATED) for k in range(2)]
    plans = {}
    for compiled in (False, True):
        reference.setattr(objectives, "COMPILED", compiled)
        pl = make_planner(planner)
        pl.reset(np.random.default_rng(1))
        plans[compiled] = [pl.plan(b) for b in beliefs]
    for a, b in zip(plans[False], plans[True], strict=True):
        np.testing.assert_array_equal(a.controls, b.controls)
        np.testing.assert_array_equal(a.nominal_paths, b.nominal_paths)

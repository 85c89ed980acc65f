"""The paper's equations (1), (4), (5), (19), (21) against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aavsim import world
from aavsim.config import Scenario, load_scenario

S = Scenario()
M = world.WorldModel.truth(S)


def test_elevation_is_a_v_valley_with_its_floor_at_p_zero() -> None:
    np.testing.assert_allclose(world.elevation(S.terrain, [-60.0, -10.0, 0.0, 25.0]),
                               [6.0, 1.0, 0.0, 2.5])


def test_depth_and_in_river_switch() -> None:
    # d_ref = 5 m: the river spans |p| < 50 m (100 m wide).
    d = world.river_depth(S.terrain, [-60.0, -49.0, 0.0, 30.0], None, 5.0)
    np.testing.assert_allclose(d, [0.0, 0.1, 5.0, 2.0])
    assert world.in_river(S.terrain, [-50.0, -49.9, 49.9, 50.0], None, 5.0).tolist() == [
        False, True, True, False]


def test_surface_speed_eq1_and_clip_at_zero() -> None:
    # w = C1 (ln d + C2) = 0.6 (ln 5 + 1)
    assert float(world.surface_speed(S.river, 5.0)) == pytest.approx(0.6 * (math.log(5.0) + 1.0))
    assert float(world.surface_speed(S.river, 1.0)) == pytest.approx(0.6)
    # ln d + 1 < 0 below d = 1/e: clipped at 0; dry land flows at 0.
    assert float(world.surface_speed(S.river, 0.2)) == 0.0
    assert float(world.surface_speed(S.river, 0.0)) == 0.0
    cur = world.current_velocity(S.terrain, S.river, np.array([0.0, -20.0]), None, 5.0)
    np.testing.assert_allclose(cur[:, 0], 0.0)
    np.testing.assert_allclose(cur[:, 1], [-0.6 * (math.log(5.0) + 1.0), -0.6 * (math.log(3.0) + 1.0)])


def test_depth_walk_eq4_statistics() -> None:
    rng = np.random.default_rng(1)
    d = 5.0
    steps = np.empty(20000)
    for k in range(steps.size):
        nd = world.depth_ref_walk(d, 0.01, rng)
        steps[k], d = nd - d, nd
    assert abs(steps.mean()) < 3 * 0.1 / math.sqrt(steps.size)
    assert steps.var() == pytest.approx(0.01, rel=0.05)


def test_target_model_eq5_matrices() -> None:
    F = world.target_transition(1.0)
    np.testing.assert_array_equal(F, [[1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 1], [0, 0, 0, 1]])
    U = world.target_process_noise(2.0, 0.02)
    assert U[0, 0] == pytest.approx(0.02 * 8 / 3)
    assert U[0, 1] == pytest.approx(0.02 * 2.0)
    assert U[1, 1] == pytest.approx(0.02 * 2.0)
    assert U[0, 2] == 0.0 and U[2, 2] == pytest.approx(U[0, 0])
    x = world.target_step(np.array([1.0, 0.5, 10.0, -1.5]), 1.0, 0.02)  # zero noise (eq 16)
    np.testing.assert_allclose(x, [1.5, 0.5, 8.5, -1.5])


def test_land_step_eq19_hand_computed() -> None:
    s = np.array([-60.0, 0.0, 2.0, 0.3])
    f, phi = 0.8, 0.2
    out = M.step_vehicles(s, np.array([f, phi]), 5.0)
    L, W = 3.0, 1.8
    expected = [
        -60.0 + 2.0 * math.cos(0.3),
        0.0 + 2.0 * math.sin(0.3),
        2.0 + f * math.cos(phi),
        0.3 - 2 * f * L * math.sin(phi) / (W**2 + L**2),
    ]
    np.testing.assert_allclose(out, expected)


def test_water_step_eq21_adds_the_current() -> None:
    s = np.array([-10.0, 50.0, 1.0, 0.0])
    out = M.step_vehicles(s, np.array([0.3, -0.1]), 5.0)
    w = 0.6 * (math.log(4.0) + 1.0)
    np.testing.assert_allclose(out[:2], [-9.0, 50.0 - w])
    assert out[2] == pytest.approx(1.0 + 0.3 * math.cos(-0.1))
    assert out[3] == pytest.approx(2 * 0.3 * 3.0 * math.sin(0.1) / (1.8**2 + 9.0))


def test_controls_clip_to_the_medium_box_and_speed_caps() -> None:
    land = np.array([-60.0, 0.0, 5.5, 0.0])
    water = np.array([0.0, 0.0, 2.4, 0.0])
    b = M.control_bounds(np.stack([land, water]), 5.0)
    np.testing.assert_allclose(b, [[1.0, 0.6, 6.0], [0.4, 0.3, 2.5]])
    out = M.step_vehicles(np.stack([land, water]), np.array([[5.0, 2.0], [5.0, -2.0]]), 5.0)
    # f clipped to 1.0 / 0.4 and φ to ±0.6 / ∓0.3; speed capped at 6.0 / 2.5.
    assert out[0, 2] == pytest.approx(6.0) and out[1, 2] == pytest.approx(2.5)
    # At the speed cap the drive is still applied: eq (19)'s turn with the clipped f.
    assert out[0, 3] == pytest.approx(-2 * 1.0 * 3.0 * math.sin(0.6) / (1.8**2 + 9.0))
    assert out[1, 3] == pytest.approx(2 * 0.4 * 3.0 * math.sin(0.3) / (1.8**2 + 9.0))
    # Braking never reverses: the speed stays >= 0.
    stop = M.step_vehicles(np.array([-60.0, 0.0, 0.5, 0.0]), np.array([-1.0, 0.0]), 5.0)
    assert stop[2] == 0.0


def test_vectorised_call_equals_per_item_calls() -> None:
    rng = np.random.default_rng(0)
    states = np.column_stack([rng.uniform(-90, 90, 50), rng.uniform(-300, 100, 50),
                              rng.uniform(0, 6, 50), rng.uniform(-3, 3, 50)])
    controls = np.column_stack([rng.uniform(-2, 2, 50), rng.uniform(-1, 1, 50)])
    d_refs = rng.uniform(3, 7, 50)
    batch = M.step_vehicles(states.reshape(5, 10, 4), controls.reshape(5, 10, 2), d_refs.reshape(5, 10))
    single = np.array([M.step_vehicles(s, c, d) for s, c, d in zip(states, controls, d_refs, strict=True)])
    np.testing.assert_allclose(batch.reshape(50, 4), single)


def test_positive_steer_turns_clockwise() -> None:
    out = M.step_vehicles(np.array([-60.0, 0.0, 3.0, 1.0]), np.array([1.0, 0.5]), 5.0)
    assert out[3] < 1.0


def test_initial_states_follow_the_scenario() -> None:
    s = load_scenario("III")
    v = world.initial_vehicle_states(s)
    np.testing.assert_allclose(v[2], [60.0, 0.0, 0.0, math.pi])
    t = world.initial_target_states(s)
    # Targets start with the local river velocity.
    np.testing.assert_allclose(t[0], [-15.0, 0.0, 80.0, -0.6 * (math.log(3.5) + 1.0)])


def test_planner_view_scales_the_river_constants() -> None:
    import dataclasses

    s = dataclasses.replace(S, planner_model=dataclasses.replace(S.planner_model, river_c1_factor=1.3))
    assert world.WorldModel.planner_view(s).river.c1_mps == pytest.approx(0.78)
    assert world.WorldModel.truth(s).river.c1_mps == pytest.approx(0.6)


def test_scalar_and_vectorised_eq1_agree() -> None:
    d = np.array([0.0, 0.1, 1.0 / math.e, 0.5, 1.0, 3.0, 5.0])
    vec = world.surface_speed(S.river, d)
    sca = [world.surface_speed_scalar(S.river.c1_mps, S.river.c2, float(x)) for x in d]
    np.testing.assert_allclose(vec, sca, rtol=0, atol=1e-15)
    assert [world.elevation_scalar(0.1, 0.2, p) for p in (-10.0, 0.0, 10.0)] == pytest.approx(
        [1.0, 0.0, 2.0])


def test_kinematic_constants_are_named() -> None:
    k = M.constants
    v = S.vehicle
    assert k.speed_water_mps == v.water.max_speed_mps and k.steer_land_rad == v.land.max_steer_rad
    T, L, W = S.episode.step_s, v.wheelbase_m, v.track_m
    assert k.turn_gain_s2pm == pytest.approx(2.0 * T * T * L / (W * W + L * L))


def test_a_stopped_vehicle_braking_while_steered_does_not_pivot() -> None:
    # On land at rest, full brake and full steering: the speed clip keeps v = 0, so no
    # acceleration is applied and the heading does not change (eq 19 with the commanded f would
    # turn it by 2 f T² L sin φ / (W² + L²)).
    lim = world.medium_limits(S.vehicle)[0]
    s0 = np.array([-80.0, 0.0, 0.0, 0.3])
    s1 = M.step_vehicles(s0, [-lim[0], lim[1]], 5.0)
    np.testing.assert_allclose(s1, s0)
    # Partly clipped: from 0.4 m/s a −1 m/s² brake (T = 1 s) only removes 0.4 m/s, so the
    # heading changes by 0.4 of the unclipped turn.
    s0 = np.array([-80.0, 0.0, 0.4, 0.3])
    s1 = M.step_vehicles(s0, [-1.0, 0.2], 5.0)
    k = M.constants
    full = k.turn_gain_s2pm * 1.0 * math.sin(0.2)
    assert s1[2] == 0.0
    assert s1[3] - 0.3 == pytest.approx(0.4 / math.cos(0.2) * full)


def test_only_the_clip_at_zero_changes_the_turn() -> None:
    k = M.constants
    vmax = S.vehicle.land.max_speed_mps
    f, phi = 1.0, 0.1
    full = -k.turn_gain_s2pm * f * math.sin(phi)
    # at (and just below) the speed cap, and inside [0, v_max]: eq (19) unchanged
    np.testing.assert_allclose(world.heading_change(np.array([vmax, vmax - 0.25, 1.0]), f, phi, vmax, k), full)
    # braking to a stop from 0.3 m/s with f = −1: the turn of the 0.3 / cos φ that was applied
    got = world.heading_change(np.array([0.3, 0.0]), -f, phi, vmax, k)
    np.testing.assert_allclose(got, [-full * 0.3 / math.cos(phi), 0.0])


def _physics_heading_changes(p0_m: float, commands: list[tuple[float, float]]
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-period heading change of the MuJoCo vehicle and of the model under the same commands.

    ``commands`` are normalised (u_f, u_φ) scaled to the box of the medium at ``p0_m``. Returns
    (physics Δθ, model Δθ from the measured speed at the start of each period, those speeds).
    """
    from aavsim.config import scenario_from_dict
    from aavsim.physics import MujocoTruth

    s = scenario_from_dict({
        "name": "turn", "terrain": {"p_range_m": [-45.0, 45.0], "q_range_m": [-120.0, 60.0]},
        "river": {"depth_ref_m": 2.0, "depth_walk_var_m2": 0.0},
        "vehicles": [{"p_m": p0_m, "q_m": 0.0, "heading_rad": 1.5707963}],
        "targets": [{"p_m": 5.0, "q_m": 20.0}]}, "<test>")
    truth = MujocoTruth(s, np.random.default_rng(0))
    k = world.kinematic_constants(s.terrain, s.river, s.vehicle, s.episode.step_s)
    got, want, speeds = [], [], []
    for uf, up in commands:
        st = truth.vehicle_states()[0]
        b = world.control_bounds(st, truth.depth_ref(), s.terrain, s.vehicle)
        f, phi = uf * b[0], up * b[1]
        want.append(float(np.ravel(world.heading_change(np.array([st[2]]), f, phi, b[2], k))[0]))
        truth.step(np.array([[f, phi]]), np.array([True]), np.array([False]))
        got.append((truth.vehicle_states()[0, 3] - st[3] + math.pi) % (2.0 * math.pi) - math.pi)
        speeds.append(st[2])
    truth.close()
    return np.array(got), np.array(want), np.array(speeds)


#: Tolerance of the physics-vs-model heading change per period (rad): 0.04 rad is 70 % of the
#: water turn (0.058 rad per 1 s period).
HEADING_TOL_RAD = 0.04
#: ... and on land, where the turn at full steering is 0.28 rad per period: 0.045 rad (16 %). The
#: largest deviation is the period in which the steering reverses (the wheels swing 1.2 rad while
#: the tyres' lateral force builds up): the physics turns 0.040 rad less than the model with the
#: tyres on wet earth (μ = 0.55; 0.023 with the dry-soil 1.0), 0.052 rad less over the whole
#: manoeuvre (1.66 rad turned; 0.036 with μ = 1.0).
LAND_HEADING_TOL_RAD = 0.045
LAND_MANOEUVRE_TOL_RAD = 0.06


def test_physics_and_model_agree_on_the_heading_change_on_land() -> None:
    # At rest: brake while steered (the model does not pivot, nor does the grounded car), then
    # drive off and turn both ways while accelerating and braking.
    cmds = [(-1.0, 1.0)] * 2 + [(1.0, 0.0)] * 2 + [(1.0, 1.0)] * 2 + [(1.0, -1.0)] * 2 + [(-1.0, 1.0)] * 2
    got, want, speeds = _physics_heading_changes(-35.0, cmds)
    np.testing.assert_allclose(want[:2], 0.0, atol=1e-9)  # at rest (speed ~1e-11 m/s)
    np.testing.assert_allclose(got[:2], 0.0, atol=0.005)
    moving = speeds >= 1.5  # below that the physical steering limit caps the turn rate
    assert moving[4:].all()
    np.testing.assert_allclose(got[moving], want[moving], atol=LAND_HEADING_TOL_RAD)
    assert abs(got[4:].sum() - want[4:].sum()) <= LAND_MANOEUVRE_TOL_RAD


def test_physics_and_model_agree_on_the_heading_change_afloat() -> None:
    cmds = [(0.0, 0.0)] * 2 + [(-1.0, 1.0)] * 2 + [(1.0, 1.0)] * 2 + [(1.0, -1.0)] * 2 + [(-1.0, 1.0)] * 3
    got, want, _ = _physics_heading_changes(0.0, cmds)
    np.testing.assert_allclose(got, want, atol=HEADING_TOL_RAD)
    turns = np.abs(want) > 0.03
    assert np.all(np.sign(got[turns]) == np.sign(want[turns]))
    # Over the manoeuvre the physics vehicle turns within 25 % of the model's total.
    assert abs(got[2:].sum() - want[2:].sum()) <= 0.25 * abs(want[2:].sum())


def test_a_calibrated_belief_scales_acceleration_turn_cap_and_drift() -> None:
    """``[planner_model]``'s vehicle part: v' = clip(v + g f T cos φ, 0, v_max'), the turn is eq
    (19)'s under the commanded f times the turn factor, and afloat the drift is κ·w."""
    import dataclasses

    from aavsim.config import MediumModel, PlannerModelConfig

    pm = PlannerModelConfig(land=MediumModel(1.2, 0.5, 0.8, 5.0), water=MediumModel(1.5, 2.0, 0.5, 2.0),
                            water_current_factor=0.5)
    cal = world.WorldModel.planner_view(dataclasses.replace(S, planner_model=pm))
    paper = world.WorldModel.planner_view(S)
    T, L, W = S.episode.step_s, S.vehicle.wheelbase_m, S.vehicle.track_m
    turn = 2.0 * T * T * L / (W * W + L * L)
    # on land (p = -70) accelerating and braking; afloat (p = 0) accelerating
    x = np.array([[-70.0, 0.0, 2.0, 0.3], [-70.0, 0.0, 2.0, 0.3], [0.0, 0.0, 1.0, 0.0]])
    u = np.array([[1.0, 0.2], [-1.0, 0.2], [0.4, 0.3]])
    got = cal.step_vehicles(x, u, 5.0)
    want_v = [2.0 + 1.2 * 1.0 * math.cos(0.2), 2.0 - 0.5 * 1.0 * math.cos(0.2), 1.0 + 1.5 * 0.4 * math.cos(0.3)]
    np.testing.assert_allclose(got[:, 2], want_v)
    np.testing.assert_allclose(got[:, 3], [0.3 - 0.8 * turn * math.sin(0.2), 0.3 + 0.8 * turn * math.sin(0.2),
                                           -0.5 * turn * 0.4 * math.sin(0.3)])
    w = float(world.surface_speed(S.river, 5.0))
    np.testing.assert_allclose(got[2, :2], [1.0, -0.5 * w])
    # the caps: 5 m/s on land, 2 m/s afloat; the paper's model is untouched
    fast = cal.step_vehicles(np.array([[-70.0, 0.0, 4.9, 0.0], [0.0, 0.0, 1.9, 0.0]]), np.array([[1.0, 0.0]] * 2), 5.0)
    np.testing.assert_allclose(fast[:, 2], [5.0, 2.0])
    np.testing.assert_array_equal(paper.step_vehicles(x, u, 5.0), world.WorldModel.truth(S).step_vehicles(x, u, 5.0))
    assert paper.vehicle_model is None and cal.constants.paper is False


def test_a_calibrated_belief_keeps_a_share_of_its_speed_across_the_bank() -> None:
    """On the first step in a new medium of a rollout the speed is scaled by the entry or exit
    factor; where the medium does not change, and on the first step, it is not."""
    import dataclasses

    from aavsim.config import PlannerModelConfig
    from planners.rollout import rollout

    pm = PlannerModelConfig(entry_speed_factor=0.5, exit_speed_factor=0.25)
    cal = world.WorldModel.planner_view(dataclasses.replace(S, planner_model=pm))
    # from land at p = -52 heading east at 3 m/s: wet from the second step (p = -49)
    path = rollout(cal, np.array([-52.0, 0.0, 3.0, 0.0]), np.zeros((3, 2)), 5.0)
    np.testing.assert_allclose(path[:, 0], [-52.0, -49.0, -47.5, -46.0])
    np.testing.assert_allclose(path[:, 2], [3.0, 3.0, 1.5, 1.5])
    out = rollout(cal, np.array([48.0, 0.0, 2.0, 0.0]), np.zeros((2, 2)), 5.0)  # afloat, onto the east bank
    np.testing.assert_allclose(out[:, 2], [2.0, 2.0, 0.5])
    paper = rollout(world.WorldModel.planner_view(S), np.array([-52.0, 0.0, 3.0, 0.0]), np.zeros((3, 2)), 5.0)
    np.testing.assert_allclose(paper[:, 2], [3.0, 3.0, 2.5, 2.5])  # the water's cap, no loss at the bank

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

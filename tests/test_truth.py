"""The kinematic truth and the fidelity factory."""

from __future__ import annotations

import numpy as np
import pytest

from aavsim import world
from aavsim.config import load_scenario
from aavsim.errors import UnknownNameError
from aavsim.sim.truth import KinematicTruth, make_truth


def test_unknown_fidelity_names_the_allowed_ones() -> None:
    with pytest.raises(UnknownNameError, match=r"^unknown fidelity 'fast'; allowed: kinematic, mujoco$"):
        make_truth("fast", load_scenario("I"), np.random.default_rng(0))


def test_kinematic_truth_moves_vehicles_by_the_true_river_and_freezes_inactive_targets() -> None:
    s = load_scenario("I")
    t = KinematicTruth(s, np.random.default_rng(0))
    v0, x0 = t.vehicle_states(), t.target_states()
    ctrl = np.array([[1.0, 0.0], [1.0, 0.0]])
    expected = world.WorldModel.truth(s).step_vehicles(v0, ctrl, s.river.depth_ref_m)
    t.step(ctrl, np.array([True, False]), np.zeros(2, bool))
    np.testing.assert_allclose(t.vehicle_states(), expected)
    x1 = t.target_states()
    np.testing.assert_array_equal(x1[1], x0[1])
    assert not np.array_equal(x1[0], x0[0])
    assert t.sim_time_s == 1.0
    assert t.depth_ref() != s.river.depth_ref_m


def test_kinematic_poses_are_unit_quaternions_about_z() -> None:
    t = KinematicTruth(load_scenario("III"), np.random.default_rng(0))
    poses = t.vehicle_poses()
    np.testing.assert_allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0)
    yaw = 2 * np.arctan2(poses[:, 6], poses[:, 3])
    np.testing.assert_allclose(np.cos(yaw), np.cos(t.vehicle_states()[:, 3]), atol=1e-12)


def test_a_victim_strands_on_dry_land_instead_of_walking_out_of_the_valley() -> None:
    from aavsim.sim.truth import strand_on_land

    m = world.WorldModel.truth(load_scenario("I"))
    before = np.array([[-49.0, -2.0, 10.0, -1.0],   # wet, about to leave the river westward
                       [-60.0, 0.0, 10.0, 0.0],     # already on the bank
                       [-10.0, 0.1, 10.0, -1.4]])   # mid-river
    after = world.target_step(before, 1.0, 0.0)
    out = strand_on_land(m, before, after, 5.0)
    np.testing.assert_allclose(out[0], [-51.0, 0.0, 9.0, 0.0])  # moved onto the bank, stopped
    np.testing.assert_allclose(out[1], before[1])  # stays put
    np.testing.assert_allclose(out[2], after[2])  # water: eq (5) unchanged

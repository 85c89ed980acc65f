"""The MuJoCo fidelity's true world: bank → river → bank, determinism, divergence, sensing."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from aavsim import world
from aavsim.config import Scenario, scenario_from_dict
from aavsim.drift import Turbulence
from aavsim.errors import ConfigError, PhysicsError
from aavsim.physics import MujocoTruth
from aavsim.sim.truth import KinematicTruth, make_truth

#: A narrow valley (d_ref = 2 m: the river spans p ∈ (−20, 20) m) on a small map, to stay fast.
SMALL = {
    "name": "small",
    "terrain": {"p_range_m": [-45.0, 45.0], "q_range_m": [-120.0, 40.0]},
    "river": {"depth_ref_m": 2.0},
    "vehicles": [{"p_m": -30.0, "q_m": 0.0, "heading_rad": 0.0}],
    "targets": [{"p_m": 5.0, "q_m": 20.0}],
}


def _small(**changes: object) -> Scenario:
    data = {**SMALL, **changes}
    return scenario_from_dict(data, "<test>")


def _run(truth: MujocoTruth, controls: list[tuple[float, float]], *, active: bool = True,
         sunk: bool = False) -> np.ndarray:
    rows = []
    for c in controls:
        truth.step(np.array([c]), np.array([active]), np.array([sunk]))
        rows.append(truth.vehicle_states()[0])
    return np.array(rows)


def test_make_truth_builds_the_mujoco_world() -> None:
    t = make_truth("mujoco", _small(), np.random.default_rng(0))
    assert isinstance(t, MujocoTruth) and t.fidelity == "mujoco"
    assert t.vehicle_states().shape == (1, 4) and t.vehicle_poses().shape == (1, 7)
    assert t.target_states().shape == (1, 4)
    np.testing.assert_allclose(t.vehicle_states()[0, [0, 1, 3]], [-30.0, 0.0, 0.0], atol=0.05)
    t.close()


def test_vehicle_drives_from_a_bank_through_the_river_onto_the_far_bank() -> None:
    s = _small(river={"depth_ref_m": 2.0, "depth_walk_var_m2": 0.0})  # a steady river level
    t = MujocoTruth(s, np.random.default_rng(0))
    geoms = set(t.arena.vehicles[0].geom_ids)
    draft = s.physics.vehicle_mass_kg / (1000.0 * 3.6 * 1.8)
    floating, touching = [], []
    for _ in range(70):
        t.step(np.array([[1.0, 0.0]]), np.array([True]), np.array([False]))
        p, q, v, th = t.vehicle_states()[0]
        z = t.data.xpos[t.arena.vehicles[0].body_id][2]
        depth = float(world.river_depth(s.terrain, p, q, t.depth_ref()))
        if depth > 1.2:  # deep water: the wheels hang 0.53 m under the surface, clear of the bed
            floating.append(abs(z - (t.depth_ref() - draft + 0.5)))
            con = t.data.contact
            touching.append(any({int(a), int(b)} & geoms and t.arena.terrain_geom in (a, b)
                                for a, b in zip(con.geom1, con.geom2, strict=True)))
        if p > 28.0:
            break
    assert len(floating) >= 5 and not any(touching)  # afloat: no contact with the river bed
    assert float(np.median(floating)) < 0.05  # at the draft m/(ρA) (bow waves aside), within 5 cm
    assert p > 28.0  # climbed out: the far bank is 0.8 m above the water there
    assert float(world.river_depth(s.terrain, p, q, t.depth_ref())) == 0.0
    assert t.water.fraction[0] == 0.0 and v > 1.0
    assert abs(th) < 0.5  # kept its heading across the current


def test_same_seed_gives_identical_trajectories() -> None:
    controls = [(1.0, 0.2)] * 4 + [(0.5, -0.3)] * 3
    a = MujocoTruth(_small(), np.random.default_rng(7))
    b = MujocoTruth(_small(), np.random.default_rng(7))
    ra, rb = _run(a, controls), _run(b, controls)
    np.testing.assert_array_equal(ra, rb)
    np.testing.assert_array_equal(a.target_states(), b.target_states())
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
    assert a.depth_ref() == b.depth_ref()


def test_reading_the_vehicle_states_between_periods_does_not_change_the_trajectory() -> None:
    # vehicle_states() after a period is reused by the next period's start; removing a victim
    # runs mj_forward in between (xpos catches up with qpos), so the reuse must end there.
    controls = [(1.0, 0.2)] * 3 + [(0.5, -0.3)] * 3
    read, blind = (MujocoTruth(_small(), np.random.default_rng(5)) for _ in range(2))
    for k, c in enumerate(controls):
        active = np.array([k < 2])  # the victim is removed at the start of the third period
        for t in (read, blind):
            t.step(np.array([c]), active, np.array([False]))
        read.vehicle_states()
    np.testing.assert_array_equal(read.data.qpos, blind.data.qpos)
    np.testing.assert_array_equal(read.data.qvel, blind.data.qvel)


def test_world_stream_draws_the_victim_turbulence_then_the_river_walk() -> None:
    s = _small()
    m = MujocoTruth(s, np.random.default_rng(3))
    replay = np.random.default_rng(3)
    turb = Turbulence(s.target_motion.accel_noise_m2ps3)
    u, d_ref = np.zeros((1, 2)), s.river.depth_ref_m
    for _ in range(4):
        m.step(np.zeros((1, 2)), np.array([True]), np.array([False]))
        u = turb.step(u, s.episode.step_s, replay)
        d_ref = world.depth_ref_walk(d_ref, s.river.depth_walk_var_m2, replay)
        assert m.depth_ref() == d_ref
        assert m.data.mocap_pos[m.arena.water_mocap, 2] == m.depth_ref()
    assert m.sim_time_s == pytest.approx(4.0)


def test_passive_victim_drifts_with_the_true_current() -> None:
    s = _small(river={"depth_ref_m": 2.0, "depth_walk_var_m2": 0.0},
               target_motion={"accel_noise_m2ps3": 0.0})  # no turbulence: the current alone
    t = MujocoTruth(s, np.random.default_rng(0))
    _run(t, [(0.0, 0.0)] * 8)  # the vehicle stays parked on the bank
    p, pd, q, qd = t.target_states()[0]
    w = world.current_velocity(s.terrain, s.river, p, q, t.depth_ref())
    assert qd == pytest.approx(float(w[1]), rel=0.05) and abs(pd) < 0.05
    assert abs(t.vehicle_states()[0, 0] + 30.0) < 0.5  # brakes held it on the slope


def test_sunk_victim_ducks_under_the_surface() -> None:
    t = MujocoTruth(_small(), np.random.default_rng(0))
    _run(t, [(0.0, 0.0)] * 3, sunk=True)
    h = t.arena.victims[0]
    top = t.data.xpos[h.body_id][2] + h.half_extents_m[2]
    assert top < t.depth_ref() - 0.2


def test_removed_victims_are_parked_and_keep_their_last_state() -> None:
    t = MujocoTruth(_small(), np.random.default_rng(0))
    _run(t, [(0.0, 0.0)])
    last = t.target_states().copy()
    _run(t, [(0.0, 0.0)] * 2, active=False)
    np.testing.assert_array_equal(t.target_states(), last)
    h = t.arena.victims[0]
    assert t.data.xpos[h.body_id][1] > 1e3 and abs(t.data.qvel[h.dof_adr + 2]) < 1e-3
    assert not t.water.enabled[1]


def test_line_of_sight_is_blocked_by_the_terrain_only() -> None:
    t = MujocoTruth(_small(), np.random.default_rng(0))
    assert t.line_of_sight(0, np.array([0])).tolist() == [True]  # across the open valley
    h = t.arena.victims[0]
    t.data.qpos[h.qpos_adr:h.qpos_adr + 3] = (30.0, 20.0, 1.0)  # buried in the east bank
    import mujoco

    mujoco.mj_forward(t.model, t.data)
    assert t.line_of_sight(0, np.array([0])).tolist() == [False]


def test_forced_divergence_is_a_physics_error() -> None:
    t = MujocoTruth(_small(), np.random.default_rng(0))
    wheel = t.arena.vehicles[0].wheel_bodies[0]
    t.data.xfrc_applied[wheel, :3] = 1e300  # absurd: MuJoCo 4.0 flags the acceleration, 4.1 the position
    with pytest.raises(PhysicsError, match=r"^MuJoCo warning BAD(QACC|QPOS|QVEL) \(index \d+\) "
                                           r"at t = 0\.100 s \(update 1 of 10"):
        t.step(np.zeros((1, 2)), np.array([True]), np.array([False]))


def test_bad_options_are_config_errors() -> None:
    with pytest.raises(ConfigError, match=r"^fidelity options: speed: unknown option; allowed: timestep_s, "
                                          r"control_substeps, victims_in_scene, terrain_collision, "
                                          r"diagnostics_every_step$"):
        MujocoTruth(_small(), np.random.default_rng(0), speed=3)
    with pytest.raises(ConfigError, match=r"fidelity options: timestep_s: expected a number in \(0, 0.02\]"):
        MujocoTruth(_small(), np.random.default_rng(0), timestep_s=0.5)
    with pytest.raises(ConfigError, match="fidelity options: control_substeps: timestep × substeps must divide"):
        MujocoTruth(_small(), np.random.default_rng(0), control_substeps=7)
    with pytest.raises(ConfigError, match=r"^fidelity options: gains\.kp: unknown option; allowed: speed_kp_per_s, "):
        MujocoTruth(_small(), np.random.default_rng(0), gains={"kp": 1.0})


def test_timestep_and_substep_options() -> None:
    t = MujocoTruth(_small(), np.random.default_rng(0), timestep_s=0.005, control_substeps=2)
    assert t.model.opt.timestep == 0.005 and t.control_substeps == 2
    seen: list[float] = []
    t.step(np.zeros((1, 2)), np.array([True]), np.array([False]), seen.append)
    assert len(seen) == 100 and seen[-1] == pytest.approx(1.0)


def test_in_water_a_constant_acceleration_command_tracks_the_kinematic_speed() -> None:
    s = _small(river={"depth_ref_m": 2.0, "depth_walk_var_m2": 0.0},
               vehicles=[{"p_m": 0.0, "q_m": 0.0, "heading_rad": 1.5707963}])  # afloat, heading upstream
    t = MujocoTruth(s, np.random.default_rng(0))
    _run(t, [(0.0, 0.0)] * 3)
    v0 = t.vehicle_states()[0, 2]  # speed through the water
    rows = _run(t, [(0.4, 0.0)] * 2)
    assert rows[-1, 2] == pytest.approx(min(v0 + 0.8, 2.5), rel=0.10)  # eq (21), within 10 %
    rows = _run(t, [(0.4, 0.0)] * 4)
    assert rows[-1, 2] == pytest.approx(s.vehicle.water.max_speed_mps, rel=0.05)  # held at the water cap


def test_without_victims_in_scene_the_physics_carries_vehicles_only() -> None:
    s = _small()
    t = MujocoTruth(s, np.random.default_rng(3), victims_in_scene=False)
    assert t.arena.victims == () and t.target_states().shape == (0, 4)
    k = KinematicTruth(s, np.random.default_rng(3))
    k_rng = np.random.default_rng(3)
    t.step(np.zeros((1, 2)), np.zeros(0, dtype=bool), np.zeros(0, dtype=bool))
    # Only the eq (4) walk is drawn (the caller draws its victims' noise).
    assert t.depth_ref() == world.depth_ref_walk(s.river.depth_ref_m, s.river.depth_walk_var_m2, k_rng)
    k.step(np.zeros((1, 2)), np.array([True]), np.array([False]))
    assert t.depth_ref() != k.depth_ref()
    assert t.line_of_sight_points(0, np.array([[5.0, 20.0, 2.0], [30.0, 20.0, 1.0]])).tolist() == [True, False]


def test_diagnostics_report_peaks_warnings_and_the_timestep() -> None:
    t = MujocoTruth(_small(), np.random.default_rng(0))
    _run(t, [(1.0, 0.0)] * 2)
    diag = t.diagnostics()
    assert set(diag) == {"peak_contact_force_N", "peak_contact_body", "peak_accel_mps2",
                         "peak_accel_no_collision_mps2", "peak_accel_window_mps2", "accel_window_s",
                         "vehicle_contacts", "peak_vehicle_contact_force_N", "terrain_strikes",
                         "peak_terrain_strike_force_N", "peak_terrain_strike_accel_mps2", "victim_strikes",
                         "peak_victim_strike_force_N", "peak_victim_strike_accel_mps2", "warnings", "timestep_s"}
    weight = t.scenario.physics.vehicle_mass_kg * 9.81
    assert 0.0 < diag["peak_contact_force_N"] < 3.0 * weight
    assert diag["peak_contact_body"].startswith("aav_0/") and diag["peak_accel_mps2"] > 0.0
    assert diag["warnings"] == {} and diag["timestep_s"] == t.scenario.physics.timestep_s


def test_observers_are_called_at_least_every_50_ms_whatever_the_control_update() -> None:
    t = MujocoTruth(_small(), np.random.default_rng(0), timestep_s=0.02)  # 100 ms updates: 5 × 20 ms
    seen: list[float] = []
    t.step(np.zeros((1, 2)), np.array([True]), np.array([False]), seen.append)
    assert seen[-1] == pytest.approx(1.0) and np.diff([0.0, *seen]).max() <= 0.05 + 1e-9


def test_a_closed_world_hands_its_model_and_data_to_the_next_episode_reset() -> None:
    s = _small()
    first = MujocoTruth(s, np.random.default_rng(3), timestep_s=0.004)
    a = _run(first, [(1.0, 0.3)] * 3)
    diag = first.diagnostics()
    model, data = first.model, first.data
    first.close()
    assert first.diagnostics() == diag  # kept at close
    second = MujocoTruth(s, np.random.default_rng(3))  # the default timestep, on the reused pair
    assert second.model is model and second.data is data
    assert second.model.opt.timestep == pytest.approx(s.physics.timestep_s)
    assert second.sim_time_s == 0.0 and data.time == 0.0 and not data.warning.number.any()
    second.close()
    third = MujocoTruth(s, np.random.default_rng(3), timestep_s=0.004)
    np.testing.assert_array_equal(_run(third, [(1.0, 0.3)] * 3), a)  # as from a fresh build
    assert third.diagnostics() == diag


def _after_every_physics_step(monkeypatch: pytest.MonkeyPatch, read: Callable[[Any], None]) -> None:
    """Call ``read(data)`` after every ``mj_step`` the truths created afterwards take (their
    ``mujoco`` module spied; the Python step loop, which the C loop equals: test_rawstep.py)."""
    import mujoco

    from aavsim.physics import mujoco_truth

    class Spy:
        def __getattr__(self, name: str) -> object:
            return getattr(mujoco, name)

        @staticmethod
        def mj_step(m: object, d: mujoco.MjData, nstep: int = 1) -> None:
            for _ in range(nstep):
                mujoco.mj_step(m, d)
                read(d)

    monkeypatch.setattr(mujoco_truth, "mujoco", Spy())
    monkeypatch.setattr(MujocoTruth, "raw_steps", False)


def test_diagnostics_peaks_are_the_maximum_over_every_physics_step(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[float] = []
    forces: list[float] = []

    def read(d: Any) -> None:
        seen.append(float(np.linalg.norm(d.qacc[lin])))
        # Elliptic cone: a contact's normal force is its first constraint row.
        forces.append(float(d.efc_force[d.contact.efc_address[:d.ncon]].max()) if d.ncon else 0.0)

    _after_every_physics_step(monkeypatch, read)
    t = MujocoTruth(_small(), np.random.default_rng(0), timestep_s=0.01)
    lin = t.arena.vehicles[0].dof_adr + np.arange(3)
    _run(t, [(1.0, 0.0)] * 4)
    assert len(seen) == 400
    diag = t.diagnostics()
    assert diag["peak_accel_mps2"] == pytest.approx(max(seen), rel=1e-12)
    assert max(forces) > 0.0 and diag["peak_contact_force_N"] == max(forces)
    t.close()


def test_a_collision_s_acceleration_is_kept_apart_from_the_vehicles_own(monkeypatch: pytest.MonkeyPatch) -> None:
    from aavsim.physics.contacts import SETTLE_S

    head_on = [{"p_m": -30.0, "q_m": 0.0, "heading_rad": np.pi / 2},
               {"p_m": -30.0, "q_m": 14.0, "heading_rad": -np.pi / 2}]
    own: list[float] = []  # |a| of each vehicle in each step it touches no other vehicle
    hit: list[float] = []  # ... in each step it does
    rebound: list[float] = []  # ... and in the steps of the update in which its rebound ends
    last = [-np.inf, -np.inf]  # each vehicle's last touch (s)
    update_s = 0.1

    def read(d: Any) -> None:
        touching = any(int(a) in fenders and int(b) in fenders for a, b in d.contact.geom[:d.ncon])
        # the rebound lasts until the end of the update (0.1 s) in which SETTLE_S has passed
        end = [(math.floor(round((t0 + SETTLE_S) / update_s, 6)) + 1) * update_s if t0 > -np.inf else -np.inf
               for t0 in last]
        for k, lin in enumerate(lins):
            a = float(np.linalg.norm(d.qacc[lin]))
            if touching:
                last[k] = float(d.time)
                hit.append(a)
            else:
                (rebound if d.time <= end[k] + 1e-9 else own).append(a)

    _after_every_physics_step(monkeypatch, read)
    t = MujocoTruth(_small(vehicles=head_on), np.random.default_rng(0), timestep_s=0.01)
    lins = [v.dof_adr + np.arange(3) for v in t.arena.vehicles]
    fenders = {v.fender_geom for v in t.arena.vehicles}
    for f in [0.6] * 4 + [-1.0] * 4:  # into each other, then stop
        t.step(np.array([(f, 0.0)] * 2), np.array([True]), np.array([False]))
    diag, events = t.diagnostics(), t.vehicle_contact_events()
    assert hit and len(events) == diag["vehicle_contacts"] >= 1
    assert diag["peak_accel_no_collision_mps2"] == pytest.approx(max(own), rel=1e-12)
    assert max(e.peak_accel_mps2 for e in events) == pytest.approx(max(hit), rel=1e-12)
    assert diag["peak_accel_mps2"] == pytest.approx(max(own + hit + rebound), rel=1e-12)
    # the rebound's steps (fenders apart, tyres and suspension returning the impulse) count for the
    # collision: here one of them is harder than any of the vehicles' own steps
    assert len(rebound) >= 50 and max(own) < max(rebound) < max(hit)
    t.close()


def test_a_floating_victim_rides_the_walking_river_level_and_stays_in_sight() -> None:
    # Eq (4)'s level walk (the paper's sigma 0.1 m per step) raises and lowers the water; the
    # water column moves with it, so a victim that is not sinking stays at its draft and in sight
    # (seen 96 % of these steps; 55 % when the surface moved through still water).
    s = _small(river={"depth_ref_m": 2.0, "depth_walk_var_m2": 0.01})
    seen, moved = [], []
    for seed in range(4):
        t = MujocoTruth(s, np.random.default_rng(seed))
        levels = []
        for _ in range(60):
            t.step(np.zeros((1, 2)), np.array([True]), np.array([False]))
            seen.append(bool(t.line_of_sight(0, np.array([0]))[0]))
            levels.append(t.depth_ref())
        t.close()
        moved.append(np.ptp(levels))
    assert min(moved) > 0.4  # the level did move, by metres
    assert np.mean(seen) >= 0.9


@pytest.mark.parametrize("name", ["I", "III", "meander"])
def test_compiled_updates_are_bit_identical_to_the_python_reference(name: str,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled per-update kernels (water, measurements, controller, added mass) and the
    plain-Python reference give the same physics bit for bit: random commands on land and
    afloat, sinking victims, victims removed, 40 periods (state, controls, brakes, armature,
    diagnostics); on the V and on a grid terrain (local surface, current along the channel,
    wheel planes)."""
    from aavsim.config import load_scenario

    scenario = load_scenario(name)
    runs = []
    for compiled in (False, True):
        monkeypatch.setattr(MujocoTruth, "compiled", compiled)
        truth = MujocoTruth(scenario, np.random.default_rng(5))
        rng = np.random.default_rng(9)
        n, m = len(scenario.vehicles), len(scenario.targets)
        rows = []
        for k in range(40):
            controls = np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-0.6, 0.6, n)])
            active = np.arange(m) >= k // 15
            truth.step(controls, active, rng.random(m) < 0.2)
            d, mdl = truth.data, truth.model
            rows.append(np.concatenate([d.qpos, d.qvel, d.ctrl, mdl.dof_frictionloss, mdl.dof_armature]))
        runs.append((np.array(rows), truth.diagnostics()))
        truth.close()
    assert np.array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]


@pytest.mark.parametrize("terrain", ["planes", "heightfield"])
def test_line_of_sight_from_every_vehicle_at_once_equals_one_vehicle_at_a_time(terrain: str) -> None:
    """``line_of_sight_all`` (what the sensors call) gives each vehicle's ``line_of_sight``:
    victims across the valley, one buried in a bank, one under the surface."""
    import mujoco

    from aavsim.config import load_scenario

    t = MujocoTruth(load_scenario("III"), np.random.default_rng(0), terrain_collision=terrain)
    v = t.arena.victims
    t.data.qpos[v[1].qpos_adr:v[1].qpos_adr + 3] = (30.0, 20.0, 1.0)  # buried in the east bank
    t.data.qpos[v[2].qpos_adr + 2] -= 1.0  # under water
    mujoco.mj_forward(t.model, t.data)
    ids = np.arange(3, dtype=np.int64)
    every = t.line_of_sight_all(ids)
    assert every.shape == (3, 3) and every[:, 0].all() and not every[:, 1:].any()
    assert np.array_equal(every, np.array([t.line_of_sight(i, ids) for i in range(3)]))
    assert t.line_of_sight_all(np.zeros(0, dtype=np.int64)).shape == (3, 0)


def test_controller_grip_is_the_scenario_tyre_friction_unless_given() -> None:
    wet = MujocoTruth(_small(), np.random.default_rng(0))
    assert (wet.controller.gains.traction_mu, wet.controller.gains.brake_mu) == (0.55, 0.55)
    dry = _small(physics={"tyre_ground_mu": 1.0})
    t = MujocoTruth(dry, np.random.default_rng(0), gains={"brake_mu": 0.3})
    assert (t.controller.gains.traction_mu, t.controller.gains.brake_mu) == (1.0, 0.3)
    m = dry.physics.vehicle_mass_kg  # brake torque per wheel μ_b m g r / 4 (r = 0.4 m)
    assert t.controller._brake_nm[0] == pytest.approx(0.3 * m * 9.81 * 0.4 / 4.0, rel=1e-3)


def test_compiled_and_python_reads_give_the_same_collision_events(monkeypatch: pytest.MonkeyPatch) -> None:
    # The compiled reads test for touching fenders before reading the pairs in Python
    # (aavsim.physics._kernels.fenders_touch); the Python reference reads them every near step.
    head_on = [{"p_m": -30.0, "q_m": 0.0, "heading_rad": np.pi / 2},
               {"p_m": -30.0, "q_m": 14.0, "heading_rad": -np.pi / 2}]
    runs = []
    for compiled in (False, True):
        monkeypatch.setattr(MujocoTruth, "compiled", compiled)
        t = MujocoTruth(_small(vehicles=head_on), np.random.default_rng(0), timestep_s=0.01)
        for _ in range(8):
            t.step(np.array([(0.6, 0.0)] * 2), np.array([True]), np.array([False]))
        runs.append((t.diagnostics(), t.vehicle_contact_events()))
        t.close()
    assert runs[0][1] and runs[0] == runs[1]


def test_the_compiled_update_average_acceleration_equals_the_python_reads_bit_for_bit() -> None:
    # a_W = |v(t) − v(t − W)| / W: the kernel multiplies; the Python reads did ``** 2``, which
    # differs from x·x in the last bit for ~0.07 % of values (1 of 180 sanity episodes read
    # 1 ulp apart).
    from aavsim.config import load_scenario
    from aavsim.physics import _kernels

    t = MujocoTruth(load_scenario("III"), np.random.default_rng(0))
    c, d = t._contacts, t.data
    rng = np.random.default_rng(3)
    lin = c._lin_flat
    for _ in range(20000):
        now, prev = rng.normal(0.0, 2.0, lin.size), rng.normal(0.0, 2.0, lin.size)
        d.qvel[lin] = now
        c._vel_prev, c.peak_window_accel_mps2 = prev.tolist(), 0.0
        c._sample_window()
        window = np.zeros(1)
        _kernels.update_reads(d.qvel, lin, prev.copy(), window, c.update_interval_s, d.xpos, c._bodies,
                              np.zeros((0, 2), dtype=np.int64), c._reach_m)
        assert c.peak_window_accel_mps2 == window[0]
    t.close()


@pytest.mark.parametrize("compiled", [True, False])
def test_a_driven_wheel_that_loses_its_contact_within_an_update_gets_no_drive_torque(
        monkeypatch: pytest.MonkeyPatch, compiled: bool) -> None:
    # Across the river and up the far bank the front wheels touch the bed on and off: the torque
    # set at an update while a wheel was loaded must not drive it in the air for the rest of the
    # update (it spun them up to 5-6 m/s at a vehicle speed of 2.4 m/s).
    monkeypatch.setattr(MujocoTruth, "compiled", compiled)
    applied: list[tuple[bool, float]] = []  # (the wheel touched nothing after the last step, its torque now)
    bare = [False, False]
    steps = [0]

    class Spy:
        def __getattr__(self, name: str) -> object:
            return getattr(mujoco, name)

        @staticmethod
        def mj_step(m: object, d: mujoco.MjData, nstep: int = 1) -> None:
            for _ in range(nstep):
                first = steps[0] % hold == 0  # the update has just written the torques
                for w in range(2):
                    applied.append((bare[w] and not first, float(d.ctrl[drive[w]])))
                mujoco.mj_step(m, d)
                steps[0] += 1
                geoms = set(d.contact.geom[:d.ncon].ravel().tolist())
                bare[:] = [g not in geoms for g in wheels]

    import mujoco

    from aavsim.physics import mujoco_truth

    monkeypatch.setattr(mujoco_truth, "mujoco", Spy())
    monkeypatch.setattr(MujocoTruth, "raw_steps", False)
    t = MujocoTruth(_small(vehicles=[{"p_m": -30.0, "q_m": 0.0, "heading_rad": 0.0}]), np.random.default_rng(0),
                    timestep_s=0.02)
    hold = t.control_substeps
    h = t.arena.vehicles[0]
    drive, wheels = list(h.drive_actuators), list(h.wheel_geoms[:2])
    for _ in range(40):
        t.step(np.array([(1.0, 0.0)]), np.array([True]), np.array([False]))
        if t.vehicle_states()[0, 0] > 28.0:
            break
    assert t.vehicle_states()[0, 0] > 28.0  # across and up the far bank
    lifted = [tau for bare_now, tau in applied if bare_now]
    assert lifted and max(map(abs, lifted)) == 0.0
    assert max(abs(tau) for _, tau in applied) > 100.0  # while loaded, the wheels drive
    t.close()


def test_the_compiled_drive_cut_equals_the_python_one() -> None:
    t = MujocoTruth(_small(), np.random.default_rng(0))
    h = t.arena.vehicles[0]
    drive = list(h.drive_actuators)
    for lift_m, expect in ((0.0, [300.0, -200.0]), (2.0, [0.0, 0.0])):
        out = []
        for compiled in (True, False):
            t._fast = compiled
            t.data.qpos[h.dof_adr + 2] += lift_m
            mujoco_forward(t)
            t.data.ctrl[drive] = [300.0, -200.0]
            t._cut_unloaded(t.data)
            out.append(t.data.ctrl[drive].tolist())
            t.data.qpos[h.dof_adr + 2] -= lift_m
        assert out == [expect, expect]
    t.close()


def mujoco_forward(t: MujocoTruth) -> None:
    import mujoco

    mujoco.mj_forward(t.model, t.data)


def test_the_compiled_brake_torque_equals_the_python_one_bit_for_bit() -> None:
    # While holding: the torque that decelerates at the command (≥ brake_decel_mps2) against the
    # known resistance, within the full capacity, which it takes once stopped.
    from aavsim.physics import _kernels

    t = MujocoTruth(_small(), np.random.default_rng(0))
    c = t.controller
    rng = np.random.default_rng(5)
    full = c._brake_nm[0]
    seen = set()
    for _ in range(2000):
        f = float(rng.uniform(-3.0, 0.0))
        c.set_command(np.array([[f, 0.0]]), np.array([[-30.0, 0.0, 0.0, 0.0]]), t.depth_ref())
        v = float(rng.choice([rng.normal(0.0, 0.003), rng.normal(0.0, 0.3)]))
        resist = float(rng.normal(0.0, 3000.0))
        py = c._brake(0, v, resist)
        assert py == _kernels._brake(c._period_a[0], t._kgains, t._kvconst[0], v, resist)
        seen.add("full" if py == full else "zero" if py == 0.0 else "partial")
    assert seen == {"full", "zero", "partial"}
    c.set_command(np.array([[-1.0, 0.0]]), np.array([[-30.0, 0.0, 0.0, 0.0]]), t.depth_ref())
    r = c.act.wheel_radius_m
    assert c._brake(0, 0.2, 0.0) == pytest.approx(c._mass_land[0] * 1.0 * r / 4.0)  # the command, flat
    assert c._brake(0, 0.001, 0.0) == full  # stopped: held with the full capacity
    t.close()


#: The unwrapped ``MujocoTruth._finish_update`` (:func:`_count_hand_backs` wraps it afresh each time).
_FINISH_UPDATE = MujocoTruth._finish_update


def _count_hand_backs(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """A one-item counter of the updates the compiled period loop hands back to Python
    (``MujocoTruth._finish_update``), counted from now on (a later call replaces the counter)."""
    handed = [0]

    def counted(self: MujocoTruth, *a: Any) -> None:
        handed[0] += 1
        _FINISH_UPDATE(self, *a)

    monkeypatch.setattr(MujocoTruth, "_finish_update", counted)
    return handed


def _period_run(scenario: Scenario, mode: str, monkeypatch: pytest.MonkeyPatch, periods: int, dt: float,
                observe: bool = False) -> tuple[np.ndarray, dict[str, Any], tuple[Any, ...], int]:
    """``periods`` periods of random commands (victims sinking, then removed) by the compiled
    period loop (``mode="fused"``), the compiled per-update path (``"update"``) or the Python
    reference (``"python"``): the state, controls, brakes, armature, water mocap and the water
    model's state after every period, the diagnostics, the contact events, and how many times the
    compiled period loop handed an update back to Python."""
    monkeypatch.setattr(MujocoTruth, "compiled", mode != "python")
    monkeypatch.setattr(MujocoTruth, "fused", mode == "fused")
    handed = _count_hand_backs(monkeypatch)
    t = MujocoTruth(scenario, np.random.default_rng(5), timestep_s=dt)
    assert t._fused == (mode == "fused")
    rng = np.random.default_rng(9)
    n, m = len(scenario.vehicles), len(scenario.targets)
    rows = []
    for k in range(periods):
        controls = np.column_stack([rng.uniform(-0.5, 1.5, n), rng.uniform(-0.6, 0.6, n)])
        t.step(controls, np.arange(m) >= k // 12, rng.random(m) < 0.2, (lambda s: None) if observe else None)
        d, w = t.data, t.water
        rows.append(np.concatenate([d.qpos, d.qvel, d.ctrl, t.model.dof_frictionloss, t.model.dof_armature,
                                    d.mocap_pos.ravel(), d.xfrc_applied.ravel(), w.centre_speed_mps,
                                    w.centre_current_mps.ravel(), w.body_level_m, w.fraction, w.added_scale,
                                    w.water_velocity_mps.ravel(), [w.level_rate_mps, w.level_accel_mps2]]))
    out = (np.array(rows), t.diagnostics(), t.vehicle_contact_events(), handed[0])
    t.close()
    return out


@pytest.mark.parametrize(("name", "dt"), [("III", 0.02), ("III", 0.004), ("I", 0.02), ("meander", 0.02)])
def test_the_compiled_period_loop_is_bit_identical_to_the_per_update_path_and_the_python_reference(
        name: str, dt: float, monkeypatch: pytest.MonkeyPatch) -> None:
    """One compiled call per period (water, controller, added mass, parked wrenches, steps and
    reads) against an update at a time, compiled and in plain Python: on the V and on a grid
    terrain (local surface, current along the channel, wheel planes), at 20 and 4 ms."""
    from aavsim.config import load_scenario

    s = load_scenario(name)
    fused, update, python = (_period_run(s, mode, monkeypatch, 30, dt) for mode in ("fused", "update", "python"))
    assert np.array_equal(fused[0], update[0]) and np.array_equal(fused[0], python[0])
    assert fused[1] == update[1] == python[1] and fused[1]["peak_contact_force_N"] > 0.0
    assert fused[2] == update[2] == python[2]
    assert update[3] == 0 and python[3] == 0


def test_the_period_loop_hands_a_collision_s_steps_to_python_and_reads_it_as_the_per_update_path(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # Head on at ≈ 3.5 m/s: the fenders touch, the loop stops in those steps and resumes after.
    head_on = [{"p_m": -30.0, "q_m": 0.0, "heading_rad": np.pi / 2},
               {"p_m": -30.0, "q_m": 14.0, "heading_rad": -np.pi / 2}]
    s = _small(vehicles=head_on)

    def run(mode: str) -> tuple[np.ndarray, dict[str, Any], tuple[Any, ...], int]:
        monkeypatch.setattr(MujocoTruth, "fused", mode == "fused")
        monkeypatch.setattr(MujocoTruth, "compiled", mode != "python")
        handed = _count_hand_backs(monkeypatch)
        t = MujocoTruth(s, np.random.default_rng(0), timestep_s=0.01)
        rows = []
        for _ in range(8):
            t.step(np.array([(0.6, 0.0)] * 2), np.array([True]), np.array([False]))
            rows.append(np.concatenate([t.data.qpos, t.data.qvel]))
        out = (np.array(rows), t.diagnostics(), t.vehicle_contact_events(), handed[0])
        t.close()
        return out

    fused, update, python = run("fused"), run("update"), run("python")
    assert fused[2] and fused[1]["vehicle_contacts"] >= 1 and fused[3] > 0
    assert np.array_equal(fused[0], update[0]) and np.array_equal(fused[0], python[0])
    assert fused[1] == update[1] == python[1] and fused[2] == update[2] == python[2]


def test_with_an_observer_callback_the_period_runs_an_update_at_a_time(monkeypatch: pytest.MonkeyPatch) -> None:
    # on_substep is called every CALLBACK_S: the compiled period loop is not used then, and the
    # physics is the same.
    from aavsim.config import load_scenario

    calls: list[str] = []
    fused = MujocoTruth._step_fused

    def counted(self: MujocoTruth, *a: Any) -> None:
        calls.append("fused")
        fused(self, *a)

    monkeypatch.setattr(MujocoTruth, "_step_fused", counted)
    s = load_scenario("III")
    observed = _period_run(s, "fused", monkeypatch, 4, 0.02, observe=True)
    assert not calls
    plain = _period_run(s, "fused", monkeypatch, 4, 0.02)
    assert len(calls) == 4
    assert np.array_equal(observed[0], plain[0]) and observed[1] == plain[1]


def test_a_divergence_inside_the_compiled_period_loop_is_a_physics_error_of_its_update() -> None:
    t = MujocoTruth(_small(), np.random.default_rng(0))
    assert t._fused
    t.step(np.array([(0.5, 0.0)]), np.array([True]), np.array([False]))
    t.data.qvel[0] = math.nan
    with pytest.raises(PhysicsError, match=r"at t = 1\.100 s \(update 1 of 10 in the period\)"):
        t.step(np.array([(0.5, 0.0)]), np.array([True]), np.array([False]))


def test_the_compiled_planar_state_equals_the_numpy_reference_bit_for_bit() -> None:
    # Vehicles on the banks, entering and afloat (the V: depth, current (0, −w), the speed
    # through the water), and a NaN state, which both keep.
    from aavsim.config import load_scenario

    t = MujocoTruth(load_scenario("III"), np.random.default_rng(2))
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(40):
        t.step(np.column_stack([rng.uniform(-0.5, 1.5, 3), rng.uniform(-0.6, 0.6, 3)]), np.ones(3, dtype=bool),
               np.zeros(3, dtype=bool))
        for level in (t._d_ref, t._d_ref + rng.normal(0.0, 2.0)):
            t._d_ref, t._planar_key = level, None
            fast = t._planar()
            t._fast, t._planar_key = False, None
            ref = t._planar()
            t._fast = True
            for a, b in zip(fast, ref, strict=True):
                assert a.dtype == b.dtype and a.shape == b.shape
                assert np.array_equal(a, b, equal_nan=a.dtype != bool)
            checked += int(ref[3].any()) + int((~ref[3]).any())
    assert checked > 40  # wet and dry vehicles both seen
    for level in (-0.0, 0.0):  # a chassis on the valley floor at a zero level: the ties of numpy's maximum
        t.data.xpos[t._veh_body[0], 0], t._d_ref = 0.0, level
        for fast_mode in (True, False):
            t._fast, t._planar_key = fast_mode, None
            got = t._planar()
            if fast_mode:
                fast = got
        t._fast = True
        assert all(np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b)) if a.dtype != bool
                   else np.array_equal(a, b) for a, b in zip(fast, got, strict=True))
    t.data.qvel[t._veh_lin[0, 0]] = math.nan
    t._planar_key = None
    fast = t._planar()
    t._fast, t._planar_key = False, None
    assert np.array_equal(fast[2], t._planar()[2], equal_nan=True) and math.isnan(fast[2][0])
    t.close()


def test_the_compiled_sight_split_on_the_planes_equals_the_reference_bit_for_bit() -> None:
    # Victims drifting, sinking (under the surface) and beyond the banks' planes (under the
    # terrain), any subset of them in any order.
    three = [{"p_m": -30.0, "q_m": q, "heading_rad": 0.0} for q in (0.0, 12.0, 24.0)]
    t = MujocoTruth(_small(vehicles=three, targets=[{"p_m": 5.0, "q_m": 20.0}, {"p_m": -10.0, "q_m": 0.0},
                                                    {"p_m": 12.0, "q_m": -20.0}]), np.random.default_rng(1))
    rng = np.random.default_rng(3)
    seen = np.zeros(3, dtype=bool)
    for k in range(30):
        t.step(np.array([(0.5, 0.2)] * 3), np.ones(3, dtype=bool), rng.random(3) < 0.5)
        saved = t.data.xpos.copy()
        if k % 3 == 1:  # one victim lifted out of the water, or pushed into a bank (for the reads only)
            t.data.xpos[t._vic_body[k % 3]] += rng.normal(0.0, [8.0, 1.0, 1.5])
        for ids in (np.arange(3), np.array([2, 0]), np.zeros(0, dtype=np.int64), np.array([1, 1])):
            fast = t.sight_split(ids)
            t._fast = False
            ref = t.sight_split(ids)
            t._fast = True
            assert all(a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
                       for a, b in zip(fast, ref, strict=True))
            if ids.size:
                seen |= [ref[1].all(), not ref[1].all(), not ref[0].all()]  # surfaced, under, hidden
        t.data.xpos[:] = saved
    assert seen.all()
    with pytest.raises(IndexError):
        t.sight_split(np.array([3]))
    t.close()

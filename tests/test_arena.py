"""The composed arena: heightfield = the kinematic world's terrain, vehicles resting on it,
victims at the water level, handles naming the right MuJoCo elements, masses from the config."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pytest

from aavsim.config import Scenario, TargetStart, VehicleStart, load_scenario, with_overrides
from aavsim.physics.arena import Arena, VehicleHandles, VictimHandles, build_arena, heightfield_grid
from aavsim.world import elevation

TERRAIN_ONLY = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)  # geom group 0 = the terrain alone


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_scenario("III")


@pytest.fixture(scope="module")
def arena(scenario: Scenario) -> Arena:
    return build_arena(scenario)


def _ground_z(arena: Arena, data: mujoco.MjData, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Terrain height under (p, q) by a vertical ray that only sees the terrain."""
    out = np.empty(len(p))
    gid = np.zeros(1, dtype=np.int32)
    for k, (x, y) in enumerate(zip(p, q, strict=True)):
        dist = mujoco.mj_ray(arena.model, data, np.array([x, y, 100.0]), np.array([0.0, 0.0, -1.0]),
                             TERRAIN_ONLY, 1, -1, gid)
        assert gid[0] == arena.terrain_geom
        out[k] = 100.0 - dist
    return out


def _samples(s: Scenario, n: int = 300) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1)
    (p0, p1), (q0, q1) = s.terrain.p_range_m, s.terrain.q_range_m
    m = 9.9  # the heightfield reaches 10 m beyond the map
    p = np.concatenate([rng.uniform(p0 - m, p1 + m, n), [p0, p1, 0.0, -0.3, 0.3, p0 - m, p1 + m]])
    q = np.concatenate([rng.uniform(q0 - m, q1 + m, n), [q0, q1, 0.0, 10.0, -10.0, q0 - m, q1 + m]])
    return p, q


def test_heightfield_matches_the_world_elevation(arena: Arena, scenario: Scenario) -> None:
    data = arena.initial_data()
    p, q = _samples(scenario)
    err = _ground_z(arena, data, p, q) - elevation(scenario.terrain, p)
    # Samples every 1 m with the kink on a sample: exact up to float32 storage.
    assert np.abs(err).max() < 1e-4


def test_heightfield_off_grid_kink_within_half_a_cell_slope(
        write_toml: Callable[[str], Path]) -> None:
    path = write_toml('[terrain]\nslope_west = 0.05\nslope_east = 0.2\n'
                      'p_range_m = [-90.3, 70.0]\nq_range_m = [-50.0, 40.0]\n'
                      '[physics]\nheightfield_cell_m = 1.7\n'
                      '[[vehicles]]\np_m = -60.0\nq_m = 0.0\n'
                      '[[targets]]\np_m = -5.0\nq_m = 10.0\n')
    s = load_scenario(path)
    arena = build_arena(s)
    grid = heightfield_grid(s)
    cell = float(np.diff(grid.p_m).max())
    assert cell == pytest.approx(1.7, rel=0.02)
    p, q = _samples(s)
    err = _ground_z(arena, arena.initial_data(), p, q) - elevation(s.terrain, p)
    tol = 0.5 * cell * max(s.terrain.slope_west, s.terrain.slope_east)
    assert np.abs(err).max() < tol
    # Away from the kink's cell the surface is exact.
    far = np.abs(p) > cell
    assert np.abs(err[far]).max() < 1e-4


def test_heightfield_uses_mujoco_normalised_data(arena: Arena, scenario: Scenario) -> None:
    grid = heightfield_grid(scenario)
    m = arena.model
    # 1 m samples over the 200 m × 550 m map and 10 m beyond each edge.
    assert (m.hfield_ncol[arena.hfield_id], m.hfield_nrow[arena.hfield_id]) == (221, 571)
    data = m.hfield_data[m.hfield_adr[arena.hfield_id]:][: grid.z_m.size]
    assert data.min() == pytest.approx(0.0) and data.max() == pytest.approx(1.0)
    assert tuple(m.hfield_size[arena.hfield_id]) == pytest.approx((110.0, 285.0, 11.0, 1.0))
    assert grid.p_m[10] == pytest.approx(-100.0) and grid.q_m[-11] == pytest.approx(150.0)


def test_timestep_comes_from_the_scenario(scenario: Scenario) -> None:
    s = with_overrides(scenario, {"physics.timestep_s": 0.002})
    assert build_arena(s).model.opt.timestep == pytest.approx(0.002)


def test_handles_point_at_the_named_elements(arena: Arena) -> None:
    m = arena.model
    assert len(arena.vehicles) == 3 and len(arena.victims) == 3
    for i, v in enumerate(arena.vehicles):
        ns = f"aav_{i}/"
        assert m.body(v.body_id).name == ns + "chassis"
        assert [m.actuator(a).name for a in v.steer_actuators] == [ns + "front_left_steer",
                                                                    ns + "front_right_steer"]
        assert [m.actuator(a).name for a in v.drive_actuators] == [ns + "front_left_drive",
                                                                    ns + "front_right_drive"]
        assert [m.actuator(a).name for a in v.thrust_actuators] == [ns + "front_left_jet",
                                                                     ns + "front_right_jet"]
        assert [m.joint(j).name for j in v.wheel_joints] == [
            ns + w + "_spin" for w in ("front_left", "front_right", "rear_left", "rear_right")]
        assert [m.joint(j).name for j in v.steer_joints] == [ns + "front_left_steer",
                                                              ns + "front_right_steer"]
        assert [m.geom(g).name for g in v.wheel_geoms] == [
            ns + w + "_wheel" for w in ("front_left", "front_right", "rear_left", "rear_right")]
        assert [m.site(g).name for g in v.jet_sites] == [ns + "front_left_jet", ns + "front_right_jet"]
        assert m.site(v.sensor_site).name == ns + "sensor"
        assert m.camera(v.chase_camera).name == ns + "chase"
        assert m.jnt_type[m.body_jntadr[m.body_parentid[v.body_id]]] == mujoco.mjtJoint.mjJNT_FREE
        assert m.jnt_qposadr[m.body_jntadr[m.body_parentid[v.body_id]]] == v.qpos_adr
        assert v.hull_half_extents_m == (1.8, 0.9, 0.5) and v.hull_center_m == (0.0, 0.0, 0.0)
        assert v.wheel_radius_m == pytest.approx(0.4)
        assert m.geom(f"{ns}hull").id in v.geom_ids
    for j, t in enumerate(arena.victims):
        assert m.body(t.body_id).name == f"victim_{j}/victim"
        assert t.half_extents_m == pytest.approx((0.85, 0.225, 0.05))
    assert m.geom(arena.terrain_geom).name == "terrain"
    assert m.geom_type[arena.terrain_geom] == mujoco.mjtGeom.mjGEOM_HFIELD
    assert m.camera(arena.top_camera).name == "top"
    assert m.body(m.body_mocapid.tolist().index(arena.water_mocap)).name == "water"


def test_free_joints_hold_the_chassis_pose(arena: Arena) -> None:
    data = arena.initial_data()
    handles: list[VehicleHandles | VictimHandles] = [*arena.vehicles, *arena.victims]
    for h in handles:
        assert data.qpos[h.qpos_adr:h.qpos_adr + 3] == pytest.approx(data.xpos[h.body_id])
        q = data.qpos[h.qpos_adr + 3:h.qpos_adr + 7]
        assert abs(float(q @ data.xquat[h.body_id])) == pytest.approx(1.0)


def test_vehicles_start_at_their_poses_on_the_terrain(arena: Arena, scenario: Scenario) -> None:
    data = arena.initial_data()
    for v, start in zip(arena.vehicles, scenario.vehicles, strict=True):
        x = data.xpos[v.body_id]
        assert x[:2] == pytest.approx((start.p_m, start.q_m))
        fwd = data.xmat[v.body_id].reshape(3, 3)[:, 0]
        heading = math.atan2(fwd[1], fwd[0])
        assert math.cos(heading - start.heading_rad) == pytest.approx(1.0, abs=1e-9)
        # Pitched onto the 0.1 slope: the forward axis dips by atan(0.1) (both face downhill).
        assert fwd[2] == pytest.approx(-math.sin(math.atan(0.1)), abs=1e-6)


def _settle(arena: Arena, seconds: float, brakes: float) -> mujoco.MjData:
    data = arena.initial_data()
    for v in arena.vehicles:  # brakes: dry friction on the spin joints (what the controller sets)
        dofs = [arena.model.jnt_dofadr[j] for j in v.wheel_joints]
        arena.model.dof_frictionloss[dofs] = brakes * 0.8 * v.mass_kg * 9.81 * v.wheel_radius_m / 4
    for vic in arena.victims:  # no water forces here: keep the victims out of the way
        data.qpos[vic.qpos_adr + 2] += 200.0
    for _ in range(round(seconds / arena.model.opt.timestep)):
        mujoco.mj_step(arena.model, data)
    arena.model.dof_frictionloss[:] = 0.0  # the fixture's model is shared by the tests
    return data


def test_vehicles_rest_still_and_upright_on_the_wheels_with_brakes(arena: Arena) -> None:
    data = _settle(arena, 2.0, brakes=1.0)
    m = arena.model
    touching = {(int(c.geom[0]), int(c.geom[1])) for c in data.contact[: data.ncon]}
    for v in arena.vehicles:
        speed = np.linalg.norm(data.qvel[v.dof_adr:v.dof_adr + 3])
        assert speed < 0.02  # m/s: the brakes hold it on the 10 % bank
        up = data.xmat[v.body_id].reshape(3, 3)[:, 2]
        assert up[2] > math.cos(math.atan(0.1)) - 1e-3  # upright, tilted only by the slope
        hull = next(g for g in v.geom_ids if m.geom(g).name.endswith("/hull"))
        wheels = [m.body(b).id for b in v.wheel_bodies]
        wheel_geoms = {g for g in v.geom_ids if m.geom_bodyid[g] in wheels and m.geom_contype[g]}
        assert all(any((t, g) in touching or (g, t) in touching for t in arena.terrain_collision_geoms)
                   for g in wheel_geoms)
        assert not any(hull in pair for pair in touching)
    assert not data.warning.number.any()


def test_vehicle_drives_down_the_bank_without_scraping_the_hull(arena: Arena) -> None:
    data = arena.initial_data()
    m = arena.model
    v = arena.vehicles[0]
    data.ctrl[list(v.drive_actuators)] = 200.0  # N·m per front wheel
    hull = m.geom("aav_0/hull").id
    for _ in range(round(3.0 / m.opt.timestep)):
        mujoco.mj_step(m, data)
        assert not any(hull in (int(c.geom[0]), int(c.geom[1])) for c in data.contact[: data.ncon])
    assert data.xpos[v.body_id][0] > -60.0 + 4.0  # it went east, downhill


def test_vehicle_mass_equals_the_config_and_inertia_scales(arena: Arena, scenario: Scenario) -> None:
    m = arena.model
    for v in arena.vehicles:
        assert v.mass_kg == pytest.approx(scenario.physics.vehicle_mass_kg)
        assert m.body_subtreemass[m.body_parentid[v.body_id]] == pytest.approx(v.mass_kg)
    heavy = build_arena(with_overrides(scenario, {"physics.vehicle_mass_kg": 2000.0,
                                                   "physics.victim_mass_kg": 90.0}))
    hv = heavy.vehicles[0]
    assert hv.mass_kg == pytest.approx(2000.0)
    ratio = heavy.model.body_inertia[hv.body_id] / m.body_inertia[arena.vehicles[0].body_id]
    assert ratio == pytest.approx(np.full(3, 2000.0 / 1500.0))
    assert heavy.victims[0].mass_kg == pytest.approx(90.0)


def test_victims_float_at_the_water_level(arena: Arena, scenario: Scenario) -> None:
    data = arena.initial_data()
    d_ref = scenario.river.depth_ref_m
    for vic, start in zip(arena.victims, scenario.targets, strict=True):
        assert vic.mass_kg == pytest.approx(scenario.physics.victim_mass_kg)
        hx, hy, hz = vic.half_extents_m
        draft = vic.mass_kg / (scenario.physics.water_density_kgpm3 * 4 * hx * hy)
        assert data.xpos[vic.body_id] == pytest.approx((start.p_m, start.q_m, d_ref - draft + hz))
        # Long axis along the river (+q).
        assert data.xmat[vic.body_id].reshape(3, 3)[:, 0] == pytest.approx((0.0, 1.0, 0.0), abs=1e-9)


def test_victim_in_shallow_water_starts_on_the_ground_not_in_it(scenario: Scenario) -> None:
    s = dataclasses.replace(scenario, targets=(TargetStart(-49.9, 0.0),),
                            vehicles=(VehicleStart(-60.0, 0.0, 0.0),))
    arena = build_arena(s)
    z = arena.initial_data().xpos[arena.victims[0].body_id][2]
    top_of_ground = float(elevation(s.terrain, np.array([-49.9 - 0.225]))[0])
    assert z - arena.victims[0].half_extents_m[2] > top_of_ground


def test_water_plane_follows_its_mocap_body(arena: Arena, scenario: Scenario) -> None:
    data = arena.initial_data()
    plane = arena.model.geom("water_surface").id
    assert data.geom_xpos[plane][2] == pytest.approx(scenario.river.depth_ref_m)
    assert not (arena.model.geom_contype[plane] or arena.model.geom_conaffinity[plane])
    data.mocap_pos[arena.water_mocap, 2] = 5.7
    mujoco.mj_forward(arena.model, data)
    assert data.geom_xpos[plane][2] == pytest.approx(5.7)


def test_victims_do_not_collide_with_each_other_but_do_with_terrain_and_hulls(arena: Arena) -> None:
    m = arena.model

    def collide(a: int, b: int) -> bool:
        return bool(m.geom_contype[a] & m.geom_conaffinity[b] or m.geom_contype[b] & m.geom_conaffinity[a])

    v0, v1 = (m.geom(f"victim_{j}/body").id for j in (0, 1))
    assert not collide(v0, v1)
    assert all(collide(v0, g) for g in arena.terrain_collision_geoms)
    assert collide(v0, m.geom("aav_0/hull").id)
    assert not collide(v0, m.geom("aav_0/front_left_wheel").id)
    assert collide(m.geom("aav_0/hull").id, m.geom("aav_1/hull").id)


def test_chase_camera_looks_at_its_vehicle_with_a_level_horizon(arena: Arena) -> None:
    data = arena.initial_data()
    for v in arena.vehicles:
        pos = data.cam_xpos[v.chase_camera]
        rot = data.cam_xmat[v.chase_camera].reshape(3, 3)
        to_car = data.xpos[v.body_id] - pos
        assert -rot[:, 2] == pytest.approx(to_car / np.linalg.norm(to_car), abs=1e-6)
        assert abs(rot[2, 0]) < 1e-9  # camera x axis horizontal
        behind = data.xmat[v.body_id].reshape(3, 3)[:, 0] @ (pos - data.xpos[v.body_id])
        assert behind < -5.0 and pos[2] > data.xpos[v.body_id][2] + 3.0


def test_each_build_returns_its_own_model(scenario: Scenario) -> None:
    first = build_arena(scenario)
    first.model.opt.timestep = 0.001
    first.model.hfield_data[:] = 0.0
    second = build_arena(scenario)
    assert second.model.opt.timestep == pytest.approx(scenario.physics.timestep_s)
    assert second.model.hfield_data.max() == pytest.approx(1.0)


def test_steering_range_is_the_scenario_land_limit(arena: Arena, scenario: Scenario) -> None:
    m = arena.model
    for v in arena.vehicles:
        for a, j in zip(v.steer_actuators, v.steer_joints, strict=True):
            assert tuple(m.actuator_ctrlrange[a]) == pytest.approx((-0.6, 0.6))
            assert tuple(m.jnt_range[j]) == pytest.approx((-0.6, 0.6))
    wide = build_arena(with_overrides(scenario, {"vehicle.land.max_steer_rad": 0.7}))
    v = wide.vehicles[0]
    assert tuple(wide.model.actuator_ctrlrange[v.steer_actuators[0]]) == pytest.approx((-0.7, 0.7))
    assert tuple(wide.model.jnt_range[v.steer_joints[1]]) == pytest.approx((-0.7, 0.7))


def test_wheels_follow_the_scenario_wheelbase_and_track(scenario: Scenario) -> None:
    s = with_overrides(scenario, {"vehicle.wheelbase_m": 2.6, "vehicle.track_m": 1.6})
    arena = build_arena(s)
    data = arena.initial_data()
    v = arena.vehicles[0]
    rot = data.xmat[v.body_id].reshape(3, 3)
    fl, fr, rl, _ = ((data.xpos[b] - data.xpos[v.body_id]) @ rot for b in v.wheel_bodies)
    assert fl[0] - rl[0] == pytest.approx(2.6)
    assert fl[1] - fr[1] == pytest.approx(1.6)
    assert not _settle(arena, 0.5, brakes=1.0).warning.number.any()


@pytest.mark.parametrize("mu", [None, 1.0])
def test_wheels_grip_the_terrain_with_the_scenario_tyre_friction(scenario: Scenario, mu: float | None) -> None:
    s = scenario if mu is None else with_overrides(scenario, {"physics.tyre_ground_mu": mu})
    want = 0.55 if mu is None else mu  # wet earth by default
    m = build_arena(s).model
    wheel = {m.geom(f"aav_0/{w}_wheel").id for w in ("front_left", "rear_right")}
    pairs = [k for k in range(m.npair) if {int(m.pair_geom1[k]), int(m.pair_geom2[k])} & wheel]
    assert len(pairs) == 4  # each wheel against the two valley planes
    assert all(m.pair_friction[k, :2].tolist() == [want, want] for k in pairs)
    terrain = [m.geom(n).id for n in ("terrain_west", "terrain_east")]
    assert m.geom_friction[terrain, 0].tolist() == [want, want]

"""The MuJoCo world on a grid terrain: heightfield, wheel planes, starts, water, mast and line of sight.

A grid terrain (``scenario.terrain.grid``: a procedural valley, a raster, the V with a river
centreline) is drawn and collided as a heightfield sampled at the grid's own nodes; each wheel
rolls on the plane tangent to the grid's surface under it; the water forces see the local
surface (d_ref above the nearest channel station's bed where the water reaches) and the current
along the channel; the sensor sits on its mast; ``mj_ray`` against the heightfield agrees with
the grid's own line-of-sight march.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pytest

from aavsim import terrain, world
from aavsim.config import Scenario, load_scenario, with_overrides
from aavsim.errors import ConfigError
from aavsim.physics import MujocoTruth, _kernels
from aavsim.physics.arena import Arena, build_arena, heightfield_grid, water_heightfield
from aavsim.physics.contacts import ContactMonitor
from aavsim.physics.water import NO_WATER_M, FloatingBody, WaterForces
from aavsim.sim.episode import run_episode

TERRAIN_ONLY = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)  # geom group 0 = the terrain alone

#: A floodplain-like valley: a shallow channel, a 120 m floodplain each side a few decimetres
#: under water (d_ref 0.3 m above the channel's depth, the floodplain rising 0.004 m/m).
FLOODPLAIN_TOML = """name = "floodplain_test"
[terrain]
kind = "procedural"
p_range_m = [-200.0, 200.0]
q_range_m = [-300.0, 150.0]
[terrain.procedural]
seed = 3
wavelength_m = 400.0
max_deflection_rad = 0.5
channel_depth_m = 2.5
floodplain_width_m = 120.0
floodplain_cross_slope = 0.004
bluff_height_m = 3.0
roughness_amplitude_m = 0.1
[river]
depth_ref_m = 2.8
[[vehicles]]
p_m = -20.0
q_m = 60.0
heading_rad = 0.0
[[vehicles]]
p_m = 110.0
q_m = -40.0
heading_rad = 3.1416
[[targets]]
p_m = 50.0
q_m = 40.0
[[targets]]
p_m = 45.0
q_m = -60.0
"""


@pytest.fixture(scope="module")
def meander() -> Scenario:
    return load_scenario("meander")


@pytest.fixture(scope="module")
def arena(meander: Scenario) -> Arena:
    return build_arena(meander)


def _grid(s: Scenario) -> terrain.TerrainGrid:
    assert s.terrain.grid is not None
    return s.terrain.grid


def _level(s: Scenario, p: np.ndarray, q: np.ndarray, d_ref: float) -> np.ndarray:
    """The water surface (the ground where dry) over (p, q) (m)."""
    return world.elevation(s.terrain, p, q) + world.river_depth(s.terrain, p, q, d_ref)


# --- heightfield, terrain collision ---------------------------------------------------------------


def test_heightfield_is_the_grid_at_its_nodes_continued_flat_beyond(meander: Scenario, arena: Arena) -> None:
    g, hf = _grid(meander), heightfield_grid(meander)
    extra = (hf.z_m.shape[1] - g.shape[1]) // 2
    assert extra == 10 and hf.z_m.shape == (g.shape[0] + 2 * extra, g.shape[1] + 2 * extra)
    assert np.array_equal(hf.z_m[extra:-extra, extra:-extra], g.z)  # 2-D: it varies with q
    assert np.array_equal(hf.z_m[:extra, extra], np.full(extra, g.z[0, 0]))  # the margin: edge values
    assert np.ptp(g.z[:, 150]) > 5.0
    data = arena.initial_data()
    rng = np.random.default_rng(2)
    j, i = rng.integers(0, g.shape[0], 200), rng.integers(0, g.shape[1], 200)
    gid = np.zeros(1, dtype=np.int32)
    for jj, ii in zip(j, i, strict=True):
        x = np.array([g.p_nodes[ii], g.q_nodes[jj], 100.0])
        dist = mujoco.mj_ray(arena.model, data, x, np.array([0.0, 0.0, -1.0]), TERRAIN_ONLY, 1, -1, gid)
        assert gid[0] == arena.terrain_geom
        assert 100.0 - dist == pytest.approx(g.z[jj, ii], abs=1e-4)  # float32 storage


def test_a_grid_terrain_collides_with_wheel_planes_and_refuses_the_vs_planes(meander: Scenario) -> None:
    t = MujocoTruth(meander, np.random.default_rng(0))
    assert t.options.terrain_collision == "wheel_planes" and t.arena.wheel_planes is not None
    m = t.model
    geoms = {m.geom(g).name for g in t.arena.terrain_collision_geoms}
    assert "terrain" in geoms and "terrain_west" not in geoms and "ground_1_rear_left" in geoms
    t.close()
    with pytest.raises(ConfigError, match=r"^fidelity options: terrain_collision: expected \"wheel_planes\""):
        MujocoTruth(meander, np.random.default_rng(0), terrain_collision="planes")
    with pytest.raises(ConfigError, match=r"terrain_collision: expected \"planes\" or \"heightfield\""):
        build_arena(load_scenario("I"), terrain_collision="wheel_planes")
    assert MujocoTruth(load_scenario("I"), np.random.default_rng(0)).options.terrain_collision == "planes"


def _triangle(g: terrain.TerrainGrid, p: float, q: float) -> tuple[float, np.ndarray]:
    """The height of MuJoCo's heightfield triangle over (p, q) (cell (i, j) split along its
    diagonal from node (i, j) to node (i + 1, j + 1)) and the unit normal of the grid's bilinear
    surface there."""
    x, y = (p - g.p0_m) / g.cell_m, (q - g.q0_m) / g.cell_m
    i, j = int(np.floor(x)), int(np.floor(y))
    fx, fy = x - i, y - j
    z00, z10, z01, z11 = g.z[j, i], g.z[j, i + 1], g.z[j + 1, i], g.z[j + 1, i + 1]
    dx, dy = (z10 - z00, z11 - z10) if fx >= fy else (z11 - z01, z01 - z00)
    gx = ((1 - fy) * (z10 - z00) + fy * (z11 - z01)) / g.cell_m
    gy = ((1 - fx) * (z01 - z00) + fx * (z11 - z10)) / g.cell_m
    n = np.array([-gx, -gy, 1.0])
    return float(z00 + fx * dx + fy * dy), n / np.linalg.norm(n)


def test_the_triangles_are_mujocos(meander: Scenario, arena: Arena) -> None:
    g, data, gid = _grid(meander), arena.initial_data(), np.zeros(1, dtype=np.int32)
    rng = np.random.default_rng(4)
    worst = 0.0
    for p, q in zip(rng.uniform(-149.0, 149.0, 2000), rng.uniform(-449.0, 149.0, 2000), strict=True):
        dist = mujoco.mj_ray(arena.model, data, np.array([p, q, 100.0]), np.array([0.0, 0.0, -1.0]),
                             TERRAIN_ONLY, 1, -1, gid)
        worst = max(worst, abs(100.0 - dist - _triangle(g, p, q)[0]))
    assert worst < 1e-5  # float32 storage; the bilinear surface differs by up to cm


def test_each_wheel_plane_touches_the_heightfield_under_its_wheel(meander: Scenario, arena: Arena) -> None:
    g, data = _grid(meander), arena.initial_data()
    planes = arena.wheel_planes
    assert planes is not None
    for v, row in zip(arena.vehicles, planes.rows, strict=True):
        gaps = []
        for body, mocap in zip(v.wheel_bodies, row[1:], strict=True):
            p, q, z = data.mocap_pos[mocap]
            height, n = _triangle(g, p, q)
            assert z == pytest.approx(height, abs=1e-9)  # on the heightfield
            mat = np.zeros(9)
            mujoco.mju_quat2Mat(mat, data.mocap_quat[mocap])
            np.testing.assert_allclose(mat.reshape(3, 3)[:, 2], n, atol=1e-9)
            # The plane is under the wheel at its tangent point, the wheel on it or above it.
            c = data.xpos[body]
            gaps.append((c - data.mocap_pos[mocap]) @ n - planes.radius_m)
            assert np.hypot(*(c[:2] - planes.radius_m * n[:2] - (p, q))) < 0.02
        # A rigid chassis on a twisted patch of ground stands on three wheels, the fourth up to
        # ~0.1 m above its plane; none is more than the tyres' static sinkage (mm) into it.
        assert min(gaps) > -0.003 and sorted(gaps)[2] < 0.003, gaps


# --- starts ---------------------------------------------------------------------------------------


def test_vehicles_start_at_rest_on_their_wheels_and_victims_at_the_local_surface(meander: Scenario) -> None:
    t = MujocoTruth(meander, np.random.default_rng(0))
    d = t.data
    for v, start in zip(t.arena.vehicles, meander.vehicles, strict=True):  # settled on three wheels
        assert np.hypot(*(d.xpos[v.body_id][:2] - (start.p_m, start.q_m))) < 0.05
        assert sum(int(c.geom2 in v.wheel_geoms or c.geom1 in v.wheel_geoms) for c in d.contact) >= 3
    hz = t.arena.victims[0].half_extents_m[2]
    draft = t.water.float_volume_m3[t._nv] / (4.0 * np.prod(t.arena.victims[0].half_extents_m[:2]))
    pos = d.xpos[t._vic_body]
    level = _level(meander, pos[:, 0], pos[:, 1], meander.river.depth_ref_m)
    np.testing.assert_allclose(pos[:, 2], level - draft + hz, atol=1e-9)
    assert np.all(np.abs(level - meander.river.depth_ref_m) > 1.0)  # not the V's plane z = d_ref
    n, m = meander.n_vehicles, meander.n_targets
    t.step(np.zeros((n, 2)), np.ones(m, dtype=bool), np.zeros(m, dtype=bool))
    diag = t.diagnostics()  # at rest: the first period is not a fall onto the tyres
    assert diag["peak_accel_mps2"] < 0.1 * 9.81 and not diag["warnings"]
    t.close()


# --- water ------------------------------------------------------------------------------------------


def _box_world(s: Scenario) -> tuple[mujoco.MjModel, mujoco.MjData, WaterForces]:
    """A free 3.6 × 1.8 × 1.0 m box (1500 kg) and its water forces on ``s``'s river."""
    m = mujoco.MjModel.from_xml_string("""<mujoco><worldbody><body name="b"><freejoint/>
        <geom type="box" size="1.8 0.9 0.5" mass="1500"/></body></worldbody></mujoco>""")
    w = WaterForces([FloatingBody(1, 0, (1.8, 0.9, 0.5), mass_kg=1500.0)], s.terrain, s.river)
    return m, mujoco.MjData(m), w


def _place(m: mujoco.MjModel, d: mujoco.MjData, pos: np.ndarray, yaw: float, vel: np.ndarray) -> None:
    d.qpos[:3], d.qpos[3:7] = pos, (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
    d.qvel[:] = vel
    mujoco.mj_forward(m, d)


def test_hulls_float_in_the_local_surface_and_feel_the_channels_current(meander: Scenario) -> None:
    g, d_ref = _grid(meander), meander.river.depth_ref_m
    m, d, w = _box_world(meander)
    inside = np.abs(g.centreline_m[:, 1] + 150.0) < 250.0
    k = int(np.argmin(np.where(inside, np.abs(g.tangent(*g.centreline_m.T)[:, 1]), 2.0)))
    p, q = g.centreline_m[k]  # where the channel runs most across the valley
    assert abs(g.tangent(p, q)[1]) < 0.7  # not along −q: not the V's current
    level = float(_level(meander, np.array([p]), np.array([q]), d_ref)[0])
    tp, tq = g.tangent(p, q)
    _place(m, d, np.array([p, q, level + 0.1]), float(np.arctan2(tq, tp)), np.zeros(6))  # along the flow
    w.apply(d, d_ref)
    assert w.body_level_m[0] == pytest.approx(level, abs=1e-12) and abs(level - d_ref) > 2.0
    np.testing.assert_allclose(w.centre_current_mps[0], world.current_velocity(meander.terrain, meander.river,
                                                                               p, q, d_ref), atol=1e-12)
    # Level, at rest: buoyancy of the 0.4 m under the local surface, the current's drag sideways.
    assert d.xfrc_applied[1, 2] == pytest.approx(1000.0 * 9.81 * 3.6 * 1.8 * 0.4, rel=1e-9)
    drag = d.xfrc_applied[1, :2]
    np.testing.assert_allclose(drag / np.hypot(*drag), (tp, tq), atol=1e-3)  # downstream (3 stations)
    # Over dry ground, far from the channel: no water at all.
    p, q = -140.0, 100.0
    assert float(g.depth(p, q, d_ref)) == 0.0
    _place(m, d, np.array([p, q, float(g.elevation(p, q)) + 0.3]), 0.0, np.zeros(6))
    w.apply(d, d_ref)
    assert w.body_level_m[0] == NO_WATER_M and not d.xfrc_applied[1].any()


def test_grid_water_forces_compiled_are_the_scalar_reference_bit_for_bit(meander: Scenario) -> None:
    g, d_ref = _grid(meander), meander.river.depth_ref_m
    m, d, w = _box_world(meander)
    rng = np.random.default_rng(5)
    shore = np.flatnonzero(np.abs(g.depth(g.centreline_m[:, 0] + 14.0, g.centreline_m[:, 1], d_ref)) < 1.0)
    for trial in range(60):  # hulls straddling the bank: some stations wet, some dry
        k = int(rng.choice(shore)) if shore.size and trial % 2 else int(rng.integers(0, len(g.centreline_m)))
        p, q = g.centreline_m[k] + (rng.uniform(8.0, 18.0), rng.uniform(-3.0, 3.0))
        z = float(_level(meander, np.array([p]), np.array([q]), d_ref)[0]) + rng.uniform(-0.3, 0.5)
        _place(m, d, np.array([p, q, z]), rng.uniform(-np.pi, np.pi), rng.normal(0.0, 1.0, 6))
        w.level_rate_mps, w.level_accel_mps2 = (0.0, 0.0) if trial % 3 else tuple(rng.normal(0.0, 0.2, 2))
        ref = w.compute_scalar(d.xpos, d.xmat, d.xipos, d.qvel, d_ref, 0.05)
        level, current, frac = w.body_level_m.copy(), w.centre_current_mps.copy(), w.fraction.copy()
        got = w.compute(d.xpos, d.xmat, d.xipos, d.qvel, d_ref, 0.05)
        assert np.array_equal(got, ref) and np.array_equal(w.body_level_m, level)
        assert np.array_equal(w.centre_current_mps, current) and np.array_equal(w.fraction, frac)


def test_a_floating_victim_drifts_down_the_channel_at_the_local_current(meander: Scenario) -> None:
    s = with_overrides(meander, {"target_motion.accel_noise_m2ps3": 0.0, "river.depth_walk_var_m2": 0.0})
    t = MujocoTruth(s, np.random.default_rng(0))
    n, m = s.n_vehicles, s.n_targets
    for _ in range(20):
        t.step(np.zeros((n, 2)), np.ones(m, dtype=bool), np.zeros(m, dtype=bool))
    x = t.target_states()
    cur = world.current_velocity(s.terrain, s.river, x[:, 0], x[:, 2], t.depth_ref())
    vel = x[:, [1, 3]]
    speed, w = np.hypot(*vel.T), np.hypot(*cur.T)
    # Along the bending channel (lagging its turn by ~3 s of the body's inertia), at its speed.
    assert np.all(np.einsum("ij,ij->i", vel, cur) > np.cos(np.radians(8.0)) * speed * w)
    np.testing.assert_allclose(speed, w, rtol=0.06)
    assert np.any(np.abs(vel[:, 0]) > 0.5)  # across the valley: not the V's (0, −w)
    t.close()


def test_the_visual_water_stands_above_the_ground_exactly_where_the_river_is(meander: Scenario,
                                                                               arena: Arena) -> None:
    g, d_ref = _grid(meander), meander.river.depth_ref_m
    surface = water_heightfield(meander)
    assert surface is not None and water_heightfield(load_scenario("I")) is None
    wet = g.depth(*np.meshgrid(g.p_nodes, g.q_nodes), d_ref) > 0.0
    assert 0.1 < wet.mean() < 0.9
    assert np.array_equal(surface.z_m + d_ref > g.z, wet)
    level = g.z + g.depth(*np.meshgrid(g.p_nodes, g.q_nodes), d_ref)
    flat = wet & (g.layers[terrain.T] == g.layers[terrain.E])  # the ground rises from the channel
    np.testing.assert_allclose((surface.z_m + d_ref)[flat], level[flat], atol=1e-9)
    m = arena.model
    geom = m.geom("water_surface")
    assert geom.type == mujoco.mjtGeom.mjGEOM_HFIELD and geom.contype == 0 and geom.conaffinity == 0
    assert m.geom_group[geom.id] == 1 and arena.water_hfield_id == int(m.geom_dataid[geom.id])


# --- mast and line of sight ---------------------------------------------------------------------------


@pytest.mark.parametrize("mast", [2.0, 3.5])
def test_the_sensor_sits_on_its_mast(meander: Scenario, mast: float) -> None:
    s = with_overrides(meander, {"sensor.mast_height_m": mast})
    a = build_arena(s)
    m = a.model
    v = a.vehicles[0]
    assert m.site_pos[v.sensor_site][2] == mast
    top = m.geom_pos[m.geom("aav_0/mast_visual").id][2] + m.geom_size[m.geom("aav_0/mast_visual").id][1]
    assert top == pytest.approx(mast)
    d = a.initial_data()
    up = d.xmat[v.body_id].reshape(3, 3)
    np.testing.assert_allclose(d.site_xpos[v.sensor_site], d.xpos[v.body_id] + up @ m.site_pos[v.sensor_site])


def test_mj_ray_on_the_heightfield_agrees_with_the_grid_march(meander: Scenario, arena: Arena) -> None:
    """10 000 random (mast, victim-top) segments up to ~200 m long: ``mj_ray`` against the
    heightfield's triangles and :func:`aavsim.terrain.line_of_sight`'s half-cell march over the
    bilinear surface give the same answer but where the segment grazes the terrain: for every
    disagreement the segment's least clearance over the bilinear surface (sampled every ~0.1 m)
    is within 5 cm of zero."""
    g, d_ref = _grid(meander), meander.river.depth_ref_m
    rng = np.random.default_rng(0)
    n = 10_000
    (p0, p1), (q0, q1) = meander.terrain.p_range_m, meander.terrain.q_range_m
    pa, qa = rng.uniform(p0, p1, n), rng.uniform(q0, q1, n)
    pb, qb = np.clip(pa + rng.uniform(-150, 150, n), p0, p1), np.clip(qa + rng.uniform(-150, 150, n), q0, q1)
    a = np.column_stack([pa, qa, world.elevation(meander.terrain, pa, qa) + 0.8 + meander.sensor.mast_height_m])
    b = np.column_stack([pb, qb, _level(meander, pb, qb, d_ref) + 0.1])
    march = terrain.line_of_sight(g, a, b)
    data, gid = arena.initial_data(), np.zeros(1, dtype=np.int32)
    ray = np.array([not 0.0 <= mujoco.mj_ray(arena.model, data, a[k], b[k] - a[k], TERRAIN_ONLY, 1, -1, gid)
                    < 1.0 - 1e-6 for k in range(n)])
    agree = float(np.mean(ray == march))
    assert agree >= 0.995 and 0.2 < march.mean() < 0.8  # both answers common
    s = np.linspace(0.0, 1.0, 2001)[1:-1, None]
    for k in np.flatnonzero(ray != march):
        pts = a[k] + s * (b[k] - a[k])
        clearance = np.min(pts[:, 2] - g.elevation(pts[:, 0], pts[:, 1]))
        assert abs(clearance) < 0.05, (k, clearance)


def test_the_mujoco_worlds_line_of_sight_is_the_ray_from_the_mast(meander: Scenario) -> None:
    t = MujocoTruth(meander, np.random.default_rng(0))
    g = _grid(meander)
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-150, 150, 300), rng.uniform(-450, 150, 300), np.zeros(300)])
    pts[:, 2] = world.elevation(meander.terrain, pts[:, 0], pts[:, 1]) + 0.3
    for i, v in enumerate(t.arena.vehicles):
        mast = t.data.site_xpos[v.sensor_site]
        got = t.line_of_sight_points(i, pts)
        want = terrain.line_of_sight(g, np.tile(mast, (len(pts), 1)), pts)
        assert np.mean(got == want) >= 0.99 and 0.05 < got.mean() < 0.95
    clear, surfaced = t.sight_split(np.arange(meander.n_targets))
    assert clear.shape == (meander.n_vehicles, meander.n_targets) and surfaced.all()  # the victims start at the surface
    t.close()


# --- whole episodes ---------------------------------------------------------------------------------


class _Watch:
    """Every physics step's contacts, read after the step (the Python step loop, which gives the
    compiled loop's physics bit for bit): the largest wheel–ground normal force (N), the largest
    chassis acceleration of the vehicles whose hull touches neither the terrain nor another
    vehicle (m/s²), and the vehicle-steps in which a hull touched the terrain (a strike)."""

    def __init__(self) -> None:
        self.wheel_force_n, self.accel_mps2, self.strikes = 0.0, 0.0, 0

    def read(self, mon: ContactMonitor) -> None:
        m, d = mon.model, mon.data
        hulls = {m.geom(f"aav_{i}/hull").id: i for i in range(len(mon._bodies))}
        hulls |= {int(g): int(i) for g, i in enumerate(mon._fender_of) if i >= 0}
        out: set[int] = set()
        for k in range(d.ncon):
            g1, g2 = int(d.contact.geom1[k]), int(d.contact.geom2[k])
            if mon._slot[g1] >= 0 or mon._slot[g2] >= 0:
                self.wheel_force_n = max(self.wheel_force_n, float(d.efc_force[d.contact.efc_address[k]]))
            for g in (g1, g2):
                if g in hulls:
                    out.add(hulls[g])
                    self.strikes += int(g1 not in hulls or g2 not in hulls)
        for i, lin in enumerate(mon._lin):
            if i not in out:
                self.accel_mps2 = max(self.accel_mps2, float(np.linalg.norm(d.qacc[lin])))


def _watched(monkeypatch: pytest.MonkeyPatch, s: Scenario, planner: str, seed: int, steps: int = 40
             ) -> tuple[dict[str, float], _Watch]:
    """An episode's physics diagnostics (in W and g) and its :class:`_Watch`."""
    watch = _Watch()
    monkeypatch.setattr(MujocoTruth, "raw_steps", False)
    for name in ("sample_peaks_compiled", "sample_compiled"):
        orig = getattr(ContactMonitor, name)

        def read_then(self: ContactMonitor, orig: Callable[[ContactMonitor], None] = orig) -> None:
            watch.read(self)
            orig(self)

        monkeypatch.setattr(ContactMonitor, name, read_then)
    r = run_episode(s, planner, "mujoco", seed, max_steps=steps)
    assert r.status == "ok", r.reason
    ph = r.physics
    assert ph is not None and not ph["warnings"]
    weight = s.physics.vehicle_mass_kg * 9.81
    return {"f_W": ph["peak_contact_force_N"] / weight, "a_g": ph["peak_accel_no_collision_mps2"] / 9.81}, watch


@pytest.mark.parametrize(("name", "planner", "seed"), [("meander", "greedy", 0), ("meander", "greedy", 1),
                                                        ("meander", "nbo", 0), ("meander", "nbo", 1),
                                                        ("floodplain", "greedy", 0), ("floodplain", "nbo", 0)])
def test_episodes_on_grid_terrains_stay_within_the_physics_limits(
        monkeypatch: pytest.MonkeyPatch, meander: Scenario, write_toml: Callable[[str, str], Path], name: str,
        planner: str, seed: int) -> None:
    """At the default 20 ms, no MuJoCo warning, and on its wheels or afloat every contact ≤ 3 W and
    the chassis ≤ 2 g. The planners plan on a kinematic model that knows no slope and drive
    over and off the meander's channel banks (up to 47°, their crests a sharp break) at up to
    6 m/s: past the vehicle's 23° break-over angle the hull strikes the crest, as a real hull would,
    with the accelerations of a crash; the episode's diagnostics then exceed the limits, and only
    then (``benchmarks/physics.py sanity --scenarios meander floodplain`` counts such episodes)."""
    s = meander if name == "meander" else load_scenario(write_toml(FLOODPLAIN_TOML, "floodplain.toml"))
    diag, watch = _watched(monkeypatch, s, planner, seed)
    weight = s.physics.vehicle_mass_kg * 9.81
    assert watch.wheel_force_n <= 3.0 * weight and watch.accel_mps2 <= 2.0 * 9.81, vars(watch)
    assert (diag["f_W"] <= 3.0 and diag["a_g"] <= 2.0) or watch.strikes > 0, (diag, vars(watch))
    if name == "floodplain":  # no bank there a vehicle cannot drive
        assert watch.strikes == 0 and diag["f_W"] <= 3.0 and diag["a_g"] <= 2.0, diag


def test_wheel_planes_on_the_v_sampled_as_a_grid_give_the_two_planes_physics() -> None:
    """The V's geometry three ways: its exact planes, and sampled onto a grid (a river centreline
    along the floor) with the wheels on their tangent planes: the same peaks and rescues."""
    s = load_scenario("I")
    q0, q1 = s.terrain.q_range_m
    grid = with_overrides(s, {"river.centreline_m": [[0.0, q1], [0.0, q0]]})
    planes = run_episode(s, "greedy", "mujoco", 0, max_steps=40)
    wheels = run_episode(grid, "greedy", "mujoco", 0, max_steps=40)
    assert planes.physics is not None and wheels.physics is not None
    for key in ("peak_contact_force_N", "peak_accel_no_collision_mps2"):
        assert wheels.physics[key] == pytest.approx(planes.physics[key], rel=0.05), key
    assert wheels.rescue_times == planes.rescue_times


def test_wheel_plane_kernel_refines_the_tangent_point_under_a_tilted_wheel() -> None:
    """On a 45° plane the tangent point of a wheel is r·sin 45° uphill-off its centre's
    vertical; the kernel finds it (and the plane's normal) exactly on a planar grid."""
    p = np.arange(-5.0, 5.01, 1.0)
    z = np.tile(p, (len(p), 1))  # z = p: a 45° slope rising east
    geom = np.array([-5.0, -5.0, 1.0])
    qpos = np.array([0.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0])
    pos, quat = np.zeros((4, 3)), np.zeros((4, 4))
    offsets = np.zeros((4, 3))
    _kernels.wheel_planes(qpos, pos, quat, np.array([[0, 0, 1, 2, 3]], dtype=np.int64), offsets, 0.4, z, geom)
    r = 0.4 / np.sqrt(2.0)
    np.testing.assert_allclose(pos[0], [r, 0.0, r], atol=1e-12)  # c − r n, n = (−1, 0, 1)/√2
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat[0])
    np.testing.assert_allclose(mat.reshape(3, 3)[:, 2], [-1 / np.sqrt(2), 0.0, 1 / np.sqrt(2)], atol=1e-12)


def test_a_vehicle_rolling_backwards_steers_towards_its_heading_reference(meander: Scenario) -> None:
    """A vehicle that stalls on a climb (the meander's bluffs are steeper than its drive torque
    can climb) and rolls back down must not be spun round by its own heading feedback: rolling
    backwards (v < −v_min) the bicycle law steers with the signed speed, so the wheel angle that
    turns the heading towards θ_ref is the opposite of the one going forwards. At
    −v_min ≤ v the law is unchanged (max(v, v_min)). The compiled kernel agrees bit for bit."""
    t = MujocoTruth(meander, np.random.default_rng(0))
    ctl = t.controller
    n = len(ctl._period)
    ctl.set_command(np.zeros((n, 2)), np.zeros((n, 4)), -np.inf, wet=np.zeros(n, dtype=bool))  # θ_ref = 0
    vmin, length = ctl.gains.min_speed_mps, meander.vehicle.wheelbase_m
    heading = -0.3  # θ_ref = 0: the heading error +0.3 asks for a left (CCW) turn, r_cmd = 0.3 k_θ
    r_cmd = 0.3 * ctl.gains.heading_k_per_s
    gains = ctl.kernel_arrays(1.0)[0]
    for v in (-3.0, -1.5, -1.0, -0.5, 0.0, 0.5, 2.0):
        delta, r = ctl._steer(0, 0.0, v, heading)
        assert r == pytest.approx(r_cmd)
        expected = math.atan(length * r_cmd / (v if v < -vmin else max(v, vmin)))
        assert delta == pytest.approx(expected, rel=1e-12)
        assert (delta < 0.0) == (v < -vmin)  # backwards: the opposite wheel angle
        assert _kernels._steer(ctl._period_a[0], gains, 0.0, v, heading) == (delta, r)

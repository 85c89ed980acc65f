"""Water forces against their analytic values (Archimedes, draft, heave, righting, drift)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from aavsim.config import RiverConfig, TerrainConfig
from aavsim.physics.water import FloatingBody, WaterForces, WaterParams, _submerged_one, submerged_box

RHO, G = 1000.0, 9.81
HULL = (1.8, 0.9, 0.5)  # the AAV hull's half extents (m)
TERRAIN, RIVER = TerrainConfig(), RiverConfig()


def _box_world(mass_kg: float, half: tuple[float, float, float], z0: float, *,
               slope_plane: bool = False, quat: tuple[float, ...] = (1, 0, 0, 0),
               pos_xy: tuple[float, float] = (0.0, 0.0)) -> tuple[mujoco.MjModel, mujoco.MjData]:
    hx, hy, hz = half
    # Uniform box inertia, set explicitly so the mass is exact.
    ix, iy, iz = (mass_kg / 3.0 * (hy**2 + hz**2), mass_kg / 3.0 * (hx**2 + hz**2),
                  mass_kg / 3.0 * (hx**2 + hy**2))
    plane = ""
    if slope_plane:  # the west bank z = -0.1 p as a tilted plane through the origin
        tilt = math.atan(0.1)
        plane = (f'<geom type="plane" size="200 200 0.1" euler="0 {tilt} 0" friction="0.8 0.005 0.0001"/>')
    xml = f"""
    <mujoco><compiler angle="radian"/><option timestep="0.004" integrator="implicitfast"/>
      <worldbody>{plane}
        <body name="box" pos="{pos_xy[0]} {pos_xy[1]} {z0}" quat="{' '.join(map(str, quat))}">
          <freejoint/>
          <inertial pos="0 0 0" mass="{mass_kg}" diaginertia="{ix} {iy} {iz}"/>
          <geom type="box" size="{hx} {hy} {hz}" density="0" friction="0.8 0.005 0.0001"/>
        </body>
      </worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    return m, mujoco.MjData(m)


def _water(m: mujoco.MjModel, half: tuple[float, float, float], *, victim: bool = False) -> WaterForces:
    p = WaterParams()
    cd, beta = (p.victim_cd, p.victim_linear_nspm3) if victim else (p.vehicle_cd, p.vehicle_linear_nspm3)
    body = FloatingBody(body_id=m.body("box").id, dof_adr=0, half_extents_m=half, cd=cd, linear_nspm3=beta)
    return WaterForces([body], TERRAIN, RIVER, p)


def _simulate(m: mujoco.MjModel, d: mujoco.MjData, w: WaterForces, d_ref: float, seconds: float,
              record: int = 2) -> np.ndarray:
    mujoco.mj_forward(m, d)
    out = []
    for _ in range(round(seconds / m.opt.timestep)):
        w.apply(d, d_ref)
        mujoco.mj_step(m, d)
        out.append(d.qpos[record])
    return np.array(out)


def test_closed_form_volume_matches_a_fine_grid_for_tilted_boxes() -> None:
    # Reference: 2e6-point midpoint grid over the box; tolerance 1e-3 relative on volume
    # (the grid's own error is ~1e-4) and 1 mm on the centroid.
    rng = np.random.default_rng(3)
    half = np.array([HULL])
    g = 126
    axes = [(np.arange(g) + 0.5) / g * 2 * h - h for h in HULL]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    for _ in range(4):
        rot = Rotation.from_euler("xyz", rng.normal(0.0, 0.5, 3)).as_matrix()
        n = rot[2, :]
        c = rng.uniform(-0.6, 0.6)
        vol, cen = submerged_box(half, n[None, :], np.array([c]))
        wet = pts @ n <= c
        ref_vol = wet.mean() * np.prod(2 * half)
        assert vol[0] == pytest.approx(ref_vol, rel=1e-3)
        np.testing.assert_allclose(cen[0], pts[wet].mean(axis=0), atol=1e-3)


def test_upright_box_volume_is_exact_and_empty_or_full_at_the_extremes() -> None:
    half = np.array([HULL, HULL, HULL])
    vol, cen = submerged_box(half, np.tile([0.0, 0.0, 1.0], (3, 1)), np.array([-0.2, -2.0, 3.0]))
    area = 4 * HULL[0] * HULL[1]
    np.testing.assert_allclose(vol, [area * 0.3, 0.0, area * 2 * HULL[2]], rtol=1e-9)
    assert cen[0, 2] == pytest.approx(-0.5 + 0.15, abs=1e-6)


def test_archimedes_fully_submerged_hull_feels_rho_g_v() -> None:
    # Tolerance 1 %; the closed form is exact, so this guards the force assembly.
    m, d = _box_world(1500.0, HULL, z0=-3.0, quat=(0.96, 0.2, 0.1, 0.15))
    w = _water(m, HULL)
    mujoco.mj_forward(m, d)
    wrench = w.compute(d.xpos, d.xmat, d.xipos, np.zeros(m.nv), 0.0)
    volume = 8.0 * HULL[0] * HULL[1] * HULL[2]
    assert wrench[0, 2] == pytest.approx(RHO * G * volume, rel=0.01)
    np.testing.assert_allclose(wrench[0, 3:], 0.0, atol=1e-6 * RHO * G * volume)  # at the centroid


def test_neutral_density_body_holds_its_depth() -> None:
    volume = 8.0 * HULL[0] * HULL[1] * HULL[2]
    m, d = _box_world(RHO * volume, HULL, z0=-2.0)
    w = _water(m, HULL)
    z = _simulate(m, d, w, d_ref=0.0, seconds=5.0)
    assert np.max(np.abs(z + 2.0)) < 0.01  # holds within 1 cm over 5 s


def test_floating_hull_settles_at_the_draft_m_over_rho_a() -> None:
    mass = 1500.0
    area = 4 * HULL[0] * HULL[1]
    m, d = _box_world(mass, HULL, z0=0.3)
    w = _water(m, HULL)
    z = _simulate(m, d, w, d_ref=0.0, seconds=15.0)
    draft = -(z[-1] - HULL[2])
    assert draft == pytest.approx(mass / (RHO * area), rel=0.05)
    assert np.std(z[-250:]) < 1e-3  # at rest


def test_heave_period_matches_2pi_sqrt_m_over_rho_g_aw_and_decays() -> None:
    mass = 1500.0
    area = 4 * HULL[0] * HULL[1]
    draft = mass / (RHO * area)
    eq = HULL[2] - draft
    m, d = _box_world(mass, HULL, z0=eq + 0.08)
    w = _water(m, HULL)
    z = _simulate(m, d, w, d_ref=0.0, seconds=6.0) - eq
    dt = m.opt.timestep
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))  # upward zero crossings
    assert up.size >= 3
    period = float(np.mean(np.diff(up))) * dt
    assert period == pytest.approx(2 * math.pi * math.sqrt(mass / (RHO * G * area)), rel=0.10)
    first, later = np.max(np.abs(z[: up[0]])), np.max(np.abs(z[up[1]:up[2]]))
    assert later < 0.9 * first  # it decays


def test_tilted_floating_hull_rights_itself() -> None:
    mass = 1500.0
    eq = HULL[2] - mass / (RHO * 4 * HULL[0] * HULL[1])
    roll = 0.15
    quat = (math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0)
    m, d = _box_world(mass, HULL, z0=eq, quat=quat)
    w = _water(m, HULL)
    mujoco.mj_forward(m, d)
    wrench = w.compute(d.xpos, d.xmat, d.xipos, np.zeros(m.nv), 0.0)
    assert wrench[0, 3] < 0.0  # positive roll → negative restoring moment about x
    mujoco.mj_resetData(m, d)
    d.qpos[3:7] = quat
    rolls = []
    for _ in range(int(8.0 / m.opt.timestep)):
        w.apply(d, 0.0)
        mujoco.mj_step(m, d)
        rolls.append(Rotation.from_quat(d.qpos[[4, 5, 6, 3]]).as_euler("xyz")[0])
    assert abs(rolls[-1]) < 0.2 * roll


def test_passive_victim_drifts_at_the_local_surface_speed() -> None:
    half = (0.85, 0.225, 0.05)
    p = -10.0  # depth 4 m at d_ref = 5 m
    m, d = _box_world(75.0, half, z0=5.0 - 0.048, pos_xy=(p, 0.0))
    w = _water(m, half, victim=True)
    _simulate(m, d, w, d_ref=5.0, seconds=25.0)
    speed = 0.6 * (math.log(5.0 - 0.1 * abs(p)) + 1.0)  # eq (1)
    assert -d.qvel[1] == pytest.approx(speed, rel=0.05)  # flows toward −q, within 5 %
    assert abs(d.qvel[0]) < 0.05 * speed


def test_victim_on_the_bank_stays_put() -> None:
    half = (0.85, 0.225, 0.05)
    p = -70.0  # 7 m above the valley floor; the river (d_ref = 5) does not reach it
    tilt = math.atan(0.1)
    quat = (math.cos(tilt / 2), 0.0, math.sin(tilt / 2), 0.0)
    z = 0.1 * abs(p) + half[2] / math.cos(tilt) + 0.005
    m, d = _box_world(75.0, half, z0=z, slope_plane=True, quat=quat, pos_xy=(p, 0.0))
    w = _water(m, half, victim=True)
    mujoco.mj_forward(m, d)
    start = d.qpos[:3].copy()
    _simulate(m, d, w, d_ref=5.0, seconds=10.0)
    assert np.linalg.norm(d.qpos[:3] - start) < 0.05
    assert w.fraction[0] == 0.0


def test_sinking_victim_loses_buoyancy_goes_under_and_resurfaces() -> None:
    half = (0.85, 0.225, 0.05)
    m, d = _box_world(75.0, half, z0=-0.048)
    w = _water(m, half, victim=True)
    w.set_buoyancy_loss(np.array([WaterParams().sink_volume_loss_m3]))
    _simulate(m, d, w, d_ref=0.0, seconds=3.0)
    assert d.qpos[2] + half[2] < -0.2  # its top is well under the surface
    assert d.qvel[2] < 0.0  # still going down: nothing holds it at a depth
    w.set_buoyancy_loss(np.zeros(1))
    _simulate(m, d, w, d_ref=0.0, seconds=15.0)
    assert d.qpos[2] == pytest.approx(half[2] - 75.0 / (RHO * 4 * half[0] * half[1]), abs=0.01)


def test_fast_surface_speed_equals_the_world_model_current() -> None:
    m, _ = _box_world(75.0, (0.85, 0.225, 0.05), z0=0.0)
    w = _water(m, (0.85, 0.225, 0.05), victim=True)
    p = np.linspace(-80.0, 80.0, 321)
    from aavsim import world

    for d_ref in (0.5, 5.0):
        np.testing.assert_allclose(-w.surface_speed(p, d_ref),
                                   world.current_velocity(TERRAIN, RIVER, p, None, d_ref)[:, 1], rtol=1e-12)


@pytest.mark.parametrize(("timestep_s", "hold"), [(0.004, 12), (0.01, 4), (0.02, 2)])
def test_held_forces_with_lead_keep_the_heave_damping(timestep_s: float, hold: int) -> None:
    # Forces held over 12 steps of 4 ms (48 ms), or 4 steps of the MuJoCo fidelity's default
    # 10 ms: evaluated half a hold ahead, the heave still decays like the per-step forces (ratio
    # ≈ 0.26–0.30 per cycle; an uncompensated hold gives ≈ 0.67) and the period stays within 10 %.
    mass = 1500.0
    area = 4 * HULL[0] * HULL[1]
    eq = HULL[2] - mass / (RHO * area)
    m, d = _box_world(mass, HULL, z0=eq + 0.08)
    m.opt.timestep = timestep_s
    w = _water(m, HULL)
    mujoco.mj_forward(m, d)
    z = []
    for _ in range(round(6.0 / (m.opt.timestep * hold))):
        w.apply(d, 0.0, lead_s=0.5 * hold * m.opt.timestep)
        for _ in range(hold):
            mujoco.mj_step(m, d)
            z.append(d.qpos[2] - eq)
    za = np.array(z)
    up = np.flatnonzero((za[:-1] < 0) & (za[1:] >= 0))
    first, later = np.max(np.abs(za[: up[0]])), np.max(np.abs(za[up[1]:up[2]]))
    assert later < 0.4 * first
    period = float(np.mean(np.diff(up))) * m.opt.timestep
    assert period == pytest.approx(2 * math.pi * math.sqrt(mass / (RHO * G * area)), rel=0.10)


def test_hull_centre_offset_from_the_body_origin_gives_the_same_wrench() -> None:
    # The same tilted, half-submerged hull described from its centre and from a body origin
    # 0.5 m behind it: buoyancy and its moment about the CoM must not depend on the frame.
    def model(offset: float) -> tuple[mujoco.MjModel, mujoco.MjData]:
        xml = f"""<mujoco><worldbody><body name="box" pos="{-offset} 0 -0.1" quat="0.98 0.1 0.15 0">
          <freejoint/><inertial pos="{offset} 0 0" mass="1500" diaginertia="500 1500 1700"/>
          <geom type="box" size="1.8 0.9 0.5" pos="{offset} 0 0" density="0"/></body></worldbody></mujoco>"""
        m = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        # put the box centre at (0, 0, −0.1) in both descriptions
        d.qpos[:3] = np.array([0.0, 0.0, -0.1]) - d.xmat[1].reshape(3, 3) @ np.array([offset, 0.0, 0.0])
        mujoco.mj_forward(m, d)
        return m, d

    out = []
    for offset in (0.0, 0.5):
        m, d = model(offset)
        body = FloatingBody(m.body("box").id, 0, HULL, (offset, 0.0, 0.0))
        out.append(WaterForces([body], TERRAIN, RIVER).compute(d.xpos, d.xmat, d.xipos, np.zeros(m.nv), 0.0))
    np.testing.assert_allclose(out[1], out[0], rtol=1e-9, atol=1e-6)
    assert out[0][0, 2] > 0.0 and abs(out[0][0, 3]) > 1.0  # partly wet, with a righting moment


def test_scalar_kernel_matches_the_vectorised_submerged_box() -> None:
    # The hot path's plain-float volume/centroid is the same closed form as submerged_box.
    rng = np.random.default_rng(5)
    half = rng.uniform(0.05, 2.0, (400, 3))
    n = rng.normal(size=(400, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    c = rng.uniform(-2.0, 2.0, 400)
    vol, cen = submerged_box(half, n, c)
    one = np.array([_submerged_one(h[0], h[1], h[2], u[0], u[1], u[2], ci)
                    for h, u, ci in zip(half.tolist(), n.tolist(), c.tolist(), strict=True)])
    np.testing.assert_allclose(one[:, 0], vol, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(one[:, 1:], cen, atol=1e-6)
    assert 0.0 < np.mean(vol > 0) < 1.0 and np.any(vol == 8 * np.prod(half, axis=1))  # wet, dry, full


def _ride_the_level(moving_water: bool) -> float:
    """A floating victim while the surface rises at 0.1 m/s for 5 s and falls for 5 s; the
    largest depth (m) of the top of its box under the surface after the first 0.5 s."""
    half, level0, rate = (0.85, 0.225, 0.05), 5.0, 0.1
    draft = 75.0 / (RHO * 4 * half[0] * half[1])
    m, d = _box_world(75.0, half, z0=level0 + half[2] - draft)
    w = _water(m, half, victim=True)
    m.dof_armature[2] = w.added_mass[0, 2]  # heave added mass, as the MuJoCo world applies it
    mujoco.mj_setConst(m, d)  # a lone free body's mass matrix is cached (dof_M0)
    mujoco.mj_forward(m, d)
    dt, worst, level, speed = m.opt.timestep, 0.0, level0, 0.0
    for k in range(round(10.0 / dt)):
        new = rate if k * dt < 5.0 else -rate
        if moving_water:
            w.level_rate_mps, w.level_accel_mps2 = new, (new - speed) / dt
        speed = new
        level += speed * dt
        w.apply(d, level)
        mujoco.mj_step(m, d)
        if k * dt > 0.5:
            worst = max(worst, level - (d.qpos[2] + half[2]))
    return worst


def test_victim_rises_and_falls_with_the_water_surface() -> None:
    # The water column rises with its surface (continuity), so a nearly neutral body rides it;
    # a surface plane moving through still water would leave the body behind.
    assert _ride_the_level(moving_water=True) < 0.02
    assert _ride_the_level(moving_water=False) > 0.05


def test_compiled_kernel_is_bit_identical_to_the_scalar_reference() -> None:
    """The compiled pass over all bodies gives exactly the scalar Python reference's wrenches,
    submersion fractions, added-mass scales and centre currents: Scenario III's six bodies
    (three hulls off their body origin, three victims) at random heights, tilts and velocities
    across the water level, with a lead, a sinking victim, a turbulent flow, a moving surface and
    a disabled body."""
    from aavsim.config import load_scenario
    from aavsim.physics import MujocoTruth

    truth = MujocoTruth(load_scenario("III"), np.random.default_rng(0))
    m, d, w = truth.model, truth.data, truth.water
    rng = np.random.default_rng(3)
    free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    w.buoyancy_loss_m3[4] = 0.004
    w.water_velocity_mps[3:] = rng.normal(0.0, 0.3, (3, 2))
    w.water_accel_mps2[3:] = rng.normal(0.0, 0.1, (3, 2))
    checked = 0
    for trial in range(60):
        for j in free:
            a, v = m.jnt_qposadr[j], m.jnt_dofadr[j]
            d.qpos[a:a + 3] = (rng.uniform(-30.0, 30.0), rng.uniform(-20.0, 20.0), rng.uniform(-2.0, 2.0))
            d.qpos[a + 3:a + 7] = Rotation.from_rotvec(rng.normal(0.0, 0.4, 3)).as_quat(scalar_first=True)
            d.qvel[v:v + 6] = rng.normal(0.0, 1.5, 6)
        mujoco.mj_kinematics(m, d)
        w.enabled[:] = True
        w.enabled[5] = trial % 3 != 0
        # The surface still, then rising or falling with the water column (every other trial).
        w.level_rate_mps, w.level_accel_mps2 = (0.0, 0.0) if trial % 2 else tuple(rng.normal(0.0, 0.2, 2))
        for lead in (0.0, 0.05):
            ref = w.compute_scalar(d.xpos, d.xmat, d.xipos, d.qvel, 0.5, lead)
            frac, scale, centre = w.fraction.copy(), w.added_scale.copy(), w.centre_speed_mps.copy()
            got = w.compute(d.xpos, d.xmat, d.xipos, d.qvel, 0.5, lead)
            assert np.array_equal(got, ref) and np.array_equal(w.fraction, frac)
            assert np.array_equal(w.added_scale, scale) and np.array_equal(w.centre_speed_mps, centre)
            checked += int(np.count_nonzero((frac > 0.0) & (frac < 1.0)))
    assert checked > 50  # partly submerged bodies were among them

"""The MuJoCo world under stress, with the tolerances a reviewer checks: every contact force
≤ 3× the vehicle's weight, the chassis ≤ 2 g outside collisions between vehicles (a collision's
acceleration is its force over the mass, kept apart and tested on its own) and no MuJoCo
warning through a bank → river → bank crossing, a stop from 6 m/s and every episode of I–III
seeds 0–9 with both planners, at 4, 10 and 20 ms; the brake holds on the steepest slope (creep
≤ 0.01 m/s for 10 s); no drive torque afloat, no jet thrust in air; free-drifting victims'
velocity variance grows as eq (5)'s q_a·t; the draft follows the scenario's water density; the
analytic line of sight equals the ray cast."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from aavsim import world
from aavsim.config import (
    PhysicsConfig,
    RiverConfig,
    Scenario,
    TargetStart,
    TerrainConfig,
    VehicleStart,
    load_scenario,
    scenario_from_dict,
)
from aavsim.physics import MujocoTruth
from aavsim.sim.episode import Observer, run_episode

TIMESTEPS = (0.004, 0.01, 0.02)
G = 9.81
#: A narrow valley (d_ref = 2 m: the river spans p ∈ (−20, 20) m) on a small map, to stay fast.
SMALL: dict[str, Any] = {
    "name": "small",
    "terrain": {"p_range_m": [-45.0, 45.0], "q_range_m": [-120.0, 40.0]},
    "river": {"depth_ref_m": 2.0, "depth_walk_var_m2": 0.0},
    "vehicles": [{"p_m": -30.0, "q_m": 0.0, "heading_rad": 0.0}],
    "targets": [{"p_m": 5.0, "q_m": 20.0}],
}


def _small(**changes: Any) -> Scenario:
    return scenario_from_dict({**SMALL, **changes}, "<test>")


def _step(t: MujocoTruth, control: tuple[float, float], n: int = 1, **kw: Any) -> None:
    m = t.scenario.n_targets
    for _ in range(n):
        t.step(np.array([control] * t.scenario.n_vehicles), np.ones(m, dtype=bool),
               np.zeros(m, dtype=bool), **kw)


def _assert_sane(t: MujocoTruth, **context: Any) -> None:
    # The 2 g limit is the vehicles' own dynamics': a collision between two of them is the
    # planner's doing, recorded as an event (its own test below), not a contact artefact.
    diag = t.diagnostics()
    weight = t.scenario.physics.vehicle_mass_kg * G
    assert diag["peak_contact_force_N"] <= 3.0 * weight, (context, diag)
    assert diag["peak_accel_no_collision_mps2"] <= 2.0 * G, (context, diag)
    if not t.vehicle_contact_events():
        assert diag["peak_accel_mps2"] == diag["peak_accel_no_collision_mps2"], (context, diag)
    assert diag["warnings"] == {}, (context, diag)


@pytest.mark.parametrize("timestep_s", TIMESTEPS)
def test_bank_river_bank_crossing_stays_within_3_weights_and_2_g(timestep_s: float) -> None:
    t = MujocoTruth(_small(), np.random.default_rng(0), timestep_s=timestep_s, diagnostics_every_step=True)
    for _ in range(40):
        _step(t, (1.0, 0.0))
        if t.vehicle_states()[0, 0] > 28.0:
            break
    assert t.vehicle_states()[0, 0] > 28.0  # out on the far bank
    _step(t, (-1.0, 0.0), 6)  # and stopped there
    assert t.vehicle_states()[0, 2] < 0.05
    _assert_sane(t)


@pytest.mark.parametrize("timestep_s", TIMESTEPS)
def test_stop_from_6_mps_on_the_bank_without_a_load_spike(timestep_s: float) -> None:
    s = scenario_from_dict({"vehicles": [{"p_m": -70.0, "q_m": -300.0, "heading_rad": math.pi / 2}],
                            "targets": [{"p_m": 0.0, "q_m": 100.0}]}, "<test>")
    t = MujocoTruth(s, np.random.default_rng(0), timestep_s=timestep_s, diagnostics_every_step=True)
    _step(t, (1.0, 0.0), 6)
    assert t.vehicle_states()[0, 2] == pytest.approx(6.0, abs=0.2)
    _step(t, (-1.0, 0.0), 8)
    assert t.vehicle_states()[0, 2] < 0.01
    _assert_sane(t)


@pytest.mark.parametrize("timestep_s", TIMESTEPS)
def test_brake_holds_on_the_steepest_slope_for_10_s(timestep_s: float) -> None:
    slope = 0.2  # steeper than any shipped map, facing downhill
    s = _small(terrain={"p_range_m": [-45.0, 45.0], "q_range_m": [-120.0, 40.0], "slope_west": slope},
               vehicles=[{"p_m": -30.0, "q_m": 0.0, "heading_rad": 0.0}])
    t = MujocoTruth(s, np.random.default_rng(0), timestep_s=timestep_s, diagnostics_every_step=True)
    body = t.arena.vehicles[0]
    creep: list[float] = []

    def watch(time_s: float) -> None:
        if time_s > 1.0:  # after the first second (the tyres take their static deflection)
            creep.append(float(np.linalg.norm(t.data.qvel[body.dof_adr:body.dof_adr + 3])))

    _step(t, (0.0, 0.0), 11, on_substep=watch)
    assert max(creep) <= 0.01
    _assert_sane(t)


def test_no_drive_torque_afloat_and_no_jet_thrust_in_air() -> None:
    afloat = MujocoTruth(_small(vehicles=[{"p_m": 0.0, "q_m": 0.0, "heading_rad": 1.5707963}]),
                         np.random.default_rng(0))
    h = afloat.arena.vehicles[0]
    drive, jets = list(h.drive_actuators), list(h.thrust_actuators)
    seen: list[tuple[float, float]] = []
    _step(afloat, (0.4, 0.0), 3, on_substep=lambda _: seen.append(
        (float(np.abs(afloat.data.ctrl[drive]).max()), float(afloat.data.ctrl[jets].min()))))
    assert max(d for d, _ in seen) == 0.0  # wheels unloaded: no torque, no spin-up
    assert min(j for _, j in seen[5:]) > 0.0  # the jets push
    spin = afloat.data.qvel[[afloat.model.jnt_dofadr[j] for j in h.wheel_joints]]
    assert np.abs(spin).max() * h.wheel_radius_m < 0.5
    ashore = MujocoTruth(_small(), np.random.default_rng(0))
    g = ashore.arena.vehicles[0]
    thrust: list[float] = []
    _step(ashore, (1.0, 0.0), 3, on_substep=lambda _: thrust.append(
        float(np.abs(ashore.data.ctrl[list(g.thrust_actuators)]).max())))
    assert max(thrust) == 0.0


@pytest.mark.parametrize("timestep_s", TIMESTEPS)
@pytest.mark.parametrize("planner", ["greedy", "nbo"])
@pytest.mark.parametrize("scenario", ["I", "II", "III"])
def test_every_episode_of_seeds_0_to_9_stays_sane(scenario: str, planner: str, timestep_s: float) -> None:
    # The check, whole episodes (about 90 s for all 180 on one core); held-out seeds and
    # the 30-seed timestep study are benchmarks/physics.py sanity.
    truths: list[Any] = []

    class Grab(Observer):
        def on_start(self, start: Any) -> None:
            truths.append(start.truth)

    for seed in range(10):
        res = run_episode(load_scenario(scenario), planner, "mujoco", seed,
                          fidelity_options={"timestep_s": timestep_s, "diagnostics_every_step": True},
                          observers=[Grab()])
        assert res.status == "ok", (seed, res.reason)
        _assert_sane(truths[-1], seed=seed)


BENCH_SCENARIOS = Path(__file__).resolve().parents[1] / "benchmarks" / "scenarios"


@pytest.mark.parametrize("scenario", ["four", "four_spare"])
def test_four_vehicle_episodes_with_their_collisions_stay_sane(scenario: str) -> None:
    # Four vehicles, and more vehicles than victims: the crowded episodes where vehicle–vehicle
    # contacts are most frequent (benchmarks/physics.py sanity runs them on more seeds and timesteps).
    truths: list[Any] = []

    class Grab(Observer):
        def on_start(self, start: Any) -> None:
            truths.append(start.truth)

    contacts = 0
    for seed in range(3):
        res = run_episode(load_scenario(BENCH_SCENARIOS / f"{scenario}.toml"), "greedy", "mujoco", seed,
                          fidelity_options={"timestep_s": 0.02, "diagnostics_every_step": True}, observers=[Grab()])
        assert res.status == "ok", (seed, res.reason)
        assert truths[-1].scenario.n_vehicles == 4
        _assert_sane(truths[-1], seed=seed)
        contacts += truths[-1].diagnostics()["vehicle_contacts"]
    assert contacts > 0  # the check covers collisions and their rebounds


@pytest.mark.parametrize("timestep_s", TIMESTEPS)
def test_a_commanded_deceleration_is_tracked_without_the_brake_clamping(timestep_s: float) -> None:
    # From 3 m/s at −1 m/s² the per-step deceleration stays near the command; the full brake
    # (0.55 g here) engaged at 0.3 m/s read 6.2 m/s² in a step.
    s = scenario_from_dict({"vehicles": [{"p_m": -70.0, "q_m": -300.0, "heading_rad": math.pi / 2}],
                            "targets": [{"p_m": 0.0, "q_m": 100.0}]}, "<test>")
    t = MujocoTruth(s, np.random.default_rng(0), timestep_s=timestep_s, diagnostics_every_step=True)
    _step(t, (1.0, 0.0), 3)
    assert t.vehicle_states()[0, 2] == pytest.approx(3.0, abs=0.1)
    t._contacts.reset()  # the peaks of the stop alone
    _step(t, (-1.0, 0.0), 5)
    assert t.vehicle_states()[0, 2] < 0.01  # stopped, and held
    assert t.diagnostics()["peak_accel_no_collision_mps2"] <= 1.5 * 1.0 + 0.2
    _assert_sane(t)


def test_free_drifting_victims_follow_the_water_with_eq_5_statistics() -> None:
    n, seconds = 100, 60
    grid = np.meshgrid(np.linspace(-45.0, 45.0, 10), np.linspace(-100.0, 100.0, 10))
    s = Scenario(name="drift", terrain=TerrainConfig(0.005, 0.005, (-1100.0, 1100.0), (-2000.0, 400.0)),
                 river=RiverConfig(depth_ref_m=5.0, depth_walk_var_m2=0.0),
                 physics=PhysicsConfig(heightfield_cell_m=10.0), vehicles=(VehicleStart(-1080.0, 0.0, 0.0),),
                 targets=tuple(TargetStart(float(p), float(q)) for p, q in zip(*(g.ravel() for g in grid),
                                                                                strict=True)))
    t = MujocoTruth(s, np.random.default_rng(1))
    q_a = s.target_motion.accel_noise_m2ps3
    for k in range(1, seconds + 1):
        t.step(np.zeros((1, 2)), np.ones(n, dtype=bool), np.zeros(n, dtype=bool))
        if k in (10, 30, 60):
            x = t.target_states()
            w = world.current_velocity(s.terrain, s.river, x[:, 0], x[:, 2], t.depth_ref())
            dv = np.column_stack([x[:, 1] - w[:, 0], x[:, 3] - w[:, 1]])  # velocity off the current
            assert float((dv**2).mean()) == pytest.approx(q_a * k, rel=0.15)
    # Mean drift = the local current (plus the sampled perturbations' own mean) within 2 %.
    u = t.turbulence_mps()
    assert float(x[:, 3].mean()) == pytest.approx(float((w[:, 1] + u[:, 1]).mean()), rel=0.02)
    assert float(x[:, 1].mean()) == pytest.approx(float(u[:, 0].mean()), abs=0.02 * float(np.abs(w[:, 1]).mean()))


@pytest.mark.parametrize("density", [1000.0, 1025.0])
def test_floating_draft_follows_the_scenario_water_density(density: float) -> None:
    s = _small(physics={"water_density_kgpm3": density},
               vehicles=[{"p_m": 0.0, "q_m": 0.0, "heading_rad": 1.5707963}],
               target_motion={"accel_noise_m2ps3": 0.0})
    t = MujocoTruth(s, np.random.default_rng(0))
    _step(t, (0.0, 0.0), 6)
    z = t.data.xpos[t.arena.vehicles[0].body_id][2]
    draft = s.physics.vehicle_mass_kg / (density * 3.6 * 1.8)  # Archimedes: m = ρ A T
    assert t.depth_ref() - (z - 0.5) == pytest.approx(draft, abs=0.003)


def test_analytic_line_of_sight_equals_the_ray_cast_on_the_heightfield() -> None:
    s = load_scenario("I")
    t = MujocoTruth(s, np.random.default_rng(0))
    rng = np.random.default_rng(5)
    p = rng.uniform(-100.0, 100.0, 600)
    q = rng.uniform(-300.0, 100.0, 600)
    z = world.elevation(s.terrain, p) + rng.uniform(-2.0, 2.0, 600)
    # Leave out points within the heightfield's own error of the V (its chord over the floor cell).
    keep = np.abs(z - world.elevation(s.terrain, p)) > 0.06
    pts = np.column_stack([p, q, z])[keep]
    analytic = t.line_of_sight_points(0, pts)
    assert analytic.any() and not analytic.all()
    np.testing.assert_array_equal(analytic, t.ray_line_of_sight(0, pts))


def test_heave_period_includes_the_added_mass() -> None:
    s = _small(vehicles=[{"p_m": 0.0, "q_m": 0.0, "heading_rad": 1.5707963}],
               target_motion={"accel_noise_m2ps3": 0.0})
    t = MujocoTruth(s, np.random.default_rng(0), timestep_s=0.004, control_substeps=5)
    h = t.arena.vehicles[0]
    t.data.qpos[h.qpos_adr + 2] += 0.05  # lift it 5 cm off its draft and let go
    zs: list[tuple[float, float]] = []
    _step(t, (0.0, 0.0), 6, on_substep=lambda ts: zs.append((ts, float(t.data.xpos[h.body_id][2]))))
    time_s, z = np.array(zs).T
    z = z - z[len(z) // 2:].mean()
    up = np.flatnonzero((z[:-1] < 0.0) & (z[1:] >= 0.0))  # upward zero crossings, interpolated
    crossings = time_s[up] - z[up] * (time_s[up + 1] - time_s[up]) / (z[up + 1] - z[up])
    a33 = t.water.added_mass[0, 2]
    m, rho = s.physics.vehicle_mass_kg, s.physics.water_density_kgpm3
    period = 2.0 * math.pi * math.sqrt((m + a33) / (rho * G * 3.6 * 1.8))
    assert float(np.diff(crossings[:3]).mean()) == pytest.approx(period, rel=0.05)


@pytest.mark.parametrize(("stations", "turns"), [(1, False), (3, True)])
def test_current_shear_along_the_hull_turns_a_drifting_vehicle(stations: int, turns: bool) -> None:
    from aavsim.physics.water import WaterParams

    # Afloat across the current, bow towards the deeper (faster) water: the bow is carried
    # downstream (−q) faster than the stern, a clockwise (negative) yaw.
    s = _small(vehicles=[{"p_m": -8.0, "q_m": 0.0, "heading_rad": 0.0}],
               river={"depth_ref_m": 3.0, "depth_walk_var_m2": 0.0}, target_motion={"accel_noise_m2ps3": 0.0})
    t = MujocoTruth(s, np.random.default_rng(0), water=WaterParams(current_points=stations),
                    gains={"heading_k_per_s": 0.0, "yaw_thrust_n_per_radps": 0.0})
    _step(t, (0.0, 0.0), 5)
    yaw = t.vehicle_states()[0, 3]
    assert (yaw < -0.04) if turns else (abs(yaw) < 0.005)


# -- vehicle–vehicle contact (fenders), the settled start ------------------------------------

#: Two vehicles on the west bank, 6 m apart along the contour (the second one north).
TWO: dict[str, Any] = {**SMALL, "terrain": {"p_range_m": [-45.0, 45.0], "q_range_m": [-40.0, 40.0]},
                       "vehicles": [{"p_m": -30.0, "q_m": 0.0, "heading_rad": math.pi / 2},
                                    {"p_m": -30.0, "q_m": 6.0, "heading_rad": math.pi / 2}]}


def _damped_impact_peak_n(m_eff_kg: float, closing_mps: float, vehicle_mass_kg: float) -> float:
    """Peak force m_eff (ω² x + 2ζω ẋ) of the fender oscillator hit at ``closing_mps``:
    x = v/ω_d e^{−ζωt} sin ω_d t, ω = √(2k/M) (:func:`aavsim.physics.arena.fender_solref`)."""
    from aavsim.physics.arena import FENDER_DAMPING_RATIO, fender_stiffness_npm

    z = FENDER_DAMPING_RATIO
    w = math.sqrt(2.0 * fender_stiffness_npm() / vehicle_mass_kg)
    wd = w * math.sqrt(1.0 - z * z)
    t = np.linspace(0.0, math.pi / wd, 20001)
    x = closing_mps / wd * np.exp(-z * w * t) * np.sin(wd * t)
    xd = closing_mps * np.exp(-z * w * t) * (np.cos(wd * t) - z * w / wd * np.sin(wd * t))
    return float((m_eff_kg * (w * w * x + 2.0 * z * w * xd)).max())


def _pair_force_n(model: Any, data: Any, bodies: tuple[int, int]) -> float:
    """Total normal force between two vehicles' chassis bodies (N)."""
    con = data.contact
    return float(sum(data.efc_force[con.efc_address[k]] for k in range(data.ncon)
                     if {int(model.geom_bodyid[g]) for g in con.geom[k]} == set(bodies)))


def _contact_effective_mass_kg(model: Any, data: Any, k: int) -> float:
    """1 / (J M⁻¹ Jᵀ) of contact ``k``'s normal row: the mass its relative motion sees."""
    import mujoco

    rows = np.zeros((data.nefc, model.nv))
    if mujoco.mj_isSparse(model):
        mujoco.mju_sparse2dense(rows, data.efc_J, data.efc_J_rownnz, data.efc_J_rowadr, data.efc_J_colind)
    else:
        rows[:] = data.efc_J.reshape(-1, model.nv)[:data.nefc]
    j = rows[[data.contact.efc_address[k]]]
    x = np.zeros((1, model.nv))
    mujoco.mj_solveM(model, data, x, j)
    return 1.0 / float(j[0] @ x[0])


def _impact_peak_n(timestep_s: float, closing_mps: float, *, in_air: bool) -> tuple[float, float]:
    """Largest force between two vehicles and the effective mass of their first contact: in the
    air without gravity, head-on at ±v/2; or on the bank, the first rolling into the second (at
    rest, brakes off) at v."""
    import mujoco

    from aavsim.physics.arena import build_arena

    arena = build_arena(scenario_from_dict(TWO, "<test>"), victims=False)
    m, h = arena.model, arena.vehicles
    m.opt.timestep = timestep_s
    d = arena.initial_data()
    if in_air:
        m.opt.gravity[:] = 0.0
        for k, y in enumerate((-3.0, 3.0)):
            d.qpos[h[k].qpos_adr + 1:h[k].qpos_adr + 3] = (y, 50.0)
            d.qvel[h[k].dof_adr + 1] = closing_mps / 2 * (1 - 2 * k)
    else:
        d.qvel[h[0].dof_adr + 1] = closing_mps
        for j in h[0].wheel_joints:
            d.qvel[m.jnt_dofadr[j]] = closing_mps / h[0].wheel_radius_m
    peak, m_eff = 0.0, math.nan
    for _ in range(round(3.0 / timestep_s)):
        mujoco.mj_step(m, d)
        peak = max(peak, _pair_force_n(m, d, (h[0].body_id, h[1].body_id)))
        if math.isnan(m_eff) and peak > 0.0:
            m_eff = _contact_effective_mass_kg(m, d, next(
                k for k in range(d.ncon) if h[0].fender_geom in d.contact.geom[k]))
    assert not d.warning.number.any()
    return peak, m_eff


@pytest.mark.parametrize("closing_mps", [1.0, 2.5, 5.0])
def test_fender_impact_gives_the_ratings_force_at_every_timestep(closing_mps: float) -> None:
    # Head-on, free; 5 m/s is two vehicles at v_max afloat. The effective mass of the contact
    # is M/2 less the pitch the force's lever allows: 1/(2 (1/M + h²/I)), h = 0.225 m (the
    # centre of mass under the fender), I = 1960 kg·m² (pitch, the wheels spinning free).
    # Each within 3.5 % (the oscillator's discretisation: +2.4 … +3.0 % at ω Δt = 0.19, 20 ms),
    # the three within 4 % of each other.
    mass = PhysicsConfig().vehicle_mass_kg
    runs = [_impact_peak_n(dt, closing_mps, in_air=True) for dt in TIMESTEPS]
    peaks = [p for p, _ in runs]
    assert max(peaks) / min(peaks) - 1.0 <= 0.04
    assert runs[0][1] == pytest.approx(1.0 / (2.0 * (1.0 / mass + 0.225**2 / 1960.0)), rel=0.005)
    expected = _damped_impact_peak_n(runs[0][1], closing_mps, mass)
    assert peaks == pytest.approx([expected] * 3, rel=0.035)
    # The linear-equivalent fender rating: ½ m_eff v² = ½ k x², F = v √(m_eff k) undamped.
    from aavsim.physics.arena import fender_stiffness_npm

    undamped = closing_mps * math.sqrt(mass / 2 * fender_stiffness_npm())
    assert 0.8 * undamped < expected < undamped


def test_rear_end_on_the_bank_is_the_same_at_every_timestep() -> None:
    # Rolling at 3 m/s into a vehicle at rest: the spinning wheels add Σ I/r² = 80 kg to each
    # vehicle's inertia along the road, the effective mass (M + 80 kg)/2.
    mass = PhysicsConfig().vehicle_mass_kg
    peaks = [_impact_peak_n(dt, 3.0, in_air=False)[0] for dt in TIMESTEPS]
    assert max(peaks) / min(peaks) - 1.0 <= 0.03
    expected = _damped_impact_peak_n((mass + 80.0) / 2, 3.0, mass)
    assert peaks == pytest.approx([expected] * 3, rel=0.04)
    assert max(peaks) <= 3.0 * mass * G


def test_vehicle_contacts_are_counted_once_per_bump_with_their_peak_force(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import mujoco

    from aavsim.physics import mujoco_truth

    s = scenario_from_dict({**TWO, "vehicles": [{"p_m": -30.0, "q_m": 0.0, "heading_rad": math.pi / 2},
                                               {"p_m": -30.0, "q_m": 14.0, "heading_rad": -math.pi / 2}]},
                           "<test>")
    monkeypatch.setattr(MujocoTruth, "raw_steps", False)  # every mj_step through the spied module
    t = MujocoTruth(s, np.random.default_rng(0), timestep_s=0.01)
    bodies = (t.arena.vehicles[0].body_id, t.arena.vehicles[1].body_id)
    seen: list[tuple[float, float]] = []

    class Spy:
        def __getattr__(self, name: str) -> object:
            return getattr(mujoco, name)

        @staticmethod
        def mj_step(m: Any, d: Any, nstep: int = 1) -> None:
            for _ in range(nstep):
                mujoco.mj_step(m, d)
                f = _pair_force_n(m, d, bodies)
                if f > 0.0 or any({int(m.geom_bodyid[g]) for g in d.contact.geom[k]} == set(bodies)
                                  for k in range(d.ncon)):
                    seen.append((float(d.time), f))

    monkeypatch.setattr(mujoco_truth, "mujoco", Spy())
    _step(t, (0.6, 0.0), 8)  # towards each other: closing at ≈ 3.5 m/s
    times = np.array([ts for ts, _ in seen])
    events = 1 + int((np.diff(times) > 1.0).sum()) if times.size else 0
    diag = t.diagnostics()
    assert events >= 1 and diag["vehicle_contacts"] == events
    assert diag["peak_vehicle_contact_force_N"] == pytest.approx(max(f for _, f in seen), rel=1e-12)
    alone = MujocoTruth(_small(), np.random.default_rng(0))
    _step(alone, (1.0, 0.0), 3)
    assert alone.diagnostics()["vehicle_contacts"] == 0
    assert alone.diagnostics()["peak_vehicle_contact_force_N"] == 0.0


def test_each_vehicle_contact_event_records_its_closing_speed_and_peak_force() -> None:
    from aavsim.physics.arena import fender_stiffness_npm

    s = scenario_from_dict({**TWO, "vehicles": [{"p_m": -30.0, "q_m": 0.0, "heading_rad": math.pi / 2},
                                               {"p_m": -30.0, "q_m": 14.0, "heading_rad": -math.pi / 2}]},
                           "<test>")
    t = MujocoTruth(s, np.random.default_rng(0), timestep_s=0.01)
    _step(t, (0.6, 0.0), 8)  # head on
    events, diag = t.vehicle_contact_events(), t.diagnostics()
    assert len(events) == diag["vehicle_contacts"] >= 1
    first = events[0]
    assert first.vehicles == (0, 1) and first.closing_speed_mps > 1.0
    # Two rated fenders in series against the reduced mass M/2: F = v √(k M/2), within 15 %
    # (their damping, the surge added mass).
    spring = first.closing_speed_mps * math.sqrt(fender_stiffness_npm() * s.physics.vehicle_mass_kg / 2.0)
    assert first.peak_force_n == pytest.approx(spring, rel=0.15)
    assert max(e.peak_force_n for e in events) == diag["peak_vehicle_contact_force_N"]
    assert MujocoTruth(_small(), np.random.default_rng(0)).vehicle_contact_events() == ()


@pytest.mark.parametrize("timestep_s", TIMESTEPS)
def test_a_head_on_collision_is_felt_as_its_force_over_the_mass_and_kept_apart(timestep_s: float) -> None:
    # At 4.5-4.7 m/s closing the fenders push the vehicles past 2 g; that is the collision's
    # (its event), not a contact artefact, and the vehicles' own dynamics stay well under it.
    s = scenario_from_dict({**TWO, "vehicles": [{"p_m": -30.0, "q_m": 0.0, "heading_rad": math.pi / 2},
                                               {"p_m": -30.0, "q_m": 14.0, "heading_rad": -math.pi / 2}]},
                           "<test>")
    t = MujocoTruth(s, np.random.default_rng(0), timestep_s=timestep_s, diagnostics_every_step=True)
    _step(t, (0.6, 0.0), 8)
    diag, first = t.diagnostics(), t.vehicle_contact_events()[0]
    mass = s.physics.vehicle_mass_kg
    # The fender force alone would give F/M; the wheels' friction takes up to 15 % of it.
    assert first.peak_accel_mps2 == pytest.approx(first.peak_force_n / mass, rel=0.15)
    assert diag["peak_accel_mps2"] == max(e.peak_accel_mps2 for e in t.vehicle_contact_events())
    assert diag["peak_accel_mps2"] > 2.0 * G > diag["peak_accel_no_collision_mps2"]
    assert diag["peak_contact_force_N"] <= 3.0 * mass * G and diag["warnings"] == {}


@pytest.mark.parametrize("timestep_s", TIMESTEPS)
def test_vehicles_start_at_rest_on_their_tyres(timestep_s: float) -> None:
    # Settled once per build: no free fall in the first step (it read 1 g), and the planner's
    # start is where the scenario puts it.
    s = load_scenario("I")
    t = MujocoTruth(s, np.random.default_rng(0), timestep_s=timestep_s, diagnostics_every_step=True)
    start = t.vehicle_states()
    for k, v in enumerate(s.vehicles):
        assert start[k, :2] == pytest.approx((v.p_m, v.q_m), abs=1e-9)
    _step(t, (0.0, 0.0), 1)
    assert t.diagnostics()["peak_accel_mps2"] <= 0.05 * G


@pytest.mark.parametrize("p_m", [-14.5, -12.0])
def test_a_vehicle_starting_in_the_water_by_the_bank_starts_clear_of_it(p_m: float) -> None:
    # At p = −14.5 the water (0.55 m) would float it, but floated level its bank-side wheels
    # would be 7 cm inside the slope (0.49 W, 0.88 g in the first step): it starts on its wheels.
    t = MujocoTruth(_small(vehicles=[{"p_m": p_m, "q_m": 0.0, "heading_rad": math.pi / 2}]),
                    np.random.default_rng(0), timestep_s=0.02)
    _step(t, (0.0, 0.0), 1)
    assert t.diagnostics()["peak_accel_mps2"] <= 0.1 * G
    assert t.diagnostics()["peak_contact_force_N"] <= 0.1 * t.scenario.physics.vehicle_mass_kg * G

"""The MuJoCo fidelity's true world: :class:`MujocoTruth` implements :class:`aavsim.sim.truth.Truth`.

One period T (the planner's step) is ``T / (Δt · n_hold)`` control updates; each update

1. measures every vehicle (position, heading = chassis yaw, speed along the heading),
2. runs the low-level controller (:mod:`aavsim.physics.control`) into ``data.ctrl``,
3. computes the water forces (:mod:`aavsim.physics.water`) into ``data.xfrc_applied``,
4. advances MuJoCo ``n_hold`` steps of Δt in one ``mj_step(..., nstep=n_hold)`` call
   (controls and water forces are held over them: a zero-order hold, by default 40 ms; the
   submerged volume is evaluated at the hull heights and tilts extrapolated half an interval
   ahead, which cancels the hold's half-interval lag that would otherwise eat the heave damping),
5. checks for divergence (non-finite ``qpos``/``qvel``, MuJoCo warnings such as bad QACC) and
   raises :class:`~aavsim.errors.PhysicsError` with the reason,
6. calls ``on_substep(sim_time_s)``.

Steps 1–3 run in plain Python floats over the few vehicles and bodies (one gather per MuJoCo
array, views into ``mjData`` captured once): numpy call overhead on 3-element arrays, not
arithmetic, was what they cost (``benchmarks/results/physics.md``).

The river level walks by eq (4) from the world stream exactly like
:class:`~aavsim.sim.truth.KinematicTruth` (the same draws in the same order, including the eq (5)
target noise draws, which the physics does not use — victims move by the current), so both
fidelities see the same river for a seed: ``depth_ref()`` after step k is the same number. Inside
the period the physical water level ramps linearly from d_ref[k] to d_ref[k+1] (a 0.1 m jump of
the whole river surface in one physics step would kick every hull in heave); the water mocap
plane and the current follow the ramped level.

Victims no longer in the problem (rescued or lost) are parked far outside the map, held against
gravity by an applied force, with their water forces off; their reported state stays at its
last value.
A victim the line-of-sight model says is sunk feels buoyancy against a plane below the surface
(:class:`~aavsim.physics.water.WaterParams` ``sink_depth_m``) and ducks under for the period.

Vehicle state: ``(p, q)`` the chassis origin, θ the chassis yaw (heading of its +x axis in the
horizontal plane), v the velocity of the chassis origin projected on the heading — over ground
on land, and *through the water* in the river (depth under the vehicle > 0), clipped at 0. Eq
(19) adds the current to v·(cos θ, sin θ), so v must be the speed relative to the water for the
planner's prediction to be consistent (reporting the over-ground projection would count the
current twice); on land both are the same.

Line of sight: ``mujoco.mj_ray`` from the vehicle's roof sensor site to the top of the victim's
box, geom group 0 only (the terrain, alone in it), excluding the vehicle's own chassis; the
terrain blocks when it is hit before the victim.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable, Mapping
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario
from aavsim.errors import ConfigError, PhysicsError
from aavsim.physics.control import Controller, ControllerGains, actuator_map, measured_speed
from aavsim.physics.water import FloatingBody, WaterForces, WaterParams

#: Called after each physics sub-step with the sim time in s (:class:`aavsim.sim.truth.Truth`).
SubstepCallback = Callable[[float], None]

_log = logging.getLogger("aavsim.physics")


def _log_mujoco_warning(message: str) -> None:
    _log.warning("MuJoCo: %s", message)


# MuJoCo's default warning handler appends to MUJOCO_LOG.TXT in the working directory; route its
# messages to Python logging instead (the per-step warning counters, which end an episode, are
# unaffected). A handler the user installed first is kept.
if mujoco.get_mju_user_warning() is None:
    mujoco.set_mju_user_warning(_log_mujoco_warning)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Default interval between control / water-force updates (s); see ``control_substeps``.
DEFAULT_UPDATE_S = 0.04
#: Where parked (rescued or lost) victims wait, far outside any map (m).
PARK_POS_M = (1.0e4, 1.0e4, 1.0e3)
#: MuJoCo warnings that end an episode as a physics failure.
FATAL_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS", "mjWARN_BADCTRL",
                  "mjWARN_CONTACTFULL", "mjWARN_CNSTRFULL")
_OPTIONS = ("timestep_s", "control_substeps", "gains", "water", "check_every_update")


def _gains(value: Any) -> ControllerGains:
    if value is None:
        return ControllerGains()
    if isinstance(value, ControllerGains):
        return value
    if isinstance(value, Mapping):
        names = {f.name for f in dataclasses.fields(ControllerGains)}
        bad = sorted(set(value) - names)
        if bad:
            raise ConfigError("fidelity options", f"gains.{bad[0]}",
                              f"expected one of {', '.join(sorted(names))}")
        return ControllerGains(**value)
    raise ConfigError("fidelity options", "gains", f"expected a mapping, got {value!r}")


class MujocoTruth:
    """The MuJoCo world of a scenario.

    Args:
        scenario: the scenario (arena, river, vehicles, victims, ``physics`` settings).
        rng: the world stream (the d_ref walk, eq 4).
        timestep_s: MuJoCo timestep override (default ``scenario.physics.timestep_s``).
        control_substeps: physics steps per control / water-force update (zero-order hold);
            default ``round(0.04 s / timestep)``.
        gains: :class:`ControllerGains` or a mapping of its fields.
        water: :class:`WaterParams` override.

    Attributes:
        model, data, arena: the compiled MuJoCo model, its data and the :class:`Arena`.
        fidelity: ``"mujoco"``.
        sim_time_s: simulated time (s).

    Raises:
        ConfigError: an unknown option or a value out of range.
    """

    fidelity = "mujoco"

    @property
    def scene(self) -> MujocoTruth:
        """This world is its own physics scene (``model``, ``data``, ``arena``)."""
        return self

    def __init__(self, scenario: Scenario, rng: np.random.Generator, **options: Any) -> None:
        unknown = sorted(set(options) - set(_OPTIONS))
        if unknown:
            raise ConfigError("fidelity options", unknown[0], f"expected one of {', '.join(_OPTIONS)}")
        from aavsim.physics.arena import build_arena

        self.scenario = scenario
        self._rng = rng
        dt = float(options.get("timestep_s") or scenario.physics.timestep_s)
        if not (0.0 < dt <= 0.02):
            raise ConfigError("fidelity options", "timestep_s", f"expected a number in (0, 0.02], got {dt!r}")
        period = scenario.episode.step_s
        hold = options.get("control_substeps")
        hold = max(1, round(DEFAULT_UPDATE_S / dt)) if hold is None else int(hold)
        if hold < 1:
            raise ConfigError("fidelity options", "control_substeps", f"expected an integer >= 1, got {hold!r}")
        n_updates = round(period / (dt * hold))
        if n_updates < 1 or abs(n_updates * dt * hold - period) > 1e-9 * max(period, 1.0):
            raise ConfigError("fidelity options", "control_substeps",
                              f"timestep × substeps must divide the period {period:g} s, "
                              f"got {dt:g} s × {hold}")
        self._dt, self._hold, self._n_updates = dt, hold, n_updates
        self._lead_s = 0.5 * dt * hold if hold > 1 else 0.0
        self.arena = build_arena(scenario)
        self.model = self.arena.model
        self.model.opt.timestep = dt
        self.data = self.arena.initial_data()
        m, d = self.model, self.data
        self._veh = self.arena.vehicles
        self._vic = self.arena.victims
        params = options.get("water") or WaterParams()
        if not isinstance(params, WaterParams):
            raise ConfigError("fidelity options", "water", f"expected WaterParams, got {params!r}")
        bodies = [FloatingBody(v.body_id, v.dof_adr, v.hull_half_extents_m, v.hull_center_m,
                               params.vehicle_cd, params.vehicle_linear_nspm3) for v in self._veh]
        bodies += [FloatingBody(t.body_id, t.dof_adr, t.half_extents_m, (0.0, 0.0, 0.0),
                                params.victim_cd, params.victim_linear_nspm3) for t in self._vic]
        self.water = WaterForces(bodies, scenario.terrain, scenario.river, params)
        self.controller = Controller(scenario, actuator_map(m, self._veh), m.actuator_ctrlrange,
                                     _gains(options.get("gains")))
        self._nv = len(self._veh)
        self._veh_weight = -float(m.opt.gravity[2]) * np.array([v.mass_kg for v in self._veh])
        self._veh_lin_drag = self.water.lin[:self._nv, 0].copy()
        self._veh_quad_drag = self.water.quad[:self._nv, 0].copy()
        self._veh_body = np.array([v.body_id for v in self._veh], dtype=np.int64)
        self._ones3 = np.ones(3)
        self._veh_lin = np.array([[v.dof_adr + i for i in range(3)] for v in self._veh],
                                 dtype=np.int64).reshape(-1, 3)
        self._vic_body = np.array([t.body_id for t in self._vic], dtype=np.int64)
        self._vic_lin = np.array([[t.dof_adr + i for i in range(3)] for t in self._vic],
                                 dtype=np.int64).reshape(-1, 3)
        self._warn_ids = np.array([int(getattr(mujoco.mjtWarning, w)) for w in FATAL_WARNINGS])
        # Views into mjData captured once (the hot loop reads them every update).
        self._warn_number, self._qpos, self._qvel = d.warning.number, d.qpos, d.qvel
        self._water_mocap = self.arena.water_mocap
        self._veh_dof6 = np.array([[v.dof_adr + i for i in range(6)] for v in self._veh],
                                  dtype=np.int64).reshape(-1, 6)
        self._veh_weight_l = self._veh_weight.tolist()
        self._veh_lin_drag_l = self._veh_lin_drag.tolist()
        self._veh_quad_drag_l = self._veh_quad_drag.tolist()
        self._d_ref = scenario.river.depth_ref_m
        self.sim_time_s = 0.0
        self._active = np.ones(len(self._vic), dtype=bool)
        self._parked = np.zeros(0, dtype=np.int64)
        self._park_wrench = np.zeros((0, 6))
        # Victims start with the local river velocity (as in the kinematic world).
        mujoco.mj_kinematics(m, d)
        if len(self._vic):
            pos = d.xpos[self._vic_body]
            cur = world.current_velocity(scenario.terrain, scenario.river, pos[:, 0], pos[:, 1],
                                         self._d_ref)
            d.qvel[self._vic_lin[:, 0]] = cur[:, 0]
            d.qvel[self._vic_lin[:, 1]] = cur[:, 1]
        d.mocap_pos[self.arena.water_mocap, 2] = self._d_ref
        mujoco.mj_forward(m, d)
        self._last_targets = self._target_rows()
        self._ray_group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
        self._ray_geom = np.zeros(1, dtype=np.int32)
        self._noise_shape = np.zeros((len(self._vic), 4))

    # -- state -------------------------------------------------------------------------
    def _vehicle_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        d = self.data
        pos = d.xpos[self._veh_body]
        mat = d.xmat[self._veh_body]
        heading = np.arctan2(mat[:, 3], mat[:, 0])  # chassis +x projected on the ground
        lin = d.qvel[self._veh_lin]
        # Yaw rate: world z of the body-frame angular velocity (third row of R).
        yaw_rate = (mat[:, 6:9] * d.qvel[self._veh_lin + 3]) @ self._ones3
        return pos, heading, lin, yaw_rate

    def _speed(self, pos: FloatArray, heading: FloatArray, lin: FloatArray) -> FloatArray:
        s = self.scenario
        wet = world.in_river(s.terrain, pos[:, 0], pos[:, 1], self._d_ref)
        cur = world.current_velocity(s.terrain, s.river, pos[:, 0], pos[:, 1], self._d_ref)
        return measured_speed(lin, heading, cur, wet)

    def vehicle_states(self) -> FloatArray:
        pos, heading, lin, _ = self._vehicle_arrays()
        v = np.maximum(self._speed(pos, heading, lin), 0.0)
        return np.column_stack([pos[:, 0], pos[:, 1], v, heading])

    def vehicle_poses(self) -> FloatArray:
        d = self.data
        return np.column_stack([d.xpos[self._veh_body], d.xquat[self._veh_body]])

    def _target_rows(self) -> FloatArray:
        d = self.data
        if not len(self._vic):
            return np.zeros((0, 4))
        pos = d.xpos[self._vic_body]
        vel = d.qvel[self._vic_lin]
        return np.column_stack([pos[:, 0], vel[:, 0], pos[:, 1], vel[:, 1]])

    def target_states(self) -> FloatArray:
        rows = self._target_rows()
        return np.where(self._active[:, None], rows, self._last_targets)

    def depth_ref(self) -> float:
        return self._d_ref

    # -- stepping ----------------------------------------------------------------------
    def _park(self, newly: NDArray[np.int64]) -> None:
        m, d = self.model, self.data
        for j in newly:
            h = self._vic[int(j)]
            d.qpos[h.qpos_adr:h.qpos_adr + 3] = np.array(PARK_POS_M) + np.array([10.0 * j, 0.0, 0.0])
            d.qpos[h.qpos_adr + 3:h.qpos_adr + 7] = (1.0, 0.0, 0.0, 0.0)
            d.qvel[h.dof_adr:h.dof_adr + 6] = 0.0
            self.water.enabled[len(self._veh) + int(j)] = False
        self._parked = self._vic_body[~self._active]
        g = -float(m.opt.gravity[2])
        self._park_wrench = np.zeros((self._parked.size, 6))
        self._park_wrench[:, 2] = g * m.body_subtreemass[self._parked]
        mujoco.mj_forward(m, d)

    def _check(self, update: int) -> None:
        """Raise :class:`PhysicsError` after a fatal MuJoCo warning or a non-finite state."""
        if self._warn_number[self._warn_ids].any():
            where = f"(update {update} of {self._n_updates} in the period)"
            d = self.data
            for name, w in zip(FATAL_WARNINGS, self._warn_ids, strict=True):
                if d.warning[w].number > 0:
                    raise PhysicsError(f"MuJoCo warning {name[7:]} (index {d.warning[w].lastinfo}) "
                                       f"at t = {self.sim_time_s:.3f} s {where}")
        # One sum per vector: NaN or inf anywhere makes it non-finite.
        if not math.isfinite(float(self._qpos.sum()) + float(self._qvel.sum())):
            raise PhysicsError(f"non-finite qpos/qvel at t = {self.sim_time_s:.3f} s "
                               f"(update {update} of {self._n_updates} in the period)")

    def step(self, controls: FloatArray, active: BoolArray, sunk: BoolArray,
             on_substep: SubstepCallback | None = None) -> None:
        s = self.scenario
        m, d = self.model, self.data
        active = np.asarray(active, dtype=bool)
        newly = np.flatnonzero(self._active & ~active).astype(np.int64)
        if newly.size:
            self._last_targets = np.where(self._active[:, None], self._target_rows(), self._last_targets)
            self._active = self._active & active
            self._park(newly)
        nveh = self._nv
        sunk_now = np.asarray(sunk, dtype=bool) & self._active
        offsets = self.water.level_offset_m.copy()
        offsets[nveh:] = np.where(sunk_now, self.water.params.sink_depth_m, 0.0)
        self.water.set_level_offsets(offsets)
        controls = np.asarray(controls, dtype=float).reshape(nveh, 2)

        pos, heading, lin, _ = self._vehicle_arrays()
        wet = world.in_river(s.terrain, pos[:, 0], pos[:, 1], self._d_ref)
        cur = world.current_velocity(s.terrain, s.river, pos[:, 0], pos[:, 1], self._d_ref)
        self.controller.set_command(controls, measured_speed(lin, heading, cur, wet), heading, wet)
        t0 = self.sim_time_s
        dt_update = self._dt * self._hold
        # Same world-stream draws as KinematicTruth: eq (5) noise (unused here), then eq (4).
        # (``world.target_step`` draws them through ``multivariate_normal``, which consumes
        # exactly one standard normal per state component; the values are not needed here.)
        if s.target_motion.accel_noise_m2ps3 > 0.0:
            self._rng.standard_normal(self._noise_shape.shape)
        d_start = self._d_ref
        d_end = world.depth_ref_walk(d_start, s.river.depth_walk_var_m2, self._rng)
        wet_l = wet.tolist()
        weight, lin_drag, quad_drag = self._veh_weight_l, self._veh_lin_drag_l, self._veh_quad_drag_l
        sw, se = s.terrain.slope_west, s.terrain.slope_east
        c1, c2 = s.river.c1_mps, s.river.c2
        for u in range(self._n_updates):
            level = d_start + (d_end - d_start) * (u + 1) / self._n_updates
            d.mocap_pos[self._water_mocap, 2] = level
            # Vehicle state in plain floats (a few vehicles: faster than numpy calls).
            mats, ps, qv = (d.xmat[self._veh_body].tolist(), d.xpos[self._veh_body, 0].tolist(),
                            d.qvel[self._veh_dof6].tolist())
            frac = self.water.fraction.tolist()
            headings, speeds, yaws, resists = [], [], [], []
            for i in range(nveh):
                r, (vx, vy, _, w0, w1, w2) = mats[i], qv[i]
                th = math.atan2(r[3], r[0])  # chassis +x projected on the ground
                # Speed along the heading through the water (current (0, −w), eq 1) when wet.
                p = ps[i]
                depth = level - (se * p if p > 0.0 else -sw * p)
                if wet_l[i] and depth > 0.0:
                    w = c1 * (math.log(depth) + c2)
                    if w > 0.0:
                        vy += w
                v = vx * math.cos(th) + vy * math.sin(th)
                headings.append(th)
                speeds.append(v)
                yaws.append(r[6] * w0 + r[7] * w1 + r[8] * w2)  # world z of the body-frame ω
                # Known resistance along the heading: slope gravity (R[2,0] = sin pitch, nose up
                # > 0) and the water model's hull drag at this speed.
                resists.append(weight[i] * r[6] + frac[i] * (lin_drag[i] + quad_drag[i] * abs(v)) * v)
            self.controller.update(d.ctrl, u * dt_update, dt_update, speeds, headings, yaws, resists)
            self.water.apply(d, level, self._lead_s)
            if self._parked.size:  # hold parked victims against gravity
                d.xfrc_applied[self._parked] = self._park_wrench
            mujoco.mj_step(m, d, self._hold)
            self.sim_time_s = t0 + (u + 1) * dt_update
            self._check(u + 1)
            if on_substep is not None:
                on_substep(self.sim_time_s)
        self.sim_time_s = t0 + s.episode.step_s
        self._d_ref = d_end

    def line_of_sight(self, vehicle: int, targets: NDArray[np.int64]) -> BoolArray:
        m, d = self.model, self.data
        h = self._veh[vehicle]
        start = d.site_xpos[h.sensor_site].copy()
        out = np.ones(len(targets), dtype=bool)
        for k, j in enumerate(np.asarray(targets, dtype=np.int64)):
            vic = self._vic[int(j)]
            end = d.xpos[vic.body_id] + d.xmat[vic.body_id].reshape(3, 3)[:, 2] * vic.half_extents_m[2]
            vec = end - start
            if not np.any(vec):
                continue
            x = mujoco.mj_ray(m, d, start, vec, self._ray_group, 1, h.body_id, self._ray_geom)
            out[k] = not (0.0 <= x < 1.0 - 1e-6)
        return out

    def close(self) -> None:
        pass

    @property
    def timestep_s(self) -> float:
        """The MuJoCo timestep (s)."""
        return self._dt

    @property
    def control_substeps(self) -> int:
        """Physics steps per control / water-force update."""
        return self._hold


__all__ = ["FATAL_WARNINGS", "MujocoTruth"]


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

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario, build_options, spec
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
#: Where option errors come from in messages (``aavsim: error: fidelity options: <field>: ...``).
OPTIONS_SOURCE = "fidelity options"


@dataclass(frozen=True)
class MujocoOptions:
    """Options of the MuJoCo world (``MujocoTruth(..., **options)``), validated by
    :func:`aavsim.config.build_options`.

    Attributes:
        timestep_s: MuJoCo timestep Δt (s); default the scenario's ``physics.timestep_s``.
        control_substeps: physics steps per control / water-force update (zero-order hold);
            0 means ``round(0.04 s / Δt)``.
        victims_in_scene: build the victims as MuJoCo bodies; when false the scene has none and
            the caller carries the victims (:class:`MujocoTruth`).
    """

    timestep_s: float = spec(0.01, lo=0.0, hi=0.02, lo_open=True)
    control_substeps: int = spec(0, lo=0)
    victims_in_scene: bool = True


def _gains(value: Any) -> ControllerGains:
    if value is None:
        return ControllerGains()
    if isinstance(value, ControllerGains):
        return value
    if isinstance(value, Mapping):
        try:
            return build_options(ControllerGains, value, OPTIONS_SOURCE)
        except ConfigError as exc:
            raise ConfigError(exc.source, f"gains.{exc.field}", exc.allowed) from None
    raise ConfigError(OPTIONS_SOURCE, "gains", f"expected a mapping, got {value!r}")


def _options(scenario: Scenario, options: Mapping[str, Any]
             ) -> tuple[MujocoOptions, ControllerGains, WaterParams | None]:
    """Split and validate ``MujocoTruth``'s keyword options."""
    rest = {k: v for k, v in options.items() if k not in ("gains", "water")}
    if rest.get("timestep_s") is None:
        rest["timestep_s"] = scenario.physics.timestep_s
    if rest.get("control_substeps") is None:
        rest.pop("control_substeps", None)
    opts = build_options(MujocoOptions, rest, OPTIONS_SOURCE)
    water = options.get("water")
    if water is not None and not isinstance(water, WaterParams):
        raise ConfigError(OPTIONS_SOURCE, "water", f"expected WaterParams, got {water!r}")
    return opts, _gains(options.get("gains")), water


def _updates_per_period(period: float, dt: float, hold_option: int) -> tuple[int, int]:
    """(physics steps per update, updates per period) for timestep ``dt``."""
    hold = max(1, round(DEFAULT_UPDATE_S / dt)) if hold_option == 0 else hold_option
    n_updates = round(period / (dt * hold))
    if n_updates < 1 or abs(n_updates * dt * hold - period) > 1e-9 * max(period, 1.0):
        raise ConfigError(OPTIONS_SOURCE, "control_substeps",
                          f"timestep × substeps must divide the period {period:g} s, "
                          f"got {dt:g} s × {hold}")
    return hold, n_updates


class _Diagnostics:
    """Peak contact force, peak chassis acceleration and MuJoCo warning counts of an episode.

    Sampled after every control update (the last physics step of each hold): the contact normal
    forces from ``efc_force`` (pyramidal cone: the sum of a contact's pyramid edge forces;
    elliptic: its first row) and the vehicles' chassis acceleration ``qacc`` of the free joint's
    linear part (the kinematic acceleration of the chassis origin, so gravity is excluded: a
    vehicle at rest reads 0).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, vehicles: Any, dt: float) -> None:
        self.model, self.data, self.dt = model, data, dt
        self._lin = np.array([[v.dof_adr + i for i in range(3)] for v in vehicles],
                             dtype=np.int64).reshape(-1, 3)
        self._elliptic = int(model.opt.cone) == int(mujoco.mjtCone.mjCONE_ELLIPTIC)
        self._terrain_body = 0
        self.reset()

    def reset(self) -> None:
        self.peak_force_n, self.peak_body, self.peak_accel = 0.0, "", 0.0

    def sample(self) -> None:
        d = self.data
        ncon = d.ncon
        if ncon:
            con = d.contact
            adr = con.efc_address[:ncon]
            if self._elliptic:
                normal = d.efc_force[adr]
            else:
                dim = con.dim[:ncon]
                rows = np.maximum(2 * (dim - 1), 1)
                idx = adr[:, None] + np.arange(int(rows.max()))[None, :]
                mask = np.arange(int(rows.max()))[None, :] < rows[:, None]
                normal = (d.efc_force[np.where(mask, idx, adr[:, None])] * mask).sum(axis=1)
            k = int(np.argmax(normal))
            if normal[k] > self.peak_force_n:
                self.peak_force_n = float(normal[k])
                self.peak_body = self._body_name(int(con.geom1[k]), int(con.geom2[k]))
        if self._lin.size:
            acc = d.qacc[self._lin]
            a = float(np.sqrt((acc * acc).sum(axis=1)).max())
            if a > self.peak_accel:
                self.peak_accel = a

    def _body_name(self, g1: int, g2: int) -> str:
        m = self.model
        b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
        b = b2 if b1 == self._terrain_body else b1
        return str(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body {b}")

    def as_dict(self) -> dict[str, Any]:
        warnings = {mujoco.mjtWarning(i).name: int(w.number)
                    for i, w in enumerate(self.data.warning) if w.number}
        return {"peak_contact_force_N": self.peak_force_n, "peak_contact_body": self.peak_body,
                "peak_accel_mps2": self.peak_accel, "warnings": warnings, "timestep_s": self.dt}


class MujocoTruth:
    """The MuJoCo world of a scenario.

    Args:
        scenario: the scenario (arena, river, vehicles, victims, ``physics`` settings).
        rng: the world stream (the d_ref walk, eq 4).
        **options: :class:`MujocoOptions` fields (``timestep_s``, ``control_substeps``,
            ``victims_in_scene``), ``gains`` (:class:`ControllerGains` or a mapping of its
            fields) and ``water`` (a :class:`WaterParams` override).

    With ``victims_in_scene=False`` the scene has no victim bodies: the victims are the caller's
    (e.g. a numpy drift process), :meth:`target_states` returns an empty (0, 4) array,
    :meth:`step` ignores ``active`` and ``sunk`` and draws only the eq (4) river walk from the
    world stream (the caller draws its victims' noise), and :meth:`line_of_sight_points` gives
    the terrain line of sight to any points.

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
        from aavsim.physics.arena import build_arena

        opts, gains, water = _options(scenario, options)
        self.scenario = scenario
        self.options = opts
        self._rng = rng
        self._dt = opts.timestep_s
        self._hold, self._n_updates = _updates_per_period(scenario.episode.step_s, self._dt,
                                                          opts.control_substeps)
        self._lead_s = 0.5 * self._dt * self._hold if self._hold > 1 else 0.0
        self.arena = build_arena(scenario, victims=opts.victims_in_scene)
        self.model = self.arena.model
        self.model.opt.timestep = self._dt
        self.data = self.arena.initial_data()
        self._veh = self.arena.vehicles
        self._vic = self.arena.victims
        self._nv = len(self._veh)
        self._init_water(water or WaterParams())
        self.controller = Controller(scenario, actuator_map(self.model, self._veh),
                                     self.model.actuator_ctrlrange, gains)
        self._init_indices()
        self._init_state()

    def _init_water(self, params: WaterParams) -> None:
        bodies = [FloatingBody(v.body_id, v.dof_adr, v.hull_half_extents_m, v.hull_center_m,
                               params.vehicle_cd, params.vehicle_linear_nspm3) for v in self._veh]
        bodies += [FloatingBody(t.body_id, t.dof_adr, t.half_extents_m, (0.0, 0.0, 0.0),
                                params.victim_cd, params.victim_linear_nspm3) for t in self._vic]
        self.water = WaterForces(bodies, self.scenario.terrain, self.scenario.river, params)
        weight = -float(self.model.opt.gravity[2]) * np.array([v.mass_kg for v in self._veh])
        self._veh_weight_l = weight.tolist()
        self._veh_lin_drag_l = self.water.lin[:self._nv, 0].tolist()
        self._veh_quad_drag_l = self.water.quad[:self._nv, 0].tolist()

    def _init_indices(self) -> None:
        """Index arrays and views into ``mjData`` captured once (the hot loop reads them)."""
        d = self.data

        def dofs(handles: Any, k: int) -> NDArray[np.int64]:
            return np.array([[h.dof_adr + i for i in range(k)] for h in handles],
                            dtype=np.int64).reshape(-1, k)

        self._veh_body = np.array([v.body_id for v in self._veh], dtype=np.int64)
        self._veh_lin, self._veh_dof6 = dofs(self._veh, 3), dofs(self._veh, 6)
        self._vic_body = np.array([t.body_id for t in self._vic], dtype=np.int64)
        self._vic_lin = dofs(self._vic, 3)
        self._ones3 = np.ones(3)
        self._warn_ids = np.array([int(getattr(mujoco.mjtWarning, w)) for w in FATAL_WARNINGS])
        self._warn_number, self._qpos, self._qvel = d.warning.number, d.qpos, d.qvel
        self._water_mocap = self.arena.water_mocap
        self._ray_group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
        self._ray_geom = np.zeros(1, dtype=np.int32)
        self._diag = _Diagnostics(self.model, self.data, self._veh, self._dt)

    def _init_state(self) -> None:
        """Victims at the local river velocity (as in the kinematic world), water at d_ref."""
        m, d, s = self.model, self.data, self.scenario
        self._d_ref = s.river.depth_ref_m
        self.sim_time_s = 0.0
        self._active = np.ones(len(self._vic), dtype=bool)
        self._parked = np.zeros(0, dtype=np.int64)
        self._park_wrench = np.zeros((0, 6))
        mujoco.mj_kinematics(m, d)
        if len(self._vic):
            pos = d.xpos[self._vic_body]
            cur = world.current_velocity(s.terrain, s.river, pos[:, 0], pos[:, 1], self._d_ref)
            d.qvel[self._vic_lin[:, 0]] = cur[:, 0]
            d.qvel[self._vic_lin[:, 1]] = cur[:, 1]
        d.mocap_pos[self.arena.water_mocap, 2] = self._d_ref
        mujoco.mj_forward(m, d)
        self._last_targets = self._target_rows()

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
        self._begin_period(np.asarray(controls, dtype=float).reshape(self._nv, 2), active, sunk)
        t0 = self.sim_time_s
        dt_update = self._dt * self._hold
        d_start = self._d_ref
        d_end = world.depth_ref_walk(d_start, s.river.depth_walk_var_m2, self._rng)
        m, d = self.model, self.data
        for u in range(self._n_updates):
            level = d_start + (d_end - d_start) * (u + 1) / self._n_updates
            d.mocap_pos[self._water_mocap, 2] = level
            speeds, headings, yaws, resists = self._control_inputs(level)
            self.controller.update(d.ctrl, u * dt_update, dt_update, speeds, headings, yaws, resists)
            self.water.apply(d, level, self._lead_s)
            if self._parked.size:  # hold parked victims against gravity
                d.xfrc_applied[self._parked] = self._park_wrench
            mujoco.mj_step(m, d, self._hold)
            self.sim_time_s = t0 + (u + 1) * dt_update
            self._check(u + 1)
            self._diag.sample()
            if on_substep is not None:
                on_substep(self.sim_time_s)
        self.sim_time_s = t0 + s.episode.step_s
        self._d_ref = d_end

    def _begin_period(self, controls: FloatArray, active: BoolArray, sunk: BoolArray) -> None:
        """Park newly removed victims, set the sinking planes, start the controller's period and
        draw the eq (5) target noise (the same world-stream draws as the kinematic world)."""
        s = self.scenario
        if len(self._vic):
            active = np.asarray(active, dtype=bool)
            newly = np.flatnonzero(self._active & ~active).astype(np.int64)
            if newly.size:
                self._last_targets = np.where(self._active[:, None], self._target_rows(),
                                              self._last_targets)
                self._active = self._active & active
                self._park(newly)
            offsets = self.water.level_offset_m.copy()
            offsets[self._nv:] = np.where(np.asarray(sunk, dtype=bool) & self._active,
                                          self.water.params.sink_depth_m, 0.0)
            self.water.set_level_offsets(offsets)
            # The kinematic world's eq (5) draws, made through its kernel (values unused here).
            world.target_step(self._target_rows(), s.episode.step_s,
                              s.target_motion.accel_noise_m2ps3, self._rng)
        pos, heading, lin, _ = self._vehicle_arrays()
        wet = world.in_river(s.terrain, pos[:, 0], pos[:, 1], self._d_ref)
        cur = world.current_velocity(s.terrain, s.river, pos[:, 0], pos[:, 1], self._d_ref)
        self._wet_l = wet.tolist()
        v = measured_speed(lin, heading, cur, wet)
        self.controller.set_command(controls, np.column_stack([pos[:, 0], pos[:, 1], v, heading]),
                                    self._d_ref)

    def _control_inputs(self, level: float) -> tuple[list[float], list[float], list[float], list[float]]:
        """Per vehicle, in plain floats (a few vehicles: faster than numpy calls): speed along
        the heading (through the water when wet, current (0, −w) of eq 1), heading, yaw rate and
        the known resistance along the heading (slope gravity, R[2,0] = sin pitch with the nose
        up > 0, and the water model's hull drag at this speed)."""
        d, s = self.data, self.scenario
        mats, qv = d.xmat[self._veh_body].tolist(), d.qvel[self._veh_dof6].tolist()
        w_cur = world.surface_speed(s.river, world.river_depth(
            s.terrain, d.xpos[self._veh_body, 0], None, level)).tolist()
        frac = self.water.fraction.tolist()
        weight, lin_drag, quad_drag = self._veh_weight_l, self._veh_lin_drag_l, self._veh_quad_drag_l
        headings, speeds, yaws, resists = [], [], [], []
        for i in range(self._nv):
            r, (vx, vy, _, w0, w1, w2) = mats[i], qv[i]
            th = math.atan2(r[3], r[0])  # chassis +x projected on the ground
            if self._wet_l[i]:
                vy += w_cur[i]
            v = vx * math.cos(th) + vy * math.sin(th)
            headings.append(th)
            speeds.append(v)
            yaws.append(r[6] * w0 + r[7] * w1 + r[8] * w2)  # world z of the body-frame ω
            resists.append(weight[i] * r[6] + frac[i] * (lin_drag[i] + quad_drag[i] * abs(v)) * v)
        return speeds, headings, yaws, resists

    def diagnostics(self) -> dict[str, Any]:
        """How sane the physics stayed since the start of the episode.

        Returns:
            ``{"peak_contact_force_N": float, "peak_contact_body": str, "peak_accel_mps2": float,
            "warnings": {name: count}, "timestep_s": float}``: the largest contact normal force
            (N) and the body that felt it (the non-terrain body of the contact), the largest
            chassis acceleration (m/s², gravity excluded), every MuJoCo warning raised (name →
            count; a fatal one also ends the episode), and the MuJoCo timestep (s). Forces and
            accelerations are sampled after every control update.
        """
        return self._diag.as_dict()

    def line_of_sight(self, vehicle: int, targets: NDArray[np.int64]) -> BoolArray:
        """Terrain line of sight from a vehicle's sensor site to the top of victim boxes."""
        d = self.data
        ends = np.zeros((len(targets), 3))
        for k, j in enumerate(np.asarray(targets, dtype=np.int64)):
            vic = self._vic[int(j)]
            ends[k] = d.xpos[vic.body_id] + d.xmat[vic.body_id].reshape(3, 3)[:, 2] * vic.half_extents_m[2]
        return self.line_of_sight_points(vehicle, ends)

    def line_of_sight_points(self, vehicle: int, points_m: FloatArray) -> BoolArray:
        """Terrain line of sight from a vehicle's sensor site to world points (K, 3) in m (for
        victims the scene does not carry); true where the terrain does not block the segment."""
        m, d = self.model, self.data
        h = self._veh[vehicle]
        start = d.site_xpos[h.sensor_site].copy()
        pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
        out = np.ones(len(pts), dtype=bool)
        for k in range(len(pts)):
            vec = pts[k] - start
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


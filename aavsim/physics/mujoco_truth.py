"""The MuJoCo fidelity's true world: :class:`MujocoTruth` implements :class:`aavsim.sim.truth.Truth`.

One period T (the planner's step) is ``T / (Δt · n_hold)`` control updates; each update

1. measures every vehicle (position, heading = chassis yaw, speed along the heading, the front
   wheels' contact loads and spin, the jets' submersion),
2. runs the low-level controller (:mod:`aavsim.physics.control`) into ``data.ctrl`` (and the
   brakes into the spin joints' ``dof_frictionloss``),
3. computes the water forces (:mod:`aavsim.physics.water`) into ``data.xfrc_applied`` and the
   added mass (scaled by submersion) into the free joints' ``dof_armature``,
4. advances MuJoCo ``n_hold`` steps of Δt in one ``mj_step(..., nstep=n_hold)`` call
   (controls and water forces are held over them: a zero-order hold, by default 100 ms; the
   submerged volume is evaluated at the hull heights and tilts extrapolated half an interval
   ahead, which cancels the hold's half-interval lag that would otherwise eat the heave damping),
5. checks for divergence (non-finite ``qpos``/``qvel``, MuJoCo warnings such as bad QACC) and
   raises :class:`~aavsim.errors.PhysicsError` with the reason, and samples the contact loads
   and the diagnostics (:mod:`aavsim.physics.contacts`),
6. calls ``on_substep(sim_time_s)``.

Steps 1–3 and the reads of step 5 are compiled kernels (:mod:`aavsim.physics._kernels`, numba;
views into ``mjData`` captured once): on a handful of vehicles and bodies numpy's per-call
overhead, not arithmetic, was what the Python versions cost. The plain-Python versions stay as
the reference (``MujocoTruth.compiled = False``): both give the same physics bit for bit
(``tests/test_mujoco_truth.py``, ``benchmarks/results/physics.md``).

With no observer callback a whole period is one compiled call
(:func:`aavsim.physics._kernels.period_updates`, ``MujocoTruth.fused``): the level and turbulence
schedule of each update, steps 1–5 and the peak reads, update after update, returning to Python
only for what Python reads (touching fenders, the body of a new contact-force peak, a rebound's
end, a failed state check), which finishes that update before the call resumes. With a callback
(observers sample at 20 Hz) the period runs an update at a time as above. The period's start
(the controller's references, ``Controller.set_command``), the vehicles' planar state and the
sensing's line of sight on the V are compiled too (:func:`~aavsim.physics._kernels.period_command`,
:func:`~aavsim.physics._kernels.planar_state`, :func:`~aavsim.physics._kernels.sight_split_planes`);
all bit-identical to the per-update path and the plain-Python reference.

World stream, per period: the victims' turbulent perturbations (two normals per victim, in
victim order, :class:`aavsim.drift.Turbulence` over T), then the eq (4) river walk. Inside the
period the physical water level ramps linearly from d_ref[k] to d_ref[k+1] (a 0.1 m jump of the
whole river surface in one physics step would kick every hull in heave); the water mocap plane
and the current follow the ramped level, and the water itself rises with its surface
(``WaterForces.level_rate_mps``: the drag acts on velocities relative to it). A plane moving
through still water would instead leave a nearly neutral victim behind: before this, with eq (4)'s
0.1 m-per-step walk, victims that were not sinking spent about two thirds of the time more than
5 cm under the surface.

Victims: each feels the water velocity ``w(p, q) + u`` (the eq (1) current plus its own
Ornstein–Uhlenbeck perturbation u, linear in time over the period, so its acceleration is
piecewise constant) through the drag, and the flow's acceleration through the Froude–Krylov and
added-mass force (:class:`~aavsim.physics.water.WaterForces`); being nearly neutrally buoyant, a
victim follows the water, and its velocity variance grows as q_a·t (eq 5's statistics). A victim
the sensing model says is sinking loses ``sink_volume_loss_m3`` of buoyancy for the period and
goes under; released, it floats back up. The sensor sees a victim only when the top of its box
is within ``SURFACE_TOLERANCE_M`` of the surface (:meth:`MujocoTruth.line_of_sight`).
Victims no longer in the problem (rescued or lost) are parked far outside the map, held against
gravity by an applied force, with their water forces off; their reported state stays at its
last value.

Vehicle state: ``(p, q)`` the chassis origin, θ the chassis yaw (heading of its +x axis in the
horizontal plane), v the velocity of the chassis origin projected on the heading — over ground
on land, and *through the water* in the river (depth under the vehicle > 0), clipped at 0. Eq
(19) adds the current to v·(cos θ, sin θ), so v must be the speed relative to the water for the
planner's prediction to be consistent (reporting the over-ground projection would count the
current twice); on land both are the same.

Line of sight (terrain): the V-valley is two planes and the space above them is convex, so the
segment from the vehicle's sensor (on its mast, ``sensor.mast_height_m`` above the chassis
origin) to a victim is clear exactly when the victim's top is above the terrain: analytic, no
ray. With any other terrain collision (``"heightfield"``; a grid terrain's ``"wheel_planes"``)
``mujoco.mj_ray`` is cast against the terrain heightfield (geom group 0) instead; both give the
same answer on the V-valley (``tests/test_mujoco_truth.py``), and on a grid terrain the ray
agrees with :func:`aavsim.terrain.line_of_sight`'s march but where the segment grazes the ground
within a few centimetres (≥ 99.5 % of random segments, ``tests/test_physics_grid.py``).

Grid terrains (``terrain.grid``): the water forces see each hull's local surface and the current
along the channel (:mod:`aavsim.physics.water`); the controller measures the speed through that
water and the jets' submersion under that surface; a victim is at the surface when its top is
within ``SURFACE_TOLERANCE_M`` of the local surface; the wheels' ground planes are placed before
every physics step (:class:`aavsim.physics.arena.WheelPlanes`).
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

from aavsim import fmath, world
from aavsim.config import Scenario, build_options, spec
from aavsim.drift import Turbulence
from aavsim.errors import ConfigError, PhysicsError
from aavsim.physics import _kernels, _rawstep
from aavsim.physics.contacts import ContactMonitor, VehicleContactEvent
from aavsim.physics.control import Controller, ControllerGains, WheelState, actuator_map, measured_speed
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
DEFAULT_UPDATE_S = 0.1
#: Longest interval between two ``on_substep`` callbacks (s): observers sample at 20 Hz.
CALLBACK_S = 0.05
#: Where parked (rescued or lost) victims wait, far north of any map and high above the valley
#: planes (which are infinite) (m).
PARK_POS_M = (0.0, 1.0e4, 1.0e3)
#: A victim is visible when the top of its box is at most this far under the surface (m).
SURFACE_TOLERANCE_M = 0.05
#: Jet nozzle radius (m): a jet's thrust scales with the submerged share of its nozzle height.
JET_RADIUS_M = 0.09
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
            0 means ``round(0.1 s / Δt)``.
        victims_in_scene: build the victims as MuJoCo bodies; when false the scene has none and
            the caller carries the victims (:class:`MujocoTruth`).
        terrain_collision: ``"planes"`` (the V-valley's two planes), ``"heightfield"`` or
            ``"wheel_planes"`` (a grid terrain's: the hulls and victims on the heightfield, each
            wheel on the plane of the heightfield's triangle under it;
            :func:`aavsim.physics.arena.build_arena`);
            also selects the analytic (planes) or the ray-cast line of sight. Unset (None):
            ``"planes"`` on the V, ``"wheel_planes"`` on a grid terrain; ``"planes"`` is refused
            on a grid terrain and ``"wheel_planes"`` on the V.
        diagnostics_every_step: read the peaks of :meth:`MujocoTruth.diagnostics` (largest
            contact force, chassis acceleration) after every physics step, so a single-step peak
            is never missed (default; one ``mj_step`` call and one compiled read per step, ≈ 2 µs:
            ≈ 7 % of the physics CPU at 20 ms on land); false reads them after every control
            update only (the last step of each hold).
    """

    timestep_s: float = spec(0.02, lo=0.0, hi=0.02, lo_open=True)
    control_substeps: int = spec(0, lo=0)
    victims_in_scene: bool = True
    terrain_collision: str = spec("planes", choices=("planes", "heightfield", "wheel_planes"))
    diagnostics_every_step: bool = True


def _gains(value: Any, tyre_ground_mu: float) -> ControllerGains:
    """The controller's gains; its traction and brake limits are the scenario's tyre friction
    unless given."""
    grip = {"traction_mu": tyre_ground_mu, "brake_mu": tyre_ground_mu}
    if value is None:
        return ControllerGains(traction_mu=tyre_ground_mu, brake_mu=tyre_ground_mu)
    if isinstance(value, ControllerGains):
        return value
    if isinstance(value, Mapping):
        try:
            return build_options(ControllerGains, {**grip, **value}, OPTIONS_SOURCE)
        except ConfigError as exc:
            raise ConfigError(exc.source, f"gains.{exc.field}", exc.allowed) from None
    raise ConfigError(OPTIONS_SOURCE, "gains", f"expected a mapping, got {value!r}")


def _options(scenario: Scenario, options: Mapping[str, Any]
             ) -> tuple[MujocoOptions, ControllerGains, WaterParams]:
    """Split and validate ``MujocoTruth``'s keyword options; the water density is the scenario's
    unless a ``water`` override is given."""
    rest = {k: v for k, v in options.items() if k not in ("gains", "water")}
    if rest.get("timestep_s") is None:
        rest["timestep_s"] = scenario.physics.timestep_s
    if rest.get("control_substeps") is None:
        rest.pop("control_substeps", None)
    from aavsim.physics.arena import terrain_collision_of

    if rest.get("terrain_collision") is None:
        rest["terrain_collision"] = terrain_collision_of(scenario, None)
    opts = build_options(MujocoOptions, rest, OPTIONS_SOURCE)
    try:
        terrain_collision_of(scenario, opts.terrain_collision)
    except ConfigError as exc:
        raise ConfigError(OPTIONS_SOURCE, "terrain_collision", exc.allowed) from None
    water = options.get("water")
    if water is None:
        water = WaterParams(density_kgpm3=scenario.physics.water_density_kgpm3)
    elif not isinstance(water, WaterParams):
        raise ConfigError(OPTIONS_SOURCE, "water", f"expected WaterParams, got {water!r}")
    return opts, _gains(options.get("gains"), scenario.physics.tyre_ground_mu), water


def _updates_per_period(period: float, dt: float, hold_option: int) -> tuple[int, int]:
    """(physics steps per update, updates per period) for timestep ``dt``."""
    hold = max(1, round(DEFAULT_UPDATE_S / dt)) if hold_option == 0 else hold_option
    n_updates = round(period / (dt * hold))
    if n_updates < 1 or abs(n_updates * dt * hold - period) > 1e-9 * max(period, 1.0):
        raise ConfigError(OPTIONS_SOURCE, "control_substeps",
                          f"timestep × substeps must divide the period {period:g} s, "
                          f"got {dt:g} s × {hold}")
    return hold, n_updates


class MujocoTruth:
    """The MuJoCo world of a scenario.

    Args:
        scenario: the scenario (arena, river, vehicles, victims, ``physics`` settings).
        rng: the world stream (victim turbulence, the d_ref walk of eq 4).
        **options: :class:`MujocoOptions` fields (``timestep_s``, ``control_substeps``,
            ``victims_in_scene``, ``terrain_collision``), ``gains`` (:class:`ControllerGains` or
            a mapping of its fields) and ``water`` (a :class:`WaterParams` override).

    With ``victims_in_scene=False`` the scene has no victim bodies: the victims are the caller's
    (e.g. a numpy drift process), :meth:`target_states` returns an empty (0, 4) array,
    :meth:`step` ignores ``active`` and ``sunk`` and draws only the eq (4) river walk from the
    world stream (the caller draws its victims' noise), and :meth:`line_of_sight_points` gives
    the terrain line of sight to any points.

    The compiled arena is cached per scenario content (:func:`aavsim.physics.arena.build_arena`):
    a worker running many episodes of a scenario compiles it once, and each episode takes the
    model and data the previous one released in :meth:`close`, reset to the initial state
    (``mujoco.mj_resetData``; :func:`aavsim.physics.arena.acquire_arena`).

    Attributes:
        model, data, arena: the compiled MuJoCo model, its data and the :class:`Arena`.
        fidelity: ``"mujoco"``.
        sim_time_s: simulated time (s).

    Raises:
        ConfigError: an unknown option or a value out of range.
    """

    fidelity = "mujoco"
    #: Per-update work (water forces, vehicle measurements, controller, added mass) by the
    #: compiled kernels of :mod:`aavsim.physics._kernels` (default) or, when false, by the
    #: plain-Python reference code: bit-identical results (``tests/test_mujoco_truth.py``); the
    #: switch is read when a world is created (the speed benchmark's "before").
    compiled: bool = True
    #: With :attr:`compiled` and the peaks read every step: the physics steps of a control update
    #: and their peak reads by one compiled call to the C ``mj_step``
    #: (:mod:`aavsim.physics._rawstep`); false: the Python loop
    #: (bit-identical results, ``tests/test_rawstep.py``). Read when a world is created.
    raw_steps: bool = True
    #: With :attr:`raw_steps` running and no observer callback: a period's control updates by one
    #: compiled call (:meth:`_step_fused`: water forces, controller, added mass, the physics
    #: steps and their reads); false: an update at a time (:meth:`_step_updates`; bit-identical
    #: results, ``tests/test_mujoco_truth.py``). Read when a world is created.
    fused: bool = True

    @property
    def scene(self) -> MujocoTruth:
        """This world is its own physics scene (``model``, ``data``, ``arena``)."""
        return self

    def __init__(self, scenario: Scenario, rng: np.random.Generator, **options: Any) -> None:
        from aavsim.physics.arena import acquire_arena, no_wheel_planes

        opts, gains, water = _options(scenario, options)
        self.scenario = scenario
        self.options = opts
        self._rng = rng
        self._dt = opts.timestep_s
        self._hold, self._n_updates = _updates_per_period(scenario.episode.step_s, self._dt,
                                                          opts.control_substeps)
        self._lead_s = 0.5 * self._dt * self._hold if self._hold > 1 else 0.0
        size = max(1, math.floor(CALLBACK_S / self._dt + 1e-9))
        self._chunks = [size] * (self._hold // size) + ([self._hold % size] if self._hold % size else [])
        self.arena, self.data = acquire_arena(scenario, victims=opts.victims_in_scene,
                                              terrain_collision=opts.terrain_collision)
        self.model = self.arena.model
        self.model.opt.timestep = self._dt
        self._closed: dict[str, Any] | None = None
        self._veh = self.arena.vehicles
        self._vic = self.arena.victims
        #: The wheels' ground planes (``terrain_collision="wheel_planes"``), placed before every
        #: physics step, and their kernel's arguments for the compiled step loop.
        self._planes = self.arena.wheel_planes
        self._plane_args = self._planes.args(self.data) if self._planes is not None else no_wheel_planes(self.data)
        self._nv = len(self._veh)
        self._init_water(water)
        self.controller = Controller(scenario, actuator_map(self.model, self._veh),
                                     self.model.actuator_ctrlrange, gains,
                                     frictionloss=self.model.dof_frictionloss,
                                     added_mass_kg=self.water.added_mass[:self._nv, 0])
        self._init_indices()
        self._fast = bool(type(self).compiled)
        self.water.compiled = self.controller.compiled = self._fast
        #: The compiled step loop's addresses (:mod:`aavsim.physics._rawstep`; None: the Python
        #: loop, e.g. with the plain-Python reference code or the pyramidal cone).
        self._raw: NDArray[np.int64] | None = None
        if self._fast:
            self._init_kernel()
            if int(self.model.opt.cone) == int(mujoco.mjtCone.mjCONE_ELLIPTIC) and type(self).raw_steps:
                self._raw = _rawstep.addresses(self.model, self.data)
        self._fused = self._raw is not None and opts.diagnostics_every_step and type(self).fused
        self._init_state()

    def _init_water(self, params: WaterParams) -> None:
        bodies = [FloatingBody(v.body_id, v.dof_adr, v.hull_half_extents_m, v.hull_center_m,
                               params.vehicle_cd, params.vehicle_linear_nspm3, v.mass_kg) for v in self._veh]
        bodies += [FloatingBody(t.body_id, t.dof_adr, t.half_extents_m, (0.0, 0.0, 0.0),
                                params.victim_cd, params.victim_linear_nspm3, t.mass_kg) for t in self._vic]
        self.water = WaterForces(bodies, self.scenario.terrain, self.scenario.river, params)
        weight = -float(self.model.opt.gravity[2]) * np.array([v.mass_kg for v in self._veh])
        self._veh_weight_l = weight.tolist()
        self._veh_lin_drag_l = self.water.lin[:self._nv, 0].tolist()
        self._veh_quad_drag_l = self.water.quad[:self._nv, 0].tolist()
        self.turbulence = Turbulence(self.scenario.target_motion.accel_noise_m2ps3)
        self._u0 = np.zeros((len(self._vic), 2))  # turbulent perturbation at the period start
        self._du = np.zeros((len(self._vic), 2))  # its change over the period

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
        self._vic_half_z = np.array([t.half_extents_m[2] for t in self._vic], dtype=float).reshape(-1)
        self._warn_ids = np.array([int(getattr(mujoco.mjtWarning, w)) for w in FATAL_WARNINGS], dtype=np.int64)
        self._warn_number, self._qpos, self._qvel = d.warning.number, d.qpos, d.qvel
        self._water_mocap = self.arena.water_mocap
        self._ray_group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
        self._ray_geom = np.zeros(1, dtype=np.int32)
        self._contacts = ContactMonitor(self.model, self.data, self._veh, self._dt, self._dt * self._hold)
        self._jet_sites = np.array([v.jet_sites for v in self._veh], dtype=np.int64).reshape(-1, 2)
        self._spin_dofs = np.array([[self.model.jnt_dofadr[j] for j in v.wheel_joints[:2]]
                                    for v in self._veh], dtype=np.int64).reshape(-1, 2)
        # The driven (front) wheels' slots 4·i + w and drive actuators: a wheel that touches nothing
        # after a physics step loses its drive torque until the next update (:meth:`_cut_unloaded`).
        drive = [[4 * i + w, int(a)] for i, v in enumerate(self._veh) for w, a in enumerate(v.drive_actuators[:2])]
        self._drive_cut = np.array(drive, dtype=np.int64).reshape(-1, 2)
        self._cut_args = (d.ctrl, self._contacts._slot, self._drive_cut, np.zeros(4 * self._nv + 1, dtype=np.int64))
        # Added mass into the free joints' armature: world x, y, z and the body-frame yaw dof.
        six = np.vstack([self._veh_dof6, dofs(self._vic, 6)])
        self._arm_dofs = six[:, [0, 1, 2, 5]].ravel()
        self._arm_base_l = self.model.dof_armature[self._arm_dofs].reshape(-1, 4).tolist()
        self._am_l = self.water.added_mass.tolist()

    def _init_kernel(self) -> None:
        """Arrays and views the compiled per-update kernels take (captured once)."""
        m, d, c = self.model, self.data, self.controller
        self._kgains, self._kctrl_ids, self._kbounds, self._kwidths, self._kbrakes = \
            c.kernel_arrays(0.5 / JET_RADIUS_M)
        self._kidx = np.column_stack([self._veh_body, self._veh_dof6[:, 0], self._jet_sites,
                                      self._spin_dofs]).astype(np.int64).reshape(self._nv, 6)
        self._kvconst = np.column_stack([self._veh_weight_l, self._veh_lin_drag_l, self._veh_quad_drag_l,
                                         c._mass, c._mass_land, c._mass_water, c._brake_nm]
                                        ).astype(float).reshape(self._nv, 7)
        self._arm_dofs4 = np.ascontiguousarray(self._arm_dofs.reshape(-1, 4))
        self._arm_base = np.array(self._arm_base_l, dtype=float).reshape(-1, 4)
        self._am = np.ascontiguousarray(self.water.added_mass, dtype=float)
        self._views = (d.xmat, d.qvel, d.site_xpos, d.ctrl, m.dof_frictionloss, m.dof_armature)

    def _update_compiled(self, level: float, t_s: float, dt_s: float) -> None:
        """:meth:`_control_inputs`, :meth:`Controller.update` and :meth:`_set_added_mass` in two
        compiled calls (the same operations)."""
        k, c, w = _kernels, self.controller, self.water
        xmat, qvel, site_xpos, ctrl, frictionloss, armature = self._views
        k.control_update(xmat, qvel, site_xpos, ctrl, frictionloss, self._kidx, self._wet_a,
                         w.centre_current_mps, w.fraction, self._contacts.wheel_loads_n, self._kvconst,
                         c._period_a, c._integral_a, self._kgains, self._kctrl_ids, self._kbounds,
                         self._kwidths, self._kbrakes, w.body_level_m, t_s, dt_s)
        k.added_mass_armature(xmat, w.body_ids, w.added_scale, self._am, self._arm_base, self._arm_dofs4,
                              armature)

    def _init_state(self) -> None:
        """Victims at the local river velocity (as in the kinematic world), water at d_ref."""
        m, d, s = self.model, self.data, self.scenario
        self._d_ref = s.river.depth_ref_m
        self.sim_time_s = 0.0
        self._active = np.ones(len(self._vic), dtype=bool)
        self._parked = np.zeros(0, dtype=np.int64)
        self._park_wrench = np.zeros((0, 6))
        self._planar_key: tuple[float, float] | None = None
        self._planar_val: tuple[FloatArray, FloatArray, FloatArray, BoolArray]
        mujoco.mj_kinematics(m, d)
        if len(self._vic):
            pos = d.xpos[self._vic_body]
            cur = world.current_velocity(s.terrain, s.river, pos[:, 0], pos[:, 1], self._d_ref)
            d.qvel[self._vic_lin[:, 0]] = cur[:, 0]
            d.qvel[self._vic_lin[:, 1]] = cur[:, 1]
        d.mocap_pos[self.arena.water_mocap, 2] = self._d_ref
        mujoco.mj_forward(m, d)
        self._last_targets = self._target_rows()
        self._wet_l = [False] * self._nv
        self._wet_a = np.zeros(self._nv, dtype=bool)

    # -- state -------------------------------------------------------------------------
    def _planar(self) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
        """Per vehicle: chassis position (N, 3), heading (its +x projected on the ground), speed
        along the heading (over ground on land, through the water when wet:
        :func:`~aavsim.physics.control.measured_speed` of the current (0, −w) at the chassis,
        the depth taken once) and whether it is wet. Computed once per state: the arrays are
        shared between callers, which must not write to them."""
        s, d = self.scenario, self.data
        # The state only changes by a physics step (which advances data.time), a new level or
        # an mj_forward (:meth:`_park`; after mj_step xpos lags qpos by the step); the episode
        # reads it after a period and the next period starts from the same state.
        key = (float(d.time), self._d_ref)
        if key == self._planar_key:
            return self._planar_val
        self._planar_key = key
        if self._fast and s.terrain.grid is None:  # the same values (tests/test_mujoco_truth.py)
            t, r = s.terrain, s.river
            self._planar_val = _kernels.planar_state(d.xpos, d.xmat, d.qvel, self._veh_body, self._veh_lin,
                                                     float(t.slope_west), float(t.slope_east), float(self._d_ref),
                                                     float(r.c1_mps), float(r.c2))
            return self._planar_val
        pos = d.xpos[self._veh_body]
        mat = d.xmat[self._veh_body]
        heading = fmath.arctan2(mat[:, 3], mat[:, 0])
        depth = world.river_depth(s.terrain, pos[:, 0], pos[:, 1], self._d_ref)
        wet = depth > 0.0
        current = world.current_of_depth(s.terrain, s.river, pos[:, 0], pos[:, 1], depth)
        self._planar_val = (pos, heading, measured_speed(d.qvel[self._veh_lin], heading, current, wet), wet)
        return self._planar_val

    def vehicle_states(self) -> FloatArray:
        pos, heading, v, _ = self._planar()
        return np.column_stack([pos[:, 0], pos[:, 1], np.maximum(v, 0.0), heading])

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

    def turbulence_mps(self) -> FloatArray:
        """(M, 2) each victim's turbulent perturbation u of the water velocity now (m/s)."""
        return self._u0.copy()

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
        mujoco.mj_forward(m, d)  # xpos of every body now that of qpos (a step leaves it one behind)
        self._planar_key = None

    def _check(self, update: int) -> None:
        """Raise :class:`PhysicsError` after a fatal MuJoCo warning or a non-finite state."""
        if self._fast and not _kernels.state_check(self._warn_number, self._warn_ids, self._qpos,
                                                        self._qvel):
            return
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
        period = s.episode.step_s
        d_start = self._d_ref
        d_end = world.depth_ref_walk(d_start, s.river.depth_walk_var_m2, self._rng)
        rate_before, rate = self.water.level_rate_mps, (d_end - d_start) / period
        turb = np.zeros((self._n_updates, 0, 2))
        if len(self._vic):  # the turbulent perturbation at the middle of each hold
            mids = (np.arange(self._n_updates) + 0.5) / self._n_updates
            turb = self._u0 + self._du * mids[:, None, None]
        if self._fused and on_substep is None and self._raw is not None:
            self._step_fused(t0, (d_start, d_end), (rate_before, rate), turb)
        else:
            self._step_updates(t0, (d_start, d_end), (rate_before, rate), turb, on_substep)
        self.sim_time_s = t0 + period
        self._d_ref = d_end
        self._u0 = self._u0 + self._du

    def _step_updates(self, t0: float, levels: tuple[float, float], rates: tuple[float, float],
                      turb: FloatArray, on_substep: SubstepCallback | None) -> None:
        """The period's control updates one by one (the reference of :meth:`_step_fused`, and the
        path with an observer's ``on_substep``): ``levels`` the river level d_ref at the period's
        start and end, ``rates`` its rate over the last period and this one (m/s), ``turb`` the
        victims' turbulent perturbation at the middle of each hold."""
        (d_start, d_end), (rate_before, rate) = levels, rates
        dt_update = self._dt * self._hold
        d = self.data
        for u in range(self._n_updates):
            # The water rises with its surface; its vertical speed changes over the first hold.
            self.water.level_rate_mps = 0.5 * (rate_before + rate) if u == 0 else rate
            self.water.level_accel_mps2 = (rate - rate_before) / dt_update if u == 0 else 0.0
            # Forces see the level at the hold's middle (as the turbulence); the surface plane
            # (sensing, rendering) ends the hold at its end value.
            level = d_start + (d_end - d_start) * (u + 0.5) / self._n_updates
            d.mocap_pos[self._water_mocap, 2] = d_start + (d_end - d_start) * (u + 1) / self._n_updates
            if len(self._vic):
                self.water.water_velocity_mps[self._nv:] = turb[u]
            self.water.apply(d, level, self._lead_s)
            if self._fast:
                self._update_compiled(level, u * dt_update, dt_update)
            else:
                speeds, headings, yaws, resists, wheels = self._control_inputs()
                self.controller.update(d.ctrl, u * dt_update, dt_update, speeds, headings, yaws, resists,
                                       wheels)
                self._set_added_mass()
            if self._parked.size:  # hold parked victims against gravity
                d.xfrc_applied[self._parked] = self._park_wrench
            self._advance(t0 + u * dt_update, on_substep)
            self.sim_time_s = t0 + (u + 1) * dt_update
            self._check(u + 1)

    def _step_fused(self, t0: float, levels: tuple[float, float], rates: tuple[float, float],
                    turb: FloatArray) -> None:
        """:meth:`_step_updates` without an observer callback by one compiled call per period
        (:func:`aavsim.physics._kernels.period_updates`: the same operations in the same order, bit
        for bit, ``tests/test_mujoco_truth.py``). It returns to Python only for what Python reads
        (:meth:`_finish_update`: touching fenders, a hull strike, a new contact-force peak's body, a rebound's end,
        a failed state check), which finishes that update, and the call resumes at the next."""
        dt_update = self._dt * self._hold
        c, t, raw = self._contacts, self.scenario.terrain, self._raw
        assert raw is not None  # only with the compiled step loop
        wa = self.water.kernel_args(self.data, self._lead_s)
        ca = self._control_args()
        pa = (turb, self.water.water_velocity_mps, self._nv, self._parked, self._park_wrench, self.data.mocap_pos,
              int(self._water_mocap), *levels, *rates, dt_update, self._hold, self._n_updates,
              float(t.slope_west), float(t.slope_east))
        steps = (self._plane_args, self._cut_args)
        near = np.array([c._near])
        u = 0
        while u < self._n_updates:
            sa = (c._qacc, c._own_c, c._settle_lin, c._peaks, c._fender_of, c._slot, c._loads_flat, c._qvel,
                  c._lin_flat, c._vel_prev_a, c._window, c.update_interval_s, c._xpos, c._bodies, c._pairs_a,
                  c._reach_m, c._vv, self._warn_number, self._warn_ids, self._qpos, c._strike_of)
            u, stop, done, flags, k = _kernels.period_updates(raw, wa, ca, sa, steps, pa, u, near)
            c._near = bool(near[0])
            c.peak_accel_mps2, c._peak_a2 = float(c._peaks[1]), float(c._peaks[2])
            c.peak_window_accel_mps2 = float(c._window[0])
            if stop == _kernels.PERIOD_DONE:
                break
            self._finish_update(raw, stop, done, flags, k)
            self.sim_time_s = t0 + (u + 1) * dt_update
            self._check(u + 1)
            u += 1
        first = self._n_updates == 1
        self.water.level_rate_mps = 0.5 * (rates[0] + rates[1]) if first else rates[1]
        self.water.level_accel_mps2 = (rates[1] - rates[0]) / dt_update if first else 0.0

    def _control_args(self) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
        """The arguments of :meth:`_update_compiled`'s two kernels as the tuple
        :func:`aavsim.physics._kernels.period_updates` takes (this period's)."""
        c, w = self.controller, self.water
        xmat, qvel, site_xpos, ctrl, frictionloss, armature = self._views
        first = (xmat, qvel, site_xpos, ctrl, frictionloss, self._kidx, self._wet_a, w.centre_current_mps, w.fraction,
                 self._contacts.wheel_loads_n, self._kvconst, c._period_a, c._integral_a, self._kgains,
                 self._kctrl_ids, self._kbounds, self._kwidths, self._kbrakes, w.body_level_m)
        return first, (w.body_ids, w.added_scale, self._am, self._arm_base, self._arm_dofs4, armature)

    def _finish_update(self, raw: NDArray[np.int64], stop: int, done: int, flags: int, k: int) -> None:
        """The rest of the update in which :func:`aavsim.physics._kernels.period_updates` stopped
        (``stop``, after ``done`` physics steps whose peak reads returned ``flags``; ``k`` the
        contact of a new force peak or −1; ``raw`` the step loop's addresses), as :meth:`_advance` makes it."""
        c = self._contacts
        if stop == _kernels.STOP_IN_STEPS:
            c._after_compiled_peaks(flags)
            if flags & 4:  # fenders touch: this step's reads
                c._step_peaks_with(c._sample_vehicle_contacts())
            elif flags & 8:  # a hull strikes (the loop read the peaks)
                c._read_strikes()
            c.steps_compiled(raw, self._hold - done, False, self._plane_args, self._cut_args)
            c.sample_compiled()
        elif stop == _kernels.STOP_BEFORE_READS:
            c.sample_compiled()
        else:  # the update's reads made: the body of a new contact-force peak, the rebounds' end
            if k >= 0:
                geom = self.data.contact.geom
                c.peak_force_n = float(c._peaks[0])
                c.peak_body = c._body_name(int(geom[k, 0]), int(geom[k, 1]))
            c._strikes_compiled()
            c._end_rebounds()

    def _advance(self, t_start: float, on_substep: SubstepCallback | None) -> None:
        """One hold of ``n_hold`` physics steps; with a callback, in chunks of at most
        ``CALLBACK_S`` (observers such as the video and the Rerun bridge sample at 20 Hz even when
        the control updates are slower). With ``diagnostics_every_step`` the peaks are read
        after every step (:meth:`ContactMonitor.sample_peaks`), the wheel loads after the last."""
        m, d = self.model, self.data
        every = self.options.diagnostics_every_step
        if on_substep is None:
            self._steps(m, d, self._hold, every, True)
        else:
            done = 0
            for k, n in enumerate(self._chunks):
                self._steps(m, d, n, every, k == len(self._chunks) - 1)
                done += n
                self.sim_time_s = t_start + done * self._dt
                on_substep(self.sim_time_s)
        if self._fast:
            self._contacts.sample_compiled()
        else:
            self._contacts.sample()

    def _steps(self, m: Any, d: Any, n: int, every: bool, last: bool) -> None:
        """``n`` physics steps, the peaks sampled after each one when ``every`` (but the hold's
        ``last`` step, which :meth:`ContactMonitor.sample` reads after it); with wheel planes
        (``terrain_collision="wheel_planes"``) those placed before every step; after every step
        the drive torque of a driven wheel that lost its contact cut (:meth:`_cut_unloaded`)."""
        planes = self._planes
        if every and self._raw is not None:
            self._contacts.steps_compiled(self._raw, n, not last, self._plane_args, self._cut_args)
            return
        step = mujoco.mj_step
        peaks = self._contacts.sample_peaks_compiled if self._fast else self._contacts.sample_peaks
        for k in range(n):
            if planes is not None:
                planes.place(d)
            step(m, d)
            self._cut_unloaded(d)
            if every and (k < n - 1 or not last):
                peaks()

    def _cut_unloaded(self, d: Any) -> None:
        """The drive torque of every driven wheel that touches nothing after this physics step set
        to 0 until the next control update: the torque set while it was loaded does not spin it
        up in the air (compiled: :func:`aavsim.physics._kernels.cut_unloaded_drive`, the same)."""
        ctrl, slot, drive, loaded = self._cut_args
        if self._fast:
            _kernels.cut_unloaded_drive(d.contact.geom, d.ncon, slot, ctrl, drive, loaded)
            return
        if not drive.size or not ctrl[drive[:, 1]].any():
            return
        geom = d.contact.geom[:d.ncon]
        touching = np.maximum(slot[geom[:, 0]], slot[geom[:, 1]]) if geom.size else np.zeros(0, dtype=np.int64)
        ctrl[drive[~np.isin(drive[:, 0], touching), 1]] = 0.0

    def _begin_period(self, controls: FloatArray, active: BoolArray, sunk: BoolArray) -> None:
        """Park newly removed victims, set the sinking victims' buoyancy loss, draw the victims'
        turbulence for the period and start the controller's period."""
        s = self.scenario
        if len(self._vic):
            active = np.asarray(active, dtype=bool)
            newly = np.flatnonzero(self._active & ~active).astype(np.int64)
            if newly.size:
                self._last_targets = np.where(self._active[:, None], self._target_rows(),
                                              self._last_targets)
                self._active = self._active & active
                self._park(newly)
            loss = self.water.buoyancy_loss_m3.copy()
            loss[self._nv:] = np.where(np.asarray(sunk, dtype=bool) & self._active,
                                       self.water.params.sink_volume_loss_m3, 0.0)
            self.water.set_buoyancy_loss(loss)
            period = s.episode.step_s
            if self.turbulence.accel_noise_m2ps3 > 0.0:
                self._du = self.turbulence.step(self._u0, period, self._rng) - self._u0
            self.water.water_accel_mps2[self._nv:] = self._du / period
        pos, heading, v, wet = self._planar()
        wet = wet.copy()  # the controller keeps it: not the array :meth:`_planar` reuses
        self._wet_l = wet.tolist()
        self._wet_a = wet
        self.controller.set_command(controls, np.column_stack([pos[:, 0], pos[:, 1], v, heading]),
                                    self._d_ref, wet)

    def _set_added_mass(self) -> None:
        """Added mass scaled by submersion into the free joints' armature: world x/y from the
        hull's surge and sway values by its heading (cos²/sin² mix; the small cross term of a
        turned hull is left out), heave on world z, yaw on the body z dof. Plain floats."""
        w = self.water
        mats = self.data.xmat[w.body_ids][:, [0, 3]].tolist()
        out = []
        for (cx, cy), sc, (ms, mw, mh, my), base in zip(mats, w.added_scale.tolist(), self._am_l, self._arm_base_l,
                                                          strict=True):
            h = cx * cx + cy * cy
            c2 = cx * cx / h if h > 1e-12 else 1.0
            out += [base[0] + sc * (ms * c2 + mw * (1.0 - c2)), base[1] + sc * (ms * (1.0 - c2) + mw * c2),
                    base[2] + sc * mh, base[3] + sc * my]
        self.model.dof_armature[self._arm_dofs] = out

    def _control_inputs(self) -> tuple[list[float], list[float], list[float], list[float], list[WheelState]]:
        """Per vehicle, in plain floats (a few vehicles: faster than numpy calls): speed along
        the heading (through the water when wet, the current of eq 1 at the hull centre from the
        last water update: (0, −w) on the V, along the channel on a grid), heading, yaw rate,
        the known resistance along the heading (slope gravity, R[2,0] = sin pitch with the nose
        up > 0, and the water model's hull drag at this speed), and the front wheels' loads and
        spin and the jets' submersion (:class:`WheelState`)."""
        d = self.data
        mats, qv = d.xmat[self._veh_body].tolist(), d.qvel[self._veh_dof6].tolist()
        w_cur = self.water.centre_current_mps[:self._nv].tolist()  # eq (1) at the hull centres, this update
        levels = self.water.body_level_m[:self._nv].tolist()  # the water level at each vehicle
        jet_z = d.site_xpos[self._jet_sites, 2].tolist()
        k_jet = 0.5 / JET_RADIUS_M
        loads = self._contacts.wheel_loads_n[:, :2].tolist()
        spins = d.qvel[self._spin_dofs].tolist()
        frac = self.water.fraction.tolist()
        weight, lin_drag, quad_drag = self._veh_weight_l, self._veh_lin_drag_l, self._veh_quad_drag_l
        headings, speeds, yaws, resists, wheels = [], [], [], [], []
        for i in range(self._nv):
            r, (vx, vy, _, w0, w1, w2) = mats[i], qv[i]
            th = math.atan2(r[3], r[0])  # chassis +x projected on the ground
            if self._wet_l[i]:  # (0, −w) on the V: bit for bit vy + w
                vx -= w_cur[i][0]
                vy -= w_cur[i][1]
            v = vx * math.cos(th) + vy * math.sin(th)
            headings.append(th)
            speeds.append(v)
            yaws.append(r[6] * w0 + r[7] * w1 + r[8] * w2)  # world z of the body-frame ω
            resists.append(weight[i] * r[6] + frac[i] * (lin_drag[i] + quad_drag[i] * abs(v)) * v)
            jl, jr = ((levels[i] - z) * k_jet + 0.5 for z in jet_z[i])
            wheels.append(WheelState(loads[i][0], loads[i][1], spins[i][0], spins[i][1],
                                     min(max(jl, 0.0), 1.0), min(max(jr, 0.0), 1.0)))
        return speeds, headings, yaws, resists, wheels

    def diagnostics(self) -> dict[str, Any]:
        """How sane the physics stayed since the start of the episode.

        Returns:
            ``{"peak_contact_force_N": float, "peak_contact_body": str, "peak_accel_mps2": float,
            "peak_accel_no_collision_mps2": float, "peak_accel_window_mps2": float,
            "accel_window_s": float, "vehicle_contacts": int,
            "peak_vehicle_contact_force_N": float, "terrain_strikes": int,
            "peak_terrain_strike_force_N": float, "peak_terrain_strike_accel_mps2": float,
            "victim_strikes": int, "peak_victim_strike_force_N": float,
            "peak_victim_strike_accel_mps2": float, "warnings": {name: count},
            "timestep_s": float}``: the largest contact normal force (N) and the body that felt
            it (the non-terrain body of the contact); the largest chassis acceleration (m/s², of
            the chassis origin, so gravity is excluded) in one physics step, |q̈|, over all
            steps and over the steps in which that vehicle touched no other (its own dynamics;
            a collision's are in :meth:`vehicle_contact_events`), and averaged
            over each control update, |v(t_k) − v(t_{k−1})| / W with W = ``accel_window_s`` the
            update interval (0.1 s at every timestep by default): the sustained acceleration,
            not a single step's; the number of vehicle–vehicle (fender)
            contact events and the largest total normal force between two vehicles (N); the hull
            strikes on the terrain and on the victims (a hull box meeting the ground, or running
            into a victim not yet rescued): per kind the events (contacts less than 1 s apart are
            one), the largest total normal force between a hull and that kind (N) and the struck
            chassis' largest acceleration in those steps (m/s²), reported beside the totals,
            which keep them (:class:`~aavsim.physics.contacts.ContactMonitor`); every
            MuJoCo warning raised (name → count; a fatal one also ends the episode), and the
            MuJoCo timestep (s). Forces and accelerations are sampled after every physics step
            (``diagnostics_every_step``, the default), or after every control update only (the
            last physics step of each hold) when it is false.
        """
        return self._contacts.diagnostics() if self._closed is None else dict(self._closed)

    def vehicle_contact_events(self) -> tuple[VehicleContactEvent, ...]:
        """The episode's vehicle–vehicle contact events so far (the ``vehicle_contacts`` of
        :meth:`diagnostics`, one each): when each began, the two vehicles, their closing speed
        at the first touch, the event's peak force and the largest chassis acceleration while the
        two touch, to tell a collision from an artefact."""
        return tuple(self._contacts.vehicle_events)

    def line_of_sight(self, vehicle: int, targets: NDArray[np.int64]) -> BoolArray:
        """Line of sight from a vehicle's sensor site to the top of victim boxes: the terrain
        does not block it and the victim is at the surface (its top at most
        ``SURFACE_TOLERANCE_M`` under the water)."""
        ends, surfaced = self._victim_tops(targets)
        if not len(ends):
            return np.zeros(0, dtype=bool)
        return self.line_of_sight_points(vehicle, ends) & surfaced

    def _victim_tops(self, targets: NDArray[np.int64]) -> tuple[FloatArray, BoolArray]:
        """(K, 3) the top of each victim box (m) and whether it is at the surface."""
        d = self.data
        idx = np.asarray(targets, dtype=np.int64)
        if not idx.size:
            return np.zeros((0, 3)), np.zeros(0, dtype=bool)
        bodies = self._vic_body[idx]
        half_z = np.array([self._vic[int(j)].half_extents_m[2] for j in idx])
        ends = d.xpos[bodies] + d.xmat[bodies][:, [2, 5, 8]] * half_z[:, None]  # body z axis
        level: float | FloatArray = float(d.mocap_pos[self._water_mocap, 2])
        t = self.scenario.terrain
        if t.grid is not None:  # the local surface (the ground where dry) over each victim
            p, q = d.xpos[bodies, 0], d.xpos[bodies, 1]
            level = world.surface_height(t, p, q, level)
        return ends, ends[:, 2] >= level - SURFACE_TOLERANCE_M

    def sight_split(self, targets: NDArray[np.int64]) -> tuple[BoolArray, BoolArray]:
        """The two parts of :meth:`line_of_sight_all`: (N, K) whether the terrain leaves each
        vehicle's line to each victim's top clear, and (K,) whether each victim is at the surface
        (on the V's planes by one compiled call, :func:`aavsim.physics._kernels.sight_split_planes`:
        the same values)."""
        t = self.scenario.terrain
        if self._fast and self.options.terrain_collision == "planes" and t.grid is None:
            level = float(self.data.mocap_pos[self._water_mocap, 2])
            return _kernels.sight_split_planes(self.data.xpos, self.data.xmat, self._vic_body, self._vic_half_z,
                                               np.asarray(targets, dtype=np.int64).reshape(-1), level,
                                               float(t.slope_west), float(t.slope_east), SURFACE_TOLERANCE_M,
                                               self._nv)
        ends, surfaced = self._victim_tops(targets)
        if self.options.terrain_collision == "planes" or not len(ends):
            clear = np.tile(self.line_of_sight_points(0, ends), (self._nv, 1)).reshape(self._nv, len(ends))
        else:
            clear = np.array([self.line_of_sight_points(i, ends) for i in range(self._nv)], dtype=bool)
        return clear, surfaced

    def line_of_sight_all(self, targets: NDArray[np.int64]) -> BoolArray:
        """(N, K) :meth:`line_of_sight` from every vehicle at once: with the planes terrain the
        analytic answer does not depend on the vehicle and is computed once."""
        clear, surfaced = self.sight_split(targets)
        return clear & surfaced[None, :]

    def line_of_sight_points(self, vehicle: int, points_m: FloatArray) -> BoolArray:
        """Terrain line of sight from a vehicle's sensor site to world points (K, 3) in m (for
        victims the scene does not carry); true where the terrain does not block the segment."""
        pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
        if self.options.terrain_collision == "planes":
            # Above two planes is convex: the segment from the sensor (above) is clear iff the
            # end point is not under the terrain.
            return np.asarray(pts[:, 2] >= world.elevation(self.scenario.terrain, pts[:, 0]), dtype=bool)
        return self.ray_line_of_sight(vehicle, pts)

    def ray_line_of_sight(self, vehicle: int, points_m: FloatArray) -> BoolArray:
        """:meth:`line_of_sight_points` by ``mujoco.mj_ray`` against the terrain heightfield
        (geom group 0), excluding the vehicle's own body."""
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
        """End the episode: keep the diagnostics and give the model and data back to the arena
        cache for the next episode of the scenario (:func:`aavsim.physics.arena.release_arena`;
        this world must not be stepped afterwards). A second call does nothing."""
        if self._closed is not None:
            return
        from aavsim.physics.arena import release_arena

        self._closed = self._contacts.diagnostics()
        release_arena(self.scenario, self.arena, self.data, victims=self.options.victims_in_scene,
                      terrain_collision=self.options.terrain_collision)

    @property
    def timestep_s(self) -> float:
        """The MuJoCo timestep (s)."""
        return self._dt

    @property
    def control_substeps(self) -> int:
        """Physics steps per control / water-force update."""
        return self._hold


__all__ = ["FATAL_WARNINGS", "MujocoOptions", "MujocoTruth"]

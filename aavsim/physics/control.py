"""Low-level control: the planner's (f, φ) per vehicle → steering targets, wheel torques, thrust.

The planner commands one (f, φ) per vehicle and period T on the kinematic model (eqs 19/21).
Over the period the controller tracks what that model predicts, for all vehicles at once:

- speed reference, eq (19)/(21): ``v_ref(t) = clip(v_k + f cos φ · t, 0, v_max)`` for
  ``t ∈ [0, T]``, with ``(f, φ)`` first clipped to the medium's box (land or water, as the
  planner does) and ``v_k`` the measured speed at the start of the period;
- heading reference: ``θ_ref(t) = θ_k + r t`` with the kinematic turn rate
  ``r = −2 f T L sin φ / (W² + L²)`` (θ CCW from +p, so φ > 0 turns right when f > 0), f the
  acceleration the speed clip lets through (:func:`aavsim.world.heading_change`: no turn at rest).

A PI loop on speed gives the longitudinal force demand (vehicle mass m)::

    F = m (f cos φ + k_p e_v) + I + F_res,   İ = m k_i e_v   (I clamped),   e_v = v_ref − v

with the known resistance fed forward, ``F_res = m g sin(pitch) + f_sub (b_x v + ½ρC_d A_x v|v|)``
(slope gravity along the heading and the water model's hull drag at the measured speed; the
integral only mops up the rest: wheel drag, rolling resistance, contact losses)

(m is m + Σ I_spin / r² on land, the rolling wheels' inertia, and m + a₁₁ afloat, the surge
added mass, in the feed-forward term) which goes to the two front-wheel drive motors
(τ = F r_wheel / 2 each) and, in water, also to the two jets (F / 2 each):

- drive torque only on a loaded wheel and at most ``traction_mu · N · r`` (N the wheel's
  contact load measured at the last update), and none while the wheel's surface speed ω r runs
  more than ``slip_limit_mps`` ahead of the vehicle in the direction of the torque: afloat the
  unloaded wheels get no torque and do not spin up; and a wheel that touches nothing after any
  physics step of the update loses its torque until the next update (the MuJoCo world's step
  loop, :func:`aavsim.physics._kernels.cut_unloaded_drive`): a wheel that leaves the bed within
  the update, at a bank, does not spin up in the air either;
- each jet's thrust times its own submersion (:class:`WheelState`, recomputed every update):
  none in air.

``v`` is the speed over ground along the heading on land and the speed through the water along
the heading in the river (the kinematic model adds the current separately). The steering angle
follows the bicycle model with heading feedback::

    r_cmd = r + k_θ wrap(θ_ref − θ),   δ = atan(L r_cmd / max(v, v_min))   (v ≥ −v_min)

and ``δ = atan(L r_cmd / v)`` for ``v < −v_min``: a vehicle rolling backwards (after stalling
on a climb its drive torque cannot make) steers with the signed speed, so that the heading
feedback still turns it towards θ_ref instead of spinning it on the slope at full lock. δ is
split into Ackermann angles for the two front wheels and clipped to the medium's steering limit
(in water the same angle vectors the jets). In water a differential jet thrust
``±k_yaw (r_cmd − r)`` (left −, right +) adds a yaw moment without net thrust, so a vehicle
can turn while slow through the water, as the kinematic model lets it. Leaving the river the heading
swings upstream while the front wheels grip the far bank and the rear still floats in the current
(the current's yaw moment on the rear hull; about +4° in each of the two grounding periods, +7
to +8° at the exit of the validation's crossing, ``benchmarks/results/physics.md``): the heading
feedback corrects within the period what its gain can, and the next period starts from the
measured heading, which the planner's kinematic model takes as its state. ``steer_mode="direct"``
instead sets δ = −φ (the paper's φ taken literally as the wheel angle; turning radius
L / tan φ). Every command is clipped to the actuator ``ctrlrange`` of the compiled model.
Brakes hold a (nearly) stopped vehicle on land that is not commanded to accelerate (speed and
speed reference below ``brake_speed_mps``): a bounded dry-friction torque on every spin joint
(``dof_frictionloss``), a constraint and so stable at any timestep. While the vehicle still moves
the torque tracks the commanded deceleration, ``(m max(−f cos φ, brake_decel_mps2) − F_res sgn v)
r / 4`` per wheel (the known resistance helps or opposes) within the full capacity
``brake_mu · m g r / 4`` (the tyre's grip); only once it is stopped (|v| < ``stop_speed_mps``)
do the brakes take their full capacity to hold it, on any slope. Above ``brake_speed_mps`` the
PI loop decelerates it with the drive torque, within the traction limit.

:meth:`Controller.set_command` (once per period) is numpy; :meth:`Controller.update` (every
control update) runs per vehicle in plain Python floats and writes all actuators with one indexed
assignment. The MuJoCo world runs the same operations compiled
(:func:`aavsim.physics._kernels.control_update` with :meth:`Controller.kernel_arrays`: ≈ 3 µs
instead of ≈ 25 µs per update for 3 vehicles, measurements included; bit-identical, tested).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import TYRE_GROUND_MU, Scenario, spec
from aavsim.errors import ConfigError

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

STEER_MODES = ("track", "direct")


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the low-level controller (validated by :func:`aavsim.config.build_options`).

    Attributes:
        speed_kp_per_s: proportional gain on the speed error (acceleration per m/s of error).
        speed_ki_per_s2: integral gain on the speed error.
        integral_limit_n: clamp of the integral force term.
        heading_k_per_s: heading feedback (turn rate per radian of heading error).
        min_speed_mps: speed floor in the steering law (avoids δ → ±90° at standstill).
        steer_mode: ``"track"`` (follow the kinematic heading change) or ``"direct"`` (δ = −φ).
        brake_speed_mps: below this speed, with a speed reference below it and no positive
            acceleration command, the brakes hold the vehicle on land.
        yaw_thrust_n_per_radps: in water, differential jet thrust per rad/s of yaw-rate error
            (left jet −D, right jet +D: a yaw moment W·D without net thrust, so the vehicle can
            turn at low speed through the water).
        max_yaw_thrust_n: clamp of D.
        traction_mu: drive torque per driven wheel is at most ``traction_mu · N · r`` (N the
            wheel's measured normal load, r the wheel radius): no torque on an unloaded wheel.
            The MuJoCo world sets it and ``brake_mu`` to the scenario's
            ``physics.tyre_ground_mu`` unless they are given (the grip the tyres have).
        slip_limit_mps: drive torque is cut while the wheel's surface speed ω r runs ahead of
            (or behind, braking) the vehicle's speed by more than this.
        brake_mu: brake torque capacity per wheel ``brake_mu · m g r / 4`` (the tyre's grip at
            its static share of the weight): a bounded dry-friction torque on the spin joint.
        brake_decel_mps2: the least deceleration the brakes apply while the vehicle still moves
            (the commanded deceleration when it is larger): the brake torque tracks the command
            instead of clamping at full capacity.
        stop_speed_mps: below this speed the vehicle is stopped and the brakes hold it with their
            full capacity (raising the capacity of a dry friction that already sticks moves
            nothing).
    """

    speed_kp_per_s: float = spec(2.0, lo=0.0)
    speed_ki_per_s2: float = spec(0.5, lo=0.0)
    integral_limit_n: float = spec(3000.0, lo=0.0)
    heading_k_per_s: float = spec(1.0, lo=0.0)
    min_speed_mps: float = spec(1.0, lo=0.0, lo_open=True)
    steer_mode: str = spec("track", choices=STEER_MODES)
    brake_speed_mps: float = spec(0.3, lo=0.0)
    yaw_thrust_n_per_radps: float = spec(4000.0, lo=0.0)
    max_yaw_thrust_n: float = spec(500.0, lo=0.0)
    traction_mu: float = spec(TYRE_GROUND_MU, lo=0.0, hi=2.0)
    slip_limit_mps: float = spec(0.5, lo=0.0, lo_open=True)
    brake_mu: float = spec(TYRE_GROUND_MU, lo=0.0, hi=2.0)
    brake_decel_mps2: float = spec(1.0, lo=0.0)
    stop_speed_mps: float = spec(0.005, lo=0.0)

    def __post_init__(self) -> None:
        if self.steer_mode not in STEER_MODES:  # direct construction bypasses build_options
            raise ConfigError("controller", "steer_mode", f"expected one of {', '.join(STEER_MODES)}, "
                                                          f"got {self.steer_mode!r}")


@dataclass(frozen=True)
class ActuatorMap:
    """Actuator ids of every vehicle in the compiled model (rows: vehicles).

    Attributes:
        steer: (N, 2) front-left, front-right steering position actuators (rad).
        drive: (N, 2) front-left, front-right drive torque actuators (N·m).
        thrust: (N, 2) front-left, front-right jet force actuators (N).
        brakes: (N, k) spin-joint dof addresses the brakes act on (``dof_frictionloss``); may
            have k = 0.
        mass_kg: (N,) total vehicle mass.
        wheel_radius_m: wheel radius.
        wheel_inertia_kgm2: (N,) sum of the wheels' spin inertias (reflected mass I/r² when the
            wheels roll).
    """

    steer: IntArray
    drive: IntArray
    thrust: IntArray
    brakes: IntArray
    mass_kg: FloatArray
    wheel_radius_m: float
    wheel_inertia_kgm2: FloatArray | None = None


class WheelState(NamedTuple):
    """What the drive and the jets of one vehicle need each update (plain floats).

    Attributes:
        load_left_n, load_right_n: front wheels' contact normal loads (N).
        spin_left_radps, spin_right_radps: front wheels' spin rates (rad/s; NaN: rolling).
        jet_left, jet_right: the jets' submersion in [0, 1] (thrust scale).
    """

    load_left_n: float = math.inf
    load_right_n: float = math.inf
    spin_left_radps: float = math.nan
    spin_right_radps: float = math.nan
    jet_left: float = 1.0
    jet_right: float = 1.0


#: Every wheel loaded and rolling, jets submerged (the default of :meth:`Controller.update`).
_ROLLING = WheelState()


def actuator_map(model: Any, vehicles: Sequence[Any]) -> ActuatorMap:
    """Build the :class:`ActuatorMap` from an arena's vehicle handles.

    ``vehicles`` are objects with ``steer_actuators``, ``drive_actuators``,
    ``thrust_actuators``, ``mass_kg``, ``wheel_radius_m`` and optionally ``wheel_joints`` (the
    spin hinges the brakes act on).
    """
    def ids(name: str) -> IntArray:
        rows = [list(getattr(v, name, ())) for v in vehicles]
        width = max((len(r) for r in rows), default=0)
        return np.array([r if len(r) == width else [] for r in rows], dtype=np.int64).reshape(len(rows), width)

    return ActuatorMap(
        steer=ids("steer_actuators"), drive=ids("drive_actuators"), thrust=ids("thrust_actuators"),
        brakes=np.array([[int(model.jnt_dofadr[j]) for j in getattr(v, "wheel_joints", ())]
                         for v in vehicles], dtype=np.int64).reshape(len(vehicles), -1)
        if vehicles and getattr(vehicles[0], "wheel_joints", ()) else np.zeros((len(vehicles), 0), dtype=np.int64),
        mass_kg=np.array([v.mass_kg for v in vehicles], dtype=float),
        wheel_radius_m=float(vehicles[0].wheel_radius_m) if vehicles else 0.4,
        wheel_inertia_kgm2=np.array([sum(float(model.dof_armature[model.jnt_dofadr[j]])
                                         + _spin_inertia(model, int(j))
                                         for j in getattr(v, "wheel_joints", ())) for v in vehicles]),
    )


def _spin_inertia(model: Any, joint: int) -> float:
    """Inertia of a spin joint's body about its (y) axis (kg·m²)."""
    return float(model.body_inertia[model.jnt_bodyid[joint]][1])


def _ackermann(delta: float, steer_max: float, length: float, half_track: float) -> list[float]:
    """Left and right wheel angles (rad) for the bicycle angle δ clipped to ±``steer_max``: the
    inner wheel turns more; δ > 0 turns left, so the left wheel is the inner one."""
    tan_d = math.tan(min(max(delta, -steer_max), steer_max))
    return [math.atan2(length * tan_d, length - half_track * tan_d),
            math.atan2(length * tan_d, length + half_track * tan_d)]


def _floats(x: Any) -> list[float]:
    """A 1-D array or sequence as a list of Python floats."""
    if isinstance(x, list):
        return x
    return x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x]


def wrap_angle(a: FloatArray) -> FloatArray:
    """Wrap angles to (−π, π]."""
    return np.asarray(np.pi - np.mod(np.pi - a, 2.0 * np.pi), dtype=float)


class Controller:
    """Vectorised low-level controller for N vehicles.

    Attributes:
        compiled: :meth:`set_command` (given the medium) by a compiled call (the MuJoCo world
            sets it with its compiled updates); false: numpy (the reference, the same values).

    Args:
        scenario: vehicle geometry, medium limits and the period T.
        actuators: actuator ids (see :func:`actuator_map`).
        ctrlrange: (nu, 2) actuator control ranges of the compiled model.
        gains: controller gains.
    """

    def __init__(self, scenario: Scenario, actuators: ActuatorMap, ctrlrange: FloatArray,
                 gains: ControllerGains | None = None, frictionloss: FloatArray | None = None,
                 added_mass_kg: FloatArray | Sequence[float] | None = None) -> None:
        self.gains = gains or ControllerGains()
        self.compiled = False
        self.scenario = scenario
        self.act = actuators
        self._range = np.asarray(ctrlrange, dtype=float)
        n = actuators.mass_kg.shape[0]
        veh = scenario.vehicle
        self._L, self._W = veh.wheelbase_m, veh.track_m
        self._integral = [0.0] * n
        #: The integral terms of the compiled path (:meth:`kernel_arrays`), kept apart from the
        #: Python path's list; a controller is driven by one of the two.
        self._integral_a = np.zeros(n)
        self._a_ff = np.zeros(n)
        self._v0 = np.zeros(n)
        self._vmax = np.full(n, veh.land.max_speed_mps)
        self._steer_max = np.full(n, veh.land.max_steer_rad)
        self._rate = np.zeros(n)
        self._theta0 = np.zeros(n)
        self._wet = np.zeros(n, dtype=bool)
        self._may_hold = np.zeros(n, dtype=bool)
        self._period: list[tuple[Any, ...]] = []
        self._limits = np.ascontiguousarray(world.medium_limits(veh), dtype=float)
        self.set_command(np.zeros((n, 2)), np.zeros((n, 4)), -np.inf)
        # Per vehicle: actuator ids written by :meth:`update` (steer, drive, thrust, brakes, in
        # this order) and the (lo, hi) range of each steer/drive/thrust actuator.
        ids = [np.concatenate([actuators.steer[i], actuators.drive[i], actuators.thrust[i]])
               for i in range(n)]
        self._ctrl_ids = np.concatenate(ids).astype(np.int64) if n else np.zeros(0, dtype=np.int64)
        self._bounds = [[(float(self._range[j, 0]), float(self._range[j, 1]))
                         for j in np.concatenate([actuators.steer[i], actuators.drive[i],
                                                  actuators.thrust[i]])] for i in range(n)]
        self._widths = (actuators.steer.shape[1], actuators.drive.shape[1], actuators.thrust.shape[1],
                        actuators.brakes.shape[1])
        self._mass = actuators.mass_kg.tolist()
        # Feed-forward masses: on land the rolling wheels add I/r²; afloat the added mass in surge.
        r = actuators.wheel_radius_m
        spin = actuators.wheel_inertia_kgm2 if actuators.wheel_inertia_kgm2 is not None else np.zeros(n)
        self._mass_land = (actuators.mass_kg + np.asarray(spin) / (r * r)).tolist()
        added = np.zeros(n) if added_mass_kg is None else np.asarray(added_mass_kg, dtype=float)
        self._mass_water = (actuators.mass_kg + added).tolist()
        g0 = 9.81
        self._brake_nm = (self.gains.brake_mu * actuators.mass_kg * g0 * r / 4.0).tolist()
        self._frictionloss = frictionloss
        self._brake_ids = actuators.brakes.reshape(-1).astype(np.int64)

    def set_command(self, controls: FloatArray, states: FloatArray, depth_ref_m: float,
                    wet: BoolArray | None = None) -> None:
        """Start a period: clip (f, φ) to each vehicle's medium and fix the references.

        The medium's box and speed cap are the world model's (:func:`aavsim.world.control_bounds`
        at the measured position: water where the depth under the vehicle is > 0).

        Args:
            controls: (N, 2) planner commands (f_mps2, φ_rad).
            states: (N, 4) measured (p_m, q_m, v_mps, θ_rad); v along the heading, through the
                water when wet.
            depth_ref_m: the true river level d_ref (m).
            wet: (N,) ``aavsim.world.in_river`` at the states' positions when the caller has
                it already (default: computed here).
        """
        x = np.asarray(states, dtype=float).reshape(-1, 4)
        veh = self.scenario.vehicle
        if self.compiled and wet is not None:
            self._set_command_compiled(np.asarray(controls, dtype=float).reshape(-1, 2), x, np.asarray(wet, dtype=bool))
            return
        if wet is None:
            wet = world.in_river(self.scenario.terrain, x[:, world.P], x[:, world.Q], depth_ref_m)
        bounds = world.medium_bounds(wet, veh)
        c = world.clip_controls(np.asarray(controls, dtype=float).reshape(-1, 2), bounds)
        f, phi = c[:, 0], c[:, 1]
        T = self.scenario.episode.step_s
        self._a_ff = f * np.cos(phi)
        self._v0 = np.clip(x[:, world.V], 0.0, bounds[:, 2])
        self._vmax = bounds[:, 2]
        self._steer_max = bounds[:, 1]
        k = world.kinematic_constants(self.scenario.terrain, self.scenario.river, self.scenario.vehicle, T)
        self._rate = world.heading_change(self._v0, f, phi, self._vmax, k) / T
        self._theta0 = x[:, world.THETA].copy()
        self._wet = np.asarray(wet, dtype=bool)
        self._may_hold = (self._a_ff <= 0.0) & ~self._wet
        # Plain-float copies for the per-update hot path (:meth:`update`).
        self._period = list(zip(self._v0.tolist(), self._a_ff.tolist(), self._vmax.tolist(),
                                self._steer_max.tolist(), self._rate.tolist(), self._theta0.tolist(),
                                (-phi).tolist(), self._wet.tolist(), self._may_hold.tolist(),
                                strict=True))
        #: The same per-period values as an (N, 9) array for the compiled path (bools as 0/1).
        self._period_a = np.array(self._period, dtype=float).reshape(-1, 9)

    def _set_command_compiled(self, controls: FloatArray, x: FloatArray, wet: BoolArray) -> None:
        """:meth:`set_command` by one compiled call (:func:`aavsim.physics._kernels.period_command`,
        the same values; ``tests/test_control.py``): the per-period array, the other attributes
        its columns."""
        from aavsim.physics import _kernels

        s = self.scenario
        k = world.kinematic_constants(s.terrain, s.river, s.vehicle, s.episode.step_s)
        out = np.empty((len(x), 9))
        _kernels.period_command(np.ascontiguousarray(controls), np.ascontiguousarray(x[:, world.V]),
                                np.ascontiguousarray(x[:, world.THETA]), wet, self._limits, float(k.step_s),
                                float(k.turn_gain_s2pm), float(s.episode.step_s), out)
        self._period_a = out
        self._v0, self._a_ff, self._vmax, self._steer_max, self._rate, self._theta0 = out[:, :6].T
        self._wet, self._may_hold = wet, out[:, 8] != 0.0
        self._period = [tuple(row) for row in out.tolist()]

    def kernel_arrays(self, k_jet: float) -> tuple[FloatArray, IntArray, FloatArray, IntArray, IntArray]:
        """The controller's constants for the compiled update
        (:func:`aavsim.physics._kernels.control_update`): the gains vector (``k_jet``, the jets'
        submersion per metre of depth, included), the (N, ≤6) actuator ids and their (N, ≤6, 2)
        ranges per vehicle (steer, drive, thrust), the four widths and the (N, k) brake dofs.

        Raises:
            ValueError: more than two steering, drive or thrust actuators per vehicle (the
                compiled update handles up to two of each).
        """
        g, n = self.gains, len(self._mass)
        n_steer, n_drive, n_thrust, n_brake = self._widths
        if max(n_steer, n_drive, n_thrust) > 2:
            raise ValueError("the compiled controller drives at most two actuators of each kind")
        gains = np.array([g.speed_kp_per_s, g.speed_ki_per_s2, g.integral_limit_n, g.heading_k_per_s,
                          g.min_speed_mps, float(g.steer_mode == "direct"), g.brake_speed_mps,
                          g.yaw_thrust_n_per_radps, g.max_yaw_thrust_n, g.traction_mu, g.slip_limit_mps,
                          self.act.wheel_radius_m, self._L, 0.5 * self._W, k_jet,
                          float(g.steer_mode != "direct" and n_thrust == 2), g.brake_decel_mps2,
                          g.stop_speed_mps])
        width = n_steer + n_drive + n_thrust
        ids = self._ctrl_ids.reshape(n, width) if n else np.zeros((0, width), dtype=np.int64)
        bounds = np.array(self._bounds, dtype=float).reshape(n, width, 2)
        return (gains, np.ascontiguousarray(ids), bounds, np.array(self._widths, dtype=np.int64),
                np.ascontiguousarray(self._brake_ids.reshape(n, n_brake)))

    def update(self, ctrl: FloatArray, t_s: float, dt_s: float, speed_mps: FloatArray | Sequence[float],
               heading_rad: FloatArray | Sequence[float],
               yaw_rate_radps: FloatArray | Sequence[float] | None = None,
               resist_n: FloatArray | Sequence[float] | None = None,
               wheels: Sequence[WheelState] | None = None) -> None:
        """Write actuator commands into ``ctrl`` (``data.ctrl``) at time ``t_s`` into the period.

        Args:
            ctrl: the model's control vector, modified in place.
            t_s: time since the start of the period (s).
            dt_s: time until the next update (s), for the integral.
            speed_mps: (N,) measured speed along the heading (through water when wet).
            heading_rad: (N,) measured heading.
            yaw_rate_radps: (N,) measured yaw rate (for the differential thrust in water).
            resist_n: (N,) known resisting force along the heading (N): slope gravity and the
                water model's hull drag at the measured speed; fed forward.
            wheels: per vehicle, the driven wheels' loads and spin and the jets' submersion
                (:class:`WheelState`); default every wheel loaded and rolling, jets submerged.
        """
        g, speeds, headings = self.gains, _floats(speed_mps), _floats(heading_rad)
        n = len(speeds)
        yaws = _floats(yaw_rate_radps) if yaw_rate_radps is not None else None
        resists = _floats(resist_n) if resist_n is not None else [0.0] * n
        n_steer, n_drive, n_thrust, _ = self._widths
        differential = yaws is not None and g.steer_mode != "direct" and n_thrust == 2
        ki_dt = g.speed_ki_per_s2 * dt_s
        vals: list[float] = []
        brakes: list[float] = []
        # Plain floats per vehicle: for a few vehicles this is several times faster than numpy.
        for i in range(n):
            v = speeds[i]
            wheel = wheels[i] if wheels is not None else _ROLLING
            force, holding = self._force(i, t_s, ki_dt, v, resists[i])
            delta, r_cmd = self._steer(i, t_s, v, headings[i])
            row = _ackermann(delta, self._period[i][3], self._L, 0.5 * self._W)[:n_steer]
            row += self._drive(0.5 * force, v, wheel)[:n_drive]
            base = 0.5 * force if self._period[i][7] else 0.0
            diff = 0.0
            if differential and base and yaws is not None:
                diff = min(max(g.yaw_thrust_n_per_radps * (r_cmd - yaws[i]), -g.max_yaw_thrust_n),
                           g.max_yaw_thrust_n)
            row += [(base - diff) * wheel.jet_left, (base + diff) * wheel.jet_right][:n_thrust]
            for x, (lo, hi) in zip(row, self._bounds[i], strict=True):
                vals.append(lo if x < lo else hi if x > hi else x)
            brakes += [self._brake(i, v, resists[i]) if holding else 0.0] * self._widths[3]
        ctrl[self._ctrl_ids] = vals
        if self._frictionloss is not None and self._brake_ids.size:
            self._frictionloss[self._brake_ids] = brakes

    def _force(self, i: int, t_s: float, ki_dt: float, v: float, resist: float) -> tuple[float, bool]:
        """Longitudinal force demand (N) of vehicle ``i`` and whether the brakes hold it."""
        g = self.gains
        v0, a_ff, vmax, _, _, _, _, wet, may_hold = self._period[i]
        v_ref_raw = v0 + a_ff * t_s
        v_ref = min(max(v_ref_raw, 0.0), vmax)
        if v_ref_raw != v_ref:  # at a speed limit the feed-forward stops pushing
            a_ff = 0.0
        err = v_ref - v
        if v_ref < g.brake_speed_mps and abs(v) < g.brake_speed_mps and may_hold:
            self._integral[i] = 0.0
            return 0.0, True
        m = self._mass[i]
        lim = g.integral_limit_n
        self._integral[i] = integral = min(max(self._integral[i] + ki_dt * m * err, -lim), lim)
        m_eff = self._mass_water[i] if wet else self._mass_land[i]
        return m_eff * a_ff + m * g.speed_kp_per_s * err + integral + resist, False

    def _brake(self, i: int, v: float, resist: float) -> float:
        """Brake torque capacity per wheel of vehicle ``i`` while the brakes hold it: the full
        capacity once stopped (|v| below ``stop_speed_mps``); while it still moves, the torque
        that decelerates it at the commanded rate (at least ``brake_decel_mps2``) against the
        known resistance ``resist``, within the full capacity."""
        g = self.gains
        full = self._brake_nm[i]
        if abs(v) < g.stop_speed_mps:
            return full
        push = -resist if v >= 0.0 else resist
        force = self._mass_land[i] * max(-self._period[i][1], g.brake_decel_mps2) + push
        return min(max(force * self.act.wheel_radius_m / 4.0, 0.0), full)

    def _steer(self, i: int, t_s: float, v: float, heading: float) -> tuple[float, float]:
        """Bicycle steering angle δ and commanded turn rate of vehicle ``i``."""
        g = self.gains
        _, _, _, _, rate, theta0, delta_direct, _, _ = self._period[i]
        if g.steer_mode == "direct":
            return delta_direct, 0.0
        e_theta = theta0 + rate * t_s - heading
        r_cmd = rate + g.heading_k_per_s * (math.pi - (math.pi - e_theta) % (2.0 * math.pi))
        vmin = g.min_speed_mps
        # Rolling backwards (a stalled climb) the same turn rate needs the opposite wheel angle:
        # with max(v, v_min) the heading feedback would turn the vehicle away from its heading
        # reference and spin it on the slope (full lock while it rolls down, backwards).
        return math.atan(self._L * r_cmd / (v if v < -vmin else max(v, vmin))), r_cmd

    def _drive(self, force_n: float, v: float, wheel: WheelState) -> list[float]:
        """Drive torque per front wheel for a demand of ``force_n`` each: none on an unloaded
        wheel, at most the traction μ N r, and none that would make the wheel slip further than
        the slip limit (wheel surface speed ω r against the vehicle's speed v)."""
        g, r = self.gains, self.act.wheel_radius_m
        out = []
        for load, spin in ((wheel.load_left_n, wheel.spin_left_radps),
                           (wheel.load_right_n, wheel.spin_right_radps)):
            cap = g.traction_mu * load * r
            tau = min(max(force_n * r, -cap), cap)
            slip = spin * r - v
            if tau * slip > 0.0 and abs(slip) > g.slip_limit_mps:
                tau = 0.0
            out.append(tau)
        return out


def measured_speed(lin_vel: FloatArray, heading_rad: FloatArray, current: FloatArray,
                   wet: BoolArray) -> FloatArray:
    """Speed along the heading: over ground on land, through the water when ``wet``.

    Args:
        lin_vel: (N, ≥2) world linear velocity (m/s).
        heading_rad: (N,) heading.
        current: (N, 2) true surface current at the vehicles.
        wet: (N,) in the river.
    """
    v = lin_vel[:, :2] - np.where(wet[:, None], current, 0.0)
    return np.asarray(v[:, 0] * np.cos(heading_rad) + v[:, 1] * np.sin(heading_rad), dtype=float)


__all__ = ["STEER_MODES", "ActuatorMap", "Controller", "ControllerGains", "actuator_map",
           "measured_speed", "wrap_angle"]

"""The paper's kinematic world model, pure numpy, vectorised over any leading batch dimensions.

This one module is both the kinematic-fidelity truth and the model every planner plans on.

Coordinates: p east, q north (metres); heading θ from +p, counter-clockwise (radians).

Terrain (known a priori), a V-valley with its floor at p = 0::

    z(p, q) = slope_west · (−p)   for p < 0
              slope_east · p      for p ≥ 0

River depth and surface speed, eq (1), flowing toward −q::

    d(p, q) = max(0, d_ref − z(p, q))
    w(p, q) = max(0, C1 · (ln d + C2))     (0 where d = 0)
    current = (w^x, w^y) = (0, −w)

Every other terrain (a raster, a procedural valley, the V with a river along another channel) is a
grid, ``terrain.grid`` (:mod:`aavsim.terrain`): the depth is the level at the nearest channel
station minus the ground, where the water reaches, and the current runs along the channel's
tangent there at eq (1)'s speed. Each function below takes either; ``grid`` arguments of the
kernels are ``None`` for the V.

Reference-depth random walk, eq (4): ``d_ref[k+1] = d_ref[k] + o,  o ~ N(0, U_riv)``.

Vehicle state ``s = (p, q, v, θ)``, control ``a = (f, φ)``, eqs (19)–(21)::

    p' = p + v T cos θ (+ w^x T in the river)
    q' = q + v T sin θ (+ w^y T in the river)
    v' = clip(v + f T cos φ, 0, v_max)
    θ' = θ − 2 f' T² L sin φ / (W² + L²)

where f' is the acceleration actually applied: f' = f unless the clip at 0 binds, then
f' = (v' − v) / (T cos φ) (a brake stops the vehicle and no more; a deviation from the paper,
which has no clip; see :func:`applied_speed`).

The control box ``|f| ≤ f_max, |φ| ≤ δ_max`` and the speed cap ``v_max`` are those of the medium
at the current position (water when the depth under the vehicle is > 0, else land).

Targets, eq (5), constant velocity with state ``χ = (p, ṗ, q, q̇)``: ``χ' = F χ + e``,
``e ~ N(0, U_targ)`` with the white-noise-acceleration covariance (spectral density q_a)::

    F = blockdiag(A, A),  A = [[1, T], [0, 1]]
    U_targ = q_a · blockdiag(B, B),  B = [[T³/3, T²/2], [T²/2, T]]

Each equation is written once, here, and every layer calls it: scalar kernels for per-body
Python loops (:func:`elevation_scalar`, :func:`surface_speed_scalar`), vectorised kernels for
the hot paths (:func:`surface_speed_kernel`, :func:`medium_kernel`, :func:`step_kernel`,
:func:`step_normalised_kernel`, :func:`applied_speed`, :func:`heading_change`, with their
scalars gathered in :class:`KinematicConstants`), the control box (:func:`medium_limits`,
:func:`control_bounds`), and the array-friendly wrappers (:func:`surface_speed`,
:func:`current_velocity`, :func:`vehicle_step`, :class:`WorldModel`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aavsim import fmath
from aavsim import terrain as grids  # ``terrain`` names the TerrainConfig arguments below
from aavsim.config import PlannerModelConfig, RiverConfig, Scenario, TerrainConfig, VehicleConfig
from aavsim.terrain import TerrainGrid

FloatArray = NDArray[np.float64]

#: Column indices of a vehicle state row ``(p, q, v, θ)``.
P, Q, V, THETA = 0, 1, 2, 3
#: Column indices of a target state row ``(p, ṗ, q, q̇)``.
TP, TPD, TQ, TQD = 0, 1, 2, 3


@dataclass(frozen=True)
class WorldModel:
    """The parameters the kinematic model needs, gathered from a :class:`Scenario`.

    Attributes:
        terrain: valley geometry.
        river: river constants (truth, or the planner's belief under model mismatch).
        vehicle: geometry and control limits.
        step_s: period T in seconds.
        vehicle_model: how the vehicle answers commands in the planner's belief
            (``[planner_model]``'s vehicle part); None for the truth, the paper's model.
    """

    terrain: TerrainConfig
    river: RiverConfig
    vehicle: VehicleConfig
    step_s: float
    vehicle_model: PlannerModelConfig | None = None

    @classmethod
    def truth(cls, s: Scenario) -> WorldModel:
        """The true world of scenario ``s``."""
        return cls(s.terrain, s.river, s.vehicle, s.episode.step_s)

    @classmethod
    def planner_view(cls, s: Scenario) -> WorldModel:
        """The world as the planner models it: river constants scaled by ``planner_model``, and the
        vehicle's answer to commands as its vehicle part says (the paper's model by default)."""
        r = replace(
            s.river,
            c1_mps=s.river.c1_mps * s.planner_model.river_c1_factor,
            c2=s.river.c2 * s.planner_model.river_c2_factor,
        )
        model = None if s.planner_model.paper else s.planner_model
        return cls(s.terrain, r, s.vehicle, s.episode.step_s, model)

    @property
    def grid(self) -> TerrainGrid | None:
        """The terrain grid (None on the paper's V, whose analytic kernels run)."""
        return self.terrain.grid

    @cached_property
    def constants(self) -> KinematicConstants:
        """The scalars of one step (cached per model: hashing the configs costs microseconds)."""
        return kinematic_constants(self.terrain, self.river, self.vehicle, self.step_s, self.vehicle_model)

    @cached_property
    def drift_constants(self) -> KinematicConstants:
        """The constants without the vehicle belief: what drifts with the river (the victims) drifts
        with the whole current, not with the vehicle's ``water_current_factor``."""
        return kinematic_constants(self.terrain, self.river, self.vehicle, self.step_s)

    def elevation(self, p: ArrayLike, q: ArrayLike | None = None) -> FloatArray:
        return elevation(self.terrain, p, q)

    def depth(self, p: ArrayLike, q: ArrayLike | None, d_ref: ArrayLike) -> FloatArray:
        return river_depth(self.terrain, p, q, d_ref)

    def current(self, p: ArrayLike, q: ArrayLike | None, d_ref: ArrayLike) -> FloatArray:
        return current_velocity(self.terrain, self.river, p, q, d_ref)

    def step_vehicles(self, state: ArrayLike, control: ArrayLike, d_ref: ArrayLike) -> FloatArray:
        return vehicle_step(state, control, d_ref, self.terrain, self.river, self.vehicle, self.step_s,
                            self.vehicle_model)

    def control_bounds(self, state: ArrayLike, d_ref: ArrayLike) -> FloatArray:
        return control_bounds(state, d_ref, self.terrain, self.vehicle)


class KinematicConstants(NamedTuple):
    """The scalars of one kinematic step (eqs 1, 19–21 and the control box), by name.

    Attributes:
        slope_west: terrain slope west of the floor (m/m).
        slope_east: terrain slope east of the floor (m/m).
        c1_mps: C1 of eq (1) (m/s), for the vehicle's drift: times ``water_current_factor`` in
            a calibrated belief.
        c2: C2 of eq (1).
        accel_land_mps2: f_max on land.
        accel_water_mps2: f_max in water.
        steer_land_rad: φ_max on land.
        steer_water_rad: φ_max in water.
        speed_land_mps: v_max on land (the planner model's cap when it sets one).
        speed_water_mps: v_max in water (likewise).
        step_s: period T.
        turn_gain_s2pm: 2 T² L / (W² + L²), so that eq (19)'s heading change is
            ``gain · f · sin φ`` (s²/m).
        accel_gain_land, accel_gain_water: the acceleration achieved per commanded f > 0.
        brake_gain_land, brake_gain_water: the same for f < 0.
        turn_factor_land, turn_factor_water: the heading change as a factor on eq (19)'s.
        entry_speed_factor, exit_speed_factor: the speed kept on the first step in water after
            land, on land after water (applied where a rollout carries the previous medium).
        paper: whether the gains and factors are all 1 (the paper's model: the numpy kernels
            skip them; multiplying by 1.0 is exact, so the compiled ones apply them always).
    """

    slope_west: float
    slope_east: float
    c1_mps: float
    c2: float
    accel_land_mps2: float
    accel_water_mps2: float
    steer_land_rad: float
    steer_water_rad: float
    speed_land_mps: float
    speed_water_mps: float
    step_s: float
    turn_gain_s2pm: float
    accel_gain_land: float = 1.0
    accel_gain_water: float = 1.0
    brake_gain_land: float = 1.0
    brake_gain_water: float = 1.0
    turn_factor_land: float = 1.0
    turn_factor_water: float = 1.0
    entry_speed_factor: float = 1.0
    exit_speed_factor: float = 1.0
    paper: bool = True


@lru_cache(maxsize=64)
def kinematic_constants(terrain: TerrainConfig, river: RiverConfig, vehicle: VehicleConfig,
                        step_s: float, model: PlannerModelConfig | None = None) -> KinematicConstants:
    """:class:`KinematicConstants` of a world (cached: the configs are frozen and hashable).

    ``model`` is the planner's belief about the vehicle (None: the paper's model, the truth)."""
    lnd, wat = vehicle.land, vehicle.water
    L, W = vehicle.wheelbase_m, vehicle.track_m
    k = KinematicConstants(
        terrain.slope_west, terrain.slope_east, river.c1_mps, river.c2,
        lnd.max_accel_mps2, wat.max_accel_mps2, lnd.max_steer_rad, wat.max_steer_rad,
        lnd.max_speed_mps, wat.max_speed_mps, step_s, 2.0 * step_s * step_s * L / (W * W + L * L))
    if model is None or model.paper:
        return k
    ml, mw = model.land, model.water
    return k._replace(
        c1_mps=river.c1_mps * model.water_current_factor,
        speed_land_mps=lnd.max_speed_mps if ml.max_speed_mps is None else ml.max_speed_mps,
        speed_water_mps=wat.max_speed_mps if mw.max_speed_mps is None else mw.max_speed_mps,
        accel_gain_land=ml.accel_gain, accel_gain_water=mw.accel_gain, brake_gain_land=ml.brake_gain,
        brake_gain_water=mw.brake_gain, turn_factor_land=ml.turn_factor, turn_factor_water=mw.turn_factor,
        entry_speed_factor=model.entry_speed_factor, exit_speed_factor=model.exit_speed_factor, paper=False)


def medium_limits(vehicle: VehicleConfig) -> FloatArray:
    """The control box per medium, ``[[f_max, φ_max, v_max]_land, [..]_water]`` (m/s², rad, m/s)."""
    lnd, wat = vehicle.land, vehicle.water
    return np.array([[lnd.max_accel_mps2, lnd.max_steer_rad, lnd.max_speed_mps],
                     [wat.max_accel_mps2, wat.max_steer_rad, wat.max_speed_mps]])


def elevation_scalar(slope_west: float, slope_east: float, p: float) -> float:
    """Scalar terrain height z (m) at east position ``p`` (m), see :func:`elevation`."""
    return slope_east * p if p > 0.0 else -slope_west * p


def surface_speed_scalar(c1_mps: float, c2: float, depth_m: float) -> float:
    """Scalar eq (1): w = max(0, C1·(ln d + C2)) for d > 0, else 0 (m/s)."""
    if depth_m <= 0.0:
        return 0.0
    w = c1_mps * (math.log(depth_m) + c2)
    return w if w > 0.0 else 0.0


def surface_speed_kernel(c1_mps: float, c2: float, depth_m: FloatArray) -> FloatArray:
    """Vectorised eq (1) on an array of depths (any sign; 0 where the depth is ≤ 0), m/s."""
    w = c1_mps * (fmath.log(np.maximum(depth_m, 1e-300)) + c2)
    out: FloatArray = np.maximum(w, 0.0) * (depth_m > 0.0)
    return out


def elevation(terrain: TerrainConfig, p: ArrayLike, q: ArrayLike | None = None) -> FloatArray:
    """Terrain height z (m) at (p, q); the V does not vary with ``q`` (which may then be None)."""
    if terrain.grid is not None:
        return terrain.grid.elevation(p, _q_of(p, q))
    p = np.asarray(p, dtype=float)
    return np.where(p < 0.0, -terrain.slope_west * p, terrain.slope_east * p)


def _q_of(p: ArrayLike, q: ArrayLike | None) -> ArrayLike:
    if q is None:
        raise ValueError("a grid terrain varies with q: pass the north positions")
    return q


def river_depth(terrain: TerrainConfig, p: ArrayLike, q: ArrayLike | None,
                d_ref: ArrayLike) -> FloatArray:
    """Water depth in metres (broadcasts ``p``, ``q`` with ``d_ref``): on the V
    d = max(0, d_ref − z); on a grid the level at the nearest station minus z where it floods."""
    if terrain.grid is not None:
        return terrain.grid.depth(p, _q_of(p, q), d_ref)
    return np.maximum(0.0, np.asarray(d_ref, dtype=float) - elevation(terrain, p, q))


def height_above_bed(terrain: TerrainConfig, p: ArrayLike, q: ArrayLike | None) -> FloatArray:
    """Ground height above the local channel bed (m): the depth is ``d_ref`` minus it where the
    water reaches; z on the V (its bed is 0)."""
    if terrain.grid is not None:
        return grids.sample(terrain.grid, grids.E, p, _q_of(p, q))
    return elevation(terrain, p, q)


def in_river(terrain: TerrainConfig, p: ArrayLike, q: ArrayLike | None, d_ref: ArrayLike) -> NDArray[np.bool_]:
    """True where the depth under the point is > 0."""
    return river_depth(terrain, p, q, d_ref) > 0.0


def surface_speed(river: RiverConfig, depth: ArrayLike) -> FloatArray:
    """Eq (1): w = C1·(ln d + C2), clipped at 0, and 0 where the depth is 0 (m/s)."""
    return surface_speed_kernel(river.c1_mps, river.c2, np.asarray(depth, dtype=float))


def current_velocity(terrain: TerrainConfig, river: RiverConfig, p: ArrayLike, q: ArrayLike | None,
                     d_ref: ArrayLike) -> FloatArray:
    """Surface current (w^x, w^y) in m/s, stacked on a last axis of size 2: (0, −w) on the V,
    w along the channel's downstream tangent on a grid."""
    return current_of_depth(terrain, river, p, q, river_depth(terrain, p, q, d_ref))


def current_of_depth(terrain: TerrainConfig, river: RiverConfig, p: ArrayLike, q: ArrayLike | None,
                     depth: ArrayLike) -> FloatArray:
    """:func:`current_velocity` where the caller has the depths at (p, q) already (m)."""
    w = surface_speed(river, depth)
    if terrain.grid is not None:
        tan = terrain.grid.tangent(*np.broadcast_arrays(np.asarray(p, dtype=float), np.asarray(_q_of(p, q))))
        return tan * w[..., None]
    return np.stack([np.zeros_like(w), -w], axis=-1)


def surface_height(terrain: TerrainConfig, p: ArrayLike, q: ArrayLike | None, d_ref: ArrayLike) -> FloatArray:
    """Height (m) of the water surface over (p, q), or of the ground where it is dry: on the V
    ``max(z, d_ref)``, on a grid ``z + depth`` (the level at the nearest channel station)."""
    z = elevation(terrain, p, q)
    if terrain.grid is not None:
        out: FloatArray = z + river_depth(terrain, p, q, d_ref)
        return out
    return np.maximum(z, d_ref)


def depth_ref_walk(d_ref: float, var_m2: float, rng: np.random.Generator) -> float:
    """Eq (4): one step of the reference-depth random walk."""
    return float(d_ref + rng.normal(0.0, np.sqrt(var_m2)))


def control_bounds(state: ArrayLike, d_ref: ArrayLike, terrain: TerrainConfig,
                   vehicle: VehicleConfig) -> FloatArray:
    """Per-vehicle ``(f_max, φ_max, v_max)`` of the medium at the vehicle's position, shape (..., 3)."""
    s = np.asarray(state, dtype=float)
    return medium_bounds(in_river(terrain, s[..., P], s[..., Q], d_ref), vehicle)


def medium_bounds(wet: ArrayLike, vehicle: VehicleConfig) -> FloatArray:
    """:func:`control_bounds` from whether each vehicle is in the river, shape (..., 3)."""
    lim = medium_limits(vehicle)
    return np.where(np.asarray(wet, dtype=bool)[..., None], lim[1], lim[0])


def clip_controls(control: ArrayLike, bounds: ArrayLike) -> FloatArray:
    """Clip ``(f, φ)`` into the box given by ``bounds[..., :2]`` from :func:`control_bounds`."""
    c = np.asarray(control, dtype=float)
    b = np.asarray(bounds, dtype=float)
    return np.clip(c, -b[..., :2], b[..., :2])


def medium_kernel(k: KinematicConstants, p: FloatArray, d_ref: FloatArray | float
                  ) -> tuple[NDArray[np.bool_], FloatArray]:
    """Whether each position is in the river and the surface speed w there (eq 1), m/s (the V)."""
    sw, se = k.slope_west, k.slope_east
    z = np.abs(p) * sw if sw == se else np.where(p < 0.0, -sw * p, se * p)
    depth = d_ref - z
    return depth > 0.0, surface_speed_kernel(k.c1_mps, k.c2, depth)


def medium_grid(k: KinematicConstants, grid: TerrainGrid, p: FloatArray, q: FloatArray, d_ref: FloatArray | float
                ) -> tuple[NDArray[np.bool_], FloatArray, FloatArray]:
    """On a grid terrain: whether each position is in the river and the current (w^x, w^y) (m/s)."""
    depth = grid.depth(p, q, d_ref)
    w = surface_speed_kernel(k.c1_mps, k.c2, depth)
    tan = grid.tangent(p, q)
    return depth > 0.0, w * tan[..., 0], w * tan[..., 1]


def medium_any(k: KinematicConstants, grid: TerrainGrid | None, p: FloatArray, q: FloatArray,
               d_ref: FloatArray | float) -> tuple[NDArray[np.bool_], FloatArray, FloatArray]:
    """:func:`medium_kernel` (the V, current (0, −w)) or :func:`medium_grid`: wet, w^x, w^y."""
    if grid is None:
        wet, w = medium_kernel(k, p, d_ref)
        return wet, np.zeros_like(w), -w
    return medium_grid(k, grid, p, q, d_ref)


def step_medium(k: KinematicConstants, grid: TerrainGrid | None, p: FloatArray, q: FloatArray,
                d_ref: FloatArray | float) -> tuple[NDArray[np.bool_], FloatArray, FloatArray | None]:
    """The medium and current as :func:`step_kernel` takes them: ``(wet, w, None)`` on the V (the
    surface speed w, flowing toward −q), ``(wet, w^y, w^x)`` on a grid."""
    if grid is None:
        wet, w = medium_kernel(k, p, d_ref)
        return wet, w, None
    wet, wx, wy = medium_grid(k, grid, p, q, d_ref)
    return wet, wy, wx


def step_kernel(k: KinematicConstants, p: FloatArray, q: FloatArray, v: FloatArray, th: FloatArray,
                f: FloatArray | float, phi: FloatArray | float, wet: NDArray[np.bool_], w: FloatArray,
                wx: FloatArray | None = None, prev_wet: NDArray[np.bool_] | None = None
                ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Eqs (19)/(21) on arrays: the next ``(p, q, v, θ)`` under controls inside the box.

    Args:
        k: the step's constants.
        p, q: positions (m); v: speed (m/s); th: heading (rad); any common shape.
        f, phi: acceleration (m/s²) and steering (rad), already inside the medium's box.
        wet: whether each vehicle is in the river; w: the surface speed there (m/s), flowing
            toward −q (the V), or with ``wx`` given the current's (w^x, w^y) = (wx, w).
        prev_wet: the medium of the previous step of a rollout, if any: where it differs, a
            calibrated belief first keeps ``entry_speed_factor`` / ``exit_speed_factor`` of v.
    """
    v = across_bank(k, v, wet, prev_wet)
    T = k.step_s
    vT = v * T
    p1 = p + vT * np.cos(th)
    q1 = q + vT * np.sin(th)
    if wx is None:
        q1 -= w * T
    else:
        p1 += wx * T
        q1 += w * T
    if k.paper:
        v1, f_applied = applied_speed(v, f, phi, np.where(wet, k.speed_water_mps, k.speed_land_mps), T)
        th1 = th - k.turn_gain_s2pm * f_applied * np.sin(phi)
        return p1, q1, v1, th1
    # a calibrated belief: the speed under the achieved acceleration g·f; the turn is eq (19)'s
    # under the command (what the vehicle's controller steers to), times the turn factor
    f = np.asarray(f, dtype=float)
    gain = np.where(wet, np.where(f > 0.0, k.accel_gain_water, k.brake_gain_water),
                    np.where(f > 0.0, k.accel_gain_land, k.brake_gain_land))
    v_max = np.where(wet, k.speed_water_mps, k.speed_land_mps)
    _, f_applied = applied_speed(v, f, phi, v_max, T)
    v1, _ = applied_speed(v, f * gain, phi, v_max, T)
    th1 = th - k.turn_gain_s2pm * f_applied * np.sin(phi) * np.where(wet, k.turn_factor_water, k.turn_factor_land)
    return p1, q1, v1, th1


def across_bank(k: KinematicConstants, v: FloatArray, wet: NDArray[np.bool_],
                prev_wet: NDArray[np.bool_] | None) -> FloatArray:
    """The speed a calibrated belief keeps on the first step of a rollout in a new medium:
    ``v · entry_speed_factor`` afloat after land, ``v · exit_speed_factor`` on land after water,
    else ``v`` (and ``v`` itself in the paper's model or on a rollout's first step, ``prev_wet``
    None)."""
    if prev_wet is None or k.paper:
        return v
    out: FloatArray = v * np.where(wet == prev_wet, 1.0, np.where(wet, k.entry_speed_factor, k.exit_speed_factor))
    return out


def applied_speed(v: FloatArray, f: FloatArray | float, phi: FloatArray | float,
                  v_max: FloatArray | float, step_s: float) -> tuple[FloatArray, FloatArray]:
    """Eq (19)'s speed kept in [0, v_max], and the acceleration that turns the vehicle.

    ``v' = clip(v + f T cos φ, 0, v_max)``. Where the clip at 0 binds (a brake that would
    reverse the vehicle), only the part of the braking that stops it is applied,
    ``f' = f · v / (−f T cos φ) = −v / (T cos φ)``: a stopped vehicle that "brakes" while steered does not turn,
    and one that stops within the period turns by that fraction of eq (19)'s turn. Elsewhere,
    including at the speed cap (where the drive force is still applied and balanced by drag, as
    in the physics), ``f' = f`` and eq (19) is unchanged. A model deviation: the paper has no
    speed clip, and with the clip but the commanded f the model would pivot a stopped vehicle
    in place, which a grounded car cannot do.

    Returns:
        ``(v', f')`` in m/s and m/s².
    """
    tcos = step_s * np.cos(phi)
    raw = v + np.multiply(f, tcos)
    v1 = np.minimum(np.maximum(raw, 0.0), v_max)
    # f · v / (−f T cos φ) = −v / (T cos φ) where the brake would reverse the vehicle
    return v1, np.where(raw < 0.0, -v / tcos, f)


def heading_change(v: FloatArray, f: FloatArray | float, phi: FloatArray | float,
                   v_max: FloatArray | float, k: KinematicConstants) -> FloatArray:
    """Eq (19)'s heading change θ' − θ (rad) over one period, with the applied acceleration.

    ``Δθ = −2 f_applied T² L sin φ / (W² + L²)``, see :func:`applied_speed`.
    """
    _, f_applied = applied_speed(v, f, phi, v_max, k.step_s)
    out: FloatArray = -k.turn_gain_s2pm * f_applied * np.sin(phi)
    return out


def step_normalised_kernel(k: KinematicConstants, p: FloatArray, q: FloatArray, v: FloatArray,
                           th: FloatArray, uf: ArrayLike, uphi: ArrayLike, d_ref: FloatArray | float,
                           grid: TerrainGrid | None = None) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`step_kernel` under normalised controls ``u ∈ [−1, 1]²`` scaled to the medium's box.

    ``f = u_f · f_max(medium)``, ``φ = u_φ · φ_max(medium)``: every control is feasible.
    """
    return step_normalised_rollout(k, p, q, v, th, uf, uphi, d_ref, grid)[:4]


def step_normalised_rollout(k: KinematicConstants, p: FloatArray, q: FloatArray, v: FloatArray,
                            th: FloatArray, uf: ArrayLike, uphi: ArrayLike, d_ref: FloatArray | float,
                            grid: TerrainGrid | None = None, prev_wet: NDArray[np.bool_] | None = None
                            ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
    """One step of a rollout: :func:`step_normalised_kernel` given the previous step's medium
    (None on the first), and this step's medium for the next."""
    wet, w, wx = step_medium(k, grid, p, q, d_ref)
    f = np.multiply(uf, np.where(wet, k.accel_water_mps2, k.accel_land_mps2))
    phi = np.multiply(uphi, np.where(wet, k.steer_water_rad, k.steer_land_rad))
    return (*step_kernel(k, p, q, v, th, f, phi, wet, w, wx, prev_wet), wet)


def vehicle_step(state: ArrayLike, control: ArrayLike, d_ref: ArrayLike, terrain: TerrainConfig,
                 river: RiverConfig, vehicle: VehicleConfig, step_s: float,
                 model: PlannerModelConfig | None = None) -> FloatArray:
    """Eqs (19)/(21): advance vehicle states ``(..., 4)`` by one period under controls ``(..., 2)``.

    Controls outside the medium's box are clipped to it; the speed is kept in [0, v_max].
    ``d_ref`` (m) broadcasts against the batch shape (a scalar, or one value per candidate).
    ``model`` is a planner's belief about the vehicle (None: the paper's model).
    """
    s = np.asarray(state, dtype=float)
    k = kinematic_constants(terrain, river, vehicle, step_s, model)
    bounds = control_bounds(s, d_ref, terrain, vehicle)
    c = clip_controls(control, bounds)
    shape = np.broadcast_shapes(s.shape[:-1], c.shape[:-1], np.shape(d_ref))
    def flat(x: ArrayLike) -> FloatArray:  # the kernels work in place on 1-d arrays
        return np.broadcast_to(np.asarray(x, dtype=float), shape).reshape(-1)

    p, q, v, th = (flat(s[..., i]) for i in range(4))
    wet, w, wx = step_medium(k, terrain.grid, p, q, flat(d_ref))
    nxt = step_kernel(k, p, q, v, th, flat(c[..., 0]), flat(c[..., 1]), wet, w, wx)
    return np.stack(nxt, axis=-1).reshape(*shape, 4)


def target_transition(step_s: float) -> FloatArray:
    """F of eq (5) for the state (p, ṗ, q, q̇)."""
    a = np.array([[1.0, step_s], [0.0, 1.0]])
    return np.kron(np.eye(2), a)


def target_process_noise(step_s: float, accel_noise_m2ps3: float) -> FloatArray:
    """U_targ of eq (5): white-noise acceleration with spectral density q_a (m²/s³)."""
    T = step_s
    b = np.array([[T**3 / 3.0, T**2 / 2.0], [T**2 / 2.0, T]])
    return accel_noise_m2ps3 * np.kron(np.eye(2), b)


def target_step(state: ArrayLike, step_s: float, accel_noise_m2ps3: float,
                rng: np.random.Generator | None = None) -> FloatArray:
    """Eq (5): advance target states ``(..., 4)``; zero noise (eq 16) when ``rng`` is None."""
    x = np.asarray(state, dtype=float)
    out = x @ target_transition(step_s).T
    if rng is not None and accel_noise_m2ps3 > 0.0:
        cov = target_process_noise(step_s, accel_noise_m2ps3)
        out = out + rng.multivariate_normal(np.zeros(4), cov, size=x.shape[:-1])
    return out


def initial_target_states(s: Scenario, d_ref: float | None = None) -> FloatArray:
    """Targets at their start positions moving with the local river velocity, shape (M, 4)."""
    d0 = s.river.depth_ref_m if d_ref is None else d_ref
    pos = np.array([[t.p_m, t.q_m] for t in s.targets], dtype=float)
    cur = current_velocity(s.terrain, s.river, pos[:, 0], pos[:, 1], d0)
    return np.column_stack([pos[:, 0], cur[:, 0], pos[:, 1], cur[:, 1]])


def initial_vehicle_states(s: Scenario) -> FloatArray:
    """Vehicles at their start poses with zero speed, shape (N, 4) = (p, q, v, θ)."""
    return np.array([[v.p_m, v.q_m, 0.0, v.heading_rad] for v in s.vehicles], dtype=float)


def target_positions(target_states: ArrayLike) -> FloatArray:
    """(p, q) columns of target states (..., 4) → (..., 2)."""
    x = np.asarray(target_states, dtype=float)
    return x[..., [TP, TQ]]

"""The MuJoCo arena of a scenario: terrain heightfield, water surface, vehicles and victims.

:func:`build_arena` composes ``models/aav/aav.xml`` (one copy per vehicle, name prefix
``aav_<i>/``) and ``models/victim/victim.xml`` (prefix ``victim_<j>/``) into one model with
MuJoCo's ``MjSpec`` (``attach_body`` under a frame, with the name prefix), compiles it, and
returns the compiled model with the MuJoCo ids the rest of the physics needs (:class:`Arena`).
:func:`aavsim.physics.arena_mjcf.compose_mjcf` composes the same arena with dm_control's PyMJCF
(the tree and MJCF text a dm_control user extends); compiled, the two are the same model
(``tests/test_arena_mjcf.py``), and ``MjSpec`` builds it ≈ 9× faster (Scenario III: 12 against
110 ms, ``benchmarks/physics.py build``), which is what lets a single episode with its build run
faster than 300× real time.

Heightfield convention (MuJoCo 4.0.1, checked with ``mj_ray``). An ``hfield`` asset of
``size = (r_x, r_y, h, b)`` with ``nrow × ncol`` samples, used by a geom at ``(x_0, y_0, z_0)``,
is the surface::

    z(x_c, y_r) = z_0 + h · data[r · ncol + c],   data ∈ [0, 1]
    x_c = x_0 − r_x + 2 r_x · c / (ncol − 1),     y_r = y_0 − r_y + 2 r_y · r / (nrow − 1)

(row 0 at the *south* edge −y when the data is written to ``model.hfield_data``; the XML
``elevation`` attribute instead lists rows north to south and is renormalised to [0, 1] by the
compiler, so it is not used), linearly interpolated on two triangles per cell, with a solid base
of thickness ``b`` below ``z_0``. The terrain elevation ``aavsim.world.elevation`` is sampled on
the map ``[p_0, p_1] × [q_0, q_1]`` every ``Δ_p = (p_1 − p_0)/round((p_1 − p_0)/Δ)`` in p and
likewise in q (Δ = ``physics.heightfield_cell_m``), continued with the same spacing for
``HFIELD_MARGIN_M`` = 10 m beyond every edge (so the map's own samples keep their places and a
vehicle at the edge does not fall off the world), and written as
``data = (z − z_min)/(z_max − z_min)`` with ``h = z_max − z_min`` and ``z_0 = z_min``.
The V-valley is linear in p between samples, so the heightfield is exact except in the one cell
that holds the valley-floor kink when p = 0 is not a sample: there the surface is the chord,
at most Δ·(slope_west + slope_east)/4 above the V. A grid terrain (``terrain.grid``,
:mod:`aavsim.terrain`) is sampled at its own nodes, which are the heightfield's (2-D: z varies
with q), the margin continuing its edge values as its bilinear lookup does; between the nodes
MuJoCo's two triangles and the grid's bilinear surface differ by at most a quarter of the cell's
twist |z₀₀ + z₁₁ − z₀₁ − z₁₀| / 4 (meander: under 4 cm in 99 % of its cells, 17 cm at most).

Water surface (visual only, group 1): on the V the plane z = d_ref of the mocap body ``water``
(moved to the ramped d_ref by the MuJoCo world). On a grid terrain the river's level is
``d_ref + bed`` of the nearest channel station where the water reaches, not one plane; the body
instead carries a second heightfield, ``water`` (:func:`water_heightfield`), the surface at
d_ref = 0 at the grid's nodes, ``s₀ = z − t`` (t the flood threshold), raised by the body's height
d_ref: it stands above the ground exactly at the wet nodes (d_ref > t), at the true level where
the ground rises monotonically from the channel (t = e, the height above the bed: s₀ = bed), and
``t − e`` below the true level in a flooded hollow behind higher ground (1.3 % of meander's
nodes, at most 0.22 m there), which then shows its water too low rather than too high; a dry
hollow stays dry. It costs a second heightfield's triangles when drawn: CPU time per 1280 × 720
frame from the top camera on llvmpipe (software GL), meander 0.52 s against 0.36 s without the
water, floodplain 0.86 s against 0.59 s.

Collision filtering (``contype``/``conaffinity`` bits): terrain 0/1, wheels 1/0, hulls 3/2,
victims 1/2. So wheels touch only the terrain; hulls touch the terrain and victims; victims
touch the terrain and hulls but not each other. Two vehicles touch only through their fenders
(:func:`_add_fender_pairs`: explicit pairs of the ``fender`` capsules, whose own bits are
cleared in the arena; the chassis bodies' contacts with each other are excluded); the wheels'
terrain contacts are explicit pairs too (:func:`_add_wheel_pairs`). Geom groups: 0 terrain only (use
``geomgroup = (1, 0, 0, 0, 0, 0)`` in ``mj_ray`` for line of sight), 1 the water surface,
2 visual geoms, 3 collision geoms (and the invisible terrain planes), 4 sites.

Vehicle geometry: the axles and wheels are placed at the scenario's ``vehicle.wheelbase_m`` and
``vehicle.track_m`` (the shipped model has L = 3.0 m, W = 1.8 m), so the physics vehicle and the
planner's kinematic model share L and W; the hull box stays 3.6 × 1.8 × 1.0 m. The steering
joint range and actuator ctrlrange are ±max(δ_land, δ_water) of the scenario (±0.6 rad).

Vehicle placement: the chassis is tilted onto the least-squares plane through the terrain under
its four wheels (heading kept about +z) and lowered until the lowest wheel touches the terrain,
unless the river floats it level at its draft with every wheel clear of the bed; a vehicle on
its wheels then starts at its settled height (:func:`_settle_starts`: the tyres' static
sinkage, ≈ 0.7 mm), so that its first step is at rest, not a free fall onto undeflected tyres;
on a grid terrain, whose ground under a vehicle may be twisted, at its settled pose on three
wheels, a few centimetres from the placed (p, q).

Vehicle–vehicle contact: every vehicle carries a fender collar (``models/aav/README.md``,
"Fenders"); two vehicles touch only fender to fender, an explicit contact pair of their
``fender`` capsules with the margin of the two collars and a ``solref`` derived from the
fenders' rating (:func:`fender_solref`), never clamped by MuJoCo at any allowed timestep.
Victims float at their equilibrium draft ``m / (ρ A)`` below the local surface (d_ref on the
V; on a grid terrain the ground plus the depth) with the long axis along the river (+q on the V,
the channel's tangent on a grid), never below the terrain (5 mm above it where the water is too
shallow). Vehicles are placed likewise on any terrain: the terrain under the four wheels is
sampled in p and q, and a vehicle floats level at its draft below the local surface.

Terrain collision (``terrain_collision``, :func:`terrain_collision_of`): the V-valley is exactly
two planes, so by default there two plane geoms (group 3, invisible) carry the terrain contacts
(``"planes"``: exact, and far cheaper than the heightfield: no cell search, one contact per
wheel); ``"heightfield"`` collides every body with the sampled heightfield instead. A grid
terrain has no such planes (``"planes"`` is refused there) and by default collides
``"wheel_planes"``: the hulls and victims with the heightfield, and each wheel with its own
invisible plane (a mocap body, group 3, an explicit pair) that is moved before every physics
step under the wheel: through the heightfield's surface there (MuJoCo's own triangles, so that
wheels, hulls, victims and rays meet one surface) with the slope of the grid's bilinear surface
(continuous inside a cell, where the triangles' slope jumps across the diagonal by the cell's
twist; :class:`WheelPlanes`, :func:`aavsim.physics._kernels.wheel_planes`). MuJoCo collides a sphere
with a heightfield prism by prism (each triangle extruded down to the base); a wheel pressed a
centimetre into the ground overlaps several prisms and gets up to six contacts, those at the
rim of its penetration tilted by up to 20° from the ground's normal, with their own depths: on
the V's planar banks the heightfield raised the episodes' peak contact force from ≈ 0.5 to ≈ 0.9
of the weight and the peak chassis acceleration from ≈ 0.7 to ≈ 1.0 g, while wheel planes on
the same V sampled as a grid give the two planes' numbers (≈ 0.5 W, ≈ 0.7 g; ``benchmarks/physics.py
terrain``). Planes that met the bilinear surface instead, 17 cm from the triangles at worst on
the meander's crests (4 cm in 99 % of its cells), let the hulls, which meet the triangles, strike
the ground where the wheels still had clearance; planes on the triangles' own facets kicked the
wheels at every diagonal (peaks up to 2.9 g in 40-step meander episodes that otherwise stay
under 1.8 g). Contacts use the elliptic friction cone: with the pyramidal cone a tyre landing
with a sideways slip (a vehicle drifting with the current as its wheels touch the far bank)
raised single-step normal-force spikes of 5–15× the wheel load.

Sensor mast: each vehicle's ``sensor`` site (the start of its line-of-sight rays) sits
``sensor.mast_height_m`` above the chassis origin (the hull box's centre), at the shipped model's
mast (x, y), and the mast's visual cylinder and beacon are stretched up to it
(:func:`sensor_site_pos_m`).

Composition detail: MuJoCo only allows a free joint on a child of the world body, so each model's
own ``root`` free joint is removed and a free joint is added to a world body named after the
prefix (``aav_<i>/``, as PyMJCF names its attachment frame), which the model's body is attached
under. The chassis (or victim) body is welded to that body at the identity pose, so its free
joint is the chassis' pose: ``qpos[qpos_adr:qpos_adr+7]`` is the chassis position and quaternion.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import importlib.resources
import itertools
import math
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from aavsim import terrain as grids
from aavsim.config import Scenario
from aavsim.errors import ConfigError
from aavsim.physics import _kernels
from aavsim.world import elevation, river_depth

FloatArray = NDArray[np.float64]

#: Folder holding the shipped MJCF models (``aav/``, ``victim/``).
MODELS_DIR = Path(str(importlib.resources.files("aavsim.models")))
AAV_XML = MODELS_DIR / "aav" / "aav.xml"
VICTIM_XML = MODELS_DIR / "victim" / "victim.xml"

#: Thickness of the solid base under the heightfield's lowest point (m).
HFIELD_BASE_M = 1.0
#: ... and under the visual water surface's (a grid terrain's: :func:`water_heightfield`) (m).
WATER_BASE_M = 0.01
#: Flood thresholds above this (m) are drawn as this: such ground never floods in any river.
WATER_MAX_THRESHOLD_M = 100.0
#: Terrain beyond each edge of the map, so that a vehicle at the map's edge does not drive off
#: the world (m).
HFIELD_MARGIN_M = 10.0
#: Gap left between the lowest wheel and the terrain at the start (m): none, the vehicle starts
#: touching (a drop, even of a few mm, is an impact on stiff tyres at a 10–20 ms step).
START_CLEARANCE_M = 0.0
#: Gap left between a stranded victim and the terrain at the start (m).
VICTIM_CLEARANCE_M = 0.005
#: Terrain contact friction, torsional and rolling (the sliding coefficient is the scenario's
#: ``physics.tyre_ground_mu``, for the wheels' explicit pairs and the terrain geoms; a hull or a
#: victim touching the terrain takes the larger of its own, 0.6 and 0.8, and that: MuJoCo's mixing).
TERRAIN_FRICTION_TORSION_ROLL = (0.005, 0.0001)
#: How the vehicles and victims collide with the terrain (see :func:`build_arena`).
TERRAIN_COLLISIONS = ("planes", "heightfield", "wheel_planes")
#: Name of vehicle i's wheel w ground plane (and of its mocap body), ``terrain_collision =
#: "wheel_planes"``.
WHEEL_PLANE_NAME = "ground_{i}_{w}"
#: Wheel–terrain contact: normal reference (the wheel's compliance, tyre and suspension at the
#: ride frequency, 1/(2π · 1.0 Hz) ≈ 0.16 s, critically damped: models/aav/README.md) and the
#: friction reference (tyre relaxation).
WHEEL_SOLREF = (0.16, 1.0)
WHEEL_SOLREF_FRICTION = (0.1, 1.0)
#: ... and its impedance: stiff (d → 0.999), so that a braked vehicle does not creep on the slope.
WHEEL_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)
#: Friction cone of the arena's contacts.
ARENA_CONE = "elliptic"
#: The vehicles' fenders (models/aav/README.md, "Fenders"): every hull carries an air-filled
#: fender collar of this diameter, which is also how far it stands off the hull (m) ...
FENDER_DIAMETER_M = 0.5
#: ... rated, like the smallest pneumatic fender of ISO 17357-1 (0.5 m × 1.0 m, 50 kPa initial
#: pressure), at 60 % deflection: energy absorbed (J), reaction (N), deflection (m) ...
FENDER_RATED_ENERGY_J = 6000.0
FENDER_RATED_REACTION_N = 64000.0
FENDER_RATED_DEFLECTION_M = 0.6 * FENDER_DIAMETER_M
#: ... its damping ratio (ζ = 0.1: restitution e = exp(−πζ/√(1 − ζ²)) = 0.73, about half the
#: impact energy dissipated, the hysteresis of rubber fenders) ...
FENDER_DAMPING_RATIO = 0.1
#: ... and the friction of fender on fender (rubber on rubber, wet).
FENDER_FRICTION = 0.5
#: Fender–fender contact impedance: constant (d = 0.99), so the contact is the linear spring
#: of the solref time constant at every deflection.
FENDER_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)
#: Settling of the vehicles that start on land, once per build (:func:`_settle_starts`):
#: timestep (s) and duration (s).
SETTLE_TIMESTEP_S = 0.004
SETTLE_DURATION_S = 0.4
#: ... on a grid terrain, where a vehicle placed on the plane fit of a twisted patch rocks onto
#: three wheels first (s).
SETTLE_DURATION_GRID_S = 2.0
#: ... the friction of the fender pairs (sliding twice, torsional, rolling twice).
FENDER_PAIR_FRICTION = (FENDER_FRICTION, FENDER_FRICTION, 0.005, 0.0001, 0.0001)
#: Offscreen framebuffer size, enough for 1080p video.
OFFSCREEN_SIZE = (1920, 1080)
#: Shadow map size (texels), headlight, haze, the two directional lights and the water's colour.
SHADOW_SIZE = 4096
HEADLIGHT = {"ambient": (0.35, 0.35, 0.35), "diffuse": (0.5, 0.5, 0.5), "specular": (0.0, 0.0, 0.0)}
HAZE_RGBA = (0.6, 0.7, 0.8, 1.0)
LIGHTS = {
    "sun": {"pos": (0.0, 0.0, 200.0), "dir": (0.3, 0.2, -1.0), "diffuse": (0.7, 0.7, 0.7), "castshadow": True},
    "fill": {"pos": (0.0, 0.0, 200.0), "dir": (-0.3, -0.2, -1.0), "diffuse": (0.25, 0.25, 0.25),
             "castshadow": False},
}
WATER_RGBA = (0.15, 0.4, 0.65, 0.55)
#: The sky (a vertical gradient; a skybox's height is six faces) and the terrain's checker (two
#: by two checks per texture, one texture per metre: 0.5 m checks). MuJoCo's compiler generates
#: builtin textures texel by texel: 512 × 3072 + 512 × 512 texels took 17 ms of a 20 ms compile.
#: A smooth gradient and two-colour checks look the same at these sizes (mipmapped; a 1080p top
#: view has ≈ 8 pixels per metre).
SKY_TEXTURE = {"rgb1": (0.45, 0.6, 0.8), "rgb2": (0.05, 0.1, 0.2), "width": 128, "height": 768}
TERRAIN_TEXTURE = {"rgb1": (0.42, 0.36, 0.25), "rgb2": (0.38, 0.42, 0.26), "width": 64, "height": 64}

_WHEELS = ("front_left", "front_right", "rear_left", "rear_right")
#: The bodies :func:`_place_wheels` moves, in the order of :func:`_wheel_offsets`.
_WHEEL_HOLDERS = ("front_left_knuckle", "front_right_knuckle", "rear_left_wheel", "rear_right_wheel")


@dataclass(frozen=True)
class VehicleHandles:
    """MuJoCo ids of one vehicle in the compiled arena.

    Attributes:
        body_id: chassis body (welded to the free-floating frame whose free joint is below).
        qpos_adr: address of the free joint in ``qpos`` (7: position m, quaternion w x y z).
        dof_adr: address of the free joint in ``qvel`` (6: linear m/s world, angular rad/s local).
        hull_half_extents_m: buoyancy box half sizes in the chassis frame (x fwd, y left, z up).
        hull_center_m: buoyancy box centre in the chassis frame (m).
        mass_kg: total vehicle mass, chassis + knuckles + wheels (kg).
        steer_actuators: (front_left, front_right) position actuators; ctrl = joint angle (rad),
            positive turns the wheel to the left (counter-clockwise about +z).
        drive_actuators: (front_left, front_right) wheel torque motors; ctrl = torque (N·m),
            positive drives forward.
        thrust_actuators: (front_left, front_right) water-jet force motors; ctrl = force (N)
            along the knuckle's forward axis (so it turns with the steering).
        wheel_joints: spin hinge joints (front_left, front_right, rear_left, rear_right).
        steer_joints: steering hinge joints (front_left, front_right).
        wheel_radius_m: wheel (collision sphere) radius (m).
        sensor_site: roof site for line of sight.
        chase_camera: camera ``aav_<i>/chase``.
        jet_sites: the jets' thrust sites (front_left, front_right).
        wheel_geoms: the wheels' collision geoms (front_left, front_right, rear_left, rear_right).
        knuckle_bodies: steering knuckle bodies (front_left, front_right).
        wheel_bodies: wheel bodies (front_left, front_right, rear_left, rear_right).
        geom_ids: every geom of this vehicle (visual and collision).
        fender_geom: the fender capsule (its contacts with other vehicles' fenders are the
            vehicle–vehicle contacts).
    """

    body_id: int
    qpos_adr: int
    dof_adr: int
    hull_half_extents_m: tuple[float, float, float]
    hull_center_m: tuple[float, float, float]
    mass_kg: float
    steer_actuators: tuple[int, int]
    drive_actuators: tuple[int, int]
    thrust_actuators: tuple[int, int]
    wheel_joints: tuple[int, int, int, int]
    steer_joints: tuple[int, int]
    wheel_radius_m: float
    sensor_site: int
    chase_camera: int
    jet_sites: tuple[int, int] = (-1, -1)
    wheel_geoms: tuple[int, int, int, int] = (-1, -1, -1, -1)
    knuckle_bodies: tuple[int, int] = (-1, -1)
    wheel_bodies: tuple[int, int, int, int] = (-1, -1, -1, -1)
    geom_ids: tuple[int, ...] = ()
    fender_geom: int = -1


@dataclass(frozen=True)
class VictimHandles:
    """MuJoCo ids of one victim in the compiled arena.

    Attributes:
        body_id: victim body (welded to the free-floating frame whose free joint is below).
        qpos_adr: address of the free joint in ``qpos`` (7).
        dof_adr: address of the free joint in ``qvel`` (6).
        half_extents_m: buoyancy box half sizes in the body frame (x along the body) (m).
        mass_kg: victim mass (kg).
        marker_site: site at the body centre (line-of-sight target).
    """

    body_id: int
    qpos_adr: int
    dof_adr: int
    half_extents_m: tuple[float, float, float]
    mass_kg: float
    marker_site: int = -1


@dataclass(frozen=True)
class WheelPlanes:
    """The wheels' ground planes of ``terrain_collision = "wheel_planes"``: one mocap plane per
    wheel, moved before every physics step under the wheel, through the terrain heightfield's
    surface with the grid's bilinear slope (:func:`aavsim.physics._kernels.wheel_planes`).

    Attributes:
        rows: (N, 5) per vehicle its free joint's ``qpos`` address and the mocap ids of its
            four wheel planes (front left, front right, rear left, rear right).
        offsets_m: (4, 3) the wheel centres in the chassis frame (m).
        radius_m: the wheel radius (m).
        z_m: the terrain grid's elevations (:class:`aavsim.terrain.TerrainGrid` ``z``).
        geometry: the grid's ``(p0, q0, cell)``.
    """

    rows: NDArray[np.int64]
    offsets_m: FloatArray
    radius_m: float
    z_m: FloatArray
    geometry: FloatArray

    def args(self, data: mujoco.MjData) -> tuple[Any, ...]:
        """The arguments of :func:`~aavsim.physics._kernels.wheel_planes` on ``data``."""
        return (data.qpos, data.mocap_pos, data.mocap_quat, self.rows, self.offsets_m, self.radius_m, self.z_m,
                self.geometry)

    def place(self, data: mujoco.MjData) -> None:
        """Move every wheel's plane under its wheel for ``data``'s ``qpos``."""
        _kernels.wheel_planes(*self.args(data))


def no_wheel_planes(data: mujoco.MjData) -> tuple[Any, ...]:
    """:meth:`WheelPlanes.args` of an arena without wheel planes (no rows: nothing placed)."""
    return (data.qpos, data.mocap_pos, data.mocap_quat, np.zeros((0, 5), dtype=np.int64), np.zeros((4, 3)), 0.0,
            np.zeros((2, 2)), np.zeros(3))


@dataclass(frozen=True)
class Arena:
    """A compiled arena and the handles into it.

    Attributes:
        model: the compiled model (heightfield data already written).
        vehicles: one :class:`VehicleHandles` per scenario vehicle, in order.
        victims: one :class:`VictimHandles` per scenario target, in order.
        water_mocap: mocap index of the water-surface body ``water`` (set
            ``data.mocap_pos[water_mocap, 2] = d_ref`` to move the surface: the plane z = d_ref on
            the V, the surface d_ref above the channel's bed on a grid terrain).
        terrain_geom: the heightfield geom id (geom group 0, alone in it).
        terrain_collision_geoms: the geoms the vehicles and victims collide with as terrain
            (the two valley planes, or the heightfield).
        top_camera: the ``top`` camera id.
        hfield_id: the terrain heightfield asset id.
        water_hfield_id: on a grid terrain the visual water surface's heightfield asset id
            (:func:`water_heightfield`; −1 on the V, whose surface is a plane).
        wheel_planes: with ``terrain_collision = "wheel_planes"`` the wheels' ground planes,
            which whoever steps the model places before every physics step
            (:meth:`WheelPlanes.place`); None otherwise.
    """

    model: mujoco.MjModel
    vehicles: tuple[VehicleHandles, ...]
    victims: tuple[VictimHandles, ...]
    water_mocap: int
    terrain_geom: int
    top_camera: int
    hfield_id: int = 0
    terrain_collision_geoms: tuple[int, ...] = ()
    water_hfield_id: int = -1
    wheel_planes: WheelPlanes | None = None

    def initial_data(self) -> mujoco.MjData:
        """Fresh data at the scenario's initial state (poses from the arena, zero velocities
        and controls, brakes released), with ``mj_forward`` already run."""
        data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, data)
        return data


@dataclass(frozen=True)
class _ModelInfo:
    """Numbers read once from a compiled standalone model."""

    text: str
    total_mass_kg: float
    box_half_extents_m: tuple[float, float, float]
    box_center_m: tuple[float, float, float]
    wheel_offsets_m: FloatArray  # (4, 3) wheel centres in the chassis frame (vehicle only)
    wheel_radius_m: float
    sensor_pos_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the model's sensor site (vehicle only)
    mast_radius_m: float = 0.0
    beacon_radius_m: float = 0.0


@functools.cache
def _aav_info() -> _ModelInfo:
    text = AAV_XML.read_text(encoding="utf-8")
    m = mujoco.MjModel.from_xml_string(text)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    chassis = m.body("chassis").id
    hull = m.geom("hull")
    offsets = np.array([d.xpos[m.body(f"{w}_wheel").id] - d.xpos[chassis] for w in _WHEELS])
    return _ModelInfo(
        text=text,
        total_mass_kg=float(m.body_subtreemass[chassis]),
        box_half_extents_m=tuple(float(v) for v in hull.size),  # type: ignore[arg-type]
        box_center_m=tuple(float(v) for v in hull.pos),  # type: ignore[arg-type]
        wheel_offsets_m=offsets,
        wheel_radius_m=float(m.geom("front_left_wheel").size[0]),
        sensor_pos_m=tuple(float(v) for v in m.site("sensor").pos),  # type: ignore[arg-type]
        mast_radius_m=float(m.geom("mast_visual").size[0]),
        beacon_radius_m=float(m.geom("beacon_visual").size[0]),
    )


@functools.cache
def _victim_info() -> _ModelInfo:
    text = VICTIM_XML.read_text(encoding="utf-8")
    m = mujoco.MjModel.from_xml_string(text)
    g = m.geom("body")
    return _ModelInfo(
        text=text,
        total_mass_kg=float(m.body_subtreemass[m.body("victim").id]),
        box_half_extents_m=tuple(float(v) for v in g.size),  # type: ignore[arg-type]
        box_center_m=tuple(float(v) for v in g.pos),  # type: ignore[arg-type]
        wheel_offsets_m=np.zeros((0, 3)),
        wheel_radius_m=0.0,
    )


@dataclass(frozen=True)
class HeightfieldGrid:
    """The sampled terrain: sample coordinates, elevations and the MuJoCo ``size``.

    Attributes:
        p_m: (ncol,) sample east coordinates (m).
        q_m: (nrow,) sample north coordinates (m).
        z_m: (nrow, ncol) elevations (m).
        z_min_m: lowest elevation = geom z position (m).
        size: MuJoCo hfield size (r_x, r_y, h, b) (m).
        center_m: geom position (x_0, y_0, z_0) (m).
    """

    p_m: FloatArray
    q_m: FloatArray
    z_m: FloatArray
    z_min_m: float
    size: tuple[float, float, float, float]
    center_m: tuple[float, float, float]

    @property
    def normalized(self) -> FloatArray:
        """Samples scaled to [0, 1] as MuJoCo stores them, row-major from the south edge."""
        h = self.size[2]
        return (self.z_m - self.z_min_m) / h


def heightfield_grid(scenario: Scenario) -> HeightfieldGrid:
    """Sample ``aavsim.world.elevation`` over the map plus a margin (see the module docstring):
    on the V every ≈ ``physics.heightfield_cell_m`` (a row in p repeated in q), on a grid terrain
    at the grid's own nodes, continued by the margin at the same spacing (the grid's edge values)."""
    grid = scenario.terrain.grid
    if grid is None:
        (p0, p1), (q0, q1) = scenario.terrain.p_range_m, scenario.terrain.q_range_m
        cell = scenario.physics.heightfield_cell_m
        p = _axis(p0, p1, cell)
        q = _axis(q0, q1, cell)
        z = np.broadcast_to(elevation(scenario.terrain, p), (len(q), len(p)))
    else:
        ny, nx = grid.shape
        extra = math.ceil(HFIELD_MARGIN_M / grid.cell_m - 1e-9)
        p = grid.p0_m + grid.cell_m * np.arange(-extra, nx + extra, dtype=float)
        q = grid.q0_m + grid.cell_m * np.arange(-extra, ny + extra, dtype=float)
        z = elevation(scenario.terrain, *np.meshgrid(p, q))
    return _heightfield(p, q, z, HFIELD_BASE_M)


def water_heightfield(scenario: Scenario) -> HeightfieldGrid | None:
    """The visual water surface of a grid terrain at d_ref = 0 (None on the V, whose surface is
    the plane z = d_ref): at the grid's nodes ``s₀ = z − t`` (t the flood threshold,
    :mod:`aavsim.terrain`), so that the surface ``s₀ + d_ref`` (the water mocap body at height
    d_ref) is above the ground exactly where the node is wet (d_ref > t), at the level
    ``d_ref + bed`` of the nearest channel station wherever the ground rises monotonically from the
    channel (t = e), and ``t − e`` below that level in a flooded hollow behind higher ground."""
    grid = scenario.terrain.grid
    if grid is None:
        return None
    t = np.minimum(grid.layers[grids.T], WATER_MAX_THRESHOLD_M)  # inf: never flooded
    return _heightfield(grid.p_nodes, grid.q_nodes, grid.z - t, WATER_BASE_M)


def _heightfield(p: FloatArray, q: FloatArray, z: FloatArray, base_m: float) -> HeightfieldGrid:
    """The :class:`HeightfieldGrid` of samples ``z`` (len(q), len(p)) at nodes ``p``, ``q``."""
    z_min, z_max = float(z.min()), float(z.max())
    h = max(z_max - z_min, 1e-3)
    size = (0.5 * (p[-1] - p[0]), 0.5 * (q[-1] - q[0]), h, base_m)
    center = (0.5 * (p[0] + p[-1]), 0.5 * (q[0] + q[-1]), z_min)
    return HeightfieldGrid(p, q, z, z_min, size, center)


def _axis(lo: float, hi: float, cell: float) -> FloatArray:
    """Samples every ≈ ``cell`` metres from ``lo`` to ``hi``, extended by the margin."""
    n = max(1, round((hi - lo) / cell))
    step = (hi - lo) / n
    extra = math.ceil(HFIELD_MARGIN_M / step - 1e-9)
    return lo + step * np.arange(-extra, n + extra + 1, dtype=float)


def _wheel_offsets(scenario: Scenario) -> FloatArray:
    """Wheel centres (4, 3) in the chassis frame for the scenario's wheelbase and track (m)."""
    half_l, half_w = 0.5 * scenario.vehicle.wheelbase_m, 0.5 * scenario.vehicle.track_m
    off = _aav_info().wheel_offsets_m.copy()
    off[:, 0] = np.sign(off[:, 0]) * half_l
    off[:, 1] = np.sign(off[:, 1]) * half_w
    return off


def _rotate_xy(off: FloatArray, heading: float) -> tuple[FloatArray, FloatArray]:
    """Chassis-frame offsets (K, ≥ 2) turned by ``heading`` into world x and y (m), written as
    elementwise products so the bits do not depend on the BLAS kernel of the machine."""
    c, s = math.cos(heading), math.sin(heading)
    return off[:, 0] * c - off[:, 1] * s, off[:, 0] * s + off[:, 1] * c


def _plane_slopes(dx: FloatArray, dy: FloatArray, z: FloatArray) -> tuple[float, float]:
    """Least-squares plane z ≈ z₀ + b_x·dx + b_y·dy through the points: with the centred sums
    S_uv = Σ (u − ū)(v − v̄), b_x = (S_yy S_xz − S_xy S_yz) / D and
    b_y = (S_xx S_yz − S_xy S_xz) / D, D = S_xx S_yy − S_xy² (in Python floats, not LAPACK,
    so the start pose is the same on every machine)."""
    xs, ys, zs = (list(map(float, a)) for a in (dx, dy, z))
    n = len(xs)
    mx, my, mz = sum(xs) / n, sum(ys) / n, sum(zs) / n
    u = [x - mx for x in xs]
    v = [y - my for y in ys]
    w = [t - mz for t in zs]
    sxx = sum(a * a for a in u)
    syy = sum(b * b for b in v)
    sxy = sum(a * b for a, b in zip(u, v, strict=True))
    sxz = sum(a * c for a, c in zip(u, w, strict=True))
    syz = sum(b * c for b, c in zip(v, w, strict=True))
    det = sxx * syy - sxy * sxy
    return (syy * sxz - sxy * syz) / det, (sxx * syz - sxy * sxz) / det


def _terrain_fit_pose(scenario: Scenario, p: float, q: float,
                      heading: float) -> tuple[FloatArray, FloatArray]:
    """Chassis position and quaternion resting the four wheels on the terrain (see docstring)."""
    info = _aav_info()
    off = _wheel_offsets(scenario)
    dx, dy = _rotate_xy(off, heading)
    z = elevation(scenario.terrain, p + dx, q + dy)
    bx, by = _plane_slopes(dx, dy, z)
    norm = math.sqrt(bx * bx + by * by + 1.0)
    n = (-bx / norm, -by / norm, 1.0 / norm)
    c, s = math.cos(heading), math.sin(heading)
    along = c * n[0] + s * n[1]  # fwd · n, fwd = (c, s, 0)
    x_ax = (c - along * n[0], s - along * n[1], -along * n[2])
    length = math.sqrt(x_ax[0] * x_ax[0] + x_ax[1] * x_ax[1] + x_ax[2] * x_ax[2])
    x_ax = (x_ax[0] / length, x_ax[1] / length, x_ax[2] / length)
    y_ax = (n[1] * x_ax[2] - n[2] * x_ax[1], n[2] * x_ax[0] - n[0] * x_ax[2], n[0] * x_ax[1] - n[1] * x_ax[0])
    rot = np.array([[x_ax[i], y_ax[i], n[i]] for i in range(3)])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    # Wheel centres relative to the chassis origin, world axes: rot · offset, row by row.
    centres = off[:, 0:1] * rot[:, 0] + off[:, 1:2] * rot[:, 1] + off[:, 2:3] * rot[:, 2]
    ground = elevation(scenario.terrain, centres[:, 0] + p, centres[:, 1] + q)
    need = ground + info.wheel_radius_m / n[2] - centres[:, 2]
    pos = np.array([p, q, float(need.max()) + START_CLEARANCE_M])
    return pos, quat


def _start_pose(scenario: Scenario, p: float, q: float, heading: float) -> tuple[FloatArray, FloatArray]:
    """A vehicle's start: resting on the terrain, or floating level at its draft m/(ρ A) where
    the river is deep enough to float it with every wheel clear of the bed (a vehicle released
    from the river bed would shoot up and bob; one floated level near the bank would start with
    its bank-side wheels inside the slope)."""
    pos, quat, _ = _start(scenario, p, q, heading)
    return pos, quat


def _start(scenario: Scenario, p: float, q: float, heading: float) -> tuple[FloatArray, FloatArray, bool]:
    """:func:`_start_pose` and whether the vehicle starts on its wheels."""
    pos, quat = _terrain_fit_pose(scenario, p, q, heading)
    z_float = _floating_height(scenario, p, q)
    if z_float <= pos[2]:
        return pos, quat, True
    level = np.array([math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)])
    floating = np.array([p, q, z_float])
    if not _wheels_clear(scenario, floating, heading):
        return pos, quat, True
    return floating, level, False


def _wheels_clear(scenario: Scenario, pos: FloatArray, heading: float) -> bool:
    """Whether every wheel of a level chassis at ``pos`` with ``heading`` is above the terrain
    (the wheel's lowest point against the elevation under its centre)."""
    off = _wheel_offsets(scenario)
    dx, dy = _rotate_xy(off, heading)
    bottom = pos[2] + off[:, 2] - _aav_info().wheel_radius_m
    return bool((bottom >= elevation(scenario.terrain, pos[0] + dx, pos[1] + dy)).all())


def _water_level(scenario: Scenario, p: float, q: float) -> float:
    """The water surface over (p, q) at the start (m): the plane d_ref on the V; on a grid terrain
    the ground plus the depth where wet (d_ref above the nearest channel station's bed), −inf
    where dry."""
    t, d_ref = scenario.terrain, scenario.river.depth_ref_m
    if t.grid is None:
        return d_ref
    depth = float(river_depth(t, p, q, d_ref))
    return float(elevation(t, p, q)) + depth if depth > 0.0 else -math.inf


def _floating_height(scenario: Scenario, p: float, q: float) -> float:
    """Chassis origin height of a vehicle floating level at its draft m/(ρ A) at (p, q) (m;
    −inf where there is no water)."""
    info = _aav_info()
    hx, hy, hz = info.box_half_extents_m
    draft = scenario.physics.vehicle_mass_kg / (scenario.physics.water_density_kgpm3 * 4.0 * hx * hy)
    return _water_level(scenario, p, q) - draft + hz - info.box_center_m[2]


def _starts_on_land(scenario: Scenario) -> list[bool]:
    """Per vehicle: whether it starts on its wheels (the terrain pose of :func:`_start_pose`)."""
    return [_start(scenario, v.p_m, v.q_m, v.heading_rad)[2] for v in scenario.vehicles]


def _settle_starts(model: mujoco.MjModel, scenario: Scenario, vehicles: tuple[VehicleHandles, ...],
                   victims: tuple[VictimHandles, ...], on_land: list[bool], planes: WheelPlanes | None = None) -> None:
    """Start the vehicles on land at static equilibrium on their tyres: placed touching the
    terrain with undeflected tyres, the first physics step would be a free fall (no contact
    yet, 1 g) followed by the landing. Once per build, a copy of the model is stepped for
    ``SETTLE_DURATION_S`` at ``SETTLE_TIMESTEP_S`` (gravity, tyre contacts, the wheels braked,
    victims parked out of the way, no water), and the settled chassis heights of the vehicles
    on land become their initial heights (``model.qpos0``), at the placed (p, q) and attitude:
    the height is moved back along the terrain to the placed (p, q) (the tyres' friction lets a
    braked vehicle creep about a millimetre down the bank while it settles; the terrain is
    planar under a vehicle, so this keeps the settled deflection, ≈ 0.7 mm), and the attitude
    stays the terrain fit's (the settled one differs by < 10⁻⁵ rad). On a grid terrain the
    ground under a vehicle may be twisted (the plane fit then leaves wheels a few centimetres up
    and the vehicle rocks onto three of them): the settling lasts ``SETTLE_DURATION_GRID_S`` and
    the settled pose is the start, a few centimetres from the placed (p, q) (meander: 2.9 and
    1.3 cm, the braked tyres creeping on a 17° bank meanwhile). The vehicles afloat keep their
    poses. With wheel planes (``planes``) those are placed before every settling step and, at
    the end, for the initial state."""
    if not any(on_land):
        return
    m = copy.copy(model)
    m.opt.timestep = SETTLE_TIMESTEP_S
    for v in vehicles:
        for j in v.wheel_joints:
            m.dof_frictionloss[m.jnt_dofadr[j]] = 1.0e5  # brakes on
    d = mujoco.MjData(m)
    for k, t in enumerate(victims):
        d.qpos[t.qpos_adr:t.qpos_adr + 3] = (0.0, 1.0e4 + 10.0 * k, 1.0e3)
    n = round((SETTLE_DURATION_S if scenario.terrain.grid is None else SETTLE_DURATION_GRID_S) / SETTLE_TIMESTEP_S)
    if planes is None:
        mujoco.mj_step(m, d, n)
    else:
        for _ in range(n):
            planes.place(d)
            mujoco.mj_step(m, d)
    for v, land in zip(vehicles, on_land, strict=True):
        if land:
            a = v.qpos_adr
            placed, settled = model.qpos0[a:a + 3].copy(), d.qpos[a:a + 3]
            if scenario.terrain.grid is not None:  # rocked onto three wheels of a twisted patch
                model.qpos0[a:a + 7] = d.qpos[a:a + 7]
                continue
            rise = elevation(scenario.terrain, np.array([placed[0], settled[0]]), np.array([placed[1], settled[1]]))
            model.qpos0[a:a + 2] = placed[:2]
            model.qpos0[a + 2] = settled[2] + float(rise[0] - rise[1])
    if planes is not None:
        _place_planes_at_qpos0(model, planes)


def _victim_pose(scenario: Scenario, p: float, q: float) -> tuple[FloatArray, FloatArray]:
    """Victim centre at its floating draft below the local surface, long axis along the river
    (+q on the V, the channel's tangent on a grid terrain), not below the terrain."""
    hx, hy, hz = _victim_info().box_half_extents_m
    rho = scenario.physics.water_density_kgpm3
    draft = min(scenario.physics.victim_mass_kg / (rho * 4.0 * hx * hy), 2.0 * hz)
    z_float = _water_level(scenario, p, q) - draft + hz
    grid = scenario.terrain.grid
    if grid is None:  # long axis along q: the box spans p ± hy
        ground = float(np.max(elevation(scenario.terrain, np.array([p - hy, p + hy]))))
        quat = np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
    else:  # the footprint's corners and centre
        tp, tq = (float(x) for x in grid.tangent(p, q))
        heading = math.atan2(tq, tp)
        dx, dy = _rotate_xy(np.array([[hx, hy], [hx, -hy], [-hx, hy], [-hx, -hy], [0.0, 0.0]]), heading)
        ground = float(np.max(elevation(scenario.terrain, p + dx, q + dy)))
        quat = np.array([math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)])
    z = max(z_float, ground + hz + VICTIM_CLEARANCE_M)
    return np.array([p, q, z]), quat


def _scale_masses(spec: mujoco.MjSpec, factor: float) -> None:
    """Scale every explicit body mass and inertia of ``spec`` by ``factor`` (same geometry)."""
    for body in spec.bodies:
        if body.explicitinertial:
            body.mass = body.mass * factor
            body.inertia = np.asarray(body.inertia) * factor
            body.fullinertia = np.asarray(body.fullinertia) * factor  # NaN (unset) stays NaN


def _steer_limit_rad(scenario: Scenario) -> float:
    """The steering joint range and actuator ctrlrange, ±max(δ_land, δ_water) (rad)."""
    v = scenario.vehicle
    return max(v.land.max_steer_rad, v.water.max_steer_rad)


def sensor_site_pos_m(scenario: Scenario) -> tuple[float, float, float]:
    """The sensor site in the chassis frame (m): above the chassis origin (the hull box's
    centre) by the scenario's ``sensor.mast_height_m``, at the shipped model's mast (x, y)."""
    x, y, _ = _aav_info().sensor_pos_m
    return x, y, scenario.sensor.mast_height_m


def _mast_visuals(scenario: Scenario) -> dict[str, tuple[tuple[float, float, float], tuple[float, ...]]]:
    """``{geom name: (pos, size)}`` of the mast and its beacon reaching the sensor site (the mast
    from the roof to the site; nothing to change when the site is not above the roof)."""
    x, y, top = sensor_site_pos_m(scenario)
    info = _aav_info()
    roof = info.box_center_m[2] + info.box_half_extents_m[2]
    if top <= roof:
        return {}
    radius = info.mast_radius_m
    return {"mast_visual": ((x, y, 0.5 * (roof + top)), (radius, 0.5 * (top - roof), 0.0)),
            "beacon_visual": ((x, y, top), (info.beacon_radius_m, 0.0, 0.0))}


def _place_mast(spec: mujoco.MjSpec, scenario: Scenario) -> None:
    """Move the sensor site to :func:`sensor_site_pos_m` and the mast's visuals up to it."""
    spec.site("sensor").pos = sensor_site_pos_m(scenario)
    for name, (pos, size) in _mast_visuals(scenario).items():
        geom = spec.geom(name)
        geom.pos, geom.size = pos, size


def _place_wheels(spec: mujoco.MjSpec, scenario: Scenario) -> None:
    """Move the knuckles and rear wheels to the scenario's wheelbase and track, and set the
    steering range (joint and actuator) to :func:`_steer_limit_rad`."""
    for name, o in zip(_WHEEL_HOLDERS, _wheel_offsets(scenario), strict=True):
        spec.body(name).pos = o
    delta = _steer_limit_rad(scenario)
    # On the elements, not the ``steer`` default class: MjSpec applies a class when it parses.
    for side in ("front_left_steer", "front_right_steer"):
        spec.joint(side).range = (-delta, delta)
        spec.actuator(side).ctrlrange = (-delta, delta)


def _free_child(text: str, body_name: str, factor: float) -> tuple[mujoco.MjSpec, mujoco.MjsBody]:
    """A shipped model ready to be attached (as a copy, once per instance): its masses scaled by
    ``factor``, and its body ``body_name`` without its own free joint, at the identity pose."""
    child = mujoco.MjSpec.from_string(text)
    if factor != 1.0:
        _scale_masses(child, factor)
    body = child.body(body_name)
    for joint in list(body.joints):
        if joint.type == mujoco.mjtJoint.mjJNT_FREE:
            child.delete(joint)
    body.pos = (0.0, 0.0, 0.0)
    body.quat = (1.0, 0.0, 0.0, 0.0)
    return child, body


def _attach_free(spec: mujoco.MjSpec, body: mujoco.MjsBody, prefix: str, pos: FloatArray,
                 quat: FloatArray) -> None:
    """Attach a copy of ``body`` under a new world body ``prefix`` at ``pos``/``quat`` that
    carries the free joint."""
    holder = spec.worldbody.add_body(name=prefix, pos=pos, quat=quat)
    holder.add_freejoint(name=prefix)
    holder.add_frame().attach_body(body, prefix, "")


def _compose(scenario: Scenario, grid: HeightfieldGrid, victims: bool = True,
             terrain_collision: str = "planes") -> mujoco.MjSpec:
    """The arena as a :class:`mujoco.MjSpec` (heightfield samples zero; :func:`_build` writes
    them into the compiled model)."""
    spec = mujoco.MjSpec()
    spec.copy_during_attach = True  # one parsed vehicle (victim) attached once per instance
    spec.modelname = f"aavsim_{scenario.name}"
    spec.compiler.autolimits = True
    spec.compiler.degree = False
    # Before the attachments: a child whose options differ from the root's is an attach conflict.
    spec.option.timestep = scenario.physics.timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = getattr(mujoco.mjtCone, f"mjCONE_{ARENA_CONE.upper()}")
    _add_visual_settings(spec, scenario, grid)
    _add_terrain_and_water(spec, scenario, grid, terrain_collision)
    _add_top_camera(spec, scenario)
    wheels, fenders = _add_vehicles(spec, scenario)
    _add_wheel_pairs(spec, wheels, terrain_collision, scenario.physics.tyre_ground_mu)
    _add_fender_pairs(spec, fenders, scenario)
    if victims:
        _add_victims(spec, scenario)
    return spec


def _view_extent_m(scenario: Scenario) -> float:
    """Half the map's diagonal: the model's ``statistic.extent`` (m)."""
    (p0, p1), (q0, q1) = scenario.terrain.p_range_m, scenario.terrain.q_range_m
    return 0.5 * math.hypot(p1 - p0, q1 - q0)


def _add_visual_settings(spec: mujoco.MjSpec, scenario: Scenario, grid: HeightfieldGrid) -> None:
    """Statistic, headlight, clipping planes, shadows, offscreen size, haze, sky, materials."""
    extent = _view_extent_m(scenario)
    spec.stat.center = grid.center_m
    spec.stat.extent = extent
    vis = spec.visual
    vis.headlight.ambient = HEADLIGHT["ambient"]
    vis.headlight.diffuse = HEADLIGHT["diffuse"]
    vis.headlight.specular = HEADLIGHT["specular"]
    vis.map.znear = 0.1 / extent
    vis.map.zfar = 4.0
    vis.quality.shadowsize = SHADOW_SIZE
    vis.global_.offwidth, vis.global_.offheight = OFFSCREEN_SIZE
    vis.rgba.haze = HAZE_RGBA
    tex, builtin = mujoco.mjtTexture, mujoco.mjtBuiltin
    spec.add_texture(name="sky", type=tex.mjTEXTURE_SKYBOX, builtin=builtin.mjBUILTIN_GRADIENT, **SKY_TEXTURE)
    spec.add_texture(name="terrain", type=tex.mjTEXTURE_2D, builtin=builtin.mjBUILTIN_CHECKER,
                     **TERRAIN_TEXTURE)
    terrain = spec.add_material(name="terrain", texrepeat=(1, 1), texuniform=True, reflectance=0.0)
    terrain.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "terrain"
    spec.add_material(name="water", rgba=WATER_RGBA, reflectance=0.2)
    for name, light in LIGHTS.items():
        spec.worldbody.add_light(name=name, type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, **light)


def _terrain_planes(scenario: Scenario) -> tuple[tuple[str, tuple[float, float, float]], ...]:
    """The valley's two planes, name and normal: z = slope_west·(−p) and z = slope_east·p (the
    V is the upper envelope of the two)."""
    t = scenario.terrain
    return (("terrain_west", (t.slope_west, 0.0, 1.0)), ("terrain_east", (-t.slope_east, 0.0, 1.0)))


def _terrain_collision_names(terrain_collision: str) -> tuple[str, ...]:
    """The geoms the vehicles' hulls and the victims collide with as terrain."""
    return ("terrain_west", "terrain_east") if terrain_collision == "planes" else ("terrain",)


def _add_terrain_and_water(spec: mujoco.MjSpec, scenario: Scenario, grid: HeightfieldGrid,
                           terrain_collision: str) -> None:
    """The terrain heightfield geom (group 0; it collides unless ``terrain_collision`` is
    ``"planes"``, then two invisible plane geoms in group 3 do) and the water-surface mocap body
    (visual only): a plane on the V, the :func:`water_heightfield` on a grid terrain."""
    nrow, ncol = grid.z_m.shape
    spec.add_hfield(name="terrain", nrow=nrow, ncol=ncol, size=grid.size, userdata=[0.0] * (nrow * ncol))
    wb = spec.worldbody
    planes = terrain_collision == "planes"
    friction = (scenario.physics.tyre_ground_mu, *TERRAIN_FRICTION_TORSION_ROLL)
    g = mujoco.mjtGeom
    wb.add_geom(name="terrain", type=g.mjGEOM_HFIELD, hfieldname="terrain", pos=grid.center_m,
                material="terrain", group=0, contype=0, conaffinity=0 if planes else 1, condim=3,
                friction=friction)
    if planes:
        for name, normal in _terrain_planes(scenario):
            plane = wb.add_geom(name=name, type=g.mjGEOM_PLANE, size=(0.0, 0.0, 1.0), group=3, contype=0,
                                conaffinity=1, condim=3, friction=friction, rgba=(0.0, 0.0, 0.0, 0.0))
            plane.alt.type = mujoco.mjtOrientation.mjORIENTATION_ZAXIS
            plane.alt.zaxis = normal
    elif terrain_collision == "wheel_planes":
        _add_wheel_planes(spec, scenario, friction)
    water = wb.add_body(name="water", mocap=True,
                        pos=(grid.center_m[0], grid.center_m[1], scenario.river.depth_ref_m))
    surface = water_heightfield(scenario)
    if surface is None:
        water.add_geom(name="water_surface", type=g.mjGEOM_PLANE, size=(grid.size[0], grid.size[1], 5.0),
                       material="water", group=1, contype=0, conaffinity=0)
        return
    nrow, ncol = surface.z_m.shape
    spec.add_hfield(name="water", nrow=nrow, ncol=ncol, size=surface.size, userdata=[0.0] * (nrow * ncol))
    water.add_geom(name="water_surface", type=g.mjGEOM_HFIELD, hfieldname="water",
                   pos=_water_offset(grid, surface), material="water", group=1, contype=0, conaffinity=0)


def _water_offset(grid: HeightfieldGrid, surface: HeightfieldGrid) -> tuple[float, float, float]:
    """The water heightfield geom's position in the water body (which sits at the terrain's
    centre, at height d_ref) (m)."""
    return (surface.center_m[0] - grid.center_m[0], surface.center_m[1] - grid.center_m[1], surface.center_m[2])


def _top_camera_pos_m(scenario: Scenario) -> tuple[float, float, float]:
    """Straight down, east to the right, north up; the map's width fills a 16:9 frame
    (fovy 45°), centred on the scenario's vehicles and victims (m)."""
    (p0, p1) = scenario.terrain.p_range_m
    starts_q = [v.q_m for v in scenario.vehicles] + [t.q_m for t in scenario.targets]
    half_w = 0.55 * (p1 - p0)
    tan_h = (16.0 / 9.0) * math.tan(math.radians(22.5))
    return 0.5 * (p0 + p1), 0.5 * (min(starts_q) + max(starts_q)), half_w / tan_h


def _add_top_camera(spec: mujoco.MjSpec, scenario: Scenario) -> None:
    """The ``top`` camera at :func:`_top_camera_pos_m`."""
    cam = spec.worldbody.add_camera(name="top", mode=mujoco.mjtCamLight.mjCAMLIGHT_FIXED, fovy=45.0,
                                    pos=_top_camera_pos_m(scenario))
    cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    cam.alt.xyaxes = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)


def fender_stiffness_npm() -> float:
    """Stiffness of the contact between two vehicles' fenders (N/m).

    One fender is the linear spring that absorbs the rated energy at the rated deflection,
    k_f = 2 E_r / δ_r² (= 133 kN/m; its reaction at δ_r, k_f δ_r = 40 kN, is below the rated
    64 kN because a pneumatic fender stiffens progressively); two vehicles meet fender to fender,
    two springs in series: k = k_f / 2."""
    return FENDER_RATED_ENERGY_J / FENDER_RATED_DEFLECTION_M**2


def fender_solref(vehicle_mass_kg: float) -> tuple[float, float]:
    """MuJoCo ``solref`` (time constant s, damping ratio) of the fender–fender contact.

    MuJoCo's contact is a spring per unit effective mass: with a constant impedance d the
    penetration obeys ẍ = −(2ζ/τ) ẋ − x/(τζ)² (``solref`` = (τ, ζ)). For the centred head-on
    impact of two vehicles of mass M the effective mass is M/2, so the fenders' stiffness k
    (:func:`fender_stiffness_npm`) is ω = √(2k/M) and τ = 1/(ζω) (≈ 1.1 s at M = 1500 kg, far
    above MuJoCo's lower clamp 2Δt for every allowed Δt ≤ 20 ms, so the contact is the same at
    every timestep). Afloat the surge added mass (≈ 9 %) and an off-centre impact change the
    effective mass, and with it the force, by the same ratio."""
    omega = math.sqrt(2.0 * fender_stiffness_npm() / vehicle_mass_kg)
    return 1.0 / (FENDER_DAMPING_RATIO * omega), FENDER_DAMPING_RATIO


def _add_fender_pairs(spec: mujoco.MjSpec, fenders: list[str], scenario: Scenario) -> None:
    """Every two vehicles touch through their fenders: an explicit contact pair of their
    ``fender`` capsules (the hull's plan outline, rounded: capsule–capsule distances are exact,
    where MuJoCo's box–box test with a margin misses some corner-to-side approaches until the
    boxes are within ≈ 0.1 m) with a margin of two fender diameters (the collars touch when the
    outlines are 2D apart; the penetration is the two collars' combined deflection) and
    :func:`fender_solref`; the chassis bodies' own contacts with each other (the rigid hull
    boxes) are excluded."""
    solref = fender_solref(scenario.physics.vehicle_mass_kg)
    for a, b in itertools.combinations(range(len(fenders)), 2):
        spec.add_exclude(bodyname1=f"aav_{a}/chassis", bodyname2=f"aav_{b}/chassis")
        spec.add_pair(geomname1=fenders[a], geomname2=fenders[b], condim=3, friction=FENDER_PAIR_FRICTION,
                      margin=2.0 * FENDER_DIAMETER_M, solref=solref, solimp=FENDER_SOLIMP)


def _add_vehicles(spec: mujoco.MjSpec, scenario: Scenario) -> tuple[list[str], list[str]]:
    """One ``aav_<i>/`` copy per vehicle: masses scaled, wheels placed, resting on the terrain.
    Returns the names of the wheels' collision geoms (their terrain contacts are explicit pairs)
    and of the fenders (their contacts with each other too)."""
    aav = _aav_info()
    child, chassis = _free_child(aav.text, "chassis", scenario.physics.vehicle_mass_kg / aav.total_mass_kg)
    _place_wheels(child, scenario)
    _place_mast(child, scenario)
    for name in (*(f"{w}_wheel" for w in _WHEELS), "fender"):
        geom = child.geom(name)
        geom.contype, geom.conaffinity = 0, 0  # the explicit pairs only
    wheels, fenders = [], []
    for i, v in enumerate(scenario.vehicles):
        prefix = f"aav_{i}/"
        wheels += [f"{prefix}{w}_wheel" for w in _WHEELS]
        fenders.append(f"{prefix}fender")
        _attach_free(spec, chassis, prefix, *_start_pose(scenario, v.p_m, v.q_m, v.heading_rad))
    return wheels, fenders


def _wheel_pair_friction(mu: float) -> tuple[float, float, float, float, float]:
    """A wheel–terrain pair's friction: sliding ``mu`` in both tangent directions, then
    :data:`TERRAIN_FRICTION_TORSION_ROLL` (torsional, rolling twice)."""
    torsion, rolling = TERRAIN_FRICTION_TORSION_ROLL
    return mu, mu, torsion, rolling, rolling


def _add_wheel_pairs(spec: mujoco.MjSpec, wheels: list[str], terrain_collision: str, mu: float) -> None:
    """Wheel–terrain contacts as explicit pairs with a softer friction reference
    (``WHEEL_SOLREF_FRICTION``): a tyre's lateral force builds up over its relaxation length
    instead of stopping a sideways slip within one step."""
    friction = _wheel_pair_friction(mu)
    for k, wheel in enumerate(wheels):
        for terrain in _wheel_terrain_names(terrain_collision, k):
            spec.add_pair(geomname1=wheel, geomname2=terrain, condim=3, friction=friction,
                          solref=WHEEL_SOLREF, solreffriction=WHEEL_SOLREF_FRICTION, solimp=WHEEL_SOLIMP)


def _wheel_terrain_names(terrain_collision: str, k: int) -> tuple[str, ...]:
    """The geoms wheel ``k`` (vehicle k // 4, wheel k % 4 of :data:`_WHEELS`) collides with."""
    if terrain_collision == "wheel_planes":
        return (WHEEL_PLANE_NAME.format(i=k // 4, w=_WHEELS[k % 4]),)
    return _terrain_collision_names(terrain_collision)


def _wheel_plane_names(scenario: Scenario) -> list[str]:
    """The wheel planes' names, vehicle by vehicle in the order of :data:`_WHEELS`."""
    return [WHEEL_PLANE_NAME.format(i=i, w=w) for i in range(scenario.n_vehicles) for w in _WHEELS]


def _add_wheel_planes(spec: mujoco.MjSpec, scenario: Scenario, friction: tuple[float, ...]) -> None:
    """One mocap body per wheel carrying its invisible ground plane (group 3; explicit pairs
    only), at the origin until :func:`_build` places it."""
    for name in _wheel_plane_names(scenario):
        body = spec.worldbody.add_body(name=name, mocap=True)
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_PLANE, size=(0.0, 0.0, 1.0), group=3, contype=0,
                      conaffinity=0, condim=3, friction=friction, rgba=(0.0, 0.0, 0.0, 0.0))


def _add_victims(spec: mujoco.MjSpec, scenario: Scenario) -> None:
    """One ``victim_<j>/`` copy per target, floating at its draft."""
    vic = _victim_info()
    _, body = _free_child(vic.text, "victim", scenario.physics.victim_mass_kg / vic.total_mass_kg)
    for j, t in enumerate(scenario.targets):
        _attach_free(spec, body, f"victim_{j}/", *_victim_pose(scenario, t.p_m, t.q_m))


def _free_joint_of(model: mujoco.MjModel, body_id: int) -> tuple[int, int]:
    """(qpos_adr, dof_adr) of the free joint carried by ``body_id`` or its frame parent."""
    b = body_id
    while b > 0:
        if model.body_jntnum[b] > 0:
            j = int(model.body_jntadr[b])
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                return int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
        b = int(model.body_parentid[b])
    raise AssertionError(f"body {body_id} has no free joint")  # pragma: no cover


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    i = int(mujoco.mj_name2id(model, kind, name))
    if i < 0:  # pragma: no cover - the shipped models define every name
        raise AssertionError(f"arena has no {kind.name} named {name!r}")
    return i


def _vehicle_handles(model: mujoco.MjModel, i: int) -> VehicleHandles:
    aav = _aav_info()
    o = mujoco.mjtObj
    ns = f"aav_{i}/"
    body = _id(model, o.mjOBJ_BODY, ns + "chassis")
    qadr, dadr = _free_joint_of(model, body)
    frame = int(model.body_parentid[body])
    bodies = [b for b in range(model.nbody) if b in (frame, body)
              or _is_descendant(model, b, frame)]
    geoms = tuple(g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in bodies)
    return VehicleHandles(
        body_id=body,
        qpos_adr=qadr,
        dof_adr=dadr,
        hull_half_extents_m=aav.box_half_extents_m,
        hull_center_m=aav.box_center_m,
        mass_kg=float(model.body_subtreemass[frame]),
        steer_actuators=(_id(model, o.mjOBJ_ACTUATOR, ns + "front_left_steer"),
                         _id(model, o.mjOBJ_ACTUATOR, ns + "front_right_steer")),
        drive_actuators=(_id(model, o.mjOBJ_ACTUATOR, ns + "front_left_drive"),
                         _id(model, o.mjOBJ_ACTUATOR, ns + "front_right_drive")),
        thrust_actuators=(_id(model, o.mjOBJ_ACTUATOR, ns + "front_left_jet"),
                          _id(model, o.mjOBJ_ACTUATOR, ns + "front_right_jet")),
        wheel_joints=tuple(_id(model, o.mjOBJ_JOINT, f"{ns}{w}_spin")  # type: ignore[arg-type]
                           for w in _WHEELS),
        steer_joints=(_id(model, o.mjOBJ_JOINT, ns + "front_left_steer"),
                      _id(model, o.mjOBJ_JOINT, ns + "front_right_steer")),
        wheel_radius_m=aav.wheel_radius_m,
        sensor_site=_id(model, o.mjOBJ_SITE, ns + "sensor"),
        chase_camera=_id(model, o.mjOBJ_CAMERA, ns + "chase"),
        jet_sites=(_id(model, o.mjOBJ_SITE, ns + "front_left_jet"),
                   _id(model, o.mjOBJ_SITE, ns + "front_right_jet")),
        wheel_geoms=tuple(_id(model, o.mjOBJ_GEOM, f"{ns}{w}_wheel")  # type: ignore[arg-type]
                          for w in _WHEELS),
        knuckle_bodies=(_id(model, o.mjOBJ_BODY, ns + "front_left_knuckle"),
                        _id(model, o.mjOBJ_BODY, ns + "front_right_knuckle")),
        wheel_bodies=tuple(_id(model, o.mjOBJ_BODY, f"{ns}{w}_wheel")  # type: ignore[arg-type]
                           for w in _WHEELS),
        geom_ids=geoms,
        fender_geom=_id(model, o.mjOBJ_GEOM, ns + "fender"),
    )


def _is_descendant(model: mujoco.MjModel, b: int, ancestor: int) -> bool:
    while b > 0:
        b = int(model.body_parentid[b])
        if b == ancestor:
            return True
    return False


def _victim_handles(model: mujoco.MjModel, j: int) -> VictimHandles:
    o = mujoco.mjtObj
    ns = f"victim_{j}/"
    body = _id(model, o.mjOBJ_BODY, ns + "victim")
    qadr, dadr = _free_joint_of(model, body)
    return VictimHandles(
        body_id=body,
        qpos_adr=qadr,
        dof_adr=dadr,
        half_extents_m=_victim_info().box_half_extents_m,
        mass_kg=float(model.body_subtreemass[int(model.body_parentid[body])]),
        marker_site=_id(model, o.mjOBJ_SITE, ns + "marker"),
    )


def build_arena(scenario: Scenario, *, victims: bool = True, terrain_collision: str | None = None) -> Arena:
    """Compose and compile the MuJoCo arena of ``scenario``.

    The compiled arena of the last few scenarios is cached (a campaign builds the same scenario
    once per episode); every call returns its own copy of the model, so callers may change it.

    Args:
        scenario: the scenario (terrain, river level, vehicle poses, victim positions,
            ``physics`` settings: timestep, masses, water density, heightfield cell).
        victims: build the victim bodies (``False``: an arena of vehicles only, ``victims``
            empty).
        terrain_collision: ``"planes"`` (the V-valley is exactly two planes: collide with them,
            exact and cheap) or ``"heightfield"`` (collide with the sampled heightfield, the
            form any non-planar terrain needs). The heightfield is drawn either way. None: the
            planes on the V, the heightfield on a grid terrain (:func:`terrain_collision_of`).

    Returns:
        The compiled :class:`Arena`; ``arena.initial_data()`` gives the initial state.

    Raises:
        ConfigError: ``terrain_collision="planes"`` on a grid terrain.
    """
    cached, _ = _entry(scenario, victims, terrain_collision)
    return dataclasses.replace(cached, model=copy.copy(cached.model))


def acquire_arena(scenario: Scenario, *, victims: bool = True, terrain_collision: str | None = None
                  ) -> tuple[Arena, mujoco.MjData]:
    """An arena and its data at the initial state, reusing a released pair when there is one.

    A worker running many episodes of a scenario builds the model once, copies it once, and
    afterwards each episode takes the pair the previous one released (:func:`release_arena`):
    the fields a world or an observer changes (``opt.timestep``, ``dof_armature``,
    ``dof_frictionloss``, ``vis.quality.offsamples``) are restored from the compiled original
    and ``mujoco.mj_resetData`` puts the data back at the initial state, as
    :meth:`Arena.initial_data` would, without allocating.

    Args:
        scenario, victims, terrain_collision: as for :func:`build_arena`.

    Returns:
        ``(arena, data)``: the arena (its own model) and its data, ``mj_forward`` already run.
    """
    cached, spares = _entry(scenario, victims, terrain_collision)
    if not spares:
        arena = dataclasses.replace(cached, model=copy.copy(cached.model))
        return arena, arena.initial_data()
    arena, data = spares.pop()
    m, src = arena.model, cached.model
    m.opt.timestep = src.opt.timestep
    m.dof_armature[:] = src.dof_armature
    m.dof_frictionloss[:] = src.dof_frictionloss
    m.vis.quality.offsamples = src.vis.quality.offsamples  # a fast video turns multisampling off
    mujoco.mj_resetData(m, data)
    mujoco.mj_forward(m, data)
    return arena, data


def release_arena(scenario: Scenario, arena: Arena, data: mujoco.MjData, *, victims: bool = True,
                  terrain_collision: str | None = None) -> None:
    """Give back a pair from :func:`acquire_arena` (its user no longer touches it) for the next
    episode of the same scenario; dropped when the scenario's compiled arena left the cache."""
    key = (*_arena_key(scenario), victims, terrain_collision_of(scenario, terrain_collision))
    entry = _CACHE.get(key)
    if entry is not None and len(entry[1]) < _SPARES:
        entry[1].append((arena, data))


def terrain_collision_of(scenario: Scenario, terrain_collision: str | None) -> str:
    """The terrain collision an arena of ``scenario`` uses: ``terrain_collision``, or when None
    ``"planes"`` on the V and ``"wheel_planes"`` on a grid terrain (the module docstring).

    Raises:
        ValueError: not one of :data:`TERRAIN_COLLISIONS`.
        ConfigError: ``"planes"`` on a grid terrain (the two planes are the V's), or
            ``"wheel_planes"`` on the V.
    """
    grid = scenario.terrain.grid is not None
    if terrain_collision is None:
        return "wheel_planes" if grid else "planes"
    if terrain_collision not in TERRAIN_COLLISIONS:
        raise ValueError(f"terrain_collision: expected one of {', '.join(TERRAIN_COLLISIONS)}")
    if grid and terrain_collision == "planes":
        raise ConfigError(scenario.source, "terrain_collision", PLANES_NEED_THE_V)
    if not grid and terrain_collision == "wheel_planes":
        raise ConfigError(scenario.source, "terrain_collision", WHEEL_PLANES_NEED_A_GRID)
    return terrain_collision


#: Why ``terrain_collision = "planes"`` is refused on a grid terrain ...
PLANES_NEED_THE_V = ("expected \"wheel_planes\" or \"heightfield\" on a grid terrain (the two planes exist only "
                     "for the paper's V-valley), got \"planes\"")
#: ... and ``"wheel_planes"`` on the V (its floor is a kink no single tangent plane follows).
WHEEL_PLANES_NEED_A_GRID = ("expected \"planes\" or \"heightfield\" on the paper's V-valley (wheel planes follow a "
                            "grid terrain), got \"wheel_planes\"")


def _entry(scenario: Scenario, victims: bool, terrain_collision: str | None
           ) -> tuple[Arena, list[tuple[Arena, mujoco.MjData]]]:
    terrain_collision = terrain_collision_of(scenario, terrain_collision)
    key = (*_arena_key(scenario), victims, terrain_collision)
    entry = _CACHE.pop(key, None)
    if entry is None:
        entry = (_build(scenario, victims, terrain_collision), [])
    _CACHE[key] = entry
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return entry


#: Compiled arenas of the last few scenarios, keyed by what the arena depends on, each with the
#: (arena, data) pairs released by finished episodes.
_CACHE: OrderedDict[tuple[object, ...], tuple[Arena, list[tuple[Arena, mujoco.MjData]]]] = OrderedDict()
_CACHE_SIZE = 4
#: Most released pairs kept per scenario (worlds alive at once in one process, e.g. a vector env).
_SPARES = 4


def _arena_key(s: Scenario) -> tuple[object, ...]:
    """Everything :func:`build_arena` reads from a scenario (a sweep over river speed or the
    planner's model reuses the arena)."""
    return (s.name, s.terrain, s.river.depth_ref_m, s.physics, s.vehicle, s.vehicles, s.targets,
            s.sensor.mast_height_m)


def _build(scenario: Scenario, victims: bool = True, terrain_collision: str = "planes") -> Arena:
    grid = heightfield_grid(scenario)
    model = _compose(scenario, grid, victims, terrain_collision).compile()
    hid = _id(model, mujoco.mjtObj.mjOBJ_HFIELD, "terrain")
    _write_hfield(model, hid, grid)
    water = water_heightfield(scenario)
    water_hid = -1 if water is None else _id(model, mujoco.mjtObj.mjOBJ_HFIELD, "water")
    if water is not None:
        _write_hfield(model, water_hid, water)
    vehicles = tuple(_vehicle_handles(model, i) for i in range(scenario.n_vehicles))
    victim_handles = tuple(_victim_handles(model, j) for j in range(scenario.n_targets if victims else 0))
    planes = _wheel_planes(model, scenario, vehicles) if terrain_collision == "wheel_planes" else None
    _settle_starts(model, scenario, vehicles, victim_handles, _starts_on_land(scenario), planes)
    names = list(_terrain_collision_names(terrain_collision))
    names += _wheel_plane_names(scenario) if planes is not None else []
    return Arena(
        model=model,
        vehicles=vehicles,
        victims=victim_handles,
        water_mocap=int(model.body_mocapid[_id(model, mujoco.mjtObj.mjOBJ_BODY, "water")]),
        terrain_geom=_id(model, mujoco.mjtObj.mjOBJ_GEOM, "terrain"),
        terrain_collision_geoms=tuple(_id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names),
        top_camera=_id(model, mujoco.mjtObj.mjOBJ_CAMERA, "top"),
        hfield_id=hid,
        water_hfield_id=water_hid,
        wheel_planes=planes,
    )


def _wheel_planes(model: mujoco.MjModel, scenario: Scenario, vehicles: tuple[VehicleHandles, ...]) -> WheelPlanes:
    """The :class:`WheelPlanes` of a compiled arena (a grid terrain's), placed for ``qpos0``."""
    grid = scenario.terrain.grid
    assert grid is not None  # terrain_collision_of refuses wheel planes on the V
    names = _wheel_plane_names(scenario)
    mocap = [int(model.body_mocapid[_id(model, mujoco.mjtObj.mjOBJ_BODY, n)]) for n in names]
    rows = np.array([[v.qpos_adr, *mocap[4 * i:4 * i + 4]] for i, v in enumerate(vehicles)], dtype=np.int64)
    planes = WheelPlanes(rows.reshape(-1, 5), np.ascontiguousarray(_wheel_offsets(scenario)),
                         _aav_info().wheel_radius_m, np.ascontiguousarray(grid.z), grid.geometry)
    _place_planes_at_qpos0(model, planes)
    return planes


def _place_planes_at_qpos0(model: mujoco.MjModel, planes: WheelPlanes) -> None:
    """The wheel planes' mocap bodies at their places for ``model.qpos0`` (where
    ``mj_resetData`` puts them)."""
    pos, quat = np.zeros((model.nmocap, 3)), np.zeros((model.nmocap, 4))
    _kernels.wheel_planes(model.qpos0, pos, quat, planes.rows, planes.offsets_m, planes.radius_m, planes.z_m,
                          planes.geometry)
    bodies = np.flatnonzero(np.asarray(model.body_mocapid) >= 0)
    for b in bodies:
        k = int(model.body_mocapid[b])
        if k in planes.rows[:, 1:]:
            model.body_pos[b], model.body_quat[b] = pos[k], quat[k]


def _write_hfield(model: mujoco.MjModel, hid: int, grid: HeightfieldGrid) -> None:
    """Write ``grid``'s samples into heightfield ``hid`` of the compiled ``model``."""
    adr = int(model.hfield_adr[hid])
    model.hfield_data[adr:adr + grid.z_m.size] = grid.normalized.ravel()

"""Water forces on floating box hulls: buoyancy, drag relative to the river, rotational damping.

MuJoCo has no buoyancy, no partial submersion and one global medium velocity only, so the river
is ours. Every floating body (vehicle chassis, victim) carries one box hull (half extents
``h``, centre ``c`` in the body frame). Before a physics step :meth:`WaterForces.apply` writes,
for all bodies in one call, a world-frame force and a torque about the body's centre of mass into
``data.xfrc_applied``.

**Implementation (speed).** One compiled pass over all bodies per update
(:mod:`aavsim.physics._kernels`, numba): the stations' river depths and the C library's ``log``
of them (as :func:`aavsim.world.surface_speed` takes it through :mod:`aavsim.fmath`; numpy's own
differs in the last bit on AVX-512 machines), the eq (1) speeds, then every body's wrench
written straight into ``data.xfrc_applied``: ≈ 7 µs per update for Scenario III's six bodies.
The same formulas body by body in plain Python floats (:meth:`WaterForces.compute_scalar`,
≈ 45–60 µs) are kept as the reference the kernel is tested bit-identical against
(``WaterForces.compiled = False`` selects them); :func:`submerged_box` keeps the vectorised closed form (tested equal).

**Grid terrains.** On the paper's V the water is the plane z = d_ref and the current (0, −w).
On a grid terrain (``terrain.grid``, :mod:`aavsim.terrain`) the surface is not one plane: at a
point it is the ground plus the depth, ``d_ref + bed`` of the nearest channel station where the
water reaches, and there is no water where it does not. Each hull floats in the local plane of
the surface at its centre (where that is wet; else, for a hull with several current stations,
the highest surface over its wet stations: a hull leaving the river; else it feels no water,
:data:`NO_WATER_M`), and the current at each station runs along the channel's unit tangent there
at eq (1)'s speed (:func:`aavsim.world.current_velocity`); the water column the rising surface
lifts stands on the ground under the hull centre (:func:`aavsim.physics._kernels.hull_depths_grid`,
compiled; ``compute_scalar`` the same through :mod:`aavsim.world`, bit for bit). The V keeps its
own path, operation for operation (its results are unchanged).

**Submerged volume (exact, closed form).** In box coordinates shifted to ``y ∈ [0, 2h]`` and
axes flipped so that the water-plane normal ``n`` (world +z expressed in the box frame) has
``n_i ≥ 0``, the submerged part is ``{y ∈ box : n·y ≤ c}``. By inclusion–exclusion over the 8
vertices ``v`` (sign ``(−1)^{#upper coordinates}``) it is a signed sum of corner simplices
``{y ≥ v, n·y ≤ c}`` with ``t_v = max(0, c − n·v)``::

    V_sub = Σ_v s_v t_v³ / (6 n1 n2 n3)
    M_sub = Σ_v s_v t_v³ / (6 n1 n2 n3) · (v + t_v / (4 n))      (first moment; centroid M/V)

This is exact for any tilt (the same volume gz-sim's Buoyancy system integrates per shape), not
a sub-volume grid. A normal component below ``1e-4`` is raised to ``1e-4`` (the formula divides
by n1 n2 n3) with the plane pivoted about the box centre: the volume changes only at second
order and the centroid moves by at most ``1e-4 · I_wp / V`` (≈ 0.5 mm sideways for the AAV hull
at its draft, a ~6 N·m parasitic moment against a ~11 kN·m/rad roll stiffness). Against a
midpoint grid the closed form agrees to the grid's own resolution (``tests/test_water.py``,
``benchmarks/physics.py validate``). Fully submerged / dry boxes take the exact box volume /
zero without the sum (no cancellation at depth).

**Held forces.** The MuJoCo fidelity computes these forces every few physics steps and holds
them (zero-order hold). A hold delays the buoyancy "spring" by half an interval, which acts as
negative damping; :meth:`WaterForces.compute` therefore evaluates the submerged volume at the
hull's height and tilt extrapolated ``lead_s`` (half the hold) ahead. Measured (benchmarks):
heave decay ratio per cycle 0.29 with no hold, 0.67 with an uncompensated 48 ms hold, 0.26 with
a compensated one; the draft and period stay within 1.5 %.

**Forces** (ρ water density, g gravity, ``f = V_sub / V_box`` submersion fraction)::

    buoyancy   F_b = ρ g V_sub (1 − ΔV_lost / V_box) ẑ        at the submerged centroid
    drag       F_i = −(f/K) Σ_k (b_i u_ik + ½ ρ C_d,i A_i |u_ik| u_ik)   per hull axis i,
               u_k = R^T (v_hull − w(p_k, q_k) − u_turb),  w = (0, −w(p,q), 0) the true river
               surface current (eq (1), :func:`aavsim.world.surface_speed`; along the channel on a
               grid terrain) at K stations
               p_k along the hull's length (``current_points``, centres of K equal segments),
               each force at the submerged centroid shifted to its station: a shear in the
               current gives a yaw moment; bodies shorter than 2 m use the centre only
    rotation   τ_i = −f (k_i ω_i + κ_i |ω_i| ω_i)           per hull axis, ω in the hull frame
    flow accel F = (ρ V_sub + a_h) a_turb                     the Froude–Krylov and added-mass
               force of the victims' turbulent water velocity u_turb (``water_velocity_mps``)
               changing at a_turb (``water_accel_mps2``); a_h the mean of surge and sway added mass
    added mass (surge, sway, heave, yaw) at the floating draft × min(1, V_sub / V_float):
               :func:`added_mass`, applied by the MuJoCo world as ``dof_armature``

``A_i`` is the hull's full cross-section normal to axis ``i``; ``b_i = β_i A_i`` with linear
coefficients β_i (N·s/m³). The rotational coefficients integrate the same drag laws over the four
faces that sweep water when the box turns about axis ``i`` (a face of height ``H`` along ``i``
and span ``ℓ``: ``κ = ρ C_d H ℓ⁴ / 64``, ``k = β H ℓ³ / 12``).

Torques are taken about the body's centre of mass (``data.xipos``), as MuJoCo applies
``xfrc_applied`` there: ``τ = (P − x_com) × F``.

Only the hull box floats and feels drag: the wheels (four 0.4 m spheres) add no buoyancy or drag
(flooded wheel wells); the draft is that of the hull carrying the whole vehicle mass.

**Sinking victims.** A victim the sensing model says is sinking loses ``sink_volume_loss_m3``
of buoyant volume (``buoyancy_loss_m3``) for the period: it goes under, and floats back up
when the volume is restored.

Coefficients and sources (:class:`WaterParams`):

- ρ = 1000 kg/m³ (fresh water) by default; the MuJoCo world passes the scenario's
  ``physics.water_density_kgpm3``. g = 9.81 m/s².
- Vehicle hull ``C_d = (0.9, 1.0, 1.2)`` (fwd, side, vertical): Hoerner, *Fluid-Dynamic Drag*
  (1965), ch. 3 — blunt flat-faced bodies 0.8–1.0, flat plate normal to the flow 1.17.
- Victim ``C_d = 1.0`` all axes: a person-sized bluff body; order-one drag coefficients for
  bluff shapes normal to the flow (Hoerner, ch. 3).
- Linear coefficients β (N·s/m³ of cross-section): skin friction and wave-radiation damping
  lumped as a linear term (Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*,
  2011: linear damping dominates at low speed, quadratic at high speed; potential (radiation)
  damping is large in heave, roll and pitch of a barge-like hull). Vehicle β = (150, 150, 1750):
  the vertical value gives the 1500 kg, 6.48 m² hull with its 3467 kg heave added mass a heave
  damping ratio ζ = f β A_w / (2√(ρ g A_w (m + a₃₃))) ≈ 0.074 at its 0.23 m draft.
  Victim β = 150 on all axes (ζ ≈ 0.08 in heave; a near-neutral body would otherwise take tens of
  seconds to resurface).
- ``sink_volume_loss_m3`` = 0.004 m³: a breath let out (vital capacity ≈ 4–5 l); the 75 kg,
  0.0765 m³ victim then weighs 2.5 kg net fully under and sinks at ≈ 0.2 m/s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import RiverConfig, TerrainConfig
from aavsim.physics import _kernels

FloatArray = NDArray[np.float64]

#: Smallest normal component used by the closed-form volume (see the module docstring).
_N_EPS = 1e-4
#: Box vertices in {0,1}³ and their inclusion–exclusion signs.
_VERTS = np.array([[(i >> 0) & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=float)
_SIGNS = np.where(_VERTS.sum(axis=1) % 2 == 0, 1.0, -1.0)


@dataclass(frozen=True)
class WaterParams:
    """Water constants and drag coefficients (sources in the module docstring).

    Attributes:
        density_kgpm3: water density ρ (the MuJoCo world uses the scenario's
            ``physics.water_density_kgpm3``).
        gravity_mps2: g (positive).
        vehicle_cd: quadratic drag coefficients of a vehicle hull along (x fwd, y left, z up).
        victim_cd: the same for a victim.
        vehicle_linear_nspm3: β per hull axis, linear drag per unit cross-section area.
        victim_linear_nspm3: the same for a victim.
        sink_volume_loss_m3: buoyant volume a sinking victim loses (a breath let out), so it
            goes under for the sink period and floats back up afterwards.
        current_points: points along each hull's length where the current is sampled (the
            drag is split between them, so a shear in the current turns the hull).
    """

    density_kgpm3: float = 1000.0
    gravity_mps2: float = 9.81
    vehicle_cd: tuple[float, float, float] = (0.9, 1.0, 1.2)
    victim_cd: tuple[float, float, float] = (1.0, 1.0, 1.0)
    vehicle_linear_nspm3: tuple[float, float, float] = (150.0, 150.0, 1750.0)
    victim_linear_nspm3: tuple[float, float, float] = (150.0, 150.0, 150.0)
    sink_volume_loss_m3: float = 0.004
    current_points: int = 3


@dataclass(frozen=True)
class FloatingBody:
    """One free body with a box hull.

    Attributes:
        body_id: MuJoCo body id.
        dof_adr: address of its free joint in ``qvel`` (linear world velocity, then angular
            velocity in the body frame).
        half_extents_m: box half sizes (x, y, z) in the body frame.
        center_m: box centre in the body frame (from the body origin).
        cd: quadratic drag coefficients along the hull axes.
        linear_nspm3: linear drag coefficients β per unit cross-section area along the axes.
        mass_kg: the body's total mass (its floating draft sets the added mass).
    """

    body_id: int
    dof_adr: int
    half_extents_m: tuple[float, float, float]
    center_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cd: tuple[float, float, float] = (1.0, 1.0, 1.0)
    linear_nspm3: tuple[float, float, float] = (150.0, 150.0, 150.0)
    mass_kg: float = 0.0


def _plate_factor(aspect: float) -> float:
    """K of a rectangular flat plate's added mass ``K ρ π a b² / 4`` (a ≥ b the sides), from
    Blevins, *Formulas for Natural Frequency and Mode Shape* (1979), table 14-2 (a/b = 1: 0.579,
    1.5: 0.704, 2: 0.757, 3: 0.840, ∞: 1), interpolated linearly in b/a."""
    x = min(1.0, 1.0 / max(aspect, 1.0))  # b/a in (0, 1]
    xs, ks = (0.0, 1.0 / 3.0, 0.5, 2.0 / 3.0, 1.0), (1.0, 0.840, 0.757, 0.704, 0.579)
    return float(np.interp(x, xs, ks))


def _plate_added_mass(a: float, b: float, rho: float) -> float:
    """Added mass (kg) of a flat a × b plate moving normal to itself in unbounded water."""
    a, b = max(a, b), min(a, b)
    return _plate_factor(a / b) * rho * math.pi * a * b * b / 4.0


def added_mass(half_m: tuple[float, float, float], draft_m: float, rho: float
               ) -> tuple[float, float, float, float]:
    """Added mass of a box hull floating at ``draft_m``: (surge kg, sway kg, heave kg, yaw kg·m²).

    Each translation is that of the flat plate the wetted hull presents, doubled in the free
    surface (the image of the draft T: a plate of depth 2T) and halved back for the real half
    (the rigid-lid, high-frequency limit): surge ½·m_plate(2h_y × 2T), sway ½·m_plate(2h_x × 2T),
    heave ½·m_plate(2h_x × 2h_y); yaw by strip theory from the sway value, m_sway·L²/12. The
    maths of the plates: :func:`_plate_added_mass`.
    """
    length, beam = 2.0 * half_m[0], 2.0 * half_m[1]
    t = min(max(draft_m, 1e-6), 2.0 * half_m[2])
    surge = 0.5 * _plate_added_mass(beam, 2.0 * t, rho)
    sway = 0.5 * _plate_added_mass(length, 2.0 * t, rho)
    heave = 0.5 * _plate_added_mass(length, beam, rho)
    return surge, sway, heave, sway * length * length / 12.0


#: Hulls at least this long (m) sample the current at several stations along their length.
MULTI_STATION_LENGTH_M = 2.0
#: A zero wrench (dry or disabled body).
_ZERO6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
#: Rows 0–2: the vertices' coordinates (in units of 2h); row 3: ones (sums over vertices).
_VERT_SUM = np.vstack([_VERTS.T, np.ones(8)])


def submerged_box(half: FloatArray, n_local: FloatArray, c_depth: FloatArray
                  ) -> tuple[FloatArray, FloatArray]:
    """Exact submerged volume and centroid of boxes cut by a horizontal water plane.

    Args:
        half: (B, 3) half extents (m).
        n_local: (B, 3) world +z expressed in each box frame (unit vectors).
        c_depth: (B,) water level minus box-centre height (m): > 0 means the centre is wet.

    Returns:
        ``(volume_m3 (B,), centroid_m (B, 3))``, the centroid in the box frame from its centre
        (the box centre where the volume is 0).
    """
    s = np.copysign(1.0, n_local)
    na = np.maximum(np.abs(n_local), _N_EPS)
    # Plane in shifted coordinates y = s·x + h ∈ [0, 2h], pivoted about the box centre.
    nh2 = 2.0 * na * half
    reach = nh2[:, 0] + nh2[:, 1] + nh2[:, 2]  # n·(2h): the top vertex
    c = c_depth + 0.5 * reach
    t = c - _VERTS @ nh2.T  # (8, B)
    np.maximum(t, 0.0, out=t)
    vol_v = (_SIGNS[:, None] / (6.0 * na[:, 0] * na[:, 1] * na[:, 2])) * (t * t * t)
    sums = _VERT_SUM @ vol_v  # (4, B): Σ v·vol (units of 2h), Σ vol
    tsum = _VERT_SUM[3] @ (vol_v * t)
    vol = sums[3]
    mom = sums[:3].T * (2.0 * half) + tsum[:, None] / (4.0 * na)
    box = 8.0 * half[:, 0] * half[:, 1] * half[:, 2]
    full = c >= reach
    ok = (vol > 1e-9 * box) & ~full
    vol = np.minimum(vol, box) * ok + box * full
    y = np.where(ok[:, None], mom / (vol + ~ok)[:, None], half)
    return vol, s * (y - half)


#: :func:`submerged_box` for one box in plain Python floats (the scalar reference path): the
#: compiled kernel's own Python source (``py_func``), so the formula is written once. Returns
#: ``(volume, centroid x, y, z)`` in the box frame.
_submerged_one = _kernels.submerged_one.py_func
#: The drag over the current stations and the rotational damping, world force and torque about
#: the CoM into ``out[:6]``: the compiled kernel's own Python source, as above.
_drag_one: Callable[..., None] = _kernels._drag.py_func  # plain sequences in, floats out
#: ... the hull centre off the body origin (r_c = R c, v += (R ω) × r_c) and the height and tilt
#: extrapolated ``lead_s`` ahead (d/dt (R^T e_z) = −ω_local × (R^T e_z)), likewise.
_hull_centre: Callable[..., tuple[float, ...]] = _kernels._hull_centre.py_func
_ahead: Callable[..., tuple[float, float, float, float]] = _kernels._ahead.py_func
#: The water level of a body no water reaches (m), as the kernels use it.
NO_WATER_M = _kernels.NO_WATER_M
#: The tangent argument of the drag on the V (unused there: its current runs toward −q).
_NO_TANGENT = np.zeros((1, 2))
#: The grid layers and geometry :meth:`WaterForces.kernel_args` passes on the V (unused there).
_NO_LAYERS, _NO_GEOMETRY = np.zeros((5, 2, 2)), np.zeros(3)


class WaterForces:
    """Buoyancy, drag, rotational damping and added mass for a fixed set of floating bodies.

    Args:
        bodies: the floating bodies (vehicles first, then victims, in any order).
        terrain: true terrain (for the current's depth).
        river: true river constants.
        params: water constants.

    Attributes (per body, settable between updates):
        enabled: a disabled body gets no water force.
        buoyancy_loss_m3: buoyant volume lost (a sinking victim); see :meth:`set_buoyancy_loss`.
        water_velocity_mps: (B, 2) water velocity added to the river current at the body (the
            victims' turbulent perturbation), m/s.
        water_accel_mps2: (B, 2) its rate of change: the body feels the Froude–Krylov and
            added-mass force ``(ρ V_sub + m_a) · a`` of an accelerating flow.
        level_rate_mps: vertical velocity of the water surface (m/s, up positive). The water
            column over the bed rises with it, ``w_z(z) = (dη/dt) · (z − z_bed) / (η − z_bed)``
            (continuity of a column rising uniformly; at the surface the water moves with the
            surface), and the drag acts on the body's velocity relative to that water.
        level_accel_mps2: its rate of change (m/s²): the body feels the vertical Froude–Krylov
            and added-mass force ``(ρ V_sub + m_a33) · a_z(z)``, so a neutral body rises with
            the water.
        fraction: last submersion fraction V_sub / V_box.
        added_scale: last added-mass scale min(1, V_sub / V_float) (V_float = m/ρ, the volume
            at the floating draft).
        added_mass: (B, 4) added mass at the floating draft (surge, sway, heave kg; yaw kg·m²).
        compiled: compute with the compiled kernel (default) or, when false, with the scalar
            Python reference :meth:`compute_scalar` (bit-identical results; the benchmark's
            "before").
    """

    compiled: bool = True

    def __init__(self, bodies: Sequence[FloatingBody], terrain: TerrainConfig, river: RiverConfig,
                 params: WaterParams | None = None) -> None:
        self.params = params or WaterParams()
        self.terrain = terrain
        self.river = river
        p = self.params
        n = len(bodies)
        self.body_ids = np.array([b.body_id for b in bodies], dtype=np.int64)
        dof = np.array([b.dof_adr for b in bodies], dtype=np.int64)
        self.half = np.array([b.half_extents_m for b in bodies], dtype=float).reshape(-1, 3)
        self.center = np.array([b.center_m for b in bodies], dtype=float).reshape(-1, 3)
        self.box_volume_m3 = 8.0 * np.prod(self.half, axis=1)
        self._init_drag(np.array([b.cd for b in bodies], dtype=float).reshape(-1, 3),
                        np.array([b.linear_nspm3 for b in bodies], dtype=float).reshape(-1, 3))
        rho = p.density_kgpm3
        mass = np.array([b.mass_kg for b in bodies], dtype=float)
        self.float_volume_m3 = np.minimum(mass / rho, self.box_volume_m3)
        drafts = self.float_volume_m3 / np.maximum(4.0 * self.half[:, 0] * self.half[:, 1], 1e-12)
        self.added_mass = np.array([added_mass(tuple(h), t, rho) for h, t in zip(self.half, drafts, strict=True)]
                                   ).reshape(-1, 4)
        self.enabled = np.ones(n, dtype=bool)
        self.buoyancy_loss_m3 = np.zeros(n)
        self.water_velocity_mps = np.zeros((n, 2))
        self.water_accel_mps2 = np.zeros((n, 2))
        self.level_rate_mps = 0.0
        self.level_accel_mps2 = 0.0
        self.fraction = np.zeros(n)
        self.added_scale = np.zeros(n)
        self._rhog = rho * p.gravity_mps2
        self._dof6 = dof[:, None] + np.arange(6)[None, :]
        k = max(1, int(p.current_points))
        #: Current sample offsets along the hull x axis, as fractions of the half length.
        self._stations = ((2.0 * np.arange(k) + 1.0 - k) / k).tolist()
        self._centre_station = k // 2  # offset 0 for odd K
        self._station_m = np.asarray(self._stations)[None, :] * self.half[:, :1]
        self._off_centre = bool(np.any(self.center))
        #: Bodies longer than ``MULTI_STATION_LENGTH_M`` sample the current at every station;
        #: shorter ones (victims) at the centre only (their shear moment is negligible).
        self._multi = (2.0 * self.half[:, 0] > MULTI_STATION_LENGTH_M).tolist()
        self.centre_speed_mps = np.zeros(n)
        self._zeros_l = [0.0] * n
        fk_mass = 0.5 * (self.added_mass[:, 0] + self.added_mass[:, 1])
        # Per-body constants as Python floats for the scalar hot path (see :meth:`compute`).
        self._consts = [tuple(float(x) for x in row) for row in np.column_stack(
            [self.half, self.center, 1.0 / self.box_volume_m3, self.lin, self.quad, self.rot_lin,
             self.rot_quad, 1.0 / np.maximum(self.float_volume_m3, 1e-12), fk_mass,
             self.added_mass[:, 2]]).reshape(n, 22)]
        # The same constants as arrays for the compiled kernel.
        self._consts_a = np.ascontiguousarray(np.array(self._consts, dtype=float).reshape(n, 22))
        self._dof0 = np.ascontiguousarray(dof)
        self._multi_a = np.array(self._multi, dtype=bool)
        self._stations_a = np.array(self._stations, dtype=float)
        self._init_buffers(n, k)

    def _init_buffers(self, n: int, k: int) -> None:
        """The per-update arrays of ``n`` bodies with ``k`` current stations each."""
        self._depth_buf, self._log_buf, self._speed_buf = np.zeros((n, k)), np.zeros((n, k)), np.zeros((n, k))
        self._grid = self.terrain.grid
        #: Per body, the water level its hull floats in (m; :data:`NO_WATER_M` where no water
        #: reaches it), the terrain under its hull centre on a grid terrain (m), and the current
        #: at its hull centre (B, 2) (m/s), from the last update.
        self.body_level_m = np.zeros(n)
        self.ground_m = np.zeros(n)
        self.centre_current_mps = np.zeros((n, 2))
        #: The channel's unit tangent at each current station (B, K, 2): the current's direction
        #: on a grid terrain ((0, K, 2) on the V, whose current runs toward −q).
        self._tan_buf = np.zeros((n if self._grid is not None else 0, k, 2))

    def _init_drag(self, cd: FloatArray, beta: FloatArray) -> None:
        """Linear and quadratic drag per hull axis and their rotational integrals."""
        rho = self.params.density_kgpm3
        size = 2.0 * self.half
        area = np.stack([size[:, 1] * size[:, 2], size[:, 0] * size[:, 2], size[:, 0] * size[:, 1]],
                        axis=1)  # cross-section normal to x, y, z
        self.lin = beta * area
        self.quad = 0.5 * rho * cd * area
        self.rot_quad = np.zeros_like(size)
        self.rot_lin = np.zeros_like(size)
        for i in range(3):  # turning about axis i: faces normal to j sweep water along span k
            for j in range(3):
                if j == i:
                    continue
                k = 3 - i - j
                height, span = size[:, i], size[:, k]
                self.rot_quad[:, i] += rho * cd[:, j] * height * span**4 / 64.0
                self.rot_lin[:, i] += beta[:, j] * height * span**3 / 12.0

    def set_buoyancy_loss(self, loss_m3: FloatArray) -> None:
        """Set each body's lost buoyant volume (m³; 0 = intact)."""
        self.buoyancy_loss_m3[:] = loss_m3

    def compute(self, xpos: FloatArray, xmat: FloatArray, xipos: FloatArray, qvel: FloatArray,
                depth_ref_m: float, lead_s: float = 0.0) -> FloatArray:
        """The (B, 6) world force and torque about each body's CoM.

        Args:
            xpos: (nbody, 3) body origins (``data.xpos``).
            xmat: (nbody, 9) body orientations (``data.xmat``).
            xipos: (nbody, 3) body centres of mass (``data.xipos``).
            qvel: (nv,) generalised velocities (``data.qvel``).
            depth_ref_m: the true river level d_ref (the water plane is z = d_ref on the V; on a
                grid terrain each hull's local surface, see the module docstring).
            lead_s: evaluate the submerged volume with each hull moved and tilted ahead by its
                linear and angular velocity over this time (half the hold interval when the forces
                are held over several steps: it cancels the half-interval lag of the zero-order
                hold, which would otherwise eat the heave, roll and pitch damping).
        """
        if not self.compiled:
            return self.compute_scalar(xpos, xmat, xipos, qvel, depth_ref_m, lead_s)
        out = np.zeros((np.shape(xpos)[0], 6))
        self._run(np.ascontiguousarray(xpos, dtype=float), np.ascontiguousarray(xmat, dtype=float),
                  np.ascontiguousarray(xipos, dtype=float), np.ascontiguousarray(qvel, dtype=float),
                  depth_ref_m, lead_s, out)
        return out[self.body_ids]

    def _run(self, xpos: FloatArray, xmat: FloatArray, xipos: FloatArray, qvel: FloatArray,
             level: float, lead_s: float, xfrc: FloatArray) -> None:
        """The compiled pass over all bodies (:func:`aavsim.physics._kernels.water_wrenches`):
        the wrenches into the rows ``body_ids`` of ``xfrc`` (``data.xfrc_applied``)."""
        ids, grid = self.body_ids, self._grid
        depth, log_d, w_all, tan = self._depth_buf, self._log_buf, self._speed_buf, self._tan_buf
        if grid is None:
            _kernels.hull_depths(ids, xpos, xmat, self.center, self._station_m, self.terrain.slope_west,
                                 self.terrain.slope_east, level, depth, log_d)
            self.body_level_m[:] = level
        else:
            _kernels.hull_depths_grid(ids, xpos, xmat, self.center, self._station_m, self._multi_a, grid.layers,
                                      grid.geometry, level, depth, log_d, tan, self.body_level_m, self.ground_m)
        _kernels.surface_speeds(self.river.c1_mps, self.river.c2, depth, log_d, w_all)
        #: Surface speed at each hull's centre (m/s), for callers that need the current there.
        self.centre_speed_mps = w_all[:, self._centre_station].copy()
        self._centre_current(tan)
        _kernels.water_wrenches(self._consts_a, ids, self._dof0, xpos, xmat, xipos, qvel, self.enabled,
                                self.buoyancy_loss_m3, self.box_volume_m3, self.water_velocity_mps,
                                self.water_accel_mps2, w_all, self._multi_a, self._stations_a,
                                self._centre_station, self.body_level_m, lead_s, self._rhog,
                                self.params.density_kgpm3, xfrc, self.fraction, self.added_scale,
                                np.array([self.level_rate_mps, self.level_accel_mps2, self.terrain.slope_west,
                                          self.terrain.slope_east]), self.ground_m, tan)

    def kernel_args(self, data: Any, lead_s: float) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
        """The arguments of :meth:`apply` (compiled) for ``data`` (an ``mujoco.MjData``) as the
        tuple :func:`aavsim.physics._kernels.period_updates` takes: the same arrays, written in
        place (:attr:`centre_speed_mps` into its own array, which :meth:`apply` replaces; the
        level's rate and acceleration are the kernel's per update)."""
        grid, t = self._grid, self.terrain
        layers, geom = (grid.layers, grid.geometry) if grid is not None else (_NO_LAYERS, _NO_GEOMETRY)
        self.centre_speed_mps = np.ascontiguousarray(self.centre_speed_mps, dtype=float)
        first = (self.body_ids, data.xpos, data.xmat, data.xipos, data.qvel, self.center, self._station_m,
                 float(t.slope_west), float(t.slope_east), self._multi_a, layers, geom, grid is not None,
                 self._depth_buf, self._log_buf, self._speed_buf, self._tan_buf, self.body_level_m, self.ground_m,
                 float(self.river.c1_mps), float(self.river.c2), int(self._centre_station), self.centre_speed_mps,
                 self.centre_current_mps)
        second = (self._consts_a, self._dof0, self.enabled, self.buoyancy_loss_m3, self.box_volume_m3,
                  self.water_velocity_mps, self.water_accel_mps2, self._stations_a, float(lead_s), float(self._rhog),
                  float(self.params.density_kgpm3), data.xfrc_applied, self.fraction, self.added_scale)
        return first, second

    def _centre_current(self, tan: FloatArray) -> None:
        """:attr:`centre_current_mps` from :attr:`centre_speed_mps`: (0, −w) on the V, w along the
        channel's tangent at the centre station on a grid (as :func:`aavsim.world.current_velocity`)."""
        w = self.centre_speed_mps
        if self._grid is None:
            self.centre_current_mps[:, 1] = -w
        else:
            self.centre_current_mps[:] = tan[:, self._centre_station] * w[:, None]

    def compute_scalar(self, xpos: FloatArray, xmat: FloatArray, xipos: FloatArray, qvel: FloatArray,
                depth_ref_m: float, lead_s: float = 0.0) -> FloatArray:
        """:meth:`compute` body by body in plain Python floats (the same arguments): the reference
        the compiled kernel is tested against (bit for bit), and the previous implementation
        (``compiled = False``)."""
        ids = self.body_ids
        rot = xmat[ids]
        xp, xm, xi = xpos[ids].tolist(), rot.tolist(), xipos[ids].tolist()
        qv = qvel[self._dof6].tolist()
        enabled = self.enabled.tolist()
        loss = (self.buoyancy_loss_m3 / self.box_volume_m3).tolist() if self.buoyancy_loss_m3.any() \
            else self._zeros_l
        vel, acc = self.water_velocity_mps.tolist(), self.water_accel_mps2.tolist()
        w_all, tan = self._surface_speeds(xpos[ids], rot, depth_ref_m)
        #: Surface speed at each hull's centre (m/s), for callers that need the current there.
        self.centre_speed_mps = w_all[:, self._centre_station]
        self._centre_current(tan)
        w_l = w_all.tolist()
        c = self._centre_station
        w_cur = [w_l[b] if self._multi[b] else [w_l[b][c]] for b in range(len(enabled))]
        t_cur = [(tan[b] if self._multi[b] else tan[b, c:c + 1]) if self._grid is not None else _NO_TANGENT
                 for b in range(len(enabled))]
        levels, ground = self.body_level_m.tolist(), self.ground_m.tolist()
        rows: list[tuple[float, ...]] = []
        fracs: list[float] = []
        scales: list[float] = []
        for b, k in enumerate(self._consts):
            if not enabled[b]:
                rows.append(_ZERO6)
                fracs.append(0.0)
                scales.append(0.0)
                continue
            row, f, sc = self._body_wrench(k, xm[b], xp[b], qv[b], xi[b], levels[b], loss[b],
                                           lead_s, w_cur[b], vel[b] + acc[b], t_cur[b], ground[b])
            rows.append(row)
            fracs.append(f)
            scales.append(sc)
        self.fraction = np.array(fracs)
        self.added_scale = np.array(scales)
        return np.array(rows).reshape(-1, 6)

    def _surface_speeds(self, pos: FloatArray, rot: FloatArray, level: float) -> tuple[FloatArray, FloatArray]:
        """(B, K) eq (1) surface speed w at the current stations along each hull (the world
        model's kernels) and, on a grid terrain, (B, K, 2) the channel's unit tangents there (the
        current's direction; the V's current is (0, −w)); sets :attr:`body_level_m` and
        :attr:`ground_m` (:func:`aavsim.physics._kernels.hull_depths_grid`)."""
        centre_p = pos[:, 0] + (rot[:, 0:3] * self.center).sum(axis=1) if self._off_centre else pos[:, 0]
        p = centre_p[:, None] + self._station_m * rot[:, :1]  # rot[:, 0]: the hull x axis' p component
        if self._grid is None:
            self.body_level_m[:] = level
            return world.surface_speed(self.river, world.river_depth(self.terrain, p, None, level)), self._tan_buf
        centre_q = pos[:, 1] + (rot[:, 3:6] * self.center).sum(axis=1) if self._off_centre else pos[:, 1]
        q = centre_q[:, None] + self._station_m * rot[:, 3:4]
        depth = world.river_depth(self.terrain, p, q, level)
        z_c = world.elevation(self.terrain, centre_p, centre_q)
        d_c = world.river_depth(self.terrain, centre_p, centre_q, level)
        side = (depth > 0.0) & (d_c[:, None] <= 0.0) & self._multi_a[:, None]
        best = np.where(side, world.elevation(self.terrain, p, q) + depth, NO_WATER_M).max(axis=1)
        self.body_level_m[:] = np.maximum(np.where(d_c > 0.0, z_c + d_c, NO_WATER_M), best)
        self.ground_m[:] = z_c
        return world.surface_speed(self.river, depth), self._grid.tangent(p, q)

    def _body_wrench(self, k: tuple[float, ...], rot: list[float], pos: list[float], qv: list[float],
                     com: list[float], level: float, loss: float, lead_s: float, w_cur: list[float],
                     extra: list[float], tan: FloatArray, ground: float) -> tuple[tuple[float, ...], float, float]:
        """One body's world wrench about its CoM, submersion fraction and added-mass scale
        (``level``: the water plane's height there, m; ``tan``: the current stations' unit
        tangents on a grid terrain; ``ground``: the terrain under the hull there, m)."""
        h0, h1, h2, c_0, c_1, c_2, inv_box = k[:7]
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
        x0, x1, x2 = pos
        v0, v1, v2, w0, w1, w2 = qv
        if c_0 or c_1 or c_2:  # hull centre off the body origin
            x0, x1, x2, v0, v1, v2 = _hull_centre(rot, c_0, c_1, c_2, x0, x1, x2, v0, v1, v2, w0, w1, w2)
        z, n0, n1, n2 = _ahead(rot, x2, v2, w0, w1, w2, lead_s)  # height, world +z in the hull frame
        vol, y0, y1, y2 = _submerged_one(h0, h1, h2, n0, n1, n2, level - z)
        if vol == 0.0:  # dry
            return _ZERO6, 0.0, 0.0
        f = vol * inv_box
        # Centroid of the submerged volume (world), where buoyancy and drag act.
        px = x0 + r00 * y0 + r01 * y1 + r02 * y2
        py = x1 + r10 * y0 + r11 * y1 + r12 * y2
        pz = x2 + r20 * y0 + r21 * y1 + r22 * y2
        rise = self._rise_share(x0, pz, level, ground) if self.level_rate_mps or self.level_accel_mps2 else 0.0
        wz = rise * self.level_rate_mps
        out = [0.0] * 6
        _drag_one(k, rot, v0 - extra[0], v1 - extra[1], v2 - wz, f, w_cur, len(w_cur), self._stations,
                  px - com[0], py - com[1], pz - com[2], w0, w1, w2, out, tan, self._grid is not None)
        fx, fy, fz, tx, ty, tz = out
        fb = self._rhog * vol * (1.0 - loss)
        fk = (self.params.density_kgpm3 * vol + min(1.0, vol * k[19]) * k[20])  # Froude–Krylov + added
        fx += fk * extra[2]
        fy += fk * extra[3]
        fv = fb
        if rise:
            fv += (self.params.density_kgpm3 * vol + min(1.0, vol * k[19]) * k[21]) * rise * self.level_accel_mps2
        fz += fv
        ax, ay = px - com[0], py - com[1]
        tx += ay * fv
        ty -= ax * fv
        tx -= (pz - com[2]) * fk * extra[3]
        ty += (pz - com[2]) * fk * extra[2]
        tz += ax * fk * extra[3] - ay * fk * extra[2]
        return (fx, fy, fz, tx, ty, tz), f, min(1.0, vol * k[19])

    def _rise_share(self, p: float, z: float, level: float, ground: float) -> float:
        """Share ``(z − z_bed) / (η − z_bed)`` in [0, 1] of the surface's vertical motion that the
        water at east position ``p`` and height ``z`` (m) follows (see the class docstring); the
        bed is the V's terrain at ``p``, or ``ground`` (m) on a grid terrain."""
        t = self.terrain
        bed = world.elevation_scalar(t.slope_west, t.slope_east, p) if self._grid is None else ground
        if level <= bed:
            return 0.0
        return min(1.0, max(0.0, (z - bed) / (level - bed)))

    def surface_speed(self, p: FloatArray, depth_ref_m: float, q: FloatArray | None = None) -> FloatArray:
        """Eq (1) surface speed w (m/s) at east positions ``p`` (and north positions ``q``, which a
        grid terrain needs) on the true river (:func:`aavsim.world.surface_speed`; the current is
        (0, −w) on the V, along the channel on a grid: :func:`aavsim.world.current_velocity`)."""
        return world.surface_speed(self.river, world.river_depth(self.terrain, p, q, depth_ref_m))

    def apply(self, data: object, depth_ref_m: float, lead_s: float = 0.0) -> None:
        """Compute the water forces from ``data`` (an ``mujoco.MjData``) and write them into
        ``data.xfrc_applied`` for the floating bodies (:meth:`compute` returns them instead).
        ``lead_s``: see :meth:`compute`."""
        d: Any = data
        if not self.compiled:
            d.xfrc_applied[self.body_ids] = self.compute_scalar(d.xpos, d.xmat, d.xipos, d.qvel, depth_ref_m, lead_s)
            return
        self._run(d.xpos, d.xmat, d.xipos, d.qvel, depth_ref_m, lead_s, d.xfrc_applied)


__all__ = ["FloatingBody", "WaterForces", "WaterParams", "submerged_box"]


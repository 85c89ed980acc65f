"""Water forces on floating box hulls: buoyancy, drag relative to the river, rotational damping.

MuJoCo has no buoyancy, no partial submersion and one global medium velocity only, so the river
is ours. Every floating body (vehicle chassis, victim) carries one box hull (half extents
``h``, centre ``c`` in the body frame). Before a physics step :meth:`WaterForces.apply` writes,
for all bodies in one call, a world-frame force and a torque about the body's centre of mass into
``data.xfrc_applied``.

**Implementation (speed).** The hot path reads the bodies' poses and velocities with one gather
per MuJoCo array and does the per-body maths in plain Python floats (:func:`_submerged_one` and
:meth:`WaterForces.compute`): for the handful of bodies of a scenario (6 in Scenario III) this is
~3.5× faster than the numpy-vectorised form (≈ 65 µs instead of ≈ 230 µs per update, measured in
``benchmarks/physics.py speed``), whose cost was numpy call overhead, not arithmetic.
:func:`submerged_box` keeps the vectorised closed form as the reference (tested equal).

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

    buoyancy   F_b = ρ g V_sub ẑ                        at the submerged centroid
    drag       F_i = −f (b_i u_i + ½ ρ C_d,i A_i |u_i| u_i)  per hull axis i, at the same point,
               u = R^T (v_hull − w(p, q)),  w = (0, −w(p,q), 0) the true river surface current
               (eq (1) of :func:`aavsim.world.current_velocity` with the true d_ref and river
               constants; :meth:`WaterForces.surface_speed` is the same formula in fewer numpy
               calls, tested equal)
    rotation   τ_i = −f (k_i ω_i + κ_i |ω_i| ω_i)         per hull axis, ω in the hull frame

``A_i`` is the hull's full cross-section normal to axis ``i``; ``b_i = β_i A_i`` with linear
coefficients β_i (N·s/m³). The rotational coefficients integrate the same drag laws over the four
faces that sweep water when the box turns about axis ``i`` (a face of height ``H`` along ``i``
and span ``ℓ``: ``κ = ρ C_d H ℓ⁴ / 64``, ``k = β H ℓ³ / 12``).

Torques are taken about the body's centre of mass (``data.xipos``), as MuJoCo applies
``xfrc_applied`` there: ``τ = (P − x_com) × F``.

Only the hull box floats and feels drag: the wheels (four 0.4 m spheres) add no buoyancy or drag
(flooded wheel wells); the draft is that of the hull carrying the whole vehicle mass.

**Sinking victims.** The line-of-sight model says when a victim is under water; such a body
then feels buoyancy against a virtual plane ``sink_depth_m`` below the true surface, so it ducks
under, and floats back up when released. Drag still uses the true plane.

Coefficients and sources (:class:`WaterParams`):

- ρ = 1000 kg/m³ (fresh water), g = 9.81 m/s².
- Vehicle hull ``C_d = (0.9, 1.0, 1.2)`` (fwd, side, vertical): Hoerner, *Fluid-Dynamic Drag*
  (1965), ch. 3 — blunt flat-faced bodies 0.8–1.0, flat plate normal to the flow 1.17.
- Victim ``C_d = 1.0`` all axes: a person-sized bluff body; order-one drag coefficients for
  bluff shapes normal to the flow (Hoerner, ch. 3).
- Linear coefficients β (N·s/m³ of cross-section): skin friction and wave-radiation damping
  lumped as a linear term (Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*,
  2011: linear damping dominates at low speed, quadratic at high speed; potential (radiation)
  damping is large in heave, roll and pitch of a barge-like hull). Vehicle β = (150, 150, 1300):
  the vertical value gives the 1500 kg, 6.48 m² hull a heave damping ratio ζ ≈ 0.1 at its
  0.23 m draft (c = 2ζ√(ρgA_w m)).
  Victim β = 150 on all axes (ζ ≈ 0.08 in heave; a near-neutral body would otherwise take tens of
  seconds to resurface).
- ``sink_depth_m`` = 0.5 m: a sinking victim's top ends about half a metre under the surface.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import RiverConfig, TerrainConfig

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
        density_kgpm3: water density ρ.
        gravity_mps2: g (positive).
        vehicle_cd: quadratic drag coefficients of a vehicle hull along (x fwd, y left, z up).
        victim_cd: the same for a victim.
        vehicle_linear_nspm3: β per hull axis, linear drag per unit cross-section area.
        victim_linear_nspm3: the same for a victim.
        sink_depth_m: how far below the surface a sinking victim's buoyancy plane is.
    """

    density_kgpm3: float = 1000.0
    gravity_mps2: float = 9.81
    vehicle_cd: tuple[float, float, float] = (0.9, 1.0, 1.2)
    victim_cd: tuple[float, float, float] = (1.0, 1.0, 1.0)
    vehicle_linear_nspm3: tuple[float, float, float] = (150.0, 150.0, 1300.0)
    victim_linear_nspm3: tuple[float, float, float] = (150.0, 150.0, 150.0)
    sink_depth_m: float = 0.5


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
    """

    body_id: int
    dof_adr: int
    half_extents_m: tuple[float, float, float]
    center_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cd: tuple[float, float, float] = (1.0, 1.0, 1.0)
    linear_nspm3: tuple[float, float, float] = (150.0, 150.0, 150.0)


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


def _submerged_one(h0: float, h1: float, h2: float, n0: float, n1: float, n2: float,
                   c_depth: float) -> tuple[float, float, float, float]:
    """:func:`submerged_box` for one box in plain Python floats (the hot path: for a handful of
    bodies this is several times faster than the numpy version; the same formula, term by
    term, tested equal). Returns ``(volume, centroid x, y, z)`` in the box frame."""
    a0 = n0 if n0 > 0.0 else -n0
    a1 = n1 if n1 > 0.0 else -n1
    a2 = n2 if n2 > 0.0 else -n2
    if a0 < _N_EPS:
        a0 = _N_EPS
    if a1 < _N_EPS:
        a1 = _N_EPS
    if a2 < _N_EPS:
        a2 = _N_EPS
    e0, e1, e2 = 2.0 * a0 * h0, 2.0 * a1 * h1, 2.0 * a2 * h2
    reach = e0 + e1 + e2
    c = c_depth + 0.5 * reach
    box = 8.0 * h0 * h1 * h2
    if c >= reach:
        return box, 0.0, 0.0, 0.0
    if c <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    # Inclusion–exclusion over the vertices below the plane; vertex (1,1,1) has t = c − reach < 0.
    t3 = c * c * c
    vol, m0, m1, m2, tm = t3, 0.0, 0.0, 0.0, t3 * c
    t = c - e0
    if t > 0.0:
        t3 = -t * t * t
        vol += t3; m0 += t3; tm += t3 * t  # noqa: E702
    t = c - e1
    if t > 0.0:
        t3 = -t * t * t
        vol += t3; m1 += t3; tm += t3 * t  # noqa: E702
    t = c - e0 - e1
    if t > 0.0:
        t3 = t * t * t
        vol += t3; m0 += t3; m1 += t3; tm += t3 * t  # noqa: E702
    t = c - e2
    if t > 0.0:
        t3 = -t * t * t
        vol += t3; m2 += t3; tm += t3 * t  # noqa: E702
    t = c - e0 - e2
    if t > 0.0:
        t3 = t * t * t
        vol += t3; m0 += t3; m2 += t3; tm += t3 * t  # noqa: E702
    t = c - e1 - e2
    if t > 0.0:
        t3 = t * t * t
        vol += t3; m1 += t3; m2 += t3; tm += t3 * t  # noqa: E702
    k = 1.0 / (6.0 * a0 * a1 * a2)
    vol *= k
    if not vol > 1e-9 * box:
        return 0.0, 0.0, 0.0, 0.0
    vol = min(vol, box)
    tm *= k
    y0 = (m0 * k * 2.0 * h0 + tm / (4.0 * a0)) / vol
    y1 = (m1 * k * 2.0 * h1 + tm / (4.0 * a1)) / vol
    y2 = (m2 * k * 2.0 * h2 + tm / (4.0 * a2)) / vol
    return (vol, (y0 - h0) * math.copysign(1.0, n0), (y1 - h1) * math.copysign(1.0, n1),
            (y2 - h2) * math.copysign(1.0, n2))


class WaterForces:
    """Buoyancy, drag and rotational damping for a fixed set of floating bodies.

    Args:
        bodies: the floating bodies (vehicles first, then victims, in any order).
        terrain: true terrain (for the current's depth).
        river: true river constants.
        params: water constants.
    """

    def __init__(self, bodies: Sequence[FloatingBody], terrain: TerrainConfig, river: RiverConfig,
                 params: WaterParams | None = None) -> None:
        self.params = params or WaterParams()
        self.terrain = terrain
        self.river = river
        p = self.params
        self.body_ids = np.array([b.body_id for b in bodies], dtype=np.int64)
        dof = np.array([b.dof_adr for b in bodies], dtype=np.int64)
        self.half = np.array([b.half_extents_m for b in bodies], dtype=float).reshape(-1, 3)
        self.center = np.array([b.center_m for b in bodies], dtype=float).reshape(-1, 3)
        cd = np.array([b.cd for b in bodies], dtype=float).reshape(-1, 3)
        beta = np.array([b.linear_nspm3 for b in bodies], dtype=float).reshape(-1, 3)
        self.box_volume_m3 = 8.0 * np.prod(self.half, axis=1)
        size = 2.0 * self.half
        area = np.stack([size[:, 1] * size[:, 2], size[:, 0] * size[:, 2], size[:, 0] * size[:, 1]],
                        axis=1)  # cross-section normal to x, y, z
        self.lin = beta * area
        self.quad = 0.5 * p.density_kgpm3 * cd * area
        rot_quad = np.zeros_like(size)
        rot_lin = np.zeros_like(size)
        for i in range(3):  # turning about axis i: faces normal to j sweep water along span k
            for j in range(3):
                if j == i:
                    continue
                k = 3 - i - j
                height, span = size[:, i], size[:, k]
                rot_quad[:, i] += p.density_kgpm3 * cd[:, j] * height * span**4 / 64.0
                rot_lin[:, i] += beta[:, j] * height * span**3 / 12.0
        self.rot_quad = rot_quad
        self.rot_lin = rot_lin
        n = len(bodies)
        #: Per-body offset (m) of the buoyancy plane below the surface (victims sinking); change
        #: it with :meth:`set_level_offsets`.
        self.level_offset_m = np.zeros(n)
        self.sinking = False
        #: Per-body switch; a disabled body gets no water force.
        self.enabled = np.ones(n, dtype=bool)
        #: Last computed submersion fraction per body (for state queries and tests).
        self.fraction = np.zeros(n)
        self._rhog = p.density_kgpm3 * p.gravity_mps2
        self._dof6 = dof[:, None] + np.arange(6)[None, :]
        # Per-body constants as Python floats for the scalar hot path (see :meth:`compute`).
        self._consts = [tuple(float(x) for x in row) for row in np.column_stack(
            [self.half, self.center, 1.0 / self.box_volume_m3, self.lin, self.quad, self.rot_lin,
             self.rot_quad]).reshape(n, 19)]

    def set_level_offsets(self, offsets_m: FloatArray) -> None:
        """Set each body's buoyancy-plane offset below the surface (m; 0 = the true surface)."""
        self.level_offset_m[:] = offsets_m
        self.sinking = bool(np.any(self.level_offset_m))

    def compute(self, xpos: FloatArray, xmat: FloatArray, xipos: FloatArray, qvel: FloatArray,
                depth_ref_m: float, lead_s: float = 0.0) -> FloatArray:
        """The (B, 6) world force and torque about each body's CoM.

        Args:
            xpos: (nbody, 3) body origins (``data.xpos``).
            xmat: (nbody, 9) body orientations (``data.xmat``).
            xipos: (nbody, 3) body centres of mass (``data.xipos``).
            qvel: (nv,) generalised velocities (``data.qvel``).
            depth_ref_m: the true river level d_ref (the water plane is z = d_ref).
            lead_s: evaluate the submerged volume with each hull moved and tilted ahead by its
                linear and angular velocity over this time (half the hold interval when the forces
                are held over several steps: it cancels the half-interval lag of the zero-order
                hold, which would otherwise eat the heave, roll and pitch damping).
        """
        ids = self.body_ids
        xp, xm, xi = xpos[ids].tolist(), xmat[ids].tolist(), xipos[ids].tolist()
        qv = qvel[self._dof6].tolist()
        enabled = self.enabled.tolist()
        offsets = self.level_offset_m.tolist() if self.sinking else [0.0] * len(enabled)
        # Eq (1) surface speed at each hull centre, from the world model (current (0, −w)).
        rot = xmat[ids]
        centre_p = xpos[ids, 0] + (rot[:, 0:3] * self.center).sum(axis=1)
        w_cur = world.surface_speed(self.river, world.river_depth(
            self.terrain, centre_p, None, depth_ref_m)).tolist()
        rows: list[tuple[float, ...]] = []
        fracs: list[float] = []
        for b, k in enumerate(self._consts):
            if not enabled[b]:
                rows.append(_ZERO6)
                fracs.append(0.0)
                continue
            row, f = self._body_wrench(k, xm[b], xp[b], qv[b], xi[b], depth_ref_m, offsets[b],
                                       lead_s, w_cur[b])
            rows.append(row)
            fracs.append(f)
        self.fraction = np.array(fracs)
        return np.array(rows).reshape(-1, 6)

    def _body_wrench(self, k: tuple[float, ...], rot: list[float], pos: list[float], qv: list[float],
                     com: list[float], level: float, offset: float, lead_s: float, w_cur: float
                     ) -> tuple[tuple[float, ...], float]:
        """One body's world wrench about its CoM and its submersion fraction, in plain floats."""
        h0, h1, h2, c_0, c_1, c_2, inv_box, l0, l1, l2, q0, q1, q2, k0, k1, k2, kq0, kq1, kq2 = k
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
        x0, x1, x2 = pos
        v0, v1, v2, w0, w1, w2 = qv
        if c_0 or c_1 or c_2:  # hull centre off the body origin: r_c = R c, v += (R ω) × r_c
            rc0 = r00 * c_0 + r01 * c_1 + r02 * c_2
            rc1 = r10 * c_0 + r11 * c_1 + r12 * c_2
            rc2 = r20 * c_0 + r21 * c_1 + r22 * c_2
            ww0 = r00 * w0 + r01 * w1 + r02 * w2
            ww1 = r10 * w0 + r11 * w1 + r12 * w2
            ww2 = r20 * w0 + r21 * w1 + r22 * w2
            x0, x1, x2 = x0 + rc0, x1 + rc1, x2 + rc2
            v0, v1, v2 = v0 + ww1 * rc2 - ww2 * rc1, v1 + ww2 * rc0 - ww0 * rc2, v2 + ww0 * rc1 - ww1 * rc0
        n0, n1, n2 = r20, r21, r22  # world +z in the hull frame (third row of R)
        z = x2
        if lead_s:
            # Extrapolate height and tilt: d/dt (R^T e_z) = −ω_local × (R^T e_z).
            z = x2 + lead_s * v2
            n0, n1, n2 = (r20 - lead_s * (w1 * r22 - w2 * r21), r21 - lead_s * (w2 * r20 - w0 * r22),
                          r22 - lead_s * (w0 * r21 - w1 * r20))
            inv = 1.0 / math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            n0, n1, n2 = n0 * inv, n1 * inv, n2 * inv
        true_vol, y0, y1, y2 = _submerged_one(h0, h1, h2, n0, n1, n2, level - z)
        if true_vol == 0.0:  # dry (a sinking body's lower plane gives no more volume)
            return _ZERO6, 0.0
        vol = true_vol
        if offset:
            vol, y0, y1, y2 = _submerged_one(h0, h1, h2, n0, n1, n2, level - offset - z)
        f = true_vol * inv_box
        v1 += w_cur  # velocity relative to the surface current (0, −w)
        u0 = r00 * v0 + r10 * v1 + r20 * v2  # u = R^T v
        u1 = r01 * v0 + r11 * v1 + r21 * v2
        u2 = r02 * v0 + r12 * v1 + r22 * v2
        fl0 = -f * (l0 * u0 + q0 * abs(u0) * u0)
        fl1 = -f * (l1 * u1 + q1 * abs(u1) * u1)
        fl2 = -f * (l2 * u2 + q2 * abs(u2) * u2)
        tl0 = -f * (k0 * w0 + kq0 * abs(w0) * w0)
        tl1 = -f * (k1 * w1 + kq1 * abs(w1) * w1)
        tl2 = -f * (k2 * w2 + kq2 * abs(w2) * w2)
        fx = r00 * fl0 + r01 * fl1 + r02 * fl2
        fy = r10 * fl0 + r11 * fl1 + r12 * fl2
        fz = r20 * fl0 + r21 * fl1 + r22 * fl2 + self._rhog * vol
        ax = x0 + r00 * y0 + r01 * y1 + r02 * y2 - com[0]  # arm: submerged centroid − CoM (world)
        ay = x1 + r10 * y0 + r11 * y1 + r12 * y2 - com[1]
        az = x2 + r20 * y0 + r21 * y1 + r22 * y2 - com[2]
        return (fx, fy, fz, ay * fz - az * fy + r00 * tl0 + r01 * tl1 + r02 * tl2,
                az * fx - ax * fz + r10 * tl0 + r11 * tl1 + r12 * tl2,
                ax * fy - ay * fx + r20 * tl0 + r21 * tl1 + r22 * tl2), f

    def surface_speed(self, p: FloatArray, depth_ref_m: float) -> FloatArray:
        """Eq (1) surface speed w (m/s) at east positions ``p`` on the true river
        (:func:`aavsim.world.surface_speed`; the current is (0, −w))."""
        return world.surface_speed(self.river, world.river_depth(self.terrain, p, None, depth_ref_m))

    def apply(self, data: object, depth_ref_m: float, lead_s: float = 0.0) -> FloatArray:
        """Compute the water forces from ``data`` (an ``mujoco.MjData``) and write them into
        ``data.xfrc_applied`` for the floating bodies; returns the (B, 6) wrench.
        ``lead_s``: see :meth:`compute`."""
        d = data
        wrench = self.compute(d.xpos, d.xmat, d.xipos, d.qvel, depth_ref_m, lead_s)  # type: ignore[attr-defined]
        d.xfrc_applied[self.body_ids] = wrench  # type: ignore[attr-defined]
        return wrench


__all__ = ["FloatingBody", "WaterForces", "WaterParams", "submerged_box"]


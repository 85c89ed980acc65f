"""Compiled per-update kernels of the MuJoCo world (numba, ``nopython`` mode, IEEE arithmetic).

Per control update the MuJoCo world (:class:`aavsim.physics.MujocoTruth`) runs a few compiled
calls instead of Python over vehicles and bodies: the water forces of every floating body
(:func:`hull_depths`, or :func:`hull_depths_grid` on a grid terrain, :func:`surface_speeds`,
:func:`water_wrenches`), the wheels' ground planes on a grid terrain (:func:`wheel_planes`,
before every physics step; no Python reference: the reference path calls the same kernel), the vehicles'
measurements and low-level controller (:func:`control_update`), the added mass
(:func:`added_mass_armature`), the contact loads and peaks (:func:`contact_loads`,
:func:`step_peaks` after every physics step, and :func:`steps_with_peaks`, the physics steps
with their peak reads in one call: :mod:`aavsim.physics._rawstep`) and the state check
(:func:`state_check`); all of them, a whole period's updates with the river level's schedule,
by one call (:func:`period_updates`), which returns to Python only for the reads Python makes.
Per period and per state read: the controller's references (:func:`period_command`), the
vehicles' planar state (:func:`planar_state`) and the line of sight on the V
(:func:`sight_split_planes`), whose references are numpy calls (numpy's ``clip`` and ``maximum``
semantics, ties and NaN included). Each is
the plain-Python reference (``WaterForces.compute_scalar``, ``MujocoTruth._control_inputs``,
``Controller.update``, ``MujocoTruth._set_added_mass``, ``ContactMonitor.sample`` /
``sample_peaks``) operation for operation and in the same order, so the results are
bit-identical: no ``fastmath`` (no reassociation, no fused multiply–add), Python's ``min``/``max``
and float ``%`` semantics, the C library's ``atan2``/``cos``/``sin``/``tan`` as Python's ``math``
calls, and numpy's own ``log`` kept outside the kernels where the reference used numpy
(``tests/test_water.py``, ``tests/test_mujoco_truth.py`` check equality). The maths is in
:mod:`aavsim.physics.water`, :mod:`aavsim.physics.control` and :mod:`aavsim.physics.contacts`.

The kernels are compiled on first use and cached on disk (``cache=True``, next to this file or
in numba's user cache directory): a fresh cache costs a few seconds once per installation;
afterwards a process pays ≈ 0.5 s CPU once (importing numba and loading the kernels), not per
episode.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from llvmlite import ir
from numba import carray, njit, types
from numba.extending import intrinsic as _intrinsic
from numpy.typing import NDArray

from aavsim._terrain_kernels import bilinear, depth_at

FloatArray = NDArray[np.float64]

#: numba's ``intrinsic`` (LLVM IR inside compiled code; untyped for mypy: the decorated function's
#: Python signature takes the typing context first, the compiled call does not).
intrinsic: Any = _intrinsic

#: Smallest normal component used by the closed-form volume (as :mod:`aavsim.physics.water`).
N_EPS = 1e-4


@njit(cache=True, nogil=True)
def submerged_one(h0: float, h1: float, h2: float, n0: float, n1: float, n2: float,
                  c_depth: float) -> tuple[float, float, float, float]:  # pragma: no cover - compiled
    """Submerged volume (m³) and centroid (box frame, m) of one box: the scalar closed form of
    :func:`aavsim.physics.water.submerged_box`."""
    a0 = n0 if n0 > 0.0 else -n0
    a1 = n1 if n1 > 0.0 else -n1
    a2 = n2 if n2 > 0.0 else -n2
    if a0 < N_EPS:
        a0 = N_EPS
    if a1 < N_EPS:
        a1 = N_EPS
    if a2 < N_EPS:
        a2 = N_EPS
    e0, e1, e2 = 2.0 * a0 * h0, 2.0 * a1 * h1, 2.0 * a2 * h2
    reach = e0 + e1 + e2
    c = c_depth + 0.5 * reach
    box = 8.0 * h0 * h1 * h2
    if c >= reach:
        return box, 0.0, 0.0, 0.0
    if c <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    t3 = c * c * c
    vol, m0, m1, m2, tm = t3, 0.0, 0.0, 0.0, t3 * c
    # Inclusion–exclusion over the box corners the plane passes ({0}, {1}, {0, 1}, {2}, {0, 2},
    # {1, 2}: bit i of the mask is axis i); a corner of an odd number of axes subtracts.
    for mask in range(1, 7):
        b0, b1, b2 = float(mask & 1), float((mask >> 1) & 1), float(mask >> 2)
        t = c - b0 * e0 - b1 * e1 - b2 * e2  # exact: the 0/1 factors add nothing but their terms
        if t > 0.0:
            t3 = t * t * t
            if b0 + b1 + b2 == 1.0:
                t3 = -t3
            vol += t3
            tm += t3 * t
            m0 += b0 * t3
            m1 += b1 * t3
            m2 += b2 * t3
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


@njit(cache=True, nogil=True)
def _drag(k: FloatArray, r: FloatArray, v0: float, v1: float, v2: float, f: float,
          w_cur: FloatArray, nk: int, stations: FloatArray, a0: float, a1: float, a2: float,
          w0: float, w1: float, w2: float, out: FloatArray, tan: FloatArray,
          grid: bool) -> None:  # pragma: no cover - compiled
    """Drag over the ``nk`` current stations and the rotational damping, world force and torque
    about the CoM into ``out[:6]`` (the scalar reference runs this source, ``py_func``). The
    current at station j is ``w_cur[j]`` (m/s) toward −q (the V), or with ``grid`` along the unit
    tangent ``tan[j]`` (the channel's, a grid terrain)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]
    h0, l0, l1, l2, q0, q1, q2 = k[0], k[7], k[8], k[9], k[10], k[11], k[12]
    fs = f / nk
    fx = fy = fz = tx = ty = tz = 0.0
    for j in range(nk):
        if grid:
            vx = v0 - w_cur[j] * tan[j, 0]
            vy = v1 - w_cur[j] * tan[j, 1]
        else:
            vx = v0
            vy = v1 + w_cur[j]
        u0 = r00 * vx + r10 * vy + r20 * v2
        u1 = r01 * vx + r11 * vy + r21 * v2
        u2 = r02 * vx + r12 * vy + r22 * v2
        fl0 = -fs * (l0 * u0 + q0 * abs(u0) * u0)
        fl1 = -fs * (l1 * u1 + q1 * abs(u1) * u1)
        fl2 = -fs * (l2 * u2 + q2 * abs(u2) * u2)
        gx = r00 * fl0 + r01 * fl1 + r02 * fl2
        gy = r10 * fl0 + r11 * fl1 + r12 * fl2
        gz = r20 * fl0 + r21 * fl1 + r22 * fl2
        s = (stations[j] if nk > 1 else 0.0) * h0
        ax, ay, az = a0 + r00 * s, a1 + r10 * s, a2 + r20 * s
        fx, fy, fz = fx + gx, fy + gy, fz + gz
        tx, ty, tz = tx + ay * gz - az * gy, ty + az * gx - ax * gz, tz + ax * gy - ay * gx
    k0, k1, k2, kq0, kq1, kq2 = k[13], k[14], k[15], k[16], k[17], k[18]
    tl0 = -f * (k0 * w0 + kq0 * abs(w0) * w0)
    tl1 = -f * (k1 * w1 + kq1 * abs(w1) * w1)
    tl2 = -f * (k2 * w2 + kq2 * abs(w2) * w2)
    out[0], out[1], out[2] = fx, fy, fz
    out[3] = tx + r00 * tl0 + r01 * tl1 + r02 * tl2
    out[4] = ty + r10 * tl0 + r11 * tl1 + r12 * tl2
    out[5] = tz + r20 * tl0 + r21 * tl1 + r22 * tl2


@njit(cache=True, nogil=True)
def _hull_centre(r: FloatArray, c_0: float, c_1: float, c_2: float, x0: float, x1: float, x2: float,
                 v0: float, v1: float, v2: float, w0: float, w1: float, w2: float
                 ) -> tuple[float, float, float, float, float, float]:  # pragma: no cover - compiled
    """Position and velocity of a hull centre off the body origin: r_c = R c, v += (R ω) × r_c."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]
    rc0 = r00 * c_0 + r01 * c_1 + r02 * c_2
    rc1 = r10 * c_0 + r11 * c_1 + r12 * c_2
    rc2 = r20 * c_0 + r21 * c_1 + r22 * c_2
    ww0 = r00 * w0 + r01 * w1 + r02 * w2
    ww1 = r10 * w0 + r11 * w1 + r12 * w2
    ww2 = r20 * w0 + r21 * w1 + r22 * w2
    return (x0 + rc0, x1 + rc1, x2 + rc2,
            v0 + ww1 * rc2 - ww2 * rc1, v1 + ww2 * rc0 - ww0 * rc2, v2 + ww0 * rc1 - ww1 * rc0)


@njit(cache=True, nogil=True)
def _ahead(r: FloatArray, x2: float, v2: float, w0: float, w1: float, w2: float, lead_s: float
           ) -> tuple[float, float, float, float]:  # pragma: no cover - compiled
    """Hull height and world +z in the hull frame extrapolated ``lead_s`` ahead
    (d/dt (R^T e_z) = −ω_local × (R^T e_z)); unchanged without a lead."""
    r20, r21, r22 = r[6], r[7], r[8]
    if lead_s == 0.0:
        return x2, r20, r21, r22
    n0, n1, n2 = (r20 - lead_s * (w1 * r22 - w2 * r21), r21 - lead_s * (w2 * r20 - w0 * r22),
                  r22 - lead_s * (w0 * r21 - w1 * r20))
    inv = 1.0 / math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    return x2 + lead_s * v2, n0 * inv, n1 * inv, n2 * inv


@njit(cache=True, nogil=True)
def _rise_share(rise_par: FloatArray, p: float, z: float, level: float) -> float:  # pragma: no cover - compiled
    """``WaterForces._rise_share``: the share of the surface's vertical motion the water at
    east position ``p`` and height ``z`` follows."""
    bed = rise_par[3] * p if p > 0.0 else -rise_par[2] * p
    return _rise_share_bed(bed, z, level)


@njit(cache=True, nogil=True)
def _rise_share_bed(bed: float, z: float, level: float) -> float:  # pragma: no cover - compiled
    """``(z − bed) / (level − bed)`` in [0, 1] (0 where the level is not above the bed): the
    share of the surface's vertical motion the water at height ``z`` follows."""
    if level <= bed:
        return 0.0
    return min(1.0, max(0.0, (z - bed) / (level - bed)))


@njit(cache=True, nogil=True)
def water_wrenches(consts: FloatArray, ids: NDArray[np.int64], dof: NDArray[np.int64],
                   xpos: FloatArray, xmat: FloatArray, xipos: FloatArray, qvel: FloatArray,
                   enabled: NDArray[np.bool_], loss_m3: FloatArray, box_m3: FloatArray,
                   vel: FloatArray, acc: FloatArray, w_all: FloatArray, multi: NDArray[np.bool_],
                   stations: FloatArray, centre: int, levels: FloatArray, lead_s: float, rhog: float,
                   rho: float, xfrc: FloatArray, frac: FloatArray, scale: FloatArray,
                   rise_par: FloatArray, ground: FloatArray, tan: FloatArray) -> None:  # pragma: no cover
    """Every floating body's world wrench about its CoM into ``xfrc[ids[b]]`` (``xfrc_applied``),
    its submersion fraction into ``frac[b]`` and added-mass scale into ``scale[b]``
    (``WaterForces._body_wrench``, operation for operation). ``levels[b]``: the water plane's
    height at body b (m); ``rise_par``: the surface's vertical speed (m/s) and acceleration
    (m/s²), the terrain's west and east slopes. On a grid terrain (``tan`` (B, K, 2) the
    channel's unit tangents at the current stations; (0, K, 2) on the V) the current runs along
    the tangents and the water column stands on ``ground[b]`` (m), the terrain under the hull."""
    out = np.zeros(6)
    one = np.zeros(1)
    one_t = np.zeros((1, 2))
    grid = tan.shape[0] > 0
    for b in range(ids.shape[0]):
        row = xfrc[ids[b]]
        frac[b] = 0.0
        scale[b] = 0.0
        row[:] = 0.0
        if not enabled[b]:
            continue
        k = consts[b]
        h0, h1, h2, c_0, c_1, c_2, inv_box = k[0], k[1], k[2], k[3], k[4], k[5], k[6]
        r = xmat[ids[b]]
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]
        p = xpos[ids[b]]
        x0, x1, x2 = p[0], p[1], p[2]
        a = dof[b]
        v0, v1, v2, w0, w1, w2 = qvel[a], qvel[a + 1], qvel[a + 2], qvel[a + 3], qvel[a + 4], qvel[a + 5]
        if c_0 != 0.0 or c_1 != 0.0 or c_2 != 0.0:
            x0, x1, x2, v0, v1, v2 = _hull_centre(r, c_0, c_1, c_2, x0, x1, x2, v0, v1, v2, w0, w1, w2)
        z, n0, n1, n2 = _ahead(r, x2, v2, w0, w1, w2, lead_s)
        level = levels[b]
        vol, y0, y1, y2 = submerged_one(h0, h1, h2, n0, n1, n2, level - z)
        if vol == 0.0:
            continue
        f = vol * inv_box
        px = x0 + r00 * y0 + r01 * y1 + r02 * y2
        py = x1 + r10 * y0 + r11 * y1 + r12 * y2
        pz = x2 + r20 * y0 + r21 * y1 + r22 * y2
        com = xipos[ids[b]]
        cur, nk, cur_t = _station_current(w_all, tan, b, multi[b], centre, one, one_t, grid)
        rise = 0.0
        if rise_par[0] != 0.0 or rise_par[1] != 0.0:
            rise = _rise_share_bed(ground[b], pz, level) if grid else _rise_share(rise_par, x0, pz, level)
        wz = rise * rise_par[0]
        _drag(k, r, v0 - vel[b, 0], v1 - vel[b, 1], v2 - wz, f, cur, nk, stations,
              px - com[0], py - com[1], pz - com[2], w0, w1, w2, out, cur_t, grid)
        _pressure_forces(k, vol, rho, rhog * vol * (1.0 - loss_m3[b] / box_m3[b]), acc[b, 0], acc[b, 1],
                         rise, rise_par[1], px - com[0], py - com[1], pz - com[2], out)
        row[0], row[1], row[2], row[3], row[4], row[5] = out[0], out[1], out[2], out[3], out[4], out[5]
        frac[b] = f
        scale[b] = min(1.0, vol * k[19])


@njit(cache=True, nogil=True)
def _station_current(w_all: FloatArray, tan: FloatArray, b: int, multi: bool, centre: int, one: FloatArray,
                     one_t: FloatArray, grid: bool) -> tuple[FloatArray, int, FloatArray]:  # pragma: no cover
    """Body b's current stations: the speeds (m/s), how many, and (on a grid) their tangents; a
    short hull samples the current at its centre only (``one``, ``one_t``, filled here)."""
    one[0] = w_all[b, centre]
    if grid and not multi:
        one_t[0, 0] = tan[b, centre, 0]
        one_t[0, 1] = tan[b, centre, 1]
    if multi:
        return w_all[b], w_all.shape[1], tan[b] if grid else one_t
    return one, 1, one_t


@njit(cache=True, nogil=True)
def _pressure_forces(k: FloatArray, vol: float, rho: float, fb: float, ex2: float, ex3: float, rise: float,
                     rise_accel: float, ax: float, ay: float, az: float, out: FloatArray
                     ) -> None:  # pragma: no cover - compiled
    """Add buoyancy ``fb`` and the horizontal and vertical Froude–Krylov and added-mass forces
    of the accelerating water to the drag wrench ``out`` (arm (ax, ay, az) from the CoM to the
    submerged centroid), as ``WaterForces._body_wrench`` does."""
    fx, fy, fz, tx, ty, tz = out[0], out[1], out[2], out[3], out[4], out[5]
    sc = min(1.0, vol * k[19])
    fk = (rho * vol + sc * k[20])
    fx += fk * ex2
    fy += fk * ex3
    fv = fb
    if rise != 0.0:
        fv += (rho * vol + min(1.0, vol * k[19]) * k[21]) * rise * rise_accel
    fz += fv
    tx += ay * fv
    ty -= ax * fv
    tx -= az * fk * ex3
    ty += az * fk * ex2
    tz += ax * fk * ex3 - ay * fk * ex2
    out[0], out[1], out[2], out[3], out[4], out[5] = fx, fy, fz, tx, ty, tz


@njit(cache=True, nogil=True)
def hull_depths(ids: NDArray[np.int64], xpos: FloatArray, xmat: FloatArray, center: FloatArray,
                station_m: FloatArray, slope_west: float, slope_east: float, level: float,
                depth: FloatArray, log_d: FloatArray) -> None:  # pragma: no cover - compiled
    """River depth ``max(0, d_ref − z(p))`` at each hull's current stations into ``depth``
    (B, K) and ``ln max(depth, 1e-300)`` into ``log_d`` (eq (1)'s logarithm). The logarithm is
    the C library's (``math.log``, as :func:`aavsim.world.surface_speed_scalar` takes it), not
    numpy's: numpy's float64 ``log`` uses its own SIMD code on AVX-512 machines, which differs
    from the C library's in the last bit, and an episode amplifies that bit into a different
    trajectory, so the physics would depend on the CPU it runs on.

    The station's east position is ``p = x + (R c)_x + s_k R_00`` (hull centre ``c``, station
    offset ``s_k``); the same operations as ``WaterForces._surface_speeds`` and
    :func:`aavsim.world.river_depth`, in the same order."""
    for b in range(ids.shape[0]):
        r = xmat[ids[b]]
        cp = xpos[ids[b], 0] + ((r[0] * center[b, 0] + r[1] * center[b, 1]) + r[2] * center[b, 2])
        for j in range(depth.shape[1]):
            p = cp + station_m[b, j] * r[0]
            z = -slope_west * p if p < 0.0 else slope_east * p
            d = level - z
            if d < 0.0:
                d = 0.0
            depth[b, j] = d
            log_d[b, j] = math.log(d if d >= 1e-300 or d != d else 1e-300)


#: The water level of a body no water reaches (m): far below any terrain, so nothing is submerged
#: and no jet is under water.
NO_WATER_M = -1.0e9


@njit(cache=True, nogil=True)
def hull_depths_grid(ids: NDArray[np.int64], xpos: FloatArray, xmat: FloatArray, center: FloatArray,
                     station_m: FloatArray, multi: NDArray[np.bool_], layers: FloatArray, geom: FloatArray,
                     d_ref: float, depth: FloatArray, log_d: FloatArray, tan: FloatArray, levels: FloatArray,
                     ground: FloatArray) -> None:  # pragma: no cover - compiled
    """:func:`hull_depths` on a grid terrain (``aavsim.terrain``'s ``layers`` and ``geometry``).

    Per body b, hull centre (p_c, q_c) = x + R c and stations (p, q) = (p_c, q_c) + s_k (R_00,
    R_10): the depth ``aavsim.terrain.depth`` at each station into ``depth`` (B, K) with its C
    library logarithm into ``log_d``; the channel's unit tangent ``aavsim.terrain.TerrainGrid.tangent``
    into ``tan`` (B, K, 2); the terrain z under the hull centre into ``ground`` (B,); and the
    water level the hull floats in into ``levels`` (B,): the local surface z + depth at the hull
    centre where it is wet, else (hulls with several stations) the highest such surface over the
    wet stations, else :data:`NO_WATER_M` (dry: the hull feels no water). The surface z + depth
    is ``d_ref`` above the bed of the nearest channel station where the water reaches."""
    for b in range(ids.shape[0]):
        r = xmat[ids[b]]
        cp = xpos[ids[b], 0] + ((r[0] * center[b, 0] + r[1] * center[b, 1]) + r[2] * center[b, 2])
        cq = xpos[ids[b], 1] + ((r[3] * center[b, 0] + r[4] * center[b, 1]) + r[5] * center[b, 2])
        ground[b] = bilinear(layers[0], geom, cp, cq)
        dc = depth_at(layers, geom, cp, cq, d_ref)
        best = ground[b] + dc if dc > 0.0 else NO_WATER_M
        for j in range(depth.shape[1]):
            p = cp + station_m[b, j] * r[0]
            q = cq + station_m[b, j] * r[3]
            d = depth_at(layers, geom, p, q, d_ref)
            depth[b, j] = d
            log_d[b, j] = math.log(d if d >= 1e-300 or d != d else 1e-300)
            tp = bilinear(layers[3], geom, p, q)
            tq = bilinear(layers[4], geom, p, q)
            n = math.hypot(tp, tq)
            n = n if n > 0.0 else 1.0
            tan[b, j, 0] = tp / n
            tan[b, j, 1] = tq / n
            if dc <= 0.0 and d > 0.0 and multi[b]:
                best = max(best, bilinear(layers[0], geom, p, q) + d)
        levels[b] = best


@njit(cache=True, nogil=True)
def _height_gradient(z: FloatArray, geom: FloatArray, p: float, q: float
                     ) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """The terrain at (p, q) for a wheel: the height of MuJoCo's heightfield there (the grid's
    nodes ``z`` (ny, nx) its vertices; MuJoCo splits cell (i, j) along its diagonal from node
    (i, j) to node (i + 1, j + 1), ``mjc_ConvexHField``'s prisms: with (fx, fy) the point's place
    in the cell, the triangle (i, j), (i + 1, j), (i + 1, j + 1) where fx ≥ fy, else (i, j),
    (i, j + 1), (i + 1, j + 1)), the surface the hulls, the victims and the rays meet; and the
    gradient (∂z/∂p, ∂z/∂q) of the grid's bilinear surface there, which is continuous inside a
    cell (a triangle's slope jumps across the diagonal by the cell's twist, which a plane that
    snaps from facet to facet would turn into a kick). Beyond the grid's edge the point is
    clamped to it (the heightfield continues the edge values) and the gradient across the edge
    is 0."""
    ny, nx = z.shape
    c = geom[2]
    x = (p - geom[0]) / c
    y = (q - geom[1]) / c
    i = int(min(max(math.floor(x), 0.0), nx - 2.0))
    j = int(min(max(math.floor(y), 0.0), ny - 2.0))
    fx = min(max(x - i, 0.0), 1.0)
    fy = min(max(y - j, 0.0), 1.0)
    z00, z10, z01, z11 = z[j, i], z[j, i + 1], z[j + 1, i], z[j + 1, i + 1]
    if fx >= fy:
        dx, dy = z10 - z00, z11 - z10
    else:
        dx, dy = z11 - z01, z01 - z00
    h = z00 + fx * dx + fy * dy
    gx = ((1.0 - fy) * (z10 - z00) + fy * (z11 - z01)) / c if 0.0 <= x <= nx - 1.0 else 0.0
    gy = ((1.0 - fx) * (z01 - z00) + fx * (z11 - z10)) / c if 0.0 <= y <= ny - 1.0 else 0.0
    return h, gx, gy


#: Tangent-point refinements of :func:`wheel_planes` (each moves the point to under the
#: wheel along the last plane's normal).
WHEEL_PLANE_ITERATIONS = 2


@njit(cache=True, nogil=True)
def wheel_planes(qpos: FloatArray, mocap_pos: FloatArray, mocap_quat: FloatArray, wp: NDArray[np.int64],
                 offsets: FloatArray, radius: float, z: FloatArray, geom: FloatArray
                 ) -> None:  # pragma: no cover - compiled
    """Each wheel's ground plane onto the terrain heightfield under it (``terrain_collision
    = "wheel_planes"``): per vehicle row of ``wp`` (its free joint's ``qpos`` address, then the
    mocap ids of its four wheel planes), the wheel centre c = x + R(quat) o (``offsets`` (4, 3)
    in the chassis frame) and the plane through the heightfield's surface (:func:`_height_gradient`,
    the grid's nodes ``z``: the surface the hulls, the victims and the rays meet) with the grid's
    bilinear slope, at the point under c along its normal n, (p, q) = c_pq − r n_pq, found by
    :data:`WHEEL_PLANE_ITERATIONS` refinements from the point straight below c: the plane's
    origin ``mocap_pos`` there, on the surface, and ``mocap_quat`` the rotation taking +z to n."""
    for v in range(wp.shape[0]):
        a = wp[v, 0]
        x0, x1 = qpos[a], qpos[a + 1]
        w, i, j, k = qpos[a + 3], qpos[a + 4], qpos[a + 5], qpos[a + 6]
        r00, r01, r02 = 1.0 - 2.0 * (j * j + k * k), 2.0 * (i * j - w * k), 2.0 * (i * k + w * j)
        r10, r11, r12 = 2.0 * (i * j + w * k), 1.0 - 2.0 * (i * i + k * k), 2.0 * (j * k - w * i)
        for e in range(4):
            o0, o1, o2 = offsets[e, 0], offsets[e, 1], offsets[e, 2]
            cp = x0 + r00 * o0 + r01 * o1 + r02 * o2
            cq = x1 + r10 * o0 + r11 * o1 + r12 * o2
            p, q = cp, cq
            h, gx, gy = _height_gradient(z, geom, p, q)
            for _ in range(WHEEL_PLANE_ITERATIONS):
                inv = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
                p, q = cp + radius * gx * inv, cq + radius * gy * inv  # c − r n, n = (−gx, −gy, 1)·inv
                h, gx, gy = _height_gradient(z, geom, p, q)
            inv = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
            nx, ny, nz = -gx * inv, -gy * inv, inv
            s = math.sqrt(2.0 * (1.0 + nz))
            m = wp[v, 1 + e]
            mocap_pos[m, 0], mocap_pos[m, 1], mocap_pos[m, 2] = p, q, h
            mocap_quat[m, 0], mocap_quat[m, 1], mocap_quat[m, 2], mocap_quat[m, 3] = 0.5 * s, -ny / s, nx / s, 0.0


@njit(cache=True, nogil=True)
def surface_speeds(c1_mps: float, c2: float, depth: FloatArray, log_d: FloatArray,
                   out: FloatArray) -> None:  # pragma: no cover - compiled
    """Eq (1) from the depths and their logarithms: ``max(C1 (ln d + C2), 0) · [d > 0]`` into
    ``out`` (:func:`aavsim.world.surface_speed_kernel`, the same operations)."""
    for b in range(depth.shape[0]):
        for j in range(depth.shape[1]):
            w = c1_mps * (log_d[b, j] + c2)
            if w < 0.0:
                w = 0.0
            out[b, j] = w * (1.0 if depth[b, j] > 0.0 else 0.0)


@njit(cache=True, nogil=True, inline="always")
def _py_max(a: float, b: float) -> float:  # pragma: no cover - compiled
    """Python's ``max(a, b)`` for floats (the first unless the second is larger)."""
    return b if b > a else a


@njit(cache=True, nogil=True, inline="always")
def _py_min(a: float, b: float) -> float:  # pragma: no cover - compiled
    """Python's ``min(a, b)`` for floats (the first unless the second is smaller)."""
    return b if b < a else a


#: Columns of the controller's per-period array (``Controller.set_command``).
P_V0, P_AFF, P_VMAX, P_STEER_MAX, P_RATE, P_THETA0, P_DELTA_DIRECT, P_WET, P_MAY_HOLD = range(9)
#: Entries of the gains vector (``Controller.kernel_gains``).
(G_KP, G_KI, G_LIM, G_HEADING, G_VMIN, G_DIRECT, G_BRAKE_V, G_YAW_K, G_MAX_YAW, G_MU, G_SLIP,
 G_RADIUS, G_LENGTH, G_HALF_TRACK, G_K_JET, G_DIFFERENTIAL, G_BRAKE_DECEL, G_STOP_V) = range(18)
#: Columns of the per-vehicle constants (``MujocoTruth``): weight (N), hull linear and quadratic
#: surge drag, mass, feed-forward mass on land and afloat (kg), brake torque (N·m).
V_WEIGHT, V_LIN, V_QUAD, V_MASS, V_MASS_LAND, V_MASS_WATER, V_BRAKE = range(7)
#: Columns of the per-vehicle indices: chassis body, free-joint dof, left/right jet site,
#: left/right front spin dof.
I_BODY, I_DOF, I_JET_L, I_JET_R, I_SPIN_L, I_SPIN_R = range(6)


@njit(cache=True, nogil=True)
def _vehicle_input(xmat: FloatArray, qvel: FloatArray, site_xpos: FloatArray, idx: NDArray[np.int64],
                   wet: bool, cur_x: float, cur_y: float, frac: float, vc: FloatArray, level: float,
                   k_jet: float) -> tuple[float, float, float, float, float, float]:  # pragma: no cover
    """One vehicle's speed along the heading (through the water of current (cur_x, cur_y) m/s when
    ``wet``), heading, yaw rate, known resistance and the jets' submersion under the water level
    ``level`` (m) (``MujocoTruth._control_inputs``, the same operations)."""
    r = xmat[idx[I_BODY]]
    a = idx[I_DOF]
    vx, vy, w0, w1, w2 = qvel[a], qvel[a + 1], qvel[a + 3], qvel[a + 4], qvel[a + 5]
    th = math.atan2(r[3], r[0])
    if wet:  # on the V (cur_x, cur_y) = (0, −w): vx − 0 = vx and vy − (−w) = vy + w, bit for bit
        vx -= cur_x
        vy -= cur_y
    v = vx * math.cos(th) + vy * math.sin(th)
    yaw = r[6] * w0 + r[7] * w1 + r[8] * w2
    resist = vc[V_WEIGHT] * r[6] + frac * (vc[V_LIN] + vc[V_QUAD] * abs(v)) * v
    jl = (level - site_xpos[idx[I_JET_L], 2]) * k_jet + 0.5
    jr = (level - site_xpos[idx[I_JET_R], 2]) * k_jet + 0.5
    return v, th, yaw, resist, _py_min(_py_max(jl, 0.0), 1.0), _py_min(_py_max(jr, 0.0), 1.0)


@njit(cache=True, nogil=True)
def _force(p: FloatArray, g: FloatArray, vc: FloatArray, integral: FloatArray, i: int, t_s: float,
           ki_dt: float, v: float, resist: float) -> tuple[float, bool]:  # pragma: no cover
    """Longitudinal force demand and the brake hold (``Controller._force``)."""
    a_ff = p[P_AFF]
    v_ref_raw = p[P_V0] + a_ff * t_s
    v_ref = _py_min(_py_max(v_ref_raw, 0.0), p[P_VMAX])
    if v_ref_raw != v_ref:
        a_ff = 0.0
    err = v_ref - v
    bv = g[G_BRAKE_V]
    if v_ref < bv and abs(v) < bv and p[P_MAY_HOLD] != 0.0:
        integral[i] = 0.0
        return 0.0, True
    m = vc[V_MASS]
    lim = g[G_LIM]
    x = _py_min(_py_max(integral[i] + ki_dt * m * err, -lim), lim)
    integral[i] = x
    m_eff = vc[V_MASS_WATER] if p[P_WET] != 0.0 else vc[V_MASS_LAND]
    return m_eff * a_ff + m * g[G_KP] * err + x + resist, False


@njit(cache=True, nogil=True)
def _brake(p: FloatArray, g: FloatArray, vc: FloatArray, v: float, resist: float
           ) -> float:  # pragma: no cover - compiled
    """Brake torque capacity per wheel while holding (``Controller._brake``)."""
    full = vc[V_BRAKE]
    if abs(v) < g[G_STOP_V]:
        return full
    push = -resist if v >= 0.0 else resist
    force = vc[V_MASS_LAND] * _py_max(-p[P_AFF], g[G_BRAKE_DECEL]) + push
    return _py_min(_py_max(force * g[G_RADIUS] / 4.0, 0.0), full)


@njit(cache=True, nogil=True)
def _steer(p: FloatArray, g: FloatArray, t_s: float, v: float, heading: float
           ) -> tuple[float, float]:  # pragma: no cover - compiled
    """Bicycle steering angle and commanded turn rate (``Controller._steer``)."""
    if g[G_DIRECT] != 0.0:
        return p[P_DELTA_DIRECT], 0.0
    rate = p[P_RATE]
    e_theta = p[P_THETA0] + rate * t_s - heading
    r_cmd = rate + g[G_HEADING] * (math.pi - (math.pi - e_theta) % (2.0 * math.pi))
    vmin = g[G_VMIN]
    # Rolling backwards (v < −v_min) the bicycle law steers with the signed speed.
    return math.atan(g[G_LENGTH] * r_cmd / (v if v < -vmin else _py_max(v, vmin))), r_cmd


@njit(cache=True, nogil=True)
def _drive_one(g: FloatArray, force_n: float, v: float, load: float, spin: float
               ) -> float:  # pragma: no cover - compiled
    """One driven wheel's torque (``Controller._drive``)."""
    r = g[G_RADIUS]
    cap = g[G_MU] * load * r
    tau = _py_min(_py_max(force_n * r, -cap), cap)
    slip = spin * r - v
    if tau * slip > 0.0 and abs(slip) > g[G_SLIP]:
        tau = 0.0
    return tau


@njit(cache=True, nogil=True)
def control_update(xmat: FloatArray, qvel: FloatArray, site_xpos: FloatArray, ctrl: FloatArray,
                   frictionloss: FloatArray, idx: NDArray[np.int64], wet: NDArray[np.bool_],
                   centre_current: FloatArray, fraction: FloatArray, wheel_loads: FloatArray,
                   vconst: FloatArray, period: FloatArray, integral: FloatArray, g: FloatArray,
                   ctrl_ids: NDArray[np.int64], bounds: FloatArray, widths: NDArray[np.int64],
                   brake_ids: NDArray[np.int64], levels: FloatArray, t_s: float, dt_s: float
                   ) -> None:  # pragma: no cover - compiled
    """The measurements and the low-level controller of every vehicle into ``ctrl`` and the
    brakes into ``frictionloss`` (``MujocoTruth._control_inputs`` then ``Controller.update``,
    the same operations in the same order; :mod:`aavsim.physics.control` has the maths).
    ``centre_current`` (N, 2): the current at each hull centre (m/s); ``levels`` (N,): the water
    level each vehicle floats in (m)."""
    n_steer, n_drive, n_thrust, n_brake = widths[0], widths[1], widths[2], widths[3]
    ki_dt = g[G_KI] * dt_s
    row = np.empty(6)
    for i in range(idx.shape[0]):
        vc, p = vconst[i], period[i]
        v, th, yaw, resist, jet_l, jet_r = _vehicle_input(xmat, qvel, site_xpos, idx[i], wet[i],
                                                          centre_current[i, 0], centre_current[i, 1],
                                                          fraction[i], vc, levels[i],
                                                          g[G_K_JET])
        force, holding = _force(p, g, vc, integral, i, t_s, ki_dt, v, resist)
        delta, r_cmd = _steer(p, g, t_s, v, th)
        length, ht = g[G_LENGTH], g[G_HALF_TRACK]
        tan_d = math.tan(_py_min(_py_max(delta, -p[P_STEER_MAX]), p[P_STEER_MAX]))
        row[0] = math.atan2(length * tan_d, length - ht * tan_d)
        row[1] = math.atan2(length * tan_d, length + ht * tan_d)
        k = n_steer
        half = 0.5 * force
        row[k] = _drive_one(g, half, v, wheel_loads[i, 0], qvel[idx[i, I_SPIN_L]])
        row[k + 1] = _drive_one(g, half, v, wheel_loads[i, 1], qvel[idx[i, I_SPIN_R]])
        k += n_drive
        base = 0.5 * force if p[P_WET] != 0.0 else 0.0
        diff = 0.0
        if g[G_DIFFERENTIAL] != 0.0 and base != 0.0:
            diff = _py_min(_py_max(g[G_YAW_K] * (r_cmd - yaw), -g[G_MAX_YAW]), g[G_MAX_YAW])
        row[k] = (base - diff) * jet_l
        row[k + 1] = (base + diff) * jet_r
        for j in range(n_steer + n_drive + n_thrust):
            x, lo, hi = row[j], bounds[i, j, 0], bounds[i, j, 1]
            ctrl[ctrl_ids[i, j]] = lo if x < lo else hi if x > hi else x
        brake = _brake(p, g, vc, v, resist) if holding else 0.0
        for j in range(n_brake):
            frictionloss[brake_ids[i, j]] = brake


@njit(cache=True, nogil=True)
def added_mass_armature(xmat: FloatArray, ids: NDArray[np.int64], scale: FloatArray, am: FloatArray,
                        base: FloatArray, dofs: NDArray[np.int64], armature: FloatArray
                        ) -> None:  # pragma: no cover - compiled
    """Added mass scaled by submersion into the free joints' armature
    (``MujocoTruth._set_added_mass``, the same operations)."""
    for b in range(ids.shape[0]):
        r = xmat[ids[b]]
        cx, cy = r[0], r[3]
        h = cx * cx + cy * cy
        c2 = cx * cx / h if h > 1e-12 else 1.0
        sc, ms, mw = scale[b], am[b, 0], am[b, 1]
        armature[dofs[b, 0]] = base[b, 0] + sc * (ms * c2 + mw * (1.0 - c2))
        armature[dofs[b, 1]] = base[b, 1] + sc * (ms * (1.0 - c2) + mw * c2)
        armature[dofs[b, 2]] = base[b, 2] + sc * am[b, 2]
        armature[dofs[b, 3]] = base[b, 3] + sc * am[b, 3]


@njit(cache=True, nogil=True)
def _accel_peak(qacc: FloatArray, lin: NDArray[np.int64]) -> float:  # pragma: no cover - compiled
    """Largest |a|² over the vehicles of the linear free-joint accelerations ``qacc[lin[i]]``
    (``(a_x² + a_y²) + a_z²``, numpy's order for a sum over three)."""
    best = 0.0
    for i in range(lin.shape[0]):
        ax, ay, az = qacc[lin[i, 0]], qacc[lin[i, 1]], qacc[lin[i, 2]]
        a2 = (ax * ax + ay * ay) + az * az
        if a2 > best or i == 0:
            best = a2
    return best


@njit(cache=True, nogil=True)
def step_peaks(efc_force: FloatArray, nefc: int, ncon: int, qacc: FloatArray, lin: NDArray[np.int64],
               settle: NDArray[np.int64], peaks: FloatArray) -> int:  # pragma: no cover - compiled
    """The per-step peak read (elliptic cones). Updates the chassis acceleration peak
    ``peaks[1]`` (|a|, m/s²) and ``peaks[2]`` (its square) of the vehicles ``lin`` and the
    rebound peak ``peaks[3]`` (|a|²) of the vehicles ``settle`` in place. Returns bit 0 set when
    they changed, bit 1 set when the largest constraint force passes the contact-force peak
    ``peaks[0]`` (it bounds every contact's normal force, the first row of the contact's
    constraint), so that the caller reads the contacts."""
    flags = 0
    if settle.shape[0]:
        s2 = _accel_peak(qacc, settle)
        if s2 > peaks[3]:
            peaks[3] = s2
    if lin.shape[0]:
        a2 = _accel_peak(qacc, lin)
        if a2 > peaks[2]:
            peaks[2] = a2
            peaks[1] = math.sqrt(a2)
            flags = 1
    if ncon == 0 or nefc == 0:
        return flags
    top = efc_force[0]
    for j in range(1, nefc):
        if efc_force[j] > top:
            top = efc_force[j]
    return flags | 2 if top > peaks[0] else flags


@intrinsic
def _f64_ptr(typingctx: object, addr: types.Integer) -> object:  # pragma: no cover - compiled
    """``(double *) addr``."""
    def codegen(context: Any, builder: ir.IRBuilder, sig: object, args: list[ir.Value]) -> ir.Value:
        return builder.inttoptr(args[0], ir.DoubleType().as_pointer())
    return types.CPointer(types.float64)(types.intp), codegen


@intrinsic
def _load_i32(typingctx: object, addr: types.Integer) -> object:  # pragma: no cover - compiled
    """``*(int *) addr``."""
    def codegen(context: Any, builder: ir.IRBuilder, sig: object, args: list[ir.Value]) -> ir.Value:
        return builder.sext(builder.load(builder.inttoptr(args[0], ir.IntType(32).as_pointer())), ir.IntType(64))
    return types.int64(types.intp), codegen


@intrinsic
def _load_ptr(typingctx: object, addr: types.Integer) -> object:  # pragma: no cover - compiled
    """``*(intptr_t *) addr``."""
    def codegen(context: Any, builder: ir.IRBuilder, sig: object, args: list[ir.Value]) -> ir.Value:
        return builder.load(builder.inttoptr(args[0], ir.IntType(64).as_pointer()))
    return types.int64(types.intp), codegen


@intrinsic
def _call_mj_step(typingctx: object, fn: types.Integer, m: types.Integer,
                  d: types.Integer) -> object:  # pragma: no cover - compiled
    """``((void (*)(const mjModel *, mjData *)) fn)(m, d)``: the C ``mj_step`` at address ``fn``."""
    def codegen(context: Any, builder: ir.IRBuilder, sig: object, args: list[ir.Value]) -> ir.Value:
        vp = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [vp, vp])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], vp), builder.inttoptr(args[2], vp)])
        return context.get_dummy_value()
    return types.none(types.intp, types.intp, types.intp), codegen


@intrinsic
def _i32_ptr(typingctx: object, addr: types.Integer) -> object:  # pragma: no cover - compiled
    """``(int *) addr``."""
    def codegen(context: Any, builder: ir.IRBuilder, sig: object, args: list[ir.Value]) -> ir.Value:
        return builder.inttoptr(args[0], ir.IntType(32).as_pointer())
    return types.CPointer(types.int32)(types.intp), codegen


@njit("void(int32[:, :], int64, int64[::1], float64[::1], int64[:, ::1], int64[::1])", cache=True, nogil=True)
def cut_unloaded_drive(geom: NDArray[np.int32], ncon: int, slot: NDArray[np.int64], ctrl: FloatArray,
                       drive: NDArray[np.int64], loaded: NDArray[np.int64]) -> None:  # pragma: no cover
    """After a physics step: the drive torque of every driven wheel that touches nothing (none of
    the first ``ncon`` contacts has its geom, ``slot[g]`` its wheel slot) set to 0 in ``ctrl``
    until the next control update writes it (``drive`` rows: wheel slot, drive actuator;
    ``loaded``: scratch, one per slot). Nothing to do while no driven wheel has a torque."""
    on = False
    for k in range(drive.shape[0]):
        if ctrl[drive[k, 1]] != 0.0:
            on = True
    if not on:
        return
    loaded[:] = 0
    for i in range(ncon):
        s = max(slot[geom[i, 0]], slot[geom[i, 1]])
        if s >= 0:
            loaded[s] = 1
    for k in range(drive.shape[0]):
        if loaded[drive[k, 0]] == 0:
            ctrl[drive[k, 1]] = 0.0


@njit(cache=True, nogil=True)  # as the bindings' mj_step: other threads run meanwhile
def steps_with_peaks(addr: NDArray[np.int64], n: int, read_last: bool, qacc: FloatArray,
                     lin: NDArray[np.int64], settle: NDArray[np.int64], peaks: FloatArray, near: bool,
                     fender_of: NDArray[np.int64], strike_of: NDArray[np.int64],
                     planes: tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64], FloatArray, float,
                                   FloatArray, FloatArray],
                     cut: tuple[FloatArray, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]
                     ) -> tuple[int, int]:  # pragma: no cover - compiled
    """Up to ``n`` physics steps by the C ``mj_step``, each followed by :func:`step_peaks` (but the
    ``n``-th when not ``read_last``), as the MuJoCo world's Python loop does them
    (:mod:`aavsim.physics._rawstep`: ``addr`` holds ``mj_step``, the model, the data and the
    offsets it reads). Stops after the step whose largest constraint force passes the
    contact-force peak (bit 1 of :func:`step_peaks`), for the caller's contact read, and, when
    two vehicles are ``near``, after a step with touching fenders (:func:`fenders_touch`, bit 2;
    its peaks not read: the caller reads that step as the Python loop does), and after a step in
    which a hull touches the terrain or a victim (:func:`hull_strikes` on ``strike_of``, bit 3;
    its peaks read, the caller reads the strike). Returns (steps made, the flags or-ed over them).
    ``planes``: the arguments of :func:`wheel_planes`, which places the wheels' ground planes
    before every step when its ``wp`` has rows; ``cut``: those of
    :func:`cut_unloaded_drive` (ctrl, slot, drive, loaded), made after every step."""
    fn, m, d = addr[0], addr[1], addr[2]
    flags = 0
    qpos, mocap_pos, mocap_quat, wp, offsets, radius, z, grid_geom = planes
    ctrl, slot, drive, loaded = cut
    for k in range(n):
        if wp.shape[0]:
            wheel_planes(qpos, mocap_pos, mocap_quat, wp, offsets, radius, z, grid_geom)
        _call_mj_step(fn, m, d)
        ncon = _load_i32(d + addr[3])
        geom = carray(_i32_ptr(_load_ptr(d + addr[6]) + addr[7]), (ncon, addr[8] // 4))
        if drive.shape[0]:
            cut_unloaded_drive(geom, ncon, slot, ctrl, drive, loaded)
        if k == n - 1 and not read_last:
            return n, flags
        if near and ncon:
            if fenders_touch(geom, ncon, fender_of):
                return k + 1, flags | 4
        nefc = _load_i32(d + addr[4])
        efc = carray(_f64_ptr(_load_ptr(d + addr[5])), (nefc,))
        f = step_peaks(efc, nefc, ncon, qacc, lin, settle, peaks)
        if ncon and hull_strikes(geom, ncon, strike_of):
            f |= 8
        flags |= f
        if f & 10:
            return k + 1, flags
    return n, flags


#: The contact fields are strided views into MuJoCo's contact structs (layout "A"), except with
#: at most one contact (contiguous): one explicit signature serves both, without a second
#: compilation.
_CONTACT_LOADS_SIG = ("Tuple((int64, boolean))(float64[::1], int32[:], int32[:, :], int64, int64[::1], "
                      "float64[::1], float64[::1], int64[:, ::1], int64[:, ::1], float64[::1])")


@njit(_CONTACT_LOADS_SIG, cache=True, nogil=True)
def contact_loads(efc_force: FloatArray, efc_address: NDArray[np.int32], geom: NDArray[np.int32],
                  ncon: int, slot: NDArray[np.int64], loads: FloatArray, qacc: FloatArray,
                  lin: NDArray[np.int64], settle: NDArray[np.int64], peaks: FloatArray
                  ) -> tuple[int, bool]:  # pragma: no cover
    """The per-update read (elliptic cones): every wheel's summed contact normal load into
    ``loads`` (flat, slot 4·i + w, summed in contact order) and the peaks updated in place
    (``peaks[0]`` contact force, ``peaks[1]`` |a| and ``peaks[2]`` = ``peaks[1]²``, as
    ``ContactMonitor.sample`` sets them). Returns the index of the contact that set a new force
    peak (−1: none) and whether the acceleration peak changed."""
    loads[:] = 0.0
    best, top = -1, 0.0
    for i in range(ncon):
        f = efc_force[efc_address[i]]
        s = max(slot[geom[i, 0]], slot[geom[i, 1]])
        if s >= 0:
            loads[s] += f
        if best < 0 or f > top:
            best, top = i, f
    new = -1
    if best >= 0 and top > peaks[0]:
        peaks[0] = top
        new = best
    changed = False
    if settle.shape[0]:
        s2 = _accel_peak(qacc, settle)
        if s2 > peaks[3]:
            peaks[3] = s2
    if lin.shape[0]:
        a = math.sqrt(_accel_peak(qacc, lin))
        if a > peaks[1]:
            peaks[1] = a
            peaks[2] = a * a
            changed = True
    return new, changed


@njit(cache=True, nogil=True)
def update_reads(qvel: FloatArray, lin_flat: NDArray[np.int64], vel_prev: FloatArray, window: FloatArray,
                 interval_s: float, xpos: FloatArray, bodies: NDArray[np.int64], pairs: NDArray[np.int64],
                 reach_m: float) -> bool:  # pragma: no cover - compiled
    """``ContactMonitor.after_update`` (its ``_sample_window`` and ``_vehicles_near``, the same
    operations): the largest a_W = |v(t) − v(t − W)| / W over the chassis into ``window[0]``
    when larger (W = ``interval_s``), this update's chassis velocities into ``vel_prev``, and
    whether two vehicles (``pairs``, rows i < j; none: False) are within ``reach_m`` less twice
    their relative travel over an update in the horizontal plane."""
    dv2 = 0.0
    for k in range(0, lin_flat.shape[0], 3):
        a = qvel[lin_flat[k]] - vel_prev[k]
        b = qvel[lin_flat[k + 1]] - vel_prev[k + 1]
        c = qvel[lin_flat[k + 2]] - vel_prev[k + 2]
        dv2 = max(dv2, a * a + b * b + c * c)
        vel_prev[k], vel_prev[k + 1], vel_prev[k + 2] = qvel[lin_flat[k]], qvel[lin_flat[k + 1]], qvel[lin_flat[k + 2]]
    if lin_flat.shape[0]:
        a_w = math.sqrt(dv2) / interval_s
        if a_w > window[0]:
            window[0] = a_w
    travel = 2.0 * interval_s
    for p in range(pairs.shape[0]):
        i, j = pairs[p, 0], pairs[p, 1]
        dvx, dvy = vel_prev[3 * i] - vel_prev[3 * j], vel_prev[3 * i + 1] - vel_prev[3 * j + 1]
        gap = math.hypot(xpos[bodies[i], 0] - xpos[bodies[j], 0], xpos[bodies[i], 1] - xpos[bodies[j], 1])
        if gap - travel * math.hypot(dvx, dvy) < reach_m:
            return True
    return False


@njit("boolean(int32[:, :], int64, int64[::1])", cache=True, nogil=True)
def fenders_touch(geom: NDArray[np.int32], ncon: int, fender_of: NDArray[np.int64]) -> bool:  # pragma: no cover
    """Whether any of the first ``ncon`` contacts is between two vehicles' fenders
    (``fender_of[g]`` ≥ 0: geom ``g`` is the fender of that vehicle): the test made after every
    physics step while two vehicles may touch, before the Python read of the touching pairs."""
    for i in range(ncon):
        if fender_of[geom[i, 0]] >= 0 and fender_of[geom[i, 1]] >= 0:
            return True
    return False


#: ``strike_of`` codes of :func:`hull_strikes`: a terrain geom (the heightfield or the V's planes)
#: and a victim's.
STRIKE_TERRAIN, STRIKE_VICTIM = -2, -3


@njit("boolean(int32[:, :], int64, int64[::1])", cache=True, nogil=True)
def hull_strikes(geom: NDArray[np.int32], ncon: int, strike_of: NDArray[np.int64]) -> bool:  # pragma: no cover
    """Whether any of the first ``ncon`` contacts is a hull's with the terrain or a victim
    (``strike_of[g]``: the vehicle's index for its hull geom, ``STRIKE_TERRAIN`` or
    ``STRIKE_VICTIM`` for a terrain or victim geom, −1 for any other): the test made after every
    physics step, before the Python read of the strike (``ContactMonitor._read_strikes``)."""
    for i in range(ncon):
        a, b = strike_of[geom[i, 0]], strike_of[geom[i, 1]]
        if (a >= 0 and b <= STRIKE_TERRAIN) or (b >= 0 and a <= STRIKE_TERRAIN):
            return True
    return False


@njit(cache=True, nogil=True)
def state_check(warn_number: NDArray[np.int32], warn_ids: NDArray[np.int64], qpos: FloatArray,
                qvel: FloatArray) -> int:  # pragma: no cover - compiled
    """0 when the state is sane; 1 when a fatal MuJoCo warning was counted (``warn_number`` at
    ``warn_ids``); 2 when ``Σ qpos + Σ qvel`` is not finite (a NaN or infinity anywhere)."""
    for w in warn_ids:
        if warn_number[w] != 0:
            return 1
    s1 = 0.0
    for x in qpos:
        s1 += x
    s2 = 0.0
    for x in qvel:
        s2 += x
    return 0 if math.isfinite(s1 + s2) else 2


# -- one compiled call per period ------------------------------------------------------------
#: Why :func:`period_updates` stopped (its second return value): every update done; in update
#: u's physics steps, after a step whose contacts Python reads (a new contact-force bound, or
#: touching fenders); after u's steps, fenders touching at its last (Python makes its reads); u
#: done, but Python must finish it (a new contact-force peak's body name, a rebound to end, or
#: a state check that failed).
PERIOD_DONE, STOP_IN_STEPS, STOP_BEFORE_READS, STOP_AFTER_UPDATE = range(4)


@njit(cache=True, nogil=True)
def _water_update(wa: Any, level: float, rise_par: FloatArray) -> None:  # pragma: no cover - compiled
    """``WaterForces._run`` (the same kernels, in the same order) from the tuple ``wa`` built by
    ``WaterForces.kernel_args``: the wrenches into ``xfrc_applied``, the level, current and
    submersion of each body into the water model's arrays."""
    (ids, xpos, xmat, xipos, qvel, center, station_m, slope_w, slope_e, multi, layers, ggeom, grid,
     depth, log_d, w_all, tan, levels, ground, c1, c2, centre, centre_speed, centre_current) = wa[0]
    (consts, dof, enabled, loss, box, vel, acc, stations, lead_s, rhog, rho, xfrc, frac, scale) = wa[1]
    if grid:
        hull_depths_grid(ids, xpos, xmat, center, station_m, multi, layers, ggeom, level, depth, log_d, tan,
                         levels, ground)
    else:
        hull_depths(ids, xpos, xmat, center, station_m, slope_w, slope_e, level, depth, log_d)
        levels[:] = level
    surface_speeds(c1, c2, depth, log_d, w_all)
    for b in range(ids.shape[0]):
        w = w_all[b, centre]
        centre_speed[b] = w
        if grid:
            centre_current[b, 0] = tan[b, centre, 0] * w
            centre_current[b, 1] = tan[b, centre, 1] * w
        else:
            centre_current[b, 1] = -w
    water_wrenches(consts, ids, dof, xpos, xmat, xipos, qvel, enabled, loss, box, vel, acc, w_all, multi,
                   stations, centre, levels, lead_s, rhog, rho, xfrc, frac, scale, rise_par, ground, tan)


@njit(cache=True, nogil=True)
def _control_and_mass(ca: Any, t_s: float, dt_s: float) -> None:  # pragma: no cover - compiled
    """``MujocoTruth._update_compiled`` (:func:`control_update`, :func:`added_mass_armature`)
    from the tuple ``ca`` built by ``MujocoTruth._period_args``."""
    (xmat, qvel, site_xpos, ctrl, frictionloss, idx, wet, centre_current, fraction, wheel_loads, vconst,
     period, integral, g, ctrl_ids, bounds, widths, brake_ids, levels) = ca[0]
    ids, scale, am, base, dofs, armature = ca[1]
    control_update(xmat, qvel, site_xpos, ctrl, frictionloss, idx, wet, centre_current, fraction, wheel_loads,
                   vconst, period, integral, g, ctrl_ids, bounds, widths, brake_ids, levels, t_s, dt_s)
    added_mass_armature(xmat, ids, scale, am, base, dofs, armature)


@njit(cache=True, nogil=True)
def _update_reads_of(addr: NDArray[np.int64], sa: Any, near: bool) -> tuple[int, int, bool]:  # pragma: no cover
    """The reads after an update's last physics step (``ContactMonitor.sample_compiled`` without
    its touching pairs): (the stop code, the contact of a new force peak or −1, whether two
    vehicles are near now). Stops before the reads when two ``near`` vehicles' fenders touch."""
    (qacc, own, settle, peaks, fender_of, slot, loads, qvel, lin_flat, vel_prev, window, interval, xpos,
     bodies, pairs, reach, vv, warn_number, warn_ids, qpos, strike_of) = sa
    d = addr[2]
    ncon = _load_i32(d + addr[3])
    nefc = _load_i32(d + addr[4])
    con = _load_ptr(d + addr[6])
    geom = carray(_i32_ptr(con + addr[7]), (ncon, addr[8] // 4))
    if near and ncon and fenders_touch(geom, ncon, fender_of):
        return STOP_BEFORE_READS, -1, near
    efc_adr = carray(_i32_ptr(con + addr[9]), (ncon, addr[8] // 4))[:, 0]
    efc = carray(_f64_ptr(_load_ptr(d + addr[5])), (nefc,))
    k, _ = contact_loads(efc, efc_adr, geom, ncon, slot, loads, qacc, own, settle, peaks)
    now = update_reads(qvel, lin_flat, vel_prev, window, interval, xpos, bodies, pairs, reach)
    if vv:
        near = now
    strike = ncon > 0 and hull_strikes(geom, ncon, strike_of)
    stop = k >= 0 or settle.shape[0] > 0 or strike or state_check(warn_number, warn_ids, qpos, qvel) != 0
    return STOP_AFTER_UPDATE if stop else PERIOD_DONE, k, near


@njit(cache=True, nogil=True)
def period_updates(addr: NDArray[np.int64], wa: Any, ca: Any, sa: Any, steps: Any, pa: Any, u_start: int,
                   near_io: NDArray[np.bool_]) -> tuple[int, int, int, int, int]:  # pragma: no cover - compiled
    """The control updates ``u_start``… of a period (``MujocoTruth._step_updates``' loop with no
    observer callback, the same operations in the same order): per update the river level and
    its rate at the hold's middle, the surface plane at its end, the victims' water velocity,
    the water forces (:func:`_water_update`), the controller and the added mass
    (:func:`_control_and_mass`), the parked victims' wrenches, the physics steps and their peak
    reads (:func:`steps_with_peaks`) and the update's reads (:func:`_update_reads_of`).
    ``near_io[0]``: whether two vehicles may touch, read and written. Returns (the update it
    stopped in or the number of updates, the stop code (:data:`PERIOD_DONE`…), the steps made
    in that update, their flags, the contact of a new force peak or −1)."""
    (turb, vel, nv, parked, park_wrench, mocap_pos, water_mocap, d_start, d_end, rate_before, rate, dt_update,
     hold, n_updates, slope_w, slope_e) = pa
    qacc, own, settle, peaks, fender_of, strike_of = sa[0], sa[1], sa[2], sa[3], sa[4], sa[20]
    planes, cut = steps
    xfrc = wa[1][11]
    rise_par = np.array([0.0, 0.0, slope_w, slope_e])
    near = near_io[0]
    for u in range(u_start, n_updates):
        rise_par[0] = 0.5 * (rate_before + rate) if u == 0 else rate
        rise_par[1] = (rate - rate_before) / dt_update if u == 0 else 0.0
        level = d_start + (d_end - d_start) * (u + 0.5) / n_updates
        mocap_pos[water_mocap, 2] = d_start + (d_end - d_start) * (u + 1) / n_updates
        for j in range(turb.shape[1]):
            vel[nv + j, 0] = turb[u, j, 0]
            vel[nv + j, 1] = turb[u, j, 1]
        _water_update(wa, level, rise_par)
        _control_and_mass(ca, u * dt_update, dt_update)
        for j in range(parked.shape[0]):
            xfrc[parked[j], :] = park_wrench[j, :]
        done, flags = steps_with_peaks(addr, hold, False, qacc, own, settle, peaks, near, fender_of, strike_of,
                                       planes, cut)
        if flags & 14:
            near_io[0] = near
            return u, STOP_IN_STEPS, done, flags, -1
        stop, k, near = _update_reads_of(addr, sa, near)
        near_io[0] = near
        if stop != PERIOD_DONE:
            return u, stop, done, flags, k
    return n_updates, PERIOD_DONE, 0, 0, -1


@njit(cache=True, nogil=True)
def planar_state(xpos: FloatArray, xmat: FloatArray, qvel: FloatArray, bodies: NDArray[np.int64],
                 lin: NDArray[np.int64], slope_w: float, slope_e: float, d_ref: float, c1: float, c2: float
                 ) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:  # pragma: no cover - compiled
    """``MujocoTruth._planar`` on the V (the same operations as its numpy calls, element by
    element: :func:`aavsim.world.river_depth`, :func:`aavsim.world.current_of_depth`,
    :func:`aavsim.physics.control.measured_speed`; numpy's ``maximum`` keeps a NaN and gives its
    second argument on a tie, and its
    ``sin``/``cos`` and :mod:`aavsim.fmath`'s ``log``/``arctan2`` are the C library's): each
    vehicle's chassis position (N, 3), heading, speed along it (through the water of current
    (0, −w) when wet) and whether it is wet."""
    n = bodies.shape[0]
    pos, heading, v, wet = np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n, dtype=np.bool_)
    for i in range(n):
        b = bodies[i]
        pos[i, 0], pos[i, 1], pos[i, 2] = xpos[b, 0], xpos[b, 1], xpos[b, 2]
        th = math.atan2(xmat[b, 3], xmat[b, 0])
        p = xpos[b, 0]
        z = -slope_w * p if p < 0.0 else slope_e * p
        d = d_ref - z
        # numpy's maximum(a, b): a where a > b or a is NaN, else b (the second on a tie: ±0)
        depth = 0.0 if 0.0 > d else d
        w = c1 * (math.log(depth if depth > 1e-300 or depth != depth else 1e-300) + c2)
        w = w if w > 0.0 or w != w else 0.0
        w = w * (1.0 if depth > 0.0 else 0.0)
        wet[i] = depth > 0.0
        vy = qvel[lin[i, 1]] - (-w if wet[i] else 0.0)
        v[i] = (qvel[lin[i, 0]] - 0.0) * math.cos(th) + vy * math.sin(th)
        heading[i] = th
    return pos, heading, v, wet


@njit(cache=True, nogil=True)
def sight_split_planes(xpos: FloatArray, xmat: FloatArray, bodies: NDArray[np.int64], half_z: FloatArray,
                       targets: NDArray[np.int64], level: float, slope_w: float, slope_e: float, tolerance: float,
                       n_vehicles: int) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:  # pragma: no cover
    """``MujocoTruth.sight_split`` on the V's two planes (its ``_victim_tops`` and the analytic
    line of sight, the same operations): (N, K) whether each vehicle's line to the top of victim
    ``targets[k]`` is clear (the top not under the terrain, whichever the vehicle) and (K,)
    whether that top is within ``tolerance`` of the surface ``level`` (m).

    Raises:
        IndexError: a target that is no victim of the scene."""
    k_n = targets.shape[0]
    clear, surfaced = np.empty((n_vehicles, k_n), dtype=np.bool_), np.empty(k_n, dtype=np.bool_)
    for k in range(k_n):
        j = targets[k]
        if j < 0 or j >= bodies.shape[0]:
            raise IndexError("victim index out of range")
        b, h = bodies[j], half_z[j]
        p = xpos[b, 0] + xmat[b, 2] * h  # the top of the box: along the body z axis
        z = xpos[b, 2] + xmat[b, 8] * h
        ground = -slope_w * p if p < 0.0 else slope_e * p
        surfaced[k] = z >= level - tolerance
        for i in range(n_vehicles):
            clear[i, k] = z >= ground
    return clear, surfaced


@njit(cache=True, nogil=True, inline="always")
def _np_clip(x: float, lo: float, hi: float) -> float:  # pragma: no cover - compiled
    """numpy's ``clip`` of an array against array bounds, for one element: the bound on a tie
    (``clip(−0.0, 0.0, …)`` is +0.0), a NaN kept."""
    m = x if x > lo or x != x else lo
    return m if m < hi or m != m else hi


@njit(cache=True, nogil=True)
def period_command(controls: FloatArray, v: FloatArray, theta: FloatArray, wet: NDArray[np.bool_],
                   limits: FloatArray, model_step_s: float, turn_gain: float, period_s: float,
                   out: FloatArray) -> None:  # pragma: no cover - compiled
    """``Controller.set_command``'s per-period values into ``out`` (N, 9) (columns ``P_V0``…),
    the same operations as its numpy calls element by element (:func:`aavsim.world.medium_bounds`,
    :func:`aavsim.world.clip_controls`, :func:`aavsim.world.heading_change`; numpy's ``sin``
    and ``cos`` are the C library's): the planner's (f, φ) clipped to the medium's box
    (``limits`` (2, 3): land, water), the measured speed ``v`` clipped to [0, v_max], the
    heading ``theta`` and the medium ``wet``; ``model_step_s`` and ``turn_gain`` the kinematic
    model's T and turn gain, ``period_s`` the period."""
    for i in range(controls.shape[0]):
        b = limits[1] if wet[i] else limits[0]
        f = _np_clip(controls[i, 0], -b[0], b[0])
        phi = _np_clip(controls[i, 1], -b[1], b[1])
        a_ff = f * math.cos(phi)
        v0 = _np_clip(v[i], 0.0, b[2])
        tcos = model_step_s * math.cos(phi)
        raw = v0 + f * tcos
        f_applied = -v0 / tcos if raw < 0.0 else f
        out[i, P_V0], out[i, P_AFF], out[i, P_VMAX], out[i, P_STEER_MAX] = v0, a_ff, b[2], b[1]
        out[i, P_RATE] = -turn_gain * f_applied * math.sin(phi) / period_s
        out[i, P_THETA0], out[i, P_DELTA_DIRECT] = theta[i], -phi
        out[i, P_WET] = 1.0 if wet[i] else 0.0
        out[i, P_MAY_HOLD] = 1.0 if a_ff <= 0.0 and not wet[i] else 0.0

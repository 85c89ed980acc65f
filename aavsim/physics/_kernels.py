"""Compiled per-update kernels of the MuJoCo world (numba, ``nopython`` mode, IEEE arithmetic).

The water forces of every floating body are computed here in one call per control update
instead of per body in Python: the same formulas as the scalar reference
(:meth:`aavsim.physics.water.WaterForces.compute_scalar`), operation for operation and in the
same order, so the results are bit-identical (no ``fastmath``: numba compiles without
reassociation or fused multiply–add; ``tests/test_water.py`` checks equality on random states).
The maths is documented in :mod:`aavsim.physics.water`.

The kernels are compiled on first use and cached on disk (``cache=True``); a fresh cache costs
a few seconds once per installation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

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
    t = c - e0
    if t > 0.0:
        t3 = -t * t * t
        vol += t3
        m0 += t3
        tm += t3 * t
    t = c - e1
    if t > 0.0:
        t3 = -t * t * t
        vol += t3
        m1 += t3
        tm += t3 * t
    t = c - e0 - e1
    if t > 0.0:
        t3 = t * t * t
        vol += t3
        m0 += t3
        m1 += t3
        tm += t3 * t
    t = c - e2
    if t > 0.0:
        t3 = -t * t * t
        vol += t3
        m2 += t3
        tm += t3 * t
    t = c - e0 - e2
    if t > 0.0:
        t3 = t * t * t
        vol += t3
        m0 += t3
        m2 += t3
        tm += t3 * t
    t = c - e1 - e2
    if t > 0.0:
        t3 = t * t * t
        vol += t3
        m1 += t3
        m2 += t3
        tm += t3 * t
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
          w0: float, w1: float, w2: float, out: FloatArray) -> None:  # pragma: no cover - compiled
    """Drag over the ``nk`` current stations and the rotational damping, world force and torque
    about the CoM into ``out[:6]`` (``WaterForces._drag``)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]
    h0, l0, l1, l2, q0, q1, q2 = k[0], k[7], k[8], k[9], k[10], k[11], k[12]
    fs = f / nk
    fx = fy = fz = tx = ty = tz = 0.0
    for j in range(nk):
        vy = v1 + w_cur[j]
        u0 = r00 * v0 + r10 * vy + r20 * v2
        u1 = r01 * v0 + r11 * vy + r21 * v2
        u2 = r02 * v0 + r12 * vy + r22 * v2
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
def water_wrenches(consts: FloatArray, ids: NDArray[np.int64], dof: NDArray[np.int64],
                   xpos: FloatArray, xmat: FloatArray, xipos: FloatArray, qvel: FloatArray,
                   enabled: NDArray[np.bool_], loss_m3: FloatArray, box_m3: FloatArray,
                   vel: FloatArray, acc: FloatArray, w_all: FloatArray, multi: NDArray[np.bool_],
                   stations: FloatArray, centre: int, level: float, lead_s: float, rhog: float,
                   rho: float, xfrc: FloatArray, frac: FloatArray, scale: FloatArray
                   ) -> None:  # pragma: no cover - compiled
    """Every floating body's world wrench about its CoM into ``xfrc[ids[b]]`` (``xfrc_applied``),
    its submersion fraction into ``frac[b]`` and added-mass scale into ``scale[b]``
    (``WaterForces._body_wrench``, operation for operation)."""
    out = np.zeros(6)
    one = np.zeros(1)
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
            rc0 = r00 * c_0 + r01 * c_1 + r02 * c_2
            rc1 = r10 * c_0 + r11 * c_1 + r12 * c_2
            rc2 = r20 * c_0 + r21 * c_1 + r22 * c_2
            ww0 = r00 * w0 + r01 * w1 + r02 * w2
            ww1 = r10 * w0 + r11 * w1 + r12 * w2
            ww2 = r20 * w0 + r21 * w1 + r22 * w2
            x0, x1, x2 = x0 + rc0, x1 + rc1, x2 + rc2
            v0, v1, v2 = v0 + ww1 * rc2 - ww2 * rc1, v1 + ww2 * rc0 - ww0 * rc2, v2 + ww0 * rc1 - ww1 * rc0
        n0, n1, n2 = r20, r21, r22
        z = x2
        if lead_s != 0.0:
            z = x2 + lead_s * v2
            n0, n1, n2 = (r20 - lead_s * (w1 * r22 - w2 * r21), r21 - lead_s * (w2 * r20 - w0 * r22),
                          r22 - lead_s * (w0 * r21 - w1 * r20))
            inv = 1.0 / math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            n0, n1, n2 = n0 * inv, n1 * inv, n2 * inv
        vol, y0, y1, y2 = submerged_one(h0, h1, h2, n0, n1, n2, level - z)
        if vol == 0.0:
            continue
        f = vol * inv_box
        px = x0 + r00 * y0 + r01 * y1 + r02 * y2
        py = x1 + r10 * y0 + r11 * y1 + r12 * y2
        pz = x2 + r20 * y0 + r21 * y1 + r22 * y2
        com = xipos[ids[b]]
        if multi[b]:
            _drag(k, r, v0 - vel[b, 0], v1 - vel[b, 1], v2, f, w_all[b], w_all.shape[1], stations,
                  px - com[0], py - com[1], pz - com[2], w0, w1, w2, out)
        else:
            one[0] = w_all[b, centre]
            _drag(k, r, v0 - vel[b, 0], v1 - vel[b, 1], v2, f, one, 1, stations,
                  px - com[0], py - com[1], pz - com[2], w0, w1, w2, out)
        fx, fy, fz, tx, ty, tz = out[0], out[1], out[2], out[3], out[4], out[5]
        fb = rhog * vol * (1.0 - loss_m3[b] / box_m3[b])
        sc = min(1.0, vol * k[19])
        fk = (rho * vol + sc * k[20])
        ex2, ex3 = acc[b, 0], acc[b, 1]
        fx += fk * ex2
        fy += fk * ex3
        fz += fb
        ax, ay = px - com[0], py - com[1]
        tx += ay * fb
        ty -= ax * fb
        tx -= (pz - com[2]) * fk * ex3
        ty += (pz - com[2]) * fk * ex2
        tz += ax * fk * ex3 - ay * fk * ex2
        row[0], row[1], row[2], row[3], row[4], row[5] = fx, fy, fz, tx, ty, tz
        frac[b] = f
        scale[b] = sc


@njit(cache=True, nogil=True)
def hull_depths(ids: NDArray[np.int64], xpos: FloatArray, xmat: FloatArray, center: FloatArray,
                station_m: FloatArray, slope_west: float, slope_east: float, level: float,
                depth: FloatArray, log_arg: FloatArray) -> None:  # pragma: no cover - compiled
    """River depth ``max(0, d_ref − z(p))`` at each hull's current stations into ``depth``
    (B, K) and ``max(depth, 1e-300)`` into ``log_arg`` (the argument of eq (1)'s logarithm,
    which numpy takes so that it is numpy's ``log`` as in :func:`aavsim.world.surface_speed`).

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
            log_arg[b, j] = d if d >= 1e-300 or d != d else 1e-300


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

"""Compiled planner kernels (numba, ``nopython`` mode, IEEE arithmetic, no ``fastmath``).

The planners' hot loops are many numpy calls on small arrays (a few vehicles × a few hundred
candidates × a few steps). These kernels do the same operations in the same order as the numpy
reference that runs when ``planners.objectives.COMPILED`` is false, so plans are bit-identical
(``tests/test_planner_kernels.py`` checks every kernel and whole planning steps):

- rollouts of eqs (19)/(21) (``objectives.candidate_paths``: :func:`rollout_planar`,
  :func:`rollout_q` on the paper's V, :func:`rollout_grid` on a grid terrain, whose bilinear
  lookups are :mod:`aavsim._terrain_kernels`') and eq (18)'s indicator count + distance cost-to-go
  (``objectives.path_objective``: :func:`distance_objective`);
- greedy, eq (22): the target distances, the tie-break keys and the coordinate descent
  (``greedy._candidates``, ``_coordinate_descent``: :func:`greedy_targets`, :func:`greedy_descent`)
  and the refinement grids (:func:`refine_candidates`);
- NBO: the first population's choice, the CEM samples, the polish line search and the
  keep-better selection (``nbo.NBOPlanner``: :func:`first_select`, :func:`cem_candidates`,
  :func:`line_candidates`, :func:`keep_better`), the enumerated assignment tables
  (``assignment``: :func:`table_totals`, :func:`regret_small`) and the pursuit cost-to-go of the
  ``pursuit`` option and the stall escape (``objectives.pursuit_time``: :func:`pursuit_time`,
  ``math.atan2`` and ``math.log`` inside: the C library's, as :mod:`aavsim.fmath`'s).

What makes them the reference's floats:

- the logarithms and the greedy bearings are :mod:`aavsim.fmath`'s (the C library's ``log`` and
  ``atan2`` as numpy ufuncs, the same bits on every CPU; numpy's own differ on AVX-512 machines),
  called between the kernels as numpy's were: a rollout's river speeds need the logs of the depths
  along the path, and the positions p (and with them the depths, the speeds and the headings) do
  not depend on the current, which only shifts q. One kernel rolls out (p, v, θ) and the depths,
  ``fmath.log`` takes the logs of all of them at once, a second kernel adds the current to q;
  likewise ``fmath.arctan2`` gives the greedy bearings between :func:`greedy_targets` and
  :func:`greedy_descent` (both could now move inside the kernels, as the same C functions);
- ``cos``, ``sin``, ``hypot``, ``sqrt`` and float ``%`` are the same in both (checked in the tests);
  sums follow numpy's pairwise summation (:func:`pairwise_sum`), ``np.minimum``/``np.maximum``,
  ``np.clip`` and ``np.argmin`` their NaN rules.

The kernels are compiled on first use and cached on disk (``cache=True``): a fresh cache costs
≈ 13 s CPU once (all planners); afterwards a process pays ≈ 0.05 s per planner the first time it
plans (loading its kernels). This module is imported only then (importing numba costs ≈ 0.3 s,
already paid at mujoco fidelity).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from aavsim._terrain_kernels import bilinear, depth_at

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Objective values within this (m) of each other are ties (as ``planners.greedy.TIE_TOL_M``).
TIE_TOL_M = 1e-9
#: Numpy's pairwise-summation block (``PW_BLOCKSIZE``).
_PW_BLOCK = 128


@njit(cache=True, nogil=True)
def np_max(a: float, b: float) -> float:  # pragma: no cover - compiled
    """``np.maximum(a, b)``: a NaN ``a`` is returned, else the larger (``a`` on equality)."""
    return a if (a >= b or a != a) else b


@njit(cache=True, nogil=True)
def np_min(a: float, b: float) -> float:  # pragma: no cover - compiled
    """``np.minimum(a, b)``: a NaN ``a`` is returned, else the smaller (``a`` on equality)."""
    return a if (a <= b or a != a) else b


@njit(cache=True, nogil=True)
def _block_sum(a: FloatArray, start: int, n: int) -> float:  # pragma: no cover - compiled
    """Numpy's pairwise sum of ``a[start:start + n]`` for n ≤ 128: left to right from −0 below 8
    terms, else eight running sums combined as a tree, then the rest left to right."""
    if n < 8:
        res = -0.0
        for i in range(start, start + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[start], a[start + 1], a[start + 2], a[start + 3]
    r4, r5, r6, r7 = a[start + 4], a[start + 5], a[start + 6], a[start + 7]
    i = 8
    while i < n - (n % 8):
        j = start + i
        r0 += a[j]; r1 += a[j + 1]; r2 += a[j + 2]; r3 += a[j + 3]  # noqa: E702
        r4 += a[j + 4]; r5 += a[j + 5]; r6 += a[j + 6]; r7 += a[j + 7]  # noqa: E702
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[start + i]
        i += 1
    return res


@njit(cache=True, nogil=True)
def pairwise_sum(a: FloatArray, start: int, n: int) -> float:  # pragma: no cover - compiled
    """``a[start:start + n].sum()`` as numpy adds it: blocks of at most 128 (:func:`_block_sum`),
    longer runs split in two (the first half a multiple of 8) and the halves' sums added. The
    recursion runs on an explicit stack (numba's cache does not keep recursive functions)."""
    if n <= _PW_BLOCK:
        return _block_sum(a, start, n)
    starts = np.empty(64, dtype=np.int64)
    sizes = np.empty(64, dtype=np.int64)
    stage = np.zeros(64, dtype=np.int64)
    vals = np.empty(64)
    top, nv = 0, 0
    starts[0], sizes[0] = start, n
    while top >= 0:
        s0, n0 = starts[top], sizes[top]
        if n0 <= _PW_BLOCK:
            vals[nv] = _block_sum(a, s0, n0)
            nv += 1
            top -= 1
            continue
        n2 = n0 // 2
        n2 -= n2 % 8
        if stage[top] == 2:
            vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
            nv -= 1
            top -= 1
            continue
        stage[top] += 1
        first = stage[top] == 1
        top += 1
        starts[top], sizes[top], stage[top] = (s0, n2, 0) if first else (s0 + n2, n0 - n2, 0)
    return vals[0]


@njit(cache=True, nogil=True)
def _depth(kc: FloatArray, p: float, d_ref: float) -> float:  # pragma: no cover - compiled
    """River depth d_ref − z(p) (``aavsim.world.medium_kernel``)."""
    sw, se = kc[0], kc[1]
    if sw == se:
        z = abs(p) * sw
    else:
        z = -sw * p if p < 0.0 else se * p
    return d_ref - z


@njit(cache=True, nogil=True)
def rollout_planar(kc: FloatArray, state0: FloatArray, u: FloatArray, d_ref: float, period: int = 0
                   ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray
                              ]:  # pragma: no cover - compiled
    """East positions, speeds and headings of candidate plans, and the depths along them.

    ``planners.objectives.candidate_paths`` without the current's shift of q: H steps of
    ``aavsim.world.step_normalised_kernel`` under u, then a zero-control move.

    Args:
        kc: the :class:`~aavsim.world.KinematicConstants` as an array (field order).
        state0: (V, 4) start states (p, q, v, θ).
        u: (V, C, H, 2) normalised controls.
        d_ref: nominal reference depth (m).
        period: > 0 when the first steering values repeat with this period over the candidates
            (the greedy's grids): candidate c then reuses cos φ and sin φ of its first move from
            candidate c mod period where the steering is the same bits (the same floats for any
            u; it only saves work).

    Returns:
        p (H+1, V, C) after each move (m); the moves' q increments v T sin θ (H+1, V, C) (m); the
        depths before each move (H+1, V, C) (m) and the same clipped at 10⁻³⁰⁰ (``fmath.log``
        of it is eq (1)'s); the final heading (V, C) (rad) and speed (V, C) (m/s).
    """
    nv, nc, h = u.shape[0], u.shape[1], u.shape[2]
    out = (np.empty((h + 1, nv, nc)), np.empty((h + 1, nv, nc)), np.empty((h + 1, nv, nc)),
           np.empty((h + 1, nv, nc)), np.empty((nv, nc)), np.empty((nv, nc)))
    trig = np.empty((2, max(period, 1)))
    for a in range(nv):
        _rollout_vehicle(kc, state0, u, d_ref, a, period, trig, *out)
    return out


@njit(cache=True, nogil=True)
def _rollout_vehicle(kc: FloatArray, state0: FloatArray, u: FloatArray, d_ref: float, a: int, period: int,
                     trig: FloatArray, P: FloatArray, SQ: FloatArray, DEP: FloatArray, LG: FloatArray,
                     TH: FloatArray, V: FloatArray) -> None:  # pragma: no cover - compiled
    """:func:`rollout_planar` of vehicle a's candidates (``trig``: the first moves' cos φ, sin φ)."""
    nc, h = u.shape[1], u.shape[2]
    T = kc[10]
    # the first move's position and depth are the same for every candidate of a vehicle
    p, v, th = state0[a, 0], state0[a, 2], state0[a, 3]
    d0 = _depth(kc, p, d_ref)
    vT = v * T
    p1, sq1 = p + vT * math.cos(th), vT * math.sin(th)
    for c in range(nc):
        p, v, th = state0[a, 0], state0[a, 2], state0[a, 3]
        prev = d0 > 0.0
        for k in range(h + 1):
            if k == 0:
                d = d0
                P[0, a, c], SQ[0, a, c] = p1, sq1
            else:
                d = _depth(kc, p, d_ref)
                v = _across_bank(kc, v, d > 0.0, prev)
                prev = d > 0.0
                vT = v * T
                P[k, a, c] = p + vT * math.cos(th)
                SQ[k, a, c] = vT * math.sin(th)
            DEP[k, a, c] = d
            LG[k, a, c] = np_max(d, 1e-300)
            if k == h:
                break
            wet = d > 0.0
            f = u[a, c, k, 0] * (kc[5] if wet else kc[4])
            phi = u[a, c, k, 1] * (kc[7] if wet else kc[6])
            if k == 0 and period > 0 and c >= period and _same(u[a, c, 0, 1], u[a, c % period, 0, 1]):
                cos_phi, sin_phi = trig[0, c % period], trig[1, c % period]
            else:
                cos_phi, sin_phi = math.cos(phi), math.sin(phi)
                if k == 0 and c < period:
                    trig[0, c], trig[1, c] = cos_phi, sin_phi
            v, th = _speed_heading(kc, v, th, f, cos_phi, sin_phi, wet)
            p = P[k, a, c]
        TH[a, c] = th
        V[a, c] = v


@njit(cache=True, nogil=True)
def _across_bank(kc: FloatArray, v: float, wet: bool, prev: bool) -> float:  # pragma: no cover - compiled
    """The speed a calibrated belief keeps on the first step in a new medium (kc[18] afloat after
    land, kc[19] on land after water; 1 in the paper's model), ``aavsim.world.across_bank``."""
    if wet == prev:
        return v
    return v * (kc[18] if wet else kc[19])


@njit(cache=True, nogil=True)
def _speed_heading(kc: FloatArray, v: float, th: float, f: float, cos_phi: float, sin_phi: float,
                   wet: bool) -> tuple[float, float]:  # pragma: no cover - compiled
    """Eq (19)'s speed (kept in [0, v_max]) and heading after one move under f (m/s²) and steering
    φ (``aavsim.world.applied_speed``: where the clip at 0 binds, the braking that stops the
    vehicle turns it, not the commanded f), under the planner model's gains
    (``aavsim.world.step_kernel``)."""
    T, gain = kc[10], kc[11]
    tcos = T * cos_phi
    f_applied = -v / tcos if v + f * tcos < 0.0 else f
    # the planner model's achieved acceleration g·f (kc[12:16]) and turn factor (kc[16:18]); all 1
    # in the paper's model, where multiplying by 1.0 changes no bit
    if wet:
        raw = v + f * (kc[13] if f > 0.0 else kc[15]) * tcos
    else:
        raw = v + f * (kc[12] if f > 0.0 else kc[14]) * tcos
    turn = gain * f_applied * sin_phi * (kc[17] if wet else kc[16])
    return np_min(np_max(raw, 0.0), kc[9] if wet else kc[8]), th - turn


@njit(cache=True, nogil=True)
def _surface_speed(c1: float, c2: float, log_d: float, depth: float) -> float:  # pragma: no cover - compiled
    """Eq (1)'s ``w = max(0, C1 (ln d + C2))``, 0 where d ≤ 0, from ``log_d = ln max(d, 10⁻³⁰⁰)``."""
    return np_max(c1 * (log_d + c2), 0.0) * (1.0 if depth > 0.0 else 0.0)


@njit(cache=True, nogil=True)
def _same(x: float, y: float) -> bool:  # pragma: no cover - compiled
    """Whether two floats are the same bits (equal, and of one sign when zero; NaN never)."""
    return x == y and (x != 0.0 or math.copysign(1.0, x) == math.copysign(1.0, y))


@njit(cache=True, nogil=True)
def rollout_q(kc: FloatArray, state0: FloatArray, SQ: FloatArray, DEP: FloatArray, LOG: FloatArray
              ) -> FloatArray:  # pragma: no cover - compiled
    """North positions (H+1, V, C) of :func:`rollout_planar`'s plans: each move adds v T sin θ,
    then the current's −w T with eq (1)'s ``w = max(0, C1 (ln d + C2))`` (0 where d ≤ 0) from
    ``fmath.log`` of the clipped depths, ``LOG``."""
    h1, nv, nc = SQ.shape[0], SQ.shape[1], SQ.shape[2]
    c1, c2, T = kc[2], kc[3], kc[10]
    Q = np.empty((h1, nv, nc))
    for a in range(nv):
        for c in range(nc):
            q = state0[a, 1]
            for k in range(h1):
                w = _surface_speed(c1, c2, LOG[k, a, c], DEP[k, a, c])
                q = q + SQ[k, a, c]
                q -= w * T
                Q[k, a, c] = q
    return Q


@njit(cache=True, nogil=True)
def distance_objective(P: FloatArray, Q: FloatArray, TX: FloatArray, TY: FloatArray, R: FloatArray
                       ) -> FloatArray:  # pragma: no cover - compiled
    """Eq (18)'s J_i with eq (17)'s distance cost-to-go (``path_objective(ectg="distance")``).

    Args:
        P, Q: (H+1, V, C) positions ŝ_1 … ŝ_{H+1} (m).
        TX, TY: (H+2, B, T) nominal target positions ξ̂_0 … ξ̂_{H+1} (m), B = V (row v against
            its own targets) or 1 (every row against the same T targets).
        R: the indicator radius (H+2, B, T), or (1, 1, 1) for one radius (m).

    Returns:
        (V, T, C): Σ_{k=2}^{H+1} 1{‖ŝ_k − ξ̂_k‖ > r_k} + ‖ŝ_{H+1} − ξ̂_{H+1}‖.
    """
    h1, nv, nc = P.shape[0], P.shape[1], P.shape[2]
    nb, nt = TX.shape[1], TX.shape[2]
    one_r = R.shape[0] == 1
    out = np.empty((nv, nt, nc))
    for a in range(nv):
        b = a if nb > 1 else 0
        for t in range(nt):
            for c in range(nc):
                count = 0
                d = 0.0
                for k in range(1, h1):
                    d = np.hypot(P[k, a, c] - TX[k + 1, b, t], Q[k, a, c] - TY[k + 1, b, t])
                    r = R[0, 0, 0] if one_r else R[k + 1, b, t]
                    if d > r:
                        count += 1
                out[a, t, c] = count + d
    return out


@njit(cache=True, nogil=True)
def q_and_distance(kc: FloatArray, state0: FloatArray, SQ: FloatArray, DEP: FloatArray, LOG: FloatArray,
                   P: FloatArray, TX: FloatArray, TY: FloatArray, R: FloatArray
                   ) -> tuple[FloatArray, FloatArray]:  # pragma: no cover - compiled
    """:func:`rollout_q` then :func:`distance_objective`: q (H+1, V, C) and the (V, T, C) objectives."""
    Q = rollout_q(kc, state0, SQ, DEP, LOG)
    return Q, distance_objective(P, Q, TX, TY, R)


@njit(cache=True, nogil=True)
def nearest_targets(px: FloatArray, py: FloatArray, targets: FloatArray
                    ) -> tuple[FloatArray, FloatArray, FloatArray]:  # pragma: no cover - compiled
    """Distances (N, G, M) of positions (N, G) to targets (M, 2) (``greedy.target_distances``)
    and the offsets (y, x) to each position's nearest target (the ``arctan2`` arguments of
    ``greedy._tie_key``)."""
    n, g, m = px.shape[0], px.shape[1], targets.shape[0]
    D = np.empty((n, g, m))
    DY = np.empty((n, g))
    DX = np.empty((n, g))
    for i in range(n):
        for c in range(g):
            x, y = px[i, c], py[i, c]
            best, bv = 0, np.inf
            for j in range(m):
                dx = x - targets[j, 0]
                dy = y - targets[j, 1]
                d = math.sqrt(dx * dx + dy * dy)
                D[i, c, j] = d
                if j == 0 or (bv == bv and (d < bv or d != d)):
                    best, bv = j, d
            DY[i, c] = targets[best, 1] - y
            DX[i, c] = targets[best, 0] - x
    return D, DY, DX


class TieKeys(NamedTuple):
    """The greedy tie-break keys of ``greedy._tie_key``, each computed when first needed.

    Attributes:
        bearing: (N, G) numpy's bearings to each candidate's nearest target (rad).
        th1: (N, G) the candidates' headings θ_{k+1} (rad).
        u: (N, G, 2) the normalised candidates.
        key: (N, G) the keys computed so far; ``have`` (N, G) says which.
    """

    bearing: FloatArray
    th1: FloatArray
    u: FloatArray
    key: FloatArray
    have: NDArray[np.bool_]


@njit(cache=True, nogil=True)
def lazy_tie_keys(bearing: FloatArray, th1: FloatArray, u: FloatArray) -> TieKeys:  # pragma: no cover
    """:class:`TieKeys` with none computed yet."""
    return TieKeys(bearing, th1, u, np.empty(bearing.shape), np.zeros(bearing.shape, dtype=np.bool_))


def known_tie_keys(key: FloatArray) -> TieKeys:
    """:class:`TieKeys` of keys already computed (N, G)."""
    z = np.zeros(key.shape)
    return TieKeys(z, z, np.zeros((*key.shape, 2)), key, np.ones(key.shape, dtype=np.bool_))


@njit(cache=True, nogil=True)
def _tie(t: TieKeys, i: int, c: int) -> float:  # pragma: no cover - compiled
    """Candidate c of vehicle i's key ``|wrap(β − θ₁)| + 10⁻³ |u_φ|`` (computed once)."""
    if not t.have[i, c]:
        err = abs((t.bearing[i, c] - t.th1[i, c] + np.pi) % (2.0 * np.pi) - np.pi)
        t.key[i, c] = err + 1e-3 * abs(t.u[i, c, 1])
        t.have[i, c] = True
    return t.key[i, c]


@njit(cache=True, nogil=True)
def _argmin_tie(obj: FloatArray, t: TieKeys, i: int) -> int:  # pragma: no cover - compiled
    """``greedy._argmin_tie``: among ``obj ≤ min(obj) + tol``, the first least tie key."""
    omin = obj[0]
    for g in range(1, obj.shape[0]):
        omin = np_min(omin, obj[g])
    thr = omin + TIE_TOL_M
    best, bv = 0, np.inf
    for g in range(obj.shape[0]):
        x = _tie(t, i, g) if obj[g] <= thr else np.inf
        if x != x:
            return g
        if x < bv:
            best, bv = g, x
    return best


@njit(cache=True, nogil=True)
def _best_response(D: FloatArray, dmin: FloatArray, idx: IntArray, i: int, m_oth: FloatArray,
                   buf: FloatArray, obj: FloatArray) -> None:  # pragma: no cover - compiled
    """Vehicle i's eq (22) value of each of its candidates, the others' choices fixed, into obj."""
    n, g, m = D.shape[0], D.shape[1], D.shape[2]
    cnt = 0
    for o in range(n):
        if o == i:
            continue
        for j in range(m):
            x = D[o, idx[o], j]
            m_oth[j] = x if cnt == 0 else np_min(m_oth[j], x)
        buf[cnt] = dmin[o, idx[o]]
        cnt += 1
    if cnt == 0:
        m_oth[:] = np.inf
    const = pairwise_sum(buf, 0, cnt) if cnt else 0.0
    for c in range(g):
        if m < 8:  # numpy adds fewer than 8 terms left to right
            closer = -0.0
            for j in range(m):
                closer += np_min(D[i, c, j], m_oth[j])
        else:
            for j in range(m):
                buf[j] = np_min(D[i, c, j], m_oth[j])
            closer = pairwise_sum(buf, 0, m)
        obj[c] = dmin[i, c] + closer + const


@njit(cache=True, nogil=True)
def coordinate_descent(D: FloatArray, dmin: FloatArray, tie: TieKeys, idx0: IntArray, sweeps: int
                       ) -> tuple[IntArray, float]:  # pragma: no cover - compiled
    """``greedy._coordinate_descent``: best responses until every vehicle confirms its choice."""
    n, g, m = D.shape[0], D.shape[1], D.shape[2]
    idx = idx0.copy()
    m_oth = np.empty(m)
    buf = np.empty(max(n, m))
    obj = np.empty(g)
    last_change = -1
    for s in range(sweeps):
        stop = False
        for i in range(n):
            if s and last_change <= s * n + i - n:
                stop = True
                break
            _best_response(D, dmin, idx, i, m_oth, buf, obj)
            best = _argmin_tie(obj, tie, i)
            now = idx[i]
            if obj[best] < obj[now] - TIE_TOL_M or (obj[best] <= obj[now] + TIE_TOL_M
                                                     and _tie(tie, i, best) < _tie(tie, i, now) - 1e-12):
                idx[i] = best
                last_change = s * n + i
        if stop or last_change < s * n:
            break
    return idx, _symmetric(D, idx, buf)


@njit(cache=True, nogil=True)
def _symmetric(D: FloatArray, idx: IntArray, buf: FloatArray) -> float:  # pragma: no cover - compiled
    """Eq (22) of the choice idx: ``cur.min(axis=1).sum() + cur.min(axis=0).sum()``."""
    n, m = D.shape[0], D.shape[2]
    for i in range(n):
        x = D[i, idx[i], 0]
        for j in range(1, m):
            x = np_min(x, D[i, idx[i], j])
        buf[i] = x
    rows = pairwise_sum(buf, 0, n)
    for j in range(m):
        x = D[0, idx[0], j]
        for i in range(1, n):
            x = np_min(x, D[i, idx[i], j])
        buf[j] = x
    return rows + pairwise_sum(buf, 0, m)


@njit(cache=True, nogil=True)
def min_over_targets(D: FloatArray, with_sum: bool) -> tuple[FloatArray, FloatArray]:  # pragma: no cover - compiled
    """``D.min(axis=2)`` and, with ``with_sum``, ``D.min(axis=2) + D.sum(axis=2)`` (N, G)."""
    n, g, m = D.shape[0], D.shape[1], D.shape[2]
    dmin = np.empty((n, g))
    both = np.empty((n, g) if with_sum else (0, 0))
    for i in range(n):
        for c in range(g):
            x = D[i, c, 0]
            for j in range(1, m):
                x = np_min(x, D[i, c, j])
            dmin[i, c] = x
            if with_sum and m < 8:  # numpy adds fewer than 8 terms left to right
                t = -0.0
                for j in range(m):
                    t += D[i, c, j]
                both[i, c] = x + t
            elif with_sum:
                both[i, c] = x + pairwise_sum(D[i, c], 0, m)
    return dmin, both


@njit(cache=True, nogil=True)
def greedy_descent(D: FloatArray, bearing: FloatArray, th1: FloatArray, u: FloatArray, sweeps: int, centre: int
                   ) -> tuple[IntArray, float, bool]:  # pragma: no cover - compiled
    """``GreedyPlanner.optimise``'s descents on one candidate set: from ``centre`` (≥ 0, a
    refinement) or (centre < 0) from the nearest-target and stand-alone starts, the better one
    (a second start equal to the first gives the same descent and is not run again). The tie
    keys come from numpy's bearings, the headings θ_{k+1} and the candidates u (:class:`TieKeys`).

    Returns:
        The choice (N,), its eq (22) value, and whether any start gave a value below +inf.
    """
    n = D.shape[0]
    tie = lazy_tie_keys(bearing, th1, u)
    dmin, both = min_over_targets(D, centre < 0)
    if centre >= 0:
        idx, val = coordinate_descent(D, dmin, tie, np.full(n, centre, dtype=np.int64), sweeps)
        return idx, val, True
    best_idx, best_val, found = np.zeros(n, dtype=np.int64), np.inf, False
    s0 = np.empty(n, dtype=np.int64)
    first = np.empty(n, dtype=np.int64)
    for start in range(2):
        key = dmin if start == 0 else both
        for i in range(n):
            s0[i] = _argmin_tie(key[i], tie, i)
        if start == 1 and np.array_equal(s0, first):
            break
        first[:] = s0
        idx, val = coordinate_descent(D, dmin, tie, s0, sweeps)
        if val < best_val:
            best_idx, best_val, found = idx, val, True
    return best_idx, best_val, found


@njit(cache=True, nogil=True)
def greedy_targets(kc: FloatArray, state0: FloatArray, SQ: FloatArray, DEP: FloatArray, LOG: FloatArray,
                   P: FloatArray, targets: FloatArray
                   ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:  # pragma: no cover - compiled
    """:func:`rollout_q` of one-step candidates, then :func:`nearest_targets` of their k+2
    positions: q (2, N, G), the distances (N, G, M) and the offsets (y, x) to the nearest."""
    Q = rollout_q(kc, state0, SQ, DEP, LOG)
    D, DY, DX = nearest_targets(P[1], Q[1], targets)
    return Q, D, DY, DX


@njit(cache=True, nogil=True)
def refine_candidates(u_best: FloatArray, half: float, local: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    """``np.clip(u_best[:, None, :] + half * local[None], -1, 1)``: the (N, R, 2) refinement grid."""
    n, r = u_best.shape[0], local.shape[0]
    out = np.empty((n, r, 2))
    for i in range(n):
        for c in range(r):
            for a in range(2):
                out[i, c, a] = np_min(np_max(u_best[i, a] + half * local[c, a], -1.0), 1.0)
    return out


@njit(cache=True, nogil=True)
def keep_better(u: FloatArray, best_s: FloatArray, best_p: FloatArray, best_q: FloatArray, cand: FloatArray,
                score: FloatArray, P: FloatArray, Q: FloatArray
                ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:  # pragma: no cover - compiled
    """``NBOPlanner._keep_better``: per pair r, candidate ``argmin score[r]`` (numpy's first
    minimum, or first NaN) replaces the plan u[r] (and its score and positions) when its score is
    strictly lower."""
    nu, s, bp, bq = u.copy(), best_s.copy(), best_p.copy(), best_q.copy()
    for r in range(u.shape[0]):
        bi, bv = 0, score[r, 0]
        for c in range(1, score.shape[1]):
            x = score[r, c]
            if bv != bv:
                break
            if x < bv or x != x:
                bi, bv = c, x
        if bv < best_s[r]:
            nu[r] = cand[r, bi]
            s[r] = bv
            bp[:, r] = P[:, r, bi]
            bq[:, r] = Q[:, r, bi]
    return nu, s, bp, bq


@njit(cache=True, nogil=True)
def first_select(full: FloatArray, cand: FloatArray, P: FloatArray, Q: FloatArray, k: int
                 ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:  # pragma: no cover - compiled
    """``NBOPlanner._first_population``'s choice: pair (i, j) (row i·M + j) scores the K shared
    candidates and its own warm start (column K + j) of vehicle i's (N, M, K+M) scores ``full``;
    returns the (N·M, K+1) scores, each pair's best candidate (numpy's first minimum), its score
    and its positions p, q (H+1, N·M)."""
    n, m = full.shape[0], full.shape[1]
    h1 = P.shape[0]
    score = np.empty((n * m, k + 1))
    best_u = np.empty((n * m, cand.shape[2], cand.shape[3]))
    best_s = np.empty(n * m)
    bp = np.empty((h1, n * m))
    bq = np.empty((h1, n * m))
    for a in range(n):
        for t in range(m):
            row = a * m + t
            score[row, :k] = full[a, t, :k]
            score[row, k] = full[a, t, k + t]
            bi = first_argmin(score[row])
            col = bi if bi < k else k + t
            best_u[row] = cand[a, col]
            best_s[row] = score[row, bi]
            bp[:, row] = P[:, a, col]
            bq[:, row] = Q[:, a, col]
    return score, best_u, best_s, bp, bq


@njit(cache=True, nogil=True)
def cem_candidates(mean: FloatArray, std: FloatArray, noise: FloatArray, u: FloatArray
                   ) -> FloatArray:  # pragma: no cover - compiled
    """``NBOPlanner._refine``'s samples: ``clip(mean + std · noise, −1, 1)`` (P, S, H, 2) per pair,
    the first replaced by the pair's plan u."""
    kp, ns, h = noise.shape[0], noise.shape[1], noise.shape[2]
    out = np.empty((kp, ns, h, 2))
    for r in range(kp):
        for c in range(ns):
            for k in range(h):
                for a in range(2):
                    if c == 0:
                        out[r, 0, k, a] = u[r, k, a]
                    else:
                        x = mean[r, k, a] + std[r, k, a] * noise[r, c, k, a]
                        out[r, c, k, a] = np_min(np_max(x, -1.0), 1.0)
    return out


@njit(cache=True, nogil=True)
def line_candidates(u: FloatArray, vals: FloatArray, fd_step: float, steps: FloatArray
                    ) -> FloatArray:  # pragma: no cover - compiled
    """``NBOPlanner._polish``'s line search (P, L, H, 2): the forward-difference gradient g of the
    probes' scores ``vals`` (P, 2H+1), the direction ``−g / max(max|g|, 10⁻¹²)`` and
    ``clip(u + step · direction, −1, 1)`` for each step length."""
    kp, h = u.shape[0], u.shape[1]
    grad = np.empty((kp, h, 2))
    out = np.empty((kp, steps.shape[0], h, 2))
    for r in range(kp):
        top = 0.0
        for q in range(2 * h):
            g = (vals[r, 1 + q] - vals[r, 0]) / fd_step
            grad[r, q // 2, q % 2] = g
            top = abs(g) if q == 0 else np_max(top, abs(g))
        scale = np_max(top, 1e-12)
        for ll in range(steps.shape[0]):
            for k in range(h):
                for a in range(2):
                    x = u[r, k, a] + steps[ll] * (-grad[r, k, a] / scale)
                    out[r, ll, k, a] = np_min(np_max(x, -1.0), 1.0)
    return out


@njit(cache=True, nogil=True)
def table_totals(costs: FloatArray, maps: IntArray) -> FloatArray:  # pragma: no cover - compiled
    """``costs[np.arange(N), maps].sum(axis=1)``: each assignment's (K, N) table cost."""
    k, n = maps.shape
    out = np.empty(k)
    buf = np.empty(n)
    for a in range(k):
        for i in range(n):
            buf[i] = costs[i, maps[a, i]]
        out[a] = pairwise_sum(buf, 0, n)
    return out


@njit(cache=True, nogil=True)
def first_argmin(x: FloatArray) -> int:  # pragma: no cover - compiled
    """``np.argmin``: the first minimum, or the first NaN."""
    bi, bv = 0, x[0]
    for c in range(1, x.shape[0]):
        if bv != bv:
            break
        if x[c] < bv or x[c] != x[c]:
            bi, bv = c, x[c]
    return bi


@njit(cache=True, nogil=True)
def regret_small(costs: FloatArray, maps: IntArray) -> FloatArray:  # pragma: no cover - compiled
    """``assignment.assignment_regret`` on an enumerated table: per pair (i, j) the least total
    of the assignments with g(i) = j, minus the least total."""
    totals = table_totals(costs, maps)
    n, m = costs.shape
    forced = np.full((n, m), np.inf)
    for i in range(n):
        for a in range(maps.shape[0]):
            j = maps[a, i]
            forced[i, j] = np_min(forced[i, j], totals[a])
    best = totals[0]
    for a in range(1, totals.shape[0]):
        best = np_min(best, totals[a])
    return forced - best


@njit(cache=True, nogil=True)
def _libm_probe(x: FloatArray, y: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    """cos x, sin x, √|x|, hypot(x, y) and x mod 2π as compiled code computes them (the tests
    check that numpy gives the same floats, which the kernels rely on)."""
    out = np.empty((5, x.shape[0]))
    for i in range(x.shape[0]):
        out[0, i] = math.cos(x[i])
        out[1, i] = math.sin(x[i])
        out[2, i] = math.sqrt(abs(x[i]))
        out[3, i] = np.hypot(x[i], y[i])
        out[4, i] = x[i] % (2.0 * np.pi)
    return out


@njit(cache=True, nogil=True)
def pursuit_time(kc: FloatArray, d_ref: float, radius: float, p0: FloatArray, q0: FloatArray, v0: FloatArray,
                 th0: FloatArray, tx: FloatArray, ty: FloatArray, vx: FloatArray, vy: FloatArray, steps: int,
                 gain: float, brake_rad: float, brake_speed: float, max_lead: float
                 ) -> FloatArray:  # pragma: no cover - compiled
    """``planners.objectives.pursuit_time`` on flat arrays (one pursuit per element, the same
    operations in the same order; an element's pursuit ends at its first hit, as the reference's
    does for the whole array once every element has hit)."""
    T = kc[10]
    close_step = kc[9] * T
    out = np.empty(p0.shape[0])
    for e in range(p0.shape[0]):
        p, q, v, th = p0[e], q0[e], v0[e], th0[e]
        prev = math.hypot(p - tx[e], q - ty[e])
        if prev <= radius:
            out[e] = 0.0
            continue
        t = -1.0
        was_wet = _depth(kc, p, d_ref) > 0.0
        for step in range(1, steps + 1):
            lead = (step - 1) + np_min(prev / close_step, max_lead)
            err = math.atan2(ty[e] + vy[e] * lead - q, tx[e] + vx[e] * lead - p) - th
            err = (err + math.pi) % (2.0 * math.pi) - math.pi
            steer = np_min(np_max(gain * err, -1.0), 1.0)
            brake = abs(err) > brake_rad and v > brake_speed
            uf = -1.0 if brake else 1.0
            uphi = steer if brake else -steer
            # aavsim.world.step_normalised_kernel, one vehicle
            depth = _depth(kc, p, d_ref)
            wet = depth > 0.0
            v = _across_bank(kc, v, wet, was_wet)
            was_wet = wet
            w = _surface_speed(kc[2], kc[3], math.log(np_max(depth, 1e-300)), depth)
            f = uf * (kc[5] if wet else kc[4])
            phi = uphi * (kc[7] if wet else kc[6])
            vT = v * T
            p1 = p + vT * math.cos(th)
            q1 = q + vT * math.sin(th)
            q1 -= w * T
            v, th = _speed_heading(kc, v, th, f, math.cos(phi), math.sin(phi), wet)
            p, q = p1, q1
            d = math.hypot(p - (tx[e] + vx[e] * step), q - (ty[e] + vy[e] * step))
            if d <= radius:
                frac = np_min(np_max((prev - radius) / np_max(prev - d, 1e-9), 0.0), 1.0)
                t = step - 1 + frac
                break
            prev = d
        out[e] = t if t >= 0.0 else steps + (prev - radius) / close_step
    return out


@njit(cache=True, nogil=True)
def _grid_medium(kc: FloatArray, layers: FloatArray, geom: FloatArray, p: float, q: float, d_ref: float
                 ) -> tuple[bool, float, float]:  # pragma: no cover - compiled
    """``aavsim.world.medium_grid`` at one point: wet, and the current (w^x, w^y) (m/s)."""
    depth = depth_at(layers, geom, p, q, d_ref)
    w = np_max(kc[2] * (math.log(np_max(depth, 1e-300)) + kc[3]), 0.0) * (1.0 if depth > 0.0 else 0.0)
    tp = bilinear(layers[3], geom, p, q)
    tq = bilinear(layers[4], geom, p, q)
    n = np.hypot(tp, tq)
    n = n if n > 0.0 else 1.0
    return depth > 0.0, w * (tp / n), w * (tq / n)


@njit(cache=True, nogil=True)
def rollout_grid(kc: FloatArray, layers: FloatArray, geom: FloatArray, state0: FloatArray, u: FloatArray,
                 d_ref: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:  # pragma: no cover
    """``planners.objectives.candidate_paths_numpy`` on a grid terrain: H steps of
    ``aavsim.world.step_normalised_kernel`` (the current along the channel's tangent) under u,
    then a zero-control move; returns p, q (H+1, V, C), the final θ and v (V, C)."""
    nv, nc, h = u.shape[0], u.shape[1], u.shape[2]
    P = np.empty((h + 1, nv, nc))
    Q = np.empty((h + 1, nv, nc))
    TH = np.empty((nv, nc))
    V = np.empty((nv, nc))
    T = kc[10]
    for a in range(nv):
        for c in range(nc):
            p, q, v, th = state0[a, 0], state0[a, 1], state0[a, 2], state0[a, 3]
            prev = False
            for k in range(h + 1):
                wet, wx, wy = _grid_medium(kc, layers, geom, p, q, d_ref)
                if k > 0:
                    v = _across_bank(kc, v, wet, prev)
                prev = wet
                vT = v * T
                p1 = p + vT * math.cos(th)
                q1 = q + vT * math.sin(th)
                p1 += wx * T
                q1 += wy * T
                if k < h:
                    f = u[a, c, k, 0] * (kc[5] if wet else kc[4])
                    phi = u[a, c, k, 1] * (kc[7] if wet else kc[6])
                    v, th = _speed_heading(kc, v, th, f, math.cos(phi), math.sin(phi), wet)
                p, q = p1, q1
                P[k, a, c], Q[k, a, c] = p, q
            TH[a, c], V[a, c] = th, v
    return P, Q, TH, V

"""Compiled grid lookups of :mod:`aavsim.terrain` (numba), the same bits as its numpy references.

Each function repeats the reference's arithmetic in the same order (bilinear weights
``(1 − fx)(1 − fy)``, … summed in pairs), so compiled and numpy lookups are equal to the last bit
(``tests/test_terrain.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@njit(cache=True, nogil=True)
def bilinear(layer: FloatArray, geom: FloatArray, p: float, q: float) -> float:  # pragma: no cover - compiled
    """Bilinear value of ``layer`` (ny, nx) at (p, q), clamped at the grid's edges."""
    ny, nx = layer.shape
    x = (p - geom[0]) / geom[2]
    y = (q - geom[1]) / geom[2]
    fi = math.floor(x)
    fj = math.floor(y)
    fi = min(max(fi, 0.0), nx - 2.0)
    fj = min(max(fj, 0.0), ny - 2.0)
    i = int(fi)
    j = int(fj)
    fx = min(max(x - i, 0.0), 1.0)
    fy = min(max(y - j, 0.0), 1.0)
    gx = 1.0 - fx
    gy = 1.0 - fy
    return (gx * gy * layer[j, i] + fx * gy * layer[j, i + 1]) + (gx * fy * layer[j + 1, i]
                                                                   + fx * fy * layer[j + 1, i + 1])


@njit(cache=True, nogil=True)
def sample_flat(layer: FloatArray, geom: FloatArray, p: FloatArray, q: FloatArray
                ) -> FloatArray:  # pragma: no cover - compiled
    """:func:`bilinear` at each of the points (p, q) (1-d arrays)."""
    out = np.empty(p.size)
    for k in range(p.size):
        out[k] = bilinear(layer, geom, p[k], q[k])
    return out


@njit(cache=True, nogil=True)
def depth_at(layers: FloatArray, geom: FloatArray, p: float, q: float, d_ref: float
             ) -> float:  # pragma: no cover - compiled
    """Depth ``d_ref − e`` where ``d_ref > t``, else 0 (``aavsim.terrain.depth_numpy``)."""
    e = bilinear(layers[1], geom, p, q)
    t = bilinear(layers[2], geom, p, q)
    d = d_ref - e if d_ref > t else 0.0
    return max(d, 0.0)


@njit(cache=True, nogil=True)
def depth_flat(layers: FloatArray, geom: FloatArray, p: FloatArray, q: FloatArray, d_ref: FloatArray
               ) -> FloatArray:  # pragma: no cover - compiled
    """:func:`depth_at` at each point."""
    out = np.empty(p.size)
    for k in range(p.size):
        out[k] = depth_at(layers, geom, p[k], q[k], d_ref[k])
    return out


@njit(cache=True, nogil=True)
def line_of_sight(z: FloatArray, geom: FloatArray, a: FloatArray, b: FloatArray
                  ) -> NDArray[np.bool_]:  # pragma: no cover - compiled
    """``aavsim.terrain.line_of_sight_numpy``: whether each segment a → b (K, 3) clears ``z``."""
    out = np.ones(a.shape[0], dtype=np.bool_)
    half = 0.5 * geom[2]
    for k in range(a.shape[0]):
        dp = b[k, 0] - a[k, 0]
        dq = b[k, 1] - a[k, 1]
        dz = b[k, 2] - a[k, 2]
        n = math.ceil(math.hypot(dp, dq) / half)
        for m in range(1, n):
            s = m / n
            if bilinear(z, geom, a[k, 0] + s * dp, a[k, 1] + s * dq) > a[k, 2] + s * dz:
                out[k] = False
                break
    return out


@njit(cache=True)
def _sift_up(keys: FloatArray, idx: NDArray[np.int64], n: int) -> None:  # pragma: no cover - compiled
    """Restore the min-heap order of (keys, idx)[:n] after appending at n − 1 (ties by index)."""
    c = n - 1
    while c > 0:
        parent = (c - 1) // 2
        if keys[c] < keys[parent] or (keys[c] == keys[parent] and idx[c] < idx[parent]):
            keys[c], keys[parent] = keys[parent], keys[c]
            idx[c], idx[parent] = idx[parent], idx[c]
            c = parent
        else:
            break


@njit(cache=True)
def _sift_down(keys: FloatArray, idx: NDArray[np.int64], n: int) -> None:  # pragma: no cover - compiled
    """Restore the min-heap order of (keys, idx)[:n] after moving the last entry to the root."""
    c = 0
    while True:
        left, right, best = 2 * c + 1, 2 * c + 2, c
        for k in (left, right):
            if k < n and (keys[k] < keys[best] or (keys[k] == keys[best] and idx[k] < idx[best])):
                best = k
        if best == c:
            break
        keys[c], keys[best] = keys[best], keys[c]
        idx[c], idx[best] = idx[best], idx[c]
        c = best


@njit(cache=True)
def flood_threshold(e: FloatArray, seeds: NDArray[np.bool_]) -> FloatArray:  # pragma: no cover - compiled
    """``aavsim.terrain.flood_threshold_reference``: the priority flood (minimax path from a seed
    over 8-connected nodes) with a binary heap; ``inf`` where no seed connects."""
    ny, nx = e.shape
    t = np.full((ny, nx), np.inf)
    done = np.zeros((ny, nx), dtype=np.bool_)
    cap = 8 * ny * nx + 1
    keys = np.empty(cap)
    idx = np.empty(cap, dtype=np.int64)
    n = 0
    for j in range(ny):
        for i in range(nx):
            if seeds[j, i]:
                t[j, i] = e[j, i]
                keys[n], idx[n] = e[j, i], j * nx + i
                n += 1
                _sift_up(keys, idx, n)
    while n > 0:
        level, cell = keys[0], idx[0]
        n -= 1
        keys[0], idx[0] = keys[n], idx[n]
        _sift_down(keys, idx, n)
        j, i = cell // nx, cell % nx
        if done[j, i]:
            continue
        done[j, i] = True
        for dj in range(-1, 2):
            for di in range(-1, 2):
                jj, ii = j + dj, i + di
                if (dj == 0 and di == 0) or jj < 0 or jj >= ny or ii < 0 or ii >= nx or done[jj, ii]:
                    continue
                cand = max(level, e[jj, ii])
                if cand < t[jj, ii]:
                    t[jj, ii] = cand
                    keys[n], idx[n] = cand, jj * nx + ii
                    n += 1
                    _sift_up(keys, idx, n)
    return t

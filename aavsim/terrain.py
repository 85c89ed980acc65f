"""The general world's terrain and river on a grid: elevation, depth, current and line of sight.

The paper's V-valley keeps its analytic kernels (:mod:`aavsim.world`); every other terrain kind
(a raster, a procedural valley) is a :class:`TerrainGrid`: node-registered samples
``z[j, i] = z(p0 + i·c, q0 + j·c)`` (p east, q north, cell c in metres) and a river channel
given by its centreline, stations ``s_k`` every half cell from upstream to downstream.

The river (normal depth): the water level at station k is ``bed_k + d_ref``, where the bed is
the terrain under the centreline kept non-increasing downstream (``bed_k = min_{l ≤ k} z(s_l)``).
Eq (4)'s walk of d_ref raises or lowers all of it. For every node, with k(n) its nearest station::

    e(n) = z(n) − bed_{k(n)}                     height above the local channel bed (m)
    t(n) = min over paths π from the channel to n of max_{m ∈ π} e(m)     flood threshold (m)
    d(n, d_ref) = d_ref − e(n)  if d_ref > t(n), else 0                   depth (m)

so a node floods only when the water can reach it from the channel without running over higher
ground: a disconnected low spot stays dry. ``t`` is a priority flood (a minimax path, Dijkstra
with ``max``) seeded at the channel nodes (those within one cell of the centreline). Between the
nodes ``e``, ``t``, ``z`` and the channel's unit tangent (tp, tq) are interpolated bilinearly;
the current is ``w(d) · (tp, tq) / |(tp, tq)|`` with eq (1)'s w, and zero on dry ground.

On the V with a straight centreline along p = 0 this is the paper's model: the bed is 0, so
e = t = z and d = max(0, d_ref − z), the current (0, −w).

Line of sight: the segment from a vehicle's mast to a victim's top is blocked when the terrain
rises above it at any sample along it (every half cell, endpoints excluded), see
:func:`line_of_sight`.

Each lookup has a numpy reference (``*_numpy``) and a compiled kernel (numba) that gives the same
bits; :data:`COMPILED` selects the kernel.
"""

from __future__ import annotations

import hashlib
import heapq
import itertools
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Whether the grid lookups run the compiled kernels (the same bits as the numpy reference).
COMPILED = True
#: Most a centreline's bed may rise downstream before it is "running uphill" (m): a raster's noise
#: and a cell's interpolation stay under it; the bed used is kept non-increasing.
MAX_BED_RISE_M = 1.0

#: Field indices of the stacked grid layers (:attr:`TerrainGrid.layers`).
Z, E, T, TP, TQ = 0, 1, 2, 3, 4


@dataclass(frozen=True, eq=False)
class TerrainGrid:
    """A terrain on a regular grid and the river channel through it (see the module docstring).

    Attributes:
        p0_m, q0_m: coordinates of node (0, 0), the map's south-west corner (m).
        cell_m: node spacing (m).
        z: (ny, nx) elevations (m), row j at q0 + j·cell, column i at p0 + i·cell.
        centreline_m: (K, 2) channel stations (p, q), upstream first, every half cell or less.
        bed_m: (K,) the bed under each station, non-increasing downstream (m).
        layers: (5, ny, nx) z, e (height above the local bed), t (flood threshold) and the
            channel's tangent (tp, tq) at each node's nearest station.
        digest: a hash of the arrays (equal grids, equal digest).
    """

    p0_m: float
    q0_m: float
    cell_m: float
    z: FloatArray
    centreline_m: FloatArray
    bed_m: FloatArray
    layers: FloatArray = field(repr=False)
    digest: str = ""

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.z.shape[0]), int(self.z.shape[1])

    @cached_property
    def p_nodes(self) -> FloatArray:
        return self.p0_m + self.cell_m * np.arange(self.z.shape[1], dtype=float)

    @cached_property
    def q_nodes(self) -> FloatArray:
        return self.q0_m + self.cell_m * np.arange(self.z.shape[0], dtype=float)

    @cached_property
    def geometry(self) -> FloatArray:
        """``(p0, q0, cell)`` as an array for the kernels."""
        return np.array([self.p0_m, self.q0_m, self.cell_m])

    def elevation(self, p: ArrayLike, q: ArrayLike) -> FloatArray:
        """Terrain height z (m) at (p, q), bilinear between the nodes."""
        return sample(self, Z, p, q)

    def depth(self, p: ArrayLike, q: ArrayLike, d_ref: ArrayLike) -> FloatArray:
        """Water depth (m) at (p, q) for reference depth ``d_ref`` (broadcasts)."""
        return depth(self, p, q, d_ref)

    def tangent(self, p: ArrayLike, q: ArrayLike) -> FloatArray:
        """The channel's downstream unit tangent at (p, q)'s nearest station, shape (..., 2)."""
        tp, tq = sample(self, TP, p, q), sample(self, TQ, p, q)
        n = np.hypot(tp, tq)
        n = np.where(n > 0.0, n, 1.0)
        return np.stack([tp / n, tq / n], axis=-1)


def build_grid(p_nodes: ArrayLike, q_nodes: ArrayLike, z: ArrayLike, centreline_m: ArrayLike) -> TerrainGrid:
    """A :class:`TerrainGrid` from node coordinates, elevations and a channel centreline.

    Args:
        p_nodes, q_nodes: ascending, equally spaced node coordinates (m), the same spacing.
        z: (len(q_nodes), len(p_nodes)) elevations (m).
        centreline_m: (K, 2) polyline (p, q), upstream first, K ≥ 2; resampled every half cell.

    Raises:
        ValueError: inconsistent shapes or spacing (the callers validate user input first).
    """
    p = np.asarray(p_nodes, dtype=float)
    q = np.asarray(q_nodes, dtype=float)
    zz = np.ascontiguousarray(z, dtype=float)
    if zz.shape != (q.size, p.size) or p.size < 2 or q.size < 2:
        raise ValueError(f"z has shape {zz.shape}, expected ({q.size}, {p.size}) with at least 2 nodes each way")
    cell = float(p[1] - p[0])
    if not (np.allclose(np.diff(p), cell) and np.allclose(np.diff(q), cell)) or cell <= 0.0:
        raise ValueError("nodes must be ascending with one spacing along p and q")
    stations = resample_polyline(np.asarray(centreline_m, dtype=float), 0.5 * cell)
    layers0 = np.zeros((5, *zz.shape))
    layers0[Z] = zz
    g0 = TerrainGrid(float(p[0]), float(q[0]), cell, zz, stations, np.zeros(len(stations)), layers0)
    bed = np.minimum.accumulate(sample(g0, Z, stations[:, 0], stations[:, 1]))
    layers = _layers(g0, stations, bed)
    h = hashlib.sha256()
    for a in (g0.geometry, zz, stations, bed, layers):
        h.update(np.ascontiguousarray(a).tobytes())
    return TerrainGrid(g0.p0_m, g0.q0_m, cell, zz, stations, bed, layers, h.hexdigest()[:16])


def resample_polyline(points: FloatArray, spacing_m: float) -> FloatArray:
    """Points along polyline ``points`` (K, 2) at most ``spacing_m`` apart, keeping the vertices."""
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
        raise ValueError(f"a centreline needs at least 2 points (p, q), got shape {points.shape}")
    out = [points[:1]]
    for a, b in itertools.pairwise(points):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / spacing_m))
        t = np.arange(1, n + 1, dtype=float)[:, None] / n
        out.append(a + t * (b - a))
    return np.concatenate(out)


def station_tangents(stations: FloatArray) -> FloatArray:
    """Downstream unit tangents (K, 2) of a resampled polyline (central differences)."""
    d = np.gradient(stations, axis=0)
    n = np.hypot(d[:, 0], d[:, 1])
    return d / np.where(n > 0.0, n, 1.0)[:, None]


def _layers(g: TerrainGrid, stations: FloatArray, bed: FloatArray) -> FloatArray:
    """The (5, ny, nx) layers z, e, t, tp, tq of grid ``g`` (module docstring)."""
    from scipy.spatial import cKDTree

    pp, qq = np.meshgrid(g.p_nodes, g.q_nodes)
    dist, k = cKDTree(stations).query(np.column_stack([pp.ravel(), qq.ravel()]))
    k = k.reshape(g.z.shape)
    e = g.z - bed[k]
    seeds = dist.reshape(g.z.shape) <= g.cell_m
    t = flood_threshold(e, seeds)
    tan = station_tangents(stations)
    return np.stack([g.z, e, t, tan[k, 0], tan[k, 1]])


def flood_threshold(e: FloatArray, seeds: BoolArray) -> FloatArray:
    """Priority flood: per node the least, over 8-connected paths from a seed, of the path's
    highest ``e`` (m); ``inf`` where no seed connects. Compiled when :data:`COMPILED`
    (:func:`flood_threshold_reference` is the heapq reference; the values are the same: each is
    a max of inputs, whichever order the heap pops ties in)."""
    if COMPILED:
        out: FloatArray = kernels().flood_threshold(np.ascontiguousarray(e, dtype=float),
                                                    np.ascontiguousarray(seeds, dtype=np.bool_))
        return out
    return flood_threshold_reference(e, seeds)


def flood_threshold_reference(e: FloatArray, seeds: BoolArray) -> FloatArray:
    """:func:`flood_threshold` with Python's heapq."""
    ny, nx = e.shape
    t = np.full(e.shape, np.inf)
    heap: list[tuple[float, int, int]] = []
    for j, i in zip(*np.nonzero(seeds), strict=True):
        t[j, i] = e[j, i]
        heap.append((float(e[j, i]), int(j), int(i)))
    heapq.heapify(heap)
    done = np.zeros(e.shape, dtype=bool)
    steps = [(dj, di) for dj in (-1, 0, 1) for di in (-1, 0, 1) if dj or di]
    while heap:
        level, j, i = heapq.heappop(heap)
        if done[j, i]:
            continue
        done[j, i] = True
        for dj, di in steps:
            jj, ii = j + dj, i + di
            if 0 <= jj < ny and 0 <= ii < nx and not done[jj, ii]:
                cand = max(level, float(e[jj, ii]))
                if cand < t[jj, ii]:
                    t[jj, ii] = cand
                    heapq.heappush(heap, (cand, jj, ii))
    return t


# --- lookups: numpy references -------------------------------------------------------------------


def _cell_numpy(geom: FloatArray, shape: tuple[int, int], p: FloatArray, q: FloatArray
                ) -> tuple[Any, Any, FloatArray, FloatArray]:
    """Lower-left node indices and fractions of points (clamped to the grid)."""
    ny, nx = shape
    x = (p - geom[0]) / geom[2]
    y = (q - geom[1]) / geom[2]
    i = np.clip(np.floor(x), 0, nx - 2).astype(np.int64)
    j = np.clip(np.floor(y), 0, ny - 2).astype(np.int64)
    fx = np.clip(x - i, 0.0, 1.0)
    fy = np.clip(y - j, 0.0, 1.0)
    return i, j, fx, fy


def sample_numpy(layer: FloatArray, geom: FloatArray, p: ArrayLike, q: ArrayLike) -> FloatArray:
    """Bilinear value of ``layer`` (ny, nx) at points (p, q) (broadcast), clamped at the edges."""
    pa, qa = np.broadcast_arrays(np.asarray(p, dtype=float), np.asarray(q, dtype=float))
    i, j, fx, fy = _cell_numpy(geom, layer.shape, pa, qa)
    gx = 1.0 - fx
    gy = 1.0 - fy
    out: FloatArray = (gx * gy * layer[j, i] + fx * gy * layer[j, i + 1]) + (gx * fy * layer[j + 1, i]
                                                                              + fx * fy * layer[j + 1, i + 1])
    return out


def depth_numpy(g: TerrainGrid, p: ArrayLike, q: ArrayLike, d_ref: ArrayLike) -> FloatArray:
    """Depth (m): ``d_ref − e`` where ``d_ref > t``, else 0 (module docstring)."""
    d = np.asarray(d_ref, dtype=float)
    e = sample_numpy(g.layers[E], g.geometry, p, q)
    t = sample_numpy(g.layers[T], g.geometry, p, q)
    out: FloatArray = np.where(d > t, d - e, 0.0)
    return np.maximum(out, 0.0)


# --- lookups: compiled ---------------------------------------------------------------------------

_KERNELS: list[Any] = []


def kernels() -> Any:
    """:mod:`aavsim._terrain_kernels`, imported on first use (numba compiles it)."""
    if not _KERNELS:
        from aavsim import _terrain_kernels

        _KERNELS.append(_terrain_kernels)
    return _KERNELS[0]


def sample(g: TerrainGrid, layer: int, p: ArrayLike, q: ArrayLike) -> FloatArray:
    """Bilinear value of layer ``layer`` (:data:`Z`, :data:`E`, …) at (p, q)."""
    if not COMPILED:
        return sample_numpy(g.layers[layer], g.geometry, p, q)
    pa, qa = np.broadcast_arrays(np.asarray(p, dtype=float), np.asarray(q, dtype=float))
    out = kernels().sample_flat(g.layers[layer], g.geometry, np.ascontiguousarray(pa).reshape(-1),
                                np.ascontiguousarray(qa).reshape(-1))
    return np.asarray(out).reshape(pa.shape)


def depth(g: TerrainGrid, p: ArrayLike, q: ArrayLike, d_ref: ArrayLike) -> FloatArray:
    """Water depth (m) at (p, q) for reference depth ``d_ref`` (broadcasts)."""
    if not COMPILED:
        return depth_numpy(g, p, q, d_ref)
    pa, qa, da = np.broadcast_arrays(np.asarray(p, dtype=float), np.asarray(q, dtype=float),
                                     np.asarray(d_ref, dtype=float))
    out = kernels().depth_flat(g.layers, g.geometry, np.ascontiguousarray(pa).reshape(-1),
                               np.ascontiguousarray(qa).reshape(-1), np.ascontiguousarray(da).reshape(-1))
    return np.asarray(out).reshape(pa.shape)


def line_of_sight_numpy(g: TerrainGrid, a: FloatArray, b: FloatArray) -> BoolArray:
    """Whether each segment from ``a`` (K, 3) to ``b`` (K, 3) (p, q, z in m) clears the terrain.

    Samples every half cell along the segment's horizontal length, both ends excluded; the line
    is blocked where the terrain there is higher than the segment.
    """
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.atleast_2d(np.asarray(b, dtype=float))
    out = np.ones(len(a), dtype=bool)
    for k in range(len(a)):
        length = math.hypot(b[k, 0] - a[k, 0], b[k, 1] - a[k, 1])
        n = math.ceil(length / (0.5 * g.cell_m))
        if n < 2:
            continue
        s = np.arange(1, n, dtype=float) / n
        pts = a[k] + s[:, None] * (b[k] - a[k])
        zt = sample_numpy(g.layers[Z], g.geometry, pts[:, 0], pts[:, 1])
        out[k] = not bool(np.any(zt > pts[:, 2]))
    return out


def line_of_sight(g: TerrainGrid, a: ArrayLike, b: ArrayLike) -> BoolArray:
    """:func:`line_of_sight_numpy`, compiled when :data:`COMPILED`."""
    aa = np.ascontiguousarray(np.atleast_2d(np.asarray(a, dtype=float)))
    bb = np.ascontiguousarray(np.atleast_2d(np.asarray(b, dtype=float)))
    if not COMPILED:
        return line_of_sight_numpy(g, aa, bb)
    return np.asarray(kernels().line_of_sight(g.layers[Z], g.geometry, aa, bb), dtype=bool)


__all__ = [
    "COMPILED",
    "MAX_BED_RISE_M",
    "TP",
    "TQ",
    "E",
    "T",
    "TerrainGrid",
    "Z",
    "build_grid",
    "depth",
    "depth_numpy",
    "flood_threshold",
    "flood_threshold_reference",
    "line_of_sight",
    "line_of_sight_numpy",
    "resample_polyline",
    "sample",
    "sample_numpy",
    "station_tangents",
]

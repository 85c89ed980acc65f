"""What the outputs draw of a grid terrain (:class:`aavsim.terrain.TerrainGrid`): shared geometry.

The plots, the video overlays and the Rerun log read the general world through these helpers;
the paper's V keeps its own exact drawing in each output (its planes and banks), so every V
output is unchanged.

- **Decimation.** Meshes sample the grid's nodes every ``s`` nodes (the last row and column
  always kept), ``s = ⌈√(n_nodes / max_vertices)⌉``: a 301 × 601 grid at the default cap
  (:data:`MESH_MAX_VERTICES`) is drawn every 2 m.
- **Wet area.** A node is wet at reference depth d when ``d > t`` (its flood threshold,
  :mod:`aavsim.terrain`); its water level is then ``z − e + d`` (the bed of its nearest station
  plus d). :func:`water_mesh` covers the cells (of a coarser decimation,
  :data:`WATER_MAX_VERTICES`) that hold or touch a wet node and puts every vertex, wet or not, at
  that level: where the ground is above the level, the (opaque) terrain mesh hides the water, so
  the drawn shoreline is where the two surfaces cross, not a staircase of cells. The one
  approximation: a dry hollow (``e < d ≤ t``, below the level but cut off from the channel)
  inside a covered cell shows water.
- **Outline.** The wet area's edge is the contour ``t = d`` (:func:`wet_outline`).
- **Heights.** :func:`surface_z` is the water surface (the ground where dry) under points, where
  overlays sit: ``d_ref`` on the V, as every output drew it before grids.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aavsim import terrain as grids
from aavsim import world
from aavsim.config import TerrainConfig
from aavsim.terrain import TerrainGrid

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Most vertices a terrain or water mesh of a grid gets (the grid is decimated above it).
MESH_MAX_VERTICES = 60_000
#: The same for the water mesh, counted over the whole grid (it keeps the wet cells only; the
#: terrain draws the shoreline where it crosses the water, so coarser cells lose nothing there).
WATER_MAX_VERTICES = 15_000
#: Height colour ramp of terrain meshes: low (valley green) to high (ridge brown), RGB.
LOW_RGB = np.array([60.0, 130.0, 60.0])
HIGH_RGB = np.array([150.0, 115.0, 80.0])
#: A flood threshold standing in for "never floods" (t = inf) in contours (m).
_NEVER_M = 1.0e6


def stride_for(shape: tuple[int, int], max_vertices: int = MESH_MAX_VERTICES) -> int:
    """Node stride so that a ``shape`` grid sampled every ``stride`` nodes has ≲ ``max_vertices``."""
    ny, nx = shape
    return max(1, math.ceil(math.sqrt(ny * nx / max(max_vertices, 4))))


def node_indices(n: int, stride: int) -> IntArray:
    """Every ``stride``-th index of ``n`` nodes, the last one included."""
    idx = np.arange(0, n, stride, dtype=np.int64)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


def grid_mesh(x: FloatArray, y: FloatArray, z: FloatArray) -> tuple[FloatArray, NDArray[np.uint32]]:
    """Vertices (nx·ny, 3) and triangles (two per cell) of a grid ``z[iy, ix]`` over ``x``, ``y``."""
    nx, ny = x.size, y.size
    xx, yy = np.meshgrid(x, y)
    verts = np.column_stack([xx.ravel(), yy.ravel(), np.asarray(z, dtype=float).ravel()])
    return verts, cell_triangles(ny, nx)


def cell_triangles(ny: int, nx: int, cells: NDArray[np.bool_] | None = None) -> NDArray[np.uint32]:
    """Triangles (a, b, d), (a, d, c) of the cells (``cells`` (ny−1, nx−1) selects; all if None)
    of an ny × nx node grid numbered row by row."""
    i = np.arange(ny - 1)[:, None] * nx + np.arange(nx - 1)[None, :]
    if cells is not None:
        i = i[cells]
    a, b, c, d = i, i + 1, i + nx, i + nx + 1
    return np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3),
                           np.stack([a, d, c], -1).reshape(-1, 3)]).astype(np.uint32)


def height_colours(z: FloatArray, z_lo: float, z_hi: float) -> NDArray[np.uint8]:
    """RGB (K, 3) of heights z on the :data:`LOW_RGB` → :data:`HIGH_RGB` ramp over [z_lo, z_hi]."""
    h = np.clip((np.asarray(z, dtype=float) - z_lo) / max(z_hi - z_lo, 1e-9), 0.0, 1.0)[:, None]
    return np.round(LOW_RGB + h * (HIGH_RGB - LOW_RGB)).astype(np.uint8)


def decimated(shape: tuple[int, int], max_vertices: int) -> tuple[IntArray, IntArray]:
    """The rows and columns kept of a (ny, nx) grid so that at most ``max_vertices`` remain."""
    s = stride_for(shape, max_vertices)
    return node_indices(shape[0], s), node_indices(shape[1], s)


def never_floods(t: FloatArray) -> FloatArray:
    """A flood-threshold layer with its ``inf`` (never connected) as a finite height, for contouring."""
    out: FloatArray = np.where(np.isfinite(t), t, _NEVER_M)
    return out


def terrain_mesh(grid: TerrainGrid, max_vertices: int = MESH_MAX_VERTICES
                 ) -> tuple[FloatArray, NDArray[np.uint32], NDArray[np.uint8]]:
    """The grid as a triangle mesh, decimated: vertices (V, 3) m, triangles (T, 3), colours (V, 3)."""
    jj, ii = decimated(grid.shape, max_vertices)
    z = grid.z[np.ix_(jj, ii)]
    verts, tris = grid_mesh(grid.p_nodes[ii], grid.q_nodes[jj], z)
    return verts, tris, height_colours(verts[:, 2], float(z.min()), float(z.max()))


def water_mesh(grid: TerrainGrid, d_ref: float, max_vertices: int = WATER_MAX_VERTICES,
               band_m: float = 0.0) -> tuple[FloatArray, NDArray[np.uint32]]:
    """The water surface at reference depth ``d_ref`` over the wet cells (module docstring).

    The mesh's cells are those of the grid decimated to ``max_vertices`` nodes (over the whole
    grid) holding at least one wet node of the full grid or touching one, so that a strip of
    water narrower than a decimated cell is still covered.

    Args:
        grid: the terrain grid.
        d_ref: reference depth (m).
        max_vertices: decimation cap of the node grid (the mesh keeps only the wet cells' nodes).
        band_m: also cover the cells that are wet up to ``d_ref + band_m`` (so that the mesh,
            moved up by less than that, still covers the water).

    Returns:
        Vertices (V, 3) at the water level and triangles (T, 3); both empty when nothing is wet.
    """
    from scipy import ndimage

    jj, ii = decimated(grid.shape, max_vertices)
    wet = ndimage.binary_dilation(grid.layers[grids.T] < d_ref + band_m)
    cells = np.logical_or.reduceat(np.logical_or.reduceat(wet, jj[:-1], axis=0), ii[:-1], axis=1)
    if not cells.any():
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32)
    sub = np.ix_(jj, ii)
    level = grid.layers[grids.Z][sub] - grid.layers[grids.E][sub] + d_ref
    pp, qq = np.meshgrid(grid.p_nodes[ii], grid.q_nodes[jj])
    tris = cell_triangles(jj.size, ii.size, cells)
    used, inverse = np.unique(tris, return_inverse=True)
    verts = np.column_stack([pp.ravel()[used], qq.ravel()[used], level.ravel()[used]])
    return verts, inverse.reshape(tris.shape).astype(np.uint32)


def wet_outline(grid: TerrainGrid, d_ref: float, stride: int = 1) -> list[FloatArray]:
    """The wet area's edge at ``d_ref``: closed or open polylines (K, 2) of (p, q) (m), the
    contour ``t = d_ref`` of the flood threshold on the nodes (every ``stride``-th)."""
    gen, t_lo, t_hi = _threshold_contours(grid, stride)
    if not (t_lo < d_ref < t_hi):
        return []
    return [np.asarray(line, dtype=float) for line in gen.lines(d_ref) if len(line) >= 2]


@functools.lru_cache(maxsize=8)
def _threshold_contours(grid: TerrainGrid, stride: int) -> tuple[Any, float, float]:
    """A contour generator of the flood threshold on every ``stride``-th node (kept: the episode's
    outlines at every depth come from one), and the threshold's range."""
    import contourpy

    jj, ii = node_indices(grid.shape[0], stride), node_indices(grid.shape[1], stride)
    t = grid.layers[grids.T][np.ix_(jj, ii)]
    t = never_floods(t)
    gen = contourpy.contour_generator(grid.p_nodes[ii], grid.q_nodes[jj], t,
                                      line_type=contourpy.LineType.Separate)
    return gen, float(t.min()), float(t.max())


def wet_span_m(grid: TerrainGrid, d_ref: float, q_lo: float, q_hi: float) -> tuple[float, float] | None:
    """East extent (west, east) of the wet nodes with ``q_lo ≤ q ≤ q_hi`` (m), None if none is wet
    there (the river's banks across that stretch, for cameras)."""
    rows = np.flatnonzero((grid.q_nodes >= q_lo) & (grid.q_nodes <= q_hi))
    if rows.size == 0:
        rows = np.array([int(np.argmin(np.abs(grid.q_nodes - 0.5 * (q_lo + q_hi))))])
    wet_cols = np.flatnonzero((grid.layers[grids.T][rows] < d_ref).any(axis=0))
    if wet_cols.size == 0:
        return None
    return float(grid.p_nodes[wet_cols[0]]), float(grid.p_nodes[wet_cols[-1]])


def surface_z(terrain_cfg: TerrainConfig, p: ArrayLike, q: ArrayLike, d_ref: ArrayLike) -> FloatArray:
    """Height (m) of the water surface under points (p, q), the ground where dry on a grid
    (:func:`aavsim.world.surface_height`, broadcasting ``d_ref``); the level ``d_ref``
    everywhere on the V (where the outputs always put their water overlays)."""
    pa, qa, da = np.broadcast_arrays(np.asarray(p, dtype=float), np.asarray(q, dtype=float),
                                     np.asarray(d_ref, dtype=float))
    if terrain_cfg.grid is None:
        return np.array(da, dtype=float)
    return world.surface_height(terrain_cfg, pa, qa, da)


def centreline_z(grid: TerrainGrid, d_ref: float, lift_m: float = 0.0) -> FloatArray:
    """(K, 3) the channel's centreline at its water level ``bed + d_ref`` (+ ``lift_m``)."""
    return np.column_stack([grid.centreline_m, grid.bed_m + d_ref + lift_m])


__all__ = ["MESH_MAX_VERTICES", "WATER_MAX_VERTICES", "cell_triangles", "centreline_z", "decimated", "grid_mesh",
           "height_colours", "never_floods", "node_indices", "stride_for", "surface_z", "terrain_mesh", "water_mesh",
           "wet_outline", "wet_span_m"]

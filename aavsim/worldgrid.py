"""A scenario's terrain and river resolved into one :class:`~aavsim.terrain.TerrainGrid`.

Called by :mod:`aavsim.config` when a scenario is loaded, so that every consumer reads the same
grid (``scenario.terrain.grid``) and every bad input is one :class:`~aavsim.errors.ConfigError`:

- ``kind = "valley"`` without ``river.centreline_m`` stays analytic (no grid: the paper's V,
  bit for bit). With a centreline the V's planes are sampled onto a grid and the river follows
  that channel.
- ``kind = "heightmap"`` reads the raster (:func:`aavsim.terrain_io.read_heightmap`), relative to
  the scenario file, and the river follows ``river.centreline_m`` or, without one, the lowest
  drainage path traced by flow routing (:func:`aavsim.terrain_io.trace_centreline`).
- ``kind = "procedural"`` generates the valley (:func:`aavsim.procedural.generate_valley`) and
  its channel, unless ``river.centreline_m`` names another.

Grids are cached per process by their inputs (a campaign loads a scenario once per episode).
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import logging
import math
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from aavsim import terrain
from aavsim.errors import ConfigError

if TYPE_CHECKING:  # config calls this module; the dataclasses are only annotations here
    from aavsim.config import Scenario

FloatArray = NDArray[np.float64]
log = logging.getLogger("aavsim")

#: The map of a procedural valley when the scenario names none (m).
PROCEDURAL_P_RANGE_M = (-150.0, 150.0)
PROCEDURAL_Q_RANGE_M = (-450.0, 150.0)
#: Steepest ground a vehicle may start on (m/m across its footprint): past the tyres' friction on
#: wet earth (μ = 0.55, 29°) no brake holds it, and a spur that steep puts the chassis inside it.
MAX_START_SLOPE = 0.55


def nodes(rng: tuple[float, float], cell_m: float) -> FloatArray:
    """Node coordinates ``lo + i·cell`` for i = 0 … floor((hi − lo)/cell) (m)."""
    n = math.floor((rng[1] - rng[0]) / cell_m + 1e-9) + 1
    return rng[0] + cell_m * np.arange(n, dtype=float)


def _base_dir(source: str) -> Path:
    """The folder a scenario's relative paths start from (the package's for a built-in)."""
    path = Path(source)
    if path.is_file():
        return path.resolve().parent
    return Path(str(importlib.resources.files("aavsim.scenarios")))


#: Most samples of a terrain grid (float64 while built; the MuJoCo heightfield holds the same).
MAX_GRID_SAMPLES = 4_000_000


def _check_size(s: Scenario, n: int) -> None:
    if n > MAX_GRID_SAMPLES:
        raise ConfigError(s.source, "physics.heightfield_cell_m",
                          f"the terrain grid of this map would have {n} samples, at most {MAX_GRID_SAMPLES} "
                          f"fit in memory; raise heightfield_cell_m (up to 10 m) or shrink "
                          f"terrain.p_range_m/q_range_m, got {s.physics.heightfield_cell_m:g}")


def resolve(s: Scenario) -> Scenario:
    """``s`` with its map ranges filled in and, for a grid world, ``terrain.grid`` built."""
    t = s.terrain
    if t.kind == "valley" and s.river.centreline_m is None and s.river.centreline_file is None:
        return s
    if t.kind != "heightmap" and t.file is not None:
        raise ConfigError(s.source, "terrain.file", f"is read only with kind = \"heightmap\", got kind = {t.kind!r}")
    cell = s.physics.heightfield_cell_m
    p_rng, q_rng = t.p_range_m, t.q_range_m
    if t.kind == "procedural":
        half = 0.5 * t.procedural.channel_width_m
        if t.procedural.bank_width_m > half:
            raise ConfigError(s.source, "terrain.procedural.bank_width_m",
                              f"expected at most channel_width_m / 2 = {half:g} m, got {t.procedural.bank_width_m:g}")
        p_rng = PROCEDURAL_P_RANGE_M if math.isnan(p_rng[0]) else p_rng
        q_rng = PROCEDURAL_Q_RANGE_M if math.isnan(q_rng[0]) else q_rng
    if t.kind != "heightmap":
        _check_size(s, len(nodes(p_rng, cell)) * len(nodes(q_rng, cell)))
    s = _read_centreline_file(s)
    key = _key(s, p_rng, q_rng)
    grid, p_rng, q_rng = _grid(key, s.source)
    _check_river(s, grid)
    t = dataclasses.replace(t, p_range_m=p_rng, q_range_m=q_rng, grid=grid, grid_digest=grid.digest)
    return dataclasses.replace(s, terrain=t)


def _read_centreline_file(s: Scenario) -> Scenario:
    """``s`` with ``river.centreline_file`` read into ``river.centreline_m`` (GeoJSON LineString)."""
    import json

    r = s.river
    if r.centreline_file is None:
        return s
    if r.centreline_m is not None:
        raise ConfigError(s.source, "river.centreline_file",
                          "expected either centreline_m or centreline_file, not both")
    path = _base_dir(s.source) / r.centreline_file
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        geoms = [data] if data.get("type") != "FeatureCollection" else [f.get("geometry", {}) for f in data["features"]]
        geoms = [g.get("geometry", g) for g in geoms]
        line = next(g["coordinates"] for g in geoms if g.get("type") == "LineString")
        pts = tuple((float(x), float(y)) for x, y, *_ in line)
    except FileNotFoundError:
        raise ConfigError(s.source, "river.centreline_file", f"no such file {str(path)!r}") from None
    except (OSError, ValueError, KeyError, TypeError, AttributeError, StopIteration) as exc:
        raise ConfigError(s.source, "river.centreline_file",
                          f"expected a GeoJSON LineString of [p, q] points in {str(path)!r} ({type(exc).__name__})"
                          ) from None
    return dataclasses.replace(s, river=dataclasses.replace(r, centreline_m=pts))


def _key(s: Scenario, p_rng: tuple[float, float], q_rng: tuple[float, float]) -> tuple[Any, ...]:
    """What the grid depends on (hashable; a raster by its path, size and modification time)."""
    t = s.terrain
    raster: tuple[Any, ...] = ()
    if t.kind == "heightmap":
        if t.file is None:
            raise ConfigError(s.source, "terrain.file", "expected the path of a raster (GeoTIFF, ASCII grid, ...) "
                              "with kind = \"heightmap\"")
        path = (_base_dir(s.source) / t.file)
        st = path.stat() if path.is_file() else None
        raster = (str(path), st.st_size if st else -1, st.st_mtime_ns if st else -1)
    return (t.kind, t.slope_west, t.slope_east, p_rng, q_rng, raster, t.origin_m, t.procedural,
            s.river.centreline_m, s.physics.heightfield_cell_m)


def _crop(r: tuple[float, float]) -> tuple[float, float] | None:
    """A map range the scenario named, or None where it left it to the raster."""
    return None if math.isnan(r[0]) else r


@lru_cache(maxsize=16)
def _grid(key: tuple[Any, ...], source: str) -> tuple[terrain.TerrainGrid, tuple[float, float],
                                                      tuple[float, float]]:
    kind, sw, se, p_rng, q_rng, raster, origin, proc, centreline, cell = key
    own: FloatArray | None = None
    if kind == "heightmap":
        from aavsim import terrain_io

        hm = terrain_io.read_heightmap(Path(raster[0]), origin_m=origin, p_range_m=_crop(p_rng),
                                       q_range_m=_crop(q_rng), cell_m=cell, source=source)
        for line in hm.log:
            log.info("%s: %s", source, line)
        p, q, z = hm.p_nodes, hm.q_nodes, hm.z
        p_rng = p_rng if _crop(p_rng) else (float(p[0]), float(p[-1]))
        q_rng = q_rng if _crop(q_rng) else (float(q[0]), float(q[-1]))
        if z.size > MAX_GRID_SAMPLES:
            raise ConfigError(source, "physics.heightfield_cell_m",
                              f"the terrain grid of this raster would have {z.size} samples, at most "
                              f"{MAX_GRID_SAMPLES} fit in memory; raise heightfield_cell_m (up to 10 m) or "
                              f"crop with terrain.p_range_m/q_range_m, got {cell:g}")
    else:
        p, q = nodes(p_rng, cell), nodes(q_rng, cell)
        if kind == "procedural":
            from aavsim import procedural

            valley = procedural.generate_valley(p, q, **dataclasses.asdict(proc))
            z, own = valley.z, valley.centreline_m
        else:
            pp = np.broadcast_to(p, (len(q), len(p)))
            z = np.where(pp < 0.0, -sw * pp, se * pp)
    channel = _centreline(centreline, own, p, q, z, source, p_rng, q_rng)
    return terrain.build_grid(p, q, z, channel), p_rng, q_rng


def _centreline(given: Any, own: FloatArray | None, p: FloatArray, q: FloatArray, z: FloatArray, source: str,
                p_rng: tuple[float, float], q_rng: tuple[float, float]) -> FloatArray:
    """The channel: the scenario's (checked inside the map), the generator's or a traced one."""
    if given is not None:
        line = np.asarray(given, dtype=float)
        if len(line) < 2:
            raise ConfigError(source, "river.centreline_m", f"expected at least 2 points [p, q], got {len(line)}")
        out = ~((p[0] <= line[:, 0]) & (line[:, 0] <= p[-1]) & (q[0] <= line[:, 1]) & (line[:, 1] <= q[-1]))
        if out.any():
            k = int(np.flatnonzero(out)[0])
            raise ConfigError(source, "river.centreline_m",
                              f"expected points inside the map p in [{p[0]:g}, {p[-1]:g}], q in [{q[0]:g}, "
                              f"{q[-1]:g}] m; point {k} {line[k].tolist()} leaves it")
        return line
    if own is None:
        from aavsim import terrain_io

        try:
            own = _smooth(terrain_io.trace_centreline(p, q, z))
        except ValueError as exc:
            raise ConfigError(source, "river.centreline_m",
                              f"none given and none could be traced from the terrain ({exc}); give one") from None
    return _clip_to_map(np.asarray(own, dtype=float), p, q)


#: Points of the moving average that smooths a traced centreline (a D8 path steps by 45°).
TRACE_SMOOTHING_POINTS = 9


def _smooth(line: FloatArray) -> FloatArray:
    """A traced D8 path's staircase smoothed by a moving average (ends kept), so that the
    channel's tangent, which steers the current, turns smoothly."""
    from scipy.ndimage import uniform_filter1d

    if len(line) <= TRACE_SMOOTHING_POINTS:
        return line
    out = uniform_filter1d(line, TRACE_SMOOTHING_POINTS, axis=0, mode="nearest")
    out[0], out[-1] = line[0], line[-1]
    return out


def _clip_to_map(line: FloatArray, p: FloatArray, q: FloatArray) -> FloatArray:
    """The part of a polyline inside the map (its points clamped to the map's edges)."""
    inside = (p[0] <= line[:, 0]) & (line[:, 0] <= p[-1]) & (q[0] <= line[:, 1]) & (line[:, 1] <= q[-1])
    idx = np.flatnonzero(inside)
    lo, hi = (max(int(idx[0]) - 1, 0), min(int(idx[-1]) + 2, len(line))) if idx.size else (0, len(line))
    part = line[lo:hi].copy()
    part[:, 0] = np.clip(part[:, 0], p[0], p[-1])
    part[:, 1] = np.clip(part[:, 1], q[0], q[-1])
    return part


def terrain_grid(s: Scenario) -> terrain.TerrainGrid:
    """The scenario's grid; for the analytic V, the V's planes sampled every
    ``physics.heightfield_cell_m`` over the map with its river along the floor p = 0."""
    if s.terrain.grid is not None:
        return s.terrain.grid
    t, cell = s.terrain, s.physics.heightfield_cell_m
    p, q = nodes(t.p_range_m, cell), nodes(t.q_range_m, cell)
    _check_size(s, len(p) * len(q))
    pp = np.broadcast_to(p, (len(q), len(p)))
    z = np.where(pp < 0.0, -t.slope_west * pp, t.slope_east * pp)
    return terrain.build_grid(p, q, z, [[0.0, float(q[-1])], [0.0, float(q[0])]])


def _check_river(s: Scenario, grid: terrain.TerrainGrid) -> None:
    """The channel runs downhill and holds water along its whole length at ``depth_ref_m``."""
    st = grid.centreline_m
    raw = terrain.sample(grid, terrain.Z, st[:, 0], st[:, 1])
    rise = raw - grid.bed_m
    k = int(np.argmax(rise))
    if rise[k] > terrain.MAX_BED_RISE_M:
        raise ConfigError(s.source, "river.centreline_m",
                          f"expected a channel that runs downhill (its bed may rise at most "
                          f"{terrain.MAX_BED_RISE_M:g} m downstream), but at ({st[k, 0]:.1f}, {st[k, 1]:.1f}) m it is "
                          f"{rise[k]:.2f} m above the bed upstream; list the points upstream first")
    d_ref = s.river.depth_ref_m
    wet = terrain.depth(grid, st[:, 0], st[:, 1], d_ref) > 0.0
    if not wet.all():
        k = int(np.flatnonzero(~wet)[0])
        raise ConfigError(s.source, "river.depth_ref_m",
                          f"expected a river with water along its channel, but at ({st[k, 0]:.1f}, {st[k, 1]:.1f}) m "
                          f"the channel is dry at depth_ref_m = {d_ref:g} m; raise depth_ref_m above "
                          f"{float(rise.max()):.2f} m or move the centreline")


def check_starts(s: Scenario) -> None:
    """On a grid terrain: victims in the water, vehicles on ground they can stand on."""
    grid = s.terrain.grid
    if grid is None:
        return
    d_ref = s.river.depth_ref_m
    for i, tgt in enumerate(s.targets):
        if float(grid.depth(tgt.p_m, tgt.q_m, d_ref)) <= 0.0:
            z = float(grid.elevation(tgt.p_m, tgt.q_m))
            raise ConfigError(s.source, f"targets[{i}]",
                              f"expected a victim in the river, got ({tgt.p_m:g}, {tgt.q_m:g}) m on dry land "
                              f"(ground {z:.2f} m high, not flooded at depth_ref_m = {d_ref:g} m)")
    for i, v in enumerate(s.vehicles):
        slope = footprint_slope(grid, s.vehicle.wheelbase_m, s.vehicle.track_m, v.p_m, v.q_m, v.heading_rad)
        if slope > MAX_START_SLOPE:
            raise ConfigError(s.source, f"vehicles[{i}]",
                              f"expected a start on ground a vehicle can stand on (slope <= {MAX_START_SLOPE:g} "
                              f"across its footprint), got ({v.p_m:g}, {v.q_m:g}) m where it is {slope:.2f}: the "
                              "chassis would sit inside the terrain")


def footprint_slope(grid: terrain.TerrainGrid, wheelbase_m: float, track_m: float, p: float, q: float,
                    heading: float) -> float:
    """Largest ground slope (m/m) between the corners of a vehicle's wheel footprint and its centre."""
    half_l, hw = 0.5 * wheelbase_m, 0.5 * track_m
    c, sn = math.cos(heading), math.sin(heading)
    corners = np.array([[a * c - b * sn, a * sn + b * c] for a in (half_l, -half_l) for b in (hw, -hw)])
    zc = float(grid.elevation(p, q))
    zk = grid.elevation(p + corners[:, 0], q + corners[:, 1])
    return float(np.max(np.abs(zk - zc) / np.hypot(corners[:, 0], corners[:, 1])))

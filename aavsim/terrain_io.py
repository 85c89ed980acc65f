"""Terrain rasters in and out: read a DEM onto the map's nodes, write one, trace its river.

Conventions: p points east, q north (m). A map is node-registered: ``z[j, i]`` is the elevation at
``(p_nodes[i], q_nodes[j])``, both axes ascending with the same spacing ``cell_m``. A raster's
coordinates (x, y) map to ``(p, q) = (x − origin_x, y − origin_y)``.

:func:`read_heightmap` reads band 1 of any raster GDAL opens (GeoTIFF, ESRI ASCII grid, …) with
rasterio and resamples it bilinearly (in the raster's pixel-centre grid) onto the nodes; a node on
a pixel centre takes that pixel's value exactly, so :func:`write_geotiff` → :func:`read_heightmap`
gives the same bits. A geographic raster (degrees) is first reprojected to its UTM zone.
:func:`trace_centreline` finds a map's river as its main drainage path (pysheds flow routing).

rasterio and pysheds are imported inside the functions that need them: importing this module (and
the CLI) costs neither.
"""

from __future__ import annotations

import json
import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aavsim.errors import ConfigError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: ``Heightmap.crs`` of a raster without a CRS: its coordinates are taken as local metres.
NO_CRS = "none (local metres)"
#: A fractional pixel coordinate this close to an integer is that pixel's centre (exact value).
SNAP_PX = 1e-9
#: How far (m) a map range may pass the raster's outermost pixel centres (rounding of the bounds).
RANGE_TOL_M = 1e-6
#: Decimals the default map's first node is rounded to (m): a decimal origin survives the half-pixel
#: shift between a raster's corner and its first pixel centre.
NODE_DECIMALS = 9
#: Latitudes UTM covers (degrees); a geographic raster centred outside cannot be reprojected.
UTM_LAT_RANGE_DEG = (-80.0, 84.0)
#: pysheds' D8 direction codes for the neighbours [N, NE, E, SE, S, SW, W, NW] (its default).
D8_DIRMAP = (64, 128, 1, 2, 4, 8, 16, 32)
#: (row, column) offsets of those neighbours in a north-up array (row 0 = north).
D8_OFFSETS = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
#: pysheds ``resolve_flats`` step (m): far below a DEM's precision, far above float64's spacing at
#: any elevation on Earth (1.8e-12 m at 8.8 km).
FLAT_EPS_M = 1e-9
#: Most fill-and-resolve rounds of the flow routing's DEM conditioning.
MAX_CONDITIONING_ROUNDS = 3


@dataclass(frozen=True)
class Heightmap:
    """A raster resampled onto the map's nodes.

    Attributes:
        p_nodes: (nx,) east coordinates of the node columns, ascending (m).
        q_nodes: (ny,) north coordinates of the node rows, ascending (m).
        z: (ny, nx) float64 elevations (m), ``z[j, i]`` at ``(p_nodes[i], q_nodes[j])``.
        crs: the CRS the map's coordinates are in ("EPSG:32633"; the UTM zone of a reprojected
            geographic raster), or :data:`NO_CRS`.
        log: messages worth logging (a reprojection, a missing geotransform, a band scale).
    """

    p_nodes: FloatArray
    q_nodes: FloatArray
    z: FloatArray
    crs: str
    log: tuple[str, ...]


@dataclass(frozen=True)
class _Raster:
    """Band 1 of a raster in a metric CRS: values (NaN = nodata), geotransform, provenance."""

    data: FloatArray
    transform: Any  # affine.Affine
    crs: str
    nodata_note: str
    log: tuple[str, ...]


@dataclass(frozen=True)
class _Axis:
    """Pixel centres along one raster axis in map metres: ``start + step·k`` for k = 0 … n − 1."""

    start: float
    step: float
    n: int

    @property
    def lo(self) -> float:
        """Smallest pixel-centre coordinate (m)."""
        return min(self.start, self.start + self.step * (self.n - 1))

    @property
    def hi(self) -> float:
        """Largest pixel-centre coordinate (m)."""
        return max(self.start, self.start + self.step * (self.n - 1))

    def centre(self, k: ArrayLike) -> FloatArray:
        """Coordinates (m) of pixel indices ``k``."""
        return self.start + self.step * np.asarray(k, dtype=np.float64)


def _fmt(x: float) -> str:
    """A length or coordinate in messages: at most 3 decimals, no trailing zeros."""
    s = f"{x:.3f}".rstrip("0").rstrip(".")
    return "0" if s == "-0" else s


def _crs_label(crs: Any) -> str:
    """"EPSG:n" of a rasterio CRS, else its WKT name."""
    epsg = crs.to_epsg()
    if epsg is not None:
        return f"EPSG:{epsg}"
    match = re.match(r'^\s*\w+\["([^"]*)"', crs.to_wkt())
    return f'"{match.group(1)}" (no EPSG code)' if match else "a CRS without EPSG code"


def _read_band(path: Path, source: str) -> tuple[FloatArray, Any, Any, str, list[str]]:
    """Band 1 as float64 (NaN where masked or non-finite), transform, CRS, nodata note, log."""
    import rasterio
    from rasterio.errors import NotGeoreferencedWarning, RasterioError

    if not path.is_file():
        raise ConfigError(source, "terrain.file", f"no such raster file '{path}'")
    log: list[str] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", NotGeoreferencedWarning)
            with rasterio.open(path) as ds:
                band = ds.read(1, masked=True)
                transform, crs, nodata = ds.transform, ds.crs, ds.nodata
                scale, offset = float(ds.scales[0]), float(ds.offsets[0])
    except RasterioError as exc:
        reason = " ".join(str(exc).split())
        raise ConfigError(source, "terrain.file", f"'{path}' cannot be read as a raster ({reason})") from exc
    for w in caught:
        if issubclass(w.category, NotGeoreferencedWarning):
            log.append(f"{path.name}: no geotransform; pixel (column, row) taken as (x, y) in metres")
            break
    for w in caught:  # the others go on as they came
        if not issubclass(w.category, NotGeoreferencedWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    data = np.ma.filled(band.astype(np.float64), np.nan)
    if scale != 1.0 or offset != 0.0:
        data = data * scale + offset
        log.append(f"{path.name}: applied the band's scale {scale:g} and offset {offset:g}")
    data[~np.isfinite(data)] = np.nan
    note = "NaN" if nodata is None or math.isnan(nodata) else f"the nodata value {nodata:g} or NaN"
    return data, transform, crs, note, log


def _load(path: Path, source: str) -> _Raster:
    """Read band 1 and bring it into a metric CRS (reproject a geographic one to UTM)."""
    from rasterio.errors import CRSError

    data, transform, crs, note, log = _read_band(path, source)
    if transform.b != 0.0 or transform.d != 0.0:
        raise ConfigError(source, "terrain.file", f"'{path}' has a rotated or sheared geotransform ({transform.b:g}, "
                          f"{transform.d:g}); allowed: a north-up or south-up raster")
    if crs is None:
        return _Raster(data, transform, NO_CRS, note, tuple(log))
    label = _crs_label(crs)
    if crs.is_geographic:
        data, transform, label, line = _reproject_to_utm(data, transform, crs, label, source)
        return _Raster(data, transform, label, note, (*log, line))
    try:
        unit, factor = crs.linear_units_factor
    except CRSError as exc:
        raise ConfigError(source, "terrain.file", f"'{path}' is in {label}, which has no linear unit; allowed: a "
                          "projected CRS in metres, a geographic CRS (reprojected to UTM) or none") from exc
    if not math.isclose(factor, 1.0, rel_tol=1e-12):
        raise ConfigError(source, "terrain.file", f"'{path}' is in {label}, whose unit is the {unit} "
                          f"({factor:g} m); allowed: a projected CRS in metres, a geographic CRS (reprojected to "
                          "UTM) or none")
    return _Raster(data, transform, label, note, tuple(log))


def _shifted(t: Any, cols: float, rows: float) -> Any:
    """The affine transform ``t`` with its origin moved to pixel (``cols``, ``rows``)."""
    return type(t)(t.a, t.b, t.c + t.a * cols + t.b * rows, t.d, t.e, t.f + t.d * cols + t.e * rows)


def _utm_epsg(lon_deg: float, lat_deg: float) -> tuple[int, str]:
    """EPSG code (WGS 84 / UTM, 326xx north, 327xx south) and name of the zone of a point."""
    zone = math.floor((lon_deg + 180.0) / 6.0) % 60 + 1
    north = lat_deg >= 0.0
    return (32600 if north else 32700) + zone, f"UTM zone {zone}{'N' if north else 'S'}"


def _reproject_to_utm(data: FloatArray, transform: Any, crs: Any, label: str,
                      source: str) -> tuple[FloatArray, Any, str, str]:
    """Warp a geographic raster to the UTM zone of its centre (bilinear), trimmed to its footprint.

    The resolution is GDAL's suggestion (about the source's); GDAL's warper approximates the
    transformation to within 1/8 pixel. The result is trimmed to a window inside the source's
    footprint, so that the default map (the whole raster) has no empty corners.

    Returns:
        The warped values (NaN = nodata), their transform, the UTM CRS label and a log line.
    """
    from rasterio.crs import CRS
    from rasterio.errors import RasterioError
    from rasterio.transform import array_bounds
    from rasterio.warp import Resampling, calculate_default_transform, reproject
    from rasterio.warp import transform as warp_points

    h, w = data.shape
    centre = _shifted(transform, w / 2.0, h / 2.0)
    cx, cy = centre.c, centre.f
    try:
        lons, lats = warp_points(crs, CRS.from_epsg(4326), [cx], [cy])
    except RasterioError as exc:
        raise ConfigError(source, "terrain.file", f"the raster in {label} cannot be reprojected to UTM: its "
                          f"centre has no longitude/latitude ({' '.join(str(exc).split())})") from exc
    lon, lat = float(lons[0]), float(lats[0])
    lo_lat, hi_lat = UTM_LAT_RANGE_DEG
    if not (math.isfinite(lon) and lo_lat <= lat <= hi_lat):
        raise ConfigError(source, "terrain.file", f"the raster in {label} is centred at lon {lon:g}, lat {lat:g} "
                          f"degrees and cannot be reprojected to UTM; allowed: a centre between latitudes "
                          f"{lo_lat:g} and {hi_lat:g} degrees, or a projected raster in metres")
    epsg, zone = _utm_epsg(lon, lat)
    dst_crs = CRS.from_epsg(epsg)
    common = {"src_transform": transform, "src_crs": crs, "src_nodata": np.nan, "dst_crs": dst_crs,
              "dst_nodata": np.nan, "resampling": Resampling.bilinear}
    try:
        dst_transform, dw, dh = calculate_default_transform(crs, dst_crs, w, h, *array_bounds(h, w, transform))
        out = np.full((dh, dw), np.nan)
        reproject(data, out, dst_transform=dst_transform, **common)
        footprint = np.full((dh, dw), np.nan)
        reproject(np.ones_like(data), footprint, dst_transform=dst_transform, **common)
    except (RasterioError, ValueError) as exc:
        raise ConfigError(source, "terrain.file", f"the raster in {label} cannot be reprojected to {zone} "
                          f"(EPSG:{epsg}): {' '.join(str(exc).split())}") from exc
    r0, r1, c0, c1 = _inscribed_window(np.isfinite(footprint))
    if r1 - r0 < 2 or c1 - c0 < 2:
        raise ConfigError(source, "terrain.file", f"the raster in {label} reprojected to {zone} (EPSG:{epsg}) "
                          "leaves fewer than 2×2 pixels inside its footprint; allowed: a larger raster")
    line = (f"reprojected {label} to {zone} (EPSG:{epsg}), bilinear: {w}×{h} pixels to {c1 - c0}×{r1 - r0} of "
            f"{_fmt(abs(dst_transform.a))}×{_fmt(abs(dst_transform.e))} m (trimmed to the source's footprint)")
    return out[r0:r1, c0:c1], _shifted(dst_transform, c0, r0), f"EPSG:{epsg}", line


def _inscribed_window(inside: NDArray[np.bool_]) -> tuple[int, int, int, int]:
    """A large row/column window ``[r0, r1) × [c0, c1)`` whose cells are all ``inside``.

    Greedy: trims the edge row or column with the largest share of outside cells until none is left
    (a warped raster's footprint is a slightly rotated, nearly rectangular quadrilateral).
    """
    r0, r1, c0, c1 = 0, inside.shape[0], 0, inside.shape[1]
    while r0 < r1 and c0 < c1:
        shares = (1.0 - inside[r0, c0:c1].mean(), 1.0 - inside[r1 - 1, c0:c1].mean(),
                  1.0 - inside[r0:r1, c0].mean(), 1.0 - inside[r0:r1, c1 - 1].mean())
        worst = int(np.argmax(shares))
        if shares[worst] == 0.0:
            break
        if worst == 0:
            r0 += 1
        elif worst == 1:
            r1 -= 1
        elif worst == 2:
            c0 += 1
        else:
            c1 -= 1
    return r0, r1, c0, c1


def _nodes(axis: _Axis, rng: tuple[float, float] | None, cell_m: float, name: str,
           source: str) -> FloatArray:
    """The map's nodes along one axis: ``lo + k·cell_m`` over the range (default: the raster's)."""
    field = f"terrain.{name}_range_m"
    where = f"the raster's pixel centres span {name} ∈ [{_fmt(axis.lo)}, {_fmt(axis.hi)}] m"
    if rng is None:
        lo, hi = round(axis.lo, NODE_DECIMALS), axis.hi
        what = f"the raster's extent (pixel centres at {name} ∈ [{_fmt(axis.lo)}, {_fmt(axis.hi)}] m)"
    else:
        lo, hi = float(rng[0]), float(rng[1])
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ConfigError(source, field, f"expected [min, max] with min < max, got [{lo:g}, {hi:g}]")
        if lo < axis.lo - RANGE_TOL_M or hi > axis.hi + RANGE_TOL_M:
            raise ConfigError(source, field, f"[{_fmt(lo)}, {_fmt(hi)}] m reaches outside the raster: {where} "
                              "after the origin shift; allowed: a range inside that extent")
        what = f"[{_fmt(lo)}, {_fmt(hi)}] m"
    n = math.floor((hi - lo) / cell_m + SNAP_PX) + 1
    if n < 2:
        raise ConfigError(source, field, f"{what} gives {n} node at cell_m = {_fmt(cell_m)} m; allowed: a span "
                          "of at least one cell")
    return lo + cell_m * np.arange(n, dtype=np.float64)


def _weights(axis: _Axis, nodes: FloatArray) -> tuple[IntArray, IntArray, FloatArray]:
    """Bilinear stencil along one axis: pixel indices ``k0``, ``k1`` and the weight of ``k1``.

    A node within :data:`SNAP_PX` pixel of a centre gets weight 0 (that pixel alone).
    """
    f = np.clip((nodes - axis.start) / axis.step, 0.0, axis.n - 1.0)
    k = np.rint(f)
    f = np.where(np.abs(f - k) <= SNAP_PX, k, f)
    k0 = np.minimum(np.floor(f), axis.n - 1).astype(np.int64)
    w = f - k0
    k1 = np.minimum(k0 + 1, axis.n - 1)
    return k0, k1, w


def _lerp(a: FloatArray, b: FloatArray, w: FloatArray) -> FloatArray:
    """``(1 − w)·a + w·b``, and exactly ``a`` where ``w == 0`` (even if ``b`` is NaN)."""
    return np.where(w == 0.0, a, (1.0 - w) * a + w * b)


def _nodata_error(ps: FloatArray, qs: FloatArray, note: str, source: str) -> ConfigError:
    """The error naming the nodata pixels (centres ``ps``, ``qs`` in m) a map would need."""
    count = ps.size
    return ConfigError(source, "terrain.file", f"{count} nodata cell{'s' if count > 1 else ''} ({note}) where the "
                       f"map needs values, at p ∈ [{_fmt(ps.min())}, {_fmt(ps.max())}] m, q ∈ [{_fmt(qs.min())}, "
                       f"{_fmt(qs.max())}] m; allowed: a map whose cells all have data (crop it with "
                       "terrain.p_range_m/q_range_m)")


def _resample(raster: _Raster, ax_p: _Axis, ax_q: _Axis, p_nodes: FloatArray, q_nodes: FloatArray,
              source: str) -> FloatArray:
    """Bilinear values (ny, nx) at the nodes; a nodata pixel in any node's stencil is an error."""
    c0, c1, wc = _weights(ax_p, p_nodes)
    r0, r1, wr = _weights(ax_q, q_nodes)
    cols = np.unique(np.concatenate([c0, c1[wc > 0.0]]))
    rows = np.unique(np.concatenate([r0, r1[wr > 0.0]]))
    bad = np.isnan(raster.data[np.ix_(rows, cols)])
    if bad.any():
        jj, ii = np.nonzero(bad)
        raise _nodata_error(ax_p.centre(cols[ii]), ax_q.centre(rows[jj]), raster.nodata_note, source)
    d = raster.data
    wc2 = wc[None, :]
    low = _lerp(d[np.ix_(r0, c0)], d[np.ix_(r0, c1)], wc2)
    high = _lerp(d[np.ix_(r1, c0)], d[np.ix_(r1, c1)], wc2)
    return _lerp(low, high, wr[:, None])


def read_heightmap(path: Path, *, origin_m: tuple[float, float], p_range_m: tuple[float, float] | None,
                   q_range_m: tuple[float, float] | None, cell_m: float, source: str) -> Heightmap:
    """Read band 1 of a raster and resample it (bilinear) onto the map's nodes.

    A projected CRS in metres, or none (local metres), is used as it is; a geographic one is
    reprojected to the UTM zone of its centre first (bilinear, trimmed to the source's footprint),
    and its map coordinates are then UTM metres.

    Args:
        path: the raster file (any format GDAL reads).
        origin_m: raster coordinates (x, y) of p = q = 0, in the map's CRS (m).
        p_range_m: [min, max] east extent of the map (m); ``None``: the raster's pixel-centre extent.
        q_range_m: [min, max] north extent of the map (m); ``None``: likewise.
        cell_m: node spacing (m), > 0.
        source: what names the request in error messages (the scenario file).

    Returns:
        The nodes ``range[0] + k·cell_m`` for k = 0 … floor(span / cell_m) along each axis, and z.

    Raises:
        ConfigError: the file is missing or unreadable, its CRS is unusable, the map reaches outside
            it, has fewer than 2 nodes along an axis, or needs a nodata pixel.
    """
    if not (math.isfinite(cell_m) and cell_m > 0.0):
        raise ConfigError(source, "terrain.cell_m", f"expected a number > 0, got {cell_m!r}")
    raster = _load(Path(path), source)
    t = raster.transform
    ny, nx = raster.data.shape
    ax_p = _Axis(t.c + 0.5 * t.a - origin_m[0], t.a, nx)
    ax_q = _Axis(t.f + 0.5 * t.e - origin_m[1], t.e, ny)
    p_nodes = _nodes(ax_p, p_range_m, cell_m, "p", source)
    q_nodes = _nodes(ax_q, q_range_m, cell_m, "q", source)
    z = _resample(raster, ax_p, ax_q, p_nodes, q_nodes, source)
    return Heightmap(p_nodes, q_nodes, np.ascontiguousarray(z, dtype=np.float64), raster.crs, raster.log)


def _grid_cells(p_nodes: ArrayLike, q_nodes: ArrayLike, z: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray,
                                                                                   float, float]:
    """Validated node axes and z, and the cell sizes (dp, dq) in metres."""
    p = np.asarray(p_nodes, dtype=np.float64)
    q = np.asarray(q_nodes, dtype=np.float64)
    zz = np.asarray(z, dtype=np.float64)
    if p.ndim != 1 or q.ndim != 1 or p.size < 2 or q.size < 2 or zz.shape != (q.size, p.size):
        raise ValueError(f"expected p_nodes (nx ≥ 2,), q_nodes (ny ≥ 2,) and z (ny, nx); got {p.shape}, "
                         f"{q.shape}, {zz.shape}")
    dp, dq = (p[-1] - p[0]) / (p.size - 1), (q[-1] - q[0]) / (q.size - 1)
    for name, axis, d in (("p_nodes", p, dp), ("q_nodes", q, dq)):
        if not (d > 0.0 and np.allclose(np.diff(axis), d, rtol=1e-9, atol=0.0)):
            raise ValueError(f"{name} must be ascending with equal spacing")
    return p, q, zz, float(dp), float(dq)


def write_geotiff(path: Path, p_nodes: ArrayLike, q_nodes: ArrayLike, z: ArrayLike, *,
                  crs: str | None = None) -> None:
    """Write a map as a float64 GeoTIFF, north-up, with its pixel centres at the nodes.

    Args:
        path: the file to write (overwritten).
        p_nodes: (nx,) ascending, equally spaced east coordinates (m).
        q_nodes: (ny,) ascending north coordinates with the same spacing (m).
        z: (ny, nx) elevations (m), ``z[j, i]`` at ``(p_nodes[i], q_nodes[j])``.
        crs: the CRS to record ("EPSG:32633"); ``None``: none (local metres).

    Raises:
        ValueError: the axes are not ascending and equally spaced with the same cell, or z's shape
            does not match them.
    """
    import rasterio
    from rasterio.transform import Affine

    p, q, zz, dp, dq = _grid_cells(p_nodes, q_nodes, z)
    if not math.isclose(dp, dq, rel_tol=1e-9):
        raise ValueError(f"p_nodes and q_nodes must share one spacing, got {dp:g} and {dq:g} m")
    transform = Affine(dp, 0.0, p[0] - dp / 2.0, 0.0, -dp, q[-1] + dp / 2.0)
    profile = {"driver": "GTiff", "height": q.size, "width": p.size, "count": 1, "dtype": "float64",
               "crs": crs, "transform": transform}
    with rasterio.open(Path(path), "w", **profile) as ds:
        ds.write(np.ascontiguousarray(zz[::-1]), 1)


def write_centreline_geojson(path: Path, centreline_m: ArrayLike) -> None:
    """Write a centreline as a GeoJSON FeatureCollection of one LineString, upstream first.

    The coordinates are map (p, q) metres, not longitude/latitude.

    Args:
        path: the file to write (overwritten).
        centreline_m: (K ≥ 2, 2) points (p, q) in metres, upstream first.

    Raises:
        ValueError: the centreline is not (K ≥ 2, 2) finite numbers.
    """
    line = np.asarray(centreline_m, dtype=np.float64)
    if line.ndim != 2 or line.shape[0] < 2 or line.shape[1] != 2 or not np.isfinite(line).all():
        raise ValueError(f"expected a (K >= 2, 2) array of finite (p, q), got shape {line.shape}")
    feature = {"type": "Feature",
               "properties": {"name": "river centreline", "upstream_first": True,
                              "coordinates": "map (p east, q north) in metres"},
               "geometry": {"type": "LineString", "coordinates": [[float(p), float(q)] for p, q in line]}}
    collection = {"type": "FeatureCollection", "features": [feature]}
    Path(path).write_text(json.dumps(collection, indent=1) + "\n", encoding="utf-8")


def _flow_routing(z_north_up: FloatArray, affine: Any, weights: FloatArray | None = None) -> tuple[IntArray,
                                                                                                 FloatArray]:
    """pysheds D8 flow directions and (weighted) accumulation of a north-up DEM.

    Fills pits, then depressions, resolves flats, and routes D8 with :data:`D8_DIRMAP`; every cell
    of the array's edge is an outlet. ``weights``: each cell's own contribution (default 1).

    ``resolve_flats`` inflates a flat by ``eps`` per step of its drainage gradient; pysheds'
    default (1e-5 m, at most 1000 steps) lifts a large filled flat above its shores and leaves new
    pits that cut the flow (they cut part of the built-in ``heightmap`` scenario's valley off its
    outlet). :data:`FLAT_EPS_M` and a step limit of the grid's size avoid that; should an inland
    pit or flat remain, the fill and the resolution are repeated (at most
    :data:`MAX_CONDITIONING_ROUNDS` rounds). A flat that spills only over the array's edge has no
    lower neighbour to drain to and may keep a pit: only the first, open-edge routing meets one.
    """
    from pysheds.grid import Grid
    from pysheds.sview import Raster, ViewFinder

    view = ViewFinder(affine=affine, shape=z_north_up.shape, nodata=np.nan)
    grid = Grid(viewfinder=view)
    dem = grid.fill_pits(Raster(np.array(z_north_up, dtype=np.float64), viewfinder=view))
    inland = ~_edge_mask(z_north_up.shape)
    for _ in range(MAX_CONDITIONING_ROUNDS):
        dem = grid.resolve_flats(grid.fill_depressions(dem), eps=FLAT_EPS_M, max_iter=z_north_up.size)
        fdir = grid.flowdir(dem, dirmap=D8_DIRMAP)
        if not np.isin(np.asarray(fdir)[inland], (-1, -2)).any():
            break
    w = np.ones(z_north_up.shape) if weights is None else np.asarray(weights, dtype=np.float64)
    if hasattr(np, "in1d"):
        weight_raster = Raster(w, viewfinder=ViewFinder(affine=affine, shape=w.shape, nodata=np.nan))
        acc = np.asarray(grid.accumulation(fdir, weights=weight_raster, dirmap=D8_DIRMAP), dtype=np.float64)
    else:
        acc = _d8_accumulation(np.asarray(fdir, dtype=np.int64), w)
    return np.asarray(fdir, dtype=np.int64), acc


def _d8_accumulation(fdir: IntArray, weights: FloatArray) -> FloatArray:
    """pysheds' weighted D8 accumulation (``sGrid._d8_accumulation``), with ``np.isin``.

    pysheds 0.5's ``Grid.accumulation`` calls ``np.in1d``, which NumPy 2.4 removed; this runs the
    same compiled kernels the same way (used while ``np.in1d`` is missing).
    """
    from pysheds import _sgrid

    fd = np.array(fdir, dtype=np.int64)
    acc = np.where(fd != 0, weights, 0.0)  # 0 is flowdir's nodata_out: a nodata cell carries nothing
    fd[~np.isin(fd, D8_DIRMAP)] = 0
    endnodes = _sgrid._flatten_fdir_numba(fd, D8_DIRMAP).reshape(fd.shape)
    indegree = np.bincount(endnodes.ravel(), minlength=fd.size).astype(np.uint8)
    startnodes = np.arange(fd.size, dtype=np.int64)[indegree == 0]
    return np.asarray(_sgrid._d8_accumulation_iter_numba(acc, endnodes, indegree, startnodes), dtype=np.float64)


def _edge_mask(shape: tuple[int, ...]) -> NDArray[np.bool_]:
    """The cells on an array's outer rows and columns."""
    edge = np.zeros(shape, dtype=np.bool_)
    edge[[0, -1], :] = True
    edge[:, [0, -1]] = True
    return edge


def _outlet(acc: FloatArray) -> tuple[int, int]:
    """The edge cell with the largest accumulation (the first in C order among equals)."""
    flat = int(np.argmax(np.where(_edge_mask(acc.shape), acc, -np.inf)))
    r, c = np.unravel_index(flat, acc.shape)
    return int(r), int(c)


def _route_to(z_north_up: FloatArray, affine: Any, outlet: tuple[int, int]) -> tuple[IntArray, FloatArray]:
    """Flow directions and accumulation with the map's edge closed except at ``outlet``.

    The DEM gets a one-cell rim: a wall above every elevation, but one cell below every elevation
    just outside the outlet, so that all the map drains there (its depressions fill to the spill
    level towards the outlet). The rim carries no flow of its own; it is cropped off the results.
    The low rim cell also drains the outlet's neighbours along the edge: the walk starts again from
    the edge cell with the largest accumulation.
    """
    m, n = z_north_up.shape
    lo, hi = float(z_north_up.min()), float(z_north_up.max())
    padded = np.full((m + 2, n + 2), hi + 1.0 + (hi - lo))
    padded[1:-1, 1:-1] = z_north_up
    r, c = outlet
    rr = 0 if r == 0 else (m + 1 if r == m - 1 else r + 1)
    cc = 0 if c == 0 else (n + 1 if c == n - 1 else c + 1)
    padded[rr, cc] = lo - 1.0 - (hi - lo)
    weights = np.zeros(padded.shape)
    weights[1:-1, 1:-1] = 1.0
    rim_affine = _shifted(affine, -1.0, -1.0)
    fdir, acc = _flow_routing(padded, rim_affine, weights)
    return fdir[1:-1, 1:-1], acc[1:-1, 1:-1]


def _main_stem(fdir: IntArray, acc: FloatArray, outlet: tuple[int, int]) -> list[tuple[int, int]]:
    """(row, column) cells of the main stem from ``outlet`` upstream (north-up arrays).

    Each step goes to the neighbour draining into the current cell with the largest accumulation,
    until no neighbour drains into it or the walk, having left the map's edge, reaches it again.
    """
    m, n = acc.shape
    edge = _edge_mask(acc.shape)
    path = [outlet]
    seen = set(path)
    left_edge = False
    while True:
        r, c = path[-1]
        best: tuple[int, int] | None = None
        best_acc = -np.inf
        for k, (dr, dc) in enumerate(D8_OFFSETS):
            nr, nc = r + dr, c + dc
            if 0 <= nr < m and 0 <= nc < n and fdir[nr, nc] == D8_DIRMAP[(k + 4) % 8] and acc[nr, nc] > best_acc:
                best, best_acc = (nr, nc), float(acc[nr, nc])
        if best is None or best in seen:
            break
        path.append(best)
        seen.add(best)
        if edge[best] and left_edge:
            break
        left_edge = left_edge or not edge[best]
    return path


def trace_centreline(p_nodes: ArrayLike, q_nodes: ArrayLike, z: ArrayLike) -> FloatArray:
    """The river's centreline: the map's main drainage path, by pysheds flow routing.

    The DEM is conditioned (pits and depressions filled, flats resolved), routed D8 and accumulated
    with every edge cell an outlet; the river's outlet is the edge cell with the largest
    accumulation. The routing is then repeated with the map's edge closed except at that outlet
    (a rim wall), so that an edge cell lower than its inland neighbours (a pit where the river
    enters the map, a dip in a noisy bank) does not drain the top of the river out of the map. The
    main stem runs from the outlet upstream, to the neighbour draining into the current cell with
    the largest accumulation, until a cell no neighbour drains into, or the map's edge.

    Args:
        p_nodes: (nx ≥ 2,) ascending, equally spaced east coordinates (m).
        q_nodes: (ny ≥ 2,) ascending, equally spaced north coordinates (m).
        z: (ny, nx) finite elevations (m), ``z[j, i]`` at ``(p_nodes[i], q_nodes[j])``.

    Returns:
        (K ≥ 2, 2) node coordinates (p, q) in metres along the path, upstream first.

    Raises:
        ValueError: bad axes or shapes, a non-finite z, a flat grid, or no path of 2 cells or more.
    """
    from affine import Affine

    p, q, zz, dp, dq = _grid_cells(p_nodes, q_nodes, z)
    if not np.isfinite(zz).all():
        raise ValueError("z must be finite to trace a centreline")
    if float(np.ptp(zz)) == 0.0:
        raise ValueError(f"the grid is flat (z = {zz.flat[0]:g} m everywhere): no drainage path to trace")
    z_north_up = np.ascontiguousarray(zz[::-1])
    affine = Affine(dp, 0.0, p[0] - dp / 2.0, 0.0, -dq, q[-1] + dq / 2.0)
    fdir, acc = _route_to(z_north_up, affine, _outlet(_flow_routing(z_north_up, affine)[1]))
    path = _main_stem(fdir, acc, _outlet(acc))  # the outlet's neighbours on the edge may carry more
    if len(path) < 2:
        raise ValueError("no drainage path of 2 cells or more: the outlet has no upstream neighbour")
    rows = np.array([r for r, _ in path[::-1]], dtype=np.int64)
    cols = np.array([c for _, c in path[::-1]], dtype=np.int64)
    return np.column_stack([p[cols], q[q.size - 1 - rows]])

"""aavsim.terrain_io: rasters read onto the map's nodes, written back, and a river traced through them.

Every raster is made here, in the test's temporary folder (no network, no data files).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from aavsim import terrain_io
from aavsim.errors import ConfigError
from aavsim.terrain_io import NO_CRS, read_heightmap, trace_centreline, write_centreline_geojson, write_geotiff

SRC = "scenario.toml"


def _read(path: Path, **overrides: Any) -> terrain_io.Heightmap:
    """read_heightmap with the whole raster, origin (0, 0) and 1 m cells unless overridden."""
    args: dict[str, Any] = {"origin_m": (0.0, 0.0), "p_range_m": None, "q_range_m": None, "cell_m": 1.0,
                            "source": SRC}
    args.update(overrides)
    return read_heightmap(path, **args)


def _error(path: Path, **overrides: Any) -> str:
    """The message of the ConfigError read_heightmap raises."""
    with pytest.raises(ConfigError) as info:
        _read(path, **overrides)
    return str(info.value)


def _ramp_tif(tmp_path: Path, name: str = "ramp.tif", nx: int = 10, ny: int = 8) -> tuple[Path, np.ndarray]:
    """A 1 m GeoTIFF with pixel centres at p = 0 … nx−1, q = 0 … ny−1 and z = q + 0.1·p."""
    p, q = np.arange(nx, dtype=float), np.arange(ny, dtype=float)
    z = q[:, None] + 0.1 * p[None, :]
    path = tmp_path / name
    write_geotiff(path, p, q, z)
    return path, z


# --- GeoTIFF round trip -----------------------------------------------------------------------------------------


# 1 m and 2.5 m keep the half-cell shifts exact; 0.3 m does not (the nodes must still come back bit for bit).
@pytest.mark.parametrize(("cell", "p0", "q0"), [(1.0, -37.3, 1234.7), (2.5, 512345.67, 5012345.89),
                                               (0.3, -752.67, -306.69)])
def test_geotiff_round_trip_is_bit_identical(tmp_path: Path, cell: float, p0: float, q0: float) -> None:
    rng = np.random.default_rng(7)
    p = p0 + cell * np.arange(13)
    q = q0 + cell * np.arange(9)
    z = rng.normal(100.0, 30.0, (9, 13))
    z[0, 0] = -0.0  # even the sign of a zero survives
    path = tmp_path / "map.tif"
    write_geotiff(path, p, q, z)
    h = _read(path, cell_m=cell)
    assert np.array_equal(h.p_nodes, p) and np.array_equal(h.q_nodes, q)
    assert h.z.dtype == np.float64 and h.z.shape == (9, 13)
    assert np.array_equal(h.z.view(np.uint64), z.view(np.uint64))
    assert (h.crs, h.log) == (NO_CRS, ())


def test_geotiff_is_north_up_with_pixel_centres_at_the_nodes(tmp_path: Path) -> None:
    import rasterio

    p, q = 10.0 + 2.0 * np.arange(4), -6.0 + 2.0 * np.arange(3)
    z = np.arange(12.0).reshape(3, 4)
    write_geotiff(tmp_path / "a.tif", p, q, z)
    write_geotiff(tmp_path / "b.tif", p, q, z, crs="EPSG:32633")
    with rasterio.open(tmp_path / "a.tif") as ds:
        assert ds.crs is None and ds.dtypes == ("float64",)
        assert tuple(ds.transform)[:6] == (2.0, 0.0, 9.0, 0.0, -2.0, -1.0)
        assert np.array_equal(ds.read(1), z[::-1])  # row 0 is the largest q
    with rasterio.open(tmp_path / "b.tif") as ds:
        assert ds.crs.to_epsg() == 32633
    h = _read(tmp_path / "b.tif", cell_m=2.0)
    assert (h.crs, h.log) == ("EPSG:32633", ())
    with pytest.raises(ValueError, match="share one spacing"):
        write_geotiff(tmp_path / "c.tif", p, -6.0 + 3.0 * np.arange(3), z)
    with pytest.raises(ValueError, match="expected p_nodes"):
        write_geotiff(tmp_path / "c.tif", p, q, z.T)


# --- orientation --------------------------------------------------------------------------------------------------


def test_esri_ascii_grid_reads_north_row_first(tmp_path: Path) -> None:
    # 5 columns × 4 rows of 2 m from the corner (100, 200): pixel centres x = 101 … 109, y = 201 … 207.
    # The first data row is the northern one; every value is the pixel centre's y.
    rows = [" ".join([f"{y:g}"] * 5) for y in (207, 205, 203, 201)]
    header = ["ncols 5", "nrows 4", "xllcorner 100", "yllcorner 200", "cellsize 2", "NODATA_value -9999"]
    path = tmp_path / "dem.asc"
    path.write_text("\n".join(header + rows) + "\n", encoding="utf-8")
    h = _read(path, origin_m=(100.0, 200.0), cell_m=2.0)
    assert h.p_nodes.tolist() == [1.0, 3.0, 5.0, 7.0, 9.0]
    assert h.q_nodes.tolist() == [1.0, 3.0, 5.0, 7.0]
    assert np.array_equal(h.z, np.repeat((h.q_nodes + 200.0)[:, None], 5, axis=1))  # z = y, rising with q
    assert h.crs == NO_CRS


def test_south_up_raster_reads_with_z_rising_northward(tmp_path: Path) -> None:
    import rasterio
    from rasterio.transform import Affine

    data = np.repeat(np.arange(6.0)[:, None], 4, axis=1)  # row r is the pixel centre's y − 20.5
    with rasterio.open(tmp_path / "s.tif", "w", driver="GTiff", height=6, width=4, count=1, dtype="float64",
                       transform=Affine(1.0, 0.0, 10.0, 0.0, 1.0, 20.0)) as ds:
        ds.write(data, 1)
    h = _read(tmp_path / "s.tif", origin_m=(10.0, 20.0))
    assert h.p_nodes.tolist() == [0.5, 1.5, 2.5, 3.5]
    assert h.q_nodes.tolist() == [0.5, 1.5, 2.5, 3.5, 4.5, 5.5]
    assert np.array_equal(h.z[:, 0], h.q_nodes - 0.5)


# --- crop and bilinear ------------------------------------------------------------------------------------------


def test_crop_on_pixel_centres_is_the_sub_array(tmp_path: Path) -> None:
    path, z = _ramp_tif(tmp_path)
    h = _read(path, p_range_m=(2.0, 6.0), q_range_m=(1.0, 5.5))
    assert h.p_nodes.tolist() == [2.0, 3.0, 4.0, 5.0, 6.0]
    assert h.q_nodes.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]  # rounded inward to whole cells
    assert np.array_equal(h.z, z[1:6, 2:7])


def test_bilinear_at_mid_pixel_nodes_is_the_mean_of_the_neighbours(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    z = rng.normal(0.0, 5.0, (8, 10))
    write_geotiff(tmp_path / "r.tif", np.arange(10.0), np.arange(8.0), z)
    h = _read(tmp_path / "r.tif", p_range_m=(2.5, 6.5), q_range_m=(1.5, 4.5))
    assert h.p_nodes.tolist() == [2.5, 3.5, 4.5, 5.5, 6.5] and h.q_nodes.tolist() == [1.5, 2.5, 3.5, 4.5]
    mean4 = (z[1:5, 2:7] + z[2:6, 2:7] + z[1:5, 3:8] + z[2:6, 3:8]) / 4.0
    np.testing.assert_allclose(h.z, mean4, rtol=0.0, atol=1e-12)
    # Half a cell: a node between two pixel centres of a row is their mean.
    h = _read(tmp_path / "r.tif", p_range_m=(0.0, 9.0), q_range_m=(3.0, 3.0 + 0.5), cell_m=0.5)
    np.testing.assert_allclose(h.z[0, 1::2], (z[3, :-1] + z[3, 1:]) / 2.0, rtol=0.0, atol=1e-12)
    assert np.array_equal(h.z[0, ::2], z[3])


def test_bilinear_reproduces_a_plane_at_any_cell(tmp_path: Path) -> None:
    p, q = 3.0 * np.arange(12), 3.0 * np.arange(9)
    z = 5.0 + 0.2 * p[None, :] - 0.7 * q[:, None]
    write_geotiff(tmp_path / "plane.tif", p, q, z)
    h = _read(tmp_path / "plane.tif", origin_m=(1.0, -2.0), cell_m=0.7)
    assert h.p_nodes[0] == -1.0 and h.q_nodes[0] == 2.0
    assert h.p_nodes[-1] <= 32.0 < h.p_nodes[-1] + 0.7 and h.q_nodes[-1] <= 26.0 < h.q_nodes[-1] + 0.7
    expected = 5.0 + 0.2 * (h.p_nodes[None, :] + 1.0) - 0.7 * (h.q_nodes[:, None] - 2.0)
    np.testing.assert_allclose(h.z, expected, rtol=0.0, atol=1e-9)


# --- geographic rasters ---------------------------------------------------------------------------------------------


def test_geographic_raster_is_reprojected_to_its_utm_zone(tmp_path: Path) -> None:
    import rasterio
    from rasterio.transform import Affine
    from rasterio.warp import transform

    n, west, north, step = 50, 10.495, 45.205, 0.01 / 50  # 0.01° square around lon 10.5, lat 45.2
    lon = west + step * (np.arange(n) + 0.5)
    lat = north - step * (np.arange(n) + 0.5)
    z = 100.0 + 1000.0 * (lon[None, :] - 10.5) + 2000.0 * (lat[:, None] - 45.2)
    with rasterio.open(tmp_path / "geo.tif", "w", driver="GTiff", height=n, width=n, count=1, dtype="float64",
                       crs="EPSG:4326", transform=Affine(step, 0.0, west, 0.0, -step, north)) as ds:
        ds.write(z, 1)
    h = _read(tmp_path / "geo.tif", cell_m=5.0)
    assert h.crs == "EPSG:32632"
    assert len(h.log) == 1 and h.log[0].startswith("reprojected EPSG:4326 to UTM zone 32N (EPSG:32632), bilinear")
    # 0.01° is 784 m east-west at 45.2° N and 1112 m north-south; the pixel centres inside the warped
    # footprint cover a little less.
    assert 700.0 < np.ptp(h.p_nodes) < 785.0 and 1000.0 < np.ptp(h.q_nodes) < 1112.0
    assert 500_000.0 < h.p_nodes[0] < 700_000.0 and 5_000_000.0 < h.q_nodes[0] < 5_010_000.0
    pp, qq = np.meshgrid(h.p_nodes, h.q_nodes)
    lons, lats = transform("EPSG:32632", "EPSG:4326", pp.ravel(), qq.ravel())
    expected = 100.0 + 1000.0 * (np.asarray(lons) - 10.5) + 2000.0 * (np.asarray(lats) - 45.2)
    err = np.abs(h.z.ravel() - expected)  # z spans 29 m; GDAL's warp approximates its transform
    assert np.isfinite(h.z).all() and err.max() < 0.2 and np.median(err) < 0.02


def test_utm_zone_of_a_point() -> None:
    assert terrain_io._utm_epsg(10.5, 45.2) == (32632, "UTM zone 32N")
    assert terrain_io._utm_epsg(-70.6, -33.4) == (32719, "UTM zone 19S")
    assert terrain_io._utm_epsg(179.9, 0.0) == (32660, "UTM zone 60N")
    assert terrain_io._utm_epsg(-180.0, -0.1) == (32701, "UTM zone 1S")


# --- errors ---------------------------------------------------------------------------------------------------------


def test_missing_file_and_not_a_raster(tmp_path: Path) -> None:
    missing = tmp_path / "x.tif"
    assert _error(missing) == f"{SRC}: terrain.file: no such raster file '{missing}'"
    text = tmp_path / "notes.tif"
    text.write_text("not a raster\n", encoding="utf-8")
    msg = _error(text)
    assert msg.startswith(f"{SRC}: terrain.file: '{text}' cannot be read as a raster (")
    assert "not recognized as being in a supported file format" in msg and "\n" not in msg


def test_map_outside_the_raster(tmp_path: Path) -> None:
    path, _ = _ramp_tif(tmp_path)
    assert _error(path, p_range_m=(-1.0, 5.0)) == (
        f"{SRC}: terrain.p_range_m: [-1, 5] m reaches outside the raster: the raster's pixel centres span "
        "p ∈ [0, 9] m after the origin shift; allowed: a range inside that extent")
    assert _error(path, origin_m=(0.0, 3.0), q_range_m=(0.0, 5.0)) == (
        f"{SRC}: terrain.q_range_m: [0, 5] m reaches outside the raster: the raster's pixel centres span "
        "q ∈ [-3, 4] m after the origin shift; allowed: a range inside that extent")
    assert _error(path, q_range_m=(3.0, 1.0)) == f"{SRC}: terrain.q_range_m: expected [min, max] with min < max, " \
        "got [3, 1]"


def test_fewer_than_two_nodes(tmp_path: Path) -> None:
    path, _ = _ramp_tif(tmp_path)
    assert _error(path, q_range_m=(2.0, 2.5)) == (
        f"{SRC}: terrain.q_range_m: [2, 2.5] m gives 1 node at cell_m = 1 m; allowed: a span of at least one cell")
    assert _error(path, cell_m=10.0) == (
        f"{SRC}: terrain.p_range_m: the raster's extent (pixel centres at p ∈ [0, 9] m) gives 1 node at "
        "cell_m = 10 m; allowed: a span of at least one cell")
    assert _error(path, cell_m=0.0) == f"{SRC}: terrain.cell_m: expected a number > 0, got 0.0"


def test_nodata_the_map_needs_is_an_error_naming_its_extent(tmp_path: Path) -> None:
    import rasterio
    from rasterio.transform import Affine

    p, q = np.arange(10.0), np.arange(8.0)
    z = q[:, None] + 0.1 * p[None, :]
    z[5:7, 3:5] = np.nan  # p ∈ [3, 4], q ∈ [5, 6]
    write_geotiff(tmp_path / "holes.tif", p, q, z)
    assert _error(tmp_path / "holes.tif") == (
        f"{SRC}: terrain.file: 4 nodata cells (NaN) where the map needs values, at p ∈ [3, 4] m, q ∈ [5, 6] m; "
        "allowed: a map whose cells all have data (crop it with terrain.p_range_m/q_range_m)")
    # Nodes between q = 4 and 5 need row 5's pixels at p = 3 and 4 only.
    assert _error(tmp_path / "holes.tif", q_range_m=(0.5, 4.5)).startswith(
        f"{SRC}: terrain.file: 2 nodata cells (NaN) where the map needs values, at p ∈ [3, 4] m, q ∈ [5, 5] m;")
    # A map whose nodes stop on the pixel centres next to the hole does not touch it.
    assert np.array_equal(_read(tmp_path / "holes.tif", q_range_m=(0.0, 4.0)).z, z[:5])
    assert np.array_equal(_read(tmp_path / "holes.tif", p_range_m=(5.0, 9.0)).z, z[:, 5:])
    # The raster's own nodata value, in an integer raster.
    data = np.arange(16, dtype=np.int16).reshape(4, 4)
    data[0, 3] = -9999  # the north-east pixel: centre (103.5, 203.5)
    with rasterio.open(tmp_path / "nd.tif", "w", driver="GTiff", height=4, width=4, count=1, dtype="int16",
                       nodata=-9999, transform=Affine(1.0, 0.0, 100.0, 0.0, -1.0, 204.0)) as ds:
        ds.write(data, 1)
    assert _error(tmp_path / "nd.tif", origin_m=(100.0, 200.0)) == (
        f"{SRC}: terrain.file: 1 nodata cell (the nodata value -9999 or NaN) where the map needs values, at "
        "p ∈ [3.5, 3.5] m, q ∈ [3.5, 3.5] m; allowed: a map whose cells all have data (crop it with "
        "terrain.p_range_m/q_range_m)")
    h = _read(tmp_path / "nd.tif", origin_m=(100.0, 200.0), p_range_m=(0.5, 2.5))
    assert np.array_equal(h.z, data[::-1, :3].astype(float))


def test_unusable_crs(tmp_path: Path) -> None:
    p, q = np.arange(4.0), np.arange(3.0)
    write_geotiff(tmp_path / "feet.tif", p, q, np.zeros((3, 4)), crs="EPSG:2229")
    assert _error(tmp_path / "feet.tif") == (
        f"{SRC}: terrain.file: '{tmp_path / 'feet.tif'}' is in EPSG:2229, whose unit is the US survey foot "
        "(0.304801 m); allowed: a projected CRS in metres, a geographic CRS (reprojected to UTM) or none")
    write_geotiff(tmp_path / "pole.tif", 10.0 + 0.001 * p, 89.5 + 0.001 * q, np.zeros((3, 4)), crs="EPSG:4326")
    assert _error(tmp_path / "pole.tif") == (
        f"{SRC}: terrain.file: the raster in EPSG:4326 is centred at lon 10.0015, lat 89.501 degrees and cannot "
        "be reprojected to UTM; allowed: a centre between latitudes -80 and 84 degrees, or a projected raster in "
        "metres")


# --- GeoJSON --------------------------------------------------------------------------------------------------------


def test_centreline_geojson(tmp_path: Path) -> None:
    line = np.array([[0.0, 100.0], [0.5, 50.25], [-1.0, -100.0]])
    write_centreline_geojson(tmp_path / "c.geojson", line)
    doc = json.loads((tmp_path / "c.geojson").read_text(encoding="utf-8"))
    assert doc["type"] == "FeatureCollection" and len(doc["features"]) == 1
    feature = doc["features"][0]
    assert feature["type"] == "Feature"
    assert feature["properties"]["name"] == "river centreline" and feature["properties"]["upstream_first"] is True
    assert feature["geometry"] == {"type": "LineString", "coordinates": line.tolist()}
    with pytest.raises(ValueError, match="expected a"):
        write_centreline_geojson(tmp_path / "bad.geojson", [[0.0, 1.0]])


# --- centreline tracing ------------------------------------------------------------------------------------------


def _steps_are_neighbours(line: np.ndarray, cell: float) -> bool:
    steps = np.abs(np.diff(line, axis=0))
    return bool(np.all(steps.max(axis=1) == cell))


def test_trace_v_valley_runs_down_its_floor_from_the_north_edge() -> None:
    p, q = np.arange(-50.0, 51.0), np.arange(-100.0, 101.0)
    z = 0.1 * np.abs(p)[None, :] + 0.01 * q[:, None]
    line = trace_centreline(p, q, z)
    assert line.shape[1] == 2 and line.dtype == np.float64
    assert np.all(np.abs(line[:, 0]) <= 1.0)
    assert line[0, 1] == 100.0 and line[-1, 1] == -100.0  # upstream (north edge) first
    assert np.all(np.diff(line[:, 1]) < 0.0)
    assert _steps_are_neighbours(line, 1.0)


def test_trace_follows_the_slope_whichever_way_and_axis_it_runs() -> None:
    p, q = np.arange(-50.0, 51.0), np.arange(-40.0, 41.0)
    north = trace_centreline(p, q, 0.1 * np.abs(p)[None, :] - 0.01 * q[:, None])  # downhill northward
    assert north[0].tolist() == [0.0, -40.0] and north[-1].tolist() == [0.0, 40.0]
    west = trace_centreline(2.0 * p, 2.0 * q, 0.1 * np.abs(2.0 * q)[:, None] + 0.01 * (2.0 * p)[None, :])
    assert np.all(west[:, 1] == 0.0) and west[0, 0] == 100.0 and west[-1, 0] == -100.0
    assert _steps_are_neighbours(west, 2.0)


def test_trace_follows_a_meandering_channel() -> None:
    # A V channel whose floor meanders as p = 10 sin(2π q / 100) m. On the grid its upstream end is an
    # edge cell lower than its inland neighbours: with every edge open it would drain the top rows out of
    # the map and the walk would turn up a flank; the routing to the one outlet keeps it in the channel.
    p, q = np.arange(-50.0, 51.0), np.arange(-100.0, 101.0)
    centre = 10.0 * np.sin(2.0 * np.pi * q / 100.0)
    z = 0.05 * np.abs(p[None, :] - centre[:, None]) + 0.01 * q[:, None]
    line = trace_centreline(p, q, z)
    assert line[0, 1] == 100.0 and line[-1, 1] == -100.0
    assert np.all(np.abs(line[:, 0] - 10.0 * np.sin(2.0 * np.pi * line[:, 1] / 100.0)) <= 2.0)
    assert _steps_are_neighbours(line, 1.0)


def test_trace_rejects_flat_and_non_finite_grids() -> None:
    p, q = np.arange(5.0), np.arange(4.0)
    with pytest.raises(ValueError, match="the grid is flat"):
        trace_centreline(p, q, np.full((4, 5), 3.0))
    z = np.add.outer(q, p)
    z[1, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        trace_centreline(p, q, z)
    with pytest.raises(ValueError, match="equal spacing"):
        trace_centreline(np.array([0.0, 1.0, 3.0, 4.0, 5.0]), q, np.add.outer(q, p))


def _drains_out(fdir: np.ndarray) -> np.ndarray:
    """Cells whose D8 direction leads off the array."""
    m, n = fdir.shape
    out = np.zeros(fdir.shape, dtype=bool)
    for code, (dr, dc) in zip(terrain_io.D8_DIRMAP, terrain_io.D8_OFFSETS, strict=True):
        rows, cols = np.nonzero(fdir == code)
        out[rows, cols] = (rows + dr < 0) | (rows + dr >= m) | (cols + dc < 0) | (cols + dc >= n)
    return out


@pytest.mark.parametrize(("cross", "down", "dam"), [(1e-3, 1e-4, 0.05), (1e-3, 2e-4, 0.1)])
def test_routing_drains_a_dammed_lake_to_the_outlet(cross: float, down: float, dam: float) -> None:
    # A gentle V dammed across: its lake fills to a flat of thousands of cells with shores a millimetre
    # above it. pysheds' default flat resolution (1e-5 m steps, one round) lifts the flat above its
    # shores and leaves pits that keep part of the map from the outlet; every cell must reach it.
    from affine import Affine

    p, q = np.arange(-50.0, 51.0), np.arange(-100.0, 101.0)
    z = cross * np.abs(p)[None, :] + down * q[:, None]
    z[(q >= -82.0) & (q <= -80.0), :] += dam
    z_north_up, affine = np.ascontiguousarray(z[::-1]), Affine(1.0, 0.0, -50.5, 0.0, -1.0, 100.5)
    outlet = terrain_io._outlet(terrain_io._flow_routing(z_north_up, affine)[1])
    fdir, acc = terrain_io._route_to(z_north_up, affine, outlet)
    assert not np.isin(fdir, (-1, -2)).any()  # no pit or flat left
    out = _drains_out(fdir)
    rows, cols = np.nonzero(out)
    assert np.all(np.maximum(np.abs(rows - outlet[0]), np.abs(cols - outlet[1])) <= 1)  # only by the outlet
    assert acc[out].sum() == z.size


def test_own_accumulation_matches_pysheds(monkeypatch: pytest.MonkeyPatch) -> None:
    from affine import Affine

    rng = np.random.default_rng(5)
    z = np.add.outer(np.arange(30.0)[::-1] * 0.05, 0.02 * np.abs(np.arange(40.0) - 20.0)) + rng.normal(0, 0.03,
                                                                                                        (30, 40))
    affine = Affine(1.0, 0.0, 0.0, 0.0, -1.0, 30.0)
    weights = rng.uniform(0.5, 1.5, z.shape)
    monkeypatch.delattr(np, "in1d", raising=False)
    fdir_own, acc_own = terrain_io._flow_routing(z, affine, weights)
    monkeypatch.setattr(np, "in1d", np.isin, raising=False)  # what pysheds 0.5's accumulation calls
    fdir_ref, acc_ref = terrain_io._flow_routing(z, affine, weights)
    assert np.array_equal(fdir_own, fdir_ref)
    np.testing.assert_allclose(acc_own, acc_ref, rtol=1e-12)
    assert acc_own.max() > 100.0


def test_module_imports_without_rasterio_or_pysheds() -> None:
    code = "import sys, aavsim.terrain_io; print(sorted({'rasterio', 'pysheds'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

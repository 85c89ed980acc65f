"""A scenario's terrain resolved into its grid (aavsim.worldgrid): the kinds, the round trip through
``aavsim terrain``, and every bad input as one line with exit code 2 and nothing written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from aavsim import cli, terrain_io, world
from aavsim.config import load_scenario, with_overrides

FAST = ("--fidelity", "kinematic", "--planner", "greedy", "--no-rerun", "--no-video")


def v_raster(path: Path, *, nodata_at: tuple[int, int] | None = None, crs: str | None = None,
             p: np.ndarray | None = None, q: np.ndarray | None = None) -> Path:
    """The paper's V (slopes 0.1) on 2 m pixels over p in [-100, 100], q in [-400, 150]."""
    p = np.arange(-100.0, 100.1, 2.0) if p is None else p
    q = np.arange(-400.0, 150.1, 2.0) if q is None else q
    z = 0.1 * np.abs(np.broadcast_to(p, (len(q), len(p)))).copy()
    if nodata_at is not None:
        z[nodata_at] = np.nan
    terrain_io.write_geotiff(path, p, q, z, crs=crs)
    return path


def write(tmp_path: Path, body: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(body, encoding="utf-8")
    return path


HEIGHTMAP = """
[terrain]
kind = "heightmap"
file = "dem.tif"
{extra}
[river]
centreline_m = [[0.0, 150.0], [0.0, -400.0]]
{river}
"""


def run_cli(capsys: pytest.CaptureFixture[str], scenario: Path, out: Path) -> tuple[int, str]:
    code = cli.main(["run", *FAST, "--scenario", str(scenario), "--out", str(out)])
    return code, capsys.readouterr().err


def test_a_heightmap_of_the_v_is_the_papers_world(tmp_path: Path) -> None:
    v_raster(tmp_path / "dem.tif")
    s = load_scenario(write(tmp_path, HEIGHTMAP.format(extra="", river="")))
    assert (s.terrain.p_range_m, s.terrain.q_range_m) == ((-100.0, 100.0), (-400.0, 150.0))
    v = load_scenario("I")
    p = np.random.default_rng(0).uniform(-99.0, 99.0, 500)
    q = np.random.default_rng(1).uniform(-399.0, 149.0, 500)
    np.testing.assert_allclose(world.river_depth(s.terrain, p, q, 5.0), world.river_depth(v.terrain, p, q, 5.0),
                               atol=1e-9)
    cropped = load_scenario(write(tmp_path, HEIGHTMAP.format(extra="p_range_m = [-70.0, 70.0]", river="")))
    assert cropped.terrain.grid is not None and cropped.terrain.grid.p_nodes[[0, -1]].tolist() == [-70.0, 70.0]


def test_aavsim_terrain_writes_a_geotiff_that_reads_back_to_the_same_world(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["terrain", "meander", "--out", str(tmp_path / "dem.tif")]) == 0
    assert "wrote" in capsys.readouterr().out
    assert (tmp_path / "dem.geojson").is_file()
    back = load_scenario(write(tmp_path, """
[terrain]
kind = "heightmap"
file = "dem.tif"
[river]
centreline_file = "dem.geojson"
depth_ref_m = 4.0
[[vehicles]]
p_m = 12.0
q_m = 68.0
[[targets]]
p_m = -41.0
q_m = 62.0
"""))
    a, b = load_scenario("meander").terrain.grid, back.terrain.grid
    assert a is not None and b is not None
    np.testing.assert_array_equal(a.z, b.z)
    np.testing.assert_array_equal(a.layers, b.layers)
    assert a.digest == b.digest
    # a second write refuses to replace the files unless told to
    assert cli.main(["terrain", "meander", "--out", str(tmp_path / "dem.tif")]) == 2
    assert capsys.readouterr().err == f"aavsim: error: --out: {tmp_path / 'dem.tif'}: exists; give --overwrite to " \
                                      "replace it\n"


def test_the_v_exports_as_its_sampled_planes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["terrain", "I", "--out", str(tmp_path / "v.tif")]) == 0
    hm = terrain_io.read_heightmap(tmp_path / "v.tif", origin_m=(0.0, 0.0), p_range_m=None, q_range_m=None,
                                   cell_m=1.0, source="v")
    np.testing.assert_allclose(hm.z, 0.1 * np.abs(np.broadcast_to(hm.p_nodes, hm.z.shape)), atol=1e-12)


BAD = [
    # a missing raster
    (HEIGHTMAP.format(extra="", river="").replace("dem.tif", "nope.tif"), "terrain.file"),
    # a map outside the raster
    (HEIGHTMAP.format(extra="p_range_m = [-300.0, 0.0]", river=""), "terrain.p_range_m"),
    # nodata in the map
    ("nodata", "terrain.file"),
    # a geographic raster that cannot be reprojected (its centre beyond UTM's 84°N)
    ("geographic", "terrain.file"),
    # a centreline that leaves the map
    (HEIGHTMAP.format(extra="", river="").replace("[0.0, -400.0]", "[0.0, -500.0]"), "river.centreline_m"),
    # a centreline that runs uphill (listed downstream first on a valley falling to the south)
    ("uphill", "river.centreline_m"),
    # a river dry at its reference point
    ("dry", "river.depth_ref_m"),
    # a vehicle inside terrain (on a 45° wall)
    ("wall", "vehicles[0]"),
    # a victim on dry land
    (HEIGHTMAP.format(extra="", river="[[targets]]\np_m = 90.0\nq_m = 0.0"), "targets[0]"),
    # a heightfield larger than the limit
    ("[terrain]\nkind = \"procedural\"\np_range_m = [-2000.0, 2000.0]\nq_range_m = [-2000.0, 2000.0]\n",
     "physics.heightfield_cell_m"),
]


def _bad_scenario(tmp_path: Path, body: str) -> Path:
    """The scenario file of a :data:`BAD` case (the named cases make their own rasters)."""
    if body == "nodata":
        v_raster(tmp_path / "dem.tif", nodata_at=(10, 20))
        return write(tmp_path, HEIGHTMAP.format(extra="", river=""))
    if body == "geographic":
        v_raster(tmp_path / "dem.tif", crs="EPSG:4326", p=np.linspace(10.0, 10.01, 11), q=np.linspace(89.5, 89.51, 11))
        return write(tmp_path, HEIGHTMAP.format(extra="", river="").replace("centreline_m", "#"))
    v_raster(tmp_path / "dem.tif")
    if body in ("uphill", "dry", "wall"):
        p = np.arange(-100.0, 100.1, 2.0)
        q = np.arange(-400.0, 150.1, 2.0)
        pp, qq = np.meshgrid(p, q)
        z = 0.1 * np.abs(pp) + 0.01 * (qq + 400.0)  # falls 5.5 m toward the south
        if body == "dry":
            z = np.where(np.abs(qq) < 10.0, z + 0.8, z)  # a low weir across the valley at q = 0
        if body == "wall":
            z = np.where(pp > 50.0, 0.1 * np.abs(pp) + 0.01 * (qq + 400.0) + (pp - 50.0), z)
        terrain_io.write_geotiff(tmp_path / "dem.tif", p, q, z)
        text = HEIGHTMAP.format(extra="", river="")
        if body == "uphill":
            text = text.replace("[[0.0, 150.0], [0.0, -400.0]]", "[[0.0, -400.0], [0.0, 150.0]]")
        if body == "dry":
            text = text.replace("[river]", "[river]\ndepth_ref_m = 0.5")
        if body == "wall":
            text += "[[vehicles]]\np_m = 70.0\nq_m = 0.0\n[[targets]]\np_m = 0.0\nq_m = 50.0\n"
        return write(tmp_path, text)
    return write(tmp_path, body)


@pytest.mark.parametrize(("body", "field"), BAD)
def test_bad_terrain_input_is_one_line_naming_the_file_and_field_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str, field: str) -> None:
    scenario = _bad_scenario(tmp_path, body)
    out = tmp_path / "run"
    code, err = run_cli(capsys, scenario, out)
    assert code == 2, err
    assert err.startswith(f"aavsim: error: {scenario}: {field}: "), err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_exact_messages_of_the_river_checks(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for body, want in [
        ("uphill", "expected a channel that runs downhill (its bed may rise at most 1 m downstream), but at "
                   "(0.0, 150.0) m it is 5.50 m above the bed upstream; list the points upstream first"),
        ("dry", "expected a river with water along its channel, but at (0.0, 8.5) m the channel is dry at "
                "depth_ref_m = 0.5 m; raise depth_ref_m above 0.78 m or move the centreline"),
    ]:
        scenario = _bad_scenario(tmp_path, body)
        code, err = run_cli(capsys, scenario, tmp_path / "run")
        assert code == 2
        assert err.split(": ", 4)[4].strip() == want


def test_overrides_rebuild_the_grid() -> None:
    s = load_scenario("meander")
    t = with_overrides(s, {"terrain.procedural.roughness_amplitude_m": 0.2})
    assert t.terrain.grid is not None and s.terrain.grid is not None
    assert t.terrain.grid_digest != s.terrain.grid_digest
    assert with_overrides(s, {"river.c1_mps": 0.5}).terrain.grid_digest == s.terrain.grid_digest

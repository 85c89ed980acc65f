"""Every output on a grid terrain (the procedural ``meander``): the trajectory plot shades the grid
and fills the river where it is wet, the Rerun log carries the terrain and water meshes, the
centreline and the hidden-by-terrain marks, and the video's overlays sit on the local water
surface with the current along the channel."""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rerun.chunk import RrdReader

from aavsim import terrain as grids
from aavsim import world
from aavsim.config import load_scenario, with_overrides
from aavsim.output import terrainview as tv
from aavsim.output.plots import trajectory_figure
from aavsim.output.recorder import WATER_RELOG_M, RerunRecorder
from aavsim.sim.episode import EpisodeResult, Observer, StepRecord, run_episode
from aavsim.sim.factors import Factors
from aavsim.sim.truth import Truth

RAY = Factors("kinematic", "paper", "ray")
#: One vehicle south-west of the lower bend's bluff, one victim beyond it: the bluff hides it.
BEHIND_THE_BLUFF = {"vehicles": [{"p_m": -25.0, "q_m": -50.0, "heading_rad": 1.5708}],
                    "targets": [{"p_m": 38.0, "q_m": -40.0}]}


class _Spy(Observer):
    def __init__(self) -> None:
        self.records: list[StepRecord] = []

    def on_step(self, record: StepRecord, truth: Truth) -> None:
        self.records.append(record)


@pytest.fixture(scope="module")
def meander() -> Any:
    return load_scenario("meander")


# -- trajectories.png --------------------------------------------------------------------------


def _rgb_at(fig: Any, ax: Any, pts: np.ndarray) -> np.ndarray:
    """RGB (K, 3) in [0, 1] of the rendered figure at data points (K, 2)."""
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3] / 255.0
    xy = ax.transData.transform(pts)
    col = np.round(xy[:, 0]).astype(int)
    row = np.round(img.shape[0] - xy[:, 1]).astype(int)  # display y runs up, rows down
    return img[row, col]


def test_trajectory_plot_shades_the_grid_and_fills_the_wet_area(meander: Any) -> None:
    result = run_episode(meander, "greedy", RAY, 0, max_steps=15)
    fig = trajectory_figure(result, meander)
    ax = fig.axes[0]
    g = meander.terrain.grid
    elevation = ax.get_images()[0].get_array()
    assert elevation.ndim == 2 and elevation.shape[0] > 50  # z(p, q), not one row stretched over q
    assert np.ptp(elevation[:, elevation.shape[1] // 2]) > 1.0  # it varies along q
    assert {"river-initial", "river-final"} <= {a.get_gid() for a in ax.get_children()}
    centreline = next(a for a in ax.get_lines() if a.get_gid() == "centreline")
    assert np.array_equal(centreline.get_xydata(), g.centreline_m)
    # The channel meanders: in the view, points on it (the river at d_ref(0)) are blue-tinted and
    # points 40 m east or west of them (dry ground) are not, at every q.
    p0, p1, q0, q1 = (*ax.get_xlim(), *ax.get_ylim())
    on = g.centreline_m[(g.centreline_m[:, 0] > p0 + 45) & (g.centreline_m[:, 0] < p1 - 45)
                        & (g.centreline_m[:, 1] > q0) & (g.centreline_m[:, 1] < q1)][::20]
    assert np.ptp(on[:, 0]) > 30.0 and len(on) >= 8
    wet = world.in_river(meander.terrain, on[:, 0], on[:, 1], result.depth_ref_true[0])
    dry = [pt + np.array([s, 0.0]) for pt in on for s in (-40.0, 40.0)
           if not world.in_river(meander.terrain, pt[0] + s, pt[1], result.depth_ref_true[0])]
    assert wet.all() and len(dry) >= len(on)
    wet_rgb, dry_rgb = _rgb_at(fig, ax, on), _rgb_at(fig, ax, np.array(dry))
    assert np.mean(wet_rgb[:, 2] > wet_rgb[:, 0]) >= 0.8  # blue over the river
    assert np.mean(dry_rgb[:, 2] < dry_rgb[:, 0]) >= 0.8  # the terrain's yellow-brown beside it


# -- Rerun -------------------------------------------------------------------------------------


def _chunks(path: Path) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = defaultdict(list)
    for c in RrdReader(path).stream().collect().stream():
        out[c.entity_path].append(c)
    return out


def _rows(chunks: list[Any], name: str) -> list[tuple[int, Any]]:
    """(step, value) of a component over the timeline chunks that carry it."""
    out = []
    for c in chunks:
        batch = c.to_record_batch()
        if not c.is_static and name in batch.schema.names:
            out += zip(batch.column("step").to_pylist(), batch.column(name).to_pylist(), strict=True)
    return sorted(out, key=lambda r: r[0])


@pytest.fixture(scope="module")
def hidden_run(meander: Any, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, _Spy, EpisodeResult, Any]:
    scenario = with_overrides(meander, BEHIND_THE_BLUFF)
    path = tmp_path_factory.mktemp("rrd") / "episode.rrd"
    spy = _Spy()
    result = run_episode(scenario, "greedy", RAY, 0, observers=[RerunRecorder(path), spy], max_steps=25)
    return path, spy, result, scenario


def test_rerun_logs_the_grid_terrain_once_and_the_centreline(hidden_run: Any) -> None:
    path, _, _, scenario = hidden_run
    g = scenario.terrain.grid
    chunks = _chunks(path)
    terrain = chunks["/world/terrain"]
    assert len(terrain) == 1 and terrain[0].is_static
    verts = np.array(terrain[0].to_record_batch().column("Mesh3D:vertex_positions").to_pylist()[0])
    s = tv.stride_for(g.shape)
    assert len(verts) == len(tv.node_indices(g.shape[0], s)) * len(tv.node_indices(g.shape[1], s)) <= 60_000
    assert np.allclose(verts[:, 2], g.elevation(verts[:, 0], verts[:, 1]), atol=1e-4)  # on the grid's nodes
    assert np.ptp(verts[:, 1]) > 500 and np.ptp(verts[:, 0]) > 250  # the whole map
    line = chunks["/world/river/centreline"]
    assert [c.is_static for c in line] == [True]
    strip = np.array(line[0].to_record_batch().column("LineStrips3D:strips").to_pylist()[0][0])
    assert np.allclose(strip[:, :2], g.centreline_m, atol=1e-4)
    assert path.stat().st_size < 6_000_000


def test_rerun_water_mesh_covers_the_wet_area_and_follows_the_level(hidden_run: Any) -> None:
    path, spy, result, scenario = hidden_run
    g = scenario.terrain.grid
    chunks = _chunks(path)["/world/river/surface"]
    meshes = dict(_rows(chunks, "Mesh3D:vertex_positions"))
    lifts = dict(_rows(chunks, "Transform3D:translation"))
    assert sorted(lifts) == list(range(result.steps + 1))  # the level every step
    assert 1 <= len(meshes) < len(lifts)  # the mesh only when d_ref moved far
    d = result.depth_ref_true
    s = tv.stride_for(g.shape, tv.WATER_MAX_VERTICES)
    jj, ii = tv.node_indices(g.shape[0], s), tv.node_indices(g.shape[1], s)
    current = None
    for k in range(result.steps + 1):
        current = np.array(meshes.get(k, current))
        lift = np.array(lifts[k][0])
        assert np.allclose(lift[:2], 0.0)
        surface = current + lift
        level = grids.sample(g, grids.Z, surface[:, 0], surface[:, 1]) - grids.sample(
            g, grids.E, surface[:, 0], surface[:, 1]) + d[k]
        assert np.allclose(surface[:, 2], level, atol=1e-3), k  # at the water level of d_ref(k)
        assert abs(lift[2]) <= WATER_RELOG_M + 1e-9
        wet = (g.layers[grids.T][np.ix_(jj, ii)] < d[k])
        pq = np.stack(np.meshgrid(g.p_nodes[ii], g.q_nodes[jj]), axis=-1)[wet]
        have = {(round(p, 3), round(q, 3)) for p, q in current[:, :2]}
        assert all((round(p, 3), round(q, 3)) in have for p, q in pq), k  # every wet node is covered
    assert len(spy.records) == result.steps


def test_rerun_marks_victims_hidden_by_terrain_apart_from_sunk(hidden_run: Any) -> None:
    path, spy, _, _ = hidden_run
    chunks = _chunks(path)
    hidden = [len(p) for _, p in _rows(chunks["/world/target/0/hidden"], "Points3D:positions")]
    sunk = [len(p) for _, p in _rows(chunks["/world/target/0/sunk"], "Points3D:positions")]
    assert hidden == [int(r.hidden[0] and r.active[0]) for r in spy.records]
    assert sunk == [int(r.sunk[0] and r.active[0]) for r in spy.records]
    assert sum(hidden) >= 3 and not any(h and s_ for h, s_ in zip(hidden, sunk, strict=True))

    def static(entity: str, name: str) -> Any:
        c = next(c for c in chunks[entity] if c.is_static)
        return c.to_record_batch().column(name).to_pylist()[0]

    assert static("/world/target/0/hidden", "Points3D:colors") != static("/world/target/0/sunk", "Points3D:colors")
    assert static("/world/target/0/hidden", "Points3D:labels") == ["hidden by terrain"]
    # Marks above the victim on its local surface, not at z = d_ref (the V's level).
    rec = next(r for r in spy.records if r.hidden[0])
    mark = np.array(dict(_rows(chunks["/world/target/0/hidden"], "Points3D:positions"))[rec.step][0])
    p, q = world.target_positions(rec.targets[0])
    assert np.allclose(mark[:2], [p, q], atol=1e-4)
    assert np.isclose(mark[2], tv.surface_z(load_scenario("meander").terrain, p, q, rec.depth_ref_true_m) + 3.0,
                      atol=1e-3)


def test_the_v_recording_keeps_its_flat_water_plane(tmp_path: Path) -> None:
    path = tmp_path / "v.rrd"
    run_episode(load_scenario("I"), "greedy", "kinematic", 3, observers=[RerunRecorder(path)], max_steps=3)
    chunks = _chunks(path)
    assert not _rows(chunks["/world/river/surface"], "Transform3D:translation")
    quads = _rows(chunks["/world/river/surface"], "Mesh3D:vertex_positions")
    assert [len(v) for _, v in quads] == [4] * 4
    assert "/world/river/centreline" not in chunks
    assert chunks["/world/target/0/hidden"]  # the marks exist (empty: the V's planes hide nothing)


# -- video overlays ----------------------------------------------------------------------------


class _ArenaScene:
    def __init__(self, arena: Any) -> None:
        self.arena, self.model, self.data = arena, arena.model, arena.initial_data()


def _line_geoms(scn: Any, rgba: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points of the scene's line geoms of colour ``rgba``."""
    import mujoco

    starts, ends = [], []
    for k in range(scn.ngeom):
        g = scn.geoms[k]
        if g.type == mujoco.mjtGeom.mjGEOM_LINE and np.allclose(g.rgba, rgba):
            starts.append(np.array(g.pos))
            ends.append(np.array(g.pos) + np.array(g.mat).reshape(3, 3)[:, 2] * g.size[2])
    return np.array(starts).reshape(-1, 3), np.array(ends).reshape(-1, 3)


def test_video_overlays_follow_the_grid_water_and_the_channel(meander: Any) -> None:
    """The overlays of a grid scenario drawn into an arena's scene (the V's model, which has
    bodies where the overlays read vehicles and victims): the current along the channel's
    tangent from wet points, ellipses on the local surface, a hidden victim marked amber."""
    from aavsim.output import video
    from aavsim.physics.arena import build_arena

    scene = _ArenaScene(build_arena(load_scenario("I")))
    g = meander.terrain.grid
    frames = video.FrameRenderer(scene, meander, width=320, height=180, camera="top", quality="fast")
    try:
        means = np.array([[-15.0, 0.0, 72.0, 0.0], [35.0, 0.0, -45.0, 0.0]])  # a bluff and the river
        overlay = video.Overlay.from_tracks(means, np.broadcast_to(np.eye(4) * 25.0, (2, 4, 4)),
                                            np.ones(2, dtype=bool), np.full((2, 2), np.nan), 2)
        overlay = dataclasses.replace(overlay, hidden=np.array([True, False]))
        frames.render(overlay)
        scn = frames._renderer.scene
        d_ref = float(scene.data.mocap_pos[scene.arena.water_mocap, 2])
        labels = {scn.geoms[k].label: np.array(scn.geoms[k].rgba) for k in range(scn.ngeom) if scn.geoms[k].label}
    finally:
        frames.close()
    assert np.allclose(labels["V0 hidden"], video._HIDDEN_RGBA) and np.allclose(labels["V1"], video._VICTIM_RGBA)
    starts, ends = _line_geoms(scn, video._CURRENT_RGBA)
    shafts = slice(0, None, 3)  # shaft, then its two barbs
    a, b = starts[shafts], ends[shafts]
    assert len(a) >= 5
    assert world.in_river(meander.terrain, a[:, 0], a[:, 1], d_ref).all()
    z = tv.surface_z(meander.terrain, a[:, 0], a[:, 1], d_ref)
    assert np.allclose(a[:, 2], z + 0.5 * video.OVERLAY_LIFT_M, atol=1e-5)
    along = (b - a)[:, :2] / np.linalg.norm((b - a)[:, :2], axis=1, keepdims=True)
    assert np.all(np.sum(along * g.tangent(a[:, 0], a[:, 1]), axis=1) > 0.999)
    assert np.ptp(np.arctan2(along[:, 1], along[:, 0])) > 0.5  # the flow turns with the meander
    e0, _ = _line_geoms(scn, video._TRACK_RGBA)
    assert np.allclose(e0[:, 2], tv.surface_z(meander.terrain, e0[:, 0], e0[:, 1], d_ref) + video.OVERLAY_LIFT_M,
                       atol=1e-5)
    assert np.ptp(e0[:, 2]) > 1.0  # the ellipse over the bluff lies on its slopes, above the water

"""The MuJoCo-to-Rerun bridge: one static entity per drawable geom, poses per step."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import rerun as rr
from rerun.chunk import RrdReader

from aavsim.output.mjrerun import MujocoRerunBridge

XML = """
<mujoco>
  <asset>
    <mesh name="tet" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/>
    <hfield name="hf" nrow="3" ncol="4" size="2 1 0.5 0.1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1"/>
    <geom name="hill" type="hfield" hfield="hf" pos="5 0 0"/>
    <body name="post" pos="0 3 0">
      <geom name="pole" type="cylinder" size="0.1 1"/>
    </body>
    <body name="aav_0/chassis" pos="0 0 1">
      <freejoint/>
      <geom name="hull" type="box" size="1.5 0.9 0.5" rgba="1 0 0 1"/>
      <geom name="ball" type="sphere" size="0.3" pos="0 0 1"/>
      <geom name="egg" type="ellipsoid" size="0.2 0.3 0.4" pos="1 0 1"/>
      <geom name="rod" type="capsule" size="0.1 0.5" pos="-1 0 1"/>
      <geom name="tet" type="mesh" mesh="tet" pos="0 1 1"/>
      <geom name="collision_only" type="box" size="1 1 1" group="3"/>
    </body>
  </worldbody>
</mujoco>
"""


def _chunks(path: Path) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = defaultdict(list)
    for c in RrdReader(path).stream().collect().stream():
        out[c.entity_path].append(c)
    return out


def _log(tmp_path: Path, steps: int) -> tuple[Path, list[str], mujoco.MjModel]:
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    path = tmp_path / "bridge.rrd"
    rec = rr.RecordingStream("test_mjrerun")
    rec.save(path)
    bridge = MujocoRerunBridge(rec, model)
    geoms = bridge.log_static(data)
    for k in range(steps):
        mujoco.mj_step(model, data)
        bridge.buffer_bodies(data, k, float(data.time))
    bridge.flush()
    rec.flush()
    rec.disconnect()
    return path, geoms, model


def test_one_static_entity_per_drawable_geom(tmp_path: Path) -> None:
    path, geoms, model = _log(tmp_path, 3)
    chunks = _chunks(path)
    expected = {
        "/world/physics/world/floor": "Mesh3D", "/world/physics/world/hill": "Mesh3D",
        "/world/physics/post/pole": "Cylinders3D",
        "/world/physics/aav_0.chassis/hull": "Boxes3D", "/world/physics/aav_0.chassis/ball": "Ellipsoids3D",
        "/world/physics/aav_0.chassis/egg": "Ellipsoids3D", "/world/physics/aav_0.chassis/rod": "Capsules3D",
        "/world/physics/aav_0.chassis/tet": "Mesh3D",
    }
    assert sorted("/" + g for g in geoms) == sorted(expected)
    assert model.ngeom == len(expected) + 1  # the group-3 collision box is not drawn
    for entity, archetype in expected.items():
        static = [c for c in chunks[entity] if c.is_static]
        assert len(static) == 1, entity
        cols = static[0].to_record_batch().schema.names
        assert any(n.startswith(f"{archetype}:") for n in cols), (entity, cols)
        assert "Transform3D:translation" in cols
        assert not [c for c in chunks[entity] if not c.is_static]
    assert "/world/physics/aav_0.chassis/collision_only" not in chunks


def test_moving_bodies_get_one_pose_per_step_and_welded_bodies_one_static(tmp_path: Path) -> None:
    path, _, _ = _log(tmp_path, 4)
    chunks = _chunks(path)
    moving = [c for c in chunks["/world/physics/aav_0.chassis"] if not c.is_static]
    steps = [s for c in moving for s in c.to_record_batch().column("step").to_pylist()]
    assert steps == [0, 1, 2, 3]
    post = chunks["/world/physics/post"]
    assert [c.is_static for c in post] == [True]
    pos = post[0].to_record_batch().column("Transform3D:translation").to_pylist()[0]
    assert np.allclose(pos, [0.0, 3.0, 0.0])


def test_geom_colour_and_size_follow_the_model(tmp_path: Path) -> None:
    path, _, _ = _log(tmp_path, 1)
    hull = _chunks(path)["/world/physics/aav_0.chassis/hull"][0].to_record_batch()
    assert np.allclose(hull.column("Boxes3D:half_sizes").to_pylist()[0][0], [1.5, 0.9, 0.5])
    assert hull.column("Boxes3D:colors").to_pylist()[0][0] == 0xFF0000FF  # RGBA red


def test_hidden_bodies_are_cleared_and_their_poses_stop(tmp_path: Path) -> None:
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    path = tmp_path / "hide.rrd"
    rec = rr.RecordingStream("test_mjrerun_hide")
    rec.save(path)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "aav_0/chassis")
    bridge = MujocoRerunBridge(rec, model, clearable_bodies=[body])
    bridge.log_static(data)
    for k in range(5):
        mujoco.mj_step(model, data)
        if k == 2:
            bridge.hide([body], k, float(data.time))
        bridge.buffer_bodies(data, k, float(data.time))
    bridge.flush()
    rec.flush()
    rec.disconnect()
    chunks = _chunks(path)

    def steps_with(entity: str, column: str) -> list[int]:
        return [s for c in chunks[entity] if not c.is_static and column in c.to_record_batch().schema.names
                for s in c.to_record_batch().column("step").to_pylist()]

    chassis = "/world/physics/aav_0.chassis"
    assert steps_with(chassis, "Transform3D:translation") == [0, 1]  # nothing from the hide on
    assert steps_with(chassis, "Clear:is_recursive") == [2]
    hull = f"{chassis}/hull"
    assert not [c for c in chunks[hull] if c.is_static]  # on the timeline, so the clear hides it
    assert steps_with(hull, "Clear:is_recursive") == [2]
    assert [c.is_static for c in chunks["/world/physics/post/pole"]] == [True]  # others stay static


def test_a_large_heightfield_is_decimated_and_keeps_its_edges(tmp_path: Path) -> None:
    xml = """<mujoco><asset><hfield name="big" nrow="301" ncol="201" size="100 150 4 1"/></asset>
             <worldbody><geom name="ground" type="hfield" hfield="big"/></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    rows, cols = np.meshgrid(np.arange(301), np.arange(201), indexing="ij")
    model.hfield_data[:] = ((rows + 2 * cols) / (300 + 2 * 200)).ravel()  # a tilted plane, 0..1
    path = tmp_path / "big.rrd"
    rec = rr.RecordingStream("test_mjrerun_big")
    rec.save(path)
    MujocoRerunBridge(rec, model, hfield_max_vertices=5000).log_static()
    rec.flush()
    rec.disconnect()
    batch = _chunks(path)["/world/physics/world/ground"][0].to_record_batch()
    verts = np.array(batch.column("Mesh3D:vertex_positions").to_pylist()[0])
    tris = np.array(batch.column("Mesh3D:triangle_indices").to_pylist()[0])
    assert 1000 < len(verts) <= 5000 and tris.max() == len(verts) - 1
    assert np.allclose([verts[:, 0].min(), verts[:, 0].max(), verts[:, 1].min(), verts[:, 1].max()],
                       [-100, 100, -150, 150])  # the last row and column are kept
    # On the plane: z = 4 (row + 2 col) / 700 with x = -100 + col, y = -150 + row.
    assert np.allclose(verts[:, 2], 4.0 * ((verts[:, 1] + 150) + 2 * (verts[:, 0] + 100)) / 700.0, atol=1e-4)

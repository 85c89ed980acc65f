"""Offscreen video: frame count and size read back with imageio, frames not blank, the vehicle in
the chase view, clear errors for kinematic fidelity, bad cameras and missing GL."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import imageio
import mujoco
import numpy as np
import pytest

import aavsim.output.video as render
from aavsim.config import load_scenario
from aavsim.errors import ConfigError, RenderError, UnknownNameError
from aavsim.sim.episode import TIMING_KEYS, EpisodeStart, run_episode

W, H = 320, 180


class _ArenaTruth:
    """The MuJoCo arena stepped passively: just what the video recorder reads."""

    fidelity = "mujoco"

    def __init__(self, arena: Any) -> None:
        self.arena = arena
        self.model = arena.model
        self.data = arena.initial_data()
        self.sim_time_s = 0.0

    @property
    def scene(self) -> _ArenaTruth:
        return self


@pytest.fixture(scope="module")
def arena() -> Any:
    from aavsim.physics.arena import build_arena

    return build_arena(load_scenario("I"))


def _start(truth: Any) -> EpisodeStart:
    s = load_scenario("I")
    return EpisodeStart(s, "test", "mujoco", 0, truth, np.zeros((2, 4)), np.zeros((2, 7)),
                        np.zeros((2, 4)), s.river.depth_ref_m)


def _record(arena: Any, path: Path, seconds: float, **options: Any) -> tuple[render.VideoRecorder, Any]:
    truth = _ArenaTruth(arena)
    video = render.VideoRecorder(path, width=W, height=H, **options)
    video.on_start(_start(truth))
    for _ in range(round(seconds / arena.model.opt.timestep)):
        mujoco.mj_step(truth.model, truth.data)
        video.on_substep(float(truth.data.time), truth)  # type: ignore[arg-type]
    return video, truth


def test_frame_count_size_and_content(arena: Any, tmp_path: Path) -> None:
    path = tmp_path / "episode.mp4"
    video, _ = _record(arena, path, 0.5, fps=10, quality="fast")
    video.close()
    frames = list(imageio.get_reader(path).iter_data())
    assert len(frames) == video.frames == 6  # t = 0, 0.1, ..., 0.5 s
    assert frames[0].shape == (H, W, 3)
    assert all(float(f.astype(float).std()) > 10.0 for f in frames)
    meta = imageio.get_reader(path).get_meta_data()
    assert meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p")


def test_chase_camera_keeps_the_vehicles_in_view(arena: Any, tmp_path: Path) -> None:
    video, truth = _record(arena, tmp_path / "c.mp4", 0.0, fps=10, quality="fast")
    # Render the recorder's own camera with segmentation: which geom owns each pixel.
    seg = mujoco.Renderer(arena.model, height=H, width=W)
    seg.enable_segmentation_rendering()
    seg.update_scene(truth.data, camera=video.cam)
    ids = seg.render()[..., 0]
    seg.close()
    video.close()
    for v in arena.vehicles:
        pixels = int(np.isin(ids, np.asarray(v.geom_ids)).sum())
        assert pixels >= 10, f"vehicle body {v.body_id} covers {pixels} pixels"


def test_named_camera_and_unknown_camera(arena: Any, tmp_path: Path) -> None:
    video, _ = _record(arena, tmp_path / "top.mp4", 0.0, camera="top", fps=10)
    video.close()
    assert video.frames == 1
    with pytest.raises(UnknownNameError, match=r"^unknown camera 'nope'; allowed: chase, top, aav_0/chase"):
        _record(arena, tmp_path / "x.mp4", 0.0, camera="nope")


def test_kinematic_fidelity_has_no_video(tmp_path: Path) -> None:
    with pytest.raises(RenderError, match=r"^video is not available at kinematic fidelity"):
        run_episode(load_scenario("I"), "greedy", "kinematic", 0, max_steps=2,
                    observers=[render.VideoRecorder(tmp_path / "v.mp4")])


def test_bad_options() -> None:
    with pytest.raises(ConfigError, match=r"^video: width: expected an even number of pixels > 0, got 321$"):
        render.VideoRecorder(Path("v.mp4"), width=321)
    with pytest.raises(ConfigError, match=r"^video: fps: expected a number > 0, got 0$"):
        render.VideoRecorder(Path("v.mp4"), fps=0)
    with pytest.raises(UnknownNameError, match=r"^unknown video quality 'ultra'; allowed: auto, full, fast$"):
        render.VideoRecorder(Path("v.mp4"), quality="ultra")


def test_missing_gl_is_a_render_error_naming_the_library(arena: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(*args: Any, **kwargs: Any) -> Any:
        raise ImportError("Cannot initialize a EGL device display")

    monkeypatch.setattr(mujoco, "Renderer", broken)
    monkeypatch.setattr(render, "_gl_backend", lambda: "egl")
    with pytest.raises(RenderError, match=r"^offscreen rendering failed \(MUJOCO_GL=egl\): Cannot "
                                          r"initialize a EGL device display; needs libEGL"):
        render.make_renderer(arena.model, W, H)


def test_caption_is_burned_in() -> None:
    frame = np.full((H, W, 3), 128, dtype=np.uint8)
    out = render.caption(frame, "t = 1.0 s")
    assert out.shape == frame.shape
    assert (out[:20, :80] != 128).any() and (out[-20:, -80:] == 128).all()


@pytest.mark.skipif(importlib.util.find_spec("aavsim.physics.mujoco_truth") is None,
                    reason="MujocoTruth not available yet")
def test_summary_identical_with_and_without_video(tmp_path: Path) -> None:
    from aavsim.output.recorder import RerunRecorder

    scenario = load_scenario("I")
    plain = run_episode(scenario, "greedy", "mujoco", 5, max_steps=2)
    video = render.VideoRecorder(tmp_path / "v.mp4", width=W, height=H, fps=5, quality="fast")
    watched = run_episode(scenario, "greedy", "mujoco", 5, max_steps=2,
                          observers=[video, RerunRecorder(tmp_path / "e.rrd")])
    drop = set(TIMING_KEYS)
    assert {k: v for k, v in plain.summary().items() if k not in drop} == \
        {k: v for k, v in watched.summary().items() if k not in drop}
    assert video.frames == 1 + 2 * 5
    assert len(list(imageio.get_reader(tmp_path / "v.mp4").iter_data())) == video.frames


def test_fast_terrain_planes_lie_on_the_valley() -> None:
    from aavsim.config import with_overrides
    from aavsim.world import elevation

    s = with_overrides(load_scenario("I"), {"terrain.slope_west": 0.15, "terrain.slope_east": 0.05})
    for half, centre, rot in render.valley_planes(s):
        r = rot.reshape(3, 3)
        for u in (-1.0, 0.0, 1.0):  # along the slope: crease, middle, map edge
            top = centre + r @ np.array([u * half[0], 0.0, half[2]])
            assert np.isclose(top[2], elevation(s.terrain, top[0]), atol=1e-9)
        assert r[2, 2] > 0  # top face up
    (west, _, _), (east, _, _) = render.valley_planes(s)
    assert np.isclose(2 * west[0], 100 * np.hypot(1, 0.15))
    assert np.isclose(2 * east[0], 100 * np.hypot(1, 0.05))


@pytest.mark.parametrize(("env", "expected"), [
    ({}, "egl"), ({"DISPLAY": ":0"}, ""), ({"MUJOCO_GL": "osmesa"}, "osmesa"), ({"MUJOCO_GL": ""}, "egl"),
    ({"MUJOCO_GL": " "}, "egl")])
def test_importing_aavsim_defaults_headless_gl_once(env: dict[str, str], expected: str) -> None:
    """The Python API gets the same headless default as the CLI: importing aavsim sets it."""
    import os
    import subprocess
    import sys

    base = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    code = "import os, aavsim; print(os.environ.get('MUJOCO_GL', ''))"
    out = subprocess.run([sys.executable, "-c", code], env={**base, **env}, capture_output=True,
                         text=True, timeout=60, check=True)
    assert out.stdout.strip() == expected


def test_sub_steps_further_apart_than_frames_repeat_frames(arena: Any, tmp_path: Path) -> None:
    truth = _ArenaTruth(arena)
    video = render.VideoRecorder(tmp_path / "r.mp4", width=W, height=H, fps=20, quality="fast",
                                 show_caption=False)
    video.on_start(_start(truth))
    for k in range(1, 6):  # sub-steps every 0.1 s (the MuJoCo world's control updates)
        video.on_substep(0.1 * k, truth)  # type: ignore[arg-type]
    video.close()
    assert video.frames == 1 + 10  # 0.5 s at 20 fps: real time is kept
    assert len(list(imageio.get_reader(tmp_path / "r.mp4").iter_data())) == 11

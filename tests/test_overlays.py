"""Video overlays: victims visible as markers from the chase and the top camera, rescued ones
green, the chase camera keeping both banks in view, current arrows scaled by the local speed."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy import ndimage

from aavsim.config import load_scenario
from aavsim.output.video import FrameRenderer, Overlay, chase_view, river_banks

W, H = 640, 360


class _ArenaScene:
    """The MuJoCo arena at its initial state: what the frame renderer reads."""

    def __init__(self, arena: Any) -> None:
        self.arena = arena
        self.model = arena.model
        self.data = arena.initial_data()


@pytest.fixture(scope="module")
def scene() -> _ArenaScene:
    from aavsim.physics.arena import build_arena

    return _ArenaScene(build_arena(load_scenario("III")))


def _overlay(scene: _ArenaScene, rescued: int | None = None) -> Overlay:
    s = load_scenario("III")
    xy = np.asarray(scene.data.xpos[[v.body_id for v in scene.arena.victims]])[:, :2]
    means = np.column_stack([xy[:, 0], np.zeros(3), xy[:, 1], np.zeros(3)])
    active = np.ones(3, dtype=bool)
    points = np.full((3, 2), np.nan)
    if rescued is not None:
        active[rescued] = False
        points[rescued] = xy[rescued] + np.array([0.0, -10.0])
    return Overlay.from_tracks(means, np.broadcast_to(np.eye(4), (3, 4, 4)), active, points, s.n_vehicles)


def _blobs(frame: np.ndarray, colour: str) -> list[int]:
    r, g, b = (frame[..., c].astype(int) for c in range(3))
    mask = (r > 180) & (g < 90) & (b < 90) if colour == "red" else (g > 160) & (r < 120) & (b < 140)
    labels, n = ndimage.label(mask)
    return sorted(int((labels == k).sum()) for k in range(1, n + 1))


@pytest.mark.parametrize("camera", ["chase", "top"])
def test_every_victim_is_a_visible_marker(scene: _ArenaScene, camera: str) -> None:
    frames = FrameRenderer(scene, load_scenario("III"), width=W, height=H, camera=camera, quality="fast")
    try:
        plain = frames.render(None)
        marked = frames.render(_overlay(scene))
        one_rescued = frames.render(_overlay(scene, rescued=1))
    finally:
        frames.close()
    assert sum(_blobs(plain, "red")) < 20  # the scene itself has no victim-red
    big = [n for n in _blobs(marked, "red") if n >= 60]  # a 16 px marker covers ~200 px
    assert len(big) == 3, _blobs(marked, "red")
    assert len([n for n in _blobs(one_rescued, "red") if n >= 60]) == 2
    assert [n for n in _blobs(one_rescued, "green") if n >= 20]  # the rescue point


def test_chase_camera_keeps_both_banks_across_the_frame() -> None:
    s = load_scenario("I")
    west, east = river_banks(s, s.river.depth_ref_m)
    pos = np.array([[-2.0, 10.0, 5.0], [3.0, 12.0, 5.0]])  # vehicles close together mid-river
    centre, dist = chase_view(pos, banks_m=(west, east), fovy_deg=45.0, aspect=16 / 9)
    half_width_seen = dist * np.tan(np.radians(22.5)) * 16 / 9
    assert centre[0] - half_width_seen <= west and centre[0] + half_width_seen >= east
    _, near = chase_view(pos)  # without the banks the camera would sit close
    assert near < dist


def test_a_rescue_point_is_labelled_once_no_vehicle_sits_on_it() -> None:
    from aavsim.output.video import RESCUE_LABEL_CLEARANCE_M, rescue_labels

    points = np.array([[0.0, 0.0], [np.nan, np.nan], [50.0, 0.0]])
    near = RESCUE_LABEL_CLEARANCE_M - 0.5
    assert rescue_labels(points, np.array([[near, 0.0]])) == ["", "", "V2 safe"]
    assert rescue_labels(points, np.array([[0.0, RESCUE_LABEL_CLEARANCE_M + 0.5]])) == ["V0 safe", "", "V2 safe"]
    assert rescue_labels(points, np.zeros((0, 2))) == ["V0 safe", "", "V2 safe"]

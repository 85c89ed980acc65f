"""Offscreen video of an episode (``episode.mp4``) with ``mujoco.Renderer`` and imageio-ffmpeg.

Frames are taken at ``fps`` in *simulated* time: after every physics sub-step the recorder
checks whether the sim time has passed the next frame time ``n / fps`` and, if so, renders one
frame, repeated for every frame time it covers when sub-steps are further apart than frames (so
a 60 s episode at 20 fps has 1 + floor(60·20) frames, whatever the wall time or the sub-step).

Cameras:

- ``chase``: a free camera looking north whose look-at point is the centroid c of the vehicles
  and the victims still in the problem; its distance grows with their spread,
  ``D = max(D_min, 1.6 · max_k |x_k − c| + D_min / 2, D_banks)``, where ``D_banks`` keeps both
  river banks across the frame (:func:`chase_view`), so the action and the banks stay in view.
  The banks are the V's two at d_ref, or on a grid terrain the wet area's east extent within
  ``CHASE_BANK_WINDOW_M`` of c along q (:func:`river_span`).
- ``top``: the arena's fixed top-down camera.
- any other name: a camera of the model (e.g. ``aav_0/chase``).

Overlays (:class:`FrameRenderer`, :class:`Overlay`): user geoms appended to the ``mjvScene``
after ``mjv_updateScene`` — victim markers and IDs sized in pixels, rescue points, vehicle IDs,
the tracks' 2σ ellipses, the nominal plans, the assignment lines, and current arrows whose
length follows eq (1)'s surface speed. A victim the terrain hides from every vehicle this step
is marked amber (``V<j> hidden``), one under water (the sinking model) blue (``V<j> under water``).

On a grid terrain (:mod:`aavsim.terrain`) the overlays sit on the local water surface, or the
ground where it is dry (:func:`aavsim.output.terrainview.surface_z`), instead of the V's level
d_ref; the current arrows sample ``world.current_velocity`` (along the channel's tangent) every
``CURRENT_SPACING_M / 2`` both ways over the map and are drawn where the water is.

Without a display, importing :mod:`aavsim` sets ``MUJOCO_GL=egl`` before MuJoCo is first
imported (unless ``MUJOCO_GL`` is set already). When no GL context can be made, :class:`~aavsim.errors.RenderError` says
what is missing.

Quality: ``full`` draws the physics scene as it is, with MuJoCo's shadows and reflections.
``fast`` turns both off, renders without multisampling, and draws the terrain heightfield
(≈ 10⁵ cells, most of a software rasteriser's time) as its two exact planes instead: the valley
z = slope_west·(−p) for p < 0, slope_east·p for p ≥ 0 is two inclined planes, each a thin box of half-length
|p_edge|·√(1 + slope²)/2 tilted by atan(slope) about the q axis; the heightfield itself is hidden
(geom group 0, where the arena keeps only the terrain). ``auto`` (default) picks ``fast`` when the
GL renderer is a software one (llvmpipe, softpipe, SwiftShader) and ``full`` otherwise. A grid
terrain has no exact planes: ``fast`` keeps its heightfield, and its shadows (a
``FAST_GRID_SHADOW_PX`` map): without them the heightfield renders as one flat colour, and the
bluffs that hide victims cannot be seen (on llvmpipe, 1280 × 720: ≈ 0.18 s a frame against 0.1 s).

Encoding: H.264 (libx264), pixel format yuv420p (plays in common players); width and height
must be even. A caption (sim time, rescued count) is burned into each frame with PIL.

Kinematic fidelity has no physics scene: :class:`VideoRecorder` raises
``RenderError("video is not available at kinematic fidelity ...")`` when the episode starts.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario
from aavsim.errors import ConfigError, RenderError, UnknownNameError
from aavsim.output.terrainview import surface_z, wet_span_m
from aavsim.sim.episode import EpisodeResult, EpisodeStart, Observer, StepRecord
from aavsim.sim.truth import PhysicsScene, Truth

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

VIDEO_NAME = "episode.mp4"
#: Smallest chase-camera distance (m).
CHASE_MIN_DISTANCE_M = 25.0
#: Chase camera elevation (deg, negative looks down) and azimuth (deg, 90 looks north).
CHASE_ELEVATION_DEG = -30.0
CHASE_AZIMUTH_DEG = 90.0
#: ``fast`` quality on a grid terrain keeps MuJoCo's shadows (without them the heightfield renders
#: flat: no bluff or wall is seen) with a shadow map of at most this many pixels a side.
FAST_GRID_SHADOW_PX = 1024
#: Margin kept beyond each river bank by the chase camera (m).
BANK_MARGIN_M = 8.0
#: On a grid terrain, the chase camera keeps the river's banks within this distance along q of
#: the action's centre in view (m).
CHASE_BANK_WINDOW_M = 25.0
#: Overlay sizes in pixels (scaled by camera distance): victim marker diameter, current arrow
#: length at the fastest current.
VICTIM_MARKER_PX = 16.0
CURRENT_ARROW_PX = 60.0
#: Spacing of the current arrows along q (m; half that across the river) and the height of the
#: overlays above the water surface (m).
CURRENT_SPACING_M = 25.0
OVERLAY_LIFT_M = 0.3
#: A rescue point's label (``V<j> safe``) is left off while a vehicle is closer to it than this
#: (m, horizontal): the rescuing vehicle sits on it, and its own label would be drawn over it.
RESCUE_LABEL_CLEARANCE_M = 10.0
ELLIPSE_SEGMENTS = 24
#: Vehicle colours (RGB), shared with the Rerun recorder.
PALETTE_RGB = np.array([[230, 90, 40], [40, 120, 230], [250, 200, 30], [150, 70, 200],
                        [30, 180, 120], [200, 50, 120]], dtype=np.uint8)
KINEMATIC_MESSAGE = ("video is not available at kinematic fidelity (there is no physics scene to "
                     "render); use --fidelity mujoco or --no-video")


def _gl_backend() -> str:
    """The GL backend MuJoCo picked when it was imported (it reads MUJOCO_GL only then)."""
    try:
        from mujoco.rendering.classic import gl_context

        return str(getattr(gl_context, "_MUJOCO_GL", os.environ.get("MUJOCO_GL", "")))
    except ImportError:
        return os.environ.get("MUJOCO_GL", "")


def _gl_hint(backend: str) -> str:
    if backend == "egl":
        return "libEGL with an EGL driver (e.g. apt install libegl1 libgl1-mesa-dri / libegl-mesa0)"
    if backend == "osmesa":
        return "libOSMesa (e.g. apt install libosmesa6)"
    return ("an OpenGL display (set DISPLAY), or set MUJOCO_GL=egl before anything imports mujoco "
            "and install libEGL / Mesa")


def make_renderer(model: Any, width: int, height: int) -> Any:
    """A ``mujoco.Renderer`` of ``width`` × ``height`` pixels for ``model``.

    Grows the model's offscreen buffer (``vis.global_.offwidth/offheight``, visual only) if it is
    smaller than the frame.

    Raises:
        RenderError: no GL context could be created (names the library that is missing).
    """
    import mujoco

    g = model.vis.global_
    g.offwidth = max(int(g.offwidth), width)
    g.offheight = max(int(g.offheight), height)
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # ImportError, OSError, RuntimeError from the GL backends
        backend = _gl_backend()
        raise RenderError(f"offscreen rendering failed (MUJOCO_GL={backend or '(unset)'}): {exc}; "
                          f"needs {_gl_hint(backend)}") from exc


QUALITIES = ("auto", "full", "fast")
_SOFTWARE_GL = ("llvmpipe", "softpipe", "swiftshader", "software")


def gl_renderer_name() -> str:
    """The current GL context's ``GL_RENDERER`` string ('' if it cannot be read)."""
    try:
        from OpenGL import GL

        name = GL.glGetString(GL.GL_RENDERER)
    except Exception:  # no PyOpenGL, or no current context
        return ""
    return name.decode(errors="replace") if isinstance(name, bytes) else str(name or "")


def is_software_gl(renderer_name: str) -> bool:
    """True for a CPU rasteriser (Mesa llvmpipe/softpipe, SwiftShader)."""
    low = renderer_name.lower()
    return any(k in low for k in _SOFTWARE_GL)


def valley_planes(scenario: Any, thickness_m: float = 0.2,
                  extent_m: tuple[tuple[float, float], tuple[float, float]] | None = None
                  ) -> list[tuple[NDArray[np.float64], ...]]:
    """Boxes (half sizes, centre, 3×3 rotation row-major) whose top faces are the valley's slopes.

    Args:
        scenario: the scenario (its ``terrain``: slopes and map ranges, m).
        thickness_m: box thickness below the surface (m).
        extent_m: ``((p_min, p_max), (q_min, q_max))`` to cover (m), e.g. the heightfield's
            extent; the map's ranges if None.
    """
    t = scenario.terrain
    (p0, p1), (q0, q1) = extent_m if extent_m is not None else (t.p_range_m, t.q_range_m)
    qc, hq = 0.5 * (q0 + q1), 0.5 * (q1 - q0)
    out: list[tuple[NDArray[np.float64], ...]] = []
    for edge, slope in ((p0, t.slope_west), (p1, t.slope_east)):
        # Box x axis runs from the crease (p = 0, z = 0) towards the edge, rising by ``slope``.
        sign = 1.0 if edge > 0 else -1.0
        n = math.hypot(1.0, slope)
        x_axis = np.array([sign, 0.0, slope]) / n
        y_axis = np.array([0.0, 1.0, 0.0])
        z_axis = np.cross(x_axis, y_axis)
        if z_axis[2] < 0:
            y_axis, z_axis = -y_axis, -z_axis
        half = np.array([0.5 * abs(edge) * n, hq, 0.5 * thickness_m])
        centre = np.array([0.5 * edge, qc, 0.5 * slope * abs(edge)]) - half[2] * z_axis
        rot = np.column_stack([x_axis, y_axis, z_axis])
        out.append((half, np.asarray(centre, dtype=float), rot.ravel().astype(float)))
    return out


def camera_names(model: Any) -> list[str]:
    """``chase`` plus every camera name of the model."""
    import mujoco

    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
    return ["chase", *[n for n in names if n]]


def chase_view(positions: NDArray[np.float64], min_distance_m: float = CHASE_MIN_DISTANCE_M,
               banks_m: tuple[float, float] | None = None, fovy_deg: float = 45.0,
               aspect: float = 16.0 / 9.0) -> tuple[NDArray[np.float64], float]:
    """Look-at point (3,) and distance (m) of the chase camera for positions (K, 3) to frame.

    ``D = max(D_min, 1.6 · max_k |x_k − c| + D_min / 2, D_banks)`` about the centroid c. With
    ``banks_m = (west, east)`` (m), ``D_banks`` keeps both banks (plus ``BANK_MARGIN_M``) across
    the frame's width at the look-at depth: the camera looks north, so the width it sees there is
    ``2 D tan(fovy / 2) · aspect`` along p.
    """
    pos = np.asarray(positions, dtype=float)
    centre = pos.mean(axis=0)
    spread = float(np.max(np.linalg.norm(pos - centre, axis=1))) if pos.shape[0] else 0.0
    dist = max(min_distance_m, 1.6 * spread + 0.5 * min_distance_m)
    if banks_m is not None:
        half_width = max(centre[0] - banks_m[0], banks_m[1] - centre[0]) + BANK_MARGIN_M
        dist = max(dist, half_width / (math.tan(math.radians(fovy_deg) / 2.0) * aspect))
    return centre, dist


def caption(frame: NDArray[np.uint8], text: str) -> NDArray[np.uint8]:
    """Burn ``text`` into the top-left corner of an RGB frame (white on a dark band)."""
    from PIL import Image, ImageDraw, ImageFont

    h = frame.shape[0]
    size = max(12, h // 30)
    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img, "RGBA")
    try:
        font: Any = ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1 has one bitmap size
        font = ImageFont.load_default()
    box = draw.textbbox((0, 0), text, font=font)
    pad = size // 3
    draw.rectangle((0, 0, box[2] + 3 * pad, box[3] + 2 * pad), fill=(0, 0, 0, 150))
    draw.text((pad, pad), text, fill=(255, 255, 255, 255), font=font)
    return np.asarray(img)


def rescue_labels(rescue_points_m: FloatArray, vehicles_pq_m: FloatArray) -> list[str]:
    """The label of each rescue point: ``V<j> safe``, or empty for a target not rescued and for a
    rescue point within :data:`RESCUE_LABEL_CLEARANCE_M` of a vehicle.

    Args:
        rescue_points_m: (M, 2) rescue points (p, q), NaN where the target was not rescued.
        vehicles_pq_m: (N, 2) vehicle positions (p, q).
    """
    pts = np.asarray(rescue_points_m, dtype=float).reshape(-1, 2)
    veh = np.asarray(vehicles_pq_m, dtype=float).reshape(-1, 2)
    near = np.zeros(len(pts), dtype=bool)
    if veh.size:
        gap = np.linalg.norm(pts[:, None, :] - veh[None, :, :], axis=2)
        near = np.any(gap < RESCUE_LABEL_CLEARANCE_M, axis=1)
    return [f"V{j} safe" if np.all(np.isfinite(pts[j])) and not near[j] else "" for j in range(len(pts))]


@dataclass(frozen=True)
class Overlay:
    """What the planner knows and intends, drawn into the MuJoCo scene (metres, world frame).

    Attributes:
        track_means: (M, 2) track means (p, q).
        track_covs: (M, 2, 2) position covariances (m²).
        active: (M,) targets still in the problem (the others get no marker or ellipse).
        rescue_points: (M, 2) where each target was rescued, NaN where it was not.
        nominal_paths: (N, K, 2) the plan's predicted vehicle positions, or None.
        assigned: (N,) each vehicle's assigned target (scenario index), −1 for none.
        hidden: (M,) surfaced victims the terrain hid from every vehicle this step, or None.
        sunk: (M,) victims under water this step (the sinking model), or None.
    """

    track_means: FloatArray
    track_covs: FloatArray
    active: BoolArray
    rescue_points: FloatArray
    nominal_paths: FloatArray | None
    assigned: NDArray[np.int64]
    hidden: BoolArray | None = None
    sunk: BoolArray | None = None

    @classmethod
    def from_tracks(cls, means: FloatArray, covs: FloatArray, active: BoolArray,
                    rescue_points: FloatArray, n_vehicles: int) -> Overlay:
        """Tracks only (no plan): from (M, 4) track means and (M, 4, 4) covariances."""
        ix = [world.TP, world.TQ]
        return cls(np.asarray(means)[:, ix], np.asarray(covs)[:, ix][:, :, ix],
                   np.asarray(active, dtype=bool), rescue_points, None,
                   np.full(n_vehicles, -1, dtype=np.int64))

    @classmethod
    def from_record(cls, record: StepRecord, rescue_points: FloatArray) -> Overlay:
        """The tracks after the step and the plan the step executed."""
        n = int(record.vehicles.shape[0])
        base = cls.from_tracks(record.track_means, record.track_covs, record.active, rescue_points, n)
        ids = np.asarray(record.plan_target_ids)
        a = np.asarray(record.plan.assignment)
        assigned = np.full(n, -1, dtype=np.int64)
        if ids.size and a.size:
            assigned[: min(n, a.size)] = ids[a[:n]]
        nom = np.asarray(record.plan.nominal_paths, dtype=float)
        m = base.active.shape[0]
        hidden = np.asarray(record.hidden, dtype=bool)
        return dataclasses.replace(base, nominal_paths=nom if nom.ndim == 3 and nom.shape[0] == n else None,
                                   assigned=assigned, hidden=hidden.copy() if hidden.shape == (m,) else None,
                                   sunk=np.asarray(record.sunk, dtype=bool).copy())

    def victim_mark(self, j: int) -> tuple[str, NDArray[np.float32]]:
        """Victim ``j``'s marker label and colour: hidden by terrain (amber) before under water
        (blue), else plain red."""
        if self.hidden is not None and j < self.hidden.size and self.hidden[j]:
            return f"V{j} hidden", _HIDDEN_RGBA
        if self.sunk is not None and j < self.sunk.size and self.sunk[j]:
            return f"V{j} under water", _SUNK_RGBA
        return f"V{j}", _VICTIM_RGBA


class FrameRenderer:
    """Offscreen frames of a physics scene, with the planner's view drawn in as user geoms.

    Each frame is the model's scene (``mjv_updateScene``) plus user geoms appended to the
    ``mjvScene`` after it: a marker and ID over every victim still in the problem (a sphere of
    ``VICTIM_MARKER_PX`` pixels: its radius in metres is scaled by the camera distance,
    ``r = px · 2 d tan(fovy / 2) / H``, so it stays that size from the chase and the top camera),
    green markers at rescue points, vehicle IDs, each track's 2σ ellipse, the nominal plans, the
    assignment lines, and arrows on the water whose length is the local surface speed of eq (1)
    (``CURRENT_ARROW_PX`` pixels at the fastest current).

    Args:
        scene: the physics scene (model, data, arena).
        scenario: the scenario (terrain, river constants).
        width, height: frame size in pixels.
        camera: ``"chase"``, ``"top"`` or a camera name of the model.
        quality: ``"auto"``, ``"full"`` or ``"fast"`` (see the module docstring).
    """

    def __init__(self, scene: PhysicsScene, scenario: Scenario, *, width: int, height: int,
                 camera: str = "chase", quality: str = "auto") -> None:
        import mujoco

        model = scene.model
        self.model, self.data, self.scenario = model, scene.data, scenario
        self.width, self.height, self.camera = width, height, camera
        names = camera_names(model)
        if camera not in names:
            raise UnknownNameError("camera", camera, names)
        self.cam: Any
        if camera == "chase":
            self.cam = mujoco.MjvCamera()
            self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            self.cam.elevation = CHASE_ELEVATION_DEG
            self.cam.azimuth = CHASE_AZIMUTH_DEG
            self._fovy = float(model.vis.global_.fovy)
        else:
            self.cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
            self._fovy = float(model.cam_fovy[self.cam])
        arena = scene.arena
        self._vehicle_bodies = [v.body_id for v in arena.vehicles] if arena is not None else None
        self._victim_bodies = [v.body_id for v in arena.victims] if arena is not None else []
        self._water = int(arena.water_mocap) if arena is not None else -1
        self._renderer = make_renderer(model, width, height)
        self.gl_renderer = gl_renderer_name()
        self.fast = quality == "fast" or (quality == "auto" and is_software_gl(self.gl_renderer))
        grid = scenario.terrain.grid is not None
        vq = model.vis.quality
        if self.fast and (int(vq.offsamples) != 0 or (grid and int(vq.shadowsize) > FAST_GRID_SHADOW_PX)):
            # Multisampling is a software rasteriser's largest cost after the heightfield (4x
            # MSAA: 115 ms a 1280x720 frame on llvmpipe, none: 51 ms). It is a visual setting
            # only (the physics never reads model.vis), so the episode is unchanged; so is the
            # shadow map's size.
            self._renderer.close()
            vq.offsamples = 0
            if grid:
                vq.shadowsize = min(int(vq.shadowsize), FAST_GRID_SHADOW_PX)
            self._renderer = make_renderer(model, width, height)
        flags = mujoco.mjtRndFlag
        self._flags_off = ([] if not self.fast else [flags.mjRND_REFLECTION] if grid
                           else [flags.mjRND_SHADOW, flags.mjRND_REFLECTION])
        self.option = mujoco.MjvOption()
        self._proxies = self._terrain_proxies(arena) if self.fast else []
        self._arrow_grid = current_grid(scenario)

    def _terrain_proxies(self, arena: Any) -> list[tuple[NDArray[np.float64], ...]]:
        terrain_geom = getattr(arena, "terrain_geom", -1) if arena is not None else -1
        if terrain_geom < 0 or self.scenario.terrain.grid is not None:  # a grid has no exact planes
            return []
        m = self.model
        self.option.geomgroup[int(m.geom_group[terrain_geom])] = 0
        # Cover the heightfield's own extent (it may overhang the map's ranges).
        h = int(m.geom_dataid[terrain_geom])
        cx, cy = (float(v) for v in m.geom_pos[terrain_geom][:2])
        rx, ry = (float(v) for v in m.hfield_size[h][:2])
        return valley_planes(self.scenario, extent_m=((cx - rx, cx + rx), (cy - ry, cy + ry)))

    def vehicle_positions(self) -> NDArray[np.float64]:
        """(N, 3) vehicle body positions (m)."""
        if self._vehicle_bodies is not None:
            return np.asarray(self.data.xpos[self._vehicle_bodies], dtype=float)
        return np.asarray(self.data.xpos[1:], dtype=float)

    def render(self, overlay: Overlay | None = None, text: str | None = None) -> NDArray[np.uint8]:
        """One RGB frame (H, W, 3) of the current state, with ``overlay`` and a caption."""
        import mujoco

        d_ref = (float(self.data.mocap_pos[self._water, 2]) if self._water >= 0
                 else self.scenario.river.depth_ref_m)
        if self.camera == "chase":
            active = overlay.active if overlay is not None else np.ones(len(self._victim_bodies), bool)
            victims = np.asarray(self.data.xpos[self._victim_bodies], dtype=float)[active]
            pos = np.concatenate([self.vehicle_positions(), victims])
            qc = float(pos[:, 1].mean()) if pos.size else 0.0
            banks = river_span(self.scenario, d_ref, qc - CHASE_BANK_WINDOW_M, qc + CHASE_BANK_WINDOW_M)
            centre, dist = chase_view(pos, banks_m=banks, fovy_deg=self._fovy, aspect=self.width / self.height)
            self.cam.lookat[:] = centre
            self.cam.distance = dist
        self._renderer.update_scene(self.data, camera=self.cam, scene_option=self.option)
        scn = self._renderer.scene
        for flag in self._flags_off:
            scn.flags[flag] = 0
        draw = _SceneDraw(scn, np.array(scn.camera[0].pos, dtype=float), self._fovy, self.height)
        for half, centre_, rot in self._proxies:
            draw.geom(mujoco.mjtGeom.mjGEOM_BOX, half, centre_, rot, _PROXY_RGBA)
        self._draw_overlay(draw, overlay, d_ref)
        frame = self._renderer.render()
        return caption(frame, text) if text else frame

    def lifted(self, pq: FloatArray, d_ref: float) -> FloatArray:
        """Points (K, 2) → (K, 3) at ``OVERLAY_LIFT_M`` above the water surface under them: the
        level d_ref on the V, the local surface (the ground where dry) on a grid."""
        pq = np.asarray(pq, dtype=float).reshape(-1, 2)
        return np.column_stack([pq, surface_z(self.scenario.terrain, pq[:, 0], pq[:, 1], d_ref) + OVERLAY_LIFT_M])

    def _draw_overlay(self, draw: _SceneDraw, overlay: Overlay | None, d_ref: float) -> None:
        self._draw_current(draw, d_ref)
        vpos = self.vehicle_positions()
        for i, x in enumerate(vpos):
            draw.marker(x + np.array([0.0, 0.0, 2.5]), 4.0, _rgba(i), f"AAV {i}")
        if overlay is None:
            return
        victims = np.asarray(self.data.xpos[self._victim_bodies], dtype=float)
        for j in np.flatnonzero(overlay.active):
            if j < victims.shape[0]:
                label, rgba = overlay.victim_mark(int(j))
                draw.marker(victims[j] + np.array([0.0, 0.0, 0.6]), VICTIM_MARKER_PX / 2, rgba, label)
        labels = rescue_labels(overlay.rescue_points, vpos[:, :2])
        for j in np.flatnonzero(np.all(np.isfinite(overlay.rescue_points), axis=1)):
            draw.marker(self.lifted(overlay.rescue_points[j], d_ref)[0], VICTIM_MARKER_PX / 3, _RESCUED_RGBA,
                        labels[j])
        on = np.flatnonzero(overlay.active)
        if on.size:
            ell = ellipses_2sigma(overlay.track_means[on], overlay.track_covs[on], ELLIPSE_SEGMENTS)
            for strip in ell:
                draw.polyline(self.lifted(strip, d_ref), 2.0, _TRACK_RGBA)
        if overlay.nominal_paths is not None:
            for i, path in enumerate(overlay.nominal_paths):
                draw.polyline(self._path_points(path, d_ref), 3.0, _rgba(i))
        for i, j in enumerate(overlay.assigned):
            if 0 <= j < overlay.track_means.shape[0] and overlay.active[j] and i < vpos.shape[0]:
                draw.line(vpos[i], self.lifted(overlay.track_means[j], d_ref)[0], 1.5, _rgba(i, 0.7))

    def _path_points(self, path: FloatArray, d_ref: float) -> FloatArray:
        """A nominal path (K, 2) lifted above the ground or the water, whichever is higher."""
        z = world.surface_height(self.scenario.terrain, path[:, 0], path[:, 1], d_ref) + OVERLAY_LIFT_M
        return np.column_stack([path, z])

    def _draw_current(self, draw: _SceneDraw, d_ref: float) -> None:
        """Arrows along the surface current of eq (1), length ∝ local speed, drawn as lines (a
        shaft and two barbs: a line costs a software rasteriser almost nothing, a 3D arrow
        mesh ≈ 0.1 ms each)."""
        p, q = self._arrow_grid
        w_ = world.current_velocity(self.scenario.terrain, self.scenario.river, p, q, d_ref)
        speed = np.hypot(w_[:, 0], w_[:, 1])
        top = float(speed.max()) if speed.size else 0.0
        if top <= 0.0:
            return
        keep = np.flatnonzero(speed > 0.05 * top)  # in the river: eq (1) is 0 where it is dry
        z = surface_z(self.scenario.terrain, p[keep], q[keep], d_ref)
        seen = draw.in_view(np.column_stack([p[keep], q[keep], z]), self.width / self.height)
        keep, z = keep[seen], z[seen]
        start = np.column_stack([p[keep], q[keep], z + 0.5 * OVERLAY_LIFT_M])
        mpp = np.linalg.norm(start - draw.cam_pos, axis=1) * draw.px_scale
        length = CURRENT_ARROW_PX * mpp * speed[keep] / top  # (A,) m
        u = np.column_stack([w_[keep] / speed[keep, None], np.zeros(start.shape[0])])  # unit along flow
        side = np.column_stack([-u[:, 1], u[:, 0], np.zeros(start.shape[0])])
        tip = start + u * length[:, None]
        barb = 0.3 * length[:, None]
        for a, b, left, right in zip(start, tip, tip - barb * (u + 0.6 * side), tip - barb * (u - 0.6 * side),
                                     strict=True):
            draw.line(a, b, 2.0, _CURRENT_RGBA)
            draw.line(b, left, 2.0, _CURRENT_RGBA)
            draw.line(b, right, 2.0, _CURRENT_RGBA)

    def close(self) -> None:
        """Release the GL context (safe to call twice)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def current_grid(scenario: Scenario, spacing_m: float = CURRENT_SPACING_M) -> tuple[FloatArray, FloatArray]:
    """Points (p, q) of the current arrows: on the V a grid over the map at ``spacing_m`` along q
    and half that across, offset by half a cell from the valley floor so that no arrow sits on the
    crease; on a grid terrain every ``spacing_m / 2`` both ways (a meandering channel runs any
    way), offset by a quarter of it. The renderer draws the points that are in the water."""
    t = scenario.terrain
    if t.grid is not None:
        h = spacing_m / 2.0
        pp, qq = np.meshgrid(np.arange(t.p_range_m[0] + 0.5 * h, t.p_range_m[1], h),
                             np.arange(t.q_range_m[0] + 0.5 * h, t.q_range_m[1], h))
        return pp.ravel(), qq.ravel()
    p = np.arange(t.p_range_m[0] + 0.5 * spacing_m, t.p_range_m[1], spacing_m / 2.0)
    q = np.arange(t.q_range_m[0] + 0.5 * spacing_m, t.q_range_m[1], spacing_m)
    pp, qq = np.meshgrid(p, q)
    return pp.ravel(), qq.ravel()


def river_banks_array(scenario: Scenario, d_ref_m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """East positions (m) of the west and east banks, where d_ref − z(p) = 0, for depths (K,)."""
    t = scenario.terrain
    d = np.asarray(d_ref_m, dtype=float)
    west = -d / t.slope_west if t.slope_west > 0 else np.full_like(d, t.p_range_m[0])
    east = d / t.slope_east if t.slope_east > 0 else np.full_like(d, t.p_range_m[1])
    return np.maximum(west, t.p_range_m[0]), np.minimum(east, t.p_range_m[1])


def river_banks(scenario: Scenario, d_ref_m: float) -> tuple[float, float]:
    """East positions (m) of the west and east banks at one depth d_ref (m)."""
    west, east = river_banks_array(scenario, np.array([d_ref_m]))
    return float(west[0]), float(east[0])


def river_span(scenario: Scenario, d_ref_m: float, q_lo_m: float, q_hi_m: float) -> tuple[float, float] | None:
    """The banks (west, east) in p (m) to keep in view across ``q_lo ≤ q ≤ q_hi``: the V's two
    banks at d_ref (:func:`river_banks`), or a grid terrain's wet extent in that stretch (None
    where it is dry)."""
    g = scenario.terrain.grid
    if g is not None:
        return wet_span_m(g, d_ref_m, q_lo_m, q_hi_m)
    return river_banks(scenario, d_ref_m)


def ellipses_2sigma(means: FloatArray, covs: FloatArray, n_points: int = 48) -> FloatArray:
    """2-sigma ellipses of 2D Gaussians, closed strips of shape (M, n_points + 1, 2) in m.

    For ``Σ = V diag(λ) Vᵀ`` the ellipse is ``μ + 2 V diag(√λ) (cos t, sin t)``, t ∈ [0, 2π);
    vectorised: one batched ``eigh`` for all M covariances.

    Args:
        means: (M, 2) centres (m).
        covs: (M, 2, 2) covariances (m²).
        n_points: points per ellipse (the strip repeats the first to close it).
    """
    lam, vec = np.linalg.eigh(np.asarray(covs, dtype=float))
    t = np.linspace(0.0, 2.0 * math.pi, n_points + 1)
    circle = np.stack([np.cos(t), np.sin(t)], axis=-1)
    axes = vec * (2.0 * np.sqrt(np.maximum(lam, 0.0)))[:, None, :]
    return np.asarray(means, dtype=float)[:, None, :] + circle @ axes.transpose(0, 2, 1)


def _rgba(i: int, alpha: float = 1.0) -> NDArray[np.float32]:
    rgb = PALETTE_RGB[i % len(PALETTE_RGB)] / 255.0
    return np.array([*rgb, alpha], dtype=np.float32)


class _SceneDraw:
    """Appends user geoms to an ``mjvScene`` after ``mjv_updateScene`` (stops at ``maxgeom``)."""

    def __init__(self, scn: Any, cam_pos: FloatArray, fovy_deg: float, height_px: int) -> None:
        self.scn = scn
        self.cam_pos = cam_pos
        self._tan = math.tan(math.radians(fovy_deg) / 2.0)
        self.px_scale = 2.0 * self._tan / height_px
        self._forward = np.array(scn.camera[0].forward, dtype=float)
        self._up = np.array(scn.camera[0].up, dtype=float)

    def in_view(self, points: FloatArray, aspect: float, margin: float = 1.1) -> NDArray[np.bool_]:
        """Which points (K, 3) fall inside the camera's view frustum (widened by ``margin``):
        depth ``d = (x − c)·f > 0`` and ``|(x − c)·u| ≤ m d tan(fovy/2)``, ``|(x − c)·r| ≤ m d
        tan(fovy/2) · aspect`` with the camera's forward f, up u and right r = f × u."""
        rel = np.asarray(points, dtype=float) - self.cam_pos
        depth = rel @ self._forward
        lim = margin * self._tan * np.maximum(depth, 0.0)
        right = np.cross(self._forward, self._up)
        return (depth > 0) & (np.abs(rel @ self._up) <= lim) & (np.abs(rel @ right) <= lim * aspect)

    def metres_per_pixel(self, at: FloatArray) -> float:
        """Size (m) of one pixel at point ``at`` (perspective: ``2 d tan(fovy/2) / H``)."""
        return float(np.linalg.norm(np.asarray(at) - self.cam_pos)) * self.px_scale

    def next_geom(self) -> Any:
        scn = self.scn
        return scn.geoms[scn.ngeom] if scn.ngeom < scn.maxgeom else None

    def commit(self) -> None:
        self.scn.ngeom += 1

    def geom(self, kind: int, size: FloatArray, pos: FloatArray, mat: FloatArray,
             rgba: NDArray[np.float32], label: str = "") -> None:
        import mujoco

        g = self.next_geom()
        if g is None:
            return
        mujoco.mjv_initGeom(g, int(kind), np.asarray(size, dtype=float), np.asarray(pos, dtype=float),
                            np.asarray(mat, dtype=float), rgba)
        if label:
            g.label = label
        self.commit()

    def marker(self, pos: FloatArray, radius_px: float, rgba: NDArray[np.float32], label: str) -> None:
        """A sphere of ``radius_px`` pixels at ``pos`` with a text label."""
        import mujoco

        r = radius_px * self.metres_per_pixel(pos)
        self.geom(mujoco.mjtGeom.mjGEOM_SPHERE, np.array([r, r, r]), pos, _EYE9, rgba, label)

    def line(self, a: FloatArray, b: FloatArray, width_px: float, rgba: NDArray[np.float32]) -> None:
        import mujoco

        g = self.next_geom()
        if g is None:
            return
        mujoco.mjv_initGeom(g, int(mujoco.mjtGeom.mjGEOM_LINE), _ZERO3, _ZERO3, _EYE9, rgba)
        mujoco.mjv_connector(g, int(mujoco.mjtGeom.mjGEOM_LINE), width_px, np.asarray(a, dtype=float),
                             np.asarray(b, dtype=float))
        self.commit()

    def polyline(self, pts: FloatArray, width_px: float, rgba: NDArray[np.float32]) -> None:
        for k in range(len(pts) - 1):
            self.line(pts[k], pts[k + 1], width_px, rgba)


_EYE9 = np.eye(3).ravel()
_ZERO3 = np.zeros(3)
# The mean colour of the arena's checker texture (untextured: a texture stretched over a 500 m
# box renders darker than the tiled heightfield).
_PROXY_RGBA = np.array([0.40, 0.39, 0.255, 1.0], dtype=np.float32)
_VICTIM_RGBA = np.array([0.95, 0.15, 0.1, 1.0], dtype=np.float32)
_RESCUED_RGBA = np.array([0.2, 0.85, 0.3, 1.0], dtype=np.float32)
_TRACK_RGBA = np.array([1.0, 1.0, 1.0, 0.9], dtype=np.float32)
_CURRENT_RGBA = np.array([0.75, 0.92, 1.0, 0.85], dtype=np.float32)
_HIDDEN_RGBA = np.array([1.0, 0.62, 0.0, 1.0], dtype=np.float32)
_SUNK_RGBA = np.array([0.15, 0.25, 0.75, 1.0], dtype=np.float32)


class VideoRecorder(Observer):
    """Episode observer rendering offscreen frames at ``fps`` (sim time) into an MP4.

    Frames are drawn by a :class:`FrameRenderer` with the planner's view as overlays: the
    tracks after the last finished step and the plan that step executed (a frame inside period k
    shows the plan of step k − 1, at most one period old).

    Args:
        path: output ``.mp4``.
        camera: ``"chase"``, ``"top"`` or a camera name of the model.
        width, height: frame size in pixels (even numbers).
        fps: frames per simulated second.
        show_caption: burn the sim time and rescued count into the frames.
        quality: ``"auto"``, ``"full"`` or ``"fast"`` (see the module docstring).
        overlays: draw the victims' markers, IDs, ellipses, plans and the current.

    Raises:
        ConfigError: odd or non-positive size, non-positive fps.
        UnknownNameError: unknown quality.
    """

    wants_substeps = True

    def __init__(self, path: Path, *, camera: str = "chase", width: int = 1280, height: int = 720,
                 fps: int = 20, show_caption: bool = True, quality: str = "auto",
                 overlays: bool = True) -> None:
        if quality not in QUALITIES:
            raise UnknownNameError("video quality", quality, QUALITIES)
        for name, value in (("width", width), ("height", height)):
            if not isinstance(value, int) or value <= 0 or value % 2:
                raise ConfigError("video", name, f"expected an even number of pixels > 0, got {value!r}")
        if not fps > 0:
            raise ConfigError("video", "fps", f"expected a number > 0, got {fps!r}")
        self.path = Path(path)
        self.camera = camera
        self.width, self.height, self.fps = width, height, fps
        self.show_caption = show_caption
        self.quality = quality
        self.overlays = overlays
        self.gl_renderer = ""
        self.frames = 0
        self._writer: Any = None
        self._frames: FrameRenderer | None = None

    @property
    def cam(self) -> Any:
        """The camera frames are rendered from (``mujoco.MjvCamera`` or a camera id)."""
        return None if self._frames is None else self._frames.cam

    # -- lifecycle -------------------------------------------------------------------------
    def on_start(self, start: EpisodeStart) -> None:
        scene = start.truth.scene
        if scene is None:
            raise RenderError(KINEMATIC_MESSAGE)
        self._frames = FrameRenderer(scene, start.scenario, width=self.width, height=self.height,
                                     camera=self.camera, quality=self.quality)
        self.gl_renderer = self._frames.gl_renderer
        import imageio_ffmpeg

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio_ffmpeg.write_frames(
            str(self.path), (self.width, self.height), fps=self.fps, codec="libx264",
            pix_fmt_out="yuv420p", quality=None, bitrate=None,
            output_params=["-crf", "23", "-preset", "veryfast"], macro_block_size=2,
        )
        self._writer.send(None)  # start the generator
        m = start.scenario.n_targets
        self._n_targets = m
        self._rescued = 0
        self._rescue_points = np.full((m, 2), np.nan)
        targets = np.asarray(start.targets, dtype=float)
        self._overlay: Overlay | None = None
        if self.overlays:
            covs = np.broadcast_to(np.eye(4), (m, 4, 4)) * start.scenario.sensor.target_sigma_m**2
            self._overlay = Overlay.from_tracks(targets, covs, np.ones(m, dtype=bool), self._rescue_points,
                                                start.scenario.n_vehicles)
        self._next_t = 0.0
        self.frames = 0
        self._grab(0.0)

    def on_substep(self, sim_time_s: float, truth: Truth) -> None:
        # A small tolerance so that frame times landing on a sub-step boundary are not missed
        # through floating-point drift of the accumulated time.
        if sim_time_s + 1e-9 >= self._next_t:
            self._grab(sim_time_s)

    def on_step(self, record: StepRecord, truth: Truth) -> None:
        self._rescued = int(np.count_nonzero(record.rescued_by >= 0))
        for j in np.flatnonzero((record.rescued_by >= 0) & np.isnan(self._rescue_points[:, 0])):
            self._rescue_points[j] = world.target_positions(record.targets[j])
        if self.overlays:
            self._overlay = Overlay.from_record(record, self._rescue_points.copy())

    def on_end(self, result: EpisodeResult) -> None:
        self.close()

    def close(self) -> None:
        """Finish the file and release the GL context (safe to call twice)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._frames is not None:
            self._frames.close()
            self._frames = None

    def _grab(self, sim_time_s: float) -> None:
        if self._writer is None or self._frames is None:
            return
        text = None
        if self.show_caption:
            text = (f"t = {sim_time_s:6.1f} s   rescued {self._rescued}/{self._n_targets}"
                    f"   camera {self.camera}")
        frame = np.ascontiguousarray(self._frames.render(self._overlay, text))
        # Every frame time n / fps up to now gets a frame: when the sub-steps are further apart
        # than a frame (e.g. 0.1 s control updates at 20 fps) the frame is repeated, so the
        # video keeps real time (1 + floor(t · fps) frames at sim time t).
        due = math.floor(sim_time_s * self.fps + 1e-9) + 1
        for _ in range(max(1, due - self.frames)):
            self._writer.send(frame)
            self.frames += 1
        self._next_t = self.frames / self.fps

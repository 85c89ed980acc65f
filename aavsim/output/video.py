"""Offscreen video of an episode (``episode.mp4``) with ``mujoco.Renderer`` and imageio-ffmpeg.

Frames are taken at ``fps`` in *simulated* time: after every physics sub-step the recorder
checks whether the sim time has passed the next frame time ``n / fps`` and, if so, renders one
frame (so a 60 s episode at 20 fps has 1 + floor(60·20) frames, whatever the wall time).

Cameras:

- ``chase``: a free camera whose look-at point is the vehicles' centroid
  ``c = mean_i(x_i)``; its distance grows with their spread,
  ``D = max(D_min, 1.6 · max_i |x_i − c| + D_min / 2)``, so every vehicle stays in view.
- ``top``: the arena's fixed top-down camera.
- any other name: a camera of the model (e.g. ``aav_0/chase``).

Without a display, importing :mod:`aavsim` sets ``MUJOCO_GL=egl`` before MuJoCo is first
imported (unless ``MUJOCO_GL`` is set already). When no GL context can be made, :class:`~aavsim.errors.RenderError` says
what is missing.

Quality: ``full`` draws the physics scene as it is, with MuJoCo's shadows and reflections.
``fast`` turns both off, renders without multisampling, and draws the terrain heightfield
(≈ 10⁵ cells, most of a software rasteriser's time) as its two exact planes instead: the valley
z = slope_west·(−p) for p < 0, slope_east·p for p ≥ 0 is two inclined planes, each a thin box of half-length
|p_edge|·√(1 + slope²)/2 tilted by atan(slope) about the q axis; the heightfield itself is hidden
(geom group 0, where the arena keeps only the terrain). ``auto`` (default) picks ``fast`` when the
GL renderer is a software one (llvmpipe, softpipe, SwiftShader) and ``full`` otherwise.

Encoding: H.264 (libx264), pixel format yuv420p (plays in common players); width and height
must be even. A caption (sim time, rescued count) is burned into each frame with PIL.

Kinematic fidelity has no physics scene: :class:`VideoRecorder` raises
``RenderError("video is not available at kinematic fidelity ...")`` when the episode starts.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim.errors import ConfigError, RenderError, UnknownNameError
from aavsim.sim.episode import EpisodeResult, EpisodeStart, Observer, StepRecord
from aavsim.sim.truth import Truth

VIDEO_NAME = "episode.mp4"
#: Smallest chase-camera distance (m).
CHASE_MIN_DISTANCE_M = 25.0
#: Chase camera elevation (deg, negative looks down) and azimuth (deg, 90 looks north).
CHASE_ELEVATION_DEG = -30.0
CHASE_AZIMUTH_DEG = 90.0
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


def chase_view(positions: NDArray[np.float64], min_distance_m: float = CHASE_MIN_DISTANCE_M
               ) -> tuple[NDArray[np.float64], float]:
    """Look-at point (3,) and distance (m) of the chase camera for vehicle positions (N, 3)."""
    pos = np.asarray(positions, dtype=float)
    centre = pos.mean(axis=0)
    spread = float(np.max(np.linalg.norm(pos - centre, axis=1))) if pos.shape[0] else 0.0
    return centre, max(min_distance_m, 1.6 * spread + 0.5 * min_distance_m)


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


class VideoRecorder(Observer):
    """Episode observer rendering offscreen frames at ``fps`` (sim time) into an MP4.

    Args:
        path: output ``.mp4``.
        camera: ``"chase"``, ``"top"`` or a camera name of the model.
        width, height: frame size in pixels (even numbers).
        fps: frames per simulated second.
        show_caption: burn the sim time and rescued count into the frames.
        quality: ``"auto"``, ``"full"`` or ``"fast"`` (see the module docstring).

    Raises:
        ConfigError: odd or non-positive size, non-positive fps.
        UnknownNameError: unknown quality.
    """

    wants_substeps = True

    def __init__(self, path: Path, *, camera: str = "chase", width: int = 1280, height: int = 720,
                 fps: int = 20, show_caption: bool = True, quality: str = "auto") -> None:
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
        self.gl_renderer = ""
        self.frames = 0
        self._writer: Any = None
        self._renderer: Any = None

    # -- lifecycle -------------------------------------------------------------------------
    def on_start(self, start: EpisodeStart) -> None:
        import mujoco

        scene = start.truth.scene
        if scene is None:
            raise RenderError(KINEMATIC_MESSAGE)
        model = scene.model
        self._model, self._data = model, scene.data
        names = camera_names(model)
        if self.camera not in names:
            raise UnknownNameError("camera", self.camera, names)
        self._cam: Any
        if self.camera == "chase":
            self._cam = mujoco.MjvCamera()
            self._cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            self._cam.elevation = CHASE_ELEVATION_DEG
            self._cam.azimuth = CHASE_AZIMUTH_DEG
        else:
            self._cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, self.camera)
        arena = scene.arena
        self._vehicle_bodies = ([v.body_id for v in arena.vehicles] if arena is not None
                                else None)
        self._renderer = make_renderer(model, self.width, self.height)
        self.gl_renderer = gl_renderer_name()
        fast = self.quality == "fast" or (self.quality == "auto" and is_software_gl(self.gl_renderer))
        if fast and int(model.vis.quality.offsamples) != 0:
            # Multisampling is a software rasteriser's largest cost after the heightfield (4x
            # MSAA: 115 ms a 1280x720 frame on llvmpipe, none: 51 ms). It is a visual setting
            # only (the physics never reads model.vis), so the episode is unchanged.
            self._renderer.close()
            model.vis.quality.offsamples = 0
            self._renderer = make_renderer(model, self.width, self.height)
        flags = mujoco.mjtRndFlag
        self._flags_off = [flags.mjRND_SHADOW, flags.mjRND_REFLECTION] if fast else []
        self._option = mujoco.MjvOption()
        self._proxies: list[tuple[NDArray[np.float64], ...]] = []
        terrain_geom = getattr(arena, "terrain_geom", -1) if arena is not None else -1
        if fast and terrain_geom >= 0:
            self._option.geomgroup[int(model.geom_group[terrain_geom])] = 0
            # Cover the heightfield's own extent (it may overhang the map's ranges).
            h = int(model.geom_dataid[terrain_geom])
            cx, cy = (float(v) for v in model.geom_pos[terrain_geom][:2])
            rx, ry = (float(v) for v in model.hfield_size[h][:2])
            self._proxies = valley_planes(start.scenario, extent_m=((cx - rx, cx + rx), (cy - ry, cy + ry)))
            # The mean colour of the arena's checker texture (untextured: a texture stretched
            # over a 500 m box renders darker than the tiled heightfield).
            self._proxy_rgba = np.array([0.40, 0.39, 0.255, 1.0], dtype=np.float32)
        import imageio_ffmpeg

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio_ffmpeg.write_frames(
            str(self.path), (self.width, self.height), fps=self.fps, codec="libx264",
            pix_fmt_out="yuv420p", quality=None, bitrate=None,
            output_params=["-crf", "23", "-preset", "veryfast"], macro_block_size=2,
        )
        self._writer.send(None)  # start the generator
        self._n_targets = start.scenario.n_targets
        self._rescued = 0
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

    def on_end(self, result: EpisodeResult) -> None:
        self.close()

    def close(self) -> None:
        """Finish the file and release the GL context (safe to call twice)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- helpers ---------------------------------------------------------------------------
    def _vehicle_positions(self) -> NDArray[np.float64]:
        if self._vehicle_bodies is not None:
            return np.asarray(self._data.xpos[self._vehicle_bodies], dtype=float)
        return np.asarray(self._data.xpos[1:], dtype=float)

    def _grab(self, sim_time_s: float) -> None:
        import mujoco

        if self._writer is None:
            return
        if self.camera == "chase":
            centre, dist = chase_view(self._vehicle_positions())
            self._cam.lookat[:] = centre
            self._cam.distance = dist
        self._renderer.update_scene(self._data, camera=self._cam, scene_option=self._option)
        scene = self._renderer.scene
        for flag in self._flags_off:
            scene.flags[flag] = 0
        for half, centre, rot in self._proxies:
            if scene.ngeom < scene.maxgeom:
                geom = scene.geoms[scene.ngeom]
                mujoco.mjv_initGeom(geom, int(mujoco.mjtGeom.mjGEOM_BOX), half, centre, rot,
                                    self._proxy_rgba)
                scene.ngeom += 1
        frame = self._renderer.render()
        if self.show_caption:
            frame = caption(frame, f"t = {sim_time_s:6.1f} s   rescued {self._rescued}/{self._n_targets}"
                                   f"   camera {self.camera}")
        self._writer.send(np.ascontiguousarray(frame))
        self.frames += 1
        self._next_t = self.frames / self.fps
        if sim_time_s + 1e-9 >= self._next_t:  # fell behind (sub-step longer than a frame)
            self._next_t = math.floor(sim_time_s * self.fps + 1e-9) / self.fps + 1.0 / self.fps

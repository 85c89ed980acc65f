"""Rerun log of an episode (``episode.rrd``) and ``aavsim view``.

:class:`RerunRecorder` is an episode observer. It writes into its own
``rr.RecordingStream`` (never the global recording, so episodes never leak into each other)
and only reads what the episode hands it: it draws no random numbers and changes nothing.

World frame: x = p (east), y = q (north), z up (m), ``RIGHT_HAND_Z_UP``. Timelines: ``sim_time``
(a duration in seconds) and ``step`` (a sequence, k). Entity paths::

    scenario                      static TextDocument: name, description, vehicles, victims
    world                         static ViewCoordinates
    world/terrain                 static Mesh3D of z(p, q), vertices coloured by height
    world/river/extent            static LineStrips3D: river banks at d_ref(0)
    world/river/surface           Mesh3D: water plane at z = d_ref(k), between the banks
    world/river/centreline        grid terrain: static LineStrips3D, the channel at its d_ref(0) level
    world/aav/<i>                 Boxes3D: vehicle i, L × W × VEHICLE_HEIGHT_M, oriented by the
                                  pose quaternion (heading; roll and pitch too at mujoco)
    world/aav/<i>/path            LineStrips3D: the vehicle's true path so far
    world/target/<j>/truth        Points3D: the victim's true position while in the problem, green
                                  at its rescue step, then cleared (``rr.Clear``)
    world/target/<j>/track        Points3D: the Kalman estimate (cleared once out of the problem)
    world/target/<j>/track/ellipse  LineStrips3D: 2-sigma ellipse of the position covariance
    world/target/<j>/track/no_fix   Points3D: a marker on steps without an observation
    world/target/<j>/hidden       Points3D: amber, above the victim on steps the terrain hid it from
                                  every vehicle (``ray`` sensing), labelled "hidden by terrain"
    world/target/<j>/sunk         Points3D: blue, above the victim on steps it was under water
                                  (the sinking model), labelled "under water"
    world/plan/<i>/nominal        LineStrips3D: the planner's nominal path over the horizon
    world/plan/<i>/assignment     LineStrips3D: vehicle → its assigned target's estimate
    world/physics/...             mujoco fidelity: the model's geoms and body poses
                                  (:mod:`aavsim.output.mjrerun`), except the terrain heightfield and
                                  the water plane, which world/terrain and world/river/surface
                                  already draw; bodies at ``physics_rate_hz`` from the physics
                                  sub-steps; victims' bodies cleared (``rr.Clear``) once out of
                                  the problem (the physics parks them far away)
    world/focus                   Points3D: the centre of the action (vehicles and remaining
                                  victims), tracked by the default blueprint's 3D eye
    map/...                       the same in 2D for the top-down view (aav, aav_path, target,
                                  track, ellipse, plan, river, hidden, sunk)
    metrics/distance/<i>          Scalars: vehicle i to its assigned target's true position (m)
    metrics/planner_ms            Scalars: planner time of the step (ms)
    metrics/rescued               Scalars: victims rescued so far
    metrics/objective             Scalars: the planner's objective (eq 18 NBO, eq 22 greedy)
    metrics/depth_ref/true        Scalars: d_ref truth (m)
    metrics/depth_ref/estimate    Scalars: d_ref estimate (m), with ±2σ in .../upper, .../lower
    events                        TextLog: rescues and losses

The 2-sigma ellipse of a 2×2 position covariance ``Σ = V diag(λ) Vᵀ`` is
``μ + 2 V diag(√λ) (cos t, sin t)``, t ∈ [0, 2π).

A grid terrain (:mod:`aavsim.terrain`, :mod:`aavsim.output.terrainview`) is drawn from its grid:

- ``world/terrain``: the grid's nodes (decimated to ≲ ``MESH_MAX_VERTICES``, every 2 m on a
  301 × 601 grid), static.
- ``world/river/extent``, ``map/river/extent``: the wet area's edge at d_ref(0), static.
- ``world/river/surface``: a mesh over the wet cells at the water level (each node's bed +
  d_ref; the terrain hides it where the ground is higher, so the shoreline is where the two
  cross). The level moves with d_ref everywhere at once, so the mesh is logged at a depth d_m
  covering what is wet up to d_m + ``WATER_RELOG_M``, and a Transform3D lifts it by d_ref(k) − d_m
  every step; a new mesh is logged when d_ref(k) leaves d_m ± ``WATER_RELOG_M``.
- ``map/river``: LineStrips2D, the wet area's edge, logged again on every ``OUTLINE_RELOG_M``
  change of d_ref.
- Victims, tracks, ellipses and the marks above sit on the local water surface (the ground where
  dry), not at z = d_ref.
"""

from __future__ import annotations

import contextlib
import math
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario
from aavsim.errors import ConfigError, RenderError
from aavsim.output import terrainview as tv
from aavsim.output.video import PALETTE_RGB, ellipses_2sigma, river_banks, river_banks_array, river_span
from aavsim.sim.episode import EpisodeResult, EpisodeStart, Observer, StepRecord
from aavsim.sim.truth import Truth
from aavsim.terrain import TerrainGrid

FloatArray = NDArray[np.float64]

#: Box height drawn for a vehicle (the scenario gives only wheelbase and track), m.
VEHICLE_HEIGHT_M = 1.2
_PALETTE = PALETTE_RGB
_WATER = np.array([40, 110, 220, 110], dtype=np.uint8)
_VICTIM = np.array([220, 30, 30], dtype=np.uint8)
_RESCUED = np.array([40, 200, 60], dtype=np.uint8)
_TRACK = np.array([255, 255, 255], dtype=np.uint8)
_HIDDEN = np.array([255, 160, 0], dtype=np.uint8)
_EXTENT = np.array([140, 180, 230], dtype=np.uint8)  # a grid's wet edge at d_ref(0) on the map
_SUNK = np.array([40, 70, 200], dtype=np.uint8)
#: On a grid terrain: the water mesh is logged again when d_ref moves this far from the depth it
#: was logged at (and lifted in between), the map's wet outline on this change (m).
WATER_RELOG_M = 0.25
OUTLINE_RELOG_M = 0.05
#: Height of the hidden / under-water marks above the victim (m).
MARK_LIFT_M = 3.0
#: Steps between sends to a live viewer (a recording to a file alone is sent at the end).
LIVE_FLUSH_STEPS = 50


def _colour(i: int) -> NDArray[np.uint8]:
    return _PALETTE[i % len(_PALETTE)]


def _xyzw(wxyz: FloatArray) -> FloatArray:
    """(…, 4) quaternions (w, x, y, z) → (x, y, z, w)."""
    return np.asarray(wxyz, dtype=float)[..., [1, 2, 3, 0]]


def strip_array(strips: Sequence[FloatArray], arrow_type: pa.DataType) -> pa.ListArray:
    """Line strips (each (P_i, D)) as Rerun's ``LineStrip2D``/``3D`` arrow array of ``arrow_type``:
    the points cast to float32, as Rerun's own conversion does, in one array with the strips'
    offsets (Rerun converts a list of unequal strips one strip at a time)."""
    offsets = np.zeros(len(strips) + 1, dtype=np.int32)
    np.cumsum([len(x) for x in strips], out=offsets[1:])
    point = arrow_type.value_type
    flat = (np.concatenate(strips).astype(np.float32).reshape(-1) if len(strips)
            else np.zeros(0, dtype=np.float32))
    inner = pa.FixedSizeListArray.from_arrays(pa.array(flat), type=point)
    return pa.ListArray.from_arrays(pa.array(offsets), inner, type=arrow_type)


def terrain_mesh(scenario: Scenario, n_p: int = 41, n_q: int = 23) -> tuple[FloatArray, NDArray[np.uint32],
                                                                            NDArray[np.uint8]]:
    """The valley as a triangle mesh: vertices (V, 3) m, triangles (T, 3), colours (V, 3).

    The valley floor p = 0 is always a vertex so the V crease is exact. A grid terrain is its
    grid's nodes, decimated (:func:`aavsim.output.terrainview.terrain_mesh`; ``n_p``, ``n_q`` unused).
    """
    t = scenario.terrain
    if t.grid is not None:
        return tv.terrain_mesh(t.grid)
    p = np.unique(np.concatenate([np.linspace(t.p_range_m[0], 0.0, n_p // 2 + 1),
                                  np.linspace(0.0, t.p_range_m[1], n_p // 2 + 1)]))
    q = np.linspace(t.q_range_m[0], t.q_range_m[1], n_q)
    pp, qq = np.meshgrid(p, q)
    zz = world.elevation(t, pp, qq)
    verts = np.column_stack([pp.ravel(), qq.ravel(), zz.ravel()])
    i = np.arange(q.size - 1)[:, None] * p.size + np.arange(p.size - 1)[None, :]
    a, b, c, d = i, i + 1, i + p.size, i + p.size + 1
    tris = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3),
                           np.stack([a, d, c], -1).reshape(-1, 3)]).astype(np.uint32)
    # Height colouring: a ramp from valley green (z = 0) to ridge brown (z = max).
    h = (verts[:, 2] / max(float(zz.max()), 1e-9))[:, None]
    low, high = np.array([60.0, 130.0, 60.0]), np.array([150.0, 115.0, 80.0])
    return verts, tris, np.round(low + h * (high - low)).astype(np.uint8)


def describe(start: EpisodeStart) -> str:
    """The scenario text document (markdown)."""
    s = start.scenario
    lines = [f"# Scenario {s.name}", "", s.description or "(no description)", "",
             f"- planner: **{start.planner}**, fidelity: **{start.fidelity}**, seed: {start.seed}",
             f"- step T = {s.episode.step_s:g} s, at most {s.episode.max_steps} steps, "
             f"rescue radius {s.episode.rescue_radius_m:g} m",
             f"- river: d_ref(0) = {s.river.depth_ref_m:g} m, C1 = {s.river.c1_mps:g} m/s, "
             f"C2 = {s.river.c2:g}, U_riv = {s.river.depth_walk_var_m2:g} m²",
             "", "| vehicle | p (m) | q (m) | heading (rad) |", "| --- | --- | --- | --- |"]
    lines += [f"| {i} | {v.p_m:g} | {v.q_m:g} | {v.heading_rad:.3f} |" for i, v in enumerate(s.vehicles)]
    g = s.terrain.grid
    if g is not None:
        lines[7:7] = [f"- terrain: {s.terrain.kind}, a {g.shape[1]} × {g.shape[0]} grid every {g.cell_m:g} m; "
                      f"the river follows its {len(g.centreline_m)}-station centreline"]
    lines += ["", "| victim | p (m) | q (m) |", "| --- | --- | --- |"]
    lines += [f"| {j} | {t.p_m:g} | {t.q_m:g} |" for j, t in enumerate(s.targets)]
    return "\n".join(lines)


#: A point at the centre of the action (vehicles and victims still in the problem), per step;
#: the 3D view's eye tracks it.
FOCUS_ENTITY = "world/focus"
#: Margins around the action of the 3D eye and the top-down bounds (m).
FRAME_MARGIN_M = 15.0


@dataclass(frozen=True)
class Framing:
    """Where the default views look at the start (m, world frame).

    The 3D eye looks north and down 35° at the centre c of the vehicles and victims from a
    distance that fits their spread and both river banks, ``D = 1.3 · (half extent + margin)``
    (Rerun's default 3D field of view fits that half extent across the view), and follows
    :data:`FOCUS_ENTITY`. The top-down bounds cover the river banks, the vehicles and the victims
    with a margin, not the whole map.
    """

    look_target: tuple[float, float, float]
    eye: tuple[float, float, float]
    x_range_m: tuple[float, float]
    y_range_m: tuple[float, float]

    @classmethod
    def of(cls, start: EpisodeStart) -> Framing:
        s = start.scenario
        d0 = float(start.depth_ref_true_m)
        xy = np.concatenate([np.asarray(start.vehicles)[:, [world.P, world.Q]],
                             world.target_positions(np.asarray(start.targets))])
        banks = river_span(s, d0, float(xy[:, 1].min()), float(xy[:, 1].max()))
        west, east = banks if banks is not None else (np.inf, -np.inf)
        lo = np.minimum(xy.min(axis=0), [west, np.inf]) - FRAME_MARGIN_M
        hi = np.maximum(xy.max(axis=0), [east, -np.inf]) + FRAME_MARGIN_M
        centre = xy.mean(axis=0)
        zc = float(tv.surface_z(s.terrain, centre[0], centre[1], d0))
        half = 0.5 * float(np.max(hi - lo))
        dist = 1.3 * half
        elev = math.radians(35.0)
        eye = (float(centre[0]), float(centre[1] - dist * math.cos(elev)), zc + dist * math.sin(elev))
        return cls((float(centre[0]), float(centre[1]), zc), eye, (float(lo[0]), float(hi[0])),
                   (float(lo[1]), float(hi[1])))


def default_blueprint(framing: Framing | None = None) -> rrb.Blueprint:
    """3D world, top-down map, scalar time series and the event log; with ``framing`` the 3D eye
    and the map's bounds are set on the action instead of Rerun's fit to everything logged."""
    eye = bounds = None
    if framing is not None:
        eye = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=framing.eye,
                                look_target=framing.look_target, eye_up=(0.0, 0.0, 1.0),
                                tracking_entity=FOCUS_ENTITY)
        bounds = rrb.VisualBounds2D(x_range=framing.x_range_m, y_range=framing.y_range_m)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name="3D world", origin="world", eye_controls=eye),
                rrb.TextLogView(name="events", origin="events"),
                row_shares=[4, 1],
            ),
            rrb.Vertical(
                rrb.Spatial2DView(name="top-down", origin="map", visual_bounds=bounds),
                rrb.Tabs(
                    rrb.TimeSeriesView(name="distance to target (m)", origin="metrics/distance"),
                    rrb.TimeSeriesView(name="d_ref (m)", origin="metrics/depth_ref"),
                    rrb.TimeSeriesView(name="rescued", origin="metrics/rescued"),
                    rrb.TimeSeriesView(name="planner ms", origin="metrics/planner_ms"),
                    rrb.TimeSeriesView(name="objective", origin="metrics/objective"),
                ),
                rrb.TextDocumentView(name="scenario", origin="scenario"),
                row_shares=[3, 2, 1],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class RerunRecorder(Observer):
    """Episode observer writing a Rerun recording.

    ``on_step`` only keeps references to the step's (immutable) record; every
    ``flush_every_steps`` steps and at the end the buffered steps are turned into columns with
    numpy, vectorised over steps, and sent with ``send_columns`` (one call per entity and batch).
    What a send costs is mostly per call (each is a chunk the SDK encodes and writes, about
    0.1 ms whatever its rows), so a recording to a file alone sends the whole episode at its end,
    one chunk per entity; a live viewer gets batches of :data:`LIVE_FLUSH_STEPS` steps. The
    recording's content (entities, timelines, values) is the same either way.

    Args:
        path: ``.rrd`` file to write (None: no file, e.g. only a live viewer).
        spawn: also spawn a native viewer for this episode (on a free localhost port) and
            stream to it.
        connect: also stream to a running viewer at this gRPC address
            (``rerun+http://127.0.0.1:9876/proxy``, ``HOST:PORT`` or a port).
        physics: at mujoco fidelity, log the physics bodies through :mod:`aavsim.output.mjrerun`.
        flush_every_steps: steps buffered between sends; None: :data:`LIVE_FLUSH_STEPS` when
            streaming to a viewer (``spawn``, ``connect``), else everything at the end.
        physics_rate_hz: how often (per simulated second) at most the physics bodies' poses are
            logged at mujoco fidelity, from the physics sub-steps (the video's default frame
            rate; sub-steps come at every control update of the MuJoCo world, so that interval
            caps the rate). The planning-step data stays at 1/T.

    Raises:
        ConfigError: nowhere to send the log, ``flush_every_steps`` < 1, a viewer that does not
            start (``spawn``) or does not answer (``connect``): checked here, before the episode
            starts, so a failure leaves no partial recording.
    """

    def __init__(self, path: Path | None, *, spawn: bool = False, connect: str | None = None,
                 physics: bool = True, flush_every_steps: int | None = None, physics_rate_hz: float = 20.0) -> None:
        if path is None and not spawn and connect is None:
            raise ConfigError("RerunRecorder", "path", "give a file path, spawn=True or connect=ADDR")
        if flush_every_steps is not None and flush_every_steps < 1:
            raise ConfigError("RerunRecorder", "flush_every_steps",
                              f"expected an integer >= 1, got {flush_every_steps!r}")
        from aavsim.output.viewer import connect_viewer, spawn_viewer

        self.path = None if path is None else Path(path)
        self.spawn = spawn
        self.connect = connect
        #: gRPC URLs of the live viewers this recording streams to.
        self.viewer_urls: list[str] = []
        if connect is not None:
            self.viewer_urls.append(connect_viewer(connect))
        if spawn:
            self.viewer_urls.append(spawn_viewer())
        self.physics = physics
        #: Steps between sends (None: at the end only).
        self.flush_every_steps = (flush_every_steps if flush_every_steps is not None
                                  else LIVE_FLUSH_STEPS if self.viewer_urls else None)
        if not physics_rate_hz > 0:
            raise ConfigError("RerunRecorder", "physics_rate_hz", f"expected a number > 0, got {physics_rate_hz!r}")
        self.physics_rate_hz = float(physics_rate_hz)
        # Decided here, before the episode asks (the runner reads it before ``on_start``); with no
        # physics scene ``on_substep`` returns at once.
        self.wants_substeps = physics
        self.rec: rr.RecordingStream | None = None
        self._bridge: Any = None
        self._index_cache: tuple[NDArray[np.int64], FloatArray, list[rr.TimeColumn]] | None = None

    # -- lifecycle -------------------------------------------------------------------------
    def on_start(self, start: EpisodeStart) -> None:
        s = start.scenario
        self._scenario = s
        self._n, self._m = s.n_vehicles, s.n_targets
        self._half = np.array([s.vehicle.wheelbase_m, s.vehicle.track_m, VEHICLE_HEIGHT_M]) / 2.0
        self._lift = 0.0 if start.fidelity == "mujoco" else float(self._half[2])
        self._bridge = None
        self._victim_bodies: list[int] = []
        # Grid terrain: the depths the water mesh and the map's wet outline were last logged at.
        self._water_d: float | None = None
        self._outline_d: float | None = None
        # State rows (step 0 and every step): (step, t, poses, targets, rescued_by, d_ref true,
        # active after the step).
        self._states: list[tuple[int, float, FloatArray, FloatArray, NDArray[np.int64], float,
                                 NDArray[np.bool_]]] = []
        self._was_active = np.ones(self._m, dtype=bool)  # before the first buffered state row
        self._cleared = np.zeros(self._m, dtype=bool)  # victims whose truth point was cleared
        self._step, self._next_body_t, self._last_body_t = 0, 0.0, 0.0
        self._history: list[FloatArray] = []  # every vehicle position so far, for the paths
        self._steps: list[StepRecord] = []
        rec = rr.RecordingStream("aavsim", recording_id=uuid.uuid4())
        self.rec = rec
        sinks: list[Any] = []
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(self.path)))
        sinks.extend(rr.GrpcSink(url) for url in self.viewer_urls)
        rec.set_sinks(*sinks, default_blueprint=default_blueprint(Framing.of(start)))
        rec.send_recording_name(f"{s.name} {start.planner} {start.fidelity} seed {start.seed}")
        self._log_static(start)
        self._states.append((0, 0.0, np.asarray(start.vehicle_poses, dtype=float),
                             np.asarray(start.targets, dtype=float), np.full(self._m, -1, dtype=np.int64),
                             float(start.depth_ref_true_m), np.ones(self._m, dtype=bool)))
        if self.physics and start.fidelity == "mujoco":
            self._start_bridge(start.truth)
            self._next_body_t = 1.0 / self.physics_rate_hz

    def on_substep(self, sim_time_s: float, truth: Truth) -> None:
        """Physics bodies at ``physics_rate_hz``, on the step timeline at the step in progress."""
        if self._bridge is None or sim_time_s + 1e-9 < self._next_body_t:
            return
        scene = truth.scene
        if scene is not None:
            self._bridge.buffer_bodies(scene.data, self._step + 1, sim_time_s)
            self._last_body_t = sim_time_s
        self._next_body_t = (math.floor(sim_time_s * self.physics_rate_hz + 1e-9) + 1) / self.physics_rate_hz

    def on_step(self, record: StepRecord, truth: Truth) -> None:
        self._step = record.step
        self._states.append((record.step, record.sim_time_s, record.vehicle_poses, record.targets,
                             record.rescued_by, record.depth_ref_true_m, record.active.copy()))
        self._steps.append(record)
        if record.events:
            rec = self._rec()
            rec.set_time("step", sequence=record.step)
            rec.set_time("sim_time", duration=record.sim_time_s)
            for text in record.events:
                rec.log("events", rr.TextLog(text, level=rr.TextLogLevel.INFO))
        if self._bridge is not None:
            scene = truth.scene
            if scene is not None and record.sim_time_s > self._last_body_t + 1e-9:
                self._bridge.buffer_bodies(scene.data, record.step, record.sim_time_s)
            # Victims out of the problem are parked far away by the physics: clear them now.
            gone = [self._victim_bodies[j] for j in np.flatnonzero(~record.active) if j < len(self._victim_bodies)]
            self._bridge.hide(gone, record.step, record.sim_time_s)
        if self.flush_every_steps is not None and record.step % self.flush_every_steps == 0:
            self._flush()

    def on_end(self, result: EpisodeResult) -> None:
        rec = self._rec()
        self._flush()
        rec.set_time("step", sequence=result.steps)
        rec.set_time("sim_time", duration=self._last_time)
        level = rr.TextLogLevel.INFO if result.status == "ok" else rr.TextLogLevel.ERROR
        rec.log("events", rr.TextLog(
            f"episode {result.status}: {result.rescued}/{result.n_targets} rescued in "
            f"{result.steps} steps" + (f" ({result.reason})" if result.reason else ""), level=level))
        self._disconnect(rec)

    def close(self) -> None:
        """The episode raised: send the steps buffered so far and close the recording (a failure
        to send is dropped, so that the episode's own error is the one raised)."""
        rec = self.rec
        if rec is None:
            return
        with contextlib.suppress(Exception):
            self._flush()
        self._disconnect(rec)

    def _disconnect(self, rec: rr.RecordingStream) -> None:
        """Write out what the stream holds and end it."""
        rec.flush()
        rec.disconnect()
        self.rec = None

    # -- sending ---------------------------------------------------------------------------
    def _rec(self) -> rr.RecordingStream:
        if self.rec is None:
            raise RenderError("RerunRecorder used outside an episode (on_start not called)")
        return self.rec

    def _send(self, entity: str, steps: NDArray[np.int64], times: FloatArray, columns: Any) -> None:
        if steps.size:
            self._rec().send_columns(entity, indexes=self._indexes(steps, times), columns=columns)

    def _indexes(self, steps: NDArray[np.int64], times: FloatArray) -> list[rr.TimeColumn]:
        """The ``step`` and ``sim_time`` columns of these rows; built once for the arrays of a
        flush that most entities share (the last ones asked for are kept)."""
        cached = self._index_cache
        if cached is not None and cached[0] is steps and cached[1] is times:
            return cached[2]
        indexes = [rr.TimeColumn("step", sequence=steps), rr.TimeColumn("sim_time", duration=times)]
        self._index_cache = (steps, times, indexes)
        return indexes

    def _strips(self, entity: str, archetype: Any, steps: NDArray[np.int64], times: FloatArray,
                strips: list[FloatArray], lengths: NDArray[np.int64]) -> None:
        """Line strips with ``lengths[k]`` strips at row k (0 clears the entity at that time)."""
        batch = rr.components.LineStrip3DBatch if archetype is rr.LineStrips3D else rr.components.LineStrip2DBatch
        self._send(entity, steps, times, archetype.columns(strips=strip_array(strips, batch._ARROW_DATATYPE))
                   .partition(lengths))

    def _points(self, entity: str, archetype: Any, steps: NDArray[np.int64], times: FloatArray,
                positions: FloatArray, lengths: NDArray[np.int64], **extra: Any) -> None:
        """Points with ``lengths[k]`` points at row k (0 clears the entity at that time)."""
        cols = archetype.columns(positions=positions.reshape(-1, positions.shape[-1]), **extra)
        self._send(entity, steps, times, cols.partition(lengths))

    def _flush(self) -> None:
        if self._states:
            self._flush_states()
        if self._steps:
            self._flush_steps()
        if self._bridge is not None:
            self._bridge.flush()

    def _flush_states(self) -> None:
        st = self._states
        self._states = []
        steps = np.array([r[0] for r in st], dtype=np.int64)
        times = np.array([r[1] for r in st], dtype=float)
        self._last_time = float(times[-1])
        poses = np.stack([np.asarray(r[2], dtype=float) for r in st])  # (K, N, 7)
        targets = np.stack([np.asarray(r[3], dtype=float) for r in st])  # (K, M, 4)
        rescued = np.stack([np.asarray(r[4]) for r in st]) >= 0  # (K, M)
        d_true = np.array([r[5] for r in st], dtype=float)
        active = np.stack([r[6] for r in st])  # (K, M) after each row's step
        # A victim is drawn while in the problem and at the step it leaves it (green if rescued),
        # then cleared: it is never drawn where the physics parks it.
        shown = np.concatenate([self._was_active[None, :], active[:-1]], axis=0)
        self._was_active = active[-1].copy()
        self._flush_vehicles(steps, times, poses)
        self._flush_river(steps, times, d_true)
        self._flush_targets(steps, times, targets, rescued, shown, d_true)
        # The action's centre (vehicles and victims still in the problem), tracked by the 3D eye.
        pos = targets[:, :, [world.TP, world.TQ]]
        focus = np.array([np.concatenate([poses[r, :, :2], pos[r][active[r]]]).mean(axis=0)
                          for r in range(steps.size)])
        self._send(FOCUS_ENTITY, steps, times, rr.Points3D.columns(
            positions=np.column_stack([focus, self._water_z(focus, d_true)])).partition(
            np.ones(steps.size, dtype=np.int64)))
        self._send("metrics/depth_ref/true", steps, times, rr.Scalars.columns(scalars=d_true))
        self._send("metrics/rescued", steps, times,
                   rr.Scalars.columns(scalars=rescued.sum(axis=1).astype(float)))

    def _flush_vehicles(self, steps: NDArray[np.int64], times: FloatArray, poses: FloatArray) -> None:
        """Vehicle boxes and paths (3D), footprints and paths (map)."""
        n, k = self._n, steps.size
        ones = np.ones(k, dtype=np.int64)
        start = len(self._history)
        self._history.extend(poses[:, :, :3])
        hist = np.stack(self._history)  # (K_all, N, 3)
        centres = poses[:, :, :3] + np.array([0.0, 0.0, self._lift])
        quats = _xyzw(poses[:, :, 3:7])
        for i in range(n):
            self._send(f"world/aav/{i}", steps, times,
                       rr.Boxes3D.columns(centers=centres[:, i], quaternions=quats[:, i]))
            paths = [hist[: start + r + 1, i] for r in range(k)]
            self._strips(f"world/aav/{i}/path", rr.LineStrips3D, steps, times, paths, ones)
        # 2D footprints: the box's corners rotated by the yaw of the pose quaternion.
        w, x, y, z = (poses[..., c] for c in range(3, 7))
        yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))  # (K, N)
        corners = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1], [1, 1]], dtype=float) * self._half[:2]
        c, s_ = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
        outline = np.stack([c * corners[:, 0] - s_ * corners[:, 1],
                            s_ * corners[:, 0] + c * corners[:, 1]], axis=-1) + poses[:, :, None, :2]
        n_rows = np.full(k, n, dtype=np.int64)
        self._strips("map/aav", rr.LineStrips2D, steps, times, list(outline.reshape(k * n, 5, 2)), n_rows)
        self._strips("map/aav_path", rr.LineStrips2D, steps, times,
                     [hist[: start + r + 1, i, :2] for r in range(k) for i in range(n)], n_rows)

    def _flush_river(self, steps: NDArray[np.int64], times: FloatArray, d_true: FloatArray) -> None:
        """The water plane between the banks of each step's depth (3D and map); on a grid terrain
        the water mesh, its lift and the wet outline (:meth:`_flush_grid_river`)."""
        k, s = steps.size, self._scenario
        if s.terrain.grid is not None:
            self._flush_grid_river(s.terrain.grid, steps, times, d_true)
            return
        q0, q1 = s.terrain.q_range_m
        west, east = river_banks_array(s, d_true)
        quad = np.stack([np.column_stack([west, np.full(k, q0), d_true]),
                         np.column_stack([east, np.full(k, q0), d_true]),
                         np.column_stack([east, np.full(k, q1), d_true]),
                         np.column_stack([west, np.full(k, q1), d_true])], axis=1)  # (K, 4, 3)
        self._send("world/river/surface", steps, times,
                   rr.Mesh3D.columns(vertex_positions=quad.reshape(-1, 3)).partition(np.full(k, 4)))
        self._send("map/river", steps, times, rr.Boxes2D.columns(
            centers=np.column_stack([0.5 * (west + east), np.full(k, 0.5 * (q0 + q1))]),
            half_sizes=np.column_stack([0.5 * (east - west), np.full(k, 0.5 * (q1 - q0))])))

    def _flush_grid_river(self, grid: TerrainGrid, steps: NDArray[np.int64], times: FloatArray,
                          d_true: FloatArray) -> None:
        """A grid's water: the mesh at d_m when d_ref leaves d_m ± ``WATER_RELOG_M``, lifted by
        d_ref − d_m every row; the map's wet outline on every ``OUTLINE_RELOG_M`` change."""
        mesh_rows, meshes, lift = [], [], np.zeros(steps.size)
        line_rows, outlines = [], []
        for r, d in enumerate(d_true.tolist()):
            if self._water_d is None or abs(d - self._water_d) > WATER_RELOG_M:
                self._water_d = d
                mesh_rows.append(r)
                meshes.append(tv.water_mesh(grid, d, band_m=WATER_RELOG_M))
            lift[r] = d - self._water_d
            if self._outline_d is None or abs(d - self._outline_d) >= OUTLINE_RELOG_M:
                self._outline_d = d
                line_rows.append(r)
                outlines.append(tv.wet_outline(grid, d, stride=tv.stride_for(grid.shape)))
        if mesh_rows:
            rows = np.array(mesh_rows)
            verts = np.concatenate([v for v, _ in meshes])
            tris = np.concatenate([t for _, t in meshes])
            cols = [*rr.Mesh3D.columns(vertex_positions=verts).partition([len(v) for v, _ in meshes]),
                    *rr.Mesh3D.columns(triangle_indices=tris).partition([len(t) for _, t in meshes])]
            self._send("world/river/surface", steps[rows], times[rows], cols)
        self._send("world/river/surface", steps, times, rr.Transform3D.columns(
            translation=np.column_stack([np.zeros((steps.size, 2)), lift])))
        if line_rows:
            rows = np.array(line_rows)
            self._strips("map/river", rr.LineStrips2D, steps[rows], times[rows],
                         [line for lines in outlines for line in lines],
                         np.array([len(lines) for lines in outlines], dtype=np.int64))

    def _flush_targets(self, steps: NDArray[np.int64], times: FloatArray, targets: FloatArray,
                       rescued: NDArray[np.bool_], shown: NDArray[np.bool_], d_true: FloatArray) -> None:
        """Victims' true positions on the water surface (red, green once rescued) while shown;
        ``rr.Clear`` from the step after they left the problem."""
        pos = targets[:, :, [world.TP, world.TQ]]
        cols = np.where(rescued[..., None], _RESCUED, _VICTIM).astype(np.uint8)  # (K, M, 3)
        z = self._water_z(pos, d_true)  # (K, M)
        for j in range(self._m):
            on = shown[:, j]
            p3 = np.column_stack([pos[:, j], z[:, j]])[on]
            self._points(f"world/target/{j}/truth", rr.Points3D, steps[on], times[on], p3,
                         np.ones(int(on.sum()), dtype=np.int64), colors=cols[on, j])
            gone = np.flatnonzero(~on)
            if gone.size and not self._cleared[j]:  # once, at the first row after it left
                self._cleared[j] = True
                self._send(f"world/target/{j}/truth", steps[gone[:1]], times[gone[:1]],
                           rr.Clear.columns(is_recursive=[False]))
        labels = np.array([[f"V{j}" for j in range(self._m)]] * steps.size)
        self._points("map/target", rr.Points2D, steps, times, pos[shown], shown.sum(axis=1),
                     colors=cols[shown], labels=labels[shown])

    def _flush_steps(self) -> None:
        recs = self._steps
        self._steps = []
        steps = np.array([r.step for r in recs], dtype=np.int64)
        times = np.array([r.sim_time_s for r in recs], dtype=float)
        means = np.stack([r.track_means for r in recs])[:, :, [world.TP, world.TQ]]  # (K, M, 2)
        d = np.array([r.depth_ref_true_m for r in recs], dtype=float)  # (K,) each row's level
        zm = self._water_z(means, d)  # (K, M) the water under each track mean
        self._flush_tracks(recs, steps, times, means, d, zm)
        self._flush_plans(recs, steps, times, means, d, zm)
        self._flush_marks(recs, steps, times, d)
        self._flush_scalars(recs, steps, times)

    def _water_z(self, pq: FloatArray, d: FloatArray) -> FloatArray:
        """Heights (K, ...) of the water surface under points ``pq`` (K, ..., 2) at each row's
        depth ``d`` (K,): d itself on the V, the local surface (the ground where dry) on a grid."""
        d_rows = np.asarray(d, dtype=float).reshape(-1, *([1] * (pq.ndim - 2)))
        return tv.surface_z(self._scenario.terrain, pq[..., 0], pq[..., 1], d_rows)

    def _flush_marks(self, recs: list[StepRecord], steps: NDArray[np.int64], times: FloatArray,
                     d: FloatArray) -> None:
        """Above each victim still in the problem: amber on steps the terrain hid it from every
        vehicle, blue on steps it was under water (3D and map)."""
        m = self._m
        active = np.stack([r.active for r in recs])  # (K, M)
        hidden = np.stack([r.hidden if r.hidden.shape == (m,) else np.zeros(m, dtype=bool) for r in recs]) & active
        sunk = np.stack([r.sunk for r in recs]) & active
        pos = np.stack([r.targets for r in recs])[:, :, [world.TP, world.TQ]]
        z = self._water_z(pos, d) + MARK_LIFT_M
        p3 = np.concatenate([pos, z[..., None]], axis=-1)
        for name, mask in (("hidden", hidden), ("sunk", sunk)):
            for j in range(m):
                self._points(f"world/target/{j}/{name}", rr.Points3D, steps, times, p3[mask[:, j], j],
                             mask[:, j].astype(np.int64))
            self._points(f"map/{name}", rr.Points2D, steps, times, pos[mask], mask.sum(axis=1))

    def _flush_tracks(self, recs: list[StepRecord], steps: NDArray[np.int64], times: FloatArray,
                      means: FloatArray, z: FloatArray, zm: FloatArray) -> None:
        """Track means, 2σ ellipses and no-fix markers of the remaining targets (3D and map);
        ``z`` (K,) each row's level, ``zm`` (K, M) the water under the means."""
        m, k = self._m, steps.size
        active = np.stack([r.active for r in recs])  # (K, M)
        observed = np.stack([r.observed for r in recs])
        covs = np.stack([r.track_covs for r in recs])[:, :, [world.TP, world.TQ]][..., [world.TP, world.TQ]]
        ell = ellipses_2sigma(means.reshape(-1, 2), covs.reshape(-1, 2, 2)).reshape(k, m, -1, 2)
        zell = self._water_z(ell, z)  # (K, M, P)
        for j in range(m):
            on = active[:, j]
            base = f"world/target/{j}/track"
            mean3 = np.column_stack([means[:, j], zm[:, j]])
            self._points(base, rr.Points3D, steps, times, mean3[on], on.astype(np.int64))
            strips = [np.column_stack([ell[r, j], zell[r, j]]) for r in np.flatnonzero(on)]
            self._strips(f"{base}/ellipse", rr.LineStrips3D, steps, times, strips, on.astype(np.int64))
            lost = on & ~observed[:, j]
            marker = mean3[lost] + np.array([0.0, 0.0, 2.0])
            self._points(f"{base}/no_fix", rr.Points3D, steps, times, marker, lost.astype(np.int64))
        n_on = active.sum(axis=1)
        self._points("map/track", rr.Points2D, steps, times, means[active], n_on)
        self._strips("map/ellipse", rr.LineStrips2D, steps, times, list(ell[active]), n_on)

    @staticmethod
    def _plan_rows(recs: list[StepRecord], n: int) -> tuple[NDArray[np.int64], list[FloatArray | None]]:
        """Per step: each vehicle's assigned target (scenario index, −1 none), nominal paths."""
        assigned = np.full((len(recs), n), -1, dtype=np.int64)
        nominal: list[FloatArray | None] = []
        for r, rec_ in enumerate(recs):
            ids = np.asarray(rec_.plan_target_ids)
            a = np.asarray(rec_.plan.assignment)
            if ids.size and a.size:
                assigned[r, : min(n, a.size)] = ids[a[:n]]
            nom = np.asarray(rec_.plan.nominal_paths, dtype=float)
            nominal.append(nom if nom.ndim == 3 and nom.shape[0] == n else None)
        return assigned, nominal

    def _flush_plans(self, recs: list[StepRecord], steps: NDArray[np.int64], times: FloatArray,
                     means: FloatArray, z: FloatArray, zm: FloatArray) -> None:
        """Nominal paths, assignment lines and distances to the assigned target (3D and map)."""
        n, k = self._n, steps.size
        poses = np.stack([r.vehicle_poses for r in recs])  # (K, N, 7)
        truth_pos = np.stack([r.targets for r in recs])[:, :, [world.TP, world.TQ]]
        assigned, nominal = self._plan_rows(recs, n)
        has_nom = np.array([x is not None for x in nominal])
        rows = np.arange(k)
        zi = poses[:, :, 2] + self._lift  # (K, N)
        nominal3 = self._nominal3(nominal, zi, z)
        for i in range(n):
            self._strips(f"world/plan/{i}/nominal", rr.LineStrips3D, steps, times, nominal3[i],
                         has_nom.astype(np.int64))
            got = assigned[:, i] >= 0
            tgt = np.where(got, assigned[:, i], 0)
            links = np.stack([np.column_stack([poses[:, i, 0], poses[:, i, 1], zi[:, i]]),
                              np.column_stack([means[rows, tgt], zm[rows, tgt]])], axis=1)  # (K, 2, 3)
            self._strips(f"world/plan/{i}/assignment", rr.LineStrips3D, steps, times, list(links[got]),
                         got.astype(np.int64))
            dist = np.hypot(*(truth_pos[rows, tgt] - poses[:, i, :2]).T)
            self._send(f"metrics/distance/{i}", steps[got], times[got],
                       rr.Scalars.columns(scalars=dist[got]))
        self._strips("map/plan", rr.LineStrips2D, steps, times,
                     [nom[i] for nom in nominal if nom is not None for i in range(n)],
                     np.where(has_nom, n, 0).astype(np.int64))
        r_on, i_on = np.nonzero(assigned >= 0)  # row by row, vehicles in order
        links2d = np.stack([poses[r_on, i_on, :2], means[r_on, assigned[r_on, i_on]]], axis=1)  # (L, 2, 2)
        self._strips("map/assignment", rr.LineStrips2D, steps, times, list(links2d),
                     (assigned >= 0).sum(axis=1).astype(np.int64))

    def _nominal3(self, nominal: list[FloatArray | None], zi: FloatArray, z: FloatArray) -> list[list[FloatArray]]:
        """Per vehicle, its nominal path (H, 3) at every row that has one (heights: :meth:`_plan_z`
        of the row's vehicle height ``zi`` (K, N) and level ``z`` (K,)), all rows at once when the
        paths have one shape."""
        present = [(r, nom) for r, nom in enumerate(nominal) if nom is not None]
        if len({nom.shape for _, nom in present}) != 1:
            return [[np.column_stack([nom[i], self._plan_z(nom[i], zi[r, i], z[r])]) for r, nom in present]
                    for i in range(self._n)]
        rows = np.array([r for r, _ in present])
        noms = np.stack([nom for _, nom in present])  # (R, N, H, 2)
        terrain = self._scenario.terrain
        if terrain.grid is None:
            zs = np.broadcast_to(zi[rows][:, :, None], noms.shape[:3])
        else:
            zs = tv.surface_z(terrain, noms[..., 0], noms[..., 1], z[rows][:, None, None]) + self._half[2]
        paths = np.concatenate([noms, zs[..., None]], axis=-1)  # (R, N, H, 3)
        return [list(paths[:, i]) for i in range(self._n)]

    def _plan_z(self, path: FloatArray, z_vehicle: float, d: float) -> FloatArray:
        """Heights of a nominal path (K, 2): the vehicle's on the V; on a grid half a vehicle
        above the water surface or the ground under each point (over a bluff, not through it)."""
        if self._scenario.terrain.grid is None:
            return np.full(path.shape[0], z_vehicle)
        return tv.surface_z(self._scenario.terrain, path[:, 0], path[:, 1], d) + self._half[2]

    def _flush_scalars(self, recs: list[StepRecord], steps: NDArray[np.int64], times: FloatArray) -> None:
        """Planner time, objective and the d_ref estimate with its ±2σ band."""
        scalars = {
            "metrics/planner_ms": [r.planner_ms for r in recs],
            "metrics/objective": [float(r.plan.objective) for r in recs],
            "metrics/depth_ref/estimate": [r.depth_ref_est_m for r in recs],
        }
        sd2 = 2.0 * np.sqrt(np.maximum([r.depth_ref_var_m2 for r in recs], 0.0))
        est = np.asarray(scalars["metrics/depth_ref/estimate"], dtype=float)
        for entity, values in [*scalars.items(), ("metrics/depth_ref/estimate/upper", est + sd2),
                               ("metrics/depth_ref/estimate/lower", est - sd2)]:
            self._send(entity, steps, times, rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))

    # -- static ----------------------------------------------------------------------------
    def _start_bridge(self, truth: Truth) -> None:
        from aavsim.output.mjrerun import MujocoRerunBridge

        scene = truth.scene
        if scene is None:
            return
        model, data = scene.model, scene.data
        # The terrain heightfield and the water plane are drawn by world/terrain and
        # world/river/surface (the same surfaces); logging the 10⁵-cell heightfield again would
        # cost more than the rest of the recording.
        arena = scene.arena
        exclude: list[int] = []
        if arena is not None:
            exclude.append(int(arena.terrain_geom))
            water_body = [b for b in range(model.nbody) if int(model.body_mocapid[b]) == arena.water_mocap]
            exclude += [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in water_body]
        # A victim's whole subtree from its root body (its attachment frame ``victim_<j>/`` carries the free
        # joint) is cleared once the victim is out of the problem.
        self._victim_bodies = ([int(model.body_rootid[v.body_id]) for v in arena.victims]
                               if arena is not None else [])
        self._bridge = MujocoRerunBridge(self._rec(), model, exclude_geoms=exclude,
                                         clearable_bodies=self._victim_bodies)
        self._bridge.log_static(data)
        self._bridge.buffer_bodies(data, 0, 0.0)

    def _static(self, entity: str, archetype: Any, **fields: Any) -> None:
        self._rec().log(entity, archetype.from_fields(**fields), static=True)

    def _log_static(self, start: EpisodeStart) -> None:
        rec, s = self._rec(), start.scenario
        rec.log("scenario", rr.TextDocument(describe(start), media_type=rr.MediaType.MARKDOWN),
                static=True)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        verts, tris, cols = terrain_mesh(s)
        rec.log("world/terrain", rr.Mesh3D(vertex_positions=verts, triangle_indices=tris,
                                           vertex_colors=cols), static=True)
        if s.terrain.grid is None:
            self._log_static_banks(s)
        else:
            self._log_static_grid_river(s.terrain.grid, s.river.depth_ref_m)
        self._log_static_styles()

    def _log_static_banks(self, s: Scenario) -> None:
        """The V: its two banks at d_ref(0) and the water plane's (fixed) triangles."""
        rec = self._rec()
        d0 = s.river.depth_ref_m
        west, east = river_banks(s, d0)
        q0, q1 = s.terrain.q_range_m
        banks = [[[west, q0, d0], [west, q1, d0]], [[east, q0, d0], [east, q1, d0]]]
        rec.log("world/river/extent", rr.LineStrips3D(banks, colors=[_WATER[:3]], radii=0.3), static=True)
        rec.log("map/river/extent", rr.LineStrips2D([[b[0][:2], b[1][:2]] for b in banks],
                                                    colors=[_WATER[:3]]), static=True)
        self._static("world/river/surface", rr.Mesh3D, triangle_indices=[[0, 1, 2], [0, 2, 3]],
                     albedo_factor=_WATER)
        self._static("map/river", rr.Boxes2D, colors=[_WATER], draw_order=0.0)

    def _log_static_grid_river(self, grid: TerrainGrid, d0: float) -> None:
        """A grid: the wet area's edge at d_ref(0) (on the ground), the centreline at its level,
        and the water's colour (its mesh is on the timelines, :meth:`_flush_grid_river`)."""
        rec = self._rec()
        edge = tv.wet_outline(grid, d0)
        edge3 = [np.column_stack([e, grid.elevation(e[:, 0], e[:, 1]) + 0.1]) for e in edge]
        rec.log("world/river/extent", rr.LineStrips3D(edge3, colors=[_WATER[:3]], radii=0.3), static=True)
        rec.log("map/river/extent", rr.LineStrips2D(edge, colors=[_EXTENT], radii=0.25, draw_order=0.4), static=True)
        line = tv.centreline_z(grid, d0, lift_m=0.1)
        rec.log("world/river/centreline", rr.LineStrips3D([line], colors=[[20, 40, 140]], radii=0.2), static=True)
        rec.log("map/river/centreline", rr.LineStrips2D([line[:, :2]], colors=[[20, 40, 140]], radii=0.3,
                                                        draw_order=1.0), static=True)
        self._static("world/river/surface", rr.Mesh3D, albedo_factor=_WATER)
        self._static("map/river", rr.LineStrips2D, colors=[_WATER[:3]], radii=[0.6], draw_order=0.5)

    def _log_static_styles(self) -> None:
        """Colours, sizes and labels of the per-step entities (vehicles, victims, plans, map)."""
        rec = self._rec()
        cols_n = np.array([_colour(i) for i in range(self._n)])
        # Short labels on vehicles and victims only (tracks, ellipses, banks and no-fix markers go
        # without), so that they do not pile up where the action is.
        labels_n = [f"AAV {i}" for i in range(self._n)]
        for i in range(self._n):
            col = [cols_n[i]]
            self._static(f"world/aav/{i}", rr.Boxes3D, half_sizes=[self._half], colors=col,
                         fill_mode=rr.components.FillMode.Solid, labels=[labels_n[i]])
            self._static(f"world/aav/{i}/path", rr.LineStrips3D, colors=col, radii=[0.25])
            self._static(f"world/plan/{i}/nominal", rr.LineStrips3D, colors=col, radii=[0.12])
            self._static(f"world/plan/{i}/assignment", rr.LineStrips3D, colors=col, radii=[0.08])
            rec.log(f"metrics/distance/{i}", rr.SeriesLines(colors=col, names=[labels_n[i]]), static=True)
        for j in range(self._m):
            base = f"world/target/{j}"
            self._static(f"{base}/truth", rr.Points3D, radii=[1.5], labels=[f"V{j}"])
            self._static(f"{base}/track", rr.Points3D, radii=[0.5], colors=[_TRACK])
            self._static(f"{base}/track/ellipse", rr.LineStrips3D, radii=[0.15], colors=[_TRACK])
            self._static(f"{base}/track/no_fix", rr.Points3D, radii=[1.2], colors=[[160, 160, 160]])
            self._static(f"{base}/hidden", rr.Points3D, radii=[1.2], colors=[_HIDDEN],
                         labels=["hidden by terrain"])
            self._static(f"{base}/sunk", rr.Points3D, radii=[1.2], colors=[_SUNK], labels=["under water"])
        self._static("map/hidden", rr.Points2D, radii=[3.0], colors=[_HIDDEN], draw_order=38.0)
        self._static("map/sunk", rr.Points2D, radii=[3.0], colors=[_SUNK], draw_order=37.0)
        self._static("map/aav", rr.LineStrips2D, colors=cols_n, radii=[0.4], labels=labels_n,
                     draw_order=30.0)
        self._static("map/aav_path", rr.LineStrips2D, colors=cols_n, radii=[0.2], draw_order=20.0)
        self._static("map/target", rr.Points2D, radii=[1.5], draw_order=40.0)
        self._static(FOCUS_ENTITY, rr.Points3D, radii=[0.05], colors=[[255, 255, 255, 0]])
        self._static("map/track", rr.Points2D, radii=[0.6], colors=[_TRACK], draw_order=45.0)
        self._static("map/ellipse", rr.LineStrips2D, radii=[0.2], colors=[_TRACK], draw_order=44.0)
        self._static("map/plan", rr.LineStrips2D, colors=cols_n, radii=[0.3], draw_order=25.0)
        self._static("map/assignment", rr.LineStrips2D, radii=[0.1], colors=[[200, 200, 200]],
                     draw_order=24.0)

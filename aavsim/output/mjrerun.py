"""A generic MuJoCo-model-to-Rerun bridge: every geom logged once as static, bodies per step.

Entity layout under a root path (``world/physics`` by default)::

    <root>/<body>               Transform3D: the body's world pose (xpos, xquat), per step
    <root>/<body>/<geom>        static Transform3D (geom_pos, geom_quat in the body frame)
                                + the shape (Boxes3D, Ellipsoids3D, Capsules3D, Cylinders3D,
                                Mesh3D for meshes, heightfields and planes)

Bodies are flattened (all direct children of the root) and carry *world* poses, so nesting in
the kinematic tree never compounds transforms. Prefixed names such as ``aav_0/chassis`` are
escaped into one entity-path part. Bodies welded to the world (``body_weldid == 0``) get their
pose once, as static; the others (mocap bodies included) on every :meth:`MujocoRerunBridge.log_bodies`
call (or buffered with :meth:`~MujocoRerunBridge.buffer_bodies` and sent by :meth:`~MujocoRerunBridge.flush`).

Bodies that may leave the scene (``clearable_bodies``, e.g. victims parked far away once rescued)
get their geoms on the timelines at the first time point instead of as static, so that
:meth:`~MujocoRerunBridge.hide` can clear them (``rr.Clear``, recursive): a clear does not affect
static data. A hidden body's pose is never logged again, so no view frames the parking place.

Shapes follow MuJoCo's ``geom_size`` conventions (metres): box half-sizes; sphere radius;
capsule/cylinder radius and half-length along the geom's z axis (Rerun's capsule runs from
0 to ``length`` along +z, so it is shifted by −half-length); ellipsoid semi-axes; plane half
extents (0 = infinite, drawn as ``plane_extent_m``); heightfield ``(rx, ry, elev_z, base_z)``
with ``z = data · elev_z`` over ``[−rx, rx] × [−ry, ry]``, every ``s``-th sample when it has more than
``hfield_max_vertices`` (:func:`aavsim.output.terrainview.stride_for`). Colours: ``geom_rgba`` unless the
geom has a material and keeps MuJoCo's default rgba, then the material's rgba.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
import rerun as rr
from numpy.typing import NDArray

from aavsim.output.terrainview import MESH_MAX_VERTICES, decimated, grid_mesh

FloatArray = NDArray[np.float64]

_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], dtype=np.float32)


def _xyzw(wxyz: FloatArray) -> rr.Quaternion:
    """MuJoCo quaternion (w, x, y, z) → Rerun's quaternion (stored x, y, z, w)."""
    w, x, y, z = (float(c) for c in wxyz)
    return rr.Quaternion(xyzw=[x, y, z, w])


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, idx: int, prefix: str) -> str:
    raw = mujoco.mj_id2name(model, obj, idx) or f"{prefix}_{idx}"
    return str(rr.escape_entity_path_part(raw.replace("/", ".")))


class MujocoRerunBridge:
    """Log a MuJoCo model's geoms to a Rerun recording once, and its body poses per step.

    Args:
        rec: the recording stream to log into (never the global one).
        model: the compiled model.
        root: entity path under which bodies are logged.
        groups: geom groups to log (MuJoCo's viewer shows 0–2 by default; menagerie models put
            collision geoms in group 3).
        plane_extent_m: half extent used for infinite planes (size 0).
        exclude_geoms: geom ids not to log (e.g. surfaces the caller draws itself).
        clearable_bodies: body ids whose geoms are logged on the timelines (see :meth:`hide`).
        hfield_max_vertices: a larger heightfield is drawn from every ``s``-th sample (the last row
            and column kept) to stay under it.
    """

    def __init__(self, rec: rr.RecordingStream, model: mujoco.MjModel, *, root: str = "world/physics",
                 groups: Sequence[int] = (0, 1, 2), plane_extent_m: float = 50.0,
                 exclude_geoms: Sequence[int] = (), clearable_bodies: Sequence[int] = (),
                 hfield_max_vertices: int = MESH_MAX_VERTICES) -> None:
        self.rec = rec
        self.model = model
        self.root = root.rstrip("/")
        self.groups = tuple(groups)
        self.plane_extent_m = plane_extent_m
        self.hfield_max_vertices = hfield_max_vertices
        self.exclude_geoms = {int(g) for g in exclude_geoms}
        m = model
        self.body_paths = [f"{self.root}/{_name(m, mujoco.mjtObj.mjOBJ_BODY, b, 'body')}"
                           for b in range(m.nbody)]
        # Mocap bodies are welded to the world yet move (set by the simulation).
        moving = (np.asarray(m.body_weldid) != 0) | (np.asarray(m.body_mocapid) >= 0)
        self.moving_bodies = np.flatnonzero(moving)
        self.static_bodies = np.flatnonzero(~moving)
        self.geom_paths: list[str] = []
        self.clearable = self._with_descendants(clearable_bodies)
        self.hidden: set[int] = set()
        self._geoms_of: dict[int, list[str]] = {}
        self._buffer: list[tuple[int, float, FloatArray, FloatArray, NDArray[np.bool_]]] = []
        # Which moving bodies are shown (not hidden); replaced, never changed in place, by hide(),
        # so that every buffered row can keep a reference to it.
        self._shown = np.ones(self.moving_bodies.size, dtype=bool)
        self._views: tuple[mujoco.MjData, FloatArray, FloatArray] | None = None

    def _with_descendants(self, bodies: Sequence[int]) -> set[int]:
        """``bodies`` and every body below them in the kinematic tree."""
        parent = np.asarray(self.model.body_parentid)
        out = {int(b) for b in bodies}
        for b in range(1, self.model.nbody):  # parents come before children in MuJoCo's order
            if int(parent[b]) in out:
                out.add(b)
        return out

    def _rgba(self, g: int) -> NDArray[np.uint8]:
        m = self.model
        rgba = np.asarray(m.geom_rgba[g], dtype=np.float32)
        mat = int(m.geom_matid[g])
        if mat >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
            rgba = np.asarray(m.mat_rgba[mat], dtype=np.float32)
        return np.clip(np.round(rgba * 255.0), 0, 255).astype(np.uint8)

    def _shape(self, g: int) -> rr.AsComponents | None:
        m = self.model
        kind = int(m.geom_type[g])
        size = np.asarray(m.geom_size[g], dtype=float)
        rgba = self._rgba(g)
        fill = rr.components.FillMode.Solid
        t = mujoco.mjtGeom
        if kind == t.mjGEOM_BOX:
            return rr.Boxes3D(half_sizes=[size], colors=[rgba], fill_mode=fill)
        if kind == t.mjGEOM_SPHERE:
            return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[rgba], fill_mode=fill)
        if kind == t.mjGEOM_ELLIPSOID:
            return rr.Ellipsoids3D(half_sizes=[size], colors=[rgba], fill_mode=fill)
        if kind == t.mjGEOM_CAPSULE:
            return rr.Capsules3D(lengths=[2.0 * size[1]], radii=[size[0]],
                                 translations=[[0.0, 0.0, -size[1]]], colors=[rgba])
        if kind == t.mjGEOM_CYLINDER:
            return rr.Cylinders3D(lengths=[2.0 * size[1]], radii=[size[0]], colors=[rgba],
                                  fill_mode=fill)
        if kind == t.mjGEOM_PLANE:
            hx = size[0] if size[0] > 0 else self.plane_extent_m
            hy = size[1] if size[1] > 0 else self.plane_extent_m
            verts = np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])
            return rr.Mesh3D(vertex_positions=verts, triangle_indices=[[0, 1, 2], [0, 2, 3]],
                             albedo_factor=rgba)
        if kind == t.mjGEOM_HFIELD:
            verts, tris = self._hfield_mesh(int(m.geom_dataid[g]))
            return rr.Mesh3D(vertex_positions=verts, triangle_indices=tris, albedo_factor=rgba)
        if kind == t.mjGEOM_MESH:
            k = int(m.geom_dataid[g])
            va, vn = int(m.mesh_vertadr[k]), int(m.mesh_vertnum[k])
            fa, fn = int(m.mesh_faceadr[k]), int(m.mesh_facenum[k])
            return rr.Mesh3D(vertex_positions=np.asarray(m.mesh_vert[va:va + vn]),
                             triangle_indices=np.asarray(m.mesh_face[fa:fa + fn], dtype=np.uint32),
                             albedo_factor=rgba)
        return None  # lines, arrows, SDF plugins: nothing sensible to draw

    def _hfield_mesh(self, h: int) -> tuple[FloatArray, NDArray[np.uint32]]:
        """Heightfield ``h`` as a grid mesh in its geom's frame, decimated to ``hfield_max_vertices``."""
        m = self.model
        nrow, ncol = int(m.hfield_nrow[h]), int(m.hfield_ncol[h])
        rx, ry, ez, _ = (float(v) for v in m.hfield_size[h])
        adr = int(m.hfield_adr[h])
        z = np.asarray(m.hfield_data[adr:adr + nrow * ncol], dtype=float).reshape(nrow, ncol) * ez
        rows, cols = decimated((nrow, ncol), self.hfield_max_vertices)
        return grid_mesh(np.linspace(-rx, rx, ncol)[cols], np.linspace(-ry, ry, nrow)[rows], z[np.ix_(rows, cols)])

    def log_static(self, data: mujoco.MjData | None = None) -> list[str]:
        """Log every geom of the selected groups as static, and world-welded bodies' poses.

        Args:
            data: used for the poses of bodies welded to the world (``mj_forward`` must have
                run); the model's reference pose (``body_pos``/``body_quat`` composed) if None.

        Returns:
            The geom entity paths logged (one per drawable geom).
        """
        m = self.model
        if data is None:
            data = mujoco.MjData(m)
            mujoco.mj_kinematics(m, data)
        for b in self.static_bodies:
            self.rec.log(self.body_paths[b], rr.Transform3D(
                translation=np.asarray(data.xpos[b]), quaternion=_xyzw(data.xquat[b])), static=True)
        paths: list[str] = []
        for g in range(m.ngeom):
            if int(m.geom_group[g]) not in self.groups or g in self.exclude_geoms:
                continue
            shape = self._shape(g)
            if shape is None:
                continue
            body = int(m.geom_bodyid[g])
            path = f"{self.body_paths[body]}/{_name(m, mujoco.mjtObj.mjOBJ_GEOM, g, 'geom')}"
            clearable = body in self.clearable
            if clearable:
                self._at(0, 0.0)
            self.rec.log(path, rr.Transform3D(translation=np.asarray(m.geom_pos[g]),
                                              quaternion=_xyzw(m.geom_quat[g])), shape, static=not clearable)
            paths.append(path)
            self._geoms_of.setdefault(body, []).append(path)
        self.rec.reset_time()
        self.geom_paths = paths
        return paths

    def _at(self, step: int, sim_time_s: float) -> None:
        self.rec.set_time("step", sequence=step)
        self.rec.set_time("sim_time", duration=sim_time_s)

    def hide(self, bodies: Sequence[int], step: int, sim_time_s: float) -> None:
        """Clear ``bodies``, the bodies below them and their geoms (a flat ``rr.Clear`` on each
        entity) from (``step``, ``sim_time_s``) on; their poses are not logged after that. Only
        ``clearable_bodies`` (and their subtrees) have geoms on the timelines to clear."""
        if all(int(b) in self.hidden for b in bodies):
            return
        new = sorted(self._with_descendants(bodies) - self.hidden)
        if not new:
            return
        self._at(step, sim_time_s)
        for b in new:
            for path in (self.body_paths[b], *self._geoms_of.get(b, [])):
                self.rec.log(path, rr.Clear(recursive=False))
        self.rec.reset_time()
        self.hidden.update(new)
        self._shown = np.array([int(x) not in self.hidden for x in self.moving_bodies], dtype=bool)

    def log_bodies(self, data: mujoco.MjData) -> None:
        """Log the world pose of every body not welded to the world, at the current time."""
        for b in self.moving_bodies:
            if int(b) in self.hidden:
                continue
            self.rec.log(self.body_paths[b], rr.Transform3D(
                translation=np.asarray(data.xpos[b]), quaternion=_xyzw(data.xquat[b])))

    def buffer_bodies(self, data: mujoco.MjData, step: int, sim_time_s: float) -> None:
        """Keep the moving bodies' poses at (``step``, ``sim_time_s``) for :meth:`flush`."""
        if self._views is None or self._views[0] is not data:
            self._views = (data, data.xpos, data.xquat)  # views into ``data``, kept for its lifetime
        _, xpos, xquat = self._views
        b = self.moving_bodies
        self._buffer.append((step, sim_time_s, xpos[b], xquat[b], self._shown))  # (fancy indexing copies)

    def flush(self) -> None:
        """Send the buffered poses column-wise (one ``send_columns`` per body) on the
        ``step`` and ``sim_time`` timelines."""
        if not self._buffer:
            return
        steps = np.array([r[0] for r in self._buffer], dtype=np.int64)
        times = np.array([r[1] for r in self._buffer], dtype=float)
        xpos = np.stack([r[2] for r in self._buffer], axis=1)  # (B, K, 3)
        xquat = np.stack([r[3] for r in self._buffer], axis=1)[..., [1, 2, 3, 0]]
        shown = np.stack([r[4] for r in self._buffer], axis=1)  # (B, K)
        every = [rr.TimeColumn("step", sequence=steps), rr.TimeColumn("sim_time", duration=times)]
        for k, b in enumerate(self.moving_bodies):
            rows = shown[k]
            if not rows.any():
                continue
            indexes = every if rows.all() else [rr.TimeColumn("step", sequence=steps[rows]),
                                                rr.TimeColumn("sim_time", duration=times[rows])]
            self.rec.send_columns(self.body_paths[b], indexes=indexes, columns=rr.Transform3D.columns(
                translation=xpos[k][rows], quaternion=xquat[k][rows]))
        self._buffer = []

"""The arena of a scenario as a dm_control PyMJCF tree: the same model as :func:`build_arena`'s.

:func:`aavsim.physics.arena.build_arena` composes the arena with MuJoCo's own ``MjSpec``
(``attach_body`` with the name prefixes ``aav_<i>/`` and ``victim_<j>/``). :func:`compose_mjcf`
composes it with PyMJCF (``mjcf.RootElement``, ``attach()``) from the same numbers, for a user
who extends the arena with dm_control's tools or wants its MJCF text
(``compose_mjcf(scenario).to_xml_string()``). Compiled, the two are the same model: every numeric
array of the ``MjModel`` is equal, and every named element has the same name; only the contact
pairs and excludes differ (PyMJCF names them ``//unnamed_contact_<k>``, ``MjSpec`` leaves them
unnamed), ``tests/test_arena_mjcf.py``. ``MjSpec`` is the build path because it is the faster:
PyMJCF's Python element tree took 90 of a build's 120–230 ms for Scenario III (three vehicles,
three victims), ``MjSpec`` 4 ms (``benchmarks/physics.py build``).

As in ``build_arena``, the heightfield samples are not in the tree (they are written into the
compiled model's ``hfield_data``, :func:`heightfield_data`), and the vehicles that start on land
are not yet at their settled height (``build_arena`` settles them in the compiled model).
"""

from __future__ import annotations

import itertools

import numpy as np
from dm_control import mjcf
from numpy.typing import NDArray

from aavsim.config import Scenario
from aavsim.physics import arena as a

__all__ = ["compose_mjcf", "heightfield_data"]


def compose_mjcf(scenario: Scenario, *, victims: bool = True, terrain_collision: str | None = None
                 ) -> mjcf.RootElement:
    """The PyMJCF tree of ``scenario``'s arena (no heightfield samples, starts not settled).

    Args:
        scenario: the scenario.
        victims, terrain_collision: as for :func:`aavsim.physics.arena.build_arena`.

    Returns:
        The root element; ``mujoco.MjModel.from_xml_string(root.to_xml_string())`` compiles it.

    Raises:
        ValueError: ``terrain_collision`` is not one of ``TERRAIN_COLLISIONS``.
        ConfigError: ``terrain_collision="planes"`` on a grid terrain.
    """
    terrain_collision = a.terrain_collision_of(scenario, terrain_collision)
    grid = a.heightfield_grid(scenario)
    root = mjcf.RootElement(model=f"aavsim_{scenario.name}")
    root.compiler.autolimits = True
    root.compiler.angle = "radian"
    _add_visual_settings(root, scenario, grid)
    _add_terrain_and_water(root, scenario, grid, terrain_collision)
    (x, y, z) = a._top_camera_pos_m(scenario)
    root.worldbody.add("camera", name="top", mode="fixed", fovy=45, pos=(x, y, z), xyaxes=(1, 0, 0, 0, 1, 0))
    wheels, fenders = _add_vehicles(root, scenario)
    friction = a._wheel_pair_friction(scenario.physics.tyre_ground_mu)
    for k, g in enumerate(wheels):
        for name in a._wheel_terrain_names(terrain_collision, k):
            root.contact.add("pair", geom1=g, geom2=name, condim=3, friction=friction, solref=a.WHEEL_SOLREF,
                             solreffriction=a.WHEEL_SOLREF_FRICTION, solimp=a.WHEEL_SOLIMP)
    solref = a.fender_solref(scenario.physics.vehicle_mass_kg)
    for i, j in itertools.combinations(range(len(fenders)), 2):
        root.contact.add("exclude", body1=fenders[i].parent, body2=fenders[j].parent)
        root.contact.add("pair", geom1=fenders[i], geom2=fenders[j], condim=3, friction=a.FENDER_PAIR_FRICTION,
                         margin=2.0 * a.FENDER_DIAMETER_M, solref=solref, solimp=a.FENDER_SOLIMP)
    if victims:
        _add_victims(root, scenario)
    # After the attachments: PyMJCF merges each child's <option> into the root.
    root.option.timestep = scenario.physics.timestep_s
    root.option.integrator = "implicitfast"
    root.option.cone = a.ARENA_CONE
    return root


def heightfield_data(scenario: Scenario) -> NDArray[np.float64]:
    """The terrain samples for ``model.hfield_data`` (row-major from the south edge, [0, 1]),
    followed on a grid terrain by the visual water surface's (:func:`aavsim.physics.arena.water_heightfield`)."""
    terrain = a.heightfield_grid(scenario).normalized.ravel()
    water = a.water_heightfield(scenario)
    return terrain if water is None else np.concatenate([terrain, water.normalized.ravel()])


def _add_visual_settings(root: mjcf.RootElement, scenario: Scenario, grid: a.HeightfieldGrid) -> None:
    extent = a._view_extent_m(scenario)
    root.statistic.center = grid.center_m
    root.statistic.extent = extent
    for key, value in a.HEADLIGHT.items():
        setattr(root.visual.headlight, key, value)
    root.visual.map.znear = 0.1 / extent
    root.visual.map.zfar = 4.0
    root.visual.quality.shadowsize = a.SHADOW_SIZE
    root.visual.__getattr__("global").offwidth = a.OFFSCREEN_SIZE[0]
    root.visual.__getattr__("global").offheight = a.OFFSCREEN_SIZE[1]
    root.visual.rgba.haze = a.HAZE_RGBA
    root.asset.add("texture", name="sky", type="skybox", builtin="gradient", **a.SKY_TEXTURE)
    root.asset.add("texture", name="terrain", type="2d", builtin="checker", **a.TERRAIN_TEXTURE)
    root.asset.add("material", name="terrain", texture="terrain", texrepeat=(1, 1), texuniform=True,
                   reflectance=0.0)
    root.asset.add("material", name="water", rgba=a.WATER_RGBA, reflectance=0.2)
    for name, light in a.LIGHTS.items():
        root.worldbody.add("light", name=name, directional=True, **light)


def _add_terrain_and_water(root: mjcf.RootElement, scenario: Scenario, grid: a.HeightfieldGrid,
                           terrain_collision: str) -> None:
    root.asset.add("hfield", name="terrain", nrow=grid.z_m.shape[0], ncol=grid.z_m.shape[1], size=grid.size)
    wb = root.worldbody
    planes = terrain_collision == "planes"
    friction = (scenario.physics.tyre_ground_mu, *a.TERRAIN_FRICTION_TORSION_ROLL)
    wb.add("geom", name="terrain", type="hfield", hfield="terrain", pos=grid.center_m, material="terrain",
           group=0, contype=0, conaffinity=0 if planes else 1, condim=3, friction=friction)
    if planes:
        for name, normal in a._terrain_planes(scenario):
            wb.add("geom", name=name, type="plane", size=(0.0, 0.0, 1.0), pos=(0.0, 0.0, 0.0), zaxis=normal,
                   group=3, contype=0, conaffinity=1, condim=3, friction=friction, rgba=(0.0, 0.0, 0.0, 0.0))
    elif terrain_collision == "wheel_planes":
        for name in a._wheel_plane_names(scenario):
            wb.add("body", name=name, mocap=True).add(
                "geom", name=name, type="plane", size=(0.0, 0.0, 1.0), group=3, contype=0, conaffinity=0, condim=3,
                friction=friction, rgba=(0.0, 0.0, 0.0, 0.0))
    water = wb.add("body", name="water", mocap=True,
                   pos=(grid.center_m[0], grid.center_m[1], scenario.river.depth_ref_m))
    surface = a.water_heightfield(scenario)
    if surface is None:
        water.add("geom", name="water_surface", type="plane", size=(grid.size[0], grid.size[1], 5.0),
                  material="water", group=1, contype=0, conaffinity=0)
        return
    root.asset.add("hfield", name="water", nrow=surface.z_m.shape[0], ncol=surface.z_m.shape[1], size=surface.size)
    water.add("geom", name="water_surface", type="hfield", hfield="water", pos=a._water_offset(grid, surface),
              material="water", group=1, contype=0, conaffinity=0)


def _add_vehicles(root: mjcf.RootElement, scenario: Scenario) -> tuple[list[mjcf.Element], list[mjcf.Element]]:
    aav = a._aav_info()
    factor = scenario.physics.vehicle_mass_kg / aav.total_mass_kg
    delta = a._steer_limit_rad(scenario)
    wheels, fenders = [], []
    for i, v in enumerate(scenario.vehicles):
        child = mjcf.from_xml_string(aav.text)
        child.model = f"aav_{i}"
        if factor != 1.0:
            _scale_masses(child, factor)
        for name, o in zip(a._WHEEL_HOLDERS, a._wheel_offsets(scenario), strict=True):
            child.find("body", name).pos = o
        child.find("site", "sensor").pos = a.sensor_site_pos_m(scenario)
        for name, (pos, size) in a._mast_visuals(scenario).items():
            geom = child.find("geom", name)
            geom.pos, geom.size = pos, size[:1] if geom.type == "sphere" else size[:2]
        steer = child.find("default", "steer")
        steer.joint.range = (-delta, delta)
        steer.position.ctrlrange = (-delta, delta)
        for w in a._WHEELS:
            geom = child.find("geom", f"{w}_wheel")
            geom.contype, geom.conaffinity = 0, 0
            wheels.append(geom)
        fender = child.find("geom", "fender")
        fender.contype, fender.conaffinity = 0, 0
        fenders.append(fender)
        _attach_free(root, child, "chassis", *a._start_pose(scenario, v.p_m, v.q_m, v.heading_rad))
    return wheels, fenders


def _add_victims(root: mjcf.RootElement, scenario: Scenario) -> None:
    vic = a._victim_info()
    factor = scenario.physics.victim_mass_kg / vic.total_mass_kg
    for j, t in enumerate(scenario.targets):
        child = mjcf.from_xml_string(vic.text)
        child.model = f"victim_{j}"
        if factor != 1.0:
            _scale_masses(child, factor)
        _attach_free(root, child, "victim", *a._victim_pose(scenario, t.p_m, t.q_m))


def _scale_masses(model: mjcf.RootElement, factor: float) -> None:
    for body in model.find_all("body"):
        inertial = body.inertial
        if inertial is None:
            continue
        inertial.mass = float(inertial.mass) * factor
        if inertial.diaginertia is not None:
            inertial.diaginertia = np.asarray(inertial.diaginertia, dtype=float) * factor
        if inertial.fullinertia is not None:
            inertial.fullinertia = np.asarray(inertial.fullinertia, dtype=float) * factor


def _attach_free(root: mjcf.RootElement, child: mjcf.RootElement, body_name: str,
                 pos: NDArray[np.float64], quat: NDArray[np.float64]) -> None:
    """Attach ``child`` with a free joint on its attachment frame (``<prefix>/``) at ``pos``/``quat``."""
    body = child.find("body", body_name)
    if body.freejoint is not None:
        body.freejoint.remove()
    body.pos = None
    body.quat = None
    frame = root.worldbody.attach(child)
    frame.pos = pos
    frame.quat = quat
    frame.add("freejoint")

"""The shipped MJCF models (menagerie style): they compile, step under random controls without a
MuJoCo warning, follow the naming and default-class conventions, and carry the documented
numbers (mass, draft, actuator directions)."""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from aavsim.config import PhysicsConfig, load_scenario
from aavsim.physics.arena import MODELS_DIR, build_arena

MODEL_XMLS = sorted(MODELS_DIR.glob("*/*.xml"))
SCENE_XMLS = sorted(MODELS_DIR.glob("*/scene*.xml"))
MODEL_DIRS = sorted(p for p in MODELS_DIR.iterdir() if p.is_dir() and any(p.glob("*.xml")))
SNAKE = re.compile(r"^[a-z][a-z0-9_]*$")
SIM_SECONDS = 2.0


def _ids(paths: list[Path]) -> list[str]:
    return [f"{p.parent.name}/{p.name}" for p in paths]


def _step_random(model: mujoco.MjModel, data: mujoco.MjData, seconds: float, seed: int = 0) -> None:
    """Step under a fresh uniform control inside every actuator's ctrlrange at each step."""
    rng = np.random.default_rng(seed)
    lo, hi = model.actuator_ctrlrange.T
    limited = model.actuator_ctrllimited.astype(bool)
    lo, hi = np.where(limited, lo, -1.0), np.where(limited, hi, 1.0)
    for _ in range(round(seconds / model.opt.timestep)):  # a count: a warning's reset rewinds time
        data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)


def _warnings(data: mujoco.MjData) -> str:
    return ", ".join(f"{mujoco.mjtWarning(i).name}: {int(w.number)}"
                     for i, w in enumerate(data.warning) if w.number)


def test_the_models_folder_has_the_vehicle_and_the_victim() -> None:
    assert {p.name for p in MODEL_DIRS} >= {"aav", "victim"}
    assert len(MODEL_XMLS) >= 4


@pytest.mark.parametrize("model_dir", MODEL_DIRS, ids=[p.name for p in MODEL_DIRS])
def test_every_model_folder_has_a_readme_and_a_scene(model_dir: Path) -> None:
    assert (model_dir / "README.md").is_file()
    assert (model_dir / "scene.xml").is_file()
    assert (model_dir / f"{model_dir.name}.xml").is_file()


@pytest.mark.parametrize("model_dir", MODEL_DIRS, ids=[p.name for p in MODEL_DIRS])
def test_every_model_folder_has_a_license_a_changelog_and_a_preview(model_dir: Path) -> None:
    assert (model_dir / "LICENSE").is_file() and (model_dir / "LICENSE").stat().st_size > 0
    assert (model_dir / "CHANGELOG.md").read_text(encoding="utf-8").startswith("# Changelog")
    png = model_dir / f"{model_dir.name}.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("model_dir", MODEL_DIRS, ids=[p.name for p in MODEL_DIRS])
def test_the_model_file_leaves_the_timestep_to_the_scene(model_dir: Path) -> None:
    assert "timestep" not in (model_dir / f"{model_dir.name}.xml").read_text(encoding="utf-8")
    assert "timestep" in (model_dir / "scene.xml").read_text(encoding="utf-8")


@pytest.mark.parametrize("xml", MODEL_XMLS, ids=_ids(MODEL_XMLS))
def test_model_compiles_and_steps_under_random_controls_without_warnings(xml: Path) -> None:
    model = mujoco.MjModel.from_xml_path(str(xml))
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    _step_random(model, data, SIM_SECONDS)
    assert not _warnings(data), _warnings(data)
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("name", ["I", "II", "III"])
def test_built_scenario_steps_under_random_controls_without_warnings(name: str) -> None:
    arena = build_arena(load_scenario(name))
    data = arena.initial_data()
    _step_random(arena.model, data, SIM_SECONDS)
    assert not _warnings(data), _warnings(data)
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("xml", SCENE_XMLS, ids=_ids(SCENE_XMLS))
def test_scene_has_a_home_keyframe_at_rest(xml: Path) -> None:
    model = mujoco.MjModel.from_xml_path(str(xml))
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    assert key >= 0
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, key)
    q0 = data.qpos[:3].copy()
    while data.time < 0.5:
        mujoco.mj_step(model, data)
    # Starting from home the model sits on the floor: it moves less than 5 mm.
    assert np.linalg.norm(data.qpos[:3] - q0) < 5e-3


_OBJECTS = (mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_GEOM,
            mujoco.mjtObj.mjOBJ_SITE, mujoco.mjtObj.mjOBJ_CAMERA, mujoco.mjtObj.mjOBJ_ACTUATOR,
            mujoco.mjtObj.mjOBJ_MATERIAL, mujoco.mjtObj.mjOBJ_LIGHT, mujoco.mjtObj.mjOBJ_KEY,
            mujoco.mjtObj.mjOBJ_HFIELD)
_COUNTS = {"mjOBJ_BODY": "nbody", "mjOBJ_JOINT": "njnt", "mjOBJ_GEOM": "ngeom",
           "mjOBJ_SITE": "nsite", "mjOBJ_CAMERA": "ncam", "mjOBJ_ACTUATOR": "nu",
           "mjOBJ_MATERIAL": "nmat", "mjOBJ_LIGHT": "nlight", "mjOBJ_KEY": "nkey",
           "mjOBJ_HFIELD": "nhfield"}


def _names(model: mujoco.MjModel) -> list[str]:
    out = []
    for obj in _OBJECTS:
        for i in range(getattr(model, _COUNTS[obj.name])):
            name = mujoco.mj_id2name(model, obj, i)
            if name:
                out.append(name)
    return out


@pytest.mark.parametrize("xml", MODEL_XMLS, ids=_ids(MODEL_XMLS))
def test_model_names_are_snake_case(xml: Path) -> None:
    bad = [n for n in _names(mujoco.MjModel.from_xml_path(str(xml))) if not SNAKE.match(n)]
    assert not bad


def test_arena_names_are_snake_case_under_their_prefix() -> None:
    model = build_arena(load_scenario("III")).model
    # "aav_0/chassis"; each attachment frame is named "<prefix>/" (empty last part).
    bad = [n for n in _names(model)
           if not all(SNAKE.match(part) for part in n.removesuffix("/").split("/"))]
    assert not bad


@pytest.mark.parametrize("xml", MODEL_XMLS, ids=_ids(MODEL_XMLS))
def test_visual_geoms_never_collide_and_collision_geoms_are_hidden(xml: Path) -> None:
    model = mujoco.MjModel.from_xml_path(str(xml))
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name == "floor":
            continue
        collides = bool(model.geom_contype[g] or model.geom_conaffinity[g])
        if model.geom_group[g] == 2:
            assert not collides, name
        else:
            assert model.geom_group[g] == 3 and collides, name


@pytest.mark.parametrize("xml", MODEL_XMLS, ids=_ids(MODEL_XMLS))
def test_model_uses_autolimits_and_radians(xml: Path) -> None:
    text = xml.read_text(encoding="utf-8")
    if "<include" in text:
        return
    assert re.search(r'<compiler[^>]*autolimits="true"', text)
    assert re.search(r'<compiler[^>]*angle="radian"', text)


def _aav() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "aav" / "scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    return model, data


def test_aav_mass_is_the_config_default_and_floats_at_the_documented_draft() -> None:
    model, _ = _aav()
    mass = model.body_subtreemass[model.body("chassis").id]
    assert mass == pytest.approx(PhysicsConfig().vehicle_mass_kg, abs=1e-6)
    hx, hy, hz = model.geom("hull").size
    assert (2 * hx, 2 * hy, 2 * hz) == pytest.approx((3.6, 1.8, 1.0))
    draft = mass / (PhysicsConfig().water_density_kgpm3 * 4 * hx * hy)
    assert draft == pytest.approx(0.2315, abs=1e-3)  # README: 1500 / (1000 · 3.6 · 1.8)


def test_aav_centre_of_mass_is_over_the_hull_centre_and_low() -> None:
    model, data = _aav()
    chassis = model.body("chassis").id
    com = data.subtree_com[chassis] - data.xpos[chassis]
    assert abs(com[0]) < 0.005 and abs(com[1]) < 1e-9  # floats level (README: trim < 0.1°)
    assert com[2] == pytest.approx(-0.2253, abs=1e-3)  # 0.275 m above the keel


def test_aav_geometry_matches_design_wheelbase_and_track() -> None:
    model, data = _aav()
    c = {w: data.xpos[model.body(f"{w}_wheel").id] for w in
         ("front_left", "front_right", "rear_left", "rear_right")}
    assert c["front_left"][0] - c["rear_left"][0] == pytest.approx(3.0)
    assert c["front_left"][1] - c["front_right"][1] == pytest.approx(1.8)
    assert model.geom("front_left_wheel").size[0] == pytest.approx(0.4)
    # Ground clearance: the hull bottom is 0.3 m above the wheels' lowest point.
    hull_bottom = data.geom_xpos[model.geom("hull").id][2] - model.geom("hull").size[2]
    assert hull_bottom - (c["front_left"][2] - 0.4) == pytest.approx(0.3)


def test_aav_actuators_are_the_six_documented_ones_all_range_limited() -> None:
    model, _ = _aav()
    names = {model.actuator(i).name for i in range(model.nu)}
    sides = ("front_left", "front_right")
    assert names == {f"{s}_{k}" for s in sides for k in ("steer", "drive", "jet")}
    assert model.actuator_ctrllimited.all()
    assert tuple(model.actuator("front_left_drive").ctrlrange) == pytest.approx((-800.0, 800.0))
    assert tuple(model.actuator("front_left_jet").ctrlrange) == pytest.approx((-600.0, 1500.0))


def test_aav_steering_range_is_the_land_steering_limit() -> None:
    model, _ = _aav()
    for side in ("front_left", "front_right"):
        a = model.actuator(f"{side}_steer")
        assert tuple(a.ctrlrange) == pytest.approx((-0.6, 0.6))
        assert tuple(model.joint(f"{side}_steer").range) == pytest.approx((-0.6, 0.6))


def test_aav_positive_steer_turns_the_wheel_left_and_the_jet_with_it() -> None:
    model, data = _aav()
    model.opt.gravity[:] = 0.0
    left, right = model.actuator("front_left_steer").id, model.actuator("front_right_steer").id
    data.ctrl[left] = data.ctrl[right] = 0.3
    while data.time < 1.0:
        mujoco.mj_step(model, data)
    assert data.joint("front_left_steer").qpos[0] == pytest.approx(0.3, abs=5e-3)
    # The jet force (N) acts along the steered knuckle's forward axis: (cos 0.3, sin 0.3, 0).
    data.ctrl[model.actuator("front_left_jet").id] = 1000.0
    mujoco.mj_forward(model, data)
    force = data.qfrc_actuator[:3]  # free-joint linear dofs: world-frame force (N)
    assert force == pytest.approx(1000.0 * np.array([np.cos(0.3), np.sin(0.3), 0.0]), abs=10.0)


def test_aav_positive_drive_torque_moves_it_forward() -> None:
    model, data = _aav()
    for side in ("front_left", "front_right"):
        data.ctrl[model.actuator(f"{side}_drive").id] = 300.0  # N·m: 1500 N, ≈ 1 m/s²
    while data.time < 1.0:
        mujoco.mj_step(model, data)
    vx = data.qvel[0]
    assert 0.7 < vx < 1.0  # 1500 N / (1500 kg + wheel inertia), minus rolling losses


def test_victim_is_person_sized_and_mostly_submerged() -> None:
    model = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "victim" / "victim.xml"))
    mass = model.body_subtreemass[model.body("victim").id]
    assert mass == pytest.approx(PhysicsConfig().victim_mass_kg)
    volume = 8.0 * float(np.prod(model.geom("body").size))
    density = mass / volume
    assert 950.0 < density < 1000.0  # floats, 95–100 % submerged
    assert 2 * model.geom("body").size[0] == pytest.approx(1.7)


def test_arena_vehicles_meet_only_through_fender_pairs_never_clamped_by_the_timestep() -> None:
    from itertools import combinations

    from aavsim.physics.arena import FENDER_DIAMETER_M, fender_solref

    s = load_scenario("III")
    model = build_arena(s).model
    fenders = [model.geom(f"aav_{i}/fender").id for i in range(s.n_vehicles)]
    rows = {frozenset((int(model.pair_geom1[k]), int(model.pair_geom2[k]))): k for k in range(model.npair)}
    for a, b in combinations(fenders, 2):
        k = rows[frozenset((a, b))]
        assert model.pair_margin[k] == pytest.approx(2.0 * FENDER_DIAMETER_M)
        assert tuple(model.pair_solref[k]) == pytest.approx(fender_solref(s.physics.vehicle_mass_kg))
        assert model.pair_solref[k][0] >= 2.0 * PhysicsConfig().timestep_s * 10  # ≫ 2 Δt at Δt ≤ 20 ms
    for g in fenders:  # only the explicit pairs: the capsules' own collision bits are cleared
        assert model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0
    chassis = {model.body(f"aav_{i}/chassis").id for i in range(s.n_vehicles)}
    excluded = {frozenset((int(b1), int(b2))) for b1, b2 in zip(model.exclude_signature >> 16,
                                                                model.exclude_signature & 0xFFFF, strict=True)}
    assert excluded == {frozenset(p) for p in combinations(chassis, 2)}  # no rigid hull–hull contact

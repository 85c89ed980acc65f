"""The PyMJCF composition of the arena compiles to the same model as ``build_arena``'s MjSpec one."""

from __future__ import annotations

import warnings

import mujoco
import numpy as np
import pytest

from aavsim.config import Scenario, load_scenario, with_overrides
from aavsim.physics import arena as arena_module
from aavsim.physics.arena import build_arena
from aavsim.physics.arena_mjcf import compose_mjcf, heightfield_data

#: Named element kinds whose names must agree (contact pairs and excludes are unnamed in MjSpec,
#: ``//unnamed_contact_<k>`` in PyMJCF).
NAMED = {"BODY": "nbody", "GEOM": "ngeom", "JOINT": "njnt", "ACTUATOR": "nu", "SITE": "nsite",
         "CAMERA": "ncam", "LIGHT": "nlight", "MATERIAL": "nmat", "TEXTURE": "ntex", "HFIELD": "nhfield",
         "MESH": "nmesh", "SENSOR": "nsensor", "TENDON": "ntendon", "KEY": "nkey"}


def _numeric_differences(a: mujoco.MjModel, b: mujoco.MjModel) -> list[str]:
    """Names of the model arrays (and option/visual/statistic fields) that differ; the name
    buffer and its addresses are compared through :func:`_names` instead."""
    out = []
    for name in dir(a):
        if name.startswith(("_", "name")):
            continue
        value = getattr(a, name)
        if isinstance(value, np.ndarray) and not np.array_equal(value, getattr(b, name), equal_nan=True):
            out.append(name)
    for struct in ("opt", "stat"):
        for field in dir(getattr(a, struct)):
            if not field.startswith("_") and not callable(getattr(getattr(a, struct), field)):
                va, vb = getattr(getattr(a, struct), field), getattr(getattr(b, struct), field)
                if not np.array_equal(np.asarray(va), np.asarray(vb)):
                    out.append(f"{struct}.{field}")
    return out


def _names(m: mujoco.MjModel) -> dict[str, list[str | None]]:
    return {kind: [mujoco.mj_id2name(m, getattr(mujoco.mjtObj, f"mjOBJ_{kind}"), i) for i in range(getattr(m, n))]
            for kind, n in NAMED.items()}


def _both(scenario: Scenario, victims: bool = True, terrain_collision: str = "planes"
          ) -> tuple[mujoco.MjModel, mujoco.MjModel]:
    root = compose_mjcf(scenario, victims=victims, terrain_collision=terrain_collision)
    reference = mujoco.MjModel.from_xml_string(root.to_xml_string())
    grid = arena_module.heightfield_grid(scenario)
    built = arena_module._compose(scenario, grid, victims, terrain_collision).compile()
    return reference, built


@pytest.mark.parametrize("name", ["I", "II", "III"])
@pytest.mark.parametrize("terrain_collision", ["planes", "heightfield"])
@pytest.mark.parametrize("victims", [True, False])
def test_mjspec_and_pymjcf_compile_to_the_same_model(name: str, terrain_collision: str, victims: bool) -> None:
    reference, built = _both(load_scenario(name), victims, terrain_collision)
    assert _numeric_differences(reference, built) == []
    assert _names(reference) == _names(built)
    assert reference.npair == built.npair and reference.nexclude == built.nexclude


def test_the_same_model_with_scaled_masses_moved_wheels_and_a_wider_steering_range() -> None:
    s = with_overrides(load_scenario("I"), {"physics.vehicle_mass_kg": 1800.0, "physics.victim_mass_kg": 90.0,
                                            "vehicle.wheelbase_m": 2.6, "vehicle.track_m": 1.6,
                                            "vehicle.land.max_steer_rad": 0.7})
    reference, built = _both(s)
    assert _numeric_differences(reference, built) == []
    assert built.actuator_ctrlrange[0].tolist() == pytest.approx([-0.7, 0.7])
    assert float(built.body_subtreemass[built.body("aav_0/").id]) == pytest.approx(1800.0)


def test_the_build_raises_no_attach_conflict_or_other_warning() -> None:
    s = with_overrides(load_scenario("II"), {"physics.timestep_s": 0.004})  # a fresh cache key
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build_arena(s)


def test_heightfield_data_is_what_build_arena_writes() -> None:
    s = load_scenario("I")
    a = build_arena(s)
    adr = int(a.model.hfield_adr[a.hfield_id])
    data = heightfield_data(s)
    assert np.array_equal(a.model.hfield_data[adr:adr + data.size], data.astype(np.float32))


def test_compose_mjcf_rejects_an_unknown_terrain_collision() -> None:
    with pytest.raises(ValueError, match=r"^terrain_collision: expected one of planes, heightfield, wheel_planes$"):
        compose_mjcf(load_scenario("I"), terrain_collision="mesh")


@pytest.mark.parametrize("terrain_collision", ["wheel_planes", "heightfield"])
def test_the_same_model_on_a_grid_terrain(terrain_collision: str) -> None:
    """A procedural valley: the 2-D heightfield, the water heightfield, the wheels' planes."""
    meander = load_scenario("meander")
    reference, built = _both(meander, True, terrain_collision)
    assert _numeric_differences(reference, built) == []
    assert _names(reference) == _names(built)
    assert reference.npair == built.npair and built.nhfield == 2
    assert built.nmocap == 1 + (4 * meander.n_vehicles if terrain_collision == "wheel_planes" else 0)


def test_heightfield_data_on_a_grid_terrain_is_what_build_arena_writes() -> None:
    s = load_scenario("meander")
    a = build_arena(s)
    data = heightfield_data(s)  # the terrain's samples, then the water surface's
    assert np.array_equal(a.model.hfield_data[:data.size], data.astype(np.float32))

"""Scenario files: defaults, overrides, and every validation message a user can meet."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import pytest

from aavsim.config import (
    Scenario,
    TargetStart,
    VehicleStart,
    builtin_scenario_names,
    load_scenario,
    parse_value,
    scenario_from_dict,
    with_overrides,
)
from aavsim.errors import ConfigError, UnknownNameError

WriteToml = Callable[..., Path]

TWO_VEHICLES = """
[[vehicles]]
p_m = -60.0
[[vehicles]]
p_m = 60.0
"""


def test_builtin_scenarios_match_the_design_table() -> None:
    assert builtin_scenario_names() == ["I", "II", "III", "floodplain", "heightmap", "meander"]
    s3 = load_scenario("III")
    assert [(v.p_m, v.q_m, v.heading_rad) for v in s3.vehicles] == [
        (-60.0, 0.0, 0.0), (-60.0, -10.0, 0.0), (60.0, 0.0, math.pi)]
    assert [(t.p_m, t.q_m) for t in s3.targets] == [(-15.0, 80.0), (5.0, 70.0), (25.0, 60.0)]
    s2 = load_scenario("II")
    assert [(v.p_m, v.q_m) for v in s2.vehicles] == [(-60.0, 0.0), (-60.0, -10.0)]
    s1 = load_scenario("I")
    assert (s1.episode.rescue_radius_m, s1.episode.max_steps, s1.river.c1_mps) == (5.0, 300, 0.6)
    assert s1.vehicle.water.max_speed_mps == 2.5 and s1.vehicle.land.max_steer_rad == 0.6


def test_user_file_overrides_defaults_and_replaces_lists(write_toml: WriteToml) -> None:
    path = write_toml("""
name = "mine"
[river]
c1_mps = 0.9
[vehicle.water]
max_speed_mps = 3.0
[[vehicles]]
p_m = -50.0
q_m = 10.0
[[targets]]
p_m = 0.0
q_m = 100.0
""")
    s = load_scenario(path)
    defaults = Scenario()
    assert s.name == "mine" and s.source == str(path)
    assert s.river.c1_mps == 0.9
    assert s.river.c2 == defaults.river.c2 and s.river.depth_ref_m == defaults.river.depth_ref_m
    assert s.vehicle.water.max_speed_mps == 3.0
    assert s.vehicle.water.max_accel_mps2 == defaults.vehicle.water.max_accel_mps2
    assert s.vehicle.land == defaults.vehicle.land
    assert s.vehicles == (VehicleStart(-50.0, 10.0, 0.0),)  # replaced, not appended
    assert s.targets == (TargetStart(0.0, 100.0),)
    assert s.episode == defaults.episode and s.sensor == defaults.sensor


def test_integer_written_for_a_float_field_is_accepted(write_toml: WriteToml) -> None:
    s = load_scenario(write_toml("[river]\nc1_mps = 1\n"))
    assert s.river.c1_mps == 1.0 and isinstance(s.river.c1_mps, float)


@pytest.mark.parametrize(("body", "message"), [
    ("[river]\nspeed = 1.0\n",
     "river.speed: unknown key; allowed keys: depth_ref_m, c1_mps, c2, depth_walk_var_m2, centreline_m, "
     "centreline_file"),
    ("wind = 1\n",
     "wind: unknown key; allowed keys: name, description, episode, terrain, river, vehicle, "
     "sensor, target_motion, planner_model, physics, vehicles, targets"),
    ("[[vehicles]]\nx_m = 1.0\n",
     "vehicles[0].x_m: unknown key; allowed keys: p_m, q_m, heading_rad"),
    ('[river]\nc1_mps = "fast"\n', "river.c1_mps: expected a number, got 'fast'"),
    ("[river]\nc1_mps = true\n", "river.c1_mps: expected a number, got True"),
    ("[episode]\nmax_steps = 1.5\n", "episode.max_steps: expected an integer, got 1.5"),
    ("[episode]\nmax_steps = 0\n", "episode.max_steps: expected an integer >= 1 and <= 100000, got 0"),
    ("river = 3\n", "river: expected a table, got 3"),
    ("name = 3\n", "name: expected a string, got 3"),
    ("vehicles = 3\n", "vehicles: expected an array of tables, got 3"),
    ("vehicles = [1]\n", "vehicles[0]: expected a table, got 1"),
    ("[terrain]\np_range_m = [1.0]\n",
     "terrain.p_range_m: expected an array of 2 numbers, got [1.0]"),
    ("[river]\nc1_mps = nan\n", "river.c1_mps: expected a finite number, got nan"),
])
def test_type_and_key_errors_name_file_field_and_what_is_allowed(
        write_toml: WriteToml, body: str, message: str) -> None:
    path = write_toml(body)
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert str(err.value) == f"{path}: {message}"


@pytest.mark.parametrize(("body", "message"), [
    ("[episode]\nrescue_radius_m = -1.0\n",
     "episode.rescue_radius_m: expected a number > 0 and <= 100000, got -1.0"),
    ("[episode]\nrescue_radius_m = 0.0\n",
     "episode.rescue_radius_m: expected a number > 0 and <= 100000, got 0.0"),
    ("[river]\nc1_mps = -0.1\n", "river.c1_mps: expected a number >= 0 and <= 20, got -0.1"),
    ("[sensor]\nsink_prob = 1.5\n", "sensor.sink_prob: expected a number in [0, 1], got 1.5"),
    ("[physics]\ntyre_ground_mu = 0.0\n", "physics.tyre_ground_mu: expected a number > 0 and <= 2, got 0.0"),
    ("[physics]\ntyre_ground_mu = 3.0\n",
     "physics.tyre_ground_mu: expected a number in (0, 2] (above any tyre on any ground), got 3.0"),
    ("[vehicle.land]\nmax_steer_rad = 2.0\n",
     "vehicle.land.max_steer_rad: expected a number in (0, 1.5708], got 2.0"),
    ("[sensor]\nsink_steps = [3, 1]\n",
     "sensor.sink_steps: expected [min, max] with 1 <= min <= max, got [3, 1]"),
    ("[terrain]\np_range_m = [10.0, 100.0]\n",
     "terrain.p_range_m: expected [min, max] with min < 0 < max, got [10.0, 100.0]"),
    (TWO_VEHICLES.replace("p_m = 60.0", "p_m = 150.0"),
     "vehicles[1].p_m: expected a position inside the map [-100, 100] m, got 150"),
    (TWO_VEHICLES + "[[vehicles]]\np_m = 0.0\nq_m = -500.0\n",
     "vehicles[2].q_m: expected a position inside the map [-400, 150] m, got -500"),
    ("[[vehicles]]\np_m = -60.0\n",
     "targets: expected at most as many targets as vehicles (1), got 2"),
    (TWO_VEHICLES + "[[targets]]\np_m = -80.0\nq_m = 0.0\n",
     "targets[0].p_m: expected a victim in the river (terrain below depth_ref_m = 5 m), "
     "got p_m = -80 where the ground is 8 m high"),
    ("targets = []\n", "targets: expected at least one target"),
    ("[planner_model.land]\naccel_gain = 0.0\n",
     "planner_model.land.accel_gain: expected a number > 0 and <= 10, got 0.0"),
    ("[planner_model.water]\nmax_speed_mps = -1.0\n",
     "planner_model.water.max_speed_mps: expected a number > 0 and <= 100, got -1.0"),
    ("[planner_model]\nwater_current_factor = 3.0\n",
     "planner_model.water_current_factor: expected a number in [0, 2] (twice the current), got 3.0"),
    ("[planner_model.land]\nwheelbase_m = 2.0\n",
     "planner_model.land.wheelbase_m: unknown key; allowed keys: accel_gain, brake_gain, turn_factor, "
     "max_speed_mps"),
])
def test_range_and_consistency_errors(write_toml: WriteToml, body: str, message: str) -> None:
    path = write_toml(body)
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert str(err.value) == f"{path}: {message}"


def test_bad_toml_names_the_file_and_the_parse_error(write_toml: WriteToml) -> None:
    path = write_toml("[river\nc1_mps = 0.3\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: <toml>: not valid TOML (")
    assert "line 1" in str(err.value)


def test_missing_file_and_unknown_name(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(ConfigError) as err:
        load_scenario(missing)
    assert str(err.value) == f"{missing}: <file>: no such file"
    with pytest.raises(UnknownNameError) as unk:
        load_scenario("IV")
    assert str(unk.value) == ("unknown scenario 'IV'; allowed: I, II, III, floodplain, heightmap, meander, "
                              "<path to a .toml file>")


def test_undecodable_file_is_a_config_error(write_toml: WriteToml) -> None:
    path = write_toml("")
    path.write_bytes(b"name = \"\xff\"\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: <file>: cannot be read as UTF-8 text (")


def test_with_overrides_replaces_validated_fields_and_keeps_the_source() -> None:
    base = load_scenario("I")
    s = with_overrides(base, {"river.c1_mps": 0.3, "sensor.sink_steps": [2, 4],
                              "vehicle.water.max_speed_mps": 2.0})
    assert (s.river.c1_mps, s.sensor.sink_steps, s.vehicle.water.max_speed_mps) == (0.3, (2, 4), 2.0)
    assert s.river.c2 == base.river.c2 and s.vehicles == base.vehicles
    assert s.source == base.source
    assert base.river.c1_mps == 0.6  # frozen original untouched


@pytest.mark.parametrize(("overrides", "message"), [
    ({"river.c1_mps": -1.0}, "--sweep: river.c1_mps: expected a number >= 0 and <= 20, got -1.0"),
    ({"river.nope": 1.0},
     "--sweep: river.nope: unknown key; allowed keys: depth_ref_m, c1_mps, c2, depth_walk_var_m2, "
     "centreline_m, centreline_file"),
    ({"river.c1_mps": "fast"}, "--sweep: river.c1_mps: expected a number, got 'fast'"),
    ({"river": 1, "river.c1_mps": 0.3}, "--sweep: river.c1_mps: conflicts with another override"),
    ({"episode.rescue_radius_m": 0}, "--sweep: episode.rescue_radius_m: expected a number > 0 and <= 100000, got 0"),
])
def test_with_overrides_rejects_bad_fields_and_values(overrides: dict[str, object],
                                                      message: str) -> None:
    with pytest.raises(ConfigError) as err:
        with_overrides(load_scenario("I"), overrides)
    assert str(err.value) == message


def test_parse_value_reads_command_line_values_as_toml() -> None:
    assert parse_value("0.3") == 0.3
    assert parse_value("3") == 3
    assert parse_value("[1, 3]") == [1, 3]
    assert parse_value("true") is True
    assert parse_value("fast") == "fast"


def test_scenario_from_dict_without_a_file_uses_its_source_name() -> None:
    with pytest.raises(ConfigError) as err:
        scenario_from_dict({"episode": {"step_s": 0}}, "inline")
    assert str(err.value) == "inline: episode.step_s: expected a number > 0 and <= 60, got 0"


def test_build_options_checks_paths_optional_values_and_string_lists() -> None:
    import dataclasses

    from aavsim.config import build_options, spec

    @dataclasses.dataclass(frozen=True)
    class Opts:
        out: Path = Path("x")
        mode: str | None = spec(None, choices=("a", "b"))
        limit: int | None = spec(None, lo=1, hi=10)
        names: tuple[str, ...] = ()

    assert build_options(Opts, {"out": "d", "mode": "a", "limit": None, "names": ["p", "q"]}, "t") == Opts(
        Path("d"), "a", None, ("p", "q"))
    for options, message in [({"out": 3}, "t: out: expected a path, got 3"),
                             ({"mode": "c"}, "t: mode: expected one of a, b, got 'c'"),
                             ({"limit": 11}, "t: limit: expected an integer in [1, 10], got 11"),
                             ({"names": ["p", 1]}, "t: names: expected a list of strings, got ['p', 1]")]:
        with pytest.raises(ConfigError) as err:
            build_options(Opts, options, "t")
        assert str(err.value) == message


def test_the_key_reference_documents_every_key_of_a_scenario_file() -> None:
    from aavsim.config import key_reference

    keys = {k.key: k for k in key_reference()}
    assert all(k.doc and k.type and k.default for k in keys.values()), [k.key for k in keys.values() if not k.doc]
    assert keys["river.c1_mps"].unit == "m/s" and keys["river.c1_mps"].allowed == "[0, 20]"
    assert keys["vehicle.water.max_speed_mps"].default == "2.5"  # the nested default, not the class's
    assert keys["terrain.kind"].allowed == "one of valley, heightmap, procedural"
    assert "[[targets]] q_m" in keys and "terrain.procedural.bank_width_m" in keys
    assert "terrain.grid" not in keys and "source" not in keys

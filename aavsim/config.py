"""Scenario configuration: frozen dataclasses, TOML loading and validation.

A scenario file is TOML (read with :mod:`tomllib`). It starts from the defaults of docs/DESIGN.md's
parameter table and overrides what it names; ``vehicles`` and ``targets``, when given, replace
the lists. Every field is checked: an unknown key, a wrong type or an out-of-range value raises
:class:`~aavsim.errors.ConfigError` naming the file, the dotted field and what is allowed.

Dotted overrides (``river.c1_mps=0.3``) used by campaign sweeps go through the same checks
(:func:`with_overrides`).
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import math
import re
import sys
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from aavsim import worldgrid
from aavsim.errors import ConfigError, UnknownNameError
from aavsim.terrain import TerrainGrid

C = TypeVar("C")

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def spec(default: Any, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
         choices: tuple[str, ...] | None = None, doc: str = "", why_lo: str = "",
         why_hi: str = "") -> Any:
    """A dataclass field with its validation rule, the one mechanism for every configuration.

    Scenario sections, planner configs, controller gains, MuJoCo and video options all declare
    their fields with it and are validated by :func:`build_options` (or the scenario loader):

    - numbers: ``lo``/``hi`` bounds (inclusive unless ``lo_open``), finite;
    - strings: one of ``choices`` when given.

    ``why_lo`` / ``why_hi`` give the reason for a bound, appended to the message of a value
    beyond it (the limit is named in the message).
    """
    return field(default=default, metadata={"lo": lo, "hi": hi, "lo_open": lo_open,
                                            "choices": choices, "doc": doc, "why_lo": why_lo,
                                            "why_hi": why_hi})


_f = spec

#: Longest planning/sensing period T (s): at mujoco fidelity one step is step_s / timestep_s
#: physics updates, and the drift models assume the state changes little within a period.
MAX_STEP_S = 60.0
#: Most steps in an episode: its history (poses, tracks, plans per step) is held in memory.
MAX_STEPS = 100_000
#: Largest |coordinate| of the map (m): a flood-rescue area, and float64 positions keep
#: sub-millimetre resolution at this range.
MAX_MAP_M = 100_000.0
#: Most samples of the MuJoCo terrain heightfield (float32 in the model, float64 while built), the
#: terrain grid's limit.
MAX_HFIELD_SAMPLES = worldgrid.MAX_GRID_SAMPLES
#: Fastest surface current eq (1) may give at the river's deepest point (m/s); the fastest
#: measured river currents are below 10 m/s.
MAX_CURRENT_MPS = 20.0


@dataclass(frozen=True)
class EpisodeConfig:
    """Episode timing and the rescue rule."""

    step_s: float = _f(1.0, lo=0.0, hi=MAX_STEP_S, lo_open=True, doc="planning/sensing period T",
                       why_hi="physics updates per step and the per-period drift models")
    max_steps: int = _f(300, lo=1, hi=MAX_STEPS, why_hi="the episode history is held in memory")
    rescue_radius_m: float = _f(5.0, lo=0.0, hi=MAX_MAP_M, lo_open=True)


#: The terrain kinds (``[terrain] kind``): the paper's two planes, a raster, a procedural valley.
TERRAIN_KINDS = ("valley", "heightmap", "procedural")
#: The map of the paper's V when a scenario names none (m).
V_P_RANGE_M = (-100.0, 100.0)
V_Q_RANGE_M = (-400.0, 150.0)
#: Placeholder of a range the scenario leaves to its terrain (a raster's extent, the V's map).
UNSET_RANGE = (math.nan, math.nan)


@dataclass(frozen=True)
class ProceduralConfig:
    """A seeded river valley (``kind = "procedural"``, :mod:`aavsim.procedural`).

    The channel meanders as Langbein & Leopold's sine-generated curve (arc wavelength, maximum
    deflection angle); a floodplain, valley walls, bluffs on the inside of each bend and a
    low-amplitude opensimplex roughness complete it. The same seed gives the same grid.
    """

    seed: int = _f(0, lo=0, hi=2**31 - 1)
    centre_p_m: float = _f(0.0, lo=-MAX_MAP_M, hi=MAX_MAP_M, doc="east position of the channel's upstream end")
    valley_gradient: float = _f(0.002, lo=0.0, hi=0.1, doc="down-valley slope (m/m)", why_hi="a torrent")
    wavelength_m: float = _f(300.0, lo=10.0, hi=MAX_MAP_M, doc="the meanders' arc wavelength")
    max_deflection_rad: float = _f(1.0, lo=0.0, hi=2.0, doc="the channel's largest angle to the valley axis",
                                   why_hi="past 2 rad the sine-generated curve crosses itself")
    channel_width_m: float = _f(40.0, lo=2.0, hi=1000.0)
    channel_depth_m: float = _f(3.0, lo=0.1, hi=100.0, doc="bed below the floodplain at the channel's middle")
    bank_width_m: float = _f(15.0, lo=0.1, hi=500.0, doc="each bank's width (at most half the channel's); "
                             "the banks' steepest slope is 1.5 · channel_depth_m / bank_width_m")
    floodplain_width_m: float = _f(40.0, lo=0.0, hi=MAX_MAP_M, doc="beyond each channel bank")
    floodplain_cross_slope: float = _f(0.02, lo=0.0, hi=1.0, doc="rise per metre away from the channel (m/m)")
    wall_slope: float = _f(0.3, lo=0.0, hi=10.0, doc="the valley walls' slope (m/m)", why_hi="84 degrees")
    wall_height_m: float = _f(15.0, lo=0.0, hi=1000.0, doc="wall top above the floodplain's edge")
    bluff_height_m: float = _f(5.0, lo=0.0, hi=200.0, doc="bluff peak above the floodplain (inside of bends)")
    bluff_radius_m: float = _f(25.0, lo=1.0, hi=1000.0, doc="the steepest slope of a bluff is "
                               "π/2 · bluff_height_m / bluff_radius_m")
    roughness_amplitude_m: float = _f(0.3, lo=0.0, hi=10.0, doc="opensimplex noise amplitude")
    roughness_wavelength_m: float = _f(40.0, lo=1.0, hi=MAX_MAP_M, doc="the noise's feature size")


@dataclass(frozen=True)
class TerrainConfig:
    """The terrain: the paper's V-valley by default, a raster, or a procedural river valley.

    ``valley``: ``z = slope_west·(−p)`` for p < 0, ``slope_east·p`` for p ≥ 0 (exact planes).
    ``heightmap``: a raster read with rasterio (``file``, relative to the scenario file;
    ``origin_m`` the raster coordinates of p = q = 0); the map is the whole raster unless
    ``p_range_m``/``q_range_m`` crop it. ``procedural``: :class:`ProceduralConfig`'s valley over
    the map. Grids are sampled every ``physics.heightfield_cell_m`` (bilinear).

    ``grid`` is the resolved :class:`~aavsim.terrain.TerrainGrid` of a non-valley kind (built when
    the scenario is loaded, with the river's centreline; ``None`` for the V), compared through
    ``grid_digest``.
    """

    slope_west: float = _f(0.1, lo=0.0, hi=10.0, lo_open=True, why_hi="10 is an 84 degree bank")
    slope_east: float = _f(0.1, lo=0.0, hi=10.0, lo_open=True, why_hi="10 is an 84 degree bank")
    p_range_m: tuple[float, float] = V_P_RANGE_M
    q_range_m: tuple[float, float] = V_Q_RANGE_M
    kind: str = _f("valley", choices=TERRAIN_KINDS)
    file: Path | None = None
    origin_m: tuple[float, float] = (0.0, 0.0)
    procedural: ProceduralConfig = ProceduralConfig()
    grid: TerrainGrid | None = field(default=None, compare=False, repr=False)
    grid_digest: str = ""

    @property
    def analytic(self) -> bool:
        """Whether this is the paper's V (analytic kernels), not a grid."""
        return self.grid is None


@dataclass(frozen=True)
class RiverConfig:
    """River depth at the reference point and the log velocity profile, eqs (1) and (4)."""

    depth_ref_m: float = _f(5.0, lo=0.0, hi=1000.0, lo_open=True, doc="d_ref at k = 0",
                            why_hi="deeper than any river")
    c1_mps: float = _f(0.6, lo=0.0, hi=MAX_CURRENT_MPS, why_hi="faster than any river current")
    c2: float = _f(1.0, lo=-100.0, hi=100.0, doc="see the cross-field rule on the current")
    depth_walk_var_m2: float = _f(0.01, lo=0.0, hi=100.0, doc="U_riv, per step",
                                  why_hi="a 10 m standard deviation per step")
    centreline_m: tuple[tuple[float, float], ...] | None = _f(
        None, doc="the channel's centreline [[p, q], ...], upstream first; default: the V's floor, the "
        "procedural valley's own channel, or traced from a raster by flow routing")
    #: a GeoJSON LineString of the centreline (relative to the scenario file), e.g. `aavsim terrain`'s
    centreline_file: Path | None = None


@dataclass(frozen=True)
class MediumLimits:
    """Control box and speed cap of one medium (land or water)."""

    max_accel_mps2: float = _f(1.0, lo=0.0, hi=100.0, lo_open=True, why_hi="10 g")
    max_steer_rad: float = _f(0.6, lo=0.0, hi=math.pi / 2, lo_open=True)
    max_speed_mps: float = _f(6.0, lo=0.0, hi=100.0, lo_open=True, why_hi="360 km/h")


@dataclass(frozen=True)
class VehicleConfig:
    """Geometry and control limits shared by all vehicles (eqs 19–21)."""

    wheelbase_m: float = _f(3.0, lo=0.0, hi=50.0, lo_open=True, why_hi="a vehicle, not a ship")
    track_m: float = _f(1.8, lo=0.0, hi=50.0, lo_open=True, why_hi="a vehicle, not a ship")
    land: MediumLimits = MediumLimits(1.0, 0.6, 6.0)
    water: MediumLimits = MediumLimits(0.4, 0.3, 2.5)


@dataclass(frozen=True)
class SensorConfig:
    """Sensor noise (eqs 2, 3) and the kinematic line-of-sight ("sinking") model."""

    target_sigma_m: float = _f(1.0, lo=0.0, hi=MAX_MAP_M, lo_open=True, why_hi="the map's extent")
    depth_var_m2: float = _f(0.05, lo=0.0, hi=1e6, lo_open=True, why_hi="a 1 km standard deviation")
    sink_prob: float = _f(0.1, lo=0.0, hi=1.0)
    sink_steps: tuple[int, int] = (1, 3)
    mast_height_m: float = _f(2.0, lo=0.0, hi=100.0, doc="sensor height above the chassis (ray sensing)",
                              why_hi="a mast, not a tower")


@dataclass(frozen=True)
class TargetMotionConfig:
    """White-noise-acceleration constant-velocity model, eq (5)."""

    accel_noise_m2ps3: float = _f(0.02, lo=0.0, hi=100.0, why_hi="10 m/s² of random acceleration")


@dataclass(frozen=True)
class MediumModel:
    """How the planner believes the vehicle answers a command (f, φ) in one medium (eq 19's terms).

    With every value at its default this is the paper's model; ``aavsim calibrate`` fits them to
    the physics vehicle. The achieved acceleration is ``a = g f`` with ``g`` the ``accel_gain``
    for f > 0 and the ``brake_gain`` for f < 0; the speed ``v' = clip(v + a T cos φ, 0, v_max)``;
    the heading change is ``turn_factor`` times eq (19)'s with the applied a.
    """

    accel_gain: float = _f(1.0, lo=0.0, hi=10.0, lo_open=True, why_hi="a model ten times off",
                           doc="the acceleration achieved per commanded f > 0")
    brake_gain: float = _f(1.0, lo=0.0, hi=10.0, lo_open=True, why_hi="a model ten times off",
                           doc="the deceleration achieved per commanded f < 0")
    turn_factor: float = _f(1.0, lo=0.0, hi=10.0, lo_open=True, why_hi="a model ten times off",
                            doc="the heading change as a factor on eq (19)'s (an effective wheelbase)")
    max_speed_mps: float | None = _f(None, lo=0.0, hi=100.0, lo_open=True, why_hi="360 km/h",
                                     doc="the speed cap the planner plans with; default the vehicle's")


@dataclass(frozen=True)
class PlannerModelConfig:
    """What the planner believes about the river and the vehicle; the truth is never changed.

    River: factors on the true constants. 1.0 is a perfect model; 0.7 or 1.3 is the "model
    mismatch" robustness case (the planner's river constants off from the truth by ±30 %). The
    truth always uses :class:`RiverConfig`.

    Vehicle: how the vehicle answers the planner's commands, per medium (:class:`MediumModel`),
    afloat the share of the surface current it drifts with (eq 21's ŵ times
    ``water_current_factor``), and the share of its speed it keeps across the bank: on the
    first step the model finds it afloat after land its speed is multiplied by
    ``entry_speed_factor``, on land after water by ``exit_speed_factor``. The defaults are the
    paper's model (eqs 19–21 with the scenario's vehicle); ``aavsim calibrate`` writes a fitted
    table.
    """

    river_c1_factor: float = _f(1.0, lo=0.0, hi=10.0, why_hi="a model ten times off")
    river_c2_factor: float = _f(1.0, lo=0.0, hi=10.0, why_hi="a model ten times off")
    land: MediumModel = MediumModel()
    water: MediumModel = MediumModel()
    water_current_factor: float = _f(1.0, lo=0.0, hi=2.0, why_hi="twice the current",
                                     doc="the share of the surface current a vehicle afloat drifts with")
    entry_speed_factor: float = _f(1.0, lo=0.0, hi=2.0, why_hi="twice the speed",
                                   doc="the share of its speed a vehicle keeps on the first step afloat after land")
    exit_speed_factor: float = _f(1.0, lo=0.0, hi=2.0, why_hi="twice the speed",
                                  doc="the share of its speed a vehicle keeps on the first step on land after water")

    @property
    def paper(self) -> bool:
        """Whether the vehicle part is the paper's model (every factor 1, the vehicle's caps)."""
        return (self.land == MediumModel() and self.water == MediumModel()
                and (self.water_current_factor, self.entry_speed_factor, self.exit_speed_factor) == (1.0, 1.0, 1.0))


#: Lightest vehicle MuJoCo integrates (kg): a 10 kg vehicle diverged within 20 s of buoyancy
#: and drag at the default timestep, 30–100 kg did not.
MIN_VEHICLE_MASS_KG = 100.0
#: Lightest victim (kg, a small child): a 10 kg victim diverged within 20 s, 20 kg did not.
MIN_VICTIM_MASS_KG = 20.0


#: Default tyre–terrain friction coefficient: a tyre on wet earth (see :class:`PhysicsConfig`).
TYRE_GROUND_MU = 0.55


@dataclass(frozen=True)
class PhysicsConfig:
    """MuJoCo-fidelity settings (ignored at kinematic fidelity).

    ``timestep_s`` is the MuJoCo step: 20 ms by default (implicitfast), the largest step whose
    average-rescue-time distributions agree with 4 ms (30 seeds of I–III with both planners: every
    paired 95 % interval of the difference contains 0), and at which the validation tests pass;
    at most 20 ms, the largest tested (``benchmarks/results/physics.md``).

    ``tyre_ground_mu`` is the friction coefficient of the tyres on the terrain: by default a tyre
    on wet earth, the banks of a flooded valley (peak adhesion 0.55 of an earth road, wet; dry
    0.68, dry asphalt 0.8–0.9: J. Y. Wong, *Theory of Ground Vehicles*, Table 1.3). The wheels'
    terrain contacts use it, and so do the vehicle controller's traction and brake limits unless
    its gains set them. A handbook value, not calibrated to a real bank: the NBO planners' margin
    over greedy in Scenario III depends on it (docs/results.md), so sweep it
    (``--sweep physics.tyre_ground_mu=0.55,1.0``) before concluding there.
    """

    timestep_s: float = _f(0.02, lo=0.0, hi=0.02, lo_open=True)
    vehicle_mass_kg: float = _f(1500.0, lo=MIN_VEHICLE_MASS_KG, hi=1e6,
                                why_lo="MuJoCo diverged with a 10 kg vehicle at the default timestep")
    victim_mass_kg: float = _f(75.0, lo=MIN_VICTIM_MASS_KG, hi=1000.0,
                               why_lo="MuJoCo diverged with a 10 kg victim at the default timestep")
    water_density_kgpm3: float = _f(1000.0, lo=0.0, hi=2000.0, lo_open=True, why_hi="mud is below 2000")
    heightfield_cell_m: float = _f(1.0, lo=0.1, hi=10.0)
    tyre_ground_mu: float = _f(TYRE_GROUND_MU, lo=0.0, hi=2.0, lo_open=True,
                               why_hi="above any tyre on any ground")


@dataclass(frozen=True)
class VehicleStart:
    """Initial pose of one vehicle (speed 0)."""

    p_m: float = 0.0
    q_m: float = 0.0
    heading_rad: float = 0.0


@dataclass(frozen=True)
class TargetStart:
    """Initial position of one victim; it starts with the local river velocity."""

    p_m: float = 0.0
    q_m: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A complete scenario. ``source`` is the file it came from (for error messages)."""

    name: str = "custom"
    description: str = ""
    episode: EpisodeConfig = EpisodeConfig()
    terrain: TerrainConfig = TerrainConfig()
    river: RiverConfig = RiverConfig()
    vehicle: VehicleConfig = VehicleConfig()
    sensor: SensorConfig = SensorConfig()
    target_motion: TargetMotionConfig = TargetMotionConfig()
    planner_model: PlannerModelConfig = PlannerModelConfig()
    physics: PhysicsConfig = PhysicsConfig()
    vehicles: tuple[VehicleStart, ...] = (VehicleStart(-60.0, 0.0, 0.0), VehicleStart(60.0, 0.0, math.pi))
    targets: tuple[TargetStart, ...] = (TargetStart(-25.0, 80.0), TargetStart(-5.0, 60.0))
    source: str = field(default="<defaults>", compare=False)

    @property
    def n_vehicles(self) -> int:
        return len(self.vehicles)

    @property
    def n_targets(self) -> int:
        return len(self.targets)


_LIST_ITEM_TYPES: dict[str, type] = {"vehicles": VehicleStart, "targets": TargetStart}
_NOT_KEYS = {"source", "grid", "grid_digest"}


def _type_name(t: Any) -> str:
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(
        t, getattr(t, "__name__", str(t))
    )


def _check_number(value: Any, typ: type, meta: Mapping[str, Any], where: str, fld: str) -> Any:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(where, fld, f"expected {_type_name(typ)}, got {value!r}")
    if typ is int and not isinstance(value, int):
        raise ConfigError(where, fld, f"expected an integer, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(where, fld, f"expected a finite number, got {value!r}")
    lo, hi, lo_open = meta.get("lo"), meta.get("hi"), meta.get("lo_open", False)
    if lo is not None and (value < lo or (lo_open and value == lo)):
        rng = f"> {lo:g}" if lo_open else f">= {lo:g}"
        if hi is not None:
            rng += f" and <= {hi:g}"
        why = f" ({meta['why_lo']})" if meta.get("why_lo") else ""
        raise ConfigError(where, fld, f"expected {_type_name(typ)} {rng}{why}, got {value!r}")
    if hi is not None and value > hi:
        why = f" ({meta['why_hi']})" if meta.get("why_hi") else ""
        rng = f"<= {hi:g}" if lo is None else (f"in ({lo:g}, {hi:g}]" if lo_open else f"in [{lo:g}, {hi:g}]")
        raise ConfigError(where, fld, f"expected {_type_name(typ)} {rng}{why}, got {value!r}")
    return typ(value)


def _build(cls: type, data: Any, base: Any, where: str, prefix: str) -> Any:
    """Build dataclass ``cls`` from mapping ``data`` on top of instance ``base``."""
    if not isinstance(data, Mapping):
        raise ConfigError(where, prefix.rstrip(".") or "<root>", f"expected a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.name not in _NOT_KEYS]
    unknown = sorted(set(data) - set(names))
    if unknown:
        fld = f"{prefix}{unknown[0]}"
        raise ConfigError(where, fld, f"unknown key; allowed keys: {', '.join(names)}")
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        values[f.name] = _convert(hints[f.name], data[f.name], getattr(base, f.name), f.metadata,
                                  where, f"{prefix}{f.name}", f.name)
    return dataclasses.replace(base, **values)


def _convert_tuple(typ: Any, value: Any, where: str, fld: str, name: str) -> tuple[Any, ...]:
    args = typing.get_args(typ)
    if len(args) == 2 and args[1] is Ellipsis and args[0] is str:
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise ConfigError(where, fld, f"expected a list of strings, got {value!r}")
        return tuple(value)
    if len(args) == 2 and args[1] is Ellipsis and typing.get_origin(args[0]) is tuple:
        if not isinstance(value, list):
            raise ConfigError(where, fld, f"expected an array of [p, q] points, got {value!r}")
        return tuple(_convert_tuple(args[0], v, where, f"{fld}[{i}]", name) for i, v in enumerate(value))
    if len(args) == 2 and args[1] is Ellipsis:
        item_cls = _LIST_ITEM_TYPES[name]
        if not isinstance(value, list):
            raise ConfigError(where, fld, f"expected an array of tables, got {value!r}")
        return tuple(_build(item_cls, item, item_cls(), where, f"{fld}[{i}].")
                     for i, item in enumerate(value))
    if not isinstance(value, list) or len(value) != len(args):
        raise ConfigError(where, fld, f"expected an array of {len(args)} numbers, got {value!r}")
    return tuple(_check_number(v, a, {}, where, fld) for v, a in zip(value, args, strict=True))


def _convert_scalar(typ: Any, value: Any, meta: Mapping[str, Any], where: str, fld: str) -> Any:
    """bool, str (with ``choices``), int/float (with bounds) and Path fields."""
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(where, fld, f"expected true or false, got {value!r}")
        return value
    if typ is str:
        choices = meta.get("choices")
        if not isinstance(value, str) or (choices and value not in choices):
            allowed = f"one of {', '.join(choices)}" if choices else "a string"
            raise ConfigError(where, fld, f"expected {allowed}, got {value!r}")
        return value
    if typ in (int, float):
        return _check_number(value, typ, meta, where, fld)
    if not isinstance(value, (str, Path)) or str(value) == "":
        raise ConfigError(where, fld, f"expected a path, got {value!r}")
    return Path(value)


def _convert(typ: Any, value: Any, base: Any, meta: Mapping[str, Any], where: str, fld: str,
             name: str) -> Any:
    if isinstance(typ, type) and dataclasses.is_dataclass(typ):
        return _build(typ, value, base, where, f"{fld}.")
    if typing.get_origin(typ) is tuple:
        return _convert_tuple(typ, value, where, fld, name)
    if typ in (bool, str, int, float, Path):
        return _convert_scalar(typ, value, meta, where, fld)
    if isinstance(typ, types.UnionType) or typing.get_origin(typ) is typing.Union:
        arms = [a for a in typing.get_args(typ) if a is not type(None)]
        if value is None and len(arms) < len(typing.get_args(typ)):
            return None
        return _convert(arms[0], value, base, meta, where, fld, name)
    raise AssertionError(f"unhandled config type {typ!r}")  # pragma: no cover


def _check_map(s: Scenario) -> None:
    """The map's ranges: bounded, south below north, and for the V its floor (p = 0) inside."""
    where = s.source
    (p0, p1), (q0, q1) = s.terrain.p_range_m, s.terrain.q_range_m
    for name, rng in (("terrain.p_range_m", (p0, p1)), ("terrain.q_range_m", (q0, q1))):
        if max(abs(v) for v in rng) > MAX_MAP_M:
            raise ConfigError(where, name, f"expected [min, max] within ±{MAX_MAP_M:g} m (a flood-rescue "
                              f"area), got {list(rng)}")
    if s.terrain.kind == "valley" and not p0 < 0.0 < p1:
        raise ConfigError(where, "terrain.p_range_m", f"expected [min, max] with min < 0 < max, got {[p0, p1]}")
    if not p0 < p1:
        raise ConfigError(where, "terrain.p_range_m", f"expected [min, max] with min < max, got {[p0, p1]}")
    if not q0 < q1:
        raise ConfigError(where, "terrain.q_range_m", f"expected [min, max] with min < max, got {[q0, q1]}")


def _check_starts(s: Scenario) -> None:
    """Vehicles and victims: at least one each, no more victims than vehicles, all on the map."""
    where = s.source
    (p0, p1), (q0, q1) = s.terrain.p_range_m, s.terrain.q_range_m
    if not s.vehicles:
        raise ConfigError(where, "vehicles", "expected at least one vehicle")
    if not s.targets:
        raise ConfigError(where, "targets", "expected at least one target")
    if len(s.targets) > len(s.vehicles):
        raise ConfigError(where, "targets",
                          f"expected at most as many targets as vehicles ({len(s.vehicles)}), "
                          f"got {len(s.targets)}")
    starts: tuple[tuple[str, tuple[VehicleStart | TargetStart, ...]], ...] = (
        ("vehicles", s.vehicles), ("targets", s.targets))
    for kind, items in starts:
        for i, it in enumerate(items):
            if not p0 <= it.p_m <= p1:
                raise ConfigError(where, f"{kind}[{i}].p_m",
                                  f"expected a position inside the map [{p0:g}, {p1:g}] m, got {it.p_m:g}")
            if not q0 <= it.q_m <= q1:
                raise ConfigError(where, f"{kind}[{i}].q_m",
                                  f"expected a position inside the map [{q0:g}, {q1:g}] m, got {it.q_m:g}")


def _check_consistency(s: Scenario) -> Scenario:
    """Cross-field rules that a single field's range cannot express; resolves the terrain (the
    map's default extent and, for a grid kind, its :class:`~aavsim.terrain.TerrainGrid`)."""
    s = worldgrid.resolve(s)
    _check_map(s)
    lo, hi = s.sensor.sink_steps
    if not 1 <= lo <= hi:
        raise ConfigError(s.source, "sensor.sink_steps", f"expected [min, max] with 1 <= min <= max, got {[lo, hi]}")
    _check_starts(s)
    _check_current(s)
    _check_victims_on_the_v(s)
    worldgrid.check_starts(s)
    return s


def _check_victims_on_the_v(s: Scenario) -> None:
    """On the paper's V: every victim starts in the river (terrain below d_ref)."""
    if s.terrain.grid is not None:
        return
    d_ref = s.river.depth_ref_m
    for i, t in enumerate(s.targets):
        z = -s.terrain.slope_west * t.p_m if t.p_m < 0.0 else s.terrain.slope_east * t.p_m
        if z >= d_ref:
            raise ConfigError(s.source, f"targets[{i}].p_m",
                              f"expected a victim in the river (terrain below depth_ref_m = {d_ref:g} m), "
                              f"got p_m = {t.p_m:g} where the ground is {z:g} m high")


def _check_current(s: Scenario) -> None:
    """Eq (1) at the river's deepest point (d = depth_ref_m): positive, and below the cap.

    w = c1·(ln d + c2) is clipped at 0, so with c2 <= −ln(depth_ref_m) the current is 0 in the
    whole river (unless c1 = 0, still water, which is allowed).
    """
    r = s.river
    if r.c1_mps == 0.0:
        return
    floor = -math.log(r.depth_ref_m)
    if r.c2 <= floor:
        raise ConfigError(s.source, "river.c2", f"expected c2 > -ln(depth_ref_m) = {floor:.4g}, so that "
                          f"eq (1) gives a current where there is water, got {r.c2:g}")
    w_max = r.c1_mps * (math.log(r.depth_ref_m) + r.c2)
    if w_max > MAX_CURRENT_MPS:
        raise ConfigError(s.source, "river.c2", f"expected c1_mps·(ln depth_ref_m + c2) <= "
                          f"{MAX_CURRENT_MPS:g} m/s (faster than any river current), got {w_max:.4g} m/s")


def check_mujoco_limits(s: Scenario) -> None:
    """What the MuJoCo world needs beyond the scenario's own rules: a heightfield that fits.

    The terrain is sampled every ``physics.heightfield_cell_m`` over the map (plus a margin):
    about (p span / cell + 1)·(q span / cell + 1) samples, at most :data:`MAX_HFIELD_SAMPLES`.

    Raises:
        ConfigError: the heightfield would be too large (its size and the limit named).
    """
    (p0, p1), (q0, q1) = s.terrain.p_range_m, s.terrain.q_range_m
    cell = s.physics.heightfield_cell_m
    n = (math.floor((p1 - p0) / cell) + 1) * (math.floor((q1 - q0) / cell) + 1)
    if n > MAX_HFIELD_SAMPLES:
        raise ConfigError(s.source, "physics.heightfield_cell_m",
                          f"the MuJoCo heightfield of this map would have {n} samples, at most "
                          f"{MAX_HFIELD_SAMPLES} fit in memory; raise heightfield_cell_m (up to 10 m) "
                          f"or shrink terrain.p_range_m/q_range_m, got {cell:g}")


def scenario_from_dict(data: Mapping[str, Any], source: str = "<dict>",
                       base: Scenario | None = None) -> Scenario:
    """Validate a parsed TOML mapping into a :class:`Scenario` on top of ``base`` (defaults)."""
    s = _build(Scenario, data, base or Scenario(), source, "")
    s = dataclasses.replace(s, source=source, terrain=_unresolved(s.terrain, data, fresh=base is None))
    return _check_consistency(s)


def builtin_scenario_names() -> list[str]:
    """Names of the scenarios that ship with the package (I, II, III)."""
    files = importlib.resources.files("aavsim.scenarios")
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def builtin_scenario_header(name: str) -> Scenario:
    """A built-in scenario's fields as written, checked field by field but not resolved (no
    terrain grid built: listing the scenarios stays fast)."""
    res = importlib.resources.files("aavsim.scenarios") / f"{name}.toml"
    data = tomllib.loads(res.read_text(encoding="utf-8"))
    out: Scenario = _build(Scenario, data, Scenario(), f"{name}.toml", "")
    return out


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name or a user's TOML file by path.

    Raises:
        UnknownNameError: ``name_or_path`` is neither a built-in name nor an existing file.
        ConfigError: the file is not valid TOML or a field is invalid.
    """
    text_name = str(name_or_path)
    names = builtin_scenario_names()
    if text_name in names:
        res = importlib.resources.files("aavsim.scenarios") / f"{text_name}.toml"
        return _parse(res.read_text(encoding="utf-8"), f"{text_name}.toml")
    path = Path(text_name)
    if path.suffix != ".toml" and not path.exists():
        raise UnknownNameError("scenario", text_name, [*names, "<path to a .toml file>"])
    if not path.is_file():
        raise ConfigError(text_name, "<file>", "no such file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(text_name, "<file>", f"cannot be read as UTF-8 text ({exc})") from None
    return _parse(text, text_name)


def _parse(text: str, source: str) -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(source, "<toml>", f"not valid TOML ({exc})") from None
    return scenario_from_dict(data, source)


def parse_value(text: str) -> Any:
    """Parse one override value written on a command line as a TOML value (``0.3``, ``[1, 3]``)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def with_overrides(s: Scenario, overrides: Mapping[str, Any], source: str = "--sweep") -> Scenario:
    """Return ``s`` with dotted-path fields replaced (``{"river.c1_mps": 0.3}``), validated."""
    data: dict[str, Any] = {}
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        node = data
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError(source, dotted, "conflicts with another override")
        node[parts[-1]] = value
    out = _build(Scenario, data, s, source, "")
    out = dataclasses.replace(out, source=source, terrain=_unresolved(out.terrain, data, fresh=False))
    out = _check_consistency(out)
    return dataclasses.replace(out, source=s.source)


def _unresolved(t: TerrainConfig, data: Mapping[str, Any], fresh: bool) -> TerrainConfig:
    """``t`` without its grid, and for a grid kind with the map ranges that ``data`` does not
    name marked unset (the terrain's own extent fills them), when the map is built anew: from
    the defaults (``fresh``) or after an override of ``terrain.kind`` or ``terrain.file``."""
    given = data.get("terrain", {})
    given = given if isinstance(given, Mapping) else {}
    anew = t.kind != "valley" and (fresh or "file" in given or "kind" in given)
    p_rng = UNSET_RANGE if anew and "p_range_m" not in given else t.p_range_m
    q_rng = UNSET_RANGE if anew and "q_range_m" not in given else t.q_range_m
    return dataclasses.replace(t, grid=None, grid_digest="", p_range_m=p_rng, q_range_m=q_rng)


def scenario_to_dict(s: Scenario) -> dict[str, Any]:
    """Plain-data view of a scenario (for summaries and logs); a grid appears as its digest."""
    d = dataclasses.asdict(dataclasses.replace(s, terrain=dataclasses.replace(s.terrain, grid=None)))
    d.pop("source", None)
    d["terrain"].pop("grid", None)
    if s.terrain.file is not None:
        d["terrain"]["file"] = str(s.terrain.file)
    return d


#: Units by key suffix (keys carry their unit in their name).
UNIT_SUFFIXES = (("_mps2", "m/s²"), ("_m2ps3", "m²/s³"), ("_mps", "m/s"), ("_m2", "m²"), ("_kgpm3", "kg/m³"),
                 ("_kg", "kg"), ("_rad", "rad"), ("_m", "m"), ("_s", "s"), ("_N", "N"))


#: What a key means where its field declares no ``doc`` (dotted keys; ``*`` matches a medium or a
#: list item): the documentation site's key table reads these with the fields' own.
KEY_DOCS = {
    "name": "the scenario's name in summaries and file names",
    "description": "one line shown by `aavsim scenarios`",
    "episode.max_steps": "the episode limit; an unrescued victim counts as this many steps",
    "episode.rescue_radius_m": "d_thresh: rescued when a vehicle is this close to the victim",
    "terrain.slope_west": "the V's west bank, z = slope_west·(−p) (kind valley)",
    "terrain.slope_east": "the V's east bank, z = slope_east·p (kind valley)",
    "terrain.p_range_m": "the map's east extent [min, max] (heightmap: default the raster's)",
    "terrain.q_range_m": "the map's north extent [min, max] (heightmap: default the raster's)",
    "terrain.kind": "valley (the paper's V), heightmap (a raster) or procedural (a seeded valley)",
    "terrain.file": "the raster of kind heightmap, relative to the scenario file",
    "terrain.origin_m": "the raster coordinates [x, y] of p = q = 0",
    "terrain.procedural.seed": "the valley's meander phase and roughness",
    "terrain.procedural.channel_width_m": "the channel's width, bank top to bank top",
    "river.c1_mps": "C1 of eq (1), w = C1·(ln d + C2)",
    "river.centreline_file": "the centreline as a GeoJSON LineString (relative to the scenario file)",
    "vehicle.wheelbase_m": "L of eq (19)",
    "vehicle.track_m": "W of eq (19)",
    "vehicle.*.max_accel_mps2": "f_max, the control box's acceleration in this medium",
    "vehicle.*.max_steer_rad": "φ_max, the control box's steering in this medium",
    "vehicle.*.max_speed_mps": "v_max, the speed cap in this medium",
    "sensor.target_sigma_m": "σ of eq (3)'s position fixes",
    "sensor.depth_var_m2": "R of eq (2)'s depth readings",
    "sensor.sink_prob": "chance per step that a victim sinks out of sight",
    "sensor.sink_steps": "[min, max] steps a sunk victim stays down",
    "target_motion.accel_noise_m2ps3": "q_a of eq (5)'s white-noise acceleration",
    "planner_model.river_c1_factor": "the planner's C1 as a factor on the true one",
    "planner_model.river_c2_factor": "the planner's C2 as a factor on the true one",
    "physics.timestep_s": "the MuJoCo step",
    "physics.vehicle_mass_kg": "each vehicle's mass",
    "physics.victim_mass_kg": "each victim's mass",
    "physics.water_density_kgpm3": "ρ of buoyancy and drag",
    "physics.heightfield_cell_m": "the terrain grid's and the MuJoCo heightfield's cell",
    "physics.tyre_ground_mu": "tyre–terrain friction (wet earth by default)",
    "[[*]] p_m": "start east position",
    "[[*]] q_m": "start north position",
    "[[vehicles]] heading_rad": "start heading from east, counter-clockwise",
}


def _key_doc(key: str, doc: str) -> str:
    """A key's ``doc``, else its :data:`KEY_DOCS` entry (by name, or with the medium or the list
    replaced by ``*``)."""
    generic = re.sub(r"^\[\[\w+\]\]", "[[*]]", re.sub(r"^vehicle\.(land|water)\.", "vehicle.*.", key))
    return doc or KEY_DOCS.get(key) or KEY_DOCS.get(generic, "")


@dataclass(frozen=True)
class KeyDoc:
    """One scenario-file key, documented from its dataclass field (:func:`key_reference`)."""

    key: str
    type: str
    default: str
    unit: str
    allowed: str
    doc: str


def key_reference(cls: type = Scenario, prefix: str = "", base: Any = None) -> list[KeyDoc]:
    """Every key a scenario file may set, with its type, default, unit and limits, read from the
    config dataclasses themselves (the documentation site's scenario-file page is this table)."""
    out: list[KeyDoc] = []
    hints = typing.get_type_hints(cls)
    base = cls() if base is None else base
    for f in dataclasses.fields(cls):
        if f.name in _NOT_KEYS:
            continue
        typ, key, default = hints[f.name], f"{prefix}{f.name}", getattr(base, f.name)
        if f.name in _LIST_ITEM_TYPES:
            item = _LIST_ITEM_TYPES[f.name]
            out.extend(dataclasses.replace(k, key=f"[[{f.name}]] {k.key}",
                                           doc=_key_doc(f"[[{f.name}]] {k.key}", k.doc)) for k in key_reference(item))
        elif isinstance(typ, type) and dataclasses.is_dataclass(typ):
            out.extend(key_reference(typ, f"{key}.", default))
        else:
            out.append(KeyDoc(key, _type_label(typ), _default_label(default), _unit(f.name),
                              _allowed_label(f.metadata), _key_doc(key, str(f.metadata.get("doc", "")))))
    return out


def _unit(name: str) -> str:
    return next((u for suffix, u in UNIT_SUFFIXES if name.endswith(suffix)), "")


def _type_label(typ: Any) -> str:
    text = typ.__name__ if isinstance(typ, type) else str(typ)
    return text.replace("typing.", "").replace("pathlib.", "").replace("NoneType", "None")


def _default_label(value: Any) -> str:
    if isinstance(value, tuple) and any(isinstance(v, float) and math.isnan(v) for v in value):
        return "the terrain's extent"
    if isinstance(value, tuple):
        return str(list(value))
    return "none" if value is None else repr(value) if isinstance(value, str) else str(value)


def _allowed_label(meta: Mapping[str, Any]) -> str:
    lo, hi, choices = meta.get("lo"), meta.get("hi"), meta.get("choices")
    if choices:
        return "one of " + ", ".join(choices)
    if lo is None and hi is None:
        return ""
    left = "(−∞" if lo is None else (f"({lo:.10g}" if meta.get("lo_open") else f"[{lo:.10g}")
    right = "∞)" if hi is None else f"{hi:.10g}]"
    return f"{left}, {right}"


def build_options(cls: type[C], options: Mapping[str, Any], source: str) -> C:
    """Validate keyword ``options`` into the frozen dataclass ``cls`` (defaults for the rest).

    The same rules as scenario files (:func:`spec` metadata). A number field without bounds of its
    own must be positive: integers >= 1, floats > 0.

    Raises:
        ConfigError: ``"<source>: <field>: <what is allowed>"``, e.g.
            ``"planner nbo: horizon: expected an integer >= 1, got 0"``.
    """
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    values: dict[str, Any] = {}
    for key, value in options.items():
        if key not in fields:
            raise ConfigError(source, key, f"unknown option; allowed: {', '.join(fields)}")
        meta: Mapping[str, Any] = fields[key].metadata
        typ = hints[key]
        if "min" in meta:  # legacy spelling of an inclusive lower bound
            meta = {**meta, "lo": meta["min"]}
        if typ in (int, float) and meta.get("lo") is None and meta.get("hi") is None:
            meta = {**meta, "lo": 1 if typ is int else 0, "lo_open": typ is float}
        values[key] = _convert(typ, value, None, meta, source, key, key)
    return cls(**values)

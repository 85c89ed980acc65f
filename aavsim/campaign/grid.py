"""``aavsim campaign``: Monte Carlo comparisons and robustness sweeps, resumable and parallel.

A campaign is the grid ``worlds × sweep points × scenarios × planners × seeds`` with seeds
``0..runs−1`` shared by every planner and world, so planners and worlds are compared on the same
seeds (the episode seed fixes the world and sensor noise independently of the planner, see
:func:`aavsim.sim.episode.streams`).

Worlds (:mod:`aavsim.sim.factors`): each ``--fidelity`` preset (``both``: kinematic and mujoco)
with any of ``--vehicles``, ``--victims``, ``--sensing`` overriding its factor, or, with
``--preset fidelity-ladder``, the ladder's four rungs (paper world -> victims ``current`` ->
vehicles and victims ``mujoco`` -> sensing ``ray``); the report then gives each rung's change
paired by seed (:func:`aavsim.campaign.report.ladder`). The ladder combines with ``--sweep``
(e.g. a ``planner_model`` mismatch).

Sweep points:

- ``--sweep FIELD=v1,v2`` (repeatable): the Cartesian product of every swept field's values,
  each a dotted scenario field validated exactly like a scenario file before anything runs;
- ``--preset robustness``: one factor at a time from the scenario's own values (the union of
  one-field sweeps, not their product): river current ``river.c1_mps``, sensor noise
  ``sensor.target_sigma_m``, line-of-sight loss ``sensor.sink_prob``, vehicle mass
  ``physics.vehicle_mass_kg`` (mujoco vehicles only: kinematic vehicles have no mass) and
  model mismatch ``planner_model.river_c1_factor`` (the planner's river current off by ±30 %).

Durability: every finished episode is one CSV line written by this (parent) process and flushed
as it arrives (fsync'd at most a second later), so a SIGKILL loses at most the episodes in flight. Re-running the
same command on the same ``--out`` reads ``results.csv``, drops a torn last line, skips every
episode whose key (sweep values, scenario, planner, fidelity, vehicles, victims, sensing, seed)
is present and runs the rest. Summaries and plots are recomputed from the whole file at the end of each run. Sweep
values are keyed as the validated scenario holds them (``1`` and ``1.0`` of a float field are
one value). The folder is locked while a campaign runs on it, and its manifest refuses a resume
whose scenarios, planner options or limits changed (:mod:`aavsim.campaign.store`).

Processes: local workers die with the campaign however it ends (a parent-death signal), and
SIGTERM is handled like Ctrl-C (workers stopped, a local Ray shut down, outputs written; exit
143).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import hashlib
import itertools
import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aavsim.campaign import backends, timing
from aavsim.campaign.backends import EpisodeSpec, Row
from aavsim.campaign.store import (
    KEY_COLUMNS,
    RESULT_COLUMNS,
    ResultStore,
    csv_value,
    open_campaign_out,
    write_outputs,
)
from aavsim.config import (
    MAX_STEPS,
    Scenario,
    build_options,
    check_mujoco_limits,
    load_scenario,
    parse_value,
    scenario_to_dict,
    spec,
    with_overrides,
)
from aavsim.errors import AavsimError, ConfigError
from aavsim.sim.factors import LADDER, Factors, resolve

FIDELITY_CHOICES = ("kinematic", "mujoco", "both")
BACKENDS = ("local", "ray")

#: ``--preset`` name -> one-factor axes ``(field, values, vehicles it applies to)``.
PRESETS: dict[str, tuple[tuple[str, tuple[float, ...], tuple[str, ...]], ...]] = {
    "robustness": (
        ("river.c1_mps", (0.3, 0.6, 0.9, 1.2), ("kinematic", "mujoco")),
        ("sensor.target_sigma_m", (1.0, 3.0, 5.0), ("kinematic", "mujoco")),
        ("sensor.sink_prob", (0.0, 0.1, 0.3, 0.5), ("kinematic", "mujoco")),
        ("physics.vehicle_mass_kg", (1000.0, 1500.0, 2000.0), ("mujoco",)),
        ("planner_model.river_c1_factor", (0.7, 1.0, 1.3), ("kinematic", "mujoco")),
    ),
}
#: The preset that runs every episode on each rung of the fidelity ladder (:data:`LADDER`).
LADDER_PRESET = "fidelity-ladder"

SweepPoint = tuple[tuple[str, Any], ...]
#: Episodes one campaign may hold (each is a spec and a row in memory, about 2 kB together).
MAX_EPISODES = 1_000_000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``aavsim campaign`` options to ``parser``."""
    parser.add_argument("--scenarios", default="I,II,III",
                        help="comma-separated built-in names or TOML paths (default: I,II,III)")
    parser.add_argument("--planners", default="nbo,greedy",
                        help="comma-separated planner names (default: nbo,greedy)")
    parser.add_argument("--fidelity", choices=FIDELITY_CHOICES, default="kinematic",
                        help="preset of the true world; 'both' runs every episode at each "
                             "(default: kinematic)")
    parser.add_argument("--vehicles", default=None, metavar="KIND",
                        help="override the preset's vehicles: kinematic or mujoco")
    parser.add_argument("--victims", default=None, metavar="KIND",
                        help="override the preset's victims: paper, current or mujoco")
    parser.add_argument("--sensing", default=None, metavar="KIND",
                        help="override the preset's sensing: paper or ray")
    parser.add_argument("--runs", type=int, default=None,
                        help="seeds 0..RUNS-1, the same for every planner (default: 50)")
    parser.add_argument("--seeds", default=None, metavar="SEEDS",
                        help="these seeds instead of --runs: ranges and lists, e.g. 100-149 (held-out "
                             "seeds) or 0,3,7 or 0-9,20")
    parser.add_argument("--out", type=Path, default=Path("campaign"),
                        help="output directory; re-running on it resumes (default: ./campaign)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                        help="parallel episodes (default: the number of cores); "
                             "1 with the local backend runs in this process")
    parser.add_argument("--backend", choices=BACKENDS, default="local",
                        help="local processes or Ray (needs the 'ray' extra)")
    parser.add_argument("--ray-address", default=None, metavar="ADDRESS",
                        help="Ray cluster to join ('auto' or HOST:PORT); default: start a local Ray")
    parser.add_argument("--sweep", action="append", default=[], metavar="FIELD=V1,V2,...",
                        help="sweep a dotted scenario field (repeatable; the grid is the product)")
    parser.add_argument("--preset", choices=sorted([*PRESETS, LADDER_PRESET]), default=None,
                        help="robustness: built-in one-factor-at-a-time sweeps (current, sensor "
                             "noise, line-of-sight loss, vehicle mass (mujoco), model mismatch); "
                             f"{LADDER_PRESET}: every episode on each rung paper world -> victims "
                             "current -> + vehicles and victims mujoco -> + sensing ray "
                             "(combines with --sweep)")
    parser.add_argument("--max-steps", type=int, default=None,
                        help="episode limit override (default: each scenario's)")
    parser.add_argument("--planner-opt", action="append", default=[], metavar="PLANNER.KEY=VALUE",
                        help="an option of one planner's config, e.g. nbo.horizon=4 (repeatable)")
    parser.add_argument("--plugin", action="append", default=[], metavar="FILE.py|MODULE",
                        help="import a module that registers extra planners (repeatable)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


@dataclass(frozen=True)
class Campaign:
    """A validated campaign: its episodes and output layout."""

    specs: tuple[EpisodeSpec, ...]
    sweep_fields: tuple[str, ...]
    columns: tuple[str, ...]
    manifest: Mapping[str, Any]


@dataclass(frozen=True)
class CampaignConfig:
    """Everything a campaign is asked to do: the Python API's input (the CLI builds it from its
    options with :meth:`from_args`). Field names match the ``aavsim campaign`` options.

    Attributes:
        scenarios: comma-separated built-in names or TOML paths.
        planners: comma-separated planner names.
        fidelity: ``kinematic``, ``mujoco`` or ``both`` (presets of the three factors).
        vehicles, victims, sensing: override the presets' factor (``None``: the preset's).
        runs: seeds ``0..runs−1`` (``None``: 50, or the seeds of ``seeds``).
        seeds: the seeds as ranges and lists (``"100-149"``, ``"0,3,7"``), exclusive with ``runs``.
        out: output directory (re-running on it resumes).
        workers: parallel episodes.
        backend: ``local`` or ``ray``.
        ray_address: Ray cluster to join (``None``: start a local Ray).
        sweep: ``FIELD=V1,V2,...`` texts (the grid is their product).
        preset: ``robustness``, ``fidelity-ladder`` or ``None``.
        max_steps: episode limit override (``None``: each scenario's).
        planner_opt: ``PLANNER.KEY=VALUE`` texts.
        plugin: Python files or modules that register planners.
        quiet: no progress bar.
    """

    scenarios: str = spec("I,II,III")
    planners: str = spec("nbo,greedy")
    fidelity: str = spec("kinematic", choices=FIDELITY_CHOICES)
    vehicles: str | None = None
    victims: str | None = None
    sensing: str | None = None
    runs: int | None = spec(None, lo=1)
    seeds: str | None = None
    out: Path = Path("campaign")
    workers: int = spec(1, lo=1)
    backend: str = spec("local", choices=BACKENDS)
    ray_address: str | None = None
    sweep: tuple[str, ...] = ()
    preset: str | None = spec(None, choices=(*sorted(PRESETS), LADDER_PRESET))
    max_steps: int | None = spec(None, lo=1, hi=MAX_STEPS, why_hi="the episode history is held in memory")
    planner_opt: tuple[str, ...] = ()
    plugin: tuple[str, ...] = ()
    quiet: bool = False

    def seed_list(self) -> list[int]:
        """The campaign's seeds, ascending (``0..runs−1``, or ``seeds`` parsed: :func:`parse_seeds`)."""
        if self.seeds is not None:
            return parse_seeds(self.seeds)
        return list(range(DEFAULT_RUNS if self.runs is None else self.runs))

    def validated(self) -> CampaignConfig:
        """This configuration checked field by field like every option dataclass
        (:func:`aavsim.config.build_options`, source ``aavsim campaign``).

        Raises:
            ConfigError: ``"aavsim campaign: <field>: <what is allowed>"``.
        """
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return build_options(CampaignConfig, values, "aavsim campaign")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> CampaignConfig:
        """The configuration from parsed ``aavsim campaign`` options (see :func:`add_arguments`)."""
        values = {f.name: getattr(args, f.name) for f in dataclasses.fields(cls)}
        for name in ("sweep", "planner_opt", "plugin"):
            values[name] = tuple(values[name])
        return cls(**values)


#: Seeds 0..DEFAULT_RUNS−1 when neither ``--runs`` nor ``--seeds`` is given.
DEFAULT_RUNS = 50
#: Largest seed ``--seeds`` accepts (numpy's SeedSequence takes any non-negative integer; this
#: keeps a typo from asking for a range of billions).
MAX_SEED = 2**31 - 1


def parse_seeds(text: str) -> list[int]:
    """``"100-149"``, ``"0,3,7"`` or ``"0-9,20"`` -> the seeds, ascending and without repeats.

    Raises:
        ConfigError: ``"--seeds: <text>: expected ..."`` for anything else (a negative or
            reversed range, a non-integer, an empty list, more than ``MAX_EPISODES`` seeds).
    """
    allowed = ("expected seeds as N, A-B (A <= B) or a comma-separated list of them, integers in "
               f"[0, {MAX_SEED}] (e.g. 100-149 or 0,3,7)")
    seeds: set[int] = set()
    for part in (t.strip() for t in str(text).split(",")):
        lo, dash, hi = part.partition("-")
        try:
            a, b = int(lo), int(hi) if dash else int(lo)
        except ValueError:
            raise ConfigError("--seeds", str(text), allowed) from None
        if not 0 <= a <= b <= MAX_SEED or b - a >= MAX_EPISODES or len(seeds) + b - a >= MAX_EPISODES:
            raise ConfigError("--seeds", str(text), allowed)
        seeds.update(range(a, b + 1))
    return sorted(seeds)


def _split_list(text: str) -> list[str]:
    """Split on commas outside brackets (``[1,3],[2,4]`` is two values)."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += ch in "[{"
        depth -= ch in "]}"
        if ch == "," and depth == 0:
            parts.append(cur.strip())
            cur = ""
        else:
            cur += ch
    parts.append(cur.strip())
    return parts


def parse_sweep(text: str) -> tuple[str, list[Any]]:
    """``"river.c1_mps=0.3,0.6"`` -> ``("river.c1_mps", [0.3, 0.6])`` (values not yet checked).

    Raises:
        ConfigError: not of the form ``FIELD=V1,V2,...``.
    """
    fld, sep, values = text.partition("=")
    fld = fld.strip()
    items = _split_list(values) if sep else []
    if not fld or not items or any(v == "" for v in items):
        raise ConfigError("--sweep", text, "expected FIELD=V1,V2,... (e.g. river.c1_mps=0.3,0.6)")
    return fld, [parse_value(v) for v in items]


def _parse_planner_opts(items: Sequence[str], planners: Sequence[str]) -> dict[str, dict[str, Any]]:
    opts: dict[str, dict[str, Any]] = {p: {} for p in planners}
    for text in items:
        lhs, sep, value = text.partition("=")
        planner, dot, key = lhs.partition(".")
        if not sep or not dot or not key or not value:
            raise ConfigError("--planner-opt", text, "expected PLANNER.KEY=VALUE (e.g. nbo.horizon=4)")
        if planner not in opts:
            raise ConfigError("--planner-opt", text,
                              f"planner {planner!r} is not in --planners ({', '.join(planners)})")
        opts[planner][key.strip()] = parse_value(value.strip())
    return opts


def _sweep_points(config: CampaignConfig, vehicles: str) -> tuple[list[SweepPoint], str]:
    """The sweep points for worlds with ``vehicles`` (a preset's fields may need physics)."""
    preset = config.preset if config.preset in PRESETS else None
    if preset and config.sweep:
        raise ConfigError("--preset", preset, "cannot be combined with --sweep")
    if preset:
        points: list[SweepPoint] = [((f, v),) for f, values, kinds in PRESETS[preset]
                                    if vehicles in kinds for v in values]
        return points, f"--preset {preset}"
    axes = [parse_sweep(t) for t in config.sweep]
    fields = [f for f, _ in axes]
    dup = sorted({f for f in fields if fields.count(f) > 1})
    if dup:
        raise ConfigError("--sweep", dup[0], "swept twice; give all its values in one --sweep")
    n_points = math.prod(len(v) for _, v in axes)
    if n_points > MAX_EPISODES:
        sizes = " x ".join(str(len(v)) for _, v in axes)
        raise ConfigError("--sweep", ", ".join(fields), f"{n_points} sweep points ({sizes} values); "
                          f"at most {MAX_EPISODES} episodes fit in one campaign")
    return [tuple(zip(fields, combo, strict=True))
            for combo in itertools.product(*(v for _, v in axes))], "--sweep"


def _plain(value: Any) -> Any:
    """A validated field value as JSON data (dataclasses as tables, tuples as arrays)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return value


def _normalised(scenario: Scenario, point: SweepPoint) -> SweepPoint:
    """The point's values as the validated scenario holds them (``1`` -> ``1.0`` for a float
    field), so one episode has one key however its values were written."""
    out = []
    for dotted, _value in point:
        node: Any = scenario
        for part in dotted.split("."):
            node = getattr(node, part)
        out.append((dotted, _plain(node)))
    return tuple(out)


def scenario_hash(scenario: Scenario) -> str:
    """SHA-256 of the validated scenario's content (not its path): what its rows depend on."""
    text = json.dumps(scenario_to_dict(scenario), sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _check_size(config: CampaignConfig, n_points: int, n_scen: int, n_planners: int) -> None:
    n_seeds = len(config.seed_list())
    n = n_points * n_scen * n_planners * n_seeds
    if n > MAX_EPISODES:
        raise ConfigError("aavsim campaign", "grid",
                          f"{n} episodes ({n_points} sweep points x {n_scen} scenarios x "
                          f"{n_planners} planners x {n_seeds} runs); at most {MAX_EPISODES} fit "
                          "in one campaign (each is a row held in memory): lower --runs or split it")


def _check_options(config: CampaignConfig) -> None:
    """Rules across options (each option's own range is checked by :meth:`CampaignConfig.validated`)."""
    if config.ray_address is not None and config.backend != "ray":
        raise ConfigError("--ray-address", config.ray_address, "only with --backend ray")
    if config.seeds is not None and config.runs is not None:
        raise ConfigError("--seeds", config.seeds, "cannot be combined with --runs (--runs N is the seeds 0..N-1)")
    config.seed_list()  # a bad --seeds is one line before anything else
    if config.backend == "ray":
        backends.require_ray()


def campaign_worlds(config: CampaignConfig) -> tuple[Factors, ...]:
    """The true worlds the campaign runs every episode in: the fidelity ladder's rungs, or
    each ``--fidelity`` preset (``both``: kinematic and mujoco) with the factor overrides.

    Raises:
        ConfigError, UnknownNameError: an unknown factor, a combination that cannot exist, or a
            factor override given with the ladder (which sets every factor itself).
    """
    overrides = {"vehicles": config.vehicles, "victims": config.victims, "sensing": config.sensing}
    if config.preset == LADDER_PRESET:
        given = next((k for k, v in overrides.items() if v is not None), None)
        if given:
            raise ConfigError(f"--{given}", str(overrides[given]),
                              f"cannot be combined with --preset {LADDER_PRESET} (its rungs set "
                              "every factor)")
        return tuple(f for _, f in LADDER)
    presets = ["kinematic", "mujoco"] if config.fidelity == "both" else [config.fidelity]
    return tuple(dict.fromkeys(resolve(p, source="--", **overrides) for p in presets))


def _points(config: CampaignConfig, worlds: Sequence[Factors], scenarios: Mapping[str, Scenario],
            n_planners: int) -> tuple[dict[str, list[SweepPoint]], dict[tuple[str, str], Scenario]]:
    """Validated, normalised sweep points per kind of vehicles and the scenario of each
    (label, point)."""
    points_by_kind: dict[str, list[SweepPoint]] = {}
    checked: dict[tuple[str, str], Scenario] = {}  # (label, point as JSON): values may be lists
    raw = {kind: _sweep_points(config, kind) for kind in dict.fromkeys(w.vehicles for w in worlds)}
    _check_size(config, sum(len(raw[w.vehicles][0]) for w in worlds), len(scenarios), n_planners)
    for kind, (points, source) in raw.items():
        normal: dict[str, SweepPoint] = {}
        for label, scen in scenarios.items():
            for pt in points:
                swept = with_overrides(scen, dict(pt), source=source) if pt else scen
                npt = _normalised(swept, pt)
                normal.setdefault(json.dumps(npt), npt)
                checked.setdefault((label, json.dumps(npt)), swept)
        points_by_kind[kind] = list(normal.values())
    return points_by_kind, checked


def build_campaign(config: CampaignConfig) -> Campaign:
    """Validate every option and list the campaign's episodes; nothing runs, nothing is written.

    Raises:
        ConfigError, UnknownNameError: a bad scenario, planner, sweep field or value, option,
            factor or combination of factors, or a grid too large to hold.
    """
    from planners.base import make_planner

    config = config.validated()
    _check_options(config)
    plugins = tuple(str(Path(p).resolve()) if p.endswith(".py") else p for p in config.plugin)
    backends.load_plugins(plugins)
    scen_labels = list(dict.fromkeys(s for s in _split_list(config.scenarios) if s))
    planners = list(dict.fromkeys(p for p in _split_list(config.planners) if p))
    if not scen_labels:
        raise ConfigError("--scenarios", config.scenarios, "expected at least one scenario")
    if not planners:
        raise ConfigError("--planners", config.planners, "expected at least one planner")
    popts = _parse_planner_opts(config.planner_opt, planners)
    for p in planners:
        make_planner(p, **popts[p])
    worlds = campaign_worlds(config)
    scenarios: dict[str, Scenario] = {label: load_scenario(label) for label in scen_labels}
    if any(w.physics_scene for w in worlds):
        for scen in scenarios.values():
            check_mujoco_limits(scen)
    points_by_kind, checked = _points(config, worlds, scenarios, len(planners))
    sweep_fields = tuple(dict.fromkeys(f for pts in points_by_kind.values() for pt in pts for f, _ in pt))
    specs = []
    for w in worlds:
        for pt, label, planner, seed in itertools.product(points_by_kind[w.vehicles], scen_labels,
                                                          planners, config.seed_list()):
            values = dict(pt)
            key = (*(csv_value(values.get(f)) for f in sweep_fields), label, planner, w.fidelity,
                   w.vehicles, w.victims, w.sensing, str(seed))
            specs.append(EpisodeSpec(
                key=key, sweep=pt, scenario_label=label, scenario=checked[(label, json.dumps(pt))],
                planner=planner, fidelity=w.fidelity, seed=seed, max_steps=config.max_steps,
                planner_options=popts[planner], plugins=plugins, factors=w))
    sweep = {f: list(dict.fromkeys(json.dumps(v) for pts in points_by_kind.values() for pt in pts
                                   for g, v in pt if g == f)) for f in sweep_fields}
    manifest = {"max_steps": config.max_steps, "planner_options": {p: popts[p] for p in planners},
                "seeds": config.seed_list(),
                "scenarios": {label: scenario_hash(scen) for label, scen in scenarios.items()},
                "sweep": {f: [json.loads(v) for v in vals] for f, vals in sweep.items()},
                "factors": {w.label(): w.as_dict() for w in worlds}}
    columns = (*sweep_fields, *KEY_COLUMNS, *RESULT_COLUMNS)
    return Campaign(tuple(specs), sweep_fields, columns, manifest)


def _workers(config: CampaignConfig, n_todo: int) -> int:
    """``--workers`` capped at the episodes to run; a warning (once) above the CPU count."""
    cpus = os.cpu_count() or 1
    if config.workers > cpus:
        print(f"aavsim campaign: warning: --workers {config.workers} is more than the {cpus} CPUs "
              "of this machine; episodes will share them", file=sys.stderr)
    return max(1, min(config.workers, n_todo))


def _dispatch(config: CampaignConfig, todo: Sequence[EpisodeSpec], workers: int, on_row: backends.OnRow,
              ray: backends.RaySession | None) -> None:
    if not todo:
        return
    if ray is not None:
        backends.run_ray_tasks(todo, on_row, cancel=not ray.started)
    elif workers == 1:
        backends.run_serial(todo, on_row)
    else:
        backends.run_local(todo, workers, on_row, todo[0].plugins)


def run_campaign(config: CampaignConfig) -> dict[str, int]:
    """Validate, run the missing episodes, write the outputs.

    Order: validate everything (:func:`build_campaign`), join or start Ray, then lock and check
    ``--out`` (:func:`aavsim.campaign.store.open_campaign_out`); a refusal at any of these writes
    nothing.

    Returns:
        Counts: ``total``, ``skipped`` (already in results.csv), ``ran``, ``errors``.

    Raises:
        ConfigError, UnknownNameError: bad options, a refusing ``--out``, a failed write.
        KeyboardInterrupt: the rows finished so far are saved; the outputs are written first.
    """
    camp = build_campaign(config)
    timing.RECORD.mark("built")
    workers = _workers(config, len(camp.specs))
    ray = backends.RaySession(workers, config.ray_address) if config.backend == "ray" else None
    timing.RECORD.mark("backend_ready")
    try:
        with open_campaign_out(config.out, camp.manifest, camp.columns) as store:
            timing.RECORD.mark("opened")
            return _run_missing(config, camp, store, workers, ray)
    finally:
        if ray is not None:
            ray.close()


def _run_missing(config: CampaignConfig, camp: Campaign, store: ResultStore, workers: int,
                 ray: backends.RaySession | None) -> dict[str, int]:
    from tqdm import tqdm

    todo = [s for s in camp.specs if s.key not in store.rows]
    wanted = {s.key for s in camp.specs}
    done_before = len(camp.specs) - len(todo)
    failures = sum(1 for k, r in store.rows.items() if k in wanted and r["status"] != "ok")
    counts = {"total": len(camp.specs), "skipped": done_before, "ran": 0, "errors": 0}
    bar = tqdm(total=len(camp.specs), initial=done_before, file=sys.stderr, unit="ep",
               disable=config.quiet, dynamic_ncols=True, desc="campaign")
    bar.set_postfix(failures=failures)

    def on_row(row: Row) -> None:
        nonlocal failures
        t0 = time.perf_counter()
        timing.RECORD.add_episode(row.pop(backends.TIMING_KEY, None))
        stored = store.append(row)
        if stored is not None:
            counts["ran"] += 1
            if stored["status"] != "ok":
                failures += 1
                counts["errors"] += stored["status"] == "error"
            bar.update(1)
            bar.set_postfix(failures=failures)
        timing.RECORD.handle_s += time.perf_counter() - t0

    try:
        timing.RECORD.workers = min(workers, max(len(todo), 1))
        timing.RECORD.backend = config.backend
        timing.RECORD.mark("dispatch")
        _dispatch(config, todo, min(workers, max(len(todo), 1)), on_row, ray)
    except BaseException:
        bar.close()
        store.close()
        with contextlib.suppress(AavsimError):  # best effort: the first failure is the one to report
            write_outputs(config.out, list(store.rows.values()), camp.sweep_fields)
        raise
    timing.RECORD.mark("dispatched")
    bar.close()
    store.close()
    timing.RECORD.io = dict(store.io)
    store.rewrite_in_order([s.key for s in camp.specs])
    timing.RECORD.mark("rewritten")
    write_outputs(config.out, list(store.rows.values()), camp.sweep_fields)
    timing.RECORD.mark("outputs")
    return counts


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that the cleanup of an interrupt runs (the pool's
    workers are stopped, a local Ray is shut down, the outputs are written)."""


#: Set when this process got SIGTERM (Ray may re-raise the exception as a plain KeyboardInterrupt).
_SIGTERM_SEEN: list[bool] = []


def _on_sigterm(signum: int, frame: Any) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second TERM must not cut the cleanup short
    _SIGTERM_SEEN.append(True)
    raise _Terminated()


def main(config: CampaignConfig) -> int:
    """Entry point of ``aavsim campaign``; returns the exit code (130 on SIGINT, 143 on SIGTERM).

    Raises:
        AavsimError: bad options (the CLI prints one line and exits 2).
    """
    t0 = time.perf_counter()
    timing.reset().mark("main")
    in_main = threading.current_thread() is threading.main_thread()
    _SIGTERM_SEEN.clear()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main else None
    interrupted = (f"aavsim campaign: interrupted; finished episodes are in {config.out / 'results.csv'}; "
                   "re-run the same command to finish")
    try:
        counts = run_campaign(config)
    except KeyboardInterrupt as exc:
        print(interrupted, file=sys.stderr)
        return 143 if isinstance(exc, _Terminated) or _SIGTERM_SEEN else 130
    except Exception as exc:
        if not _SIGTERM_SEEN:
            raise
        # A library call cut short by the signal (e.g. inside Ray) may raise its own error on
        # the way out: the campaign was still stopped by SIGTERM, and its rows are saved.
        print(f"aavsim campaign: while stopping on SIGTERM: {type(exc).__name__}: {exc}", file=sys.stderr)
        print(interrupted, file=sys.stderr)
        return 143
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)
    md = (config.out / "summary.md").read_text(encoding="utf-8")
    print(md, end="")
    print(f"\n{counts['ran']} episodes run, {counts['skipped']} already done, "
          f"{counts['errors']} errors, in {time.perf_counter() - t0:.1f} s; outputs in {config.out}")
    timing.RECORD.mark("end")
    timing.RECORD.write()
    return 0

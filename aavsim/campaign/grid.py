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

Durability: every finished episode is one CSV line written by this (parent) process, flushed
and fsync'd as it arrives, so a SIGKILL loses at most the episodes in flight. Re-running the
same command on the same ``--out`` reads ``results.csv``, drops a torn last line, skips every
episode whose key (sweep values, scenario, planner, fidelity, vehicles, victims, sensing, seed)
is present and runs the rest. Summaries and plots are recomputed from the whole file at the end of each run.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import itertools
import json
import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from aavsim.campaign import backends, report
from aavsim.campaign.backends import PHYSICS_COLUMNS, EpisodeSpec, Row
from aavsim.config import Scenario, load_scenario, parse_value, with_overrides
from aavsim.errors import AavsimError, ConfigError
from aavsim.sim.factors import FACTOR_NAMES, LADDER, Factors, resolve

FIDELITY_CHOICES = ("kinematic", "mujoco", "both")
BACKENDS = ("local", "ray")
KEY_COLUMNS = ("scenario", "planner", "fidelity", *FACTOR_NAMES, "seed")
RESULT_COLUMNS = ("avg_rescue_time", "rescued", "n_targets", "steps", "planner_ms_median",
                  "wall_s", "status", "reason", *PHYSICS_COLUMNS)
#: Columns that differ between identical runs.
TIMING_COLUMNS = ("planner_ms_median", "wall_s")
STATUSES = ("ok", "failed", "error")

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
    parser.add_argument("--runs", type=int, default=50,
                        help="seeds 0..RUNS-1, the same for every planner (default: 50)")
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
class CampaignConfig:
    """Everything a campaign is asked to do: the Python API's input (the CLI builds it from its
    options with :meth:`from_args`). Field names match the ``aavsim campaign`` options.

    Attributes:
        scenarios: comma-separated built-in names or TOML paths.
        planners: comma-separated planner names.
        fidelity: ``kinematic``, ``mujoco`` or ``both`` (presets of the three factors).
        vehicles, victims, sensing: override the presets' factor (``None``: the preset's).
        runs: seeds ``0..runs−1``.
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

    scenarios: str = "I,II,III"
    planners: str = "nbo,greedy"
    fidelity: str = "kinematic"
    vehicles: str | None = None
    victims: str | None = None
    sensing: str | None = None
    runs: int = 50
    out: Path = Path("campaign")
    workers: int = 1
    backend: str = "local"
    ray_address: str | None = None
    sweep: tuple[str, ...] = ()
    preset: str | None = None
    max_steps: int | None = None
    planner_opt: tuple[str, ...] = ()
    plugin: tuple[str, ...] = ()
    quiet: bool = False

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> CampaignConfig:
        """The configuration from parsed ``aavsim campaign`` options (see :func:`add_arguments`)."""
        values = {f.name: getattr(args, f.name) for f in dataclasses.fields(cls)}
        for name in ("sweep", "planner_opt", "plugin"):
            values[name] = tuple(values[name])
        return cls(**values)


@dataclass(frozen=True)
class Campaign:
    """A validated campaign: its episodes and output layout."""

    specs: tuple[EpisodeSpec, ...]
    sweep_fields: tuple[str, ...]
    columns: tuple[str, ...]
    manifest: Mapping[str, Any]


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


def _csv_value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, str):
        return v.replace("\r", " ").replace("\n", " | ")
    return json.dumps(v)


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
    return [tuple(zip(fields, combo, strict=True))
            for combo in itertools.product(*(v for _, v in axes))], "--sweep"


def _check_mujoco() -> None:
    try:
        from aavsim.physics import MujocoTruth  # noqa: F401
    except ImportError as exc:
        raise AavsimError(f"--vehicles mujoco: the MuJoCo world is not available ({exc})") from None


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
        worlds = tuple(f for _, f in LADDER)
    else:
        presets = ["kinematic", "mujoco"] if config.fidelity == "both" else [config.fidelity]
        worlds = tuple(dict.fromkeys(resolve(p, source="--", **overrides) for p in presets))
    if any(w.physics_scene for w in worlds):
        _check_mujoco()
    return worlds


def _validated_planners(config: CampaignConfig) -> tuple[list[str], dict[str, dict[str, Any]]]:
    from planners.base import make_planner

    planners = [p for p in _split_list(config.planners) if p]
    if not planners:
        raise ConfigError("--planners", config.planners, "expected at least one planner")
    popts = _parse_planner_opts(config.planner_opt, planners)
    for p in planners:
        make_planner(p, **popts[p])
    return planners, popts


def _check_numbers(config: CampaignConfig) -> None:
    if config.runs < 1:
        raise ConfigError("--runs", str(config.runs), "expected an integer >= 1")
    if config.workers < 1:
        raise ConfigError("--workers", str(config.workers), "expected an integer >= 1")
    if config.max_steps is not None and config.max_steps < 1:
        raise ConfigError("--max-steps", str(config.max_steps), "expected an integer >= 1")
    if config.ray_address is not None and config.backend != "ray":
        raise ConfigError("--ray-address", config.ray_address, "only with --backend ray")


def build_campaign(config: CampaignConfig) -> Campaign:
    """Validate every option and list the campaign's episodes; nothing runs, nothing is written.

    Raises:
        ConfigError, UnknownNameError: a bad scenario, planner, sweep field or value, option,
            factor or combination of factors.
    """
    _check_numbers(config)
    if config.backend == "ray":
        backends.require_ray()
    plugins = tuple(str(Path(p).resolve()) if p.endswith(".py") else p for p in config.plugin)
    backends.load_plugins(plugins)
    scen_labels = [s for s in _split_list(config.scenarios) if s]
    if not scen_labels:
        raise ConfigError("--scenarios", config.scenarios, "expected at least one scenario")
    planners, popts = _validated_planners(config)
    worlds = campaign_worlds(config)
    scenarios: dict[str, Scenario] = {label: load_scenario(label) for label in scen_labels}
    points_by_world: dict[Factors, list[SweepPoint]] = {}
    checked: dict[tuple[str, str], Scenario] = {}  # (label, point as JSON): values may be lists
    for w in worlds:
        points, source = _sweep_points(config, w.vehicles)
        points_by_world[w] = points
        for label, scen in scenarios.items():
            for pt in points:
                ck = (label, json.dumps(pt))
                if ck not in checked:
                    checked[ck] = with_overrides(scen, dict(pt), source=source) if pt else scen
    sweep_fields = tuple(dict.fromkeys(f for pts in points_by_world.values() for pt in pts for f, _ in pt))
    specs = []
    for w in worlds:
        for pt, label, planner, seed in itertools.product(points_by_world[w], scen_labels, planners,
                                                          range(config.runs)):
            values = dict(pt)
            key = (*(_csv_value(values.get(f)) for f in sweep_fields), label, planner, w.fidelity,
                   w.vehicles, w.victims, w.sensing, str(seed))
            specs.append(EpisodeSpec(
                key=key, sweep=pt, scenario_label=label, scenario=checked[(label, json.dumps(pt))],
                planner=planner, fidelity=w.fidelity, seed=seed, max_steps=config.max_steps,
                planner_options=popts[planner], plugins=plugins, factors=w))
    manifest = {"max_steps": config.max_steps, "planner_options": {p: popts[p] for p in planners}}
    columns = (*sweep_fields, *KEY_COLUMNS, *RESULT_COLUMNS)
    return Campaign(tuple(specs), sweep_fields, columns, manifest)


class ResultStore:
    """``results.csv``: read what exists (dropping a torn last line), append rows durably."""

    def __init__(self, out: Path, columns: Sequence[str]) -> None:
        self.path = out / "results.csv"
        self.columns = tuple(columns)
        self.key_columns = tuple(c for c in self.columns if c not in RESULT_COLUMNS)
        self.rows: dict[tuple[str, ...], dict[str, str]] = {}
        self.dropped_torn = False
        self._file: IO[str] | None = None

    def key_of(self, row: Mapping[str, str]) -> tuple[str, ...]:
        return tuple(row[c] for c in self.key_columns)

    def open(self) -> None:
        """Load existing rows and open for appending (writing the header to a new file).

        Raises:
            ConfigError: the existing file has other columns (a different sweep).
        """
        if self.path.exists():
            data = self.path.read_bytes()
            if data and not data.endswith(b"\n"):
                # A SIGKILL mid-write leaves a partial last line: cut it off.
                cut = data.rfind(b"\n") + 1
                with self.path.open("r+b") as f:
                    f.truncate(cut)
                    f.flush()
                    os.fsync(f.fileno())
                self.dropped_torn = True
                data = data[:cut]
            text = data.decode("utf-8")
            if text:
                reader = csv.reader(io.StringIO(text))
                header = tuple(next(reader))
                if header != self.columns:
                    raise ConfigError(f"--out {self.path.parent}", "results.csv",
                                      f"has columns {', '.join(header)}; this campaign writes "
                                      f"{', '.join(self.columns)}; use another --out")
                for fields in reader:
                    if len(fields) != len(self.columns):
                        continue
                    row = dict(zip(self.columns, fields, strict=True))
                    if row["status"] in STATUSES:
                        self.rows.setdefault(self.key_of(row), row)
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._file = self.path.open("a", encoding="utf-8", newline="")
        if new:
            self._write_line(self.columns)

    def _write_line(self, fields: Sequence[str]) -> None:
        assert self._file is not None
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(fields)
        self._file.write(buf.getvalue())  # one write per row: a crash tears at most this line
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: Row) -> dict[str, str] | None:
        """Write one finished episode; returns the stored row, or ``None`` if already present."""
        text = {c: _csv_value(row.get(c)) for c in self.columns}
        key = self.key_of(text)
        if key in self.rows:
            return None
        self._write_line([text[c] for c in self.columns])
        self.rows[key] = text
        return text

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def _check_manifest(out: Path, manifest: Mapping[str, Any]) -> None:
    """Refuse to mix results made with other settings into ``out``; record the settings.

    ``max_steps`` must match, and so must the options of every planner both runs use; a planner
    new to ``out`` is added to its record (so a campaign can grow by a planner or by seeds).
    """
    path = out / "campaign.json"
    new = json.loads(json.dumps(manifest))
    if not path.exists():
        _write_atomic(path, json.dumps(new, indent=2) + "\n")
        return
    old = json.loads(path.read_text(encoding="utf-8"))
    old_opts, new_opts = old.get("planner_options", {}), new["planner_options"]
    clash = old.get("max_steps") != new["max_steps"] or any(
        old_opts[p] != o for p, o in new_opts.items() if p in old_opts)
    if clash:
        raise ConfigError(f"--out {out}", "campaign.json",
                          f"was run with {json.dumps(old)}; this run has {json.dumps(new)}; "
                          "use another --out")
    if set(new_opts) - set(old_opts):
        merged = {**old, "planner_options": {**old_opts, **new_opts}}
        _write_atomic(path, json.dumps(merged, indent=2) + "\n")


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def write_outputs(out: Path, rows: Sequence[Mapping[str, str]], sweep_fields: Sequence[str]) -> str:
    """Write ``summary.json``, ``summary.md`` and the plots; return the markdown."""
    cells = report.summarise(rows, sweep_fields)
    steps = report.ladder(rows, sweep_fields)
    md = report.summary_markdown(cells, sweep_fields) + report.ladder_markdown(steps, sweep_fields)
    summary: dict[str, Any] = {"episodes": len(rows), "sweep_fields": list(sweep_fields), "cells": cells}
    if steps:
        summary["ladder"] = steps
    _write_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    _write_atomic(out / "summary.md", md)
    if rows:
        report.plot_cdfs(rows, out, pooled_over_sweep=bool(sweep_fields))
        if sweep_fields:
            report.plot_sweeps(rows, sweep_fields, out)
        if steps:
            report.plot_ladder(steps, out, sweep_fields)
    return md


def run_campaign(config: CampaignConfig) -> dict[str, int]:
    """Validate, run the missing episodes, write the outputs.

    Returns:
        Counts: ``total``, ``skipped`` (already in results.csv), ``ran``, ``errors``.

    Raises:
        ConfigError, UnknownNameError: bad options (before anything is written).
        KeyboardInterrupt: the rows finished so far are saved; the outputs are written first.
    """
    from tqdm import tqdm

    camp = build_campaign(config)
    out: Path = config.out
    out.mkdir(parents=True, exist_ok=True)
    _check_manifest(out, camp.manifest)
    store = ResultStore(out, camp.columns)
    store.open()
    try:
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
            stored = store.append(row)
            if stored is None:
                return
            counts["ran"] += 1
            if stored["status"] != "ok":
                failures += 1
                counts["errors"] += stored["status"] == "error"
            bar.update(1)
            bar.set_postfix(failures=failures)

        try:
            if not todo:
                pass
            elif config.backend == "ray":
                backends.run_ray(todo, config.workers, on_row, config.ray_address,
                                 todo[0].plugins)
            elif config.workers == 1:
                backends.run_serial(todo, on_row)
            else:
                backends.run_local(todo, config.workers, on_row, todo[0].plugins)
        finally:
            bar.close()
            store.close()
            write_outputs(out, list(store.rows.values()), camp.sweep_fields)
    finally:
        store.close()
    return counts


def main(config: CampaignConfig) -> int:
    """Entry point of ``aavsim campaign``; returns the exit code (130 when interrupted).

    Raises:
        AavsimError: bad options (the CLI prints one line and exits 2).
    """
    t0 = time.perf_counter()
    try:
        counts = run_campaign(config)
    except KeyboardInterrupt:
        print(f"aavsim campaign: interrupted; finished episodes are in {config.out / 'results.csv'}; "
              "re-run the same command to finish", file=sys.stderr)
        return 130
    md = (config.out / "summary.md").read_text(encoding="utf-8")
    print(md, end="")
    print(f"\n{counts['ran']} episodes run, {counts['skipped']} already done, "
          f"{counts['errors']} errors, in {time.perf_counter() - t0:.1f} s; outputs in {config.out}")
    return 0


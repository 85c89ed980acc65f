"""The ``aavsim`` command line: ``run``, ``scenarios``, ``planners``, ``view``, ``terrain``, ``campaign``.

Every :class:`~aavsim.errors.AavsimError`, every command-line mistake (unknown option, bad
number, unknown command) and every refusal of the operating system (:class:`OSError`: a full
disk, a read-only folder) ends the program with exactly one line ``aavsim: error: <message>`` on
stderr and exit code 2; anything else is a bug and keeps its traceback.

Heavy modules (the episode runner, matplotlib, MuJoCo, Rerun, the renderer, campaigns) are
imported inside the command that needs them, so ``aavsim scenarios`` and argument errors stay
fast and a missing optional part only affects the command that uses it.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import shutil
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from aavsim.config import MAX_STEPS
from aavsim.errors import AavsimError, ConfigError, UnknownNameError

PROG = "aavsim"


class _UsageError(Exception):
    """An argparse error, turned into one line and exit code 2 by :func:`main`."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises instead of printing the usage block and exiting."""

    def error(self, message: str) -> NoReturn:
        raise _UsageError(message)


def _int_at_least(lo: int) -> Callable[[str], int]:
    """An argparse ``type`` accepting integers >= ``lo``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {lo}, got {text!r}") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"expected an integer >= {lo}, got {text!r}")
        return value

    parse.__name__ = f"integer >= {lo}"
    return parse


def _int_in(lo: int, hi: int, why: str) -> Callable[[str], int]:
    """An argparse ``type`` accepting integers in [lo, hi]; ``why`` names the upper limit."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = lo - 1
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"expected an integer in [{lo}, {hi}] ({why}), got {text!r}")
        return value

    parse.__name__ = f"integer in [{lo}, {hi}]"
    return parse


_NONNEG = _int_at_least(0)
_POSITIVE = _int_at_least(1)
#: Largest video frame side (pixels): the offscreen framebuffer limit of common GL drivers.
MAX_FRAME_PX = 8192
#: Most video frames per second of simulated time.
MAX_FPS = 240
#: NBO's rollouts hold samples × horizon controls per vehicle–target pair.
MAX_HORIZON = 100
MAX_SAMPLES = 10_000
#: Files of one run: a folder holding any of them holds a previous run.
RUN_FILES = ("summary.json", "trajectories.png", "episode.rrd", "episode.mp4")
#: Files that mark a campaign folder, never written into by ``aavsim run``.
CAMPAIGN_FILES = ("campaign.json", "results.csv", "campaign.lock")


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("episode")
    g.add_argument("--scenario", default="I",
                   help="built-in scenario name (see `aavsim scenarios`) or a path to a scenario .toml "
                        "(default: I)")
    g.add_argument("--planner", default="nbo", help="planner name, see `aavsim planners` "
                                                    "(default: nbo)")
    g.add_argument("--fidelity", default="mujoco",
                   help="preset of the true world: kinematic (vehicles kinematic, victims paper, "
                        "sensing paper) or mujoco (mujoco, mujoco, ray) (default: mujoco)")
    g.add_argument("--vehicles", default=None, metavar="KIND",
                   help="override the preset's vehicles: kinematic (eqs 19-21) or mujoco (physics)")
    g.add_argument("--victims", default=None, metavar="KIND",
                   help="override the preset's victims: paper (eq 5), current (carried by the "
                        "true current + turbulence) or mujoco (floating bodies)")
    g.add_argument("--sensing", default=None, metavar="KIND",
                   help="override the preset's sensing: paper (sinking only) or ray (+ terrain "
                        "line of sight)")
    g.add_argument("--seed", type=_NONNEG, default=0, help="fixes every random draw (default: 0)")
    g.add_argument("--max-steps", type=_int_in(1, MAX_STEPS, "the episode history is held in memory"),
                   default=None, metavar="N",
                   help="stop after N steps (default: the scenario's episode.max_steps)")
    g.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default: runs/<scenario>-<planner>-<fidelity>-s<seed>); "
                        "one holding a previous run is refused without --overwrite")
    g.add_argument("--overwrite", action="store_true",
                   help="replace a previous run in --out (its files are removed first)")
    g.add_argument("--json", action="store_true",
                   help="print the summary JSON on stdout instead of the human summary")
    pl = p.add_argument_group("planner options (passed to the planner only when given)")
    pl.add_argument("--horizon", type=_int_in(1, MAX_HORIZON, "rollout memory"), default=None,
                    metavar="H",
                    help="planning horizon in steps (NBO; default 6)")
    pl.add_argument("--samples", type=_int_in(1, MAX_SAMPLES, "rollout memory"), default=None,
                    metavar="N",
                    help="candidate samples per optimisation (planner-specific)")
    rr = p.add_argument_group("Rerun log (episode.rrd)")
    rr.add_argument("--no-rerun", action="store_true", help="do not write episode.rrd")
    rr.add_argument("--rerun-spawn", action="store_true",
                    help="also stream to a newly spawned Rerun viewer")
    rr.add_argument("--rerun-connect", default=None, metavar="ADDR",
                    help="also stream to a running Rerun viewer at ADDR")
    vid = p.add_argument_group("video (episode.mp4)")
    vid.add_argument("--video", action=argparse.BooleanOptionalAction, default=None,
                     help="render episode.mp4 offscreen (default: on at mujoco fidelity, off at "
                          "kinematic)")
    vid.add_argument("--camera", default="chase",
                     help="chase (follows the vehicles), top, or a MuJoCo camera name "
                          "(default: chase)")
    frame = _int_in(1, MAX_FRAME_PX, "the offscreen renderer's framebuffer limit")
    vid.add_argument("--width", type=frame, default=1280, help="pixels (default: 1280)")
    vid.add_argument("--height", type=frame, default=720, help="pixels (default: 720)")
    vid.add_argument("--fps", type=_int_in(1, MAX_FPS, "frames per second of simulated time"),
                     default=20,
                     help="frames per second of simulated time (default: 20)")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("aavsim")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


def _add_calibrate_parser(sub: Any) -> None:
    """``aavsim calibrate``'s arguments."""
    cal = sub.add_parser("calibrate", help="fit the planner's vehicle model to the MuJoCo vehicle",
                         description="Drive the scenario's MuJoCo vehicle through seeded manoeuvres (on "
                                     "land, afloat, across the river), fit the planner's kinematic model "
                                     "(eqs 19-21) by least squares on its prediction error over the planning "
                                     "horizon, and report each parameter with its 95%% interval and the "
                                     "position and heading errors before and after, on manoeuvres and NBO "
                                     "episodes the fit did not use. --out writes the [planner_model] table "
                                     "a scenario file can carry; the true world is unchanged.")
    cal.add_argument("--scenario", required=True, metavar="SCENARIO",
                     help="built-in scenario name or a scenario .toml")
    cal.add_argument("--out", type=Path, metavar="FILE.toml", help="write the [planner_model] table here")
    cal.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    cal.add_argument("--seed", type=_int_in(0, 2**63 - 1, "a seed"), default=0,
                     help="the manoeuvres' seed; the held-out ones use seed+1 (default: 0)")
    cal.add_argument("--json", action="store_true", help="print the parameters and errors as JSON")
    cal.set_defaults(func=cmd_calibrate)


def build_parser(argv: Sequence[str] = ()) -> argparse.ArgumentParser:
    """The argument parser. ``argv`` decides whether the campaign options are loaded."""
    parser = _Parser(prog=PROG, description="Autonomous amphibious vehicles rescuing flood "
                                            "victims: NBO vs greedy guidance, kinematic or "
                                            "MuJoCo physics.")
    parser.add_argument("--version", action="version", version=f"{PROG} {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    run = sub.add_parser("run", help="run one episode and write its outputs",
                         description="Run one episode; writes summary.json, trajectories.png, "
                                     "episode.rrd and (mujoco) episode.mp4 into --out.")
    _add_run_arguments(run)
    run.set_defaults(func=cmd_run)

    sc = sub.add_parser("scenarios", help="list the built-in scenarios")
    sc.set_defaults(func=cmd_scenarios)

    pls = sub.add_parser("planners", help="list the registered planners")
    pls.set_defaults(func=cmd_planners)

    view = sub.add_parser("view", help="open a run's episode.rrd in the Rerun viewer")
    view.add_argument("dir", type=Path, metavar="DIR", help="a run's output folder")
    view.add_argument("--web", action="store_true",
                      help="serve Rerun's web viewer on localhost and print its address")
    port = _int_in(1, 65535, "a TCP port")
    view.add_argument("--port", type=port, default=9090,
                      help="--web: HTTP port of the web viewer (default: 9090)")
    view.add_argument("--grpc-port", type=port, default=9876,
                      help="--web: port of the viewer's gRPC log server (default: 9876)")
    view.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                      help="address the viewer listens on (default: 127.0.0.1, this machine only; "
                           "0.0.0.0 for every interface)")
    view.set_defaults(func=cmd_view)

    ter = sub.add_parser("terrain", help="write a scenario's terrain as a GeoTIFF and its river as GeoJSON",
                         description="Write the scenario's terrain grid (sampled every physics."
                                     "heightfield_cell_m) as a float64 GeoTIFF, north up, pixel centres "
                                     "on the grid's nodes, in the scenario's (p, q) metres, and the river's "
                                     "centreline as GeoJSON beside it (same name, .geojson). A scenario "
                                     "with [terrain] kind = \"heightmap\", file = the GeoTIFF and [river] "
                                     "centreline_file = the GeoJSON reads back the same world.")
    ter.add_argument("scenario", metavar="SCENARIO", help="built-in scenario name or a scenario .toml")
    ter.add_argument("--out", type=Path, required=True, metavar="FILE.tif", help="the GeoTIFF to write")
    ter.add_argument("--overwrite", action="store_true", help="replace FILE.tif and its .geojson")
    ter.set_defaults(func=cmd_terrain)

    _add_calibrate_parser(sub)

    camp = sub.add_parser("campaign", help="many episodes: Monte Carlo and robustness sweeps",
                          description="Run a grid of scenarios x planners x seeds (x sweeps).")
    camp.set_defaults(func=cmd_campaign)
    if list(argv)[:1] == ["campaign"]:  # import the campaign package only when it is used
        from aavsim import campaign

        campaign.add_arguments(camp)
    return parser


def _factors(args: argparse.Namespace) -> Any:
    """The true world's :class:`~aavsim.sim.factors.Factors` from ``--fidelity`` and overrides."""
    from aavsim.sim.factors import resolve

    return resolve(args.fidelity, vehicles=args.vehicles, victims=args.victims,
                   sensing=args.sensing, source="--")


def _default_out(args: argparse.Namespace, scenario_label: str) -> Path:
    factors = _factors(args)
    world = factors.fidelity if factors.fidelity != "custom" else factors.label().replace("/", "-")
    return Path("runs") / f"{scenario_label}-{args.planner}-{world}-s{args.seed}"


def _planner_options(args: argparse.Namespace) -> dict[str, Any]:
    opts: dict[str, Any] = {}
    if args.horizon is not None:
        opts["horizon"] = args.horizon
    if args.samples is not None:
        opts["samples"] = args.samples
    return opts


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def cmd_run(args: argparse.Namespace) -> int:
    """``aavsim run``: one episode, its summary and its files.

    Returns:
        0, or 1 when the episode ran but failed (e.g. the physics diverged); its summary and
        plot are written either way.
    """
    from aavsim.config import builtin_scenario_names, check_mujoco_limits, load_scenario
    from planners.base import make_planner, planner_names

    _factors(args)  # refuses an unknown preset or factor, or a combination that cannot exist
    names = planner_names()
    if args.planner not in names:
        raise UnknownNameError("planner", args.planner, names)
    scenario = load_scenario(args.scenario)
    opts = _planner_options(args)
    try:
        planner = make_planner(args.planner, **opts)
    except TypeError as exc:
        given = ", ".join(f"--{k}" for k in opts)
        raise ConfigError(f"--planner {args.planner}", given or "options",
                          f"not accepted by this planner ({exc})") from None

    if _factors(args).physics_scene:
        check_mujoco_limits(scenario)
    label = args.scenario if args.scenario in builtin_scenario_names() else Path(args.scenario).stem
    out: Path = args.out if args.out is not None else _default_out(args, label)
    previous = _check_run_out(out, args.overwrite)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError("--out", str(out), f"cannot create the folder ({exc.strerror})") from None
    try:
        return _run_into(args, scenario, planner, out, previous)
    except AavsimError:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # refused before anything was written: leave no empty folder behind
        raise


def _check_run_out(out: Path, overwrite: bool) -> list[Path]:
    """Refuse an ``--out`` that is a file, a campaign, or (without ``--overwrite``) a previous
    run; returns the previous run's files (removed later, once the episode is about to start).

    Raises:
        ConfigError: one line naming what is in the way.
    """
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", str(out), "is a file; give a folder")
    if not out.is_dir():
        return []
    campaign = [name for name in CAMPAIGN_FILES if (out / name).exists()]
    if campaign:
        raise ConfigError("--out", str(out), f"holds a campaign ({campaign[0]}); `aavsim run` does not "
                          "write into a campaign folder, give another --out")
    previous = [out / name for name in RUN_FILES if (out / name).exists() or (out / name).is_symlink()]
    if previous and not overwrite:
        raise ConfigError("--out", str(out), f"holds a previous run ({', '.join(p.name for p in previous)}); "
                          "give another --out or add --overwrite to replace it")
    if not os.access(out, os.W_OK):
        raise ConfigError("--out", str(out), "is not writable")
    return previous


def _observers(args: argparse.Namespace, out: Path) -> tuple[list[Any], list[Path]]:
    """The video and Rerun recorders asked for, each checked (GL, viewers) before any episode."""
    factors = _factors(args)
    video = args.video if args.video is not None else factors.physics_scene
    observers: list[Any] = []
    files: list[Path] = [out / "summary.json", out / "trajectories.png"]
    if video:  # first: the recorder most likely to refuse (no GL)
        from aavsim.output.video import VideoRecorder

        mp4 = out / "episode.mp4"
        observers.append(VideoRecorder(mp4, camera=args.camera, width=args.width,
                                       height=args.height, fps=args.fps))
        files.append(mp4)
    live = args.rerun_spawn or args.rerun_connect is not None
    if not args.no_rerun or live:
        from aavsim.output.recorder import RerunRecorder

        rrd = None if args.no_rerun else out / "episode.rrd"
        observers.append(RerunRecorder(rrd, spawn=args.rerun_spawn, connect=args.rerun_connect))
        if rrd is not None:
            files.append(rrd)
    return observers, files


def _run_into(args: argparse.Namespace, scenario: Any, planner: Any, out: Path,
              previous: Sequence[Path]) -> int:
    observers, files = _observers(args, out)
    for path in previous:  # --overwrite: nothing of the old run stays beside the new one
        try:
            path.unlink()
        except OSError as exc:
            raise ConfigError("--out", str(out), f"cannot remove {path.name} of the previous run "
                              f"({exc.strerror})") from None

    from aavsim.output.plots import plot_trajectories
    from aavsim.sim.episode import run_episode

    if sys.stderr.isatty():  # a live bar on a terminal; nothing in logs and pipes
        observers.append(_progress_bar(args.max_steps or scenario.episode.max_steps))
    try:
        result = run_episode(scenario, planner, _factors(args), args.seed, observers=observers,
                             max_steps=args.max_steps)
    except RuntimeError as exc:  # Rerun's file writer stops when the disk is full
        if "File-writer" not in str(exc):
            raise
        free = shutil.disk_usage(out).free
        why = "No space left on device" if free < 1 << 20 else "the Rerun file writer stopped"
        raise ConfigError(f"--out {out}", "episode.rrd", f"cannot be written ({why})") from None
    summary = result.summary()
    text = json.dumps(summary, indent=2, default=_json_default)
    path = out / "summary.json"
    try:
        path.write_text(text + "\n", encoding="utf-8")
        path = out / "trajectories.png"
        plot_trajectories(result, scenario, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            path.unlink()  # no truncated file left behind
        raise ConfigError(f"--out {out}", path.name, f"cannot be written ({exc.strerror})") from None
    if args.json:
        print(text)
    else:
        print(_human_summary(summary, result, [f for f in files if f.exists()]))
    return 0 if result.status == "ok" else 1


def _progress_bar(total_steps: int) -> Any:
    """An episode observer showing a tqdm bar on stderr: steps done, victims rescued."""
    from tqdm import tqdm

    from aavsim.sim.episode import Observer

    class ProgressBar(Observer):
        def on_start(self, start: Any) -> None:
            self.bar = tqdm(total=total_steps, desc=f"{start.scenario.name} {start.planner} {start.fidelity}",
                            unit="step", file=sys.stderr, leave=False, dynamic_ncols=True,
                            mininterval=0.0)  # a step takes milliseconds: show each one

        def on_step(self, record: Any, truth: Any) -> None:
            self.bar.update(1)
            self.bar.set_postfix(rescued=int((record.rescued_by >= 0).sum()), refresh=False)

        def on_end(self, result: Any) -> None:
            self.close()

        def close(self) -> None:
            bar = getattr(self, "bar", None)
            if bar is not None:
                bar.close()
                self.bar = None

    return ProgressBar()


def _human_summary(summary: dict[str, Any], result: Any, files: list[Path]) -> str:
    world = summary["fidelity"]
    if world == "custom":
        world += f" (vehicles {summary['vehicles']}, victims {summary['victims']}, sensing " \
                 f"{summary['sensing']})"
    lines = [f"scenario {summary['scenario']} | planner {summary['planner']} | fidelity "
             f"{world} | seed {summary['seed']}"]
    by_target = {pt["target"]: pt for pt in result.rescue_points}
    for j, t in enumerate(summary["rescue_times"]):
        if t is not None:
            lines.append(f"  target {j}: rescued at step {t} by vehicle {by_target[j]['vehicle']}")
        elif j in summary.get("lost", []):
            lines.append(f"  target {j}: lost off the map (counts as {result.max_steps})")
        else:
            lines.append(f"  target {j}: not rescued (counts as {result.max_steps})")
    lines.append(f"average rescue time {summary['avg_rescue_time']:.1f} steps; rescued "
                 f"{summary['rescued']}/{summary['n_targets']} in {summary['steps']} steps")
    ms = summary["planner_ms"]
    if ms["median"] is not None:
        lines.append(f"planner {ms['median']:.2f} ms/step median, {ms['p95']:.2f} ms p95; "
                     f"wall {summary['wall_s']:.1f} s")
    status = summary["status"]
    lines.append(f"status {status}" + (f": {summary['reason']}" if summary.get("reason") else ""))
    lines.append("wrote " + ", ".join(str(f) for f in files))
    return "\n".join(lines)


def cmd_scenarios(args: argparse.Namespace) -> int:
    """``aavsim scenarios``: the built-in scenarios with their sizes."""
    from aavsim.config import builtin_scenario_header, builtin_scenario_names

    rows = [builtin_scenario_header(n) for n in builtin_scenario_names()]
    width = max(len(s.name) for s in rows)
    for s in rows:
        print(f"{s.name:<{width}}  {s.n_vehicles} vehicles, {s.n_targets} targets  "
              f"{s.description}")
    print("(or --scenario PATH.toml: a file overriding these defaults, see docs/scenarios.md)")
    return 0


def cmd_planners(args: argparse.Namespace) -> int:
    """``aavsim planners``: registered planner names and their one-line descriptions."""
    import dataclasses

    from planners.base import make_planner, planner_names

    for name in planner_names():
        try:
            planner = make_planner(name)
        except (TypeError, AavsimError):  # a plug-in planner that needs options
            print(name)
            continue
        doc = (type(planner).__doc__ or "").strip()
        headline = re.split(r"[;\n]|\.\s", doc, maxsplit=1)[0].rstrip(".")
        print(f"{name:<8}  {headline}".rstrip())
        config = getattr(planner, "config", None)
        if dataclasses.is_dataclass(config) and not isinstance(config, type):
            opts = ", ".join(f"{f.name}={getattr(config, f.name)!r}"
                             for f in dataclasses.fields(config))
            print(f"{'':<8}  options (defaults): {opts}")
    return 0


def cmd_terrain(args: argparse.Namespace) -> int:
    """``aavsim terrain SCENARIO --out dem.tif``: the scenario's terrain and river, as files."""
    from aavsim.config import load_scenario
    from aavsim.worldgrid import terrain_grid

    out: Path = args.out
    if out.suffix.lower() not in (".tif", ".tiff"):
        raise ConfigError("--out", str(out), "expected a GeoTIFF path ending in .tif or .tiff")
    line = out.with_suffix(".geojson")
    for path in (out, line):
        if path.exists() and not args.overwrite:
            raise ConfigError("--out", str(path), "exists; give --overwrite to replace it")
    if not out.parent.is_dir():
        raise ConfigError("--out", str(out), f"no such folder {str(out.parent)!r}")
    grid = terrain_grid(load_scenario(args.scenario))
    from aavsim import terrain_io

    terrain_io.write_geotiff(out, grid.p_nodes, grid.q_nodes, grid.z)
    terrain_io.write_centreline_geojson(line, grid.centreline_m)
    ny, nx = grid.shape
    print(f"wrote {out} ({nx} x {ny} nodes every {grid.cell_m:g} m, p {grid.p_nodes[0]:g}..{grid.p_nodes[-1]:g} m, "
          f"q {grid.q_nodes[0]:g}..{grid.q_nodes[-1]:g} m) and {line} ({len(grid.centreline_m)} stations)")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    """``aavsim calibrate --scenario S``: the planner's vehicle model fitted to the MuJoCo vehicle."""
    from aavsim.config import load_scenario

    out: Path | None = args.out
    if out is not None:
        if out.suffix.lower() != ".toml":
            raise ConfigError("--out", str(out), "expected a path ending in .toml")
        if out.exists() and not args.overwrite:
            raise ConfigError("--out", str(out), "exists; give --overwrite to replace it")
        if not out.parent.is_dir():
            raise ConfigError("--out", str(out), f"no such folder {str(out.parent)!r}")
    scenario = load_scenario(args.scenario)
    from aavsim import calibrate

    say = None if args.json else print
    result = calibrate.calibrate(scenario, args.seed, progress=say)
    if out is not None:
        out.write_text(calibrate.table_toml(result), encoding="utf-8")
    if args.json:
        print(json.dumps(result.as_json(), indent=2, default=_json_default))
    else:
        print(calibrate.report(result))
        if out is not None:
            print(f"wrote {out}: paste it into a scenario file (or append it) to plan with the fitted model")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    """``aavsim view DIR``: open the run's Rerun log."""
    if not args.dir.is_dir():
        raise ConfigError(str(args.dir), "DIR", "no such run folder (give an `aavsim run --out`)")
    from aavsim.output.viewer import view

    return int(view(args.dir, web=args.web, web_port=args.port, grpc_port=args.grpc_port,
                    bind=args.bind))


def cmd_campaign(args: argparse.Namespace) -> int:
    """``aavsim campaign``: handed to :func:`aavsim.campaign.main`."""
    from aavsim import campaign

    return int(campaign.main(campaign.CampaignConfig.from_args(args)))


def _exit_now(code: int) -> None:
    """End this process at once, without the interpreter's teardown.

    Used by the ``aavsim`` command after a campaign, whose files are closed and workers (and
    Ray) stopped by then: freeing what it loaded (compiled kernels, MuJoCo, SciPy, matplotlib)
    took 0.2–0.5 s, up to a tenth of a 300-episode kinematic campaign's wall time.
    """
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(code)


def _one_line(message: object) -> str:
    return re.sub(r"\s*\n\s*", " ", str(message)).strip()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``aavsim`` console script; returns the exit code.

    Rerun's own log lines (its Rust logger) are off unless ``RUST_LOG`` asks for them: every
    failure they would report reaches the user as this program's one error line.
    """
    os.environ.setdefault("RUST_LOG", "off")
    args_list = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser(args_list)
        args = parser.parse_args(args_list)
        code = int(args.func(args))
        if argv is None and args.func is cmd_campaign:
            _exit_now(code)
        return code
    except (_UsageError, AavsimError) as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # the machine said no (disk full, permissions): not a bug, one line
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"{PROG}: error: {where}{_one_line(exc.strerror or exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130

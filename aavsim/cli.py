"""The ``aavsim`` command line: ``run``, ``scenarios``, ``planners``, ``view``, ``campaign``.

Every :class:`~aavsim.errors.AavsimError` and every command-line mistake (unknown option, bad
number, unknown command) ends the program with exactly one line ``aavsim: error: <message>`` on
stderr and exit code 2; anything else is a bug and keeps its traceback.

Heavy modules (the episode runner, matplotlib, MuJoCo, Rerun, the renderer, campaigns) are
imported inside the command that needs them, so ``aavsim scenarios`` and argument errors stay
fast and a missing optional part only affects the command that uses it.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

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


_NONNEG = _int_at_least(0)
_POSITIVE = _int_at_least(1)


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("episode")
    g.add_argument("--scenario", default="I",
                   help="built-in scenario name (I, II, III) or a path to a scenario .toml "
                        "(default: I)")
    g.add_argument("--planner", default="nbo", help="planner name, see `aavsim planners` "
                                                    "(default: nbo)")
    g.add_argument("--fidelity", default="mujoco",
                   help="kinematic (the paper's model) or mujoco (physics) (default: mujoco)")
    g.add_argument("--seed", type=_NONNEG, default=0, help="fixes every random draw (default: 0)")
    g.add_argument("--max-steps", type=_POSITIVE, default=None, metavar="N",
                   help="stop after N steps (default: the scenario's episode.max_steps)")
    g.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default: runs/<scenario>-<planner>-<fidelity>-s<seed>)")
    g.add_argument("--json", action="store_true",
                   help="print the summary JSON on stdout instead of the human summary")
    pl = p.add_argument_group("planner options (passed to the planner only when given)")
    pl.add_argument("--horizon", type=_POSITIVE, default=None, metavar="H",
                    help="planning horizon in steps (NBO; default 6)")
    pl.add_argument("--samples", type=_POSITIVE, default=None, metavar="N",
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
    vid.add_argument("--width", type=_POSITIVE, default=1280, help="pixels (default: 1280)")
    vid.add_argument("--height", type=_POSITIVE, default=720, help="pixels (default: 720)")
    vid.add_argument("--fps", type=_POSITIVE, default=20,
                     help="frames per second of simulated time (default: 20)")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("aavsim")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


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
    view.set_defaults(func=cmd_view)

    camp = sub.add_parser("campaign", help="many episodes: Monte Carlo and robustness sweeps",
                          description="Run a grid of scenarios x planners x seeds (x sweeps).")
    camp.set_defaults(func=cmd_campaign)
    if list(argv)[:1] == ["campaign"]:  # import the campaign package only when it is used
        from aavsim import campaign

        campaign.add_arguments(camp)
    return parser


def _default_out(args: argparse.Namespace, scenario_label: str) -> Path:
    return Path("runs") / f"{scenario_label}-{args.planner}-{args.fidelity}-s{args.seed}"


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
    from aavsim.config import builtin_scenario_names, load_scenario
    from aavsim.sim.truth import FIDELITIES
    from planners.base import make_planner, planner_names

    if args.fidelity not in FIDELITIES:
        raise UnknownNameError("fidelity", args.fidelity, FIDELITIES)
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

    label = args.scenario if args.scenario in builtin_scenario_names() else Path(args.scenario).stem
    out: Path = args.out if args.out is not None else _default_out(args, label)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError("--out", str(out), f"cannot create the folder ({exc.strerror})") from None
    try:
        return _run_into(args, scenario, planner, out)
    except AavsimError:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # refused before anything was written: leave no empty folder behind
        raise


def _run_into(args: argparse.Namespace, scenario: Any, planner: Any, out: Path) -> int:
    video = args.video if args.video is not None else args.fidelity == "mujoco"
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

    from aavsim.output.plots import plot_trajectories
    from aavsim.sim.episode import run_episode

    if sys.stderr.isatty():  # a live bar on a terminal; nothing in logs and pipes
        observers.append(_progress_bar(args.max_steps or scenario.episode.max_steps))
    result = run_episode(scenario, planner, args.fidelity, args.seed, observers=observers,
                         max_steps=args.max_steps)
    summary = result.summary()
    text = json.dumps(summary, indent=2, default=_json_default)
    (out / "summary.json").write_text(text + "\n", encoding="utf-8")
    plot_trajectories(result, scenario, out / "trajectories.png")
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
                            unit="step", file=sys.stderr, leave=False, dynamic_ncols=True)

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
    lines = [f"scenario {summary['scenario']} | planner {summary['planner']} | fidelity "
             f"{summary['fidelity']} | seed {summary['seed']}"]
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
    from aavsim.config import builtin_scenario_names, load_scenario

    rows = [load_scenario(n) for n in builtin_scenario_names()]
    width = max(len(s.name) for s in rows)
    for s in rows:
        print(f"{s.name:<{width}}  {s.n_vehicles} vehicles, {s.n_targets} targets  "
              f"{s.description}")
    print("(or --scenario PATH.toml: a file overriding these defaults, see README)")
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


def cmd_view(args: argparse.Namespace) -> int:
    """``aavsim view DIR``: open the run's Rerun log."""
    if not args.dir.is_dir():
        raise ConfigError(str(args.dir), "DIR", "no such run folder (give an `aavsim run --out`)")
    from aavsim.output.viewer import view

    return int(view(args.dir, web=args.web))


def cmd_campaign(args: argparse.Namespace) -> int:
    """``aavsim campaign``: handed to :func:`aavsim.campaign.main`."""
    from aavsim import campaign

    return int(campaign.main(args))


def _one_line(message: object) -> str:
    return re.sub(r"\s*\n\s*", " ", str(message)).strip()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``aavsim`` console script; returns the exit code."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser(args_list)
        args = parser.parse_args(args_list)
        return int(args.func(args))
    except (_UsageError, AavsimError) as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130

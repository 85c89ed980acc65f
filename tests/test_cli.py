"""The ``aavsim`` command line as a user drives it (subprocesses, like a shell)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from aavsim import cli
from aavsim.sim.episode import TIMING_KEYS

# Kinematic, greedy, no Rerun/video: the fast configuration of every episode test here.
FAST = ("--fidelity", "kinematic", "--planner", "greedy", "--no-rerun", "--no-video")


def aavsim(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "aavsim", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=120, env={**os.environ, "PYTHONWARNINGS": "ignore"})


def aavsim_here(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """The same command line in this process (exit code, stdout, stderr): no start-up cost."""
    code = cli.main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_one_line_error(proc: subprocess.CompletedProcess[str], message: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert lines == [f"aavsim: error: {message}"]
    assert proc.stdout == ""


@pytest.mark.parametrize(("args", "message"), [
    (("run", "--planner", "foo"), "unknown planner 'foo'; allowed: greedy, nbo, nbo-decentralised, nbo-primitives"),
    (("run", "--fidelity", "fast"), "unknown fidelity 'fast'; allowed: kinematic, mujoco"),
    (("run", "--scenario", "IV"),
     "unknown scenario 'IV'; allowed: I, II, III, floodplain, heightmap, meander, <path to a .toml file>"),
    (("run", "--scenario", "missing.toml"), "missing.toml: <file>: no such file"),
    (("run", "--seed", "abc"), "argument --seed: expected an integer >= 0, got 'abc'"),
    (("run", "--seed", "-1"), "argument --seed: expected an integer >= 0, got '-1'"),
    (("run", "--max-steps", "0"), "argument --max-steps: expected an integer in [1, 100000] (the "
                                  "episode history is held in memory), got '0'"),
    (("run", "--width", "wide"), "argument --width: expected an integer in [1, 8192] (the offscreen "
                                 "renderer's framebuffer limit), got 'wide'"),
    (("run", "--bogus"), "unrecognized arguments: --bogus"),
    (("frobnicate",), "argument COMMAND: invalid choice: 'frobnicate' (choose from 'run', "
                      "'scenarios', 'planners', 'view', 'terrain', 'calibrate', 'campaign')"),
    ((), "the following arguments are required: COMMAND"),
    (("run", *FAST, "--horizon", "3"),
     "planner greedy: horizon: unknown option; allowed: grid_accel, grid_steer, refine_levels, "
     "refine_points, sweeps"),
    (("view", "no-such-run"), "no-such-run: DIR: no such run folder (give an `aavsim run --out`)"),
])
def test_errors_are_one_line_with_exit_code_2(tmp_path: Path, args: tuple[str, ...],
                                              message: str) -> None:
    assert_one_line_error(aavsim(*args, cwd=tmp_path), message)
    assert not (tmp_path / "runs").exists()  # nothing written before the inputs are valid


def test_campaign_options_and_errors_go_through_the_same_error_path(tmp_path: Path) -> None:
    proc = aavsim("campaign", "--runs", "abc", cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.splitlines()) == 1
    assert proc.stderr.startswith("aavsim: error: argument --runs: ")
    proc = aavsim("campaign", "--scenarios", "IV", "--out", str(tmp_path / "c"), cwd=tmp_path)
    assert_one_line_error(
        proc, "unknown scenario 'IV'; allowed: I, II, III, floodplain, heightmap, meander, <path to a .toml file>")


def test_scenario_file_error_names_file_field_and_allowed(tmp_path: Path) -> None:
    (tmp_path / "flood.toml").write_text("[river]\nc1_mps = -0.5\n", encoding="utf-8")
    proc = aavsim("run", *FAST, "--scenario", "flood.toml", cwd=tmp_path)
    assert_one_line_error(proc, "flood.toml: river.c1_mps: expected a number >= 0 and <= 20, got -0.5")
    (tmp_path / "bad.toml").write_text("[river\n", encoding="utf-8")
    proc = aavsim("run", *FAST, "--scenario", "bad.toml", cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1
    assert proc.stderr.startswith("aavsim: error: bad.toml: <toml>: not valid TOML (")


def test_scenarios_lists_the_builtins_with_their_sizes() -> None:
    proc = aavsim("scenarios")
    assert proc.returncode == 0, proc.stderr
    rows = [line.split() for line in proc.stdout.splitlines()[:3]]
    assert [(r[0], r[1], r[3]) for r in rows] == [("I", "2", "2"), ("II", "2", "2"),
                                                  ("III", "3", "3")]
    assert "opposite banks" in proc.stdout


def test_planners_lists_the_registered_planners() -> None:
    # A subprocess: other tests register throw-away planners in this process's registry.
    proc = aavsim("planners")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    names = [line.split()[0] for line in out.splitlines() if not line.startswith(" ")]
    assert names == ["greedy", "nbo", "nbo-decentralised", "nbo-primitives"]
    assert "horizon=6" in out  # the NBO default of docs/DESIGN.md, settable by --horizon


# Scenario I's full episode is the --json test below.
@pytest.mark.parametrize("scenario", ["II", "III"])
def test_full_greedy_episode_writes_summary_and_plot(tmp_path: Path, scenario: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code, stdout, _ = aavsim_here(capsys, "run", *FAST, "--scenario", scenario, "--out", str(out))
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["scenario"], summary["planner"], summary["fidelity"]) == (
        scenario, "greedy", "kinematic")
    assert summary["status"] == "ok" and summary["reason"] is None
    n = len(summary["rescue_times"])
    assert n == summary["n_targets"] == int(scenario.count("I"))
    # Ran to the end: every target rescued or lost past the south edge, or the limit reached.
    assert summary["rescued"] + len(summary["lost"]) == n or summary["steps"] == 300
    assert (out / "trajectories.png").stat().st_size > 20_000
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectories.png"]
    for j, t in enumerate(summary["rescue_times"]):
        assert (f"target {j}: rescued at step {t}" if t is not None
                else f"target {j}: ") in stdout
    assert f"average rescue time {summary['avg_rescue_time']:.1f} steps" in stdout


def test_json_output_parses_and_the_same_seed_gives_the_same_summary(tmp_path: Path) -> None:
    runs = []
    for name in ("a", "b"):
        proc = aavsim("run", *FAST, "--scenario", "I", "--seed", "3", "--json",
                      "--out", str(tmp_path / name))
        assert proc.returncode == 0, proc.stderr
        printed = json.loads(proc.stdout)
        assert printed == json.loads((tmp_path / name / "summary.json").read_text())
        assert (tmp_path / name / "trajectories.png").is_file()
        runs.append(printed)
    assert runs[0]["seed"] == 3 and runs[0]["status"] == "ok"
    assert runs[0]["rescued"] + len(runs[0]["lost"]) == 2 or runs[0]["steps"] == 300
    for key in ("scenario", "planner", "fidelity", "seed", "status", "reason", "steps",
                "n_targets", "rescued", "rescue_times", "avg_rescue_time", "planner_ms",
                "wall_s"):
        assert key in runs[0]
    strip = [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in runs]
    assert strip[0] == strip[1]


def test_default_output_folder_and_no_video_at_kinematic(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    code, stdout, _ = aavsim_here(capsys, "run", "--fidelity", "kinematic", "--planner", "greedy",
                                  "--no-rerun", "--max-steps", "5", "--seed", "2")
    assert code == 0
    out = tmp_path / "runs" / "I-greedy-kinematic-s2"
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectories.png"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] <= 5
    assert f"wrote {Path('runs/I-greedy-kinematic-s2/summary.json')}" in stdout


def test_planner_options_reach_the_planner(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    import planners.base

    seen: list[tuple[str, dict[str, object]]] = []
    real = planners.base.make_planner

    def spy(name: str, **opts: object) -> object:
        seen.append((name, opts))
        return real(name, **opts)

    monkeypatch.setattr(planners.base, "make_planner", spy)
    code, _, err = aavsim_here(capsys, "run", *FAST, "--planner", "nbo", "--horizon", "0")
    assert (code, err) == (2, "aavsim: error: argument --horizon: expected an integer in [1, 100] "
                              "(rollout memory), got '0'\n")
    code, stdout, _ = aavsim_here(capsys, "run", *FAST, "--planner", "nbo", "--horizon", "3",
                                  "--samples", "16", "--max-steps", "2", "--json",
                                  "--out", str(tmp_path / "o"))
    assert code == 0 and json.loads(stdout)["planner"] == "nbo"
    code, _, _ = aavsim_here(capsys, "run", *FAST, "--max-steps", "1", "--out", str(tmp_path / "g"))
    assert code == 0
    # Given options are passed; absent ones are not (the planner keeps its own defaults).
    assert seen == [("nbo", {"horizon": 3, "samples": 16}), ("greedy", {})]


def test_a_failed_episode_still_writes_its_summary_and_exits_1(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import dataclasses

    import aavsim.sim.episode as episode

    real = episode.run_episode

    def diverging(*args: object, **kwargs: object) -> episode.EpisodeResult:
        result = real(*args, **kwargs)  # type: ignore[arg-type]
        return dataclasses.replace(result, status="failed", reason="PhysicsError: bad QACC")

    monkeypatch.setattr(episode, "run_episode", diverging)
    out = tmp_path / "failed"
    assert cli.main(["run", *FAST, "--max-steps", "3", "--out", str(out)]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["status"], summary["reason"]) == ("failed", "PhysicsError: bad QACC")
    assert (out / "trajectories.png").is_file()
    assert "status failed: PhysicsError: bad QACC" in capsys.readouterr().out


def test_video_at_kinematic_fidelity_is_refused_before_anything_is_written(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "kin"
    code, stdout, err = aavsim_here(capsys, "run", "--fidelity", "kinematic", "--planner",
                                    "greedy", "--no-rerun", "--video", "--out", str(out))
    assert code == 2 and stdout == ""
    assert len(err.splitlines()) == 1 and err.startswith("aavsim: error: ")
    assert "kinematic" in err
    assert not out.exists()


def test_run_shows_a_progress_bar_only_on_a_terminal(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    import io

    code, _, err = aavsim_here(capsys, "run", *FAST, "--max-steps", "4", "--out", str(tmp_path / "a"))
    assert code == 0 and err == ""  # not a terminal: no bar, no \r in logs

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    term = Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    assert cli.main(["run", *FAST, "--max-steps", "4", "--out", str(tmp_path / "b")]) == 0
    shown = term.getvalue()
    assert "I greedy kinematic" in shown and "/4 [" in shown and "step" in shown

"""A campaign folder never mixes, duplicates or loses rows.

One test per way results used to get mixed: an edited scenario, two campaigns at once, sweep
values written two ways, ``aavsim run`` over a previous run, a refused command that edited the
manifest, a conflicting duplicate row and two scenarios with one file stem; plus a full disk
(a file-size limit on the process) and a later resume that recovers every finished row.
Kinematic fidelity, short episodes.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest
from zero_planner import zero_planner_source

from aavsim.campaign import grid as campaign
from aavsim.campaign import store
from aavsim.errors import ConfigError

STILL = zero_planner_source("still", 'float(os.environ.get("AAVSIM_TEST_SLEEP_S", "0"))')
BASE = ["--planners", "greedy", "--runs", "2", "--max-steps", "8", "--workers", "1", "--quiet"]


@pytest.fixture(scope="module")
def plugin(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("plugin") / "store_test_planners.py"
    path.write_text(STILL, encoding="utf-8")
    return path


def _config(*argv: str | Path) -> campaign.CampaignConfig:
    parser = argparse.ArgumentParser()
    campaign.add_arguments(parser)
    return campaign.CampaignConfig.from_args(parser.parse_args([str(a) for a in argv]))


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _results(out: Path) -> list[tuple[str, ...]]:
    """Rows without the timing columns, sorted."""
    return sorted(tuple(v for k, v in r.items() if k not in store.TIMING_COLUMNS) for r in _rows(out))


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _cli(*argv: str | Path, cwd: Path, env: dict[str, str] | None = None,
         preexec: object = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "aavsim", *map(str, argv)], cwd=cwd, capture_output=True,
                          text=True, timeout=180, env={**os.environ, **(env or {})},
                          preexec_fn=preexec)  # type: ignore[arg-type]


def test_resume_after_editing_a_scenario_is_refused_naming_it(tmp_path: Path) -> None:
    scen = tmp_path / "mut.toml"
    scen.write_text("[river]\nc1_mps = 0.6\n", encoding="utf-8")
    out = tmp_path / "c"
    argv = ["--scenarios", scen, *BASE, "--out", out]
    assert campaign.main(_config(*argv)) == 0
    scen.write_text("[river]\nc1_mps = 1.2\n", encoding="utf-8")
    before = _files(out)
    with pytest.raises(ConfigError) as err:
        campaign.main(_config(*argv, "--runs", "4"))
    old = store.read_manifest(out)["scenarios"][str(scen)]  # type: ignore[index]
    assert str(err.value).startswith(f'--out {out}: campaign.json: scenario {scen} (its content hash) '
                                     f'changed since its rows were made (was "{old}", now "')
    assert _files(out) == before  # nothing written
    scen.write_text("[river]\nc1_mps = 0.6\n", encoding="utf-8")  # the same world again: resumes
    assert campaign.main(_config(*argv, "--runs", "4")) == 0
    assert sorted(r["seed"] for r in _rows(out)) == ["0", "1", "2", "3"]


def test_a_second_campaign_on_the_same_folder_is_refused_naming_the_holder(
        tmp_path: Path, plugin: Path) -> None:
    out = tmp_path / "c"
    argv = ["campaign", "--scenarios", "I,II", "--planners", "still", "--runs", "3", "--max-steps", "20",
            "--workers", "1", "--quiet", "--plugin", plugin, "--out", out]
    first = subprocess.Popen([sys.executable, "-m", "aavsim", *map(str, argv)], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True,
                             env={**os.environ, "AAVSIM_TEST_SLEEP_S": "0.05"})
    lock = out / store.LOCK_NAME
    deadline = time.monotonic() + 60
    while not (lock.exists() and lock.read_text().strip()) and time.monotonic() < deadline:
        time.sleep(0.05)
    second = _cli(*argv, cwd=tmp_path)
    assert first.wait(timeout=120) == 0, first.stderr.read() if first.stderr else ""
    assert second.returncode == 2
    assert second.stderr.splitlines() == [
        f"aavsim: error: --out {out}: campaign.lock: another campaign (process {first.pid}) is running "
        "on this folder; wait for it to finish or use another --out"]
    rows = _rows(out)
    assert len(rows) == 6 and len({(r["scenario"], r["seed"]) for r in rows}) == 6  # written once each
    assert not lock.exists()  # released


def test_a_stale_lock_of_a_killed_campaign_is_taken_over(tmp_path: Path) -> None:
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    out = tmp_path / "c"
    out.mkdir()
    (out / store.LOCK_NAME).write_text(dead.stdout, encoding="utf-8")
    proc = _cli("campaign", "--scenarios", "I", *BASE, "--out", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines() == [
        f"aavsim campaign: took over the lock of process {dead.stdout.strip()}, which is no longer running"]
    assert len(_rows(out)) == 2


def test_sweep_values_are_keyed_normalised(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c"
    argv = ["--scenarios", "I", *BASE, "--out", out]
    assert campaign.main(_config(*argv, "--sweep", "sensor.target_sigma_m=1,3")) == 0
    cells = json.loads((out / "summary.json").read_text())["cells"]
    capsys.readouterr()
    assert campaign.main(_config(*argv, "--sweep", "sensor.target_sigma_m=1.0,3.0")) == 0
    assert "0 episodes run, 4 already done" in capsys.readouterr().out
    assert sorted({r["sensor.target_sigma_m"] for r in _rows(out)}) == ["1.0", "3.0"]
    assert len(_rows(out)) == 4
    assert json.loads((out / "summary.json").read_text())["cells"] == cells
    assert store.read_manifest(out)["sweep"] == {"sensor.target_sigma_m": [1.0, 3.0]}  # type: ignore[index]


def test_run_into_a_previous_run_needs_overwrite_which_removes_the_old_files(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from aavsim import cli

    out = tmp_path / "r"
    run = ["run", "--fidelity", "kinematic", "--planner", "greedy", "--max-steps", "3", "--out", str(out)]
    assert cli.main(run) == 0
    assert sorted(p.name for p in out.iterdir()) == ["episode.rrd", "summary.json", "trajectories.png"]
    old = _files(out)
    capsys.readouterr()
    assert cli.main([*run, "--no-rerun", "--seed", "1"]) == 2
    assert "holds a previous run (summary.json, trajectories.png, episode.rrd)" in capsys.readouterr().err
    assert _files(out) == old
    assert cli.main([*run, "--no-rerun", "--seed", "1", "--overwrite"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectories.png"]  # no stale .rrd
    assert json.loads((out / "summary.json").read_text())["seed"] == 1


def test_a_refused_command_leaves_the_manifest_as_it_was(tmp_path: Path, plugin: Path) -> None:
    out = tmp_path / "c"
    base = ["--scenarios", "I", "--runs", "1", "--max-steps", "5", "--workers", "1", "--quiet",
            "--plugin", plugin, "--out", out]
    assert campaign.main(_config(*base, "--planners", "greedy")) == 0
    before = _files(out)
    with pytest.raises(ConfigError, match="the swept fields changed"):  # a new planner, and a sweep
        campaign.main(_config(*base, "--planners", "still", "--planner-opt", "still.k=1",
                              "--sweep", "river.c1_mps=0.3"))
    assert _files(out) == before
    # Had the refused run recorded still's options, this valid command would be refused.
    assert campaign.main(_config(*base, "--planners", "still", "--planner-opt", "still.k=2")) == 0
    assert store.read_manifest(out)["planner_options"] == {"greedy": {}, "still": {"k": 2}}  # type: ignore[index]


def test_an_identical_duplicate_row_is_kept_once(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c"
    argv = ["--scenarios", "I", *BASE, "--out", out]
    assert campaign.main(_config(*argv)) == 0
    path = out / "results.csv"
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    timing = lines[1].rstrip("\n").split(",")
    timing[lines[0].split(",").index("wall_s")] = "99.0"  # the same result at another wall time
    path.write_text("".join([*lines, ",".join(timing)]) + "\n", encoding="utf-8")
    capsys.readouterr()
    assert campaign.main(_config(*argv)) == 0
    assert "0 episodes run, 2 already done" in capsys.readouterr().out
    assert json.loads((out / "summary.json").read_text())["episodes"] == 2


def test_scenarios_with_one_file_stem_get_their_own_cdf(tmp_path: Path) -> None:
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / "x.toml").write_text("[river]\nc1_mps = 0.5\n", encoding="utf-8")
    out = tmp_path / "c"
    os.chdir(tmp_path)
    try:
        assert campaign.main(_config("--scenarios", "a/x.toml,b/x.toml", *BASE, "--out", out)) == 0
    finally:
        os.chdir("/")
    assert sorted(p.name for p in out.glob("cdf_*.png")) == ["cdf_a_x.toml.png", "cdf_b_x.toml.png"]


def _limit_file_size(limit: int) -> object:
    def preexec() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))  # writes past it fail (EFBIG)
    return preexec


def test_a_full_disk_is_one_line_and_a_resume_recovers_every_finished_row(tmp_path: Path) -> None:
    out = tmp_path / "c"
    argv = ["campaign", "--scenarios", "I,II", "--planners", "greedy", "--runs", "8", "--max-steps", "5",
            "--workers", "1", "--quiet", "--out", out]
    ref = tmp_path / "ref"
    assert _cli(*argv[:-1], ref, cwd=tmp_path).returncode == 0
    # A file-size limit between the manifest and the whole results file: results.csv fills up.
    results = (ref / "results.csv").read_bytes()
    limit = max((ref / "campaign.json").stat().st_size + 1, results.index(b"\n") + 1 + 2 * 60)
    assert limit < len(results) - 120
    proc = _cli(*argv, cwd=tmp_path, preexec=_limit_file_size(limit))
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"aavsim: error: --out {out}: results.csv: cannot be "
                                                   "written (File too large); the ")
    assert lines[0].endswith("episodes finished before it are saved: re-run the same command to finish")
    saved = len(_rows(out)) if (out / "results.csv").read_bytes().endswith(b"\n") else None
    assert saved is None or 0 < saved < 16
    proc = _cli(*argv, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert _results(out) == _results(ref)  # every row once, the same as one uninterrupted run


def test_a_full_disk_during_a_run_is_one_line_without_a_truncated_file(tmp_path: Path) -> None:
    out = tmp_path / "r"
    proc = _cli("run", "--fidelity", "kinematic", "--planner", "greedy", "--max-steps", "3", "--no-rerun",
                "--out", out, cwd=tmp_path, preexec=_limit_file_size(4096))
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        f"aavsim: error: --out {out}: trajectories.png: cannot be written (File too large)"]
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]


def test_results_are_rewritten_in_grid_order_once_the_campaign_ends(tmp_path: Path) -> None:
    from aavsim.campaign import grid
    from aavsim.campaign.store import ResultStore

    out = tmp_path / "c"
    config = grid.CampaignConfig(scenarios="I,II", planners="greedy", runs=3, out=out, workers=2,
                                 max_steps=3, quiet=True)
    assert grid.main(config) == 0
    camp = grid.build_campaign(config)
    store = ResultStore(out, camp.columns)
    store.load()
    assert list(store.rows) == [s.key for s in camp.specs]
    text = (out / "results.csv").read_text(encoding="utf-8").splitlines()
    assert [line.split(",")[0] for line in text[1:]] == ["I", "I", "I", "II", "II", "II"]
    # Rows that arrived in another order are put back in grid order, and nothing else changes.
    keys = [s.key for s in camp.specs]
    store.rewrite_in_order(keys[::-1])
    assert (out / "results.csv").read_text(encoding="utf-8").splitlines()[1:] == text[1:][::-1]
    store.rewrite_in_order(keys)
    assert (out / "results.csv").read_text(encoding="utf-8").splitlines() == text

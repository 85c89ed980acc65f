"""Hostile input: every refusal is exit 2, exactly one stderr line ``aavsim: error: ...``, and
nothing on disk changes (a refused command writes nothing).

Each case is a command line (``{tmp}`` is the test's folder, also the working directory), an
optional setup that prepares the folder (files, a busy port), and the exact message. The disk
check compares every path, its type and its bytes before and after the command.

The table covers the faults a hostile user tried (mixed results, bad folders, unreadable
results, values that pass a type check but break later, viewers that are not there) and the
mistakes that were already handled (typos, bad numbers, bad scenario files), so that none of
them regresses.
"""

from __future__ import annotations

import hashlib
import os
import socket
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

Setup = Callable[[Path], Any]
HEADER = ("scenario,planner,fidelity,vehicles,victims,sensing,seed,avg_rescue_time,rescued,n_targets,"
          "steps,planner_ms_median,wall_s,status,reason,peak_contact_force_N,peak_accel_mps2,"
          "peak_accel_no_collision_mps2,peak_accel_window_mps2,vehicle_contacts,peak_vehicle_contact_force_N,physics_warnings,"
          "hidden_by_terrain,pairs_hidden_by_terrain\n")
ROW = "I,greedy,kinematic,kinematic,paper,paper,0,12.5,2,2,13,1.0,0.5,ok,,,,,,,,,,\n"
CAMP = ("campaign", "--scenarios", "I", "--planners", "greedy", "--runs", "1", "--max-steps", "5",
        "--workers", "1", "--quiet", "--out", "{tmp}/c")
RUN = ("run", "--fidelity", "kinematic", "--planner", "greedy", "--max-steps", "3", "--no-rerun")
RR = "fix or move the file, or use another --out"


@dataclass(frozen=True)
class Case:
    """One hostile command: its argv, what the folder holds first, the exact error."""

    name: str
    argv: tuple[str, ...]
    message: str
    setup: Setup | None = None
    env: dict[str, str | None] = field(default_factory=dict)


def _toml(text: str, name: str = "s.toml") -> Setup:
    def setup(tmp: Path) -> None:
        (tmp / name).write_text(text, encoding="utf-8")
    return setup


def _files(files: dict[str, bytes | None]) -> Setup:
    """Files (``None``: a folder) to create under the test folder."""
    def setup(tmp: Path) -> None:
        for rel, data in files.items():
            path = tmp / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            if data is None:
                path.mkdir()
            else:
                path.write_bytes(data)
    return setup


def _busy_port(tmp: Path) -> socket.socket:
    """A run folder with a log, and port 9090 of localhost taken by a listening socket."""
    (tmp / "r").mkdir()
    (tmp / "r" / "episode.rrd").write_bytes(b"RRF2")
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    sock.listen(1)
    (tmp / "port").write_text(str(sock.getsockname()[1]), encoding="utf-8")
    return sock


def _refused_port() -> str:
    """A localhost port where nothing listens (bound, then released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return str(sock.getsockname()[1])


DEAD_PORT = _refused_port()
MASS = "expected a number >= 100 and <= 1e+06 (MuJoCo diverged with a 10 kg vehicle at the default timestep)"

CASES: tuple[Case, ...] = (
    # -- mixed, duplicated or overwritten results ---------------------------------------------
    Case("run-out-holds-previous-run", (*RUN, "--out", "{tmp}/r"),
         "--out: {tmp}/r: holds a previous run (summary.json, trajectories.png); give another "
         "--out or add --overwrite to replace it",
         _files({"r/summary.json": b"{}", "r/trajectories.png": b"png"})),
    Case("run-out-holds-campaign", (*RUN, "--overwrite", "--out", "{tmp}/c"),
         "--out: {tmp}/c: holds a campaign (campaign.json); `aavsim run` does not write into a "
         "campaign folder, give another --out",
         _files({"c/campaign.json": b"{}", "c/summary.json": b"{}"})),
    Case("run-out-is-a-file", (*RUN, "--out", "{tmp}/f"), "--out: {tmp}/f: is a file; give a folder",
         _files({"f": b"x"})),
    Case("campaign-conflicting-duplicate-row", CAMP,
         f"--out {{tmp}}/c: results.csv: line 3 repeats the episode of line 2 with a different "
         f"result; {RR}",
         _files({"c/results.csv": (HEADER + ROW + ROW.replace("12.5", "40.0")).encode()})),
    # -- bad folders and unreadable results -----------------------------------------------------
    Case("campaign-out-is-a-file", CAMP, "--out {tmp}/c: <folder>: is not a folder", _files({"c": b"x"})),
    Case("results-not-utf8", CAMP, f"--out {{tmp}}/c: results.csv: line 2 is not UTF-8 text; {RR}",
         _files({"c/results.csv": HEADER.encode() + ROW.replace("12.5", "@").encode().replace(b"@", b"\xff\xfe")})),
    Case("results-non-numeric-cell", CAMP,
         f"--out {{tmp}}/c: results.csv: line 2: avg_rescue_time: expected a number, got 'abc'; {RR}",
         _files({"c/results.csv": (HEADER + ROW.replace("12.5", "abc")).encode()})),
    Case("results-bad-status", CAMP,
         f"--out {{tmp}}/c: results.csv: line 2: status: expected one of ok, failed, error, got 'done'; {RR}",
         _files({"c/results.csv": (HEADER + ROW.replace(",ok,", ",done,")).encode()})),
    Case("results-short-line-mid-file", CAMP,
         f"--out {{tmp}}/c: results.csv: line 2 has 3 cells, expected 24; {RR}",
         _files({"c/results.csv": (HEADER + "I,greedy,kinematic\n" + ROW).encode()})),
    Case("results-is-a-directory", CAMP, f"--out {{tmp}}/c: results.csv: is not a regular file; {RR}",
         _files({"c/results.csv": None})),
    Case("manifest-truncated", CAMP,
         "--out {tmp}/c: campaign.json: cannot be read (not valid JSON: Expecting ',' delimiter: "
         "line 1 column 19 (char 18)); restore it or use another --out",
         _files({"c/campaign.json": b'{"max_steps": null'})),
    Case("manifest-not-an-object", CAMP,
         "--out {tmp}/c: campaign.json: is not a JSON object; restore it or use another --out",
         _files({"c/campaign.json": b"[1, 2]"})),
    # -- processes and addresses --------------------------------------------------------------
    Case("ray-address-unreachable", (*CAMP, "--backend", "ray", "--ray-address", f"127.0.0.1:{DEAD_PORT}"),
         f"--ray-address: 127.0.0.1:{DEAD_PORT}: no Ray cluster answers there (Connection refused); "
         "start one with `ray start --head` or leave out --ray-address for a local Ray"),
    Case("ray-address-malformed", (*CAMP, "--backend", "ray", "--ray-address", "nowhere"),
         "--ray-address: nowhere: expected auto, HOST:PORT or ray://HOST:PORT"),
    Case("rerun-connect-not-a-url", (*RUN, "--rerun-connect", "not a url!!", "--out", "{tmp}/r"),
         "--rerun-connect: not a url!!: expected rerun+http://HOST:PORT/proxy, HOST:PORT or a port"),
    Case("rerun-connect-nothing-listening", (*RUN, "--rerun-connect", DEAD_PORT, "--out", "{tmp}/r"),
         f"--rerun-connect: {DEAD_PORT}: no Rerun viewer listens at 127.0.0.1:{DEAD_PORT} "
         "(Connection refused); start one with `rerun` or leave out --rerun-connect"),
    Case("rerun-spawn-without-display", (*RUN, "--rerun-spawn", "--out", "{tmp}/r"),
         "--rerun-spawn: viewer: no display (DISPLAY/WAYLAND_DISPLAY unset) for a native viewer; "
         "use --rerun-connect ADDR or `aavsim view --web` after the run",
         env={"DISPLAY": None, "WAYLAND_DISPLAY": None}),
    Case("view-web-port-busy", ("view", "{tmp}/r", "--web", "--port", "{port}"),
         "aavsim view: --port: port {port} on 127.0.0.1 is in use; pick another with --port", _busy_port),
    Case("view-port-out-of-range", ("view", "{tmp}", "--web", "--port", "70000"),
         "argument --port: expected an integer in [1, 65535] (a TCP port), got '70000'"),
    # -- values that pass a type check but break later ----------------------------------------
    Case("vehicle-mass-tiny", (*RUN, "--scenario", "s.toml"),
         f"s.toml: physics.vehicle_mass_kg: {MASS}, got 1e-30",
         _toml("[physics]\nvehicle_mass_kg = 1e-30\n")),
    Case("victim-mass-tiny", (*RUN, "--scenario", "s.toml"),
         "s.toml: physics.victim_mass_kg: expected a number >= 20 and <= 1000 (MuJoCo diverged "
         "with a 10 kg victim at the default timestep), got 1.0", _toml("[physics]\nvictim_mass_kg = 1.0\n")),
    Case("step-huge", (*RUN, "--scenario", "s.toml"),
         "s.toml: episode.step_s: expected a number in (0, 60] (physics updates per step and the "
         "per-period drift models), got 1000000000000.0", _toml("[episode]\nstep_s = 1e12\n")),
    Case("map-huge", (*RUN, "--scenario", "s.toml"),
         "s.toml: terrain.p_range_m: expected [min, max] within ±100000 m (a flood-rescue area), "
         "got [-1000000000000.0, 1000000000000.0]", _toml("[terrain]\np_range_m = [-1e12, 1e12]\n")),
    Case("heightfield-too-large-at-mujoco",
         ("run", "--fidelity", "mujoco", "--planner", "greedy", "--no-rerun", "--no-video",
          "--scenario", "s.toml"),
         "s.toml: physics.heightfield_cell_m: the MuJoCo heightfield of this map would have "
         "100020001 samples, at most 4000000 fit in memory; raise heightfield_cell_m (up to 10 m) "
         "or shrink terrain.p_range_m/q_range_m, got 1",
         _toml("[terrain]\np_range_m = [-5000.0, 5000.0]\nq_range_m = [-5000.0, 5000.0]\n")),
    Case("depth-huge", (*RUN, "--scenario", "s.toml"),
         "s.toml: river.depth_ref_m: expected a number in (0, 1000] (deeper than any river), got 1e+300",
         _toml("[river]\ndepth_ref_m = 1e300\n")),
    Case("c2-no-current", (*RUN, "--scenario", "s.toml"),
         "s.toml: river.c2: expected c2 > -ln(depth_ref_m) = -1.609, so that eq (1) gives a "
         "current where there is water, got -50", _toml("[river]\nc2 = -50.0\n")),
    Case("current-too-fast", (*RUN, "--scenario", "s.toml"),
         "s.toml: river.c2: expected c1_mps·(ln depth_ref_m + c2) <= 20 m/s (faster than any "
         "river current), got 30.97 m/s", _toml("[river]\nc1_mps = 0.6\nc2 = 50.0\n")),
    Case("horizon-huge", (*RUN, "--planner", "nbo", "--horizon", "100000"),
         "argument --horizon: expected an integer in [1, 100] (rollout memory), got '100000'"),
    Case("samples-huge", (*RUN, "--planner", "nbo", "--samples", "10000000"),
         "argument --samples: expected an integer in [1, 10000] (rollout memory), got '10000000'"),
    Case("frame-huge", (*RUN, "--width", "100000"),
         "argument --width: expected an integer in [1, 8192] (the offscreen renderer's framebuffer "
         "limit), got '100000'"),
    Case("campaign-grid-huge", (*CAMP[:-2], "--runs", "100000000", "--out", "{tmp}/c"),
         "aavsim campaign: grid: 100000000 episodes (1 sweep points x 1 scenarios x 1 planners x "
         "100000000 runs); at most 1000000 fit in one campaign (each is a row held in memory): "
         "lower --runs or split it"),
    Case("campaign-sweep-product-huge",
         (*CAMP, "--sweep", "river.c1_mps=" + ",".join(str(i / 100) for i in range(101)),
          "--sweep", "sensor.sink_prob=" + ",".join(str(i / 100) for i in range(101)),
          "--sweep", "sensor.target_sigma_m=" + ",".join(str(1 + i) for i in range(101))),
         "--sweep: river.c1_mps, sensor.sink_prob, sensor.target_sigma_m: 1030301 sweep points "
         "(101 x 101 x 101 values); at most 1000000 episodes fit in one campaign"),
    Case("campaign-max-steps-huge", (*CAMP[:-2], "--max-steps", "10000000", "--out", "{tmp}/c"),
         "aavsim campaign: max_steps: expected an integer in [1, 100000] (the episode history is held "
         "in memory), got 10000000"),
    Case("campaign-planner-horizon-huge", (*CAMP[:-2], "--planners", "nbo", "--planner-opt", "nbo.horizon=100000",
                                            "--out", "{tmp}/c"),
         "planner nbo: horizon: expected an integer in [1, 100] (rollout memory), got 100000"),
    # -- mistakes that were already handled ---------------------------------------------------
    Case("unknown-planner", ("run", "--planner", "foo"), "unknown planner 'foo'; allowed: …"),
    Case("unknown-scenario", ("run", "--scenario", "IV"),
         "unknown scenario 'IV'; allowed: I, II, III, floodplain, heightmap, meander, <path to a .toml file>"),
    Case("missing-scenario-file", ("run", "--scenario", "missing.toml"), "missing.toml: <file>: no such file"),
    Case("negative-seed", ("run", "--seed", "-1"), "argument --seed: expected an integer >= 0, got '-1'"),
    Case("unknown-option", ("run", "--bogus"), "unrecognized arguments: --bogus"),
    Case("scenario-unknown-key", (*RUN, "--scenario", "s.toml"),
         "s.toml: river.c1_mpz: unknown key; allowed keys: depth_ref_m, c1_mps, c2, depth_walk_var_m2, "
         "centreline_m, centreline_file",
         _toml("[river]\nc1_mpz = 0.3\n")),
    Case("scenario-wrong-type", (*RUN, "--scenario", "s.toml"),
         "s.toml: river.c1_mps: expected a number, got 'fast'", _toml('[river]\nc1_mps = "fast"\n')),
    Case("scenario-not-utf8", (*RUN, "--scenario", "s.toml"),
         "s.toml: <file>: cannot be read as UTF-8 text ('utf-8' codec can't decode byte 0xff in "
         "position 0: invalid start byte)", _files({"s.toml": b"\xff\xfe"})),
    Case("victim-on-land", (*RUN, "--scenario", "s.toml"),
         "s.toml: targets[0].p_m: expected a victim in the river (terrain below depth_ref_m = 5 m), "
         "got p_m = -90 where the ground is 9 m high",
         _toml("[[targets]]\np_m = -90.0\nq_m = 0.0\n")),
    Case("campaign-runs-zero", (*CAMP[:-2], "--runs", "0", "--out", "{tmp}/c"),
         "aavsim campaign: runs: expected an integer >= 1, got 0"),
    Case("campaign-workers-zero", (*CAMP, "--workers", "0"),
         "aavsim campaign: workers: expected an integer >= 1, got 0"),
    Case("campaign-bad-sweep-value", (*CAMP, "--sweep", "river.c1_mps=0.3,fast"),
         "--sweep: river.c1_mps: expected a number, got 'fast'"),
    Case("campaign-preset-and-sweep", (*CAMP, "--preset", "robustness", "--sweep", "river.c1_mps=0.3"),
         "--preset: robustness: cannot be combined with --sweep"),
    Case("campaign-bad-planner-opt", (*CAMP, "--planner-opt", "greedy.sweeps"),
         "--planner-opt: greedy.sweeps: expected PLANNER.KEY=VALUE (e.g. nbo.horizon=4)"),
    Case("view-no-log", ("view", "{tmp}"),
         "{tmp}: episode.rrd: no Rerun log here (run `aavsim run --out DIR` without --no-rerun)"),
)


def snapshot(root: Path) -> dict[str, str]:
    """Every path under ``root`` with its type and content hash."""
    out = {}
    for path in sorted(root.rglob("*")):
        rel = str(path.relative_to(root))
        if path.is_dir():
            out[rel] = "dir"
        else:
            out[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_hostile_input_is_one_line_exit_2_and_writes_nothing(
        case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]) -> None:
    from aavsim import cli

    monkeypatch.chdir(tmp_path)
    for key, value in case.env.items():
        if value is None:
            monkeypatch.delenv(key, raising=False)
        else:
            monkeypatch.setenv(key, value)
    resource = case.setup(tmp_path) if case.setup else None
    try:
        port = (tmp_path / "port").read_text() if (tmp_path / "port").exists() else ""
        argv = [a.format(tmp=tmp_path, port=port) for a in case.argv]
        before = snapshot(tmp_path)
        capfd.readouterr()
        code = cli.main(argv)
        captured = capfd.readouterr()
    finally:
        if resource is not None:
            resource.close()
    assert code == 2, captured.err
    expected = f"aavsim: error: {case.message.format(tmp=tmp_path, port=port)}"
    lines = captured.err.splitlines()
    if expected.endswith(" …"):  # a list that grows with what other tests registered
        assert len(lines) == 1 and lines[0].startswith(expected[:-2]), lines
    else:
        assert lines == [expected]
    assert captured.out == ""
    assert snapshot(tmp_path) == before


def test_every_case_has_a_distinct_name() -> None:
    assert len({c.name for c in CASES}) == len(CASES)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_out_is_one_line(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    from aavsim import cli

    for args in (RUN, CAMP[:-2]):
        out = tmp_path / "ro"
        out.mkdir(exist_ok=True)
        out.chmod(0o555)
        try:
            code = cli.main([*args, "--out", str(out)])
        finally:
            out.chmod(0o755)
        err = capfd.readouterr().err
        assert code == 2 and len(err.splitlines()) == 1 and err.startswith("aavsim: error: ")
        assert list(out.iterdir()) == []

"""Campaign processes: none outlives the campaign, however it ends; workers fit the work.

Process trees are read from ``/proc`` (Linux): every descendant of the campaign is collected
while it runs, and after the kill each of them must be gone (or a zombie awaiting its reaper).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from zero_planner import zero_planner_source

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")

SLOW = zero_planner_source("snail", "0.05")  # episodes still running when the test kills


def _stat(pid: int) -> tuple[str, int] | None:
    """(state, parent pid) of a process, or ``None`` when it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    return fields[0], int(fields[1])


def _descendants(root: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            st = _stat(int(entry.name))
            if st is not None:
                children.setdefault(st[1], []).append(int(entry.name))
    found, todo = set(), [root]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _alive(pids: set[int]) -> set[int]:
    return {p for p in pids if (st := _stat(p)) is not None and st[0] != "Z"}


def _start(tmp_path: Path, *extra: str) -> tuple[subprocess.Popen[bytes], Path]:
    plugin = tmp_path / "snail_planner.py"
    plugin.write_text(SLOW, encoding="utf-8")
    out = tmp_path / "c"
    proc = subprocess.Popen([sys.executable, "-m", "aavsim", "campaign", "--scenarios", "I,II",
                             "--planners", "snail", "--runs", "4", "--max-steps", "40", "--quiet",
                             "--plugin", str(plugin), "--out", str(out), *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    return proc, out


def _wait_for(condition: object, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():  # type: ignore[operator]
            return True
        time.sleep(0.05)
    return False


def _rows_written(out: Path) -> int:
    path = out / "results.csv"
    return path.read_text(encoding="utf-8").count("\n") - 1 if path.exists() else 0


def _kill_and_check(proc: subprocess.Popen[bytes], out: Path, sig: int,
                    want_workers: int) -> tuple[set[int], int]:
    """Wait for ``want_workers`` descendants and a first finished row (the campaign is past its
    start-up), send ``sig`` to the campaign only, then return the descendants still alive a few
    seconds later and the campaign's exit code."""
    assert _wait_for(lambda: len(_descendants(proc.pid)) >= want_workers and _rows_written(out) >= 1,
                     90), "the campaign never got going"
    family = _descendants(proc.pid)
    os.kill(proc.pid, sig)  # the campaign alone, not its process group
    code = proc.wait(timeout=60)
    _wait_for(lambda: not _alive(family), 30)  # Ray takes seconds to stop on a loaded machine
    survivors = _alive(family)
    for pid in survivors:  # do not leave them behind for the rest of the suite
        os.kill(pid, signal.SIGKILL)
    return survivors, code


def test_kill_9_of_a_campaign_leaves_no_worker_running(tmp_path: Path) -> None:
    proc, out = _start(tmp_path, "--workers", "2")
    survivors, code = _kill_and_check(proc, out, signal.SIGKILL, 2)
    assert code == -signal.SIGKILL
    assert survivors == set()


def test_kill_9_of_a_ray_campaign_leaves_no_ray_process_running(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    proc, out = _start(tmp_path, "--backend", "ray", "--workers", "2")
    survivors, code = _kill_and_check(proc, out, signal.SIGKILL, 4)
    assert code == -signal.SIGKILL
    assert survivors == set()  # GCS, raylet, node agents and workers


def test_sigterm_stops_workers_and_saves_the_finished_rows(tmp_path: Path) -> None:
    proc, out = _start(tmp_path, "--workers", "2")
    survivors, code = _kill_and_check(proc, out, signal.SIGTERM, 2)
    assert code == 143
    assert survivors == set()
    assert proc.stderr is not None
    assert proc.stderr.read().decode().splitlines()[-1].startswith("aavsim campaign: interrupted; finished")
    assert (out / "summary.json").exists() and not (out / "campaign.lock").exists()


def test_a_local_worker_dies_of_sigterm_even_though_the_campaign_handles_it() -> None:
    # Workers are forked after the campaign installed its SIGTERM handler; if they kept it, the
    # pool's terminate() would be caught as a task's result and the campaign's exit would hang.
    code = ("import os, signal\n"
            "from aavsim.campaign import backends, grid\n"
            "signal.signal(signal.SIGTERM, grid._on_sigterm)\n"
            "backends._init_worker((), os.getppid())\n"
            "print(signal.getsignal(signal.SIGTERM) is signal.SIG_DFL, "
            "signal.getsignal(signal.SIGINT) is signal.SIG_IGN)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.split() == ["True", "True"]


def test_sigterm_shuts_down_the_local_ray_the_campaign_started(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    proc, out = _start(tmp_path, "--backend", "ray", "--workers", "2")
    # Ray's own processes (GCS, raylet, dashboard agents) and its two workers.
    survivors, code = _kill_and_check(proc, out, signal.SIGTERM, 4)
    assert proc.stderr is not None
    assert code == 143, proc.stderr.read().decode()[-3000:]
    assert survivors == set()


def test_workers_are_capped_at_the_episodes_and_warn_once_above_the_cpus(tmp_path: Path) -> None:
    workers = 4 * (os.cpu_count() or 1) + 50
    proc = subprocess.run([sys.executable, "-m", "aavsim", "campaign", "--scenarios", "I", "--planners",
                           "greedy", "--runs", "1", "--max-steps", "5", "--quiet", "--workers", str(workers),
                           "--out", str(tmp_path / "c")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines() == [
        f"aavsim campaign: warning: --workers {workers} is more than the {os.cpu_count()} CPUs of "
        "this machine; episodes will share them"]
    assert "1 episodes run" in proc.stdout


def test_workers_never_exceed_the_episodes_to_run(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import argparse

    from aavsim.campaign import backends
    from aavsim.campaign import grid as campaign

    seen: list[int] = []
    monkeypatch.setattr(backends, "run_local", lambda specs, workers, on_row, plugins=(): seen.append(workers))
    parser = argparse.ArgumentParser()
    campaign.add_arguments(parser)
    args = parser.parse_args(["--scenarios", "I", "--planners", "greedy", "--runs", "3", "--quiet",
                              "--workers", "2", "--out", str(tmp_path / "c")])
    campaign.run_campaign(campaign.CampaignConfig.from_args(args))
    assert seen == [2]
    args.workers, args.runs, args.out = 64, 5, tmp_path / "d"
    campaign.run_campaign(campaign.CampaignConfig.from_args(args))
    assert seen == [2, 5]


def test_a_pool_broken_before_a_submit_loses_that_episode_instead_of_raising() -> None:
    """A worker that died between two completions breaks the pool; the next submit must not raise
    BrokenProcessPool out of the campaign (the episode is lost and rerun in isolation)."""
    from concurrent.futures.process import BrokenProcessPool

    from aavsim.campaign import backends as b

    class Broken:
        def submit(self, *args: object, **kwargs: object) -> None:
            raise BrokenProcessPool("a child process terminated abruptly")

        def shutdown(self, **kwargs: object) -> None:
            pass

    pool = b._Pool.__new__(b._Pool)
    pool.workers, pool.executor, pool.in_flight = 1, Broken(), {}  # type: ignore[assignment]
    spec = object()
    pool.submit(spec)  # type: ignore[arg-type]
    assert list(pool.completed()) == [(spec, None)]

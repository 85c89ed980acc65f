"""What a Rerun recording costs an episode (by hand, not CI): CPU with ``RerunRecorder`` / without.

    python benchmarks/rerun_cost.py [--scenario III] [--planner nbo] [--seed 1] [--repeats 5]
                                    [--fidelities mujoco kinematic] [--profile]

Each repeat runs the same episode twice in this process, alternating which comes first: once
without observers and once with a ``RerunRecorder`` writing an ``.rrd`` file (a temporary
directory; the file is closed, so the recording's background threads have finished by the end
of ``on_end``). ``time.process_time`` counts every thread of the process, the recording's
encoder and file writer included. Prints per fidelity the median (and range) of the per-repeat
ratio. ``--profile`` prints the recorder's own Python hot spots (cProfile, one recorded run).

The checkout the script is in is the one measured (its root goes first on ``sys.path``), so a
copy of this file in an older checkout measures that one.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aavsim.config import load_scenario
from aavsim.output.recorder import RerunRecorder
from aavsim.sim.episode import run_episode


def _episode_s(scenario: str, planner: str, fidelity: str, seed: int, rrd: Path | None) -> tuple[float, int]:
    """CPU seconds of one episode (with a recorder writing ``rrd`` when given) and its steps."""
    s = load_scenario(scenario)
    observers = [RerunRecorder(rrd)] if rrd is not None else []
    t = time.process_time()
    result = run_episode(s, planner, fidelity, seed, observers=observers)
    return time.process_time() - t, result.steps


def ratios(scenario: str, planner: str, fidelity: str, seed: int, repeats: int) -> tuple[list[float], list[float],
                                                                                         int]:
    """Per-repeat CPU ratios with/without the recorder, the plain episode's CPU seconds, steps."""
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "episode.rrd"
        _episode_s(scenario, planner, fidelity, seed + 100, rrd)  # builds, compiles, imports
        out, plain_s, steps = [], [], 0
        for r in range(repeats):
            order = (None, rrd) if r % 2 == 0 else (rrd, None)
            cpu = {}
            for path in order:
                cpu[path is not None], steps = _episode_s(scenario, planner, fidelity, seed, path)
            out.append(cpu[True] / cpu[False])
            plain_s.append(cpu[False])
    return out, plain_s, steps


def profile(scenario: str, planner: str, fidelity: str, seed: int) -> None:
    """cProfile of one recorded episode, the recorder's functions by cumulative time."""
    with tempfile.TemporaryDirectory() as tmp:
        _episode_s(scenario, planner, fidelity, seed + 100, Path(tmp) / "episode.rrd")  # builds, compiles
        prof = cProfile.Profile()
        prof.enable()
        _episode_s(scenario, planner, fidelity, seed, Path(tmp) / "episode.rrd")
        prof.disable()
    pstats.Stats(prof).sort_stats("cumulative").print_stats(r"recorder|mjrerun|rerun_sdk", 40)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="III")
    ap.add_argument("--planner", default="nbo")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--fidelities", nargs="+", default=["mujoco", "kinematic"])
    ap.add_argument("--profile", action="store_true")
    a = ap.parse_args()
    for fidelity in a.fidelities:
        if a.profile:
            profile(a.scenario, a.planner, fidelity, a.seed)
            continue
        rs, plain, steps = ratios(a.scenario, a.planner, fidelity, a.seed, a.repeats)
        print(f"{a.scenario} {a.planner} {fidelity} seed {a.seed} ({steps} steps): with/without recorder "
              f"CPU ratio median {statistics.median(rs):.2f} (range {min(rs):.2f}–{max(rs):.2f}, "
              f"{a.repeats} repeats); episode without {statistics.median(plain) * 1e3:.0f} ms CPU", flush=True)


if __name__ == "__main__":
    main()

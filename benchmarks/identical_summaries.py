"""Record or compare the ``summary.json`` of a fixed set of episodes, for refactors that must not
change behaviour.

    python benchmarks/identical_summaries.py record OUT.json [--max-steps N]
    python benchmarks/identical_summaries.py compare OUT.json [--max-steps N] [--ignore-added]

Runs scenarios I–III × planners nbo, greedy × fidelities kinematic, mujoco (seed 0 and 1) with no
observers and drops the timing keys; ``compare`` exits 1 and prints the first differing episode
when any summary differs from the recorded one. With ``--ignore-added`` the keys of a summary's
``physics`` that the recorded summary lacks (diagnostics added since it was recorded, a reporting
change) are listed once and left out of the comparison; every recorded key must still match.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

try:
    from aavsim.sim.episode import TIMING_KEYS, run_episode
except ImportError:  # the layout before aavsim.sim
    from aavsim.episode import TIMING_KEYS, run_episode  # type: ignore[no-redef]
from aavsim.config import load_scenario

CASES = [(s, p, f, seed) for s in ("I", "II", "III") for p in ("nbo", "greedy")
         for f in ("kinematic", "mujoco") for seed in (0, 1)]


def summaries(max_steps: int) -> dict[str, dict[str, object]]:
    out: dict[str, dict[str, object]] = {}
    for scenario, planner, fidelity, seed in CASES:
        res = run_episode(load_scenario(scenario), planner, fidelity, seed, max_steps=max_steps)
        summary = {k: v for k, v in res.summary().items() if k not in TIMING_KEYS}
        out[f"{scenario}/{planner}/{fidelity}/{seed}"] = summary
        print(scenario, planner, fidelity, seed, summary["avg_rescue_time"], file=sys.stderr)
    return out


def _drop_added(want: dict[str, dict[str, object]], got: dict[str, dict[str, object]]) -> None:
    """Drop from ``got``'s ``physics`` the keys the recorded ``want`` lacks (and say which)."""
    added: set[str] = set()
    for k, summary in got.items():
        new, old = summary.get("physics"), want.get(k, {}).get("physics")
        if isinstance(new, dict) and isinstance(old, dict):
            extra = set(new) - set(old)
            added |= extra
            summary["physics"] = {key: v for key, v in new.items() if key not in extra}
    if added:
        print(f"left out of the comparison (not recorded): physics.{', physics.'.join(sorted(added))}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("mode", choices=("record", "compare"))
    parser.add_argument("path", type=Path)
    parser.add_argument("--max-steps", type=int, default=60)
    parser.add_argument("--ignore-added", action="store_true",
                        help="leave out physics keys the recorded summaries lack (a reporting change)")
    args = parser.parse_args()
    got = summaries(args.max_steps)
    if args.mode == "record":
        args.path.write_text(json.dumps(got, indent=1, sort_keys=True))
        print(f"recorded {len(got)} summaries in {args.path}")
        return 0
    want = json.loads(args.path.read_text())
    if args.ignore_added:
        _drop_added(want, got)
    diffs = [k for k in want if want[k] != got.get(k)]
    for k in diffs:
        print(f"differs: {k}\n  recorded {want[k]}\n  now      {got.get(k)}")
    print(f"{len(want) - len(diffs)}/{len(want)} summaries identical")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())

"""Record an episode to a Rerun file and read it back: its entities and a few values.

    python examples/read_rrd.py [--out episode.rrd] [--max-steps 20]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from aavsim.config import load_scenario
from aavsim.output.recorder import RerunRecorder
from aavsim.sim import run_episode


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("episode.rrd"))
    ap.add_argument("--max-steps", type=int, default=20)
    args = ap.parse_args()
    run_episode(load_scenario("I"), "greedy", "kinematic", 0, observers=[RerunRecorder(args.out)],
                max_steps=args.max_steps)

    from rerun.chunk import RrdReader  # the recording's chunks, as Arrow record batches

    chunks = list(RrdReader(args.out).stream().collect().stream())
    entities = sorted({c.entity_path for c in chunks})
    print(f"{len(entities)} entities: {', '.join(e for e in entities if e.startswith('/world/aav'))}")
    steps = sorted({s for c in chunks if c.entity_path == "/world/aav/0" and not c.is_static
                    for s in c.to_record_batch().column("step").to_pylist()})
    print(f"vehicle 0 logged on {len(steps)} steps, {steps[0]} to {steps[-1]}")


if __name__ == "__main__":
    main()

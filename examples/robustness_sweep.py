"""A robustness sweep: how NBO and greedy fare as the current gets faster (a small campaign).

    python examples/robustness_sweep.py [--runs 5] [--out sweep] [--values 0.3,0.6,1.2]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from aavsim.campaign.grid import CampaignConfig, run_campaign


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path("sweep"))
    ap.add_argument("--values", default="0.3,0.6,1.2")
    ap.add_argument("--max-steps", type=int, default=None)
    args = ap.parse_args()
    config = CampaignConfig(scenarios="I", planners="nbo,greedy", runs=args.runs, out=args.out,
                            sweep=(f"river.c1_mps={args.values}",), max_steps=args.max_steps, quiet=True)
    counts = run_campaign(config)
    print(f"{counts['ran']} episodes run, {counts['errors']} errors")
    for cell in json.loads((args.out / "summary.json").read_text())["cells"]:
        print(f"c1_mps = {cell['sweep']['river.c1_mps']}: {cell['planner']:<6} mean average rescue time "
              f"{cell['mean']:.1f} steps")


if __name__ == "__main__":
    main()

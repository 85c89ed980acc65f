"""Every script in examples/ runs (short settings) and prints what the documentation says it does."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

CASES = [
    ("observer.py", ["--max-steps", "60"],
     [r"average rescue time \d+\.\d steps; rescue times \[", r"closest approach per victim \(m\):( \d+\.\d){3}$"]),
    ("planner_plugin.py", [], [r"^pursuit  average rescue time \d+\.\d steps, rescued \d/2$",
                               r"^greedy   average rescue time \d+\.\d steps, rescued \d/2$"]),
    ("gym_random_vs_nbo.py", ["--episodes", "1", "--max-steps", "40"],
     [r"^random  mean return -\d+\.\d over 1 episodes$", r"^nbo     mean return -\d+\.\d over 1 episodes$"]),
    ("robustness_sweep.py", ["--runs", "1", "--max-steps", "30", "--values", "0.3,1.2", "--out", "{tmp}/sweep"],
     [r"^4 episodes run, 0 errors$", r"^c1_mps = 0\.3: nbo +mean average rescue time", r"^c1_mps = 1\.2: greedy"]),
    ("read_rrd.py", ["--out", "{tmp}/e.rrd", "--max-steps", "10"],
     [r"^\d+ entities: /world/aav/0, ", r"^vehicle 0 logged on 11 steps, 0 to 10$"]),
]


def test_every_example_is_tested() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(c[0] for c in CASES)


@pytest.mark.parametrize(("script", "args", "patterns"), CASES, ids=[c[0] for c in CASES])
def test_example_runs_and_prints_its_result(script: str, args: list[str], patterns: list[str], tmp_path: Path) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), *argv], capture_output=True, text=True,
                          timeout=240, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    for pattern in patterns:
        assert re.search(pattern, proc.stdout, re.MULTILINE), (pattern, proc.stdout)

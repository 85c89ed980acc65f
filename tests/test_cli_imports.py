"""The command line starts at once: listing and argument errors load no heavy library, and a
kinematic run loads only what the kinematic world needs (checked in fresh interpreters)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("numba", "mujoco", "rerun", "matplotlib", "ray", "scipy")

_WATCHED = (*HEAVY, "dm_control", "rasterio", "pysheds", "filterpy")
PROBE = f"""
import json, sys
from aavsim import cli
try:
    code = cli.main(sys.argv[1:])
except SystemExit as exc:  # --help
    code = exc.code
print(json.dumps({{"code": code, "loaded": sorted(m for m in {_WATCHED!r} if m in sys.modules)}}))
"""


def probe(*args: str, cwd: Path | None = None) -> dict[str, object]:
    proc = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True, timeout=120,
                          cwd=cwd)
    assert proc.returncode == 0, proc.stderr
    out: dict[str, object] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


@pytest.mark.parametrize("args", [
    ("--help",), ("scenarios",), ("planners",), ("run", "--bogus"), ("run", "--fidelity", "nope"),
    ("run", "--scenario", "IV"), ("campaign", "--runs", "0"), ("campaign", "--bogus"), ("view", "/no/such/run"),
    ("terrain", "I", "--out", "x.png"), ("calibrate", "--scenario", "I", "--out", "x.png"), ("calibrate",),
])
def test_listing_and_argument_errors_import_no_heavy_library(args: tuple[str, ...]) -> None:
    got = probe(*args)
    assert got["code"] in (0, 2)
    assert got["loaded"] == [], got


def test_a_kinematic_run_loads_only_the_kinematic_world(tmp_path: Path) -> None:
    got = probe("run", "--fidelity", "kinematic", "--planner", "greedy", "--no-rerun", "--no-video",
                "--max-steps", "3", "--out", str(tmp_path / "r"))
    assert got["code"] == 0
    loaded = set(got["loaded"])  # type: ignore[arg-type]
    assert not loaded & {"mujoco", "dm_control", "rerun", "ray", "rasterio", "pysheds"}, loaded

"""The command line starts at once: listing and argument errors load no heavy library, and a
kinematic run loads only what the kinematic world needs, a MuJoCo episode's tracker no filterpy
(checked in fresh interpreters)."""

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


#: The SciPy modules numba loads itself on its first compile: its version check imports ``scipy``,
#: its CPU target ``scipy.linalg`` (``numba.np.arraymath`` checks for ``scipy.linalg.cython_blas``).
NUMBA_SCIPY = """
import numba
numba.njit(lambda x: x + 1)(1)
"""

#: A short MuJoCo episode.
MUJOCO_EPISODE = """
from aavsim.config import load_scenario
from aavsim.sim.episode import run_episode
run_episode(load_scenario("I"), "greedy", "mujoco", 0, max_steps=3)
"""

#: The CLI with the arguments after ``-c``.
CLI = """
import sys
from aavsim import cli
assert cli.main(sys.argv[1:]) == 0
"""

#: Printed after the code: its filterpy and SciPy modules.
FILTERPY_SCIPY = """
import json, sys
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in ("filterpy", "scipy"))))
"""


def filterpy_and_scipy(code: str, *args: str) -> set[str]:
    """The filterpy and SciPy modules loaded by ``code`` in a fresh interpreter."""
    proc = subprocess.run([sys.executable, "-c", code + FILTERPY_SCIPY, *args], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def test_a_kinematic_run_loads_no_filterpy_and_no_scipy_beyond_numbas_own(tmp_path: Path) -> None:
    loaded = filterpy_and_scipy(CLI, "run", "--fidelity", "kinematic", "--planner", "nbo", "--no-rerun",
                                "--no-video", "--max-steps", "3", "--out", str(tmp_path / "r"))
    numba_own = filterpy_and_scipy(NUMBA_SCIPY)
    assert "filterpy" not in loaded and not loaded - numba_own, sorted(loaded - numba_own)


def test_the_tracker_of_a_mujoco_episode_loads_no_filterpy_and_no_scipy_beyond_numbas_own() -> None:
    loaded, numba_own = filterpy_and_scipy(MUJOCO_EPISODE), filterpy_and_scipy(NUMBA_SCIPY)
    assert "filterpy" not in loaded and not loaded - numba_own, sorted(loaded - numba_own)

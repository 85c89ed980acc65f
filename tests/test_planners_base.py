"""The planner registry: built-ins, ``register``-ed plugins and installed entry points."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from aavsim.errors import UnknownNameError
from planners.base import ENTRY_POINT_GROUP, make_planner, planner_names


def test_builtin_planners_are_registered() -> None:
    assert {"nbo", "greedy"} <= set(planner_names())


def test_unknown_planner_lists_the_known_ones() -> None:
    with pytest.raises(UnknownNameError) as exc:
        make_planner("no-such-planner")
    assert "nbo" in str(exc.value) and "no-such-planner" in str(exc.value)


def _install_fake_distribution(root: Path) -> None:
    """A distribution on ``root`` that declares one planner in the entry-point group."""
    (root / "thirdparty_planner.py").write_text(textwrap.dedent('''
        import numpy as np
        from planners.base import Plan

        class Still:
            name = "still"
            def __init__(self, **options):
                self.options = options
            def reset(self, rng):
                pass
            def plan(self, belief):
                n = belief.n_vehicles
                return Plan(np.zeros((n, 2)), np.zeros(n, dtype=np.int64), np.zeros((n, 1, 2)),
                            np.zeros((0, 1, 2)), 0.0)
    '''), encoding="utf-8")
    info = root / "thirdparty_planner-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: thirdparty-planner\nVersion: 1.0\n",
                                   encoding="utf-8")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\nstill = thirdparty_planner:Still\n",
                                           encoding="utf-8")


def test_installed_entry_point_adds_a_planner(tmp_path: Path) -> None:
    _install_fake_distribution(tmp_path)
    code = textwrap.dedent(f'''
        import sys
        sys.path.insert(0, {str(tmp_path)!r})
        from planners.base import make_planner, planner_names
        assert "still" in planner_names(), planner_names()
        p = make_planner("still", speed=1)
        assert type(p).__module__ == "thirdparty_planner" and p.options == {{"speed": 1}}
        print("ok")
    ''')
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_config_does_not_import_the_world_model() -> None:
    """The config resolves a scenario's terrain through aavsim.terrain; the world model builds on
    the config (no circle between them)."""
    code = "import sys, aavsim.config; print('aavsim.world' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_registry_imports_no_planner() -> None:
    code = ("import importlib.util, sys; spec = importlib.util.find_spec('planners.base'); "
            "src = open(spec.origin).read(); print('planners.nbo' in src or 'planners.greedy' in src)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"

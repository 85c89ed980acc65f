"""Shared fixtures (keep this small: one helper per need, named by what it gives)."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest

# Headless runs render offscreen with EGL, as the CLI does (before any test imports mujoco).
if not os.environ.get("MUJOCO_GL", "").strip() and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"


@pytest.fixture
def write_toml(tmp_path: Path) -> Callable[[str, str], Path]:
    """Write a scenario file into the test's temporary folder and return its path."""

    def write(text: str, name: str = "scenario.toml") -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path

    return write

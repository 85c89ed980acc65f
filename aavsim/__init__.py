"""aavsim: autonomous amphibious vehicles rescuing flood victims, in the paper's kinematic world
and in MuJoCo physics, guided by NBO (Ragi, Tan & Chong 2013) and its greedy baseline.

Layers (each imports only those below it):

- :mod:`aavsim.config`, :mod:`aavsim.errors`, :mod:`aavsim.world`: the paper's model (numpy only);
- :mod:`planners`: guidance on that model (no MuJoCo);
- :mod:`aavsim.sim`: the episode (truth, sensing, tracking, runner);
- :mod:`aavsim.physics`: the MuJoCo world, imported only for the factors that need it;
- :mod:`aavsim.output`: Rerun, video and plots (observers of an episode);
- :mod:`aavsim.campaign`, :mod:`aavsim.cli`: many episodes, and the command line.
"""

from __future__ import annotations

import os
import sys
from importlib.metadata import PackageNotFoundError, version


def _default_headless_gl() -> None:
    """Offscreen MuJoCo rendering on a headless Linux machine: ``MUJOCO_GL=egl``.

    MuJoCo reads ``MUJOCO_GL`` once, when it is first imported, and without a display its
    default (GLFW) fails with a "DISPLAY missing" warning. Every part of aavsim that imports
    mujoco imports this package first, so setting it here covers the Python API and the CLI
    alike. A user's own ``MUJOCO_GL`` and a machine with a display are left alone; an empty
    ``MUJOCO_GL`` counts as unset (MuJoCo reads it as its default, GLFW, as it does an unset one).
    """
    headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if not os.environ.get("MUJOCO_GL", "").strip() and sys.platform.startswith("linux") and headless:
        os.environ["MUJOCO_GL"] = "egl"


_default_headless_gl()

try:
    __version__ = version("aavsim")
except PackageNotFoundError:  # a source tree on sys.path without an install
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]

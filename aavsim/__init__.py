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

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("aavsim")
except PackageNotFoundError:  # a source tree on sys.path without an install
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]

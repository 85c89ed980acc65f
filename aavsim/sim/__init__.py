"""The episode: the true world behind the :class:`~aavsim.sim.truth.Truth` seam, sensing (eqs 2, 3),
tracking (Kalman filters), and the runner that steps them with a planner at the period T.

Imports the paper's model (:mod:`aavsim.world`, :mod:`aavsim.config`) and :mod:`planners`; the
MuJoCo world (:mod:`aavsim.physics`) only when a factor needs it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from aavsim.sim.episode import EpisodeResult, EpisodeStart, Observer, StepRecord, run_episode, streams
    from aavsim.sim.factors import Factors, resolve
    from aavsim.sim.truth import FIDELITIES, CompositeTruth, KinematicTruth, Truth, make_truth

#: Where each exported name lives: the package imports a submodule when a name of it is first
#: used, so that ``aavsim.sim.factors`` (the CLI's argument checks) does not load the episode
#: runner, its Kalman filters and scipy.
_WHERE = {
    **dict.fromkeys(("EpisodeResult", "EpisodeStart", "Observer", "StepRecord", "run_episode", "streams"),
                    "aavsim.sim.episode"),
    **dict.fromkeys(("Factors", "resolve"), "aavsim.sim.factors"),
    **dict.fromkeys(("FIDELITIES", "CompositeTruth", "KinematicTruth", "Truth", "make_truth"), "aavsim.sim.truth"),
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "FIDELITIES",
    "CompositeTruth",
    "EpisodeResult",
    "EpisodeStart",
    "Factors",
    "KinematicTruth",
    "Observer",
    "StepRecord",
    "Truth",
    "make_truth",
    "resolve",
    "run_episode",
    "streams",
]

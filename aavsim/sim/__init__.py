"""The episode: the true world behind the :class:`~aavsim.sim.truth.Truth` seam, sensing (eqs 2, 3),
tracking (Kalman filters), and the runner that steps them with a planner at the period T.

Imports the paper's model (:mod:`aavsim.world`, :mod:`aavsim.config`) and :mod:`planners`; the
MuJoCo world (:mod:`aavsim.physics`) only when a factor needs it.
"""

from __future__ import annotations

from aavsim.sim.episode import EpisodeResult, EpisodeStart, Observer, StepRecord, run_episode, streams
from aavsim.sim.factors import Factors, resolve
from aavsim.sim.truth import FIDELITIES, CompositeTruth, KinematicTruth, Truth, make_truth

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

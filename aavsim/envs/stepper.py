"""The episode stepped from outside, one planning period T per call, for the environments.

:class:`~aavsim.sim.episode.EpisodeStepper` is the runner's own stepping (the true world, the
rescue task's rules, the sensors, the tracker, the history): :func:`~aavsim.sim.episode.run_episode`
drives it with a planner, an environment with an agent's controls, so the same seed and the same
controls give the same episode.
"""

from __future__ import annotations

from aavsim.sim.episode import EpisodeStepper, StepOutcome
from aavsim.sim.factors import FACTOR_NAMES

#: The true world's factor names (each selects one part of the truth; None keeps the preset's).
FACTORS = FACTOR_NAMES

__all__ = ["FACTORS", "EpisodeStepper", "StepOutcome"]

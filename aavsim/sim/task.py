"""The rescue task's rules, apart from the world they run in: rescue, loss and the end.

After each period (time k) the task looks at the true vehicle and victim states:

- **rescue**: a remaining victim j is rescued at step k by the nearest vehicle i with
  ``‖(p_i, q_i) − (p_j, q_j)‖ ≤ d_thresh`` (``episode.rescue_radius_m``);
- **loss**: a remaining victim that is not rescued and is outside the map
  ``p_west ≤ p ≤ p_east``, ``q_south ≤ q ≤ q_north`` is lost (past the south edge, in practice);
- **end**: when no victim remains, or after ``max_steps`` steps.

A victim never rescued counts as ``max_steps`` in the average rescue time (censored).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario

FloatArray = NDArray[np.float64]


class RescueTask:
    """The state of the rescue task over one episode.

    Attributes:
        active: (M,) victims still in the problem.
        rescued_by: (M,) rescuing vehicle, −1 while not rescued.
        rescue_times: per victim the step it was rescued at, ``None`` while not rescued.
        lost: victims lost off the map, in the order they were lost.
        rescue_points: ``{"target", "vehicle", "step", "p_m", "q_m"}`` per rescue.
    """

    def __init__(self, scenario: Scenario, max_steps: int) -> None:
        m = scenario.n_targets
        self.max_steps = int(max_steps)
        self._radius = scenario.episode.rescue_radius_m
        self._q = scenario.terrain.q_range_m
        self._p = scenario.terrain.p_range_m
        self.active = np.ones(m, dtype=bool)
        self.rescued_by = np.full(m, -1, dtype=np.int64)
        self.rescue_times: list[int | None] = [None] * m
        self.lost: list[int] = []
        self.rescue_points: list[dict[str, Any]] = []

    def running(self, step: int) -> bool:
        """Whether step ``step`` is played: some victim remains and the limit is not reached."""
        return step < self.max_steps and bool(self.active.any())

    def update(self, step: int, vehicles: FloatArray, targets: FloatArray) -> tuple[str, ...]:
        """Apply the rescue and loss rules at time ``step``; return the events, in order.

        The distances ``‖(p_i, q_i) − (p_j, q_j)‖ = √(Δp² + Δq²)`` of every pair are computed
        once (numpy's ``linalg.norm`` over the last axis sums the two squares in that order: the
        same bits); a victim with no vehicle within ``d_thresh`` goes straight to the map test.
        """
        pos = world.target_positions(targets)
        dp = vehicles[:, None, world.P] - pos[None, :, 0]
        dq = vehicles[:, None, world.Q] - pos[None, :, 1]
        d = np.sqrt(dp * dp + dq * dq)
        within = d <= self._radius
        near: list[bool] = np.asarray(within.any(axis=0)).tolist()
        events: list[str] = []
        for j in np.flatnonzero(self.active).tolist():
            if near[j]:
                close = np.flatnonzero(within[:, j])
                i = int(close[np.argmin(d[close, j])])
                self.active[j] = False
                self.rescued_by[j] = i
                self.rescue_times[j] = step
                self.rescue_points.append({"target": j, "vehicle": i, "step": step,
                                           "p_m": float(pos[j, 0]), "q_m": float(pos[j, 1])})
                events.append(f"target {j} rescued by vehicle {i} at step {step}")
            elif not self._on_map(float(targets[j, world.TP]), float(targets[j, world.TQ])):
                self.active[j] = False
                self.lost.append(j)
                events.append(f"target {j} lost off the map at step {step}")
        return tuple(events)

    def _on_map(self, p: float, q: float) -> bool:
        """``p_west ≤ p ≤ p_east`` and ``q_south ≤ q ≤ q_north``."""
        (q_south, q_north), (p_west, p_east) = self._q, self._p
        return q_south <= q <= q_north and p_west <= p <= p_east

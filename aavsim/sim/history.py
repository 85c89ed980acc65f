"""What an episode keeps: the per-step trajectories and plans that become its result."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from planners.base import Plan

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class History:
    """Per-step records of one episode, from k = 0 (the start) to k = K (the last step).

    Attributes:
        vehicle_paths, target_paths, active: true (N, 4), (M, 4) and (M,) per time k = 0..K.
        depth_ref_true, depth_ref_est: true and estimated d_ref (m) per time k = 0..K.
        nominal_paths, assignments, objectives, planner_ms: per planning step k = 0..K−1.
    """

    def __init__(self, vehicles: FloatArray, targets: FloatArray, active: BoolArray,
                 depth_true_m: float, depth_est_m: float) -> None:
        self.vehicle_paths: list[FloatArray] = [vehicles]
        self.target_paths: list[FloatArray] = [targets]
        self.active: list[BoolArray] = [active.copy()]
        self.depth_ref_true: list[float] = [depth_true_m]
        self.depth_ref_est: list[float] = [depth_est_m]
        self.nominal_paths: list[FloatArray] = []
        self.assignments: list[NDArray[np.int64]] = []
        self.objectives: list[float] = []
        self.planner_ms: list[float] = []

    def add_plan(self, plan: Plan, target_ids: NDArray[np.int64], planner_ms: float) -> None:
        """One planning step; the assignment is kept as scenario target indices."""
        self.nominal_paths.append(plan.nominal_paths)
        self.assignments.append(target_ids[plan.assignment] if target_ids.size else plan.assignment)
        self.objectives.append(float(plan.objective))
        self.planner_ms.append(planner_ms)

    def add_state(self, vehicles: FloatArray, targets: FloatArray, active: BoolArray,
                  depth_true_m: float, depth_est_m: float) -> None:
        """The true state and the d_ref estimate after one step."""
        self.vehicle_paths.append(vehicles)
        self.target_paths.append(targets)
        self.active.append(active.copy())
        self.depth_ref_true.append(depth_true_m)
        self.depth_ref_est.append(depth_est_m)

    def arrays(self) -> dict[str, Any]:
        """The result's fields (see :class:`aavsim.sim.episode.EpisodeResult`)."""
        return {
            "vehicle_paths": np.array(self.vehicle_paths),
            "target_paths": np.array(self.target_paths),
            "active": np.array(self.active),
            "nominal_paths": self.nominal_paths,
            "assignments": self.assignments,
            "objectives": self.objectives,
            "planner_ms": self.planner_ms,
            "depth_ref_true": np.array(self.depth_ref_true),
            "depth_ref_est": np.array(self.depth_ref_est),
        }

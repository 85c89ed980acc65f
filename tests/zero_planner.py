"""Source of a plugin planner for campaign tests that run it in other processes: zero controls,
vehicle i assigned to target i mod M, an optional sleep per step (a slow episode)."""

from __future__ import annotations

_SOURCE = '''
import os, time
import numpy as np
from planners.base import Plan, register

class {cls}:
    """Zero controls; sleeps {sleep} s per step."""
    name = "{name}"
    def __init__(self, **options):
        self.options = options
    def reset(self, rng):
        pass
    def plan(self, belief):
        time.sleep({sleep})
        n, m = belief.n_vehicles, belief.n_targets
        veh = belief.vehicles
        return Plan(controls=np.zeros((n, 2)), assignment=(np.arange(n) % m).astype(np.int64),
                    nominal_paths=np.repeat(veh[:, None, :2], 2, axis=1),
                    target_paths=np.repeat(belief.target_means[:, None, [0, 2]], 2, axis=1),
                    objective=0.0)

register("{name}")({cls})
'''


def zero_planner_source(name: str, sleep_s_expr: str) -> str:
    """Module source registering planner ``name``; ``sleep_s_expr`` is a Python expression for
    the seconds it sleeps each step (e.g. ``"0.05"``, or one reading an environment variable)."""
    return _SOURCE.format(cls=name.capitalize(), name=name, sleep=sleep_s_expr)

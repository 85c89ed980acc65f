"""Guidance algorithms that see the world only through :class:`planners.base.Belief`.

Layout: :mod:`planners.base` (Belief, Plan, the Planner protocol, the registry),
:mod:`planners.objectives` (eqs 18 and 22), :mod:`planners.assignment` (the joint assignment g),
:mod:`planners.rollout` (nominal kinematic rollouts, eq 16), one module per planner:
:mod:`planners.nbo` (the paper's method), :mod:`planners.nbo_primitives` (this project's
primitive-search variant), :mod:`planners.nbo_decentralised` (each vehicle plans its own part),
:mod:`planners.greedy`, and :mod:`planners.reference` (the SLSQP solver the
benchmarks compare against; not registered). Planners import numpy, scipy and the pure-numpy
world model, never mujoco or rerun.

Importing this package registers the built-in planners.
"""

from planners import greedy, nbo, nbo_decentralised, nbo_primitives  # noqa: F401  (register the built-ins)
from planners.base import Belief, Plan, Planner, make_planner, planner_names, register

__all__ = ["Belief", "Plan", "Planner", "make_planner", "planner_names", "register"]

"""Guidance algorithms: the NBO planner (``planners.nbo``), the greedy baseline
(``planners.greedy``) and the SLSQP reference solver (``planners.reference``, benchmarks only).

Planners see the world only through :class:`planners.base.Belief`; they import numpy, scipy and
the pure-numpy world model, never mujoco or rerun.
"""

"""Sensing, eqs (2) and (3), and the line-of-sight ("sinking") model of docs/DESIGN.md.

Depth, eq (2): a vehicle in the river reads the depth under it with noise N(0, R); through the
known elevation that reading becomes an observation of d_ref::

    z_riv = d(p, q) + n + z_terrain(p, q) = d_ref + n,   n ~ N(0, R)

Targets, eq (3): a noisy position ``(p, q) + N(0, σ² I)`` when there is line of sight.

Line of sight: each target independently "sinks" with probability ``sink_prob`` per step and then
stays down for a uniformly drawn 1–3 steps (``sink_steps``); a sunk target gives no measurement.
With the ``ray`` sensing factor the ray from the vehicle's mast (``sensor.mast_height_m`` above
the chassis) to the victim must also miss the terrain (:meth:`aavsim.sim.truth.Truth.line_of_sight`);
with ``paper`` sensing only sinking hides a victim. A surfaced victim that no vehicle sees for
the terrain alone is counted as hidden by terrain (``summary.json``'s ``hidden_by_terrain``, in
victim-steps; ``pairs_hidden_by_terrain`` counts the vehicle–victim pairs the terrain blocked).

On a grid terrain the depth reading becomes d_ref through the height above the local channel
bed, ``d_ref = reading + z − bed`` (:func:`aavsim.world.height_above_bed`), the V's ``z``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario, SensorConfig, TerrainConfig

if TYPE_CHECKING:
    from aavsim.sim.truth import Truth

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class SinkProcess:
    """Per-target sinking state, advanced once per step from the sensor stream."""

    def __init__(self, n_targets: int, config: SensorConfig, rng: np.random.Generator) -> None:
        self._cfg = config
        self._rng = rng
        self._down = np.zeros(n_targets, dtype=np.int64)  # steps left under water

    def step(self) -> BoolArray:
        """Advance one step; return which targets are under water during it.

        Draws a fixed number of variates per target per step so that the stream does not
        depend on the outcome.
        """
        lo, hi = self._cfg.sink_steps
        m = self._down.size
        u = self._rng.random(m)
        dur = self._rng.integers(lo, hi + 1, size=m)  # an int size: the same draws as (m,), faster
        surfaced = self._down == 0
        start = surfaced & (u < self._cfg.sink_prob)
        self._down = np.where(start, dur - 1, np.maximum(self._down - 1, 0))
        sunk: BoolArray = start | ~surfaced
        return sunk


def observe_targets(true_targets: FloatArray, visible: BoolArray, config: SensorConfig,
                    rng: np.random.Generator) -> FloatArray:
    """Eq (3): each vehicle's noisy position of each target, (N, M, 2), NaN where not visible.

    Args:
        true_targets: (M, 4) true target states.
        visible: (N, M) line of sight from vehicle i to target j.
        config: sensor noise.
        rng: the sensor stream; noise is drawn for every pair every step (fixed stream usage).
    """
    vis = np.asarray(visible, dtype=bool)
    noise = rng.normal(0.0, config.target_sigma_m, size=(*vis.shape, 2))
    z = world.target_positions(true_targets)[None, :, :] + noise
    return np.where(vis[..., None], z, np.nan)


def observe_depth(vehicles: FloatArray, d_ref_true: float, terrain: TerrainConfig,
                  config: SensorConfig, rng: np.random.Generator) -> FloatArray:
    """Eq (2): one d_ref observation per vehicle in the river, NaN for vehicles on land.

    The reading is the depth under the vehicle plus noise, converted to d_ref by adding the
    known terrain elevation there.
    """
    p, q = vehicles[:, world.P], vehicles[:, world.Q]
    depth = world.river_depth(terrain, p, q, d_ref_true)
    noise = rng.normal(0.0, np.sqrt(config.depth_var_m2), size=vehicles.shape[0])
    reading = depth + noise
    d_ref_obs = reading + world.height_above_bed(terrain, p, q)
    return np.where(depth > 0.0, d_ref_obs, np.nan)


class Sensors:
    """Every vehicle's sensors over one episode, drawing from the sensor stream.

    Per step: :meth:`sink` (before the world moves: who is under water during the period), then
    :meth:`observe` at the new true state: line of sight (not sunk and, with ``ray``, the
    world's terrain ray :meth:`aavsim.sim.truth.Truth.line_of_sight`), eq (3) fixes and eq (2)
    depth readings.

    Args:
        scenario: the scenario (sensor noise, terrain).
        rng: the sensor stream.
        ray: whether the terrain can block the line of sight (the ``ray`` sensing factor).
    """

    def __init__(self, scenario: Scenario, rng: np.random.Generator, *, ray: bool) -> None:
        self._s = scenario
        self._rng = rng
        self._ray = ray
        self._sink = SinkProcess(scenario.n_targets, scenario.sensor, rng)
        #: (M,) victims the terrain hid from every vehicle in the last :meth:`visibility`
        #: (surfaced, in the problem, and no clear line from any mast), and the episode's count.
        self.hidden = np.zeros(scenario.n_targets, dtype=bool)
        self.hidden_steps = 0
        #: vehicle–victim pairs the terrain blocked, summed over the episode's steps
        self.hidden_pair_steps = 0

    def first_fixes(self, targets: FloatArray) -> FloatArray:
        """(M, 2) one fix of every target at k = 0 (the trackers' initial means)."""
        everyone = np.ones((1, targets.shape[0]), dtype=bool)
        return observe_targets(targets, everyone, self._s.sensor, self._rng)[0]

    def sink(self) -> BoolArray:
        """(M,) targets under water during the coming period."""
        return self._sink.step()

    def visibility(self, truth: Truth, sunk: BoolArray, active: BoolArray) -> BoolArray:
        """(N, M) line of sight from each vehicle to each remaining, surfaced target."""
        n, m = self._s.n_vehicles, sunk.shape[0]
        visible = np.zeros((n, m), dtype=bool)
        self.hidden = np.zeros(m, dtype=bool)
        ids = np.flatnonzero(active & ~sunk).astype(np.int64)
        if not ids.size:
            return visible
        if not self._ray:
            visible[:, ids] = True
            return visible
        clear, surfaced = truth.sight_split(ids)  # the terrain's part apart from the surface rule
        visible[:, ids] = clear & surfaced[None, :]
        self.hidden[ids] = ~clear.any(axis=0)
        self.hidden_steps += int(self.hidden.sum())
        self.hidden_pair_steps += int((~clear).sum())
        return visible

    def observe(self, truth: Truth, sunk: BoolArray, active: BoolArray, vehicles: FloatArray | None = None,
                targets: FloatArray | None = None) -> tuple[BoolArray, FloatArray, FloatArray]:
        """Visibility (N, M), eq (3) fixes (N, M, 2) and eq (2) depth readings (N,) now.
        ``vehicles``, ``targets``: the truth's current states when the caller has them already
        (default: read from ``truth``)."""
        visible = self.visibility(truth, sunk, active)
        fixes = observe_targets(truth.target_states() if targets is None else targets, visible,
                                self._s.sensor, self._rng)
        depth = observe_depth(truth.vehicle_states() if vehicles is None else vehicles, truth.depth_ref(),
                              self._s.terrain, self._s.sensor, self._rng)
        return visible, fixes, depth

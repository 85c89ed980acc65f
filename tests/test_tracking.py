"""Kalman tracking: consistency (NEES) and predict-only covariance growth."""

from __future__ import annotations

import itertools

import numpy as np

from aavsim import world
from aavsim.config import Scenario
from aavsim.sim.tracking import Tracker

S = Scenario()


def test_target_filter_is_consistent_on_a_long_constant_velocity_track() -> None:
    rng = np.random.default_rng(7)
    x = np.array([[0.0, 0.3, 100.0, -1.5]])
    tracker = Tracker(S, world.target_positions(x) + rng.normal(0, 1.0, (1, 2)))
    # Give the filter the true initial velocity spread it assumes.
    nees = []
    for k in range(2000):
        x = world.target_step(x, 1.0, S.target_motion.accel_noise_m2ps3, rng)
        z = world.target_positions(x) + rng.normal(0, S.sensor.target_sigma_m, (1, 2))
        tracker.step(z[None], np.array([np.nan]))
        if k >= 50:
            err = x[0] - tracker.means()[0]
            nees.append(err @ np.linalg.solve(tracker.covs()[0], err))
    # Average NEES ≈ state dimension 4 (chi-square); 1950 samples, correlated: ±15 %.
    assert 3.4 < float(np.mean(nees)) < 4.6


def test_predict_only_steps_grow_the_covariance() -> None:
    tracker = Tracker(S, np.array([[0.0, 50.0]]))
    nan_fix = np.full((1, 1, 2), np.nan)
    tracker.step(np.array([[[0.0, 48.5]]]), np.array([np.nan]))
    traces = []
    for _ in range(5):
        tracker.step(nan_fix, np.array([np.nan]))
        traces.append(np.trace(tracker.covs()[0]))
    assert all(b > a for a, b in itertools.pairwise(traces))
    v0 = tracker.river.var
    tracker.step(nan_fix, np.array([np.nan]))
    assert tracker.river.var > v0  # no depth reading: predict only
    tracker.step(nan_fix, np.array([5.0]))
    assert tracker.river.var < v0 + S.river.depth_walk_var_m2


def test_river_filter_tracks_the_walk() -> None:
    rng = np.random.default_rng(2)
    tracker = Tracker(S, np.array([[0.0, 50.0]]))
    d = S.river.depth_ref_m
    errs = []
    for _ in range(500):
        d = world.depth_ref_walk(d, S.river.depth_walk_var_m2, rng)
        tracker.step(np.full((1, 1, 2), np.nan), d + rng.normal(0, np.sqrt(0.05), 2))
        errs.append((d - tracker.river.mean) ** 2 / tracker.river.var)
    assert 0.7 < float(np.mean(errs)) < 1.3  # scalar NEES ≈ 1


def test_new_tracks_start_with_the_river_velocity() -> None:
    tracker = Tracker(S, np.array([[-5.0, 60.0]]))
    mean = tracker.means()[0]
    w = world.surface_speed(S.river, 4.5)
    np.testing.assert_allclose(mean, [-5.0, 0.0, 60.0, -w])

"""Eqs (2) and (3) and the kinematic line-of-sight ("sinking") model."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aavsim.config import Scenario, SensorConfig
from aavsim.sim import sensing

S = Scenario()


def test_sink_process_rate_and_durations() -> None:
    cfg = SensorConfig(sink_prob=0.1, sink_steps=(1, 3))
    sp = sensing.SinkProcess(2000, cfg, np.random.default_rng(0))
    hist = np.array([sp.step() for _ in range(200)])
    # Down-spells: lengths 1..3 only, started with probability 0.1 from the surface.
    lengths = []
    for col in hist.T:
        run = 0
        for x in col:
            if x:
                run += 1
            elif run:
                lengths.append(run)
                run = 0
    lengths_a = np.array(lengths)
    # Back-to-back spells merge, so a run can exceed 3 rarely; most are 1..3 and mean ~2.
    assert np.mean(lengths_a <= 3) > 0.9
    assert 1.8 < lengths_a[lengths_a <= 3].mean() < 2.2
    # Stationary fraction under water: p·E[len] / (1 + p·E[len] - p) with E[len] = 2.
    expected = 0.1 * 2 / (1 + 0.1 * 2 - 0.1)
    assert hist[50:].mean() == pytest.approx(expected, rel=0.1)


def test_no_sinking_when_probability_is_zero() -> None:
    sp = sensing.SinkProcess(5, SensorConfig(sink_prob=0.0), np.random.default_rng(0))
    assert not any(sp.step().any() for _ in range(50))


def test_target_fixes_are_noisy_positions_only_where_visible() -> None:
    truth = np.array([[10.0, 0.0, 20.0, -1.0], [0.0, 0.0, 50.0, -1.5]])
    visible = np.array([[True, False], [True, True]])
    rng = np.random.default_rng(3)
    z = sensing.observe_targets(truth, visible, S.sensor, rng)
    assert z.shape == (2, 2, 2)
    assert np.isnan(z[0, 1]).all() and np.isfinite(z[1, 1]).all()
    zs = np.array([sensing.observe_targets(truth, np.ones((1, 2), bool), S.sensor, rng)[0, 0]
                   for _ in range(4000)])
    np.testing.assert_allclose(zs.mean(axis=0), [10.0, 20.0], atol=0.06)
    np.testing.assert_allclose(zs.std(axis=0), [1.0, 1.0], rtol=0.05)


def test_depth_reading_becomes_a_d_ref_observation_in_the_river_only() -> None:
    vehicles = np.array([[-60.0, 0.0, 0.0, 0.0], [-20.0, 0.0, 0.0, 0.0]])
    cfg = dataclasses.replace(S.sensor, depth_var_m2=1e-12)
    z = sensing.observe_depth(vehicles, 5.3, S.terrain, cfg, np.random.default_rng(0))
    assert np.isnan(z[0])  # on land: no measurement (eq 2)
    assert z[1] == pytest.approx(5.3, abs=1e-5)  # depth 3.3 m + known elevation 2 m

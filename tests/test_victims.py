"""Numpy victims: eq (5)'s step with its matrices kept gives ``world.target_step``'s bits and draws."""

from __future__ import annotations

import numpy as np
import pytest

from aavsim import world
from aavsim.sim.victims import Eq5Step


@pytest.mark.parametrize(("step_s", "q_a"), [(1.0, 0.05), (0.5, 0.3), (2.0, 0.0)])
@pytest.mark.parametrize("shape", [(3, 4), (1, 4), (4,), (2, 3, 4)])
def test_eq5_step_gives_target_steps_bits_and_leaves_the_stream_where_it_does(
        step_s: float, q_a: float, shape: tuple[int, ...]) -> None:
    eq5 = Eq5Step.of(step_s, q_a)
    for seed in range(50):
        x = np.random.default_rng(1000 + seed).normal(0.0, 30.0, shape)
        ref_rng, rng = np.random.default_rng(seed), np.random.default_rng(seed)
        want = world.target_step(x, step_s, q_a, ref_rng)
        got = eq5(x, rng)
        assert got.shape == want.shape
        assert got.tobytes() == want.tobytes()
        assert rng.random() == ref_rng.random()  # the same number of draws

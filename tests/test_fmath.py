"""aavsim.fmath: the C library's log, exp and atan2 element by element (the same bits on every
CPU), and a MuJoCo episode that does not depend on the CPU's SIMD level or BLAS kernel."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from aavsim import fmath

RNG = np.random.default_rng(7)
X = RNG.uniform(-30.0, 30.0, 20000)
Y = RNG.uniform(-30.0, 30.0, 20000)
POS = np.abs(X) * 10.0 ** RNG.uniform(-6.0, 3.0, X.size) + 1e-300


def test_log_exp_arctan2_are_the_c_library_functions_bit_for_bit() -> None:
    assert fmath.log(POS).tolist() == [math.log(v) for v in POS]
    assert fmath.exp(X).tolist() == [math.exp(v) for v in X]
    assert fmath.arctan2(Y, X).tolist() == [math.atan2(a, b) for a, b in zip(Y, X, strict=True)]


def test_edge_values_follow_numpy() -> None:
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        edges = np.array([0.0, -0.0, -1.0, np.inf, np.nan])
        np.testing.assert_array_equal(fmath.log(edges), np.log(edges))
        big = np.array([1000.0, -1000.0, np.inf, -np.inf])
        np.testing.assert_array_equal(fmath.exp(big), np.exp(big))
    corners = np.array([[0.0, 0.0], [0.0, -0.0], [1.0, -1.0], [-1.0, -1.0], [-0.0, -1.0]])
    np.testing.assert_array_equal(fmath.arctan2(corners[:, 0], corners[:, 1]),
                                  np.arctan2(corners[:, 0], corners[:, 1]))


def test_ufunc_arguments_broadcast_and_write_out() -> None:
    out = np.empty(3)
    assert fmath.log(np.array([1.0, math.e, 10.0]), out=out) is out
    assert out.tolist() == [0.0, 1.0, math.log(10.0)]
    assert fmath.arctan2(np.ones((2, 1)), np.ones(3)).shape == (2, 3)
    assert fmath.log(np.array([4.0], dtype=np.float32)).dtype == np.float64


def _numpy_dispatch() -> list[str]:
    core = getattr(np, "_core", None) or np.core  # numpy 2 / numpy 1.26
    mod = core._multiarray_umath
    found = mod.__cpu_features__
    return [f for f in mod.__cpu_dispatch__ if found.get(f)]


_EPISODE = """
import json
from aavsim.config import load_scenario
from aavsim.sim.episode import TIMING_KEYS, run_episode
r = run_episode(load_scenario("III"), "nbo", "mujoco", 3, max_steps=12)
print(json.dumps({k: v for k, v in r.summary().items() if k not in TIMING_KEYS}))
"""


def _run(env: dict[str, str]) -> dict[str, object]:
    out = subprocess.run([sys.executable, "-c", _EPISODE], env={**os.environ, **env}, check=True,
                         capture_output=True, text=True, timeout=300)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not _numpy_dispatch(), reason="numpy dispatches no SIMD code on this CPU")
def test_a_mujoco_episode_is_the_same_without_numpy_simd_and_on_another_blas_kernel() -> None:
    # With numpy's dispatched SIMD code switched off (what a CPU without AVX2 / AVX-512 runs)
    # and OpenBLAS on its generic x86-64 kernel, every bit of the summary is the same; before
    # aavsim.fmath and the start pose without LAPACK, the physics peaks differed here.
    native = _run({})
    plain = _run({"NPY_DISABLE_CPU_FEATURES": " ".join(_numpy_dispatch()), "OPENBLAS_CORETYPE": "Prescott"})
    assert plain == native
    assert native["physics"]["peak_contact_force_N"] > 0.0  # type: ignore[index]

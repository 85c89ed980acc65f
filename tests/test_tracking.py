"""Kalman tracking: consistency (NEES), predict-only covariance growth, and the compiled tracker
giving filterpy's bits (its kernels against numpy, whole episodes against filterpy, the numpy
transcription of filterpy the kernels are checked against at run time against filterpy)."""

from __future__ import annotations

import importlib.util
import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from aavsim import world
from aavsim.config import Scenario, load_scenario
from aavsim.sim import tracking
from aavsim.sim.episode import Observer, StepRecord, run_episode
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


# --- the compiled tracker: filterpy's bits --------------------------------------------------------


def _identical_summaries_cases() -> list[tuple[str, str, str, int]]:
    """The episodes of ``benchmarks/identical_summaries.py`` (scenario, planner, fidelity, seed)."""
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "identical_summaries.py"
    spec = importlib.util.spec_from_file_location("bench_identical_summaries", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return list(mod.CASES)


def _sparse(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Random normals with about a fifth of the entries exactly zero (some of them −0)."""
    a = rng.normal(size=shape) * 10.0 ** rng.uniform(-3, 3)
    return np.where(rng.random(shape) < 0.2, np.copysign(0.0, a), a)


def test_kernel_products_and_inverse_give_numpys_bits() -> None:
    k = tracking.kernels()
    rng = np.random.default_rng(3)
    shapes = [((4, 4), (4, 4)), ((4, 4), (4, 2)), ((2, 4), (4, 2)), ((4, 2), (2, 2)), ((4, 2), (2, 4))]
    for _ in range(500):
        for sa, sb in shapes:
            a, b = _sparse(rng, sa), _sparse(rng, sb)
            assert np.dot(a, b).tobytes() == k.matmul(a, b).tobytes()
            assert np.dot(a, np.ascontiguousarray(b.T).T).tobytes() == k.matmul(a, b).tobytes()  # as Fᵀ
        for shape in ((4, 4), (2, 4), (4, 2)):
            a, x = _sparse(rng, shape), _sparse(rng, shape[1:])
            assert np.dot(a, x).tobytes() == k.matvec(a, x).tobytes()
        s = rng.normal(size=(2, 2)) * 10.0 ** rng.uniform(-2, 2)
        for m in (s, s @ s.T + np.eye(2), s[::-1].copy(), -np.eye(2)):  # s[::-1]: the pivot swaps rows
            assert np.linalg.inv(m).tobytes() == k.inv2(m).tobytes()


def test_kernel_predict_and_update_give_filterpys_bits() -> None:
    k = tracking.kernels()
    rng = np.random.default_rng(5)
    for _ in range(200):
        kf = KalmanFilter(dim_x=4, dim_z=2)
        kf.F, kf.Q, kf.H = rng.normal(size=(4, 4)), _sparse(rng, (4, 4)), _sparse(rng, (2, 4))
        kf.R = np.diag(rng.uniform(0.1, 4.0, 2))
        a = rng.normal(size=(4, 4))
        kf.x, kf.P = rng.normal(size=4), a @ a.T + np.eye(4)
        x, p = kf.x.copy(), kf.P.copy()
        kf.predict()
        k.kf_predict(x, p, kf.F, kf.Q, k.work(4, 2))
        z = rng.normal(size=2)
        kf.update(z)
        k.kf_update(x, p, z, kf.H, kf.R, k.work(4, 2))
        assert (x.tobytes(), p.tobytes()) == (kf.x.tobytes(), kf.P.tobytes())


def _random_filter(rng: np.random.Generator, dim_x: int, dim_z: int) -> KalmanFilter:
    """A filterpy filter with random F, Q, H, R, x (1-d or a column) and P."""
    kf = KalmanFilter(dim_x=dim_x, dim_z=dim_z)
    kf.F, kf.Q, kf.H = rng.normal(size=(dim_x, dim_x)), _sparse(rng, (dim_x, dim_x)), _sparse(rng, (dim_z, dim_x))
    b = rng.normal(size=(dim_z, dim_z))
    kf.R = b @ b.T + np.diag(rng.uniform(0.1, 4.0, dim_z))
    a = rng.normal(size=(dim_x, dim_x))
    kf.x = rng.normal(size=dim_x) if rng.random() < 0.5 else rng.normal(size=(dim_x, 1))
    kf.P = a @ a.T + np.eye(dim_x)
    return kf


@pytest.mark.parametrize(("dim_x", "dim_z"), [(4, 2), (1, 1), (3, 1), (2, 2)])
def test_the_numpy_transcription_gives_filterpys_bits(dim_x: int, dim_z: int) -> None:
    rng = np.random.default_rng(11 + 10 * dim_x + dim_z)
    for _ in range(100):
        kf = _random_filter(rng, dim_x, dim_z)
        x, p = kf.x.copy(), kf.P.copy()
        for _ in range(4):  # predict-only steps and sequential updates
            kf.predict()
            x, p = tracking.filterpy_predict(x, p, kf.F, kf.Q)
            assert (x.tobytes(), p.tobytes(), x.shape) == (kf.x.tobytes(), kf.P.tobytes(), kf.x.shape)
            for _ in range(int(rng.integers(0, 3))):
                z = rng.normal(size=dim_z) if rng.random() < 0.5 else rng.normal(size=(dim_z, 1))
                kf.update(z)
                x, p = tracking.filterpy_update(x, p, z, kf.H, kf.R)
                assert (x.tobytes(), p.tobytes(), x.shape) == (kf.x.tobytes(), kf.P.tobytes(), kf.x.shape)


def test_the_trackers_start_from_filterpys_arrays() -> None:
    fixes = np.array([[0.0, 50.0], [-3.25, 71.5], [12.0, 40.0]])
    for name in ("I", "II", "III"):
        scenario = load_scenario(name)
        ref, fast = Tracker(scenario, fixes, compiled=False), Tracker(scenario, fixes, compiled=True)
        assert ref.means().tobytes() == fast.means().tobytes()
        assert ref.covs().tobytes() == fast.covs().tobytes()
        assert (ref.river.mean, ref.river.var) == (fast.river.mean, fast.river.var)
        kf, river = ref.targets[0].kf, ref.river
        assert isinstance(river, tracking.RiverTrack)
        assert [m.tobytes() for m in (kf.F, kf.Q, kf.H, kf.R)] == [m.tobytes() for m in fast._model]
        assert (float(river.kf.Q[0, 0]), float(river.kf.R[0, 0])) == fast._river_qr


class _Tracks(Observer):
    """Every step's track means, covariances and river estimate, as bytes."""

    def __init__(self) -> None:
        self.rows: list[tuple[bytes, ...]] = []

    def on_step(self, record: StepRecord, truth: Any) -> None:
        river = np.array([record.depth_ref_est_m, record.depth_ref_var_m2])
        self.rows.append((record.track_means.tobytes(), record.track_covs.tobytes(), river.tobytes()))


@pytest.mark.parametrize("case", _identical_summaries_cases(), ids=lambda c: "/".join(map(str, c)))
def test_compiled_tracker_gives_filterpys_bits_over_whole_episodes(
        case: tuple[str, str, str, int], monkeypatch: pytest.MonkeyPatch) -> None:
    scenario, planner, fidelity, seed = case
    got = {}
    for compiled in (False, True):
        monkeypatch.setattr(tracking, "COMPILED", compiled)
        tracks = _Tracks()
        result = run_episode(load_scenario(scenario), planner, fidelity, int(seed), observers=[tracks], max_steps=60)
        got[compiled] = (tracks.rows, result.depth_ref_est.tobytes())
    assert len(got[True][0]) == len(got[False][0]) > 0
    assert got[True] == got[False]


@pytest.mark.parametrize("compiled", [False, True])
def test_both_trackers_fuse_two_vehicles_sequentially(compiled: bool) -> None:
    tracker = Tracker(S, np.array([[0.0, 50.0], [10.0, 40.0]]), compiled=compiled)
    assert tracker.compiled is compiled
    fix = np.array([[[0.5, 49.0], [np.nan, np.nan]], [[0.2, 48.8], [np.nan, 39.0]]])  # half a fix: none
    tracker.step(fix, np.array([4.4, np.nan]))
    ref = Tracker(S, np.array([[0.0, 50.0], [10.0, 40.0]]), compiled=False)
    ref.step(fix, np.array([4.4, np.nan]))
    assert tracker.means().tobytes() == ref.means().tobytes()
    assert tracker.covs().tobytes() == ref.covs().tobytes()
    assert (tracker.river.mean, tracker.river.var) == (ref.river.mean, ref.river.var)
    assert np.trace(tracker.covs()[1]) > np.trace(tracker.covs()[0])  # target 1 was not seen


def test_trackers_compile_by_default_where_the_kernels_give_filterpys_bits() -> None:
    assert tracking.kernels_match_filterpy()  # this machine's OpenBLAS sums as the kernels do
    assert Tracker(S, np.array([[0.0, 50.0]])).compiled is tracking.COMPILED

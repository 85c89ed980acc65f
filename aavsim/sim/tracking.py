"""Tracking with filterpy: a constant-velocity Kalman filter per target and a scalar one for d_ref.

Target track j, state ξ = (p, ṗ, q, q̇), model eq (5)::

    predict:  ξ ← F ξ,           P ← F P Fᵀ + U_targ
    update:   K = P Hᵀ (H P Hᵀ + S)⁻¹,  ξ ← ξ + K (z − H ξ),  P ← (I − K H) P
    H = [[1, 0, 0, 0], [0, 0, 1, 0]],  S = σ² I

River track, model eq (4) with F = 1, Q = U_riv, H = 1, R = depth_var_m2.

In a step with no observation only the predict step runs (section 3.4). Several vehicles seeing
the same target in one step are fused by sequential updates.

filterpy is the reference. With :data:`COMPILED` (the default) a :class:`Tracker` keeps every
track's mean and covariance in arrays and steps them all in one compiled call
(:mod:`aavsim.sim._track_kernels`, numba), which repeats filterpy's numpy/OpenBLAS arithmetic
operation for operation: the same bits (``tests/test_tracking.py`` compares every track over the
episodes of ``benchmarks/identical_summaries.py``). The filters' matrices and first states are
always built by filterpy's :class:`TargetTrack` and :class:`RiverTrack`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from filterpy.kalman import KalmanFilter
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario

FloatArray = NDArray[np.float64]

#: Prior standard deviation of a new track's velocity about the river current (m/s).
INITIAL_VELOCITY_SIGMA_MPS = 1.0

_H_TARGET = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])

#: Whether trackers step their filters in the compiled kernel (the same bits as filterpy).
COMPILED = True

_KERNELS: list[Any] = []


_MATCHES: list[bool] = []


def kernels() -> Any:
    """:mod:`aavsim.sim._track_kernels`, imported on first use (numba compiles it)."""
    if not _KERNELS:
        from aavsim.sim import _track_kernels

        _KERNELS.append(_track_kernels)
    return _KERNELS[0]


def kernels_match_filterpy() -> bool:
    """Whether the compiled kernels give filterpy's bits on this machine, checked once per process.

    The kernels repeat the arithmetic of the OpenBLAS kernels numpy uses here (fused
    multiply–adds, pairwise sums); a machine whose BLAS sums otherwise would give other bits, so
    a few random filters (both orders of the 2×2 pivot) are stepped both ways first and trackers
    fall back to filterpy when any bit differs.
    """
    if not _MATCHES:
        k, rng, ok = kernels(), np.random.default_rng(27), True
        for n in range(8):
            kf = KalmanFilter(dim_x=4, dim_z=2)
            kf.F, kf.Q, kf.H = rng.normal(size=(4, 4)), rng.normal(size=(4, 4)), rng.normal(size=(2, 4))
            a, b = rng.normal(size=(4, 4)), rng.normal(size=(2, 2))
            kf.P, kf.R, kf.x = a @ a.T, b @ b.T + np.diag([n % 2, 1 - n % 2]) * 9.0, rng.normal(size=4)
            x, p, z = kf.x.copy(), kf.P.copy(), rng.normal(size=2)
            kf.predict()
            kf.update(z)
            k.kf_predict(x, p, kf.F, kf.Q, k.work(4, 2))
            k.kf_update(x, p, z, kf.H, kf.R, k.work(4, 2))
            ok = ok and x.tobytes() == kf.x.tobytes() and p.tobytes() == kf.P.tobytes()
        _MATCHES.append(ok)
    return _MATCHES[0]


class TargetTrack:
    """One target's constant-velocity Kalman filter."""

    def __init__(self, first_fix: FloatArray, velocity_prior: FloatArray, scenario: Scenario) -> None:
        T = scenario.episode.step_s
        sigma = scenario.sensor.target_sigma_m
        kf = KalmanFilter(dim_x=4, dim_z=2)
        kf.F = world.target_transition(T)
        kf.Q = world.target_process_noise(T, scenario.target_motion.accel_noise_m2ps3)
        kf.H = _H_TARGET.copy()
        kf.R = sigma**2 * np.eye(2)
        kf.x = np.array([first_fix[0], velocity_prior[0], first_fix[1], velocity_prior[1]])
        sv2 = INITIAL_VELOCITY_SIGMA_MPS**2
        kf.P = np.diag([sigma**2, sv2, sigma**2, sv2])
        self.kf = kf

    def predict(self) -> None:
        self.kf.predict()

    def update(self, z: FloatArray) -> None:
        self.kf.update(np.asarray(z, dtype=float))

    @property
    def mean(self) -> FloatArray:
        return np.asarray(self.kf.x, dtype=float).reshape(4).copy()

    @property
    def cov(self) -> FloatArray:
        return np.asarray(self.kf.P, dtype=float).copy()


class RiverTrack:
    """Scalar Kalman filter on the reference depth d_ref."""

    def __init__(self, scenario: Scenario) -> None:
        kf = KalmanFilter(dim_x=1, dim_z=1)
        kf.F = np.eye(1)
        kf.Q = np.eye(1) * scenario.river.depth_walk_var_m2
        kf.H = np.eye(1)
        kf.R = np.eye(1) * scenario.sensor.depth_var_m2
        kf.x = np.array([[scenario.river.depth_ref_m]])
        kf.P = np.eye(1) * scenario.sensor.depth_var_m2
        self.kf = kf

    def predict(self) -> None:
        self.kf.predict()

    def update(self, z: float) -> None:
        self.kf.update(np.array([[float(z)]]))

    @property
    def mean(self) -> float:
        return float(np.asarray(self.kf.x).reshape(-1)[0])

    @property
    def var(self) -> float:
        return float(np.asarray(self.kf.P).reshape(-1)[0])


class RiverEstimate:
    """The d_ref track's mean and variance, read from a compiled tracker's state ``(x, P)``."""

    def __init__(self, state: FloatArray) -> None:
        self._state = state

    @property
    def mean(self) -> float:
        return float(self._state[0])

    @property
    def var(self) -> float:
        return float(self._state[1])


class Tracker:
    """All tracks of one episode: the fusion node of the paper's section 1.

    Args:
        scenario: the scenario (sensor noise, target motion, river).
        first_fixes: (M, 2) each target's first position fix.
        compiled: step the filters in the compiled kernel or with filterpy (the reference; then
            :attr:`targets` holds the filters). Default: :data:`COMPILED`, when the kernels
            give filterpy's bits on this machine (:func:`kernels_match_filterpy`).
    """

    def __init__(self, scenario: Scenario, first_fixes: FloatArray, *, compiled: bool | None = None) -> None:
        self.compiled = (COMPILED and kernels_match_filterpy()) if compiled is None else bool(compiled)
        river = RiverTrack(scenario)
        model = world.WorldModel.planner_view(scenario)
        fixes = np.asarray(first_fixes, dtype=float)
        vel = model.current(fixes[:, 0], fixes[:, 1], river.mean)
        targets = [TargetTrack(fixes[j], vel[j], scenario) for j in range(fixes.shape[0])]
        self.river: RiverTrack | RiverEstimate = river
        self.targets: list[TargetTrack] = targets
        if not self.compiled:
            return
        kf = targets[0].kf if targets else TargetTrack(np.zeros(2), np.zeros(2), scenario).kf
        self._model = tuple(np.ascontiguousarray(m, dtype=float) for m in (kf.F, kf.Q, kf.H, kf.R))
        self._x = np.array([t.mean for t in targets], dtype=float).reshape(-1, 4)
        self._p = np.array([t.cov for t in targets], dtype=float).reshape(-1, 4, 4)
        self._river = np.array([river.mean, river.var])
        self._river_qr = (float(river.kf.Q[0, 0]), float(river.kf.R[0, 0]))
        self.river, self.targets = RiverEstimate(self._river), []

    def step(self, target_obs: FloatArray, depth_obs: FloatArray) -> None:
        """Predict every track one period, then update with this step's observations.

        Args:
            target_obs: (N, M, 2) per-vehicle target fixes, NaN where there was none.
            depth_obs: (N,) per-vehicle d_ref observations, NaN for vehicles on land.
        """
        if self.compiled:
            kernels().step_all(self._x, self._p, *self._model, np.ascontiguousarray(target_obs, dtype=float),
                               self._river, *self._river_qr, np.ascontiguousarray(depth_obs, dtype=float))
            return
        self._step_filterpy(target_obs, depth_obs)

    def _step_filterpy(self, target_obs: FloatArray, depth_obs: FloatArray) -> None:
        """:meth:`step` with filterpy's filters (the reference)."""
        river = self.river
        assert isinstance(river, RiverTrack)
        river.predict()
        depth = np.asarray(depth_obs, dtype=float)
        for z in depth[np.isfinite(depth)].tolist():
            river.update(z)
        obs = np.asarray(target_obs, dtype=float)
        seen = np.isfinite(obs).all(axis=2).T.tolist()  # (M, N): vehicle i has a fix of target j
        for j, track in enumerate(self.targets):
            track.predict()
            for i, ok in enumerate(seen[j]):
                if ok:
                    track.update(obs[i, j, :])

    def means(self) -> FloatArray:
        """(M, 4) track means."""
        if self.compiled:
            return self._x.copy()
        return np.array([t.mean for t in self.targets]).reshape(-1, 4)

    def covs(self) -> FloatArray:
        """(M, 4, 4) track covariances."""
        if self.compiled:
            return self._p.copy()
        return np.array([t.cov for t in self.targets]).reshape(-1, 4, 4)

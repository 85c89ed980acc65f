"""Tracking: a constant-velocity Kalman filter per target and a scalar one for d_ref.

Target track j, state ξ = (p, ṗ, q, q̇), model eq (5)::

    predict:  ξ ← F ξ,           P ← F P Fᵀ + U_targ
    update:   K = P Hᵀ (H P Hᵀ + S)⁻¹,  ξ ← ξ + K (z − H ξ),  P ← (I − K H) P (I − K H)ᵀ + K S Kᵀ
    H = [[1, 0, 0, 0], [0, 0, 1, 0]],  S = σ² I

River track, model eq (4) with F = 1, Q = U_riv, H = 1, R = depth_var_m2.

In a step with no observation only the predict step runs (section 3.4). Several vehicles seeing
the same target in one step are fused by sequential updates.

:class:`KalmanFilter` is filterpy's ``KalmanFilter.predict``/``update`` (Joseph-form covariance
update) operation for operation, the same numpy calls on the same arrays, without its
bookkeeping (prior/posterior copies, likelihood caches), so the tracks are bit-identical to
filterpy's (``tests/test_tracking.py`` checks it).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario

FloatArray = NDArray[np.float64]

#: Prior standard deviation of a new track's velocity about the river current (m/s).
INITIAL_VELOCITY_SIGMA_MPS = 1.0

_H_TARGET = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])


class KalmanFilter:
    """Linear Kalman filter: state x, covariance P, model F, Q, H, R (filterpy's update order).

    Args:
        x: the initial state, (n,) or (n, 1) (the measurements then have the same form).
        P, F, Q: (n, n) covariance, transition and process noise.
        H, R: (m, n) measurement matrix and (m, m) measurement noise.
    """

    def __init__(self, x: FloatArray, P: FloatArray, F: FloatArray, Q: FloatArray, H: FloatArray,
                 R: FloatArray) -> None:
        self.x, self.P, self.F, self.Q, self.H, self.R = x, P, F, Q, H, R
        self._I = np.eye(P.shape[0])

    def predict(self) -> None:
        """``x ← F x``, ``P ← F P Fᵀ + Q``."""
        F = self.F
        self.x = np.dot(F, self.x)
        self.P = np.dot(np.dot(F, self.P), F.T) + self.Q

    def update(self, z: FloatArray) -> None:
        """Fuse one measurement z (shaped like H x): the gain, the state and the Joseph-form
        covariance ``(I − K H) P (I − K H)ᵀ + K R Kᵀ``."""
        H, R, dot = self.H, self.R, np.dot
        y = z - dot(H, self.x)
        PHT = dot(self.P, H.T)
        S = dot(H, PHT) + R
        K = dot(PHT, np.linalg.inv(S))
        self.x = self.x + dot(K, y)
        I_KH = self._I - dot(K, H)
        self.P = dot(dot(I_KH, self.P), I_KH.T) + dot(dot(K, R), K.T)


class TargetTrack:
    """One target's constant-velocity Kalman filter."""

    def __init__(self, first_fix: FloatArray, velocity_prior: FloatArray, scenario: Scenario) -> None:
        T = scenario.episode.step_s
        sigma = scenario.sensor.target_sigma_m
        sv2 = INITIAL_VELOCITY_SIGMA_MPS**2
        self.kf = KalmanFilter(
            x=np.array([first_fix[0], velocity_prior[0], first_fix[1], velocity_prior[1]], dtype=float),
            P=np.diag([sigma**2, sv2, sigma**2, sv2]), F=world.target_transition(T),
            Q=world.target_process_noise(T, scenario.target_motion.accel_noise_m2ps3), H=_H_TARGET.copy(),
            R=sigma**2 * np.eye(2))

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
    """Scalar Kalman filter on the reference depth d_ref (eq 4: F = H = 1).

    The filter's 1 × 1 matrix products are single multiplications, so it runs on floats with
    :class:`KalmanFilter`'s operations in its order (bit-identical, ``tests/test_tracking.py``)::

        predict:  P ← P + Q
        update:   S = P + R,  K = P · (1 / S),  x ← x + K (z − x),
                  P ← ((1 − K) P)(1 − K) + (K R) K
    """

    def __init__(self, scenario: Scenario) -> None:
        self.x = float(scenario.river.depth_ref_m)
        self.P = float(scenario.sensor.depth_var_m2)
        self.Q = float(scenario.river.depth_walk_var_m2)
        self.R = float(scenario.sensor.depth_var_m2)

    def predict(self) -> None:
        self.P = self.P + self.Q

    def update(self, z: float) -> None:
        P, R = self.P, self.R
        K = P * (1.0 / (P + R))
        self.x = self.x + K * (float(z) - self.x)
        a = 1.0 - K
        self.P = (a * P) * a + (K * R) * K

    @property
    def mean(self) -> float:
        return self.x

    @property
    def var(self) -> float:
        return self.P


class Tracker:
    """All tracks of one episode: the fusion node of the paper's section 1."""

    def __init__(self, scenario: Scenario, first_fixes: FloatArray) -> None:
        """Start a track per target from its first position fix (M, 2)."""
        self.river = RiverTrack(scenario)
        model = world.WorldModel.planner_view(scenario)
        fixes = np.asarray(first_fixes, dtype=float)
        vel = model.current(fixes[:, 0], fixes[:, 1], self.river.mean)
        self.targets = [TargetTrack(fixes[j], vel[j], scenario) for j in range(fixes.shape[0])]

    def step(self, target_obs: FloatArray, depth_obs: FloatArray) -> None:
        """Predict every track one period, then update with this step's observations.

        Args:
            target_obs: (N, M, 2) per-vehicle target fixes, NaN where there was none.
            depth_obs: (N,) per-vehicle d_ref observations, NaN for vehicles on land.
        """
        self.river.predict()
        depth = np.asarray(depth_obs, dtype=float)
        for z in depth[np.isfinite(depth)].tolist():
            self.river.update(z)
        obs = np.asarray(target_obs, dtype=float)
        seen = np.isfinite(obs).all(axis=2).T.tolist()  # (M, N): vehicle i has a fix of target j
        for j, track in enumerate(self.targets):
            kf = track.kf
            kf.predict()
            for i, ok in enumerate(seen[j]):
                if ok:
                    kf.update(obs[i, j, :])

    def means(self) -> FloatArray:
        """(M, 4) track means."""
        return np.array([t.kf.x for t in self.targets], dtype=float).reshape(-1, 4)

    def covs(self) -> FloatArray:
        """(M, 4, 4) track covariances."""
        return np.array([t.kf.P for t in self.targets], dtype=float).reshape(-1, 4, 4)

"""Tracking: a constant-velocity Kalman filter per target and a scalar one for d_ref.

Target track j, state ξ = (p, ṗ, q, q̇), model eq (5)::

    predict:  ξ ← F ξ,           P ← F P Fᵀ + U_targ
    update:   K = P Hᵀ (H P Hᵀ + S)⁻¹,  ξ ← ξ + K (z − H ξ),  P ← (I − K H) P
    H = [[1, 0, 0, 0], [0, 0, 1, 0]],  S = σ² I

River track, model eq (4) with F = 1, Q = U_riv, H = 1, R = depth_var_m2.

In a step with no observation only the predict step runs (section 3.4). Several vehicles seeing
the same target in one step are fused by sequential updates.

filterpy's :class:`~filterpy.kalman.KalmanFilter` is the reference: ``Tracker(..., compiled=False)``
steps filterpy's filters (:class:`TargetTrack`, :class:`RiverTrack`; filterpy is imported then,
not before: with SciPy's stats, linalg and sparse it takes about half a second). With
:data:`COMPILED` (the default) a :class:`Tracker` keeps every track's mean and covariance in arrays
and steps them all in one compiled call (:mod:`aavsim.sim._track_kernels`, numba), which repeats
filterpy's numpy/OpenBLAS arithmetic operation for operation: the same bits
(``tests/test_tracking.py`` compares every track with filterpy's over the episodes of
``benchmarks/identical_summaries.py``). Both start from the same arrays, :func:`target_model`,
:func:`target_prior` and :func:`river_model`; the compiled path never imports filterpy.
:func:`kernels_match_filterpy` checks the kernels once per process against
:func:`filterpy_predict` and :func:`filterpy_update`, a numpy transcription of filterpy's
``predict`` and ``update`` (the same numpy calls in the same order; ``tests/test_tracking.py``
checks it against filterpy bit for bit).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy import dot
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


def kalman_filter(dim_x: int, dim_z: int) -> Any:
    """A new filterpy ``KalmanFilter`` (the reference), filterpy imported on first use."""
    from filterpy.kalman import KalmanFilter

    return KalmanFilter(dim_x=dim_x, dim_z=dim_z)


# --- filterpy's KalmanFilter.predict/update in numpy (the reference, transcribed) -----------------


def filterpy_predict(x: FloatArray, p: FloatArray, f: FloatArray, q: FloatArray,
                     alpha_sq: float = 1.0) -> tuple[FloatArray, FloatArray]:
    """filterpy's ``KalmanFilter.predict()`` (2.0.0; no control input) in numpy: the new ``(x, P)``.

    filterpy's lines: ``x = dot(F, x)``, ``P = _alpha_sq * dot(dot(F, P), F.T) + Q`` (``_alpha_sq``
    is 1 unless fading memory is asked for); the prior copies it keeps change no bit.
    """
    x = dot(f, x)
    p = alpha_sq * dot(dot(f, p), f.T) + q
    return x, p


def _reshape_z(z: Any, dim_z: int, ndim: int) -> Any:
    """filterpy's ``filterpy.common.reshape_z``: ``z`` as a (dim_z, 1) column, then with ``x``'s ndim."""
    z = np.atleast_2d(z)
    if z.shape[1] == dim_z:
        z = z.T
    if z.shape != (dim_z, 1):
        raise ValueError(f"z (shape {z.shape}) must be convertible to shape ({dim_z}, 1)")
    if ndim == 1:
        z = z[:, 0]
    if ndim == 0:
        z = z[0, 0]
    return z


def filterpy_update(x: FloatArray, p: FloatArray, z: Any, h: FloatArray,
                    r: FloatArray) -> tuple[FloatArray, FloatArray]:
    """filterpy's ``KalmanFilter.update(z)`` (2.0.0; the filter's own H and R) in numpy: the new
    ``(x, P)``, Joseph form.

    filterpy's lines, in order: ``z = reshape_z(z, dim_z, x.ndim)``, ``y = z - dot(H, x)``,
    ``PHT = dot(P, H.T)``, ``S = dot(H, PHT) + R``, ``SI = inv(S)`` (``numpy.linalg.inv``),
    ``K = dot(PHT, SI)``, ``x = x + dot(K, y)``, ``I_KH = I - dot(K, H)`` (``I = eye(dim_x)``),
    ``P = dot(dot(I_KH, P), I_KH.T) + dot(dot(K, R), K.T)``; the copies of ``z``, ``x`` and ``P`` it
    keeps change no bit.
    """
    z = _reshape_z(z, h.shape[0], np.ndim(x))
    y = z - dot(h, x)
    pht = dot(p, h.T)
    s = dot(h, pht) + r
    si = np.linalg.inv(s)
    k = dot(pht, si)
    x = x + dot(k, y)
    i_kh = np.eye(np.shape(p)[0]) - dot(k, h)
    p = dot(dot(i_kh, p), i_kh.T) + dot(dot(k, r), k.T)
    return x, p


def kernels_match_filterpy() -> bool:
    """Whether the compiled kernels give filterpy's bits on this machine, checked once per process.

    The kernels repeat the arithmetic of the OpenBLAS kernels numpy uses here (fused
    multiply–adds, pairwise sums); a machine whose BLAS sums otherwise would give other bits, so
    a few random filters (both orders of the 2×2 pivot) are stepped by the kernels and by
    :func:`filterpy_predict` and :func:`filterpy_update` (filterpy's own numpy calls, without
    importing filterpy) first, and trackers fall back to filterpy when any bit differs.
    """
    if not _MATCHES:
        k, rng, ok = kernels(), np.random.default_rng(27), True
        for n in range(8):
            f, q, h = rng.normal(size=(4, 4)), rng.normal(size=(4, 4)), rng.normal(size=(2, 4))
            a, b = rng.normal(size=(4, 4)), rng.normal(size=(2, 2))
            p0, r, x0 = a @ a.T, b @ b.T + np.diag([n % 2, 1 - n % 2]) * 9.0, rng.normal(size=4)
            x, p, z = x0.copy(), p0.copy(), rng.normal(size=2)
            ref_x, ref_p = filterpy_update(*filterpy_predict(x0, p0, f, q), z, h, r)
            k.kf_predict(x, p, f, q, k.work(4, 2))
            k.kf_update(x, p, z, h, r, k.work(4, 2))
            ok = ok and x.tobytes() == ref_x.tobytes() and p.tobytes() == ref_p.tobytes()
        _MATCHES.append(ok)
    return _MATCHES[0]


# --- the filters' matrices and first states (both trackers) ---------------------------------------


def target_model(scenario: Scenario) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """A target filter's ``(F, Q, H, R)``: eq (5)'s transition and process noise, H picking the
    positions, ``R = σ² I`` (the arrays :class:`TargetTrack` gives filterpy)."""
    T = scenario.episode.step_s
    sigma = scenario.sensor.target_sigma_m
    f = world.target_transition(T)
    q = world.target_process_noise(T, scenario.target_motion.accel_noise_m2ps3)
    return f, q, _H_TARGET.copy(), sigma**2 * np.eye(2)


def target_prior(first_fix: FloatArray, velocity_prior: FloatArray,
                 scenario: Scenario) -> tuple[FloatArray, FloatArray]:
    """A new target track's ``(x, P)``: the first fix with the prior velocity, ``P`` diagonal (σ² on
    the positions, :data:`INITIAL_VELOCITY_SIGMA_MPS`² on the velocities)."""
    sigma = scenario.sensor.target_sigma_m
    x = np.array([first_fix[0], velocity_prior[0], first_fix[1], velocity_prior[1]])
    sv2 = INITIAL_VELOCITY_SIGMA_MPS**2
    return x, np.diag([sigma**2, sv2, sigma**2, sv2])


def river_model(scenario: Scenario) -> dict[str, FloatArray]:
    """The d_ref filter's 1×1 ``x``, ``P``, ``F``, ``Q``, ``H`` and ``R`` (eq (4); the arrays
    :class:`RiverTrack` gives filterpy)."""
    depth_var = scenario.sensor.depth_var_m2
    return {"x": np.array([[scenario.river.depth_ref_m]]), "P": np.eye(1) * depth_var, "F": np.eye(1),
            "Q": np.eye(1) * scenario.river.depth_walk_var_m2, "H": np.eye(1), "R": np.eye(1) * depth_var}


# --- filterpy's filters (the reference) -----------------------------------------------------------


class TargetTrack:
    """One target's constant-velocity Kalman filter: filterpy's (the reference)."""

    def __init__(self, first_fix: FloatArray, velocity_prior: FloatArray, scenario: Scenario) -> None:
        kf = kalman_filter(4, 2)
        kf.F, kf.Q, kf.H, kf.R = target_model(scenario)
        kf.x, kf.P = target_prior(first_fix, velocity_prior, scenario)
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
    """Scalar Kalman filter on the reference depth d_ref: filterpy's (the reference)."""

    def __init__(self, scenario: Scenario) -> None:
        kf = kalman_filter(1, 1)
        m = river_model(scenario)
        kf.F, kf.Q, kf.H, kf.R, kf.x, kf.P = m["F"], m["Q"], m["H"], m["R"], m["x"], m["P"]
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
        river = river_model(scenario)
        model = world.WorldModel.planner_view(scenario)
        fixes = np.asarray(first_fixes, dtype=float)
        vel = model.current(fixes[:, 0], fixes[:, 1], float(river["x"][0, 0]))
        if not self.compiled:
            self.river: RiverTrack | RiverEstimate = RiverTrack(scenario)
            self.targets: list[TargetTrack] = [TargetTrack(fixes[j], vel[j], scenario) for j in range(fixes.shape[0])]
            return
        # The arrays filterpy's filters get (TargetTrack, RiverTrack), read as their mean and cov.
        priors = [target_prior(fixes[j], vel[j], scenario) for j in range(fixes.shape[0])]
        self._model = tuple(np.ascontiguousarray(m, dtype=float) for m in target_model(scenario))
        self._x = np.array([np.asarray(x, dtype=float).reshape(4) for x, _ in priors], dtype=float).reshape(-1, 4)
        self._p = np.array([np.asarray(p, dtype=float) for _, p in priors], dtype=float).reshape(-1, 4, 4)
        self._river = np.array([float(river["x"].reshape(-1)[0]), float(river["P"].reshape(-1)[0])])
        self._river_qr = (float(river["Q"][0, 0]), float(river["R"][0, 0]))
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

"""Turbulent drift of a floating victim: the true world's victim motion, shared by every fidelity
that carries victims with the river (numpy ``current`` victims and MuJoCo bodies).

A victim moves with the local surface current plus a turbulent velocity perturbation ``u``
(per horizontal axis), an Ornstein–Uhlenbeck process::

    du = −u/τ dt + sqrt(q_a) dW

Its exact discretisation over a step Δt is::

    u_{n+1} = a·u_n + sqrt(q_a·τ/2·(1 − a²))·ξ,   a = exp(−Δt/τ),  ξ ~ N(0, 1)

For t ≪ τ the variance of ``u`` grows as q_a·t: the white-noise-acceleration statistics of the
paper's eq (5) (``target_motion.accel_noise_m2ps3``), so the tracker's constant-velocity model is
as right about these victims as about the paper's. Unlike eq (5) the perturbation stays bounded
(stationary variance q_a·τ/2), so a victim never random-walks away from the current. With
τ = 600 s the variance after 60 s is (1 − e^{−0.2})/0.2 = 0.906 of q_a·t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: Correlation time τ of the turbulent perturbation, in seconds (see the module docstring).
CORRELATION_TIME_S = 600.0


@dataclass(frozen=True)
class Turbulence:
    """Parameters of the turbulent velocity perturbation.

    Attributes:
        accel_noise_m2ps3: q_a, the eq (5) white-noise acceleration intensity (m²/s³).
        correlation_time_s: τ, the OU correlation time (s).
    """

    accel_noise_m2ps3: float
    correlation_time_s: float = CORRELATION_TIME_S

    def decay(self, dt_s: float) -> float:
        """a = exp(−Δt/τ)."""
        return math.exp(-dt_s / self.correlation_time_s)

    def step_sigma_mps(self, dt_s: float) -> float:
        """Standard deviation of the innovation over Δt, in m/s."""
        a = self.decay(dt_s)
        return math.sqrt(self.accel_noise_m2ps3 * self.correlation_time_s / 2.0 * (1.0 - a * a))

    def step(self, u_mps: ArrayLike, dt_s: float, rng: np.random.Generator) -> FloatArray:
        """Advance perturbations ``u`` (..., 2) by ``dt_s``, drawing one normal per component."""
        u = np.asarray(u_mps, dtype=float)
        return self.decay(dt_s) * u + self.step_sigma_mps(dt_s) * rng.standard_normal(u.shape)

    def variance_m2ps2(self, t_s: ArrayLike) -> FloatArray:
        """Variance of each component of ``u`` after ``t_s`` from u = 0: q_a·τ/2·(1 − e^{−2t/τ})."""
        t = np.asarray(t_s, dtype=float)
        tau = self.correlation_time_s
        return self.accel_noise_m2ps3 * tau / 2.0 * (1.0 - np.exp(-2.0 * t / tau))

"""Compiled Kalman predict/update of every track of an episode (numba), the same bits as filterpy.

filterpy's :class:`~filterpy.kalman.KalmanFilter` (the reference, :mod:`aavsim.sim.tracking`) runs
numpy's ``dot``, which for these small matrices calls the bundled OpenBLAS, and ``linalg.inv``
(LAPACK ``gesv``, OpenBLAS's own ``getrf``/``getrs``). Their summation orders were measured on this
machine kind and are repeated here operation for operation (``tests/test_tracking.py`` compares
every track mean and covariance bit for bit over whole episodes):

- matrix product ``C = A B`` (``dgemm``): for each entry a chain of fused multiply–adds along the
  inner index from +0, ``s = 0; s = fma(a_l, b_l, s)`` for ``l = 0 … k−1`` (so an exact −0
  product gives +0);
- matrix–vector product ``y = A x`` (``dgemv``) of length 4: the rounded products summed in
  pairs and added to ``y = +0``, ``0 + ((a₀x₀ + a₂x₂) + (a₁x₁ + a₃x₃))``; of length 2:
  ``0 + fma(a₀, x₀, a₁x₁)``;
- 2×2 inverse: LU with partial pivoting (row swap when ``|s₁₀| > |s₀₀|``), the pivots' reciprocals
  multiplied in (``l = s₁₀·(1/u₀₀)``, ``u₁₁ = s₁₁ − l·s₀₁``), then forward and back substitution
  of each column of the identity, ``x₁ = (e₁ − l e₀)·(1/u₁₁)``, ``x₀ = (e₀ − s₀₁ x₁)·(1/u₀₀)``;
- 1×1 products are one rounded product, the 1×1 inverse ``1/s``.

The fused multiply–add is LLVM's ``llvm.fma.f64`` (always the correctly rounded ``a·b + c``);
nothing else is fused or reordered (no ``fastmath``). These orders are those of the OpenBLAS
kernels numpy picks on this machine kind (an AVX-512 x86-64; ``DYNAMIC_ARCH`` chooses by CPU):
another CPU could sum otherwise, so :func:`aavsim.sim.tracking.kernels_match_filterpy` steps a few
filters both ways once per process (the kernels and :func:`aavsim.sim.tracking.filterpy_update`'s
numpy transcription of filterpy, which needs no filterpy import) and trackers keep filterpy where a
bit differs. The kernels write into a scratch (:func:`work`) instead of allocating per update.

filterpy's steps (``alpha_sq = 1``, no control input), per track::

    predict:  x ← F x,   P ← (F P) Fᵀ + Q
    update:   y = z − H x,  PHᵀ = P Hᵀ,  S = H PHᵀ + R,  K = PHᵀ S⁻¹,  x ← x + K y,
              P ← ((I − K H) P)(I − K H)ᵀ + (K R) Kᵀ          (Joseph form)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic as _intrinsic
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: numba's ``intrinsic`` (untyped for mypy, as in :mod:`aavsim.physics._kernels`).
intrinsic: Any = _intrinsic


@intrinsic
def fma(typingctx: object, a: types.Float, b: types.Float, c: types.Float) -> object:  # pragma: no cover
    """``a·b + c`` rounded once (``llvm.fma.f64``)."""
    def codegen(context: Any, builder: ir.IRBuilder, sig: object, args: list[ir.Value]) -> ir.Value:
        return builder.fma(args[0], args[1], args[2])
    return types.float64(types.float64, types.float64, types.float64), codegen


@njit(cache=True, nogil=True)
def matmul_into(a: FloatArray, b: FloatArray, c: FloatArray, bt: bool) -> None:  # pragma: no cover
    """``c = numpy.dot(a, b)`` (or ``numpy.dot(a, b.T)`` when ``bt``) of small matrices as
    OpenBLAS's ``dgemm``: an fma chain per entry along the inner index, from +0."""
    n, k = a.shape
    m = c.shape[1]
    for i in range(n):
        for j in range(m):
            s = 0.0
            for l in range(k):
                s = fma(a[i, l], b[j, l] if bt else b[l, j], s)
            c[i, j] = s


@njit(cache=True, nogil=True)
def matmul(a: FloatArray, b: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    """``numpy.dot(a, b)``, a new array (:func:`matmul_into`)."""
    c = np.empty((a.shape[0], b.shape[1]))
    matmul_into(a, b, c, False)
    return c


@njit(cache=True, nogil=True)
def matvec_into(a: FloatArray, x: FloatArray, y: FloatArray) -> None:  # pragma: no cover - compiled
    """``y = numpy.dot(a, x)`` with ``x`` of length 4 or 2, as OpenBLAS's ``dgemv``."""
    n, k = a.shape
    for i in range(n):
        if k == 4:
            y[i] = 0.0 + ((a[i, 0] * x[0] + a[i, 2] * x[2]) + (a[i, 1] * x[1] + a[i, 3] * x[3]))
        else:
            y[i] = 0.0 + fma(a[i, 0], x[0], a[i, 1] * x[1])


@njit(cache=True, nogil=True)
def matvec(a: FloatArray, x: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    """``numpy.dot(a, x)``, a new array (:func:`matvec_into`)."""
    y = np.empty(a.shape[0])
    matvec_into(a, x, y)
    return y


@njit(cache=True, nogil=True)
def inv2_into(s: FloatArray, out: FloatArray) -> None:  # pragma: no cover - compiled
    """``out = numpy.linalg.inv(s)`` of a 2×2 matrix, as OpenBLAS's ``getrf`` + ``getrs`` (see the
    module)."""
    a, b, c, d = s[0, 0], s[0, 1], s[1, 0], s[1, 1]
    swap = abs(c) > abs(a)
    if swap:
        a, b, c, d = c, d, a, b
    ia = 1.0 / a
    lo = c * ia
    iu = 1.0 / (d - lo * b)
    for col in range(2):
        e0 = 1.0 if (col == 0) != swap else 0.0
        e1 = 1.0 - e0
        x1 = (e1 - lo * e0) * iu
        out[1, col] = x1
        out[0, col] = (e0 - b * x1) * ia


@njit(cache=True, nogil=True)
def inv2(s: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    """``numpy.linalg.inv`` of a 2×2 matrix, a new array (:func:`inv2_into`)."""
    out = np.empty((2, 2))
    inv2_into(s, out)
    return out


@njit(cache=True, nogil=True)
def work(n: int, m: int) -> tuple[FloatArray, FloatArray]:  # pragma: no cover - compiled
    """Scratch of :func:`kf_predict` and :func:`kf_update` for an ``n``-d state and an ``m``-d
    measurement (2m ≤ n): matrices (7, n, n) and vectors (2, n)."""
    assert 2 * m <= n
    return np.empty((7, n, n)), np.empty((2, n))


@njit(cache=True, nogil=True)
def kf_predict(x: FloatArray, p: FloatArray, f: FloatArray, q: FloatArray,
               w: tuple[FloatArray, FloatArray]) -> None:  # pragma: no cover - compiled
    """filterpy's ``predict`` in place: ``x ← F x``, ``P ← (F P) Fᵀ + Q`` (scratch ``w``: :func:`work`)."""
    mats, vecs = w
    fx, fp = vecs[0], mats[0]
    matvec_into(f, x, fx)
    x[:] = fx
    matmul_into(f, p, fp, False)
    matmul_into(fp, f, p, True)
    p += q


@njit(cache=True, nogil=True)
def kf_update(x: FloatArray, p: FloatArray, z: FloatArray, h: FloatArray, r: FloatArray,
              w: tuple[FloatArray, FloatArray]) -> None:  # pragma: no cover - compiled
    """filterpy's ``update`` in place (Joseph form; scratch ``w``: :func:`work`)."""
    mats, vecs = w
    n, m = x.shape[0], z.shape[0]
    pht, s, s_in, k, kr = mats[0, :, :m], mats[1, :m, :m], mats[1, m:2 * m, :m], mats[2, :, :m], mats[3, :, :m]
    i_kh, t, u = mats[4], mats[5], mats[6]
    y, ky = vecs[0, :m], vecs[1]
    matvec_into(h, x, y)
    for a in range(m):
        y[a] = z[a] - y[a]
    matmul_into(p, h, pht, True)
    matmul_into(h, pht, s_in, False)
    s_in += r
    inv2_into(s_in, s)
    matmul_into(pht, s, k, False)
    matvec_into(k, y, ky)
    x += ky
    matmul_into(k, h, t, False)
    for a in range(n):
        for b in range(n):
            i_kh[a, b] = (1.0 if a == b else 0.0) - t[a, b]
    matmul_into(i_kh, p, t, False)
    matmul_into(t, i_kh, u, True)
    matmul_into(k, r, kr, False)
    matmul_into(kr, k, t, True)
    for a in range(n):
        for b in range(n):
            p[a, b] = u[a, b] + t[a, b]


@njit(cache=True, nogil=True)
def river_step(river: FloatArray, q: float, r: float, depth: FloatArray) -> None:  # pragma: no cover
    """The scalar d_ref filter (F = H = 1) in place, ``river = (x, P)``: predict, then one update
    per finite reading in order, each filterpy's 1×1 update (``1·x``, ``1·P`` exact)."""
    x = 1.0 * river[0]
    pp = (1.0 * river[1]) * 1.0 + q
    for i in range(depth.size):
        z = depth[i]
        if not math.isfinite(z):
            continue
        y = z - 1.0 * x
        pht = pp * 1.0
        k = pht * (1.0 / (1.0 * pht + r))
        x = x + k * y
        i_kh = 1.0 - k * 1.0
        pp = (i_kh * pp) * i_kh + (k * r) * k
    river[0] = x
    river[1] = pp


@njit(cache=True, nogil=True)
def step_tracks(xs: FloatArray, ps: FloatArray, f: FloatArray, q: FloatArray, h: FloatArray, r: FloatArray,
                obs: FloatArray) -> None:  # pragma: no cover - compiled
    """Every target track one period in place: predict, then one update per vehicle with a fix
    (both coordinates finite), vehicles in order (sequential fusion).

    Args:
        xs, ps: (M, 4) means and (M, 4, 4) covariances.
        f, q, h, r: the model (4×4, 4×4, 2×4, 2×2).
        obs: (N, M, 2) fixes, NaN where none.
    """
    w = work(xs.shape[1], h.shape[0])
    for j in range(xs.shape[0]):
        x = xs[j]
        p = ps[j]
        kf_predict(x, p, f, q, w)
        for i in range(obs.shape[0]):
            if math.isfinite(obs[i, j, 0]) and math.isfinite(obs[i, j, 1]):
                kf_update(x, p, obs[i, j], h, r, w)


@njit(cache=True, nogil=True)
def step_all(xs: FloatArray, ps: FloatArray, f: FloatArray, q: FloatArray, h: FloatArray, r: FloatArray,
             obs: FloatArray, river: FloatArray, river_q: float, river_r: float,
             depth: FloatArray) -> None:  # pragma: no cover - compiled
    """One period of every track in one call: :func:`river_step`, then :func:`step_tracks`."""
    river_step(river, river_q, river_r, depth)
    step_tracks(xs, ps, f, q, h, r, obs)

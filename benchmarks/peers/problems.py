"""Problems shared by the comparisons, and piecewise polynomials in numpy.

Polynomials are in ascending powers of the local time of their segment
(seconds), as `quadcart.Trajectory.coefficients`: `(m, 3, n + 1)`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def unit_steps(m: int, seed: int = 2024) -> Array:
    """`m + 1` waypoints from the origin, each step of length 1 m in a
    uniformly random direction (the planner benches' problem, drawn with
    numpy's generator instead of ChaCha8)."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(size=(m, 3))
    steps /= np.linalg.norm(steps, axis=1, keepdims=True)
    return np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])


def derivative_row(degree: int, r: int, tau: float | Array) -> Array:
    """`dʳ/dτʳ [τ⁰, τ¹, …, τⁿ]` at `tau` (scalar: `(n + 1,)`; array: `(N, n + 1)`)."""
    k = np.arange(degree + 1)
    factor = np.ones(degree + 1)
    for j in range(r):
        factor *= k - j
    power = np.maximum(k - r, 0)
    tau = np.asarray(tau, dtype=float)
    return factor * tau[..., None] ** power


def snap_hessian(duration: float, degree: int = 7, derivative: int = 4) -> Array:
    """`H` with `cᵀ H c = ∫₀ᵀ (dᵏp/dtᵏ)² dt` for one segment and axis."""
    n, k = degree, derivative
    h = np.zeros((n + 1, n + 1))
    for i in range(k, n + 1):
        for j in range(k, n + 1):
            fi = math.factorial(i) / math.factorial(i - k)
            fj = math.factorial(j) / math.factorial(j - k)
            p = i + j - 2 * k + 1
            h[i, j] = fi * fj * duration**p / p
    return h


def evaluate(coefficients: Array, durations: Array, t: Array, derivative: int = 0) -> Array:
    """Samples `(N, 3)` of a piecewise polynomial at global times `t`."""
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    seg = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(durations) - 1)
    tau = t - starts[seg]
    rows = derivative_row(coefficients.shape[2] - 1, derivative, tau)  # (N, n+1)
    return np.einsum("nk,nak->na", rows, coefficients[seg])


def cost(coefficients: Array, durations: Array) -> float:
    """`Σ_axes ∫ ‖d⁴p/dt⁴‖² dt` (no ½), as `quadcart.Trajectory.cost`."""
    total = 0.0
    for i, d in enumerate(durations):
        h = snap_hessian(float(d), coefficients.shape[2] - 1)
        c = coefficients[i]
        total += float(np.einsum("ak,kl,al->", c, h, c))
    return total


def dense_times(durations: Array, per_segment: int = 1000) -> Array:
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    return np.concatenate(
        [s + d * np.arange(per_segment) / per_segment for s, d in zip(starts[:-1], durations, strict=True)]
        + [starts[-1:]]
    )


def corridor_violation(
    coefficients: Array, durations: Array, waypoints: Array, width: float, per_segment: int = 1000
) -> float:
    """Largest excess over `width` of the ∞-norm of the offset from each
    segment's line on a dense grid (`per_segment` samples a segment), m; 0 inside."""
    worst = 0.0
    tau = np.arange(per_segment + 1) / per_segment
    n = coefficients.shape[2] - 1
    for i, d in enumerate(durations):
        rows = derivative_row(n, 0, tau * d)
        p = rows @ coefficients[i].T  # (N, 3)
        u = waypoints[i + 1] - waypoints[i]
        u /= np.linalg.norm(u)
        rel = p - waypoints[i]
        off = rel - np.outer(rel @ u, u)
        worst = max(worst, float(np.max(np.abs(off))) - width)
    return max(worst, 0.0)

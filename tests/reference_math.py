"""Independent numpy implementations that the tests compare quadcart against.

Written from the textbook formulas, not from quadcart's code: the Hamilton
product, vector rotation ``q ⊗ [0, v] ⊗ q*``, the ZYX Euler rotation
``Rz(yaw) Ry(pitch) Rx(roll)`` and the parallel-axis theorem.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
G = 9.81


def hamilton(p: Array, q: Array) -> Array:
    """Hamilton product of scalar-first quaternions, row by row."""
    p = np.atleast_2d(p)
    q = np.atleast_2d(q)
    pw, px, py, pz = p.T
    qw, qx, qy, qz = q.T
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def conjugate(q: Array) -> Array:
    """``[w, -x, -y, -z]``."""
    return np.asarray(q) * np.array([1.0, -1.0, -1.0, -1.0])


def rotate(q: Array, v: Array) -> Array:
    """Vector part of ``q ⊗ [0, v] ⊗ q*`` for unit ``q``."""
    v = np.atleast_2d(v)
    pure = np.concatenate([np.zeros((v.shape[0], 1)), v], axis=1)
    return hamilton(hamilton(q, pure), conjugate(np.atleast_2d(q)))[:, 1:]


def euler_matrix(roll: float, pitch: float, yaw: float) -> Array:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)``, body to world."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def random_quaternions(rng: np.random.Generator, n: int) -> Array:
    """``n`` uniformly distributed unit quaternions."""
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def shift(mass: float, d: Array) -> Array:
    """Parallel-axis term ``m (|d|² I - d dᵀ)``."""
    d = np.asarray(d, dtype=float)
    return mass * (d @ d * np.eye(3) - np.outer(d, d))

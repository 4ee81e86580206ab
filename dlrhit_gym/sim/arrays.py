"""The array checks and small products that the hand, its commands and the envs share (plain numpy, exact)."""

from __future__ import annotations

import math

import numpy as np

_EYE3 = np.eye(3)


def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of ``a`` is finite: from its sum (one reduction: NaN and inf carry through it), the
    entries only where the sum is not finite (a sum of large finite entries can overflow)."""
    total = float(a.sum())
    return total - total == 0.0 or bool(np.isfinite(a).all())


def norm(v: np.ndarray) -> float:
    """The Euclidean norm of the vector ``v``: ``np.linalg.norm``'s own sqrt(v·v), without its checks (the envs'
    every step, the inverse kinematics' every iteration)."""
    return math.sqrt(v.dot(v))


def diagonal_matrices(diagonals: np.ndarray) -> np.ndarray:
    """The matrices (n,3,3) of the diagonals (n,3), zero elsewhere (one broadcast product, exact)."""
    return diagonals[:, :, None] * _EYE3


def as_float_array(value, name: str, shape: tuple[int, ...], broadcast: bool = False) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (with ``broadcast``: anything that broadcasts to it)."""
    try:
        arr = np.ascontiguousarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array of shape {shape}, got {value!r}") from None
    if arr.shape != shape:
        if not broadcast:
            raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
        try:
            arr = np.broadcast_to(arr, shape).copy()
        except ValueError:
            raise ValueError(f"{name} must have shape {shape} (or broadcast to it), got {arr.shape}") from None
    if not all_finite(arr):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr

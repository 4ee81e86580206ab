"""Motor encoders with quantization and joint torque sensors with noise (the controller sees only these)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def quantize(angle: float, resolution: float) -> float:
    """Encoder reading: ``angle`` rounded to whole counts of ``resolution`` (0 → perfect encoder)."""
    if resolution <= 0.0:
        return angle
    return np.round(angle / resolution) * resolution


def torque_noise(rng: np.random.Generator, n_ticks: int, shape: tuple[int, ...], sigma: float) -> np.ndarray:
    """Gaussian torque-sensor noise for ``n_ticks`` control ticks, drawn from the hand's own generator."""
    if sigma <= 0.0:
        return np.zeros((n_ticks, *shape))
    return rng.normal(0.0, sigma, size=(n_ticks, *shape))

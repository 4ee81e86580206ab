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


class TorqueNoise:
    """Gaussian torque-sensor noise of ``width`` sensors per tick from the hand's own generator.

    Standard normals are drawn in blocks and handed out tick by tick: the same numbers as one draw per run
    (numpy's generator yields one stream whatever the sizes asked), without a draw's fixed cost every run.
    """

    BLOCK = 16384  # standard normals per draw

    def __init__(self, rng: np.random.Generator, width: int):
        self.rng, self.width = rng, int(width)
        self._buffer = np.empty(0)

    def take(self, n_ticks: int, sigma: float) -> np.ndarray:
        """(n_ticks, width) noise of standard deviation ``sigma`` [N·m] (zeros for ``sigma`` <= 0)."""
        n = n_ticks * self.width
        if sigma <= 0.0:
            return np.zeros((n_ticks, self.width))
        if self._buffer.size < n:
            fresh = self.rng.standard_normal(max(self.BLOCK, n - self._buffer.size))
            self._buffer = np.concatenate([self._buffer, fresh])
        z, self._buffer = self._buffer[:n], self._buffer[n:]
        return (sigma * z).reshape(n_ticks, self.width)

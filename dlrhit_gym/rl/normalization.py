"""Observation standardisation for training: SB3's running statistics, except for the tasks' tallies
(:attr:`DLRHitEnv.tally_components <dlrhit_gym.envs.base.DLRHitEnv.tally_components>`), which are scaled by
their bounds.

A tally such as FingerPress's in-band streak stays near 0 while a policy seldom holds the force, so its
running standard deviation is small (0.03 s over 500 noisy demonstrations, against a full hold of 0.5 s) and
a completed hold is standardised to about +16, clipped to +10: the one state success needs lies far outside
what the network was fitted on.  Scaled by its bounds it spans [0, 1] whatever the policy does.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.running_mean_std import RunningMeanStd


class BoundedRunningMeanStd(RunningMeanStd):
    """:class:`RunningMeanStd` whose entries ``fixed`` keep mean ``low`` and variance ``(high − low)²``, so
    that :class:`~stable_baselines3.common.vec_env.VecNormalize` maps them onto [0, 1]."""

    def __init__(self, shape: tuple[int, ...], fixed: np.ndarray, low: np.ndarray, high: np.ndarray):
        super().__init__(shape=shape)
        self.fixed = np.asarray(fixed, dtype=np.intp)
        self.low, self.high = np.asarray(low, float), np.asarray(high, float)
        self._pin()

    def _pin(self) -> None:
        self.mean[self.fixed] = self.low
        self.var[self.fixed] = np.square(self.high - self.low)

    def update_from_moments(self, batch_mean, batch_var, batch_count) -> None:
        super().update_from_moments(batch_mean, batch_var, batch_count)
        self._pin()

    @classmethod
    def like(cls, stats: RunningMeanStd, fixed, low, high) -> BoundedRunningMeanStd:
        """The statistics of ``stats`` with the entries ``fixed`` pinned to their bounds."""
        new = cls(stats.mean.shape, fixed, low, high)
        new.mean, new.var, new.count = stats.mean.copy(), stats.var.copy(), float(stats.count)
        new._pin()
        return new

    def copy(self) -> BoundedRunningMeanStd:
        return BoundedRunningMeanStd.like(self, self.fixed, self.low, self.high)


def scale_tallies_by_bounds(vec_normalize, layout: dict[str, slice], tallies: tuple[str, ...], space) -> None:
    """Give ``vec_normalize`` (a Box-observation ``VecNormalize``) running statistics in which the
    components ``tallies`` of ``layout`` are scaled by the bounds of ``space`` (no-op without tallies)."""
    if not tallies:
        return
    missing = [t for t in tallies if t not in layout]
    if missing:
        raise ValueError(f"tally_components {missing} are not in the observation layout {list(layout)}")
    fixed = np.concatenate([np.arange(space.shape[0])[layout[t]] for t in tallies])
    low, high = space.low[fixed].astype(float), space.high[fixed].astype(float)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(high > low)):
        raise ValueError(f"tally_components {tallies} need finite bounds low < high, got {low} and {high}")
    vec_normalize.obs_rms = BoundedRunningMeanStd.like(vec_normalize.obs_rms, fixed, low, high)

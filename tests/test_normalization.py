"""The training-time observation statistics of :mod:`dlrhit_gym.rl.normalization`: the tallies pinned to their
bounds, every other entry the running mean and variance of what was seen (numpy over all samples as referee)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="needs the rl extra")

from stable_baselines3.common.running_mean_std import RunningMeanStd  # noqa: E402

from dlrhit_gym.rl.normalization import BoundedRunningMeanStd  # noqa: E402

FIXED, LOW, HIGH = np.array([1, 3]), np.array([0.0, -2.0]), np.array([0.5, 6.0])


def _seen(rng, n: int) -> np.ndarray:
    return rng.normal([1.0, 5.0, -3.0, 0.2], [0.5, 2.0, 1.0, 0.1], size=(n, 4))


def test_free_entries_follow_the_data_and_the_tallies_keep_their_bounds():
    rng = np.random.default_rng(0)
    rms = BoundedRunningMeanStd((4,), FIXED, LOW, HIGH)
    batches = [_seen(rng, n) for n in (7, 50, 3)]
    for b in batches:
        rms.update(b)
    data = np.concatenate(batches)
    free = [0, 2]
    # RunningMeanStd starts from one pseudo-sample (count 1e-4) at mean 0, variance 1: negligible here
    np.testing.assert_allclose(rms.mean[free], data.mean(axis=0)[free], rtol=1e-5)
    np.testing.assert_allclose(rms.var[free], data.var(axis=0)[free], rtol=1e-4)
    np.testing.assert_array_equal(rms.mean[FIXED], LOW)
    np.testing.assert_array_equal(rms.var[FIXED], np.square(HIGH - LOW))
    assert rms.count == pytest.approx(len(data), abs=1e-3)


def test_like_copies_the_statistics_and_pins_the_tallies():
    rng = np.random.default_rng(1)
    source = RunningMeanStd(shape=(4,))
    source.update(_seen(rng, 40))
    pinned = BoundedRunningMeanStd.like(source, FIXED, LOW, HIGH)
    free = [0, 2]
    np.testing.assert_array_equal(pinned.mean[free], source.mean[free])
    np.testing.assert_array_equal(pinned.var[free], source.var[free])
    assert pinned.count == source.count
    np.testing.assert_array_equal(pinned.mean[FIXED], LOW)
    np.testing.assert_array_equal(pinned.var[FIXED], np.square(HIGH - LOW))
    source.mean[:] = 99.0  # a copy, not a view
    assert not np.any(pinned.mean == 99.0)


def test_copy_is_independent_and_stays_pinned():
    rng = np.random.default_rng(2)
    rms = BoundedRunningMeanStd((4,), FIXED, LOW, HIGH)
    rms.update(_seen(rng, 20))
    twin = rms.copy()
    assert isinstance(twin, BoundedRunningMeanStd)
    np.testing.assert_array_equal(twin.mean, rms.mean)
    np.testing.assert_array_equal(twin.var, rms.var)
    twin.update(_seen(rng, 20) + 10.0)
    assert not np.allclose(twin.mean[[0, 2]], rms.mean[[0, 2]])  # the original did not move with it
    np.testing.assert_array_equal(twin.mean[FIXED], LOW)
    np.testing.assert_array_equal(twin.var[FIXED], np.square(HIGH - LOW))


def test_vec_normalize_maps_the_tallies_onto_the_unit_interval():
    """SB3's VecNormalize with these statistics reads a tally at its low bound as 0 and at its high bound as 1."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    vn = VecNormalize(DummyVecEnv([lambda: gym.make("CartPole-v1")]), norm_obs=True, norm_reward=False)  # Box(4,)
    vn.obs_rms = BoundedRunningMeanStd((4,), FIXED, LOW, HIGH)
    vn.obs_rms.update(_seen(np.random.default_rng(3), 30))
    for frac in (0.0, 0.5, 1.0):
        obs = np.zeros(4)
        obs[FIXED] = LOW + frac * (HIGH - LOW)
        np.testing.assert_allclose(vn.normalize_obs(obs)[FIXED], frac, atol=1e-6)

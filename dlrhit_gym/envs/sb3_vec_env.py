"""Stable-Baselines3's ``VecEnv`` over the thread pool of :mod:`dlrhit_gym.envs.vector` (needs the rl extra).

``dlrhit-gym train --n-envs N`` steps its N envs with it: the hands' kernels run in parallel threads (they
release the GIL), without the pickling and process start-up of ``SubprocVecEnv``.
"""

from __future__ import annotations

from copy import deepcopy

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

from .vector import ThreadPool


class ThreadedVecEnv(DummyVecEnv):
    """``DummyVecEnv`` (same-step reset, ``terminal_observation`` and ``TimeLimit.truncated`` in the infos)
    whose envs step on ``threads`` threads (default: one per CPU, at most one per env)."""

    def __init__(self, env_fns, threads: int | None = None):
        super().__init__(env_fns)
        self._pool = ThreadPool(self.envs, threads)

    def step_wait(self):
        def one(i, env):
            obs, reward, terminated, truncated, info = env.step(self.actions[i])
            done = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            reset_info = None
            if done:
                info["terminal_observation"] = obs
                obs, reset_info = env.reset()
            return obs, reward, done, info, reset_info

        for i, (obs, reward, done, info, reset_info) in enumerate(self._pool.map(one)):
            self.buf_rews[i], self.buf_dones[i], self.buf_infos[i] = reward, done, info
            if done:
                self.reset_infos[i] = reset_info
            self._save_obs(i, obs)
        return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), deepcopy(self.buf_infos)

    def close(self) -> None:
        self._pool.close()
        super().close()

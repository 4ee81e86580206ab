"""A native vector env: N hands stepped in one process on a thread pool.

The 5 kHz kernel (:func:`dlrhit_gym._kernel.run_ticks`) releases the GIL, so while one thread's hand runs
its ticks and ``mj_step``\\ s, another thread's can too; only the short Python part of a step (observation,
reward, info) takes turns.  Made by Gymnasium::

    envs = gym.make_vec("DLRHit/FingerPress-v0", num_envs=4, vectorization_mode="vector_entry_point")

with Gymnasium 1.x's next-step autoreset (as :class:`gymnasium.vector.SyncVectorEnv`: the step after an
episode ends returns the reset observation, reward 0, ``terminated = truncated = False``) and the same
observations as ``SyncVectorEnv`` for the same seeds and actions.
:class:`~dlrhit_gym.envs.sb3_vec_env.ThreadedVecEnv` is the same thread pool behind Stable-Baselines3's
``VecEnv`` interface; ``dlrhit-gym train --n-envs N`` uses it.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor, wait
from copy import deepcopy

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array


class ThreadPool:
    """A fixed pool that maps a function over sub-environments (index, env) and returns the results.

    ``threads`` threads share the envs (every ``threads``-th env to the same thread); the calling thread works
    on the first share itself (one hand-off fewer per step than waiting for a worker).  Where a sub-env
    raises, every share still runs to its end (no thread is left working on an env the caller may close),
    then the first exception propagates, of its own type, with a note naming the sub-env
    (``"in sub-env 1 of 2"``)."""

    def __init__(self, envs: list[gym.Env], threads: int | None = None):
        if threads is not None and int(threads) < 1:
            raise ValueError(f"threads must be >= 1 or None (one per CPU, at most one per env), got {threads}")
        self.envs = envs
        self.threads = min(len(envs), int(threads) if threads else os.cpu_count() or 1)
        self._pool = ThreadPoolExecutor(max_workers=self.threads - 1) if self.threads > 1 else None

    def map(self, fn, indices=None) -> list:
        indices = list(range(len(self.envs)) if indices is None else indices)
        if self._pool is None or len(indices) < 2:
            return [self._call(fn, i) for i in indices]
        groups = [indices[g :: self.threads] for g in range(min(self.threads, len(indices)))]

        def run(group):
            return [self._call(fn, i) for i in group]

        futures = [self._pool.submit(run, group) for group in groups[1:]]
        try:
            results = dict(zip(groups[0], run(groups[0]), strict=True))
        finally:
            wait(futures)  # the workers' shares end too, even where the caller's raised
        for group, future in zip(groups[1:], futures, strict=True):
            results.update(zip(group, future.result(), strict=True))
        return [results[i] for i in indices]

    def _call(self, fn, i: int):
        try:
            return fn(i, self.envs[i])
        except Exception as e:
            e.add_note(f"in sub-env {i} of {len(self.envs)}")
            raise

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


class DLRHitVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` copies of ``env_id`` (each as ``gym.make(env_id, **kwargs)`` makes it, TimeLimit
    included) stepped on ``threads`` threads (default: one per CPU, at most one per env)."""

    def __init__(self, env_id: str, num_envs: int, threads: int | None = None, copy: bool = True, **kwargs):
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        kwargs.setdefault("disable_env_checker", True)
        self.env_id = env_id
        self.num_envs = int(num_envs)
        self.copy = copy
        envs = [gym.make(env_id, **kwargs) for _ in range(self.num_envs)]
        self._pool = ThreadPool(envs, threads)
        self.envs = envs
        first = envs[0]
        self.metadata = dict(first.metadata)
        try:  # Gymnasium >= 1.1 names the autoreset semantics
            from gymnasium.vector import AutoresetMode

            self.metadata["autoreset_mode"] = AutoresetMode.NEXT_STEP
        except ImportError:
            pass
        self.render_mode = first.render_mode
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._observations = create_empty_array(self.single_observation_space, n=self.num_envs, fn=np.zeros)
        self._rewards = np.zeros(self.num_envs, dtype=np.float64)
        self._terminations = np.zeros(self.num_envs, dtype=np.bool_)
        self._truncations = np.zeros(self.num_envs, dtype=np.bool_)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)

    @property
    def threads(self) -> int:
        return self._pool.threads

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be None, an int or {self.num_envs} seeds, got {len(seeds)}")
        results = self._pool.map(lambda i, env: env.reset(seed=seeds[i], options=options))
        self._autoreset[:] = False
        self._terminations[:] = False
        self._truncations[:] = False
        infos = {}
        for i, (_, info) in enumerate(results):
            infos = self._add_info(infos, info, i)
        self._observations = concatenate(self.single_observation_space, [o for o, _ in results], self._observations)
        return (deepcopy(self._observations) if self.copy else self._observations), infos

    def step(self, actions):
        actions = np.asarray(actions) if not isinstance(actions, dict) else actions

        def one(i, env):
            if self._autoreset[i]:
                obs, info = env.reset()
                return obs, 0.0, False, False, info
            return env.step(actions[i])

        results = self._pool.map(one)
        infos = {}
        for i, (_, reward, terminated, truncated, info) in enumerate(results):
            self._rewards[i] = reward
            self._terminations[i] = terminated
            self._truncations[i] = truncated
            infos = self._add_info(infos, info, i)
        self._observations = concatenate(self.single_observation_space, [r[0] for r in results], self._observations)
        self._autoreset = np.logical_or(self._terminations, self._truncations)
        obs = deepcopy(self._observations) if self.copy else self._observations
        return obs, np.copy(self._rewards), np.copy(self._terminations), np.copy(self._truncations), infos

    def render(self):
        return tuple(env.render() for env in self.envs)

    def call(self, name: str, *args, **kwargs) -> tuple:
        out = []
        for env in self.envs:
            attr = env.get_wrapper_attr(name)
            out.append(attr(*args, **kwargs) if callable(attr) else attr)
        return tuple(out)

    def get_attr(self, name: str) -> tuple:
        return self.call(name)

    def close_extras(self, **kwargs) -> None:
        if hasattr(self, "_pool"):  # not when the constructor failed (Gymnasium closes in __del__ too)
            self._pool.close()
        for env in getattr(self, "envs", []):
            env.close()


def vector_entry_point(env_id: str) -> str:
    """The ``vector_entry_point`` of ``env_id`` for :func:`gymnasium.register`: ``"module:function"`` of a
    module-level maker (``make_vec`` passes ``num_envs`` and the spec's keyword arguments,
    ``max_episode_steps`` included).  A name, not the function: the env's spec stays JSON-serialisable,
    which Minari's datasets and ``EnvSpec.to_json`` need."""
    name = f"make_vector_{env_id.split('/')[-1].replace('-', '_')}"
    if name not in globals():

        def make(num_envs: int = 1, **kwargs) -> DLRHitVectorEnv:
            return DLRHitVectorEnv(env_id, num_envs=num_envs, **kwargs)

        make.__qualname__ = make.__name__ = name
        globals()[name] = make
    return f"{__name__}:{name}"

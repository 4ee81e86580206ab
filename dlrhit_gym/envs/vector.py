"""A native vector env: N hands stepped in one process on a thread pool.

The 5 kHz kernel (:func:`dlrhit_gym.sim._kernel.run_ticks`) releases the GIL, so while one thread's hand runs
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
import queue
import threading
import weakref
from copy import deepcopy

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array


class ThreadPool:
    """A fixed pool that maps a function over sub-environments (index, env) and returns the results.

    ``threads`` threads share the envs (every ``threads``-th env to the same thread); the calling thread works
    on the first share itself (one hand-off fewer per step than waiting for a worker).  Each worker waits on a
    queue of its own (``queue.SimpleQueue``, C-implemented): a hand-off and back costs about a third less than
    ``concurrent.futures``'s futures (docs/benchmarks.md).  Where a sub-env raises, every share still runs to its
    end (no thread is left working on an env the caller may close), then the first exception in the order of
    the shares propagates, of its own type, with a note naming the sub-env (``"in sub-env 1 of 2"``).  One map
    runs at a time (``close`` from another thread waits for it).  The workers are daemon threads and end with
    :meth:`close`, or when the pool is collected, so a pool nobody closes does not keep the interpreter from
    exiting."""

    def __init__(self, envs: list[gym.Env], threads: int | None = None):
        if threads is not None and int(threads) < 1:
            raise ValueError(f"threads must be >= 1 or None (one per CPU, at most one per env), got {threads}")
        self.envs = envs
        self.threads = min(len(envs), int(threads) if threads else os.cpu_count() or 1)
        self._queues = [(queue.SimpleQueue(), queue.SimpleQueue()) for _ in range(self.threads - 1)]
        self._workers = [
            threading.Thread(target=_work, args=(jobs, done, envs), name=f"dlrhit-vector-{k}", daemon=True)
            for k, (jobs, done) in enumerate(self._queues, 1)
        ]
        for worker in self._workers:
            worker.start()
        self._ticket = 0  # numbers each map's jobs
        self._lock = threading.Lock()  # one map at a time; close waits for it
        self._stop = weakref.finalize(self, _stop, [jobs for jobs, _ in self._queues])

    def map(self, fn, indices=None) -> list:
        indices = list(range(len(self.envs)) if indices is None else indices)
        if not self._workers or len(indices) < 2:
            return [_call(fn, i, self.envs) for i in indices]
        groups = [indices[g :: self.threads] for g in range(min(self.threads, len(indices)))]
        queues = self._queues[: len(groups) - 1]
        with self._lock:
            if not self._workers:  # closed meanwhile by another thread
                return [_call(fn, i, self.envs) for i in indices]
            self._ticket += 1
            for (jobs, _), group in zip(queues, groups[1:], strict=True):
                jobs.put((self._ticket, fn, group))
            shares = [_share(fn, groups[0], self.envs)]
            shares += [self._result(done) for _, done in queues]  # the workers' shares end too, even where ours raised
        for share in shares:
            if isinstance(share, BaseException):
                raise share
        results = {i: r for group, share in zip(groups, shares, strict=True) for i, r in zip(group, share, strict=True)}
        return [results[i] for i in indices]

    def _result(self, done: queue.SimpleQueue) -> list | BaseException:
        """This map's share from a worker: a share left by a map that was interrupted (Ctrl-C) is passed over."""
        while True:
            ticket, share = done.get()
            if ticket == self._ticket:
                return share

    def close(self) -> None:
        """Ends the workers once they have finished what they hold (and returns at once when already closed)."""
        with self._lock:
            workers, self._workers = self._workers, []
            self._stop()
        for worker in workers:
            worker.join()


def _call(fn, i: int, envs: list[gym.Env]):
    try:
        return fn(i, envs[i])
    except Exception as e:
        e.add_note(f"in sub-env {i} of {len(envs)}")
        raise


def _share(fn, group: list[int], envs: list[gym.Env]) -> list | BaseException:
    """The results of ``fn`` over one thread's share of the envs, or the exception that ended it."""
    try:
        return [_call(fn, i, envs) for i in group]
    except BaseException as e:  # handed to the caller, which raises it
        return e


def _work(jobs: queue.SimpleQueue, done: queue.SimpleQueue, envs: list[gym.Env]) -> None:
    """A worker's loop: a numbered share of the envs from ``jobs``, its number and results (or error) to ``done``;
    None ends it."""
    while True:
        job = jobs.get()
        if job is None:
            return
        done.put((job[0], _share(job[1], job[2], envs)))
        del job  # its function may hold the pool's owner: not kept while the worker waits


def _stop(queues: list[queue.SimpleQueue]) -> None:
    """Ends the workers of these job queues once they have finished what they hold."""
    for jobs in queues:
        jobs.put(None)


_BATCHED = (int, float, bool, np.ndarray)  # info values that VectorEnv._add_info batches in arrays of their dtype


def _alike(infos: list[dict]) -> bool:
    """Whether every info has the first's keys, each value of the first's type (an array also of its shape),
    and that a type :meth:`VectorEnv._add_info` batches by dtype (a number or an array; not ``final_obs``,
    which Gymnasium >= 1.1 keeps as objects)."""
    first = infos[0]
    if "final_obs" in first or not all(info.keys() == first.keys() for info in infos[1:]):
        return False
    for key, value in first.items():
        kind = type(value)
        if kind not in _BATCHED and not isinstance(value, np.number):
            return False
        for info in infos[1:]:
            other = info[key]
            if type(other) is not kind or (kind is np.ndarray and other.shape != value.shape):
                return False
    return True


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
        infos = self._merge_infos([info for _, info in results])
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
        for i, (_, reward, terminated, truncated, _) in enumerate(results):
            self._rewards[i] = reward
            self._terminations[i] = terminated
            self._truncations[i] = truncated
        infos = self._merge_infos([r[4] for r in results])
        self._observations = concatenate(self.single_observation_space, [r[0] for r in results], self._observations)
        self._autoreset = np.logical_or(self._terminations, self._truncations)
        obs = deepcopy(self._observations) if self.copy else self._observations
        return obs, np.copy(self._rewards), np.copy(self._terminations), np.copy(self._truncations), infos

    def _merge_infos(self, infos: list[dict]) -> dict:
        """The sub-envs' infos as one Gymnasium vector info (``key``: an array over the envs, ``_key``: which
        have it), as :meth:`VectorEnv._add_info` builds it env by env.  Where the infos are alike (an env step's:
        :func:`_alike`), one array per key instead of one assignment per key and env."""
        if not _alike(infos):
            merged = {}
            for i, info in enumerate(infos):
                merged = self._add_info(merged, info, i)
            return merged
        every = np.ones(self.num_envs, dtype=np.bool_)
        merged = {}
        for key, value in infos[0].items():
            dtype = value.dtype if type(value) is np.ndarray else type(value)
            merged[key] = np.array([info[key] for info in infos], dtype=dtype)
            merged[f"_{key}"] = every.copy()
        return merged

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
        if hasattr(self, "_pool"):  # not when the constructor failed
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

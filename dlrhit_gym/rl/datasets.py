"""Demonstrations as Minari datasets (``dlrhit-gym collect``): episodes of a policy — the scripted controller,
the shipped baseline or a saved model — written as Farama's Minari datasets (episode buffers built here, so
that Minari's jax-based ``DataCollector`` is not needed), with the task's numeric ``info`` entries
(``is_success`` among them) and the env's spec, so that ``minari.load_dataset(id).recover_environment()``
makes the same env.

Needs the ``data`` extra (``pip install 'dlrhit-gym[data]'``: minari with its HDF5 backend).
"""

from __future__ import annotations

import os
import re
import shlex
import warnings
from contextlib import contextmanager
from pathlib import Path

import gymnasium as gym
import numpy as np

from ..envs.episodes import is_numeric, run_episode
from .extras import require
from .policies import make_actor, policy_file
from .tasks import env_id, env_kwargs_arguments, task_env_kwargs, task_level, task_name

POLICIES = ("scripted", "baseline")
"""The named policies of :func:`collect` (any other value is the path of a saved SB3 model)."""


def dataset_id(task: str, policy: str) -> str:
    """``dlrhit/<task-in-kebab-case>/<policy>-v0``: ``policy`` "scripted", "baseline", or a model file's stem
    (lower case, runs of other characters as one "-")."""
    kebab = re.sub(r"(?<!^)(?=[A-Z])", "-", task_name(task)).lower()
    name = policy if policy in POLICIES else re.sub(r"[^a-z0-9]+", "-", Path(policy).stem.lower()).strip("-")
    return f"dlrhit/{kebab}/{name or 'policy'}-v0"


class NumericInfo(gym.Wrapper):
    """Keeps the ``info`` entries that Minari can store per step: those numeric at reset, on every step
    (an entry a step lacks, e.g. when the simulation turned unstable, is NaN there; text is dropped)."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._template = {k: np.asarray(v) for k, v in info.items() if is_numeric(v)}
        return obs, self._filter(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, self._filter(info)

    def _filter(self, info: dict) -> dict:
        out = {}
        for k, t in self._template.items():
            v = info.get(k)
            if v is None or not is_numeric(v) or np.shape(v) != t.shape:
                v = np.full(t.shape, False if t.dtype == bool else np.nan)
            out[k] = np.asarray(v, dtype=t.dtype)
        return out


@contextmanager
def datasets_root(path: Path | str):
    """Minari's datasets root (``MINARI_DATASETS_PATH``) set to ``path`` inside the block."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(path).resolve())
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def collect(
    task: str,
    policy: str = "scripted",
    episodes: int = 20,
    seed: int = 0,
    out: Path | str = "datasets",
    progress: bool = True,
    env_kwargs: dict | None = None,
):
    """Record ``episodes`` episodes (seeds ``seed``, ``seed + 1``, …) of ``policy`` on ``task`` (with the env
    settings of ``agents/configs/<task>.toml`` and ``env_kwargs`` on top, as ``evaluate`` uses) into a Minari
    dataset under ``out`` (the datasets root); returns the :class:`minari.MinariDataset`.  An existing dataset
    of the same id is replaced."""
    minari = require("minari", "data", "collecting datasets")

    import dlrhit_gym.envs  # noqa: F401  (registers the tasks)

    task = task_name(task)
    if not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    path = None
    kwargs = task_env_kwargs(task, env_kwargs)
    if policy != "scripted":
        path = policy_file(task, policy, policy == "baseline", task_level(task, kwargs))
        require("stable_baselines3", "rl", "collecting with a trained policy")
    made = gym.make(env_id(task), **kwargs)
    env = NumericInfo(made)
    act = make_actor(task, env, path, kwargs)
    ident = dataset_id(task, policy)
    buffers = _record(minari, env, act, episodes, seed, f"collect {ident}", progress)
    command = shlex.join(
        ["dlrhit-gym", "collect", task, "--policy", str(policy), "--episodes", str(episodes), "--seed", str(seed)]
        + ["--out", str(out), *env_kwargs_arguments(env_kwargs)]
    )
    success = np.mean([bool(b.infos["is_success"][-1]) for b in buffers])
    with datasets_root(out), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="`author_email` is set to None")
        if ident in minari.list_local_datasets():
            minari.delete_dataset(ident)
        dataset = minari.create_dataset_from_buffers(
            dataset_id=ident,
            buffer=buffers,
            env=made.spec,  # gym.make's spec: the TimeLimit and the task's keyword arguments
            eval_env=made.spec,
            algorithm_name=policy if policy in POLICIES else f"saved model {path}",
            author="dlrhit-gym",
            code_permalink="dlrhit_gym/rl/datasets.py",
            description=(
                f"{episodes} episodes of the {policy} policy on {env_id(task)} (seeds {seed}–{seed + episodes - 1}),"
                f" success {success:.0%}; infos: the task's numeric metrics. Made by: {command}"
            ),
            data_format="hdf5",
        )
    env.close()
    return dataset


def _record(minari, env: gym.Env, act, episodes: int, seed: int, desc: str, progress: bool) -> list:
    """Minari episode buffers of ``episodes`` seeded episodes, with a progress bar of the success so far."""
    from tqdm.auto import tqdm

    buffers, successes = [], []
    bar = tqdm(total=episodes, desc=desc, unit="episode", disable=not progress)
    for ep in range(episodes):
        episode = run_episode(env, act, seed + ep, action_dtype=env.action_space.dtype).columns()
        buffers.append(minari.data_collector.EpisodeBuffer(id=ep, seed=seed + ep, **episode))
        successes.append(bool(buffers[-1].infos["is_success"][-1]))
        bar.update(1)
        bar.set_postfix(success=f"{np.mean(successes):.0%}")
    bar.close()
    return buffers

"""The task registry and the shipped configs: the tasks that have baselines, their names and Gymnasium ids,
``agents/configs/<Task>.toml`` (an ``[env]`` table of ``gym.make`` keyword arguments, a ``[train]`` table,
one table per algorithm, ``[her]``, ``[demos]``), the env keyword arguments a run uses, and where the shipped
policies live.  A leaf: it imports nothing of the learning side.

Tasks are named by their short name (``FingerPress``) or their Gymnasium id (``DLRHit/FingerPress-v0``,
``dlrhit_gym:DLRHit/FingerPress-v0``).
"""

from __future__ import annotations

import re
import tomllib
from importlib import resources
from pathlib import Path

TASKS = ("FingerReach", "FingerPress", "FingerSlide", "HandReach", "HandGrasp", "HandTurn")
ALGOS = ("sac", "ppo")
NORMALIZATION_FILE = "vecnormalize.pkl"  # observation statistics saved beside model.zip when normalising

# The evaluation protocol (agents/README.md): every choice (recipe, hyperparameters, level constants, which
# training seed ships) is made on episodes of the validation range; the test range only reports.  Training
# itself resets from the run's seed s, takes its demonstrations from 20 000 + s on and picks its checkpoint
# (best_model.zip) on its evaluation env, seeded 10 000 + s: none of them reaches either range.
VALIDATION_SEEDS = range(1000, 2000)
TEST_SEEDS = range(50_000, 51_000)


def task_name(task: str) -> str:
    """The short name of ``task``, given as a name (``FingerPress``, any case), a Gymnasium id
    (``DLRHit/FingerPress-v0``) or an id with its module (``dlrhit_gym:DLRHit/FingerPress-v0``)."""
    if not isinstance(task, str):
        raise ValueError(f"task must be a string, got {task!r}")
    name = task.strip()
    module, sep, rest = name.partition(":")
    if sep:
        if module != "dlrhit_gym":
            raise ValueError(f"task {task!r}: the module before ':' must be dlrhit_gym")
        name = rest
    m = re.fullmatch(r"(?:DLRHit/)?(\w+?)(?:-v0)?", name, flags=re.IGNORECASE)
    known = {t.lower(): t for t in TASKS}
    if m and m[1].lower() in known:
        return known[m[1].lower()]
    from ..envs import ENV_IDS

    registered = {i.split("/")[1].removesuffix("-v0").lower(): i for i in ENV_IDS}
    if m and m[1].lower() in registered:
        raise ValueError(
            f"task {registered[m[1].lower()]} has no training config (agents/configs/); the tasks with one: "
            f"{', '.join(TASKS)}"
        )
    raise ValueError(
        f"task must be one of {', '.join(TASKS)} or its id DLRHit/<task>-v0 (optionally prefixed with "
        f"dlrhit_gym:), got {task!r}"
    )


def env_id(task: str) -> str:
    """The Gymnasium id of ``task`` (``DLRHit/<Task>-v0``)."""
    return f"DLRHit/{task_name(task)}-v0"


def load_config(task: str) -> dict:
    """The shipped hyperparameters of ``task`` (``agents/configs/<task>.toml``)."""
    text = (resources.files("dlrhit_gym.agents") / "configs" / f"{task_name(task)}.toml").read_text()
    return tomllib.loads(text)


def config_env_kwargs(cfg: dict, overrides: dict | None = None) -> dict:
    """The ``gym.make`` keyword arguments of a run: the config ``cfg``'s ``[env]`` table, ``overrides`` on top."""
    return {**cfg.get("env", {}), **(overrides or {})}


def task_env_kwargs(task: str, overrides: dict | None = None) -> dict:
    """The ``gym.make`` keyword arguments of ``task`` as training, evaluation and collection use them: the
    shipped config's ``[env]`` table with ``overrides`` on top (``--env-kwargs`` of the command line)."""
    return config_env_kwargs(load_config(task), overrides)


def env_kwargs_arguments(env_kwargs: dict | None) -> list[str]:
    """``env_kwargs`` as the command line's ``--env-kwargs KEY=VALUE ...`` arguments (none if empty)."""
    return ["--env-kwargs", *(f"{k}={v!r}" for k, v in env_kwargs.items())] if env_kwargs else []


def check_env_kwargs(task: str, env_kwargs: dict) -> None:
    """ValueError naming any of ``env_kwargs`` that ``task``'s env does not accept, with those it accepts
    (before anything is made or written)."""
    from ..envs import env_class

    cls = env_class(env_id(task))
    accepted = cls.accepted_arguments()
    unknown = sorted(set(env_kwargs) - set(accepted))
    if unknown:
        raise ValueError(f"env kwargs {unknown}: {cls.__name__} has no such argument; it accepts {accepted}")


def baseline_path(task: str, level: int = 0) -> Path:
    """Where the shipped trained policy of ``task`` at ``level`` lives: ``agents/<task>/model.zip`` (level 0),
    ``agents/<task>/level-<level>/model.zip`` above."""
    folder = resources.files("dlrhit_gym.agents") / task_name(task)
    with resources.as_file(folder / (f"level-{level}/model.zip" if level else "model.zip")) as p:
        return Path(p)


def task_level(task: str, env_kwargs: dict) -> int:
    """The level that ``env_kwargs`` set for ``task`` (0 if none), checked (ValueError naming the range)."""
    from ..envs import env_class
    from ..envs.arguments import check_level

    return check_level(env_class(env_id(task)), env_kwargs.get("level", 0))


def shipped_levels(task: str) -> list[int]:
    """The levels of ``task`` with a shipped trained policy."""
    from ..envs import env_class

    return [k for k in range(env_class(env_id(task)).max_level + 1) if baseline_path(task, k).is_file()]

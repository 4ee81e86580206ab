"""Policies as callables ``obs → action``: the scripted controller of a task, or a saved Stable-Baselines3
model (the shipped baseline, a ``dlrhit-gym train`` or rl-zoo3 run) with the observation normalisation found
beside it and its spaces checked against the task's (a policy of another task is a clear error).
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import gymnasium as gym

from ..envs.residual import RESIDUAL_FILE, Residual, ResidualAction, check_offset, check_scale
from .backends import SBX_ALGOS, configure_xla, saved_model, sbx_class
from .extras import require_sb3
from .tasks import ALGOS, NORMALIZATION_FILE, TASKS, baseline_path, env_id, load_config, shipped_levels, task_name


def algo_class(algo: str, purpose: str = "a trained policy", backend: str = "sb3"):
    """SB3's class of ``algo`` ("sac" or "ppo"; ValueError otherwise), or with ``backend`` "sbx" SBX's ("sac",
    "tqc", "crossq"); :class:`~dlrhit_gym.rl.extras.MissingDependency` naming the extra for ``purpose``."""
    if backend == "sbx":
        if algo not in SBX_ALGOS:
            raise ValueError(f"SBX's algo must be one of {SBX_ALGOS}, got {algo!r}")
        require_sb3(purpose)
        return sbx_class(algo)
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    require_sb3(purpose)
    from stable_baselines3 import PPO, SAC

    return {"sac": SAC, "ppo": PPO}[algo]


def _normalization_file(policy: Path, task: str) -> Path | None:
    """The observation statistics saved with ``policy``: ``vecnormalize.pkl`` beside ``dlrhit-gym train``'s
    models (``best_vecnormalize.pkl`` beside ``best_model.zip``), ``<prefix>_vecnormalize_<N>_steps.pkl``
    beside a checkpoint, or rl-zoo3's
    ``<run>/<env>/vecnormalize.pkl``."""
    candidates = []
    m = re.fullmatch(r"(.+)_(\d+)_steps", policy.stem)
    if m:
        candidates.append(policy.parent / f"{m[1]}_vecnormalize_{m[2]}_steps.pkl")
    else:
        if policy.stem.endswith("_model"):  # best_model.zip: best_vecnormalize.pkl
            candidates.append(policy.parent / f"{policy.stem[: -len('model')]}{NORMALIZATION_FILE}")
        candidates.append(policy.parent / NORMALIZATION_FILE)
        candidates.append(policy.parent / policy.stem / NORMALIZATION_FILE)  # rl-zoo3: <run>/<env>.zip
        candidates.append(policy.parent / env_id(task).replace("/", "-") / NORMALIZATION_FILE)  # its best_model
    return next((c for c in candidates if c.is_file()), None)


def _load_normalization(path: Path | None, env: gym.Env):
    """The observation normalisation a policy was trained with (identity if it was trained without)."""
    if path is None or not path.exists():
        return lambda obs: obs
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    with warnings.catch_warnings():  # statistics saved by 0.1.0 (the shipped ones) name its module path, which
        warnings.filterwarnings("ignore", "dlrhit_gym.normalization moved", DeprecationWarning)  # is no user's import
        vn = VecNormalize.load(str(path), DummyVecEnv([lambda: env]))
    vn.training = False
    return vn.normalize_obs


def describe_space(space: gym.Space) -> str:
    """A space in a few words — type, dtype and shape, never its bounds."""
    if isinstance(space, gym.spaces.Dict):
        return "Dict(" + ", ".join(f"{k}: {describe_space(v)}" for k, v in space.spaces.items()) + ")"
    if isinstance(space, gym.spaces.Box):
        return f"Box({space.dtype}, shape {space.shape})"
    if isinstance(space, gym.spaces.Discrete):
        return f"Discrete({space.n})"
    return type(space).__name__ + (f", shape {space.shape}" if space.shape else "")


def _spaces_fit(obs_space, act_space, env: gym.Env) -> bool:
    try:
        return bool(obs_space == env.observation_space and act_space == env.action_space)
    except Exception:  # incomparable spaces
        return False


def _tasks_fitting(obs_space, act_space) -> list[str]:
    """Tasks (with their configs' env kwargs, or another impedance mode) whose spaces equal these."""
    from ..envs import IMPEDANCE_MODES

    fits = []
    for t in TASKS:
        base = load_config(t).get("env", {})
        variants = [base] + [{**base, "impedance_mode": m} for m in IMPEDANCE_MODES if m != base.get("impedance_mode")]
        for kw in variants:
            try:
                env = gym.make(env_id(t), **kw)
            except Exception:
                continue
            try:
                if _spaces_fit(obs_space, act_space, env):
                    extra = {k: v for k, v in kw.items() if base.get(k) != v}
                    fits.append(env_id(t) + (f" with {extra}" if extra else ""))
                    break
            finally:
                env.close()
    return fits


def check_policy_spaces(path: Path, obs_space, act_space, env: gym.Env, task: str, env_kwargs: dict) -> None:
    """Raise ``ValueError`` naming the spaces' shapes (and the tasks the policy fits) where the spaces a
    policy was trained on differ from the env's."""
    if obs_space is None or act_space is None or _spaces_fit(obs_space, act_space, env):
        return
    fits = _tasks_fitting(obs_space, act_space)
    hint = (
        f"it fits {', '.join(fits)}"
        if fits
        else "it fits none of the tasks with their configs' env kwargs (trained with other env kwargs?)"
    )
    raise ValueError(
        f"policy {path} does not fit {env_id(task)} (env kwargs {env_kwargs}): it was trained on observations "
        f"{describe_space(obs_space)} and actions {describe_space(act_space)}, the env has observations "
        f"{describe_space(env.observation_space)} and actions {describe_space(env.action_space)}; {hint}"
    )


def policy_file(task: str, policy: Path | str | None = None, baseline: bool = False, level: int = 0) -> Path:
    """The saved model ``policy``, or with ``baseline`` the shipped one of ``task`` at ``level``; ValueError if
    missing."""
    path = baseline_path(task, level) if baseline else Path(policy)
    if baseline and not path.exists():
        raise ValueError(
            f"no shipped policy of {task_name(task)} at level {level} ({path}); "
            f"shipped at levels {shipped_levels(task)}"
        )
    if not path.exists():
        raise ValueError(f"policy file not found: {path}")
    return path


class Actor:
    """A policy as a callable ``obs → action`` with ``reset()`` at each episode's start; ``normalization``:
    the observation statistics file a trained policy uses (None: none, or a scripted policy)."""

    def __init__(self, act, reset=None, normalization: Path | None = None):
        self._act, self._reset, self.normalization = act, reset, normalization

    def __call__(self, obs):
        return self._act(obs)

    def reset(self) -> None:
        if self._reset is not None:
            self._reset()


def make_actor(task: str, env: gym.Env, policy: Path | None, env_kwargs: dict) -> Actor:
    """The scripted controller of ``task`` (``policy`` None) or the saved SB3 model ``policy`` (SAC or PPO,
    checked against ``env``'s spaces, with its observation normalisation), acting deterministically."""
    if policy is None:
        from ..envs.scripted import scripted_policy

        scripted = scripted_policy(env)
        return Actor(scripted, scripted.reset)
    backend, saved_algo = saved_model(policy)
    if backend == "sbx":
        configure_xla(1)  # acting with a small network: XLA on one thread
        algo_class(saved_algo, f"the SBX model {policy}", "sbx")  # MissingDependency naming the jax extra
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.save_util import load_from_zip_file

    try:
        data, _, _ = load_from_zip_file(policy, device="cpu")
    except Exception as e:  # not a zip, or not SB3's
        raise ValueError(f"policy {policy} is not a saved Stable-Baselines3 model ({type(e).__name__}: {e})") from e
    if not isinstance(data, dict):
        raise ValueError(f"policy {policy} is not a saved Stable-Baselines3 model")
    # the saved hyperparameters tell the algorithm: SAC has an entropy target, PPO a clip range
    algo = "sac" if "target_entropy" in data else "ppo" if "clip_range" in data else None
    if algo is None:
        raise ValueError(f"policy {policy} is not a SAC or PPO model")
    residual = residual_settings(policy)
    seen = env if residual is None else ResidualAction(env, **residual)  # what the model observes and acts in
    check_policy_spaces(policy, data.get("observation_space"), data.get("action_space"), seen, task, env_kwargs)
    # HER's buffer needs the env; verbose 0: no "Wrapping the env ..." lines from models saved verbose
    cls = algo_class(saved_algo if backend == "sbx" else algo, backend=backend)
    model: BaseAlgorithm = cls.load(policy, env=seen, device="cpu", custom_objects={"verbose": 0})
    norm_file = _normalization_file(policy, task)
    norm = _load_normalization(norm_file, seen)
    if residual is None:
        return Actor(lambda obs: model.predict(norm(obs), deterministic=True)[0], None, norm_file)
    state = Residual(env, **residual)  # the wrapper's arithmetic, on the raw observations and actions

    def act(obs):
        return state.action(model.predict(norm(state.observe(obs)), deterministic=True)[0])

    return Actor(act, state.reset, norm_file)


def residual_settings(policy: Path) -> dict | None:
    """``scale``, ``max_offset`` and ``base_settings`` of the residual actions ``policy`` was trained on (its
    ``residual.json``), None if it was not."""
    file = Path(policy).parent / RESIDUAL_FILE
    if not file.is_file():
        return None
    saved = json.loads(file.read_text())
    settings = {"scale": check_scale(saved["scale"]), "max_offset": check_offset(saved.get("max_offset"))}
    return {**settings, "base_settings": saved.get("base_settings")}

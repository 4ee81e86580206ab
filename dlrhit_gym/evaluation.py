"""Evaluation of policies (``dlrhit-gym evaluate``): a saved SB3 model, the shipped baseline or the scripted
controller over seeded episodes — success rate, return, the task's metrics and motor work, an optional video.

A saved model is checked against the task's spaces first (a policy of another task is a clear error), its
observation normalisation is found beside it (``vecnormalize.pkl``: SB3's and rl-zoo3's layouts).
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import gymnasium as gym
import numpy as np

from .training import (
    NORMALIZATION_FILE,
    TASKS,
    VIDEO_FFMPEG_SUFFIXES,
    _algo_class,
    _require_sb3,
    baseline_path,
    env_id,
    env_kwargs_arguments,
    load_config,
    require,
    set_threads,
    task_env_kwargs,
    task_name,
)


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
    from .envs import IMPEDANCE_MODES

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


def check_video_path(video: Path | str) -> Path:
    """Fail early (before any episode runs) where ``video``'s format needs a writer that is missing:
    ``.gif`` needs only Pillow; other formats imageio, and ``.mp4`` & co. its ffmpeg plugin."""
    path = Path(video)
    suffix = path.suffix.lower()
    if not suffix:
        raise ValueError(f"--video {video}: give a file name with its format, e.g. episode.gif or episode.mp4")
    if suffix != ".gif":
        purpose = f"--video {path.name} (only .gif is written without it)"
        require("imageio", "video", purpose)
        if suffix in VIDEO_FFMPEG_SUFFIXES:
            require("imageio_ffmpeg", "video", purpose)
    return path


def _episode_metrics(infos: list[dict]) -> dict[str, float]:
    """Numeric task metrics of an episode: the last step's scalar entries of ``info`` (booleans included)."""
    last = infos[-1]
    skip = {"tip_pos", "tip_force", "x_d", "stiffness", "TimeLimit.truncated", "episode", "terminal_observation"}
    out = {}
    for k, v in last.items():
        if k in skip:
            continue
        if isinstance(v, (bool, int, float, np.floating, np.integer, np.bool_)):
            out[k] = float(v)
    if "force_error" in out:  # signed per episode; its mean over episodes can cancel
        out["abs_force_error"] = abs(out["force_error"])
    return out


def versions(with_rl: bool) -> dict[str, str]:
    """The versions an evaluation's numbers depend on (bit for bit): the simulator's, and the learner's."""
    import importlib.metadata as md

    names = ["mujoco", "numpy", "numba"] + (["torch", "stable-baselines3"] if with_rl else [])
    return {n: md.version(n) for n in names}


def policy_file(task: str, policy: Path | str | None = None, baseline: bool = False) -> Path:
    """The saved model ``policy``, or with ``baseline`` the shipped one of ``task``; ValueError if missing."""
    path = baseline_path(task) if baseline else Path(policy)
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
        from .envs.scripted import scripted_policy

        scripted = scripted_policy(env)
        return Actor(scripted, scripted.reset)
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
    check_policy_spaces(policy, data.get("observation_space"), data.get("action_space"), env, task, env_kwargs)
    # HER's buffer needs the env; verbose 0: no "Wrapping the env ..." lines from models saved verbose
    model: BaseAlgorithm = _algo_class(algo).load(policy, env=env, device="cpu", custom_objects={"verbose": 0})
    norm_file = _normalization_file(policy, task)
    norm = _load_normalization(norm_file, env)
    return Actor(lambda obs: model.predict(norm(obs), deterministic=True)[0], None, norm_file)


def evaluate(
    task: str,
    policy: Path | str | None = None,
    baseline: bool = False,
    scripted: bool = False,
    episodes: int = 50,
    seed: int = 0,
    video: Path | str | None = None,
    env_kwargs: dict | None = None,
    threads: int | None = 1,
) -> dict:
    """Success rate, mean return and mean task metrics of a policy over ``episodes`` episodes (seeds
    ``seed``, ``seed + 1``, …).

    Exactly one of ``policy`` (a saved SB3 model), ``baseline`` (the shipped policy) or ``scripted``
    (the hand-written controller of :mod:`dlrhit_gym.envs.scripted`) selects the actor.  A policy whose
    observation or action space differs from the task's raises ``ValueError`` naming both and the tasks
    it fits.  ``video`` records the first episode (``.gif``; other formats need the ``video`` extra).
    ``threads``: torch's thread count (``None``: torch's default).
    """
    import dlrhit_gym.envs  # noqa: F401

    task = task_name(task)
    if sum([policy is not None, baseline, scripted]) != 1:
        raise ValueError("exactly one of policy, baseline or scripted must be given")
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if video is not None:
        video = check_video_path(video)
    path = None
    if not scripted:
        path = policy_file(task, policy, baseline)
        _require_sb3("evaluating a trained policy")
        set_threads(threads)
    kwargs = task_env_kwargs(task, env_kwargs)
    env = gym.make(env_id(task), render_mode="rgb_array" if video else None, **kwargs)
    act = make_actor(task, env, path, kwargs)
    returns, successes, metrics, frames = [], [], [], []
    for ep in range(episodes):
        obs, info = env.reset(seed=seed + ep)
        act.reset()
        done, total, infos, work = False, 0.0, [], 0.0
        hand = env.unwrapped.hand
        theta = hand.motor_positions()
        if video and ep == 0:
            frames.append(env.render())
        while not done:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            total += float(reward)
            infos.append(info)
            done = terminated or truncated
            # motor work, sampled at the policy rate: Σ |τ_m| |Δθ| over the motors [J]
            new = hand.motor_positions()
            work += float(np.sum(np.abs(hand.data.ctrl[hand.index.actuator]) * np.abs(new - theta)))
            theta = new
            if video and ep == 0:
                frames.append(env.render())
        returns.append(total)
        successes.append(bool(info.get("is_success", False)))
        metrics.append({**_episode_metrics(infos), "motor_work_j": work})
    env.close()
    keys = sorted({k for m in metrics for k in m})
    actor = ["--scripted"] if scripted else (["--baseline"] if baseline else ["--policy", str(policy)])
    command = ["dlrhit-gym", "evaluate", task, *actor, "--episodes", str(episodes), "--seed", str(seed)]
    result = {
        "task": task,
        "env_id": env_id(task),
        "actor": "scripted" if scripted else ("baseline" if baseline else str(policy)),
        "episodes": episodes,
        "seeds": [seed, seed + episodes - 1],
        "env_kwargs": kwargs,
        "success_rate": float(np.mean(successes)),
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "metrics": {k: float(np.mean([m[k] for m in metrics if k in m])) for k in keys},
        "episode_returns": returns,
        "episode_successes": successes,
        "command": shlex.join([*command, *env_kwargs_arguments(env_kwargs), "--json"]),
        "versions": versions(with_rl=not scripted),
    }
    if not scripted:
        result["normalization"] = str(act.normalization) if act.normalization else None
    if video:
        write_video(video, frames, fps=env.metadata.get("render_fps", 25))
        result["video"] = str(video)
        result["video_frames"] = len(frames)
    return result


def write_video(path: Path | str, frames: list[np.ndarray], fps: float) -> None:
    """Write frames as an animated GIF (Pillow) or, with the ``video`` extra (imageio, imageio-ffmpeg),
    any format imageio knows (``.mp4``, …)."""
    if not frames:
        raise ValueError("no frames to write")
    path = check_video_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
        return
    import imageio.v3 as iio

    iio.imwrite(path, np.stack(frames), fps=fps)


def print_evaluation(result: dict, as_json: bool = False) -> None:
    lo, hi = result.get("seeds", (None, None))
    seeds = f", seeds {lo}–{hi}" if lo is not None and hi != lo else (f", seed {lo}" if lo is not None else "")
    n = result["episodes"]
    episodes = f"{n} episode{'s' if n != 1 else ''}"
    print(f"{result.get('env_id', result['task'])} ({result['actor']}), {episodes}{seeds}")
    if result.get("normalization"):
        print(f"  observation statistics {result['normalization']}")
    for k, v in result["metrics"].items():
        print(f"  {k:<22} {v:.4g}")
    if "video" in result:
        frames = result.get("video_frames", "?")
        print(f"  video of the first episode ({frames} frames) written to {Path(result['video']).resolve()}")
    print(
        f"success rate {result['success_rate']:.1%}, mean return {result['mean_return']:.3f} ± "
        f"{result['std_return']:.3f} ({episodes})"
    )
    if as_json:
        print(json.dumps(result))

"""Evaluation of policies (``dlrhit-gym evaluate``): a saved SB3 model, the shipped baseline or the scripted
controller over seeded episodes — success rate, return, the task's metrics and motor work, every episode's
return and success, the platform they were computed on (versions, CPU, kernels: :mod:`dlrhit_gym.fingerprint`), and
an optional video of the first episode.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import gymnasium as gym
import numpy as np

from ..envs.episodes import episode_metrics, run_episode
from ..fingerprint import fingerprint
from .extras import require_sb3, set_threads
from .policies import make_actor, policy_file
from .tasks import env_id, env_kwargs_arguments, task_env_kwargs, task_level, task_name
from .video import check_video_path, write_video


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
    kwargs = task_env_kwargs(task, env_kwargs)
    if not scripted:
        path = policy_file(task, policy, baseline, task_level(task, kwargs))
        require_sb3("evaluating a trained policy")
        set_threads(threads)
    env = gym.make(env_id(task), render_mode="rgb_array" if video else None, **kwargs)
    act = make_actor(task, env, path, kwargs)
    runs = [run_episode(env, act, seed + k, render=bool(video) and k == 0) for k in range(episodes)]
    env.close()
    actor = "scripted" if scripted else ("baseline" if baseline else str(policy))
    result = summarize(task, actor, runs, seed, kwargs, env_kwargs)
    if not scripted:
        result["normalization"] = str(act.normalization) if act.normalization else None
    if video:
        write_video(video, runs[0].frames, fps=env.metadata.get("render_fps", 25))
        result["video"] = str(video)
        result["video_frames"] = len(runs[0].frames)
    return result


def summarize(task: str, actor: str, runs: list, seed: int, env_kwargs: dict, given: dict | None) -> dict:
    """The record of an evaluation: success rate, return, mean task metrics, every episode's return and
    success, the env kwargs (``given``: those of the command line, for its ``command``) and the platform, on which
    a rerun gives these numbers bit for bit (elsewhere they agree to rounding, chaotic episodes apart)."""
    returns, successes = [ep.total_reward for ep in runs], [ep.success for ep in runs]
    metrics = [episode_metrics(ep) for ep in runs]
    keys = sorted({k for m in metrics for k in m})
    who = {"scripted": ["--scripted"], "baseline": ["--baseline"]}.get(actor, ["--policy", actor])
    command = ["dlrhit-gym", "evaluate", task, *who, "--episodes", str(len(runs)), "--seed", str(seed)]
    return {
        "task": task,
        "env_id": env_id(task),
        "actor": actor,
        "episodes": len(runs),
        "seeds": [seed, seed + len(runs) - 1],
        "env_kwargs": env_kwargs,
        "success_rate": float(np.mean(successes)),
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "metrics": {k: float(np.mean([m[k] for m in metrics if k in m])) for k in keys},
        "episode_returns": returns,
        "episode_successes": successes,
        "command": shlex.join([*command, *env_kwargs_arguments(given), "--json"]),
        "platform": fingerprint(with_rl=actor != "scripted"),
    }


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

"""Training and evaluation of the baseline agents with Stable-Baselines3 (``dlrhit-gym train / evaluate``).

Per-task hyperparameters live in ``agents/configs/<Task>.toml`` (shipped as ``dlrhit_gym.agents``): an
``[env]`` table of ``gym.make`` keyword arguments, a ``[train]`` table (default steps, evaluation period)
and one table per algorithm with its keyword arguments; ``[her]`` turns on hindsight experience replay
for goal-conditioned tasks.  A training run writes into ``--out``:

``model.zip`` (the final policy), ``best_model.zip``, ``checkpoints/``, ``tb/`` (TensorBoard),
``evaluations.npz``, ``learning_curve.csv`` / ``.png`` and ``command.txt`` (the exact command).
"""

from __future__ import annotations

import json
import shlex
import sys
import time
from importlib import resources
from pathlib import Path

import gymnasium as gym
import numpy as np
import tomllib

TASKS = ("FingerReach", "FingerPress", "FingerSlide", "HandReach", "HandGrasp")
NORMALIZATION_FILE = "vecnormalize.pkl"  # observation statistics saved beside model.zip when normalising
ALGOS = ("sac", "ppo")


def _check_task(task: str) -> str:
    if task not in TASKS:
        raise ValueError(f"task must be one of {TASKS}, got {task!r}")
    return task


def env_id(task: str) -> str:
    return f"DLRHit/{_check_task(task)}-v0"


def load_config(task: str) -> dict:
    """The shipped hyperparameters of ``task`` (``agents/configs/<task>.toml``)."""
    text = (resources.files("dlrhit_gym.agents") / "configs" / f"{_check_task(task)}.toml").read_text()
    return tomllib.loads(text)


def baseline_path(task: str) -> Path:
    """Where the shipped trained policy of ``task`` lives (``agents/<task>/model.zip``)."""
    with resources.as_file(resources.files("dlrhit_gym.agents") / _check_task(task) / "model.zip") as p:
        return Path(p)


def _algo_class(algo: str):
    from stable_baselines3 import PPO, SAC

    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    return {"sac": SAC, "ppo": PPO}[algo]


def make_vec_env(task: str, n_envs: int, seed: int, env_kwargs: dict | None = None, subprocess: bool = False):
    """``n_envs`` monitored copies of the task (subprocesses when ``subprocess`` and ``n_envs`` > 1)."""
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import dlrhit_gym.envs  # noqa: F401  (registers the ids in this process; subprocesses import it by id)

    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    vec_cls = SubprocVecEnv if subprocess and n_envs > 1 else DummyVecEnv
    return sb3_make_vec_env(
        f"dlrhit_gym:{env_id(task)}", n_envs=n_envs, seed=seed, env_kwargs=env_kwargs or {}, vec_env_cls=vec_cls
    )


def train(
    task: str,
    algo: str = "sac",
    steps: int | None = None,
    seed: int = 0,
    n_envs: int = 1,
    out: Path | str | None = None,
    env_kwargs: dict | None = None,
    eval_every: int | None = None,
    eval_episodes: int | None = None,
    progress_bar: bool = True,
    command: str | None = None,
    algo_kwargs: dict | None = None,
) -> Path:
    """Train ``algo`` on ``task`` with the shipped hyperparameters (``algo_kwargs`` overrides some);
    returns the output directory."""
    from stable_baselines3 import HerReplayBuffer
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback

    cls = _algo_class(algo)
    cfg = load_config(task)
    run = cfg.get("train", {})
    steps = int(steps or run.get("steps", 50_000))
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    eval_every = int(eval_every or run.get("eval_every", 5000))
    eval_episodes = int(eval_episodes or run.get("eval_episodes", 10))
    kwargs = {**cfg.get("env", {}), **(env_kwargs or {})}
    out = Path(out or Path("runs") / f"{task}-{algo}-s{seed}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "command.txt").write_text((command or shlex.join(["dlrhit-gym", *sys.argv[1:]])) + "\n")
    env = make_vec_env(task, n_envs, seed, kwargs, subprocess=True)
    eval_env = make_vec_env(task, 1, seed + 10_000, kwargs)
    if run.get("normalize_observations", False):  # running mean/std of the observations (SB3 VecNormalize)
        from stable_baselines3.common.vec_env import VecNormalize

        env = VecNormalize(env, norm_obs=True, norm_reward=False)
        eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, training=False)  # synced by EvalCallback
    hyper = {**cfg.get(algo, {}), **(algo_kwargs or {})}
    if algo == "sac" and "her" in cfg:
        hyper["replay_buffer_class"] = HerReplayBuffer
        hyper["replay_buffer_kwargs"] = dict(cfg["her"])
    policy = "MultiInputPolicy" if isinstance(env.observation_space, gym.spaces.Dict) else "MlpPolicy"
    model = cls(policy, env, seed=seed, verbose=0, tensorboard_log=str(out / "tb"), device="cpu", **hyper)
    per_env = max(1, eval_every // n_envs)
    callbacks = CallbackList(
        [
            EvalCallback(
                eval_env,
                n_eval_episodes=eval_episodes,
                eval_freq=per_env,
                log_path=str(out),
                best_model_save_path=str(out),
                deterministic=True,
                verbose=0,
            ),
            CheckpointCallback(
                save_freq=max(per_env, steps // (5 * n_envs)), save_path=str(out / "checkpoints"), name_prefix="model"
            ),
        ]
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, callback=callbacks, progress_bar=progress_bar, tb_log_name=algo)
    wall = time.perf_counter() - t0
    model.save(out / "model.zip")
    if hasattr(env, "obs_rms"):
        env.save(str(out / NORMALIZATION_FILE))
    env.close()
    eval_env.close()
    write_learning_curve(out, title=f"{algo.upper()} on {env_id(task)} (seed {seed})", wall_time_s=wall)
    return out


def _load_normalization(path: Path, env: gym.Env):
    """The observation normalisation a policy was trained with (identity if it was trained without)."""
    if not path.exists():
        return lambda obs: obs
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    vn = VecNormalize.load(str(path), DummyVecEnv([lambda: env]))
    vn.training = False
    return vn.normalize_obs


def write_learning_curve(out: Path, title: str, wall_time_s: float | None = None) -> None:
    """``learning_curve.csv`` and ``.png`` from the ``evaluations.npz`` that ``EvalCallback`` writes."""
    path = out / "evaluations.npz"
    if not path.exists():
        return
    ev = np.load(path)
    steps, returns = ev["timesteps"], ev["results"]
    success = (
        ev["successes"].mean(axis=1) if "successes" in ev and ev["successes"].size else np.full(len(steps), np.nan)
    )
    rows = ["timesteps,mean_return,std_return,success_rate"]
    rows += [f"{s},{r.mean():.6g},{r.std():.6g},{p:.4g}" for s, r, p in zip(steps, returns, success, strict=True)]
    (out / "learning_curve.csv").write_text("\n".join(rows) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    m, s = returns.mean(axis=1), returns.std(axis=1)
    ax.plot(steps, m, "b", label="mean evaluation return")
    ax.fill_between(steps, m - s, m + s, color="b", alpha=0.2)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("return")
    ax2 = ax.twinx()
    ax2.plot(steps, success, "g--", label="success rate")
    ax2.set_ylim(-0.02, 1.02)
    ax2.set_ylabel("success rate", color="g")
    suffix = f" — {wall_time_s / 60:.0f} min" if wall_time_s else ""
    ax.set_title(title + suffix, fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "learning_curve.png", dpi=110)
    plt.close(fig)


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


def evaluate(
    task: str,
    policy: Path | str | None = None,
    baseline: bool = False,
    scripted: bool = False,
    episodes: int = 50,
    seed: int = 0,
    video: Path | str | None = None,
    env_kwargs: dict | None = None,
) -> dict:
    """Success rate, mean return and mean task metrics of a policy over ``episodes`` episodes.

    Exactly one of ``policy`` (a saved SB3 model), ``baseline`` (the shipped policy) or ``scripted``
    (the hand-written controller of :mod:`dlrhit_gym.envs.scripted`) selects the actor.
    """
    import dlrhit_gym.envs  # noqa: F401

    if sum([policy is not None, baseline, scripted]) != 1:
        raise ValueError("exactly one of policy, baseline or scripted must be given")
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    kwargs = {**load_config(task).get("env", {}), **(env_kwargs or {})}
    env = gym.make(env_id(task), render_mode="rgb_array" if video else None, **kwargs)
    if scripted:
        from .envs.scripted import scripted_policy

        act = scripted_policy(env)
    else:
        path = baseline_path(task) if baseline else Path(policy)
        if not path.exists():
            raise ValueError(f"policy file not found: {path}")
        from stable_baselines3.common.base_class import BaseAlgorithm
        from stable_baselines3.common.save_util import load_from_zip_file

        data, _, _ = load_from_zip_file(path, device="cpu")
        # the saved hyperparameters tell the algorithm: SAC has an entropy target, PPO a clip range
        algo = "sac" if "target_entropy" in data else "ppo" if "clip_range" in data else None
        if algo is None:
            raise ValueError(f"policy {path} is not a SAC or PPO model")
        model: BaseAlgorithm = _algo_class(algo).load(path, env=env, device="cpu")  # HER's buffer needs the env

        norm = _load_normalization(path.parent / NORMALIZATION_FILE, env)

        def act(obs):
            return model.predict(norm(obs), deterministic=True)[0]

    returns, successes, metrics, frames = [], [], [], []
    for ep in range(episodes):
        obs, info = env.reset(seed=seed + ep)
        if scripted:
            act.reset()
        done, total, infos, work = False, 0.0, [], 0.0
        hand = env.unwrapped.hand
        theta = hand.motor_positions()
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
    result = {
        "task": task,
        "actor": "scripted" if scripted else ("baseline" if baseline else str(policy)),
        "episodes": episodes,
        "success_rate": float(np.mean(successes)),
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "metrics": {k: float(np.mean([m[k] for m in metrics if k in m])) for k in keys},
    }
    if video:
        write_video(Path(video), frames, fps=env.metadata.get("render_fps", 25))
        result["video"] = str(video)
    return result


def write_video(path: Path, frames: list[np.ndarray], fps: float) -> None:
    """Write frames as an animated GIF (Pillow) or, with imageio installed, any format imageio knows."""
    if not frames:
        raise ValueError("no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
        return
    try:
        import imageio.v3 as iio
    except ImportError:
        raise ValueError(
            f"--video {path}: only .gif is supported without imageio; pip install imageio[ffmpeg]"
        ) from None
    iio.imwrite(path, np.stack(frames), fps=fps)


def print_evaluation(result: dict, as_json: bool = False) -> None:
    print(f"{result['task']} ({result['actor']}), {result['episodes']} episodes")
    print(f"  success rate  {result['success_rate']:.1%}")
    print(f"  mean return   {result['mean_return']:.3f} ± {result['std_return']:.3f}")
    for k, v in result["metrics"].items():
        print(f"  {k:<13} {v:.4g}")
    if as_json:
        print(json.dumps(result))

"""Training and evaluation of the baseline agents with Stable-Baselines3 (``dlrhit-gym train / evaluate``).

Per-task hyperparameters live in ``agents/configs/<Task>.toml`` (shipped as ``dlrhit_gym.agents``): an
``[env]`` table of ``gym.make`` keyword arguments, a ``[train]`` table (default steps, evaluation period)
and one table per algorithm with its keyword arguments; ``[her]`` turns on hindsight experience replay
for goal-conditioned tasks.  A training run writes into ``--out``:

``model.zip`` (the final policy), ``vecnormalize.pkl`` (its observation statistics), ``best_model.zip`` (with
``best_vecnormalize.pkl``: the evaluation of the highest success rate, ties broken by return),
``checkpoints/`` (models with their statistics), ``tb/`` (TensorBoard), ``evaluations.npz``,
``learning_curve.csv`` / ``.png``, ``summary.json`` (steps, wall time, final evaluation) and
``command.txt`` (the exact command).

A run evaluates the policy at least :data:`MIN_EVALUATIONS` times (every ``eval_every`` steps, by
default the config's period or a fifth of the run, whichever is shorter) and always once at its end.
Tasks are named by their short name (``FingerPress``) or their Gymnasium id (``DLRHit/FingerPress-v0``,
``dlrhit_gym:DLRHit/FingerPress-v0``).  The ``rl`` extra (``pip install 'dlrhit-gym[rl]'``) provides
Stable-Baselines3, torch and TensorBoard; without it :class:`MissingDependency` says so.
"""

from __future__ import annotations

import importlib
import json
import math
import re
import shlex
import sys
import time
import tomllib
from importlib import resources
from pathlib import Path
from types import ModuleType

import gymnasium as gym
import numpy as np

TASKS = ("FingerReach", "FingerPress", "FingerSlide", "HandReach", "HandGrasp")
NORMALIZATION_FILE = "vecnormalize.pkl"  # observation statistics saved beside model.zip when normalising
ALGOS = ("sac", "ppo")
MIN_EVALUATIONS = 5  # a run shorter than 5 × the config's eval_every evaluates every steps // 5
VIDEO_FFMPEG_SUFFIXES = (".mp4", ".m4v", ".mov", ".mkv", ".avi", ".webm")


class MissingDependency(ModuleNotFoundError):
    """An optional dependency of dlrhit-gym is not installed; the message names the extra to install."""


def require(module: str, extra: str, purpose: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingDependency` naming ``pip install 'dlrhit-gym[extra]'``."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        missing = e.name or module
        raise MissingDependency(
            f"{purpose} needs {missing}, part of the optional extra '{extra}' of dlrhit-gym: "
            f"pip install 'dlrhit-gym[{extra}]'",
            name=missing,
        ) from None


def _require_sb3(purpose: str) -> None:
    require("torch", "rl", purpose)
    require("stable_baselines3", "rl", purpose)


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
    from .envs import ENV_IDS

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


def task_env_kwargs(task: str, overrides: dict | None = None) -> dict:
    """The ``gym.make`` keyword arguments of ``task`` as training, evaluation and collection use them: the
    config's ``[env]`` table with ``overrides`` on top (``--env-kwargs`` of the command line)."""
    return {**load_config(task).get("env", {}), **(overrides or {})}


def env_kwargs_arguments(env_kwargs: dict | None) -> list[str]:
    """``env_kwargs`` as the command line's ``--env-kwargs KEY=VALUE ...`` arguments (none if empty)."""
    return ["--env-kwargs", *(f"{k}={v!r}" for k, v in env_kwargs.items())] if env_kwargs else []


def check_env_kwargs(task: str, env_kwargs: dict) -> None:
    """ValueError naming any of ``env_kwargs`` that ``task``'s env does not accept, with those it accepts
    (before anything is made or written)."""
    from .envs import env_class

    cls = env_class(env_id(task))
    accepted = cls.accepted_arguments()
    unknown = sorted(set(env_kwargs) - set(accepted))
    if unknown:
        raise ValueError(f"env kwargs {unknown}: {cls.__name__} has no such argument; it accepts {accepted}")


def baseline_path(task: str) -> Path:
    """Where the shipped trained policy of ``task`` lives (``agents/<task>/model.zip``)."""
    with resources.as_file(resources.files("dlrhit_gym.agents") / task_name(task) / "model.zip") as p:
        return Path(p)


def _algo_class(algo: str):
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    from stable_baselines3 import PPO, SAC

    return {"sac": SAC, "ppo": PPO}[algo]


def set_threads(threads: int | None) -> None:
    """``torch.set_num_threads(threads)`` (``None``: leave torch's default, one thread per core).

    The networks here are small (2 × 128 or 2 × 256 units): torch's intra-op threads gain nothing and, on
    a loaded machine, compete with the environments — SAC on FingerReach with both of two cores busy
    elsewhere ran 101 steps/s with one thread and 33 with torch's default (two)."""
    if threads is None:
        return
    if int(threads) < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    import torch

    torch.set_num_threads(int(threads))


def ppo_rollout(steps: int, n_envs: int, n_steps: int, batch_size: int) -> tuple[int, int]:
    """PPO's ``(n_steps, batch_size)`` for a budget of ``steps`` environment steps on ``n_envs`` envs.

    PPO collects whole rollouts of ``n_steps × n_envs`` steps, so a rollout longer than the budget, or one
    that does not divide it, runs past ``steps``.  Returns the configured values where ``n_steps × n_envs``
    divides ``steps``; otherwise the ``n_steps`` in [n_steps_max / 2, n_steps_max] (n_steps_max =
    min(n_steps, steps // n_envs)) that overshoots the budget least (exactly, where one divides it),
    with the largest ``batch_size`` ≤ the configured one that divides the rollout (so no mini-batch is
    truncated)."""
    if n_envs < 1 or n_steps < 1 or batch_size < 1:
        raise ValueError(f"n_envs, n_steps and batch_size must be >= 1, got {n_envs}, {n_steps}, {batch_size}")
    if steps < 2 * n_envs:
        raise ValueError(f"PPO needs at least 2 steps per environment: steps >= {2 * n_envs}, got {steps}")

    def batch(rollout: int) -> int:
        return max(d for d in range(1, min(batch_size, rollout) + 1) if rollout % d == 0)

    if n_steps * n_envs <= steps and steps % (n_steps * n_envs) == 0 and (n_steps * n_envs) % batch_size == 0:
        return n_steps, batch_size
    top = max(2, min(n_steps, steps // n_envs))

    def cost(n: int) -> tuple:
        rollout = n * n_envs
        overshoot = math.ceil(steps / rollout) * rollout - steps
        b = batch(rollout)
        return (b < min(batch_size, rollout) // 2, overshoot, -n)  # a usable batch, least overshoot, long

    best = min(range(max(2, (top + 1) // 2), top + 1), key=cost)
    return best, batch(best * n_envs)


def make_vec_env(task: str, n_envs: int, seed: int, env_kwargs: dict | None = None):
    """``n_envs`` monitored copies of the task, stepped on a thread pool when ``n_envs`` > 1
    (:class:`~dlrhit_gym.envs.sb3_vec_env.ThreadedVecEnv`: the kernels release the GIL)."""
    _require_sb3("training")
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    import dlrhit_gym.envs  # noqa: F401  (registers the ids)
    from dlrhit_gym.envs.sb3_vec_env import ThreadedVecEnv

    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    vec_cls = ThreadedVecEnv if n_envs > 1 else DummyVecEnv
    return sb3_make_vec_env(
        f"dlrhit_gym:{env_id(task)}", n_envs=n_envs, seed=seed, env_kwargs=env_kwargs or {}, vec_env_cls=vec_cls
    )


def _callbacks(eval_env, out: Path, eval_freq: int, eval_episodes: int, save_freq: int):
    """SB3's evaluation and checkpoint callbacks, each also run once at the end of training (unless
    its last run was at the final step): a run of any length ends with an evaluation and a checkpoint."""
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback

    class FinalEvalCallback(EvalCallback):
        """Also keeps ``best_model.zip`` (and its ``best_vecnormalize.pkl``): the evaluation of the highest
        success rate, ties broken by mean return — a return can rank policies differently from success."""

        best_key = (-math.inf, -math.inf)

        def _on_step(self) -> bool:
            n = len(self.evaluations_timesteps)
            go_on = super()._on_step()
            if len(self.evaluations_timesteps) > n:
                success = np.mean(self.evaluations_successes[-1]) if self.evaluations_successes else -math.inf
                key = (float(success), float(np.mean(self.evaluations_results[-1])))
                if key > self.best_key:
                    self.best_key = key
                    self.model.save(out / "best_model.zip")
                    train_env = self.model.get_vec_normalize_env()
                    if train_env is not None:
                        train_env.save(str(out / ("best_" + NORMALIZATION_FILE)))
            return go_on

        def _on_training_end(self) -> None:
            self.num_timesteps = self.model.num_timesteps
            if self.evaluations_timesteps and self.evaluations_timesteps[-1] == self.num_timesteps:
                return
            freq, self.eval_freq = self.eval_freq, 1  # _on_step evaluates where n_calls % eval_freq == 0
            try:
                self._on_step()
            finally:
                self.eval_freq = freq

    class FinalCheckpointCallback(CheckpointCallback):
        def _on_training_end(self) -> None:
            self.num_timesteps = self.model.num_timesteps
            if Path(self._checkpoint_path(extension="zip")).exists():
                return
            freq, self.save_freq = self.save_freq, 1
            try:
                self._on_step()
            finally:
                self.save_freq = freq

    return CallbackList(
        [
            FinalEvalCallback(
                eval_env,
                n_eval_episodes=eval_episodes,
                eval_freq=eval_freq,
                log_path=str(out),
                deterministic=True,
                verbose=0,
            ),
            FinalCheckpointCallback(
                save_freq=save_freq, save_path=str(out / "checkpoints"), name_prefix="model", save_vecnormalize=True
            ),
        ]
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
    threads: int | None = 1,
    verbose: bool = False,
    demos: str | None = None,
    demo_episodes: int | None = None,
) -> Path:
    """Train ``algo`` on ``task`` with the shipped hyperparameters (``algo_kwargs`` overrides some);
    returns the output directory (its ``summary.json`` holds the final evaluation, see
    :func:`training_summary`).

    ``eval_every`` (environment steps; default: the config's, at most ``steps // 5``) sets the period of
    the evaluations on ``eval_episodes`` episodes (default: the config's); the run also evaluates at its
    end.  ``threads`` sets torch's thread count (``None``: torch's default).  PPO's ``n_steps`` and
    ``batch_size`` are fitted to ``steps`` (:func:`ppo_rollout`).  ``verbose`` prints the plan and any
    adjustment.  ``demos`` ("scripted": ``demo_episodes`` episodes of the scripted controller, seeds 20 000 +
    ``seed`` on; or a Minari dataset id) trains SAC with demonstrations (:mod:`dlrhit_gym.demos`, settings
    from the config's ``[demos]`` table; its ``[demos.train]`` table, if any, sets the steps and evaluations)."""
    task = task_name(task)
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    _require_sb3("dlrhit-gym train")
    require("tensorboard", "rl", "dlrhit-gym train (TensorBoard logs)")
    if progress_bar:
        require("rich", "rl", "the progress bar of dlrhit-gym train")
        require("tqdm", "rl", "the progress bar of dlrhit-gym train")
    from stable_baselines3 import HerReplayBuffer

    say = print if verbose else (lambda *a, **k: None)
    cls = _algo_class(algo)
    cfg = load_config(task)
    run = cfg.get("train", {})
    if demos:  # checked before anything is made or written
        from .demos import settings

        demo_settings = settings(task, algo, cfg)
        run = {**run, **demo_settings.get("train", {})}
    steps = int(steps if steps is not None else run.get("steps", 50_000))
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    if eval_every is None:
        eval_every = min(int(run.get("eval_every", 5000)), max(1, steps // MIN_EVALUATIONS))
    eval_every = int(eval_every)
    if eval_every < 1:
        raise ValueError(f"eval_every must be >= 1, got {eval_every}")
    eval_episodes = int(eval_episodes if eval_episodes is not None else run.get("eval_episodes", 10))
    if eval_episodes < 1:
        raise ValueError(f"eval_episodes must be >= 1, got {eval_episodes}")
    hyper = {**cfg.get(algo, {}), **(algo_kwargs or {})}
    notes = []
    if algo == "ppo":
        n_steps, batch_size = hyper.get("n_steps", 2048), hyper.get("batch_size", 64)
        hyper["n_steps"], hyper["batch_size"] = ppo_rollout(steps, n_envs, n_steps, batch_size)
        if (hyper["n_steps"], hyper["batch_size"]) != (n_steps, batch_size):
            notes.append(
                f"PPO: n_steps {n_steps} → {hyper['n_steps']}, batch_size {batch_size} → {hyper['batch_size']} "
                f"(rollouts of {n_envs} env(s) × {hyper['n_steps']} steps fit --steps {steps})"
            )
        rollout = hyper["n_steps"] * n_envs
        planned, why = math.ceil(steps / rollout) * rollout, f"PPO collects whole rollouts of {rollout} steps"
    else:
        planned, why = math.ceil(steps / n_envs) * n_envs, f"the {n_envs} envs step together"
    if planned != steps:
        notes.append(f"runs {planned:,} steps, not {steps:,}: {why}")
    set_threads(threads)
    kwargs = task_env_kwargs(task, env_kwargs)
    out = Path(out or Path("runs") / f"{task}-{algo}-s{seed}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "command.txt").write_text((command or shlex.join(["dlrhit-gym", *sys.argv[1:]])) + "\n")
    say(
        f"training {algo.upper()}{' + HER' if algo == 'sac' and 'her' in cfg else ''} on {env_id(task)} for "
        f"{steps:,} steps ({n_envs} env{'s' if n_envs > 1 else ''}, seed {seed}, "
        f"{threads or 'default'} torch thread{'s' if threads != 1 else ''}); evaluation every {eval_every:,} steps "
        f"and at the end on {eval_episodes} episode{'s' if eval_episodes != 1 else ''} → {out}"
    )
    for note in notes:
        say(note)
    env = make_vec_env(task, n_envs, seed, kwargs)
    eval_env = make_vec_env(task, 1, seed + 10_000, kwargs)
    if run.get("normalize_observations", False):  # running mean/std of the observations (SB3 VecNormalize)
        from stable_baselines3.common.vec_env import VecNormalize

        from .normalization import scale_tallies_by_bounds

        env = VecNormalize(env, norm_obs=True, norm_reward=False)
        eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, training=False)  # synced by EvalCallback
        layout, tallies = (env.get_attr(a, [0])[0] for a in ("observation_layout", "tally_components"))
        scale_tallies_by_bounds(env, layout, tallies, env.observation_space)  # the tallies: by their bounds
    if algo == "sac" and "her" in cfg:
        hyper["replay_buffer_class"] = HerReplayBuffer
        hyper["replay_buffer_kwargs"] = dict(cfg["her"])
    demo = _demonstrations(task, demo_settings, demos, demo_episodes, seed, kwargs, env) if demos else None
    if demo is not None:
        from .demos import DemoHerReplayBuffer, DemoReplayBuffer

        hyper["replay_buffer_class"] = DemoHerReplayBuffer if "her" in cfg else DemoReplayBuffer
        hyper["replay_buffer_kwargs"] = {
            **hyper.get("replay_buffer_kwargs", {}),
            "demonstrations": demo["data"],
            "demo_fraction": demo["fraction"],
        }
    policy = "MultiInputPolicy" if isinstance(env.observation_space, gym.spaces.Dict) else "MlpPolicy"
    model = cls(policy, env, seed=seed, verbose=0, tensorboard_log=str(out / "tb"), device="cpu", **hyper)
    demo_summary = None
    if demo is not None:
        from .demos import add_behaviour_cloning, unlink_demonstrations, warm_start

        unlink_demonstrations(model)
        batch = int(hyper.get("batch_size", 256))
        before, after = warm_start(model, int(demo["warm_start_steps"]), batch)
        warmup = int(demo["critic_warmup_steps"])
        add_behaviour_cloning(model, float(demo["weight"]), float(demo["anneal_fraction"]) * steps, batch, warmup)
        demo_summary = {
            "source": demos,
            "transitions": len(demo["data"]),
            "success_of_demonstrations": demo["data"].successes,
            "warm_start_action_mse": [before, after],
            **{k: demo[k] for k in ("fraction", "warm_start_steps", "weight", "critic_warmup_steps", "action_noise")},
            "freeze_normalizer": demo["freeze_normalizer"] and hasattr(env, "obs_rms"),
            "anneal_fraction": "inf" if math.isinf(demo["anneal_fraction"]) else demo["anneal_fraction"],
            "scripted_settings": demo.get("scripted"),
        }
        say(
            f"demonstrations: {demos}, {len(demo['data'])} transitions (success {demo['data'].successes:.0%}); "
            f"warm start: action MSE {before:.3f} → {after:.3f}"
        )
    per_env = max(1, eval_every // n_envs)
    callbacks = _callbacks(eval_env, out, per_env, eval_episodes, max(per_env, steps // (MIN_EVALUATIONS * n_envs)))
    t0 = time.perf_counter()
    try:
        model.learn(total_timesteps=steps, callback=callbacks, progress_bar=progress_bar, tb_log_name=algo)
        wall = time.perf_counter() - t0
        model.save(out / "model.zip")
        if hasattr(env, "obs_rms"):
            env.save(str(out / NORMALIZATION_FILE))
    finally:
        env.close()
        eval_env.close()
    title = f"{algo.upper()} on {env_id(task)} (seed {seed})"
    write_learning_curve(out, title=title, wall_time_s=wall)
    summary = {
        "task": task,
        "env_id": env_id(task),
        "algo": algo,
        "seed": seed,
        "n_envs": n_envs,
        "steps": int(model.num_timesteps),
        "requested_steps": steps,
        "wall_time_s": wall,
        "steps_per_s": model.num_timesteps / wall if wall > 0 else float("nan"),
        "threads": threads,
        "env_kwargs": kwargs,
        "notes": notes,
        "demonstrations": demo_summary,
        "final_evaluation": _last_evaluation(out),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return out


def _demonstrations(task, s, source, episodes, seed, env_kwargs, env) -> dict:
    """The demonstrations of ``source`` with the ``[demos]`` settings ``s``; the observation normaliser (if
    any) starts from their statistics, so that the warm start fits the actor to what it will see, and keeps
    them where ``freeze_normalizer`` is set."""
    from .demos import dataset_demonstrations, scripted_demonstrations

    n = int(episodes if episodes is not None else s["episodes"])
    if n < 1:
        raise ValueError(f"demo_episodes must be >= 1, got {n}")
    scripted = s.get("scripted")
    if source == "scripted":
        data = scripted_demonstrations(task, n, 20_000 + seed, env_kwargs, scripted, float(s["action_noise"]))
    else:
        data = dataset_demonstrations(source)
    space = env.observation_space
    spaces = dict(space.spaces) if isinstance(space, gym.spaces.Dict) else {None: space}
    observed = data.observations if isinstance(data.observations, dict) else {None: data.observations}
    shapes = {k: v.shape[1:] for k, v in observed.items()}
    if shapes != {k: v.shape for k, v in spaces.items()} or data.actions.shape[1:] != env.action_space.shape:
        raise ValueError(
            f"demos {source!r} have observations {shapes.get(None, shapes)} and actions {data.actions.shape[1:]}, "
            f"the env of {task} {space} and {env.action_space.shape}"
        )
    if hasattr(env, "obs_rms"):
        rms = env.obs_rms if isinstance(env.obs_rms, dict) else {None: env.obs_rms}
        for k, r in rms.items():
            r.update(observed[k])
        env.training = not s["freeze_normalizer"]  # frozen: the statistics stay the demonstrations'
    return {**s, "data": data}


def _last_evaluation(out: Path) -> dict | None:
    path = out / "evaluations.npz"
    if not path.exists():
        return None
    ev = np.load(path)
    if not len(ev["timesteps"]):
        return None
    returns = ev["results"][-1]
    successes = ev["successes"][-1] if "successes" in ev and ev["successes"].size else None
    return {
        "timesteps": int(ev["timesteps"][-1]),
        "episodes": int(returns.size),
        "mean_return": float(returns.mean()),
        "std_return": float(returns.std()),
        "success_rate": float(np.mean(successes)) if successes is not None else None,
        "evaluations": int(len(ev["timesteps"])),
    }


def training_summary(out: Path | str) -> dict:
    """The ``summary.json`` a :func:`train` run wrote into ``out``."""
    return json.loads((Path(out) / "summary.json").read_text())


def format_training_summary(summary: dict, out: Path | str) -> str:
    """Two lines for the end of ``dlrhit-gym train``: where the files are, and the final evaluation."""
    task, algo = summary["task"], summary["algo"]
    lines = [
        f"model, learning curve and logs in {out} (evaluate: dlrhit-gym evaluate {task} --policy "
        f"{Path(out) / 'model.zip'})"
    ]
    ev = summary.get("final_evaluation")
    head = (
        f"{task} {algo.upper()}, {summary['steps']:,} steps in {summary['wall_time_s']:.0f} s "
        f"({summary['steps_per_s']:.0f} steps/s)"
    )
    if ev is None:
        lines.append(f"{head}: no evaluation recorded")
    else:
        rate = "n/a" if ev["success_rate"] is None else f"{ev['success_rate']:.0%}"
        n = ev["episodes"]
        lines.append(
            f"{head}: final evaluation ({n} episode{'s' if n != 1 else ''}) success rate {rate}, "
            f"mean return {ev['mean_return']:.2f} ± {ev['std_return']:.2f}"
        )
    return "\n".join(lines)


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
    from .figures import pyplot, save

    fig, ax = pyplot().subplots(figsize=(6, 3.5))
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
    save(fig, out, "learning_curve.png")

"""Training of the baseline agents with Stable-Baselines3 (``dlrhit-gym train``): SAC (with HER for the
goal-conditioned HandReach, with demonstrations where asked) or PPO, on the shipped hyperparameters of
``agents/configs/<Task>.toml`` (:mod:`dlrhit_gym.rl.tasks`).  A run writes into ``--out``:

``model.zip`` (the final policy), ``vecnormalize.pkl`` (its observation statistics), ``best_model.zip`` (with
``best_vecnormalize.pkl``: the evaluation of the highest success rate, ties broken by return),
``checkpoints/`` (models with their statistics), ``tb/`` (TensorBoard), ``evaluations.npz``,
``learning_curve.csv`` / ``.png``, ``summary.json`` (steps, wall time, final evaluation) and
``command.txt`` (the exact command).

A run evaluates the policy at least :data:`MIN_EVALUATIONS` times (every ``eval_every`` steps, by
default the config's period or a fifth of the run, whichever is shorter) and always once at its end.
The ``rl`` extra (``pip install 'dlrhit-gym[rl]'``) provides Stable-Baselines3, torch and TensorBoard;
without it :class:`~dlrhit_gym.rl.extras.MissingDependency` says so.  Stable-Baselines3 is imported only
once that is checked.
"""

from __future__ import annotations

import json
import math
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym

from .backends import configure_xla, resolve_backend, sbx_hyper, two_cpu_devices
from .curves import last_evaluation, write_learning_curve
from .extras import require, require_sb3, set_threads
from .policies import algo_class
from .tasks import NORMALIZATION_FILE, config_env_kwargs, env_id, load_config, task_name

MIN_EVALUATIONS = 5  # a run shorter than 5 × the config's eval_every evaluates every steps // 5


def at_least_one(name: str, value) -> int:
    """``value`` as an int, or ValueError naming ``name`` where it is below 1."""
    if int(value) < 1:
        raise ValueError(f"{name} must be >= 1, got {value}")
    return int(value)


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


def make_vec_env(task: str, n_envs: int, seed: int, env_kwargs: dict | None = None, residual: dict | None = None):
    """``n_envs`` monitored copies of the task, stepped on a thread pool when ``n_envs`` > 1
    (:class:`~dlrhit_gym.envs.sb3_vec_env.ThreadedVecEnv`: the kernels release the GIL); with ``residual``
    (``scale``, ``max_offset``) the actions are corrections to the scripted controller's
    (:class:`~dlrhit_gym.envs.residual.ResidualAction`)."""
    require_sb3("training")
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    import dlrhit_gym.envs  # noqa: F401  (registers the ids)
    from dlrhit_gym.envs.sb3_vec_env import ThreadedVecEnv

    at_least_one("n_envs", n_envs)
    vec_cls = ThreadedVecEnv if n_envs > 1 else DummyVecEnv
    wrap = {}
    if residual is not None:
        from dlrhit_gym.envs.residual import ResidualAction

        wrap = {"wrapper_class": ResidualAction, "wrapper_kwargs": residual}
    return sb3_make_vec_env(
        f"dlrhit_gym:{env_id(task)}", n_envs=n_envs, seed=seed, env_kwargs=env_kwargs or {}, vec_env_cls=vec_cls, **wrap
    )


@dataclass
class Plan:
    """What a run will do, checked before anything is made or written: its steps and evaluations, the
    algorithm's keyword arguments (PPO's rollout fitted to the steps), the ``[demos]`` settings, and notes
    on what was adjusted."""

    steps: int
    eval_every: int
    eval_episodes: int
    hyper: dict
    demos: dict | None = None
    notes: list[str] = field(default_factory=list)


def plan_run(
    task: str, cfg: dict, algo: str, steps, n_envs: int, eval_every, eval_episodes, algo_kwargs, demos, residual=False
) -> Plan:
    """The :class:`Plan` of a run of ``algo`` on ``task`` with the config ``cfg`` and the given overrides (None: the
    config's; with ``demos`` its ``[demos.train]`` table over ``[train]``; with ``residual`` its
    ``[residual.train]`` and ``[residual.<algo>]`` tables over ``[train]`` and ``[<algo>]``)."""
    run = cfg.get("train", {})
    demo_settings = None
    if demos:
        from .demos import settings

        demo_settings = settings(task, algo, cfg)
        run = {**run, **demo_settings.get("train", {})}
    if residual:
        run = {**run, **cfg.get("residual", {}).get("train", {})}
        algo_kwargs = {**cfg.get("residual", {}).get(algo, {}), **(algo_kwargs or {})}
    steps = at_least_one("steps", steps if steps is not None else run.get("steps", 50_000))
    at_least_one("n_envs", n_envs)
    if eval_every is None:
        eval_every = min(int(run.get("eval_every", 5000)), max(1, steps // MIN_EVALUATIONS))
    eval_every = at_least_one("eval_every", eval_every)
    episodes = eval_episodes if eval_episodes is not None else run.get("eval_episodes", 10)
    eval_episodes = at_least_one("eval_episodes", episodes)
    table = {**cfg.get("sac", {}), **cfg.get(algo, {})} if algo in ("tqc", "crossq") else cfg.get(algo, {})
    plan = Plan(steps, eval_every, eval_episodes, {**table, **(algo_kwargs or {})}, demo_settings)
    if algo == "ppo" and "gradient_steps" in (algo_kwargs or {}):
        raise ValueError("gradient_steps is SAC's (PPO makes n_epochs passes over each rollout)")
    if algo == "ppo":
        n_steps, batch_size = plan.hyper.get("n_steps", 2048), plan.hyper.get("batch_size", 64)
        plan.hyper["n_steps"], plan.hyper["batch_size"] = ppo_rollout(steps, n_envs, n_steps, batch_size)
        if (plan.hyper["n_steps"], plan.hyper["batch_size"]) != (n_steps, batch_size):
            plan.notes.append(
                f"PPO: n_steps {n_steps} → {plan.hyper['n_steps']}, batch_size {batch_size} → "
                f"{plan.hyper['batch_size']} (rollouts of {n_envs} env(s) × {plan.hyper['n_steps']} steps fit "
                f"--steps {steps})"
            )
        rollout = plan.hyper["n_steps"] * n_envs
        planned, why = math.ceil(steps / rollout) * rollout, f"PPO collects whole rollouts of {rollout} steps"
    else:
        planned, why = math.ceil(steps / n_envs) * n_envs, f"the {n_envs} envs step together"
        plan.notes += _update_to_data_note(plan.hyper, n_envs)
    if planned != steps:
        plan.notes.append(f"runs {planned:,} steps, not {steps:,}: {why}")
    return plan


def _update_to_data_note(hyper: dict, n_envs: int) -> list[str]:
    """SAC's gradient steps per env step where several envs step together (SB3's ``gradient_steps`` follow
    each step of them all), or nothing."""
    gradient_steps, train_freq = hyper.get("gradient_steps", 1), hyper.get("train_freq", 1)
    if n_envs == 1 or not isinstance(train_freq, int) or gradient_steps < 1:
        return []
    per_step = gradient_steps / (train_freq * n_envs)
    keep = f"; --gradient-steps {gradient_steps * n_envs} makes it {gradient_steps / train_freq:g}"
    what = f"SAC: {per_step:g} gradient step{'s' if per_step != 1 else ''} per env step over the {n_envs} envs"
    return [what + (keep if per_step < 1 else "")]


SB3_ADAM_KWARGS = {"sac": {}, "ppo": {"eps": 1e-5}}
"""SB3's Adam settings where ``policy_kwargs`` give no ``optimizer_kwargs`` (its ``ActorCriticPolicy`` then sets
``eps`` 1e-5): kept when :func:`use_adam_kernel` gives them."""


def use_adam_kernel(plan: Plan, algo: str, fused: bool = False) -> None:
    """Which of torch's Adam implementations the networks of ``plan`` train with (``optimizer_kwargs`` in its
    ``policy_kwargs``, over SB3's own settings :data:`SB3_ADAM_KWARGS` or a config's ``optimizer_kwargs``; none
    where a config names its own ``optimizer_class``).

    By default the multi-tensor one (``foreach=True``): on the CPU torch would otherwise loop over the
    parameters in Python, and the multi-tensor step makes the same update bit for bit
    (``tests/test_golden_training.py``) in 7–8 % less time per SAC gradient step on the 2-core reference
    machine.  ``fused``: torch's fused kernel, 13 % less; the same update, but rounded differently, so a run
    with it does not reproduce a run without it bit for bit (noted in the run's summary)."""
    policy_kwargs = dict(plan.hyper.get("policy_kwargs", {}))
    if "optimizer_class" in policy_kwargs:
        return
    given = policy_kwargs.get("optimizer_kwargs")
    kwargs = dict(SB3_ADAM_KWARGS[algo] if given is None else given)
    if fused:
        kwargs = {k: v for k, v in kwargs.items() if k != "foreach"} | {"fused": True}
        plan.notes.append("torch's fused Adam: the same update, rounded differently from the default optimiser")
    elif not kwargs.get("fused"):
        kwargs.setdefault("foreach", True)
    policy_kwargs["optimizer_kwargs"] = kwargs
    plan.hyper["policy_kwargs"] = policy_kwargs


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
    residual: float | None = None,
    residual_offset: float | None = None,
    residual_base: dict | None = None,
    fused_adam: bool = False,
    backend: str = "auto",
    overlap: bool = False,
) -> Path:
    """Train ``algo`` on ``task`` with the shipped hyperparameters (``algo_kwargs`` overrides some) and the
    config's env kwargs (``env_kwargs`` on top); returns the output directory (its ``summary.json`` holds the
    final evaluation, see :func:`training_summary`).

    ``eval_every`` (environment steps; default: the config's, at most ``steps // 5``) sets the period of
    the evaluations on ``eval_episodes`` episodes (default: the config's); the run also evaluates at its
    end.  ``threads`` sets torch's thread count (``None``: torch's default).  PPO's ``n_steps`` and
    ``batch_size`` are fitted to ``steps`` (:func:`ppo_rollout`).  ``verbose`` prints the plan and any
    adjustment.  ``demos`` ("scripted": ``demo_episodes`` episodes of the scripted controller, seeds 20 000 +
    ``seed`` on; or a Minari dataset id) trains SAC with demonstrations (:mod:`dlrhit_gym.rl.demos`, settings
    from the config's ``[demos]`` table; its ``[demos.train]`` table, if any, sets the steps and evaluations).
    ``residual`` (a scale in (0, 2]) trains corrections to the scripted controller's actions instead (its own
    settings ``residual_base``, name → number), with ``residual_offset`` [m] an integrated x_d offset of at
    most that (:mod:`dlrhit_gym.envs.residual`): the actor's mean starts at zero, so the first policy is the
    scripted controller (``residual.json`` tells evaluation).  ``fused_adam``: :func:`use_adam_kernel`; ``backend``:
    :func:`~dlrhit_gym.rl.backends.resolve_backend`; ``overlap`` (SBX): :mod:`dlrhit_gym.rl.overlap`."""
    task = task_name(task)
    cls, learner = _learner(algo, backend, threads, overlap, bool(demos), residual is not None)
    _require_training_extras(progress_bar)
    say = print if verbose else (lambda *a, **k: None)
    cfg = load_config(task)
    plan = plan_run(task, cfg, algo, steps, n_envs, eval_every, eval_episodes, algo_kwargs, demos, residual is not None)
    _fit_hyper(plan, cls, algo, learner, fused_adam)
    set_threads(threads)
    kwargs = config_env_kwargs(cfg, env_kwargs)
    out = _output_dir(Path(out or Path("runs") / f"{task}-{algo}-s{seed}"), command)
    say(_plan_text(task, algo, cfg, plan, n_envs, seed, threads, out) + f"\nlearner: {learner.pop('text')}")
    residual = _residual_run(out, residual, residual_offset, residual_base, demos, algo)
    env, eval_env = _training_envs(task, n_envs, seed, kwargs, cfg, residual)
    source = (demos, demo_episodes, kwargs)
    model, demo_summary = _model(task, cls, algo, cfg, plan, env, seed, out, source, say, residual is not None)
    wall = _learn(model, env, eval_env, out, plan, n_envs, progress_bar, algo, residual is not None)
    write_learning_curve(out, title=f"{algo.upper()} on {env_id(task)} (seed {seed})", wall_time_s=wall)
    run = dict(task=task, env_id=env_id(task), algo=algo, seed=seed, n_envs=n_envs, threads=threads, residual=residual)
    _write_summary(out, run | {"learner": learner}, model, plan, wall, kwargs, demo_summary)
    return out


def _output_dir(out: Path, command: str | None) -> Path:
    """``out``, made, with ``command.txt`` (``command``, or this process's own command line)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "command.txt").write_text((command or shlex.join(["dlrhit-gym", *sys.argv[1:]])) + "\n")
    return out


def _learner(algo: str, backend: str, threads, overlap: bool, demos: bool, residual: bool):
    """The class that trains (SB3's or SBX's, with ``overlap`` :func:`~dlrhit_gym.rl.overlap.overlapped`) and
    ``{"backend", "overlap", "text"}``: the library, and a line for the log saying which path and why."""
    backend, why = resolve_backend(algo, backend, demos, residual)
    if overlap and backend != "sbx":
        raise ValueError(f"--overlap needs the SBX backend (--backend sbx, the jax extra), got {backend}")
    xla = configure_xla(threads) if backend == "sbx" else None
    cls = algo_class(algo, "dlrhit-gym train", backend)
    two = two_cpu_devices() if backend == "sbx" else False  # before any JAX operation: --overlap acts on the 2nd
    if overlap:
        from .overlap import overlapped

        cls = overlapped(cls)
    how = "acting and learning in turn"
    if overlap:
        how = "acting (CPU device 1) and learning (device 0) overlapped" if two else "one CPU device: no overlap"
    text = f"{why}; {how}" + (f"; {xla}" if xla else "")
    return cls, {"backend": backend, "overlap": bool(overlap), "text": text}


def _fit_hyper(plan: Plan, cls, algo: str, learner: dict, fused_adam: bool) -> None:
    """SB3's Adam kernel (:func:`use_adam_kernel`), or the hyperparameters as SBX's ``cls`` takes them."""
    if learner["backend"] == "sb3":
        use_adam_kernel(plan, algo, fused_adam)
        return
    if fused_adam:
        raise ValueError("--fused-adam is torch's (the SB3 backend); SBX's optimiser is optax's Adam")
    plan.hyper, notes = sbx_hyper(cls, plan.hyper)
    plan.notes += notes


def _require_training_extras(progress_bar: bool) -> None:
    """TensorBoard, and with ``progress_bar`` rich and tqdm (the rl extra), or :class:`MissingDependency`."""
    require("tensorboard", "rl", "dlrhit-gym train (TensorBoard logs)")
    for module in ("rich", "tqdm") if progress_bar else ():
        require(module, "rl", "the progress bar of dlrhit-gym train")


def _plan_text(task: str, algo: str, cfg: dict, plan: Plan, n_envs: int, seed: int, threads, out: Path) -> str:
    """What the run will do, and what was adjusted, for ``verbose``."""
    her = " + HER" if algo == "sac" and "her" in cfg else ""
    envs = f"{n_envs} env{'s' if n_envs > 1 else ''}"
    torch_threads = f"{threads or 'default'} torch thread{'s' if threads != 1 else ''}"
    episodes = f"{plan.eval_episodes} episode{'s' if plan.eval_episodes != 1 else ''}"
    lines = [
        f"training {algo.upper()}{her} on {env_id(task)} for {plan.steps:,} steps ({envs}, seed {seed}, "
        f"{torch_threads}); evaluation every {plan.eval_every:,} steps and at the end on {episodes} → {out}"
    ]
    return "\n".join(lines + plan.notes)


def _write_summary(out: Path, run: dict, model, plan: Plan, wall: float, env_kwargs: dict, demos: dict | None):
    """``summary.json``: the run, its steps and speed, env kwargs, notes, demonstrations, final evaluation."""
    summary = {
        **{k: run[k] for k in ("task", "env_id", "algo", "seed", "n_envs")},
        **run["learner"],
        "steps": int(model.num_timesteps),
        "requested_steps": plan.steps,
        "wall_time_s": wall,
        "steps_per_s": model.num_timesteps / wall if wall > 0 else float("nan"),
        "threads": run["threads"],
        "env_kwargs": env_kwargs,
        "notes": plan.notes,
        "demonstrations": demos,
        "residual": run["residual"],
        "final_evaluation": last_evaluation(out),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")


def _residual_run(out: Path, scale, max_offset, base_settings, demos, algo: str) -> dict | None:
    """The checked residual settings of a run (None: none), written to ``residual.json`` in ``out``."""
    if scale is None:
        for name, value in (("residual_offset", max_offset), ("residual_base", base_settings)):
            if value is not None:
                raise ValueError(f"{name} needs residual (a scale)")
        return None
    from ..envs.residual import RESIDUAL_FILE, check_offset, check_scale

    if demos or algo != "sac":
        raise ValueError("residual runs train SAC without --demos (the scripted controller is their start)")
    settings = {"scale": check_scale(scale), "max_offset": check_offset(max_offset)}
    if base_settings:
        settings["base_settings"] = dict(base_settings)  # checked by the controller when the envs are made
    (out / RESIDUAL_FILE).write_text(json.dumps({"base": "scripted", **settings}) + "\n")
    return settings


def _zero_mean_action(model, initial_std: float | None = None) -> None:
    """Zero the actor's mean layer: its deterministic action is 0, the residual policy the scripted one; with
    ``initial_std`` (the config's ``[residual]`` ``initial_std``) its exploration starts at that standard
    deviation (before the tanh) in every state, so that the first episodes stay near the scripted controller."""
    import torch

    with torch.no_grad():
        model.actor.mu.weight.zero_()
        model.actor.mu.bias.zero_()
        if initial_std is not None:
            if not (isinstance(initial_std, int | float) and math.isfinite(initial_std) and initial_std > 0):
                raise ValueError(f"[residual] initial_std must be a finite number > 0, got {initial_std!r}")
            model.actor.log_std.weight.zero_()
            model.actor.log_std.bias.fill_(math.log(initial_std))


def _hold_actor(model, steps: int) -> None:
    """Drop the actor's gradient for its first ``steps`` environment steps (the config's ``[residual]``
    ``critic_warmup_steps``): the critic learns the base controller's values before the actor follows them, so
    the first updates of a critic fresh from initialisation do not move the policy off the base's level."""
    from .demos import non_negative

    non_negative("[residual] critic_warmup_steps", steps)
    if steps == 0:
        return
    optimizer = model.actor.optimizer
    step = optimizer.step

    def step_after_warmup(*args, **kwargs):
        if model.num_timesteps < steps:
            optimizer.zero_grad()
        return step(*args, **kwargs)

    optimizer.step = step_after_warmup


def _training_envs(task: str, n_envs: int, seed: int, env_kwargs: dict, cfg: dict, residual: dict | None = None):
    """The training and evaluation envs (seeds ``seed`` and ``seed + 10 000`` on), observations standardised
    where the config says so (running statistics, the tallies scaled by their bounds)."""
    env = make_vec_env(task, n_envs, seed, env_kwargs, residual)
    eval_env = make_vec_env(task, 1, seed + 10_000, env_kwargs, residual)
    if cfg.get("train", {}).get("normalize_observations", False):
        from stable_baselines3.common.vec_env import VecNormalize

        from .normalization import scale_tallies_by_bounds

        env = VecNormalize(env, norm_obs=True, norm_reward=False)
        eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, training=False)  # synced by EvalCallback
        layout, tallies = (env.get_attr(a, [0])[0] for a in ("observation_layout", "tally_components"))
        scale_tallies_by_bounds(env, layout, tallies, env.observation_space)  # the tallies: by their bounds
    return env, eval_env


def _model(task: str, cls, algo: str, cfg: dict, plan: Plan, env, seed: int, out: Path, source: tuple, say, residual):
    """The SB3 model of the run (HER's buffer where the config has ``[her]``), and with demonstrations
    (``source``: the ``--demos`` value, the episodes, the env kwargs) its demonstration buffer, cloned warm
    start and cloning term; with ``residual`` its actor's mean action zero; returns the model and the summary
    of the demonstrations (None without)."""
    from stable_baselines3 import HerReplayBuffer

    hyper = dict(plan.hyper)
    if algo != "ppo" and "her" in cfg:
        hyper["replay_buffer_class"] = HerReplayBuffer
        hyper["replay_buffer_kwargs"] = dict(cfg["her"])
    demos, demo_episodes, env_kwargs = source
    demo = _demonstrations(task, plan.demos, demos, demo_episodes, seed, env_kwargs, env) if demos else None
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
    if residual:
        settings = cfg.get("residual", {})
        _zero_mean_action(model, settings.get("initial_std"))
        _hold_actor(model, int(settings.get("critic_warmup_steps", 0)))
    if demo is None:
        return model, None
    return model, _learn_from_demonstrations(
        model, demo, demos, int(hyper.get("batch_size", 256)), plan.steps, env, say
    )


def _learn_from_demonstrations(model, demo: dict, source: str, batch: int, steps: int, env, say) -> dict:
    """Warm-start ``model``'s actor on the demonstrations and add the cloning term to its loss; the summary."""
    from .demos import add_behaviour_cloning, unlink_demonstrations, warm_start

    unlink_demonstrations(model)
    before, after = warm_start(model, int(demo["warm_start_steps"]), batch)
    warmup = int(demo["critic_warmup_steps"])
    add_behaviour_cloning(model, float(demo["weight"]), float(demo["anneal_fraction"]) * steps, batch, warmup)
    say(
        f"demonstrations: {source}, {len(demo['data'])} transitions (success {demo['data'].successes:.0%}); "
        f"warm start: action MSE {before:.3f} → {after:.3f}"
    )
    return {
        "source": source,
        "transitions": len(demo["data"]),
        "success_of_demonstrations": demo["data"].successes,
        "warm_start_action_mse": [before, after],
        **{k: demo[k] for k in ("fraction", "warm_start_steps", "weight", "critic_warmup_steps", "action_noise")},
        "freeze_normalizer": demo["freeze_normalizer"] and hasattr(env, "obs_rms"),
        "anneal_fraction": "inf" if math.isinf(demo["anneal_fraction"]) else demo["anneal_fraction"],
        "scripted_settings": demo.get("scripted"),
    }


def _learn(model, env, eval_env, out: Path, plan: Plan, n_envs: int, progress_bar: bool, algo: str, at_start: bool):
    """``model.learn`` with the evaluation and checkpoint callbacks (``at_start``, a residual run: an evaluation
    before the first step too, and the observation statistics frozen once learning starts); saves the model and
    its statistics, closes the envs; returns the wall time [s]."""
    from .callbacks import training_callbacks

    per_env = max(1, plan.eval_every // n_envs)
    save_freq = max(per_env, plan.steps // (MIN_EVALUATIONS * n_envs))
    freeze = int(plan.hyper.get("learning_starts", 100)) if at_start else None  # residual runs: after the start
    callbacks = training_callbacks(eval_env, out, per_env, plan.eval_episodes, save_freq, at_start, freeze)
    t0 = time.perf_counter()
    try:
        model.learn(total_timesteps=plan.steps, callback=callbacks, progress_bar=progress_bar, tb_log_name=algo)
        wall = time.perf_counter() - t0
        model.save(out / "model.zip")
        if hasattr(env, "obs_rms"):
            env.save(str(out / NORMALIZATION_FILE))
    finally:
        env.close()
        eval_env.close()
    return wall


def _demonstrations(task, s, source, episodes, seed, env_kwargs, env) -> dict:
    """The demonstrations of ``source`` with the ``[demos]`` settings ``s``; the observation normaliser (if
    any) starts from their statistics, so that the warm start fits the actor to what it will see, and keeps
    them where ``freeze_normalizer`` is set."""
    from .demos import dataset_demonstrations, scripted_demonstrations

    n = at_least_one("demo_episodes", int(episodes if episodes is not None else s["episodes"]))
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

"""Env steps per second of every task at the default rates (25 Hz policy, 5 kHz control), and the cost of one
env step as a ratio against bare ``mujoco.mj_step`` of the same trajectory (1/25 s = 200 steps).

A first pass records every step of a seeded episode with a fixed action (:meth:`~dlrhit_gym.Hand.recording`);
the timed pass makes the same steps again, each followed by the bare replay of its recorded motor torques
(:class:`~dlrhit_gym.bench.bare.BareReplay`).  The env step includes everything a policy pays for: action
mapping, the compiled 5 kHz loop with its 250 Hz contact-force samples, observation, reward and info.  The
ratio is the median over repeats, the times the best.

    python benchmarks/env_throughput.py [--seconds 2] [--repeats 3] [--task HandReach ...]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import dlrhit_gym.envs  # noqa: F401  (registers the tasks)
from dlrhit_gym.envs import ENV_IDS
from dlrhit_gym.rl.tasks import env_id

from .bare import paired_cost

TASKS = [t for t in ENV_IDS if t != "DLRHit/HandReachDense-v0"]  # same dynamics as HandReach-v0


def task_id(task: str) -> str:
    """The registered id of ``task``: an id as registered (``DLRHit/HandReachDense-v0``), or a task's short
    name or id in any of the forms :func:`dlrhit_gym.rl.tasks.task_name` takes (``FingerPress``)."""
    return task if task in ENV_IDS else env_id(task)


def step_cost(task: str, seconds: float = 2.0, repeats: int = 3) -> dict:
    """``task``, ``steps_per_s`` (env steps per wall second, through gym.make's wrappers), ``step_ms``,
    ``mj_step_ms`` (bare ``mj_step`` over one step's trajectory, MuJoCo's profiler clock paused as in the env)
    and ``ratio`` = step / bare; ``mj_step_clock_ms`` and ``ratio_clock`` against the bare replay with the clock
    as the bindings install it (:func:`~dlrhit_gym.bench.bare.paired_cost`)."""
    # what gym.make returns (TimeLimit, OrderEnforcing, PassiveEnvChecker), its limit past one long episode
    env = gym.make(task, max_episode_steps=10**9)
    hand = env.unwrapped.hand
    action = np.zeros(env.action_space.shape, np.float32)
    env.reset(seed=0)
    env.step(action)  # compile / load the kernels
    n = max(1, int(round(seconds * env.unwrapped.policy_hz)))
    env.reset(seed=0)
    with hand.recording() as records:
        for _ in range(n):
            env.step(action)
    if len(records) != n:
        raise RuntimeError(f"{task}: {len(records)} runs of the hand in {n} steps (one per step expected)")
    c = paired_cost(hand, records, lambda k: env.step(action), lambda: env.reset(seed=0), repeats, n)
    env.close()
    return {
        "task": task,
        "steps_per_s": 1.0 / c.full,
        "step_ms": 1e3 * c.full,
        "mj_step_ms": 1e3 * c.bare,
        "ratio": c.ratio,
        "mj_step_clock_ms": 1e3 * c.bare_clock,
        "ratio_clock": c.ratio_clock,
    }


def env_throughput(tasks=None, seconds: float = 2.0, repeats: int = 3) -> list[dict]:
    """One :func:`step_cost` row per task (default: every task)."""
    return [step_cost(task_id(task), seconds, repeats) for task in tasks or TASKS]


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per repeat")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--task", action="append", help="task name or env id (repeatable); default: every task")
    args = ap.parse_args(argv)
    rows = env_throughput(args.task, args.seconds, args.repeats)
    print(
        f"| {'task':<24} | env steps/s | step [ms] | bare mj_step [ms] | ratio | bare, profiler clock on [ms] |"
        " ratio to it |"
    )
    print(f"|{'-' * 26}|-------------|-----------|-------------------|-------|{'-' * 30}|{'-' * 13}|")
    for r in rows:
        print(
            f"| {r['task']:<24} | {r['steps_per_s']:11.0f} | {r['step_ms']:9.2f} | {r['mj_step_ms']:17.2f} | "
            f"{r['ratio']:5.2f} | {r['mj_step_clock_ms']:28.2f} | {r['ratio_clock']:11.2f} |"
        )
    return rows

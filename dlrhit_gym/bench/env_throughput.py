"""Env steps per second of every task at the default rates (25 Hz policy, 5 kHz control), and the cost of one
env step as a ratio against bare ``mujoco.mj_step`` over the same simulated time (1/25 s = 200 steps).

Both are timed in the same run on the same model: the env steps with a fixed action from a reset state;
bare: a copy of the env's MjData stepped from the state the env reached, the motor torques held.  Best of
several repeats.  The env step includes everything a policy pays for: action mapping, the compiled 5 kHz
loop, the force sampling of the contact tasks, observation, reward and info.

    python benchmarks/env_throughput.py [--seconds 2] [--repeats 3] [--task DLRHit/HandReach-v0 ...]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import dlrhit_gym.envs  # noqa: F401  (registers the tasks)
from dlrhit_gym.envs import ENV_IDS

TASKS = [t for t in ENV_IDS if t != "DLRHit/HandReachDense-v0"]  # same dynamics as HandReach-v0


def env_throughput(tasks=None, seconds: float = 2.0, repeats: int = 3) -> list[dict]:
    """One row per task: ``task``, ``steps_per_s`` (env steps per wall second), ``step_ms``, ``mj_step_ms``
    (bare ``mj_step`` over one step's simulated time) and ``ratio`` = step_ms / mj_step_ms."""
    rows = []
    for task in tasks or TASKS:
        env = gym.make(task, disable_env_checker=True).unwrapped  # no TimeLimit: one long episode per repeat
        action = np.zeros(env.action_space.shape, np.float32)
        env.reset(seed=0)
        env.step(action)  # compile / load the kernels
        n = max(1, int(round(seconds * env.policy_hz)))
        bare_data = mujoco.MjData(env.model)
        full, bare = [], []
        for _ in range(repeats):
            env.reset(seed=0)
            t0 = time.perf_counter()
            for _ in range(n):
                env.step(action)
            full.append((time.perf_counter() - t0) / n)
            mujoco.mj_copyData(bare_data, env.model, env.data)
            m, step = env.model, mujoco.mj_step
            ticks = n * env.ticks_per_step * env.hand.n_sub
            t0 = time.perf_counter()
            for _ in range(ticks):
                step(m, bare_data)
            bare.append((time.perf_counter() - t0) / n)
        f, b = min(full), min(bare)
        rows.append({"task": task, "steps_per_s": 1.0 / f, "step_ms": 1e3 * f, "mj_step_ms": 1e3 * b, "ratio": f / b})
        env.close()
    return rows


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per repeat")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--task", action="append", help="env id (repeatable); default: every task")
    args = ap.parse_args(argv)
    rows = env_throughput(args.task, args.seconds, args.repeats)
    print(f"| {'task':<24} | env steps/s | step [ms] | bare mj_step [ms] | ratio |")
    print(f"|{'-' * 26}|-------------|-----------|-------------------|-------|")
    for r in rows:
        print(
            f"| {r['task']:<24} | {r['steps_per_s']:11.0f} | {r['step_ms']:9.2f} | {r['mj_step_ms']:17.2f} | "
            f"{r['ratio']:5.2f} |"
        )
    return rows

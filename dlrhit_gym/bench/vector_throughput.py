"""Env steps per second of N hands: Gymnasium's ``SyncVectorEnv`` against the native vector env
(:mod:`dlrhit_gym.envs.vector`, the kernels on a thread pool), for N = 1, 2, 4, in the same run.

The two are timed in alternation (sync, native, sync, ...) over the same seeded random actions, autoresets
included, and each keeps its best repeat: on a shared (virtual) machine the second core is not always
there, and alternating lets both modes meet the same conditions.

    python benchmarks/vector_throughput.py [--tasks DLRHit/FingerReach-v0 ...] [--steps 200] [--envs 1 2 4]
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import dlrhit_gym.envs  # noqa: F401  (registers the tasks)

MODES = {"sync": "sync", "native": "vector_entry_point"}
TASKS = ["DLRHit/FingerReach-v0", "DLRHit/FingerPress-v0", "DLRHit/HandReach-v0"]


def vector_steps_per_second(env_id: str, num_envs: int, steps: int, repeats: int = 5) -> dict[str, float]:
    """Best of ``repeats`` per mode: env steps (all envs together) per second over ``steps`` vector steps."""
    envs = {mode: gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=m) for mode, m in MODES.items()}
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, *envs["sync"].action_space.shape)).astype(np.float32)
    for v in envs.values():
        v.reset(seed=0)
        for a in actions[:5]:  # compile and warm up
            v.step(a)
    best = dict.fromkeys(envs, 0.0)
    for _ in range(repeats):
        for mode, v in envs.items():
            t0 = time.perf_counter()
            for a in actions:
                v.step(a)
            best[mode] = max(best[mode], steps * num_envs / (time.perf_counter() - t0))
    for v in envs.values():
        v.close()
    return best


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(prog="python benchmarks/vector_throughput.py", description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=TASKS)
    ap.add_argument("--envs", nargs="+", type=int, default=[1, 2, 4], help="numbers of envs N")
    ap.add_argument("--steps", type=int, default=200, help="vector steps per repeat")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    rows = []
    print(f"{os.cpu_count()} CPUs")
    print(f"| {'task':<24} | {'N':>2} | {'sync steps/s':>12} | {'native steps/s':>14} | {'speed-up':>8} |")
    print(f"|{'-' * 26}|{'-' * 4}|{'-' * 14}|{'-' * 16}|{'-' * 10}|")
    for env_id in args.tasks:
        for n in args.envs:
            best = vector_steps_per_second(env_id, n, args.steps, args.repeats)
            sync, native = best["sync"], best["native"]
            rows.append({"task": env_id, "num_envs": n, "sync": sync, "native": native, "speedup": native / sync})
            print(f"| {env_id:<24} | {n:>2} | {sync:12.0f} | {native:14.0f} | {native / sync:8.2f} |")
    return rows

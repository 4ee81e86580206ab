"""Env steps per second of N hands: Gymnasium's ``SyncVectorEnv`` against the native vector env
(:mod:`dlrhit_gym.envs.vector`, the kernels on a thread pool), for N = 1, 2, 4, in the same run.

The two are timed in alternation (sync, native, sync, ...) over the same seeded random actions, autoresets
included, and each keeps its best repeat: on a shared (virtual) machine the second core is not always
there, and alternating lets both modes meet the same conditions.  Beside them, the machine's own ceiling
(:func:`thread_ceiling`): two threads of compiled bare physics (no Python, no hand-off) against one.

    python benchmarks/vector_throughput.py [--tasks DLRHit/FingerReach-v0 ...] [--steps 200] [--envs 1 2 4]
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ThreadPoolExecutor

import gymnasium as gym
import numpy as np

import dlrhit_gym.envs  # noqa: F401  (registers the tasks)

from .bare import BareReplay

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


def thread_ceiling(env_id: str, steps: int, repeats: int = 5) -> float:
    """The speed-up of two threads over one on this machine for ``env_id``'s physics alone: ``steps`` env
    steps of random actions recorded, then replayed through compiled ``mj_step`` (:class:`BareReplay`, GIL
    released) twice in a row and twice at once on two threads, alternating; best of ``repeats`` each.
    Parallel work in Python's threads can gain no more than this."""
    env = gym.make(env_id, disable_env_checker=True)
    env.reset(seed=0)
    hand = env.unwrapped.hand
    rng = np.random.default_rng(0)
    with hand.recording() as records:
        for _ in range(steps):
            env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
    replays = [BareReplay(hand.model, hand.index.actuator, hand.n_sub) for _ in range(2)]
    torques = [replays[0].torques(r) for r in records]
    env.close()

    def replay_all(replay: BareReplay) -> None:
        for record, tau in zip(records, torques, strict=True):
            replay.seconds(record, tau)

    serial = parallel = float("inf")
    with ThreadPoolExecutor(1) as pool:
        for _ in range(repeats):
            t0 = time.perf_counter()
            replay_all(replays[0])
            replay_all(replays[1])
            serial = min(serial, time.perf_counter() - t0)
            t0 = time.perf_counter()
            other = pool.submit(replay_all, replays[1])
            replay_all(replays[0])
            other.result()
            parallel = min(parallel, time.perf_counter() - t0)
    return serial / parallel


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(prog="python benchmarks/vector_throughput.py", description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=TASKS)
    ap.add_argument("--envs", nargs="+", type=int, default=[1, 2, 4], help="numbers of envs N")
    ap.add_argument("--steps", type=int, default=200, help="vector steps per repeat")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    rows = []
    print(f"{os.cpu_count()} CPUs")
    head = f"| {'task':<24} | {'N':>2} | {'sync steps/s':>12} | {'native steps/s':>14} | {'speed-up':>8} |"
    print(head + " 2-thread ceiling (bare physics) |")
    print(f"|{'-' * 26}|{'-' * 4}|{'-' * 14}|{'-' * 16}|{'-' * 10}|{'-' * 33}|")
    for env_id in args.tasks:
        ceiling = thread_ceiling(env_id, args.steps // 2, args.repeats)
        for n in args.envs:
            best = vector_steps_per_second(env_id, n, args.steps, args.repeats)
            sync, native = best["sync"], best["native"]
            row = {"task": env_id, "num_envs": n, "sync": sync, "native": native, "speedup": native / sync}
            rows.append({**row, "thread_ceiling": ceiling})
            print(f"| {env_id:<24} | {n:>2} | {sync:12.0f} | {native:14.0f} | {native / sync:8.2f} | {ceiling:31.2f} |")
    return rows

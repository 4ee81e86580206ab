"""Env steps per second of N hands: Gymnasium's ``SyncVectorEnv`` against the native vector env
(:mod:`dlrhit_gym.envs.vector`, the kernels on a thread pool), for N = 1, 2, 4, in the same run.

The two are timed in alternation over the same seeded random actions, autoresets included: short chunks
(``--chunk`` vector steps), sync then native, then native then sync, and so on.  On a shared (virtual)
machine the speed of the cores moves within seconds (the second vCPU is not always there); chunks that short
let both modes meet the same conditions, and the speed-up is the median over the chunk pairs of the ratio of
their times (the steps/s are from the total times).  Keeping each mode's best long repeat instead compares
two different moments of the machine, and read anything from 1.0× to 1.8× for the same code.  Beside
them, the machine's own ceiling (:func:`thread_ceiling`): two threads of compiled bare physics (no Python,
no hand-off) against one.

    python benchmarks/vector_throughput.py [--tasks DLRHit/FingerReach-v0 ...] [--steps 600] [--chunk 20] [--envs 1 2 4]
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


def vector_steps_per_second(env_id: str, num_envs: int, steps: int, chunk: int = 20) -> dict[str, float]:
    """Env steps (all envs together) per second of each mode over ``steps`` vector steps, timed in
    alternating chunks of ``chunk`` vector steps (the order flips every pair), and ``speedup``: the median
    over the chunk pairs of sync time / native time."""
    if chunk < 1 or steps < chunk:
        raise ValueError(f"chunk must be >= 1 and at most steps ({steps}), got {chunk}")
    envs = {mode: gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=m) for mode, m in MODES.items()}
    rng = np.random.default_rng(0)
    n_chunks = steps // chunk
    actions = rng.uniform(-1, 1, (n_chunks, chunk, *envs["sync"].action_space.shape)).astype(np.float32)
    for v in envs.values():
        v.reset(seed=0)
        for a in actions[0, :5]:  # compile and warm up
            v.step(a)
    seconds = {mode: np.zeros(n_chunks) for mode in envs}
    for k in range(n_chunks):
        for mode in MODES if k % 2 == 0 else reversed(MODES):
            v = envs[mode]
            t0 = time.perf_counter()
            for a in actions[k]:
                v.step(a)
            seconds[mode][k] = time.perf_counter() - t0
    for v in envs.values():
        v.close()
    rate = {mode: n_chunks * chunk * num_envs / t.sum() for mode, t in seconds.items()}
    return {**rate, "speedup": float(np.median(seconds["sync"] / seconds["native"]))}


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
    ap.add_argument("--steps", type=int, default=600, help="vector steps per mode")
    ap.add_argument("--chunk", type=int, default=20, help="vector steps per timed chunk (the modes alternate)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats of the thread ceiling (best of)")
    args = ap.parse_args(argv)
    rows = []
    print(f"{os.cpu_count()} CPUs")
    head = f"| {'task':<24} | {'N':>2} | {'sync steps/s':>12} | {'native steps/s':>14} | {'speed-up':>8} |"
    print(head + " 2-thread ceiling (bare physics) |")
    print(f"|{'-' * 26}|{'-' * 4}|{'-' * 14}|{'-' * 16}|{'-' * 10}|{'-' * 33}|")
    for env_id in args.tasks:
        ceiling = thread_ceiling(env_id, 100, args.repeats)
        for n in args.envs:
            r = vector_steps_per_second(env_id, n, args.steps, args.chunk)
            rows.append({"task": env_id, "num_envs": n, **r, "thread_ceiling": ceiling})
            cells = f"{r['sync']:12.0f} | {r['native']:14.0f} | {r['speedup']:8.2f} | {ceiling:31.2f}"
            print(f"| {env_id:<24} | {n:>2} | {cells} |")
    return rows

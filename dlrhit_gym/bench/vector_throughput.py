"""Env steps per second of N hands: Gymnasium's ``SyncVectorEnv`` against the native vector env
(:mod:`dlrhit_gym.envs.vector`, the kernels on a thread pool), for N = 1, 2, 4, in the same run.

The two are timed in alternation over the same seeded random actions, autoresets included: short chunks
(``--chunk`` vector steps), sync then native, then native then sync, and so on.  On a shared (virtual)
machine the speed of the cores moves within seconds (the second vCPU is not always there); chunks that short
let both modes meet the same conditions, and the speed-up is the median over the chunk pairs of the ratio of
their times (the steps/s are from the total times).  Keeping each mode's best long repeat instead compares
two different moments of the machine, and read anything from 1.0× to 1.8× for the same code.  After each
pair, the machine's own ceiling at that moment (:class:`BareThreads`): two threads of compiled bare physics
(no Python, no hand-off) against one; the speed-up's share of it is the median over the chunks.  Beside
them, the share of the machine's CPU time that its host gave to others meanwhile (:class:`CpuSteal`, Linux's
"steal" time): where that is high, neither comes near two cores' speed.

    python benchmarks/vector_throughput.py [--tasks FingerReach ...] [--steps 600] [--chunk 20] [--envs 1 2 4]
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
from .env_throughput import TASKS, task_id

MODES = {"sync": "sync", "native": "vector_entry_point"}


class CpuSteal:
    """The share of all CPUs' time stolen by the host (another guest ran) while the ``with`` block ran, from
    ``/proc/stat``'s ``cpu`` line (``share``; None where there is no such file)."""

    STAT = "/proc/stat"

    def __enter__(self) -> CpuSteal:
        self.share, self._start = None, self._read()
        return self

    def __exit__(self, *exc) -> None:
        end = self._read()
        if self._start is not None and end is not None and sum(end) > sum(self._start):
            self.share = (end[7] - self._start[7]) / (sum(end) - sum(self._start))

    def _read(self) -> list[int] | None:
        try:
            with open(self.STAT) as f:
                fields = f.readline().split()  # cpu user nice system idle iowait irq softirq steal [guest ...]
        except OSError:
            return None
        return [int(x) for x in fields[1:9]] if len(fields) >= 9 and fields[0] == "cpu" else None


def vector_steps_per_second(env_id: str, num_envs: int, steps: int, chunk: int = 20) -> dict[str, float | None]:
    """Env steps (all envs together) per second of each mode over ``steps`` vector steps, timed in
    alternating chunks of ``chunk`` vector steps (the order flips every pair), and ``speedup``: the median
    over the chunk pairs of sync time / native time.  Each pair is followed by one round of
    :class:`BareThreads` (``chunk`` env steps' physics, twice in a row and twice at once on two threads, as
    many as the native env has on two CPUs): ``ceiling`` is the median of its speed-up, and
    ``share_of_ceiling`` the median over the chunks of speed-up / ceiling, both measured at the same moments
    (None for one env)."""
    if chunk < 1 or steps < chunk:
        raise ValueError(f"chunk must be >= 1 and at most steps ({steps}), got {chunk}")
    envs = {mode: gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=m) for mode, m in MODES.items()}
    bare = BareThreads(env_id, chunk) if num_envs > 1 else None  # one env: nothing to run in parallel
    try:
        seconds = _timed_chunks(envs, bare, steps // chunk, chunk)
    finally:
        for v in envs.values():
            v.close()
        if bare is not None:
            bare.close()
    rate = {mode: steps // chunk * chunk * num_envs / seconds[mode].sum() for mode in envs}
    speedup = seconds["sync"] / seconds["native"]
    row = {**rate, "speedup": float(np.median(speedup)), "ceiling": None, "share_of_ceiling": None}
    if bare is not None:
        ceiling = seconds["serial"] / seconds["parallel"]
        row.update(ceiling=float(np.median(ceiling)), share_of_ceiling=float(np.median(speedup / ceiling)))
    return row


def _timed_chunks(envs: dict, bare: BareThreads | None, n_chunks: int, chunk: int) -> dict[str, np.ndarray]:
    """Seconds of each chunk of each mode (sync, native), and of the bare round after it (serial, parallel)."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (n_chunks, chunk, *envs["sync"].action_space.shape)).astype(np.float32)
    for v in envs.values():
        v.reset(seed=0)
        for a in actions[0, :5]:  # compile and warm up
            v.step(a)
    seconds = {mode: np.zeros(n_chunks) for mode in (*envs, "serial", "parallel")}
    for k in range(n_chunks):
        for mode in MODES if k % 2 == 0 else reversed(MODES):
            v = envs[mode]
            t0 = time.perf_counter()
            for a in actions[k]:
                v.step(a)
            seconds[mode][k] = time.perf_counter() - t0
        if bare is not None:
            seconds["serial"][k], seconds["parallel"][k] = bare.round()
    return seconds


class BareThreads:
    """What two threads gain over one on this machine for ``env_id``'s physics alone: ``steps`` env steps of
    random actions recorded, then replayed through compiled ``mj_step`` (:class:`BareReplay`, GIL released)
    by :meth:`round`.  Parallel work in Python's threads can gain no more than this, at the same moment."""

    def __init__(self, env_id: str, steps: int):
        env = gym.make(env_id, disable_env_checker=True)
        env.reset(seed=0)
        hand = env.unwrapped.hand
        rng = np.random.default_rng(0)
        with hand.recording() as records:
            for _ in range(steps):
                env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        self._records = records
        self._replays = [BareReplay(hand.model, hand.index.actuator, hand.n_sub) for _ in range(2)]
        self._torques = [self._replays[0].torques(r) for r in records]
        env.close()
        self._pool = ThreadPoolExecutor(1)
        self.round()  # compile the replay

    def _replay_all(self, replay: BareReplay) -> None:
        for record, tau in zip(self._records, self._torques, strict=True):
            replay.seconds(record, tau)

    def round(self) -> tuple[float, float]:
        """Seconds of the two replays one after the other on this thread, then of both at once on two."""
        t0 = time.perf_counter()
        self._replay_all(self._replays[0])
        self._replay_all(self._replays[1])
        serial = time.perf_counter() - t0
        t0 = time.perf_counter()
        other = self._pool.submit(self._replay_all, self._replays[1])
        self._replay_all(self._replays[0])
        other.result()
        return serial, time.perf_counter() - t0

    def close(self) -> None:
        self._pool.shutdown()


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(prog="python benchmarks/vector_throughput.py", description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=TASKS, help="task names or env ids (default: every task)")
    ap.add_argument("--envs", nargs="+", type=int, default=[1, 2, 4], help="numbers of envs N")
    ap.add_argument("--steps", type=int, default=600, help="vector steps per mode")
    ap.add_argument("--chunk", type=int, default=20, help="vector steps per timed chunk (the modes alternate)")
    args = ap.parse_args(argv)
    rows = []
    print(f"{os.cpu_count()} CPUs")
    head = f"| {'task':<24} | {'N':>2} | {'sync steps/s':>12} | {'native steps/s':>14} | {'speed-up':>8} |"
    print(head + " 2-thread ceiling, bare physics | share of it | CPU stolen |")
    print(f"|{'-' * 26}|{'-' * 4}|{'-' * 14}|{'-' * 16}|{'-' * 10}|{'-' * 32}|{'-' * 13}|{'-' * 12}|")
    for env_id in map(task_id, args.tasks):
        for n in args.envs:
            with CpuSteal() as steal:
                r = vector_steps_per_second(env_id, n, args.steps, args.chunk)
            rows.append({"task": env_id, "num_envs": n, **r, "cpu_steal": steal.share})
            stolen = "n/a" if steal.share is None else f"{100 * steal.share:.0f} %"
            ceiling, share = (
                ("—", "—") if r["ceiling"] is None else (f"{r['ceiling']:.2f}", f"{r['share_of_ceiling']:.2f}")
            )
            cells = f"{r['sync']:12.0f} | {r['native']:14.0f} | {r['speedup']:8.2f} | {ceiling:>30}"
            print(f"| {env_id:<24} | {n:>2} | {cells} | {share:>11} | {stolen:>10} |")
    return rows

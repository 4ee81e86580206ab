"""Cost of one 5 kHz control tick of the full stack, as a ratio against bare ``mujoco.mj_step`` of the same
trajectory; then the same for an env step of every task, and the native vector env against ``SyncVectorEnv``.

Full stack = plant step + encoder quantization + torque noise + EKF for every motor + friction
compensation + q̄(θ) gravity compensation + impedance law with double-diagonalization damping +
torque loop.  Bare = :class:`~dlrhit_gym.bench.bare.BareReplay`: the recorded motor torques of the same
run replayed through MuJoCo alone (same states, contacts and solver work; compiled, no Python per step).
The timed pass alternates chunks of the full run with the bare replay of the same chunk, so that both see
the same machine load; the ratio is the median over repeats, the times the best.

    python benchmarks/throughput.py [--seconds 2] [--repeats 5] [--no-envs] [--no-vector] [--json FILE]

``--json FILE`` writes every table, the versions and the machine beside the printed tables.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path

import mujoco
import numpy as np

from dlrhit_gym import FINGERS, Hand

from .bare import paired_cost
from .env_throughput import main as env_main
from .vector_throughput import CpuSteal
from .vector_throughput import main as vector_main


def tick_cost(fingers, seconds: float = 2.0, repeats: int = 5, chunk: float = 0.2) -> dict:
    """Seconds per control tick of the full stack and of bare mj_step over the same trajectory, and their ratio."""
    hand = Hand(scene="free", fingers=fingers, seed=0)
    hand.run(0.01)  # compile / load the kernel
    n_chunks = max(1, int(round(seconds / chunk)))
    hand.reset(seed=0)
    with hand.recording() as records:
        for _ in range(n_chunks):
            hand.run(chunk)
    n_ticks = sum(len(r.trace.time) for r in records)
    c = paired_cost(hand, records, lambda k: hand.run(chunk), lambda: hand.reset(seed=0), repeats, n_ticks)
    return {
        "fingers": len(fingers),
        "tick_us": c.full * 1e6,
        "mj_step_us": c.bare * 1e6,
        "ratio": c.ratio,
        "ticks_per_s": 1.0 / c.full,
        "mj_step_clock_us": c.bare_clock * 1e6,
        "ratio_clock": c.ratio_clock,
    }


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(prog="dlrhit-gym bench throughput", description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per repeat")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-envs", action="store_true", help="skip the env-step timings")
    ap.add_argument("--no-vector", action="store_true", help="skip the vector-env timings")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="also write the results as JSON")
    args = ap.parse_args(argv)
    with CpuSteal() as steal:  # the host's share of this machine's CPU time during the ticks and env steps
        rows, env_rows = _ticks_and_env_steps(args)
    vector_rows = []
    if not args.no_vector:
        print()
        vector_rows = vector_main([])
    if args.json is not None:
        import numba

        meta = {"mujoco": mujoco.__version__, "numpy": np.__version__, "numba": numba.__version__}
        meta["machine"] = f"{platform.machine()} {os.cpu_count()} CPUs, Python {platform.python_version()}"
        meta["cpu_steal"] = steal.share
        results = {"ticks": rows, "env_steps": env_rows, "vector": vector_rows, **meta}
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2) + "\n")
        print(f"results in {args.json}")
    return rows


def _ticks_and_env_steps(args: argparse.Namespace) -> tuple[list[dict], list[dict]]:
    rows = [tick_cost(f, args.seconds, args.repeats) for f in (("index",), FINGERS)]
    print(
        f"| {'fingers':>7} | {'tick [µs]':>9} | {'bare mj_step [µs]':>17} | {'ratio':>5} | {'ticks/s':>8} |"
        " bare, profiler clock on [µs] | ratio to it |"
    )
    print(f"|{'-' * 9}|{'-' * 11}|{'-' * 19}|{'-' * 7}|{'-' * 10}|{'-' * 30}|{'-' * 13}|")
    for r in rows:
        cells = (f"{r['fingers']:>7}", f"{r['tick_us']:9.2f}", f"{r['mj_step_us']:17.2f}", f"{r['ratio']:5.2f}")
        clock = f"{r['mj_step_clock_us']:28.2f} | {r['ratio_clock']:11.2f}"
        print("| " + " | ".join(cells) + f" | {r['ticks_per_s']:8.0f} | {clock} |")
    env_rows = []
    if not args.no_envs:
        print()
        env_rows = env_main(["--seconds", str(args.seconds), "--repeats", str(args.repeats)])
    return rows, env_rows

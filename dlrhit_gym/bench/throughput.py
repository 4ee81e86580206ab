"""Cost of one 5 kHz control tick of the full stack, as a ratio against bare ``mujoco.mj_step``.

Full stack = plant step + encoder quantization + torque noise + EKF for every motor + friction
compensation + q̄(θ) gravity compensation + impedance law with double-diagonalization damping +
torque loop.  Both are timed in the same run on the same model (bare: a copy of the hand's MjData
stepped from the same state with the motor torques held), best of several repeats.

Then the env steps per second of every task (``benchmarks/env_throughput.py``).

    python benchmarks/throughput.py [--seconds 2] [--repeats 5] [--no-envs] [--json FILE]

``--json FILE`` writes both tables, the versions and the machine beside the printed tables.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import mujoco

from dlrhit_gym import FINGERS, Hand


def tick_cost(fingers, seconds: float = 2.0, repeats: int = 5) -> dict:
    """Seconds per control tick of the full stack and of bare mj_step, and their ratio (best of ``repeats``)."""
    hand = Hand(scene="free", fingers=fingers, seed=0)
    hand.run(0.01)  # compile / load the kernel
    n_ticks = int(seconds * hand.control_hz)
    bare_data = mujoco.MjData(hand.model)
    full, bare = [], []
    for _ in range(repeats):
        hand.reset()
        t0 = time.perf_counter()
        hand.run(seconds)
        full.append((time.perf_counter() - t0) / n_ticks)
        mujoco.mj_copyData(bare_data, hand.model, hand.data)
        step = mujoco.mj_step
        m = hand.model
        t0 = time.perf_counter()
        for _ in range(n_ticks * hand.n_sub):
            step(m, bare_data)
        bare.append((time.perf_counter() - t0) / n_ticks)
    f, b = min(full), min(bare)
    return {"fingers": len(fingers), "tick_us": f * 1e6, "mj_step_us": b * 1e6, "ratio": f / b, "ticks_per_s": 1.0 / f}


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(prog="dlrhit-gym bench throughput", description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per repeat")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-envs", action="store_true", help="skip the env-step timings")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="also write the results as JSON")
    args = ap.parse_args(argv)
    rows = [tick_cost(f, args.seconds, args.repeats) for f in (("index",), FINGERS)]
    print(f"{'fingers':>7} | {'tick [µs]':>9} | {'mj_step [µs]':>12} | {'ratio':>5} | {'ticks/s':>8}")
    for r in rows:
        cells = (f"{r['fingers']:>7}", f"{r['tick_us']:9.2f}", f"{r['mj_step_us']:12.2f}", f"{r['ratio']:5.2f}")
        print(" | ".join(cells) + f" | {r['ticks_per_s']:8.0f}")
    env_rows = []
    if not args.no_envs:
        from .env_throughput import main as env_main

        print()
        env_rows = env_main([])
    if args.json is not None:
        import numba
        import numpy as np

        meta = {"mujoco": mujoco.__version__, "numpy": np.__version__, "numba": numba.__version__}
        meta["machine"] = f"{platform.machine()} {os.cpu_count()} CPUs, Python {platform.python_version()}"
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"ticks": rows, "env_steps": env_rows, **meta}, indent=2) + "\n")
        print(f"results in {args.json}")
    return rows

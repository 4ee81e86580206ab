"""Env steps per second of every task against bare ``mujoco.mj_step`` over the same simulated time.

The code lives in :mod:`dlrhit_gym.bench.env_throughput`.  ``python benchmarks/env_throughput.py --help`` for
the options.
"""

from dlrhit_gym.bench.env_throughput import main

if __name__ == "__main__":
    main()

"""Cost of one 5 kHz tick and of one env step against bare ``mujoco.mj_step`` in the same run.

The code lives in :mod:`dlrhit_gym.bench.throughput`.  ``python benchmarks/throughput.py --help`` for the options.
"""

from dlrhit_gym.bench.throughput import main

if __name__ == "__main__":
    main()

"""Env steps per second of N hands: Gymnasium's SyncVectorEnv against the native vector env.

The code lives in :mod:`dlrhit_gym.bench.vector_throughput`.  ``python benchmarks/vector_throughput.py --help``
for the options.
"""

from dlrhit_gym.bench.vector_throughput import main

if __name__ == "__main__":
    main()

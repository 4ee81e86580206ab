"""The VICES-style action-space study: SAC on FingerPress and FingerSlide in four action spaces.

The code lives in :mod:`dlrhit_gym.bench.action_space`; committed results in
``benchmarks/results/action_space/``.  ``python benchmarks/action_space.py --help`` for the options.
"""

from dlrhit_gym.bench.action_space import main

if __name__ == "__main__":
    raise SystemExit(main())

"""Controller-gain benchmark: step response, push-and-release, wall impact and the stability map.

The code lives in :mod:`dlrhit_gym.bench.gains`; committed results in ``benchmarks/results/gains/``.
``python benchmarks/gains.py --help`` for the options.
"""

from dlrhit_gym.bench.gains import main

if __name__ == "__main__":
    raise SystemExit(main())

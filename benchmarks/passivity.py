"""Energy audit: storage function (24), port power and the energy the controller adds (issue 43, part 1).

The code lives in :mod:`dlrhit_gym.bench.passivity`; committed results in ``benchmarks/results/passivity/``.
``python benchmarks/passivity.py --help`` for the options.
"""

from dlrhit_gym.bench.passivity import main

if __name__ == "__main__":
    raise SystemExit(main())

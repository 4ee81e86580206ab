"""The ``dlrhit-gym`` command line."""

from __future__ import annotations

import argparse
from pathlib import Path


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="dlrhit-gym", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)

    rp = sub.add_parser("reproduce", help="the paper's experiments on the simulated hand (figures, JSON, table)")
    rp.add_argument("--out", type=Path, default=Path("reproduce"), help="output directory (default: ./reproduce)")
    rp.add_argument("--seed", type=int, default=0)

    ip = sub.add_parser("identify", help="excite each motor, identify friction by least squares (30), compare")
    ip.add_argument("--fingers", nargs="+", default=["index"], help="fingers to identify (default: index)")
    ip.add_argument("--duration", type=float, default=4.0, help="excitation time per motor [s]")
    ip.add_argument("--seed", type=int, default=0)
    ip.add_argument("--json", action="store_true", help="print the result as one JSON object on the last line")

    bp = sub.add_parser("bench", help="benchmarks: `bench gains ...` (see `dlrhit-gym bench gains --help`)")
    bp.add_argument("which", choices=("gains", "throughput"), help="which benchmark")
    bp.add_argument("rest", nargs=argparse.REMAINDER, help="options of that benchmark")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "reproduce":
        from .experiments import reproduce

        reproduce(args.out, seed=args.seed)
    elif args.command == "identify":
        from .experiments import identify_cli

        identify_cli(args.fingers, duration=args.duration, seed=args.seed, as_json=args.json)
    elif args.command == "bench":
        if args.which == "gains":
            from .benchmarks.gains import main as bench_main
        else:
            from .benchmarks.throughput import main as bench_main
        result = bench_main(args.rest)
        return result if isinstance(result, int) else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

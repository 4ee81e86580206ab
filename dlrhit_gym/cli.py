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

    tp = sub.add_parser("train", help="train a baseline agent with Stable-Baselines3")
    tp.add_argument("task", help="FingerReach, FingerPress, FingerSlide, HandReach or HandGrasp")
    tp.add_argument("--algo", default="sac", help="sac (default; + HER for HandReach) or ppo")
    tp.add_argument("--steps", type=int, default=None, help="environment steps (default: the task's config)")
    tp.add_argument("--seed", type=int, default=0)
    tp.add_argument("--n-envs", type=int, default=1, help="parallel environments (subprocesses)")
    tp.add_argument("--out", type=Path, default=None, help="output directory (default: runs/TASK-ALGO-sSEED)")

    ep = sub.add_parser("evaluate", help="success rate, return and task metrics of a policy")
    ep.add_argument("task")
    who = ep.add_mutually_exclusive_group(required=True)
    who.add_argument("--policy", type=Path, help="a saved SB3 model (.zip)")
    who.add_argument("--baseline", action="store_true", help="the shipped trained policy of TASK")
    who.add_argument("--scripted", action="store_true", help="the hand-written controller of TASK")
    ep.add_argument("--episodes", type=int, default=50)
    ep.add_argument("--seed", type=int, default=0)
    ep.add_argument("--video", type=Path, default=None, help="record the first episode (.gif, or .mp4 with imageio)")
    ep.add_argument("--json", action="store_true", help="print the result as one JSON object on the last line")

    bp = sub.add_parser("bench", help="benchmarks: `bench gains ...` (see `dlrhit-gym bench gains --help`)")
    bp.add_argument("which", choices=("gains", "throughput"), help="which benchmark")
    bp.add_argument("rest", nargs=argparse.REMAINDER, help="options of that benchmark")
    return ap


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return _run(args)
    except ValueError as e:
        parser.error(str(e))


def _run(args: argparse.Namespace) -> int:
    if args.command == "reproduce":
        from .experiments import reproduce

        reproduce(args.out, seed=args.seed)
    elif args.command == "identify":
        from .experiments import identify_cli

        identify_cli(args.fingers, duration=args.duration, seed=args.seed, as_json=args.json)
    elif args.command == "train":
        from .training import train

        out = train(args.task, args.algo, steps=args.steps, seed=args.seed, n_envs=args.n_envs, out=args.out)
        print(f"model, learning curve and logs in {out}")
    elif args.command == "evaluate":
        from .training import evaluate, print_evaluation

        res = evaluate(
            args.task,
            policy=args.policy,
            baseline=args.baseline,
            scripted=args.scripted,
            episodes=args.episodes,
            seed=args.seed,
            video=args.video,
        )
        print_evaluation(res, as_json=args.json)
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

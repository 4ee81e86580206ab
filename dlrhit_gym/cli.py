"""The ``dlrhit-gym`` command line."""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

import numpy as np

from .rl.backends import ALGOS as TRAIN_ALGOS
from .rl.backends import BACKENDS
from .rl.tasks import TASKS, task_name

TASK_HELP = f"{', '.join(TASKS)}, or its Gymnasium id DLRHit/<task>-v0 (dlrhit_gym:DLRHit/<task>-v0 too)"

DESCRIPTION = """\
The five-finger DLR/HIT Hand II with elastic joints in MuJoCo, under the paper's 5 kHz Cartesian impedance
controller: reproduce the paper's experiments, identify motor friction, train and evaluate agents on the
Gymnasium tasks DLRHit/<Task>-v0 (Stable-Baselines3), and run the controller benchmarks."""

EPILOG = f"""\
examples:
  dlrhit-gym reproduce --out reproduce                  the paper's experiments: figures, summary.json (~20 s)
  dlrhit-gym identify --fingers index thumb             friction identification (30) against the true values
  dlrhit-gym train FingerReach --steps 2000 --out run   a short SAC run (needs: pip install 'dlrhit-gym[rl]')
  dlrhit-gym train DLRHit/FingerPress-v0 --algo ppo --n-envs 2
  dlrhit-gym evaluate FingerReach --policy run/model.zip --episodes 20
  dlrhit-gym evaluate FingerPress --baseline --video press.gif   the shipped policy, first episode filmed
  dlrhit-gym evaluate HandGrasp --scripted --episodes 5 --json
  dlrhit-gym collect FingerPress --episodes 20 --out datasets   scripted demonstrations as a Minari dataset
  dlrhit-gym bench gains --quick --out out/gains        controller-gain sweep (`dlrhit-gym bench gains --help`)

tasks: {", ".join(TASKS)} (or their ids DLRHit/<task>-v0)
options of each command: dlrhit-gym COMMAND --help"""

TRAIN_EPILOG = """\
Writes model.zip, vecnormalize.pkl, best_model.zip, checkpoints/, tb/ (TensorBoard), evaluations.npz,
learning_curve.csv/.png, summary.json and command.txt into --out, and prints the final evaluation.
Hyperparameters: agents/configs/<task>.toml (shipped as dlrhit_gym.agents); with --residual its [residual.*]
tables over them, and residual.json beside the model.

examples:
  dlrhit-gym train FingerReach --steps 2000 --out run
  dlrhit-gym train FingerPress --algo ppo --steps 20000 --n-envs 2 --eval-every 2000
  dlrhit-gym train FingerPress --n-envs 2 --gradient-steps 2   SAC on two envs, one update per env step
  dlrhit-gym train FingerPress --level 2 --residual   residual SAC on the scripted press, at the top level"""


def _task(value: str) -> str:
    """argparse type: a short task name or a Gymnasium id → the short name (unknown names pass through to
    argparse's choices check, which lists the valid ones)."""
    try:
        return task_name(value)
    except ValueError:
        return value


def _positive(value: str) -> int:
    n = int(value)
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def _non_negative(value: str) -> int:
    n = int(value)
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {n}")
    return n


def _add_task(p: argparse.ArgumentParser) -> None:
    p.add_argument("task", type=_task, choices=TASKS, metavar="TASK", help=TASK_HELP)


def _key_value(text: str) -> tuple[str, object]:
    """argparse type of ``--env-kwargs``: ``KEY=VALUE``, the value a Python literal (``True``, ``0.1``,
    ``(1.0, 2.0)``, ``'variable'``) or else the bare word as a string (``impedance_mode=variable``)."""
    key, sep, value = text.partition("=")
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE (e.g. randomize=True), got {text!r}")
    try:
        return key, ast.literal_eval(value)
    except (ValueError, SyntaxError):
        return key, value


def _add_env_kwargs(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--env-kwargs",
        type=_key_value,
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="gym.make keyword arguments on top of the config's [env] table, values as Python literals "
        "(e.g. randomize=True force_tolerance=0.1 impedance_mode=variable); the task's docstring lists them",
    )
    p.add_argument(
        "--level",
        type=_non_negative,
        default=None,
        metavar="L",
        help="the task's level of difficulty, 0 (default) to its max_level (the Levels table of its docstring); "
        "with --baseline the agent shipped for that level",
    )


def _env_kwargs(args: argparse.Namespace) -> dict:
    """``--env-kwargs`` as a dict, each name checked against the task's env (ValueError listing the accepted)."""
    from .rl.tasks import check_env_kwargs

    kwargs = dict(args.env_kwargs)
    if args.level is not None:
        if kwargs.get("level", args.level) != args.level:
            raise ValueError(f"--level {args.level} and --env-kwargs level={kwargs['level']!r} disagree")
        kwargs["level"] = args.level
    check_env_kwargs(args.task, kwargs)
    return kwargs


def _add_threads(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--threads",
        type=_positive,
        default=1,
        metavar="N",
        help="torch threads of this process (default: 1; the networks are small, and more threads slow "
        "training down when the environments need the cores)",
    )


def _raw(prog: str) -> argparse.HelpFormatter:
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=26)


def _add_reproduce(sub) -> argparse.ArgumentParser:
    rp = sub.add_parser(
        "reproduce",
        help="the paper's experiments on the simulated hand (figures, JSON, table)",
        description="Run the paper's experiments (Fig. 3 wall contact, Fig. 4 push-and-release, friction "
        "identification, observer comparison) on the simulated hand; write figures and summary.json.",
    )
    rp.add_argument("--out", type=Path, default=Path("reproduce"), help="output directory (default: ./reproduce)")
    rp.add_argument("--seed", type=int, default=0, help="random seed of the sensors' noise (default: 0)")
    return rp


def _add_identify(sub) -> argparse.ArgumentParser:
    ip = sub.add_parser(
        "identify",
        help="excite each motor, identify friction by least squares (30), compare",
        description="Excite each motor of the chosen fingers, identify inertia B, viscous β and Coulomb α "
        "friction by least squares (30) from encoder differences and torque sensors, and print them "
        "against the true values.",
    )
    ip.add_argument("--fingers", nargs="+", default=["index"], help="fingers to identify (default: index)")
    ip.add_argument("--duration", type=float, default=4.0, help="excitation time per motor [s] (default: 4)")
    ip.add_argument("--seed", type=int, default=0, help="random seed of the sensors' noise (default: 0)")
    ip.add_argument("--json", action="store_true", help="print the result as one JSON object on the last line")
    ip.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="FILE.json",
        help="write the identified B, β, α per motor; Hand(friction_params=FILE) and the envs' "
        "friction_params=FILE use them",
    )
    return ip


def _add_train(sub) -> argparse.ArgumentParser:
    tp = sub.add_parser(
        "train",
        help="train an agent with Stable-Baselines3 or SBX (needs the rl extra; SBX: the jax extra)",
        description="Train SAC (SAC + HER for HandReach), TQC, CrossQ or PPO on a task with the shipped\n"
        "hyperparameters, with periodic and final evaluations, checkpoints, TensorBoard logs and a learning curve.\n"
        "Needs the rl extra: pip install 'dlrhit-gym[rl]'; the faster JAX learners (SBX): 'dlrhit-gym[rl,jax]'.",
        epilog=TRAIN_EPILOG,
        formatter_class=_raw,
    )
    _add_task(tp)
    tp.add_argument(
        "--algo",
        default="sac",
        choices=TRAIN_ALGOS,
        help="sac (default; + HER for HandReach), tqc, crossq (SBX only: the jax extra) or ppo",
    )
    _add_train_learner(tp)
    tp.add_argument(
        "--steps", type=_positive, default=None, help="environment steps, all envs together (default: the config's)"
    )
    tp.add_argument("--seed", type=int, default=0, help="seed of the agent and of the training envs (default: 0)")
    tp.add_argument(
        "--n-envs", type=_positive, default=1, help="parallel environments, stepped on threads (default: 1)"
    )
    tp.add_argument(
        "--gradient-steps",
        type=_positive,
        default=None,
        metavar="N",
        help="SAC: gradient steps after each step of the envs together (default: the config's, 1); with "
        "--n-envs K, K of them keep one update per env step",
    )
    tp.add_argument("--out", type=Path, default=None, help="output directory (default: runs/TASK-ALGO-sSEED)")
    tp.add_argument(
        "--eval-every",
        type=_positive,
        default=None,
        metavar="STEPS",
        help="evaluate every STEPS environment steps (default: the config's period, at most a fifth of "
        "--steps); the run always evaluates at its end too",
    )
    tp.add_argument(
        "--eval-episodes", type=_positive, default=None, metavar="N", help="episodes per evaluation (default: config)"
    )
    _add_train_demos_and_seeds(tp)
    _add_env_kwargs(tp)
    _add_threads(tp)
    tp.add_argument(
        "--fused-adam",
        action="store_true",
        help="torch's fused Adam for the networks: faster updates, rounded differently, so the run does not "
        "reproduce one without it bit for bit (the shipped agents were trained without)",
    )
    tp.add_argument("--no-progress", action="store_true", help="no progress bar (e.g. for log files)")
    return tp


def _add_train_learner(tp: argparse.ArgumentParser) -> None:
    """``train``'s choice of library and of the overlap."""
    tp.add_argument(
        "--backend",
        default="auto",
        choices=BACKENDS,
        help="the library that trains: sb3 (torch), sbx (JAX, pip install 'dlrhit-gym[jax]') or auto (default: "
        "SBX where installed and the recipe allows, SB3 otherwise; the log says which); the shipped agents: sb3",
    )
    tp.add_argument(
        "--overlap",
        action="store_true",
        help="SBX: the env steps with the policy of update t-1 while a thread runs update t (deterministic)",
    )


def _add_train_demos_and_seeds(tp: argparse.ArgumentParser) -> None:
    """``train``'s options for demonstrations and for several seeds."""
    tp.add_argument(
        "--demos",
        default=None,
        metavar="scripted|DATASET_ID",
        help="SAC with demonstrations: episodes of the scripted controller, or a Minari dataset of "
        "`dlrhit-gym collect` (under MINARI_DATASETS_PATH); half of every batch from them, a cloned warm "
        "start and an annealed cloning term (the config's [demos] table)",
    )
    tp.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        default=None,
        metavar="S",
        help="train once per seed into OUT/TASK-ALGO-sSEED (OUT default: runs) and report per-seed success, "
        "mean ± sd and the IQM with a 95 %% bootstrap interval (OUT/TASK-ALGO-seeds.json)",
    )
    tp.add_argument(
        "--residual",
        type=float,
        nargs="?",
        const=0.3,
        default=None,
        metavar="SCALE",
        help="residual RL: SAC learns a correction, SCALE (default 0.3) times its action added to the scripted "
        "controller's; it starts as the scripted controller (dlrhit_gym.envs.residual)",
    )
    tp.add_argument(
        "--residual-offset",
        type=float,
        default=None,
        metavar="METRES",
        help="with --residual: the x_d components move an offset from the scripted x_d, of at most METRES "
        "(e.g. 0.02), instead of adding to the scripted step",
    )
    tp.add_argument(
        "--residual-base",
        type=_key_value,
        nargs="+",
        default=None,
        metavar="NAME=NUMBER",
        help="with --residual: settings of the scripted controller under the corrections (e.g. gain=0.1; "
        "benchmarks/results/levels/table.md has those searched on validation episodes)",
    )
    tp.add_argument("--workers", type=_positive, default=1, help="with --seeds: local processes (default: 1)")
    tp.add_argument(
        "--ray", default=None, metavar="ADDRESS", help="with --seeds: Ray tasks at ADDRESS ('local': started here)"
    )
    tp.add_argument(
        "--demo-episodes",
        type=_positive,
        default=None,
        metavar="N",
        help="scripted episodes (default: the config's [demos] episodes)",
    )


def _add_evaluate(sub) -> argparse.ArgumentParser:
    ep = sub.add_parser(
        "evaluate",
        help="success rate, return and task metrics of a policy",
        description="Run a policy for --episodes episodes (seeds --seed, --seed + 1, …) and print its success "
        "rate, mean return and the task's metrics (force error, peak force, motor work, …). "
        "--policy and --baseline need the rl extra: pip install 'dlrhit-gym[rl]'.",
    )
    _add_task(ep)
    who = ep.add_mutually_exclusive_group(required=True)
    who.add_argument(
        "--policy",
        type=Path,
        metavar="PATH",
        help="a saved SB3 model (.zip) of dlrhit-gym train or rl-zoo3; its vecnormalize.pkl is found beside it",
    )
    who.add_argument("--baseline", action="store_true", help="the shipped trained policy of TASK")
    who.add_argument("--scripted", action="store_true", help="the hand-written controller of TASK")
    ep.add_argument("--episodes", type=_positive, default=50, help="number of episodes (default: 50)")
    ep.add_argument(
        "--seed", type=int, default=0, help="seed of the first episode; episode i uses SEED + i (default: 0)"
    )
    ep.add_argument(
        "--video",
        type=Path,
        default=None,
        metavar="FILE",
        help="record the first episode: FILE.gif, or FILE.mp4 with the video extra (pip install 'dlrhit-gym[video]')",
    )
    ep.add_argument("--json", action="store_true", help="print the result as one JSON object on the last line")
    _add_env_kwargs(ep)
    _add_threads(ep)
    return ep


def _add_collect(sub) -> argparse.ArgumentParser:
    cp = sub.add_parser(
        "collect",
        help="record a policy's episodes as a Minari dataset (needs the data extra)",
        description="Run a policy for --episodes episodes (seeds --seed, --seed + 1, …) and write them as the "
        "Minari dataset dlrhit/<task-in-kebab-case>/<policy>-v0 under --out (the datasets root; "
        "minari.load_dataset(id) finds it with MINARI_DATASETS_PATH=OUT), with the task's numeric infos "
        "(is_success among them) and the env's spec (dataset.recover_environment()). Needs the data extra: "
        "pip install 'dlrhit-gym[data]'; --policy baseline or PATH also the rl extra.",
    )
    _add_task(cp)
    cp.add_argument(
        "--policy",
        default="scripted",
        metavar="scripted|baseline|PATH",
        help="the hand-written controller (default), the shipped trained policy, or a saved SB3 model",
    )
    cp.add_argument("--episodes", type=_positive, default=20, help="number of episodes (default: 20)")
    cp.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode i uses SEED + i")
    cp.add_argument("--out", type=Path, default=Path("datasets"), help="Minari datasets root (default: ./datasets)")
    _add_env_kwargs(cp)
    cp.add_argument("--no-progress", action="store_true", help="no progress bar")
    return cp


def _add_cache(sub) -> argparse.ArgumentParser:
    cap = sub.add_parser(
        "cache",
        help="where the compiled kernels are cached; --clear removes them",
        description="Print the folder where numba caches the compiled 5 kHz kernels (NUMBA_CACHE_DIR if set, "
        "else DLRHIT_GYM_CACHE_DIR, else the platform's user cache dir); nothing is written into the install. "
        "--clear removes the cache: the next run compiles again (about 20 s).",
    )
    cap.add_argument("--clear", action="store_true", help="remove the cached kernels")
    return cap


def _add_bench(sub) -> argparse.ArgumentParser:
    bp = sub.add_parser(
        "bench",
        help="benchmarks: gains (controller-gain sweep), passivity (energy audit) or throughput (timing)",
        description="Run a benchmark; everything after its name goes to it.",
        epilog="benchmarks:\n"
        "  gains       K_x, ξ, B_θ/B, friction compensation, observer, noise and rate sweep: CSV, figures, report\n"
        "              (options: `dlrhit-gym bench gains --help`)\n"
        "  passivity   energy audit: storage function, port power and the energy the controller adds\n"
        "              (options: `dlrhit-gym bench passivity --help`)\n"
        "  throughput  one 5 kHz tick and one env step of every task against bare mj_step\n"
        "              (options: `dlrhit-gym bench throughput --help`)\n\n"
        "examples:\n"
        "  dlrhit-gym bench gains --quick --out out/gains\n"
        "  dlrhit-gym bench gains --replot --out out/gains",
        formatter_class=_raw,
    )
    which = ("gains", "passivity", "throughput")
    bp.add_argument("which", choices=which, metavar="BENCHMARK", help="gains, passivity or throughput")
    rest = bp.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)  # the benchmark's options
    rest.required = False  # (Python 3.11 marks it required, and names it in the error of a bare `bench`)
    return bp


def _parser() -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    ap = argparse.ArgumentParser(prog="dlrhit-gym", description=DESCRIPTION, epilog=EPILOG, formatter_class=_raw)
    sub = ap.add_subparsers(dest="command", required=True, title="commands")
    adders = (_add_reproduce, _add_identify, _add_train, _add_evaluate, _add_collect, _add_cache, _add_bench)
    return ap, {add.__name__.removeprefix("_add_"): add(sub) for add in adders}


def main(argv: list[str] | None = None) -> int:
    parser, commands = _parser()
    args = parser.parse_args(argv)
    sub = commands[args.command]
    try:
        return _run(args)
    except ValueError as e:
        sub.error(str(e))
    except ImportError as e:
        from .rl.extras import MissingDependency

        if not isinstance(e, MissingDependency):
            raise
        sub.exit(2, f"{sub.prog}: error: {e}\n")


def _run(args: argparse.Namespace) -> int:
    runners = {
        "reproduce": _reproduce, "identify": _identify, "train": _train, "collect": _collect, "evaluate": _evaluate,
        "cache": _cache, "bench": _bench,
    }  # fmt: skip
    result = runners[args.command](args)
    return result if isinstance(result, int) else 0


def _reproduce(args: argparse.Namespace) -> None:
    from .paper.experiments import reproduce

    reproduce(args.out, seed=args.seed)


def _identify(args: argparse.Namespace) -> None:
    from .paper.experiments import identify_cli

    identify_cli(args.fingers, duration=args.duration, seed=args.seed, as_json=args.json, out=args.out)


def _train(args: argparse.Namespace) -> None:
    if args.algo == "ppo" and args.gradient_steps is not None:  # before any worker pool or Ray starts
        raise ValueError("--gradient-steps is SAC's (PPO makes n_epochs passes over each rollout)")
    recipe = {
        "steps": args.steps,
        "n_envs": args.n_envs,
        "eval_every": args.eval_every,
        "eval_episodes": args.eval_episodes,
        "threads": args.threads,
        "demos": args.demos,
        "demo_episodes": args.demo_episodes,
        "residual": args.residual,
        "residual_offset": args.residual_offset,
        "residual_base": dict(args.residual_base) if args.residual_base else None,
        "env_kwargs": _env_kwargs(args),
        "fused_adam": args.fused_adam,
        "backend": args.backend,
        "overlap": args.overlap,
        "algo_kwargs": None if args.gradient_steps is None else {"gradient_steps": args.gradient_steps},
    }
    if args.seeds:
        from .rl.seeds import format_seed_statistics, train_seeds

        root = args.out or Path("runs")
        result = train_seeds(args.task, args.seeds, args.algo, root, args.workers, args.ray, **recipe)
        print(format_seed_statistics(result))
    else:
        from .rl.training import format_training_summary, train, training_summary

        kw = {"seed": args.seed, "out": args.out, "progress_bar": not args.no_progress, "verbose": True}
        out = train(args.task, args.algo, **recipe, **kw)
        print(format_training_summary(training_summary(out), out))


def _collect(args: argparse.Namespace) -> None:
    from .rl.datasets import collect

    d = collect(args.task, args.policy, args.episodes, args.seed, args.out, not args.no_progress, _env_kwargs(args))
    success = np.mean([ep.infos["is_success"][-1] for ep in d.iterate_episodes()])
    print(
        f"{d.spec.dataset_id}: {d.total_episodes} episodes, {d.total_steps} steps, success {success:.0%}, "
        f"in {args.out} (minari.load_dataset with MINARI_DATASETS_PATH={args.out})"
    )


def _evaluate(args: argparse.Namespace) -> None:
    from .rl.evaluation import evaluate, print_evaluation

    who = {"policy": args.policy, "baseline": args.baseline, "scripted": args.scripted}
    kwargs = {"episodes": args.episodes, "seed": args.seed, "video": args.video, "threads": args.threads}
    print_evaluation(evaluate(args.task, **who, **kwargs, env_kwargs=_env_kwargs(args)), as_json=args.json)


def _cache(args: argparse.Namespace) -> None:
    from .sim._numba_cache import cache_locations, clear_cache

    for where in cache_locations():
        print(where)
    if args.clear:
        print(f"removed {clear_cache()} cached kernel files")


def _bench(args: argparse.Namespace):
    if args.which == "gains":
        from .bench.gains import main as bench_main
    elif args.which == "passivity":
        from .bench.passivity import main as bench_main
    else:
        from .bench.throughput import main as bench_main
    return bench_main(args.rest)


if __name__ == "__main__":
    raise SystemExit(main())

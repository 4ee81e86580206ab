"""Several training seeds of one recipe (``dlrhit-gym train TASK --seeds 0 1 2 [--workers N] [--ray ADDRESS]``)
and their statistics as rliable reports them (Agarwal et al., 2021): the success of each seed, mean ± sd,
and the interquartile mean (IQM) with a 95 % percentile-bootstrap confidence interval over seeds.

The seeds run as local processes (spawned, one torch thread each) or as Ray tasks; each writes the output
directory a single ``dlrhit-gym train`` would (``<root>/<task>-<algo>-s<seed>``), and the statistics go to
``<root>/<task>-<algo>-seeds.json``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .curves import write_seed_curves
from .tasks import TEST_SEEDS


def interquartile_mean(values) -> float:
    """The mean of the middle 50 %: ``floor(n / 4)`` values cut from each end (``scipy.stats.trim_mean(x, 0.25)``,
    rliable's IQM)."""
    x = np.sort(np.asarray(values, float))
    k = int(0.25 * len(x))
    return float(np.mean(x[k : len(x) - k]))


def bootstrap_interval(values, statistic=interquartile_mean, level: float = 0.95, resamples: int = 2000, seed=0):
    """Percentile-bootstrap interval of ``statistic`` over ``values`` (resampled with replacement)."""
    x = np.asarray(values, float)
    rng = np.random.default_rng(seed)
    stats = [statistic(x[rng.integers(0, len(x), len(x))]) for _ in range(resamples)]
    lo, hi = np.quantile(stats, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def seed_statistics(successes: Sequence[float]) -> dict:
    """Per-seed success rates → n, the values, mean, sample sd, IQM and its 95 % bootstrap interval."""
    x = np.asarray(successes, float)
    if x.size == 0:
        raise ValueError("seed_statistics needs at least one seed's success rate")
    return {
        "n": int(x.size),
        "per_seed": x.tolist(),
        "mean": float(x.mean()),
        "sd": float(x.std(ddof=1)) if x.size > 1 else 0.0,
        "iqm": interquartile_mean(x),
        "iqm_ci95": list(bootstrap_interval(x)),
    }


def _train_one(task: str, algo: str, seed: int, out: str, kwargs: dict) -> str:
    from .training import train

    return str(train(task, algo, seed=seed, out=out, progress_bar=False, **kwargs))


def train_seeds(
    task: str,
    seeds: Sequence[int],
    algo: str = "sac",
    root: Path | str = "runs",
    workers: int = 1,
    ray_address: str | None = None,
    **train_kwargs,
) -> dict:
    """Train ``task`` once per seed (``train_kwargs`` as :func:`dlrhit_gym.rl.training.train` takes them), serially,
    on ``workers`` local processes or on Ray at ``ray_address`` ("local": a Ray instance started here); returns
    and writes the per-seed final evaluations and their :func:`seed_statistics`."""
    from .tasks import task_name
    from .training import training_summary

    task = task_name(task)
    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct integers, at least one, got {seeds}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    root = Path(root)
    outs = [str(root / f"{task}-{algo}-s{s}") for s in seeds]
    jobs = [(task, algo, s, o, train_kwargs) for s, o in zip(seeds, outs, strict=True)]
    if ray_address is not None:
        import ray

        started = not ray.is_initialized()
        if started:
            opts = {"include_dashboard": False, "log_to_driver": False}
            ray.init(num_cpus=workers, **opts) if ray_address == "local" else ray.init(address=ray_address, **opts)
        try:
            remote = ray.remote(num_cpus=1)(_train_one)
            done = ray.get([remote.remote(*job) for job in jobs])
        finally:
            if started:
                ray.shutdown()
    elif workers > 1 and len(jobs) > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(min(workers, len(jobs)), mp_context=mp.get_context("spawn")) as ex:
            done = list(ex.map(_train_one, *zip(*jobs, strict=True)))
    else:
        done = [_train_one(*job) for job in jobs]
    finals = [training_summary(o)["final_evaluation"] for o in done]
    result = {
        "task": task,
        "algo": algo,
        "seeds": seeds,
        "runs": done,
        "final_evaluations": finals,
        "success": seed_statistics([f["success_rate"] for f in finals]),
        "mean_return": seed_statistics([f["mean_return"] for f in finals]),
    }
    root.mkdir(parents=True, exist_ok=True)
    (root / f"{task}-{algo}-seeds.json").write_text(json.dumps(result, indent=2) + "\n")
    write_seed_curves({f"{algo.upper()}": done}, root / f"{task}-{algo}-seeds", f"{task}: {len(seeds)} seeds")
    return result


def median_index(values: Sequence[float]) -> int:
    """Index of the median of ``values``: the lower median for an even count, the first of equals on a tie."""
    if not len(values):
        raise ValueError("median_index needs at least one value")
    return int(np.argsort(np.asarray(values, dtype=float), kind="stable")[(len(values) - 1) // 2])


def evaluate_runs(
    task: str, runs: Sequence[Path | str], episodes: int = 100, seed: int = 1000, model: str = "best_model.zip"
) -> dict:
    """Each run's ``model`` over ``episodes`` episodes from env seed ``seed`` (training evaluates on seeds
    10 000 + its seed on, so these are seeds nobody selected on), the :func:`seed_statistics` of the success
    rates, and the median run (the lower median for an even count): the one to ship."""
    from .evaluation import evaluate

    if not runs:
        raise ValueError("evaluate_runs needs at least one run")
    results = [
        evaluate(task, policy=Path(r) / model, episodes=episodes, seed=seed, env_kwargs=run_env_kwargs(r)) for r in runs
    ]
    success = [r["success_rate"] for r in results]
    median = median_index(success)
    return {
        "task": task,
        "model": model,
        "episodes": episodes,
        "seed": seed,
        "runs": [str(r) for r in runs],
        "success_rate": success,
        "mean_return": [r["mean_return"] for r in results],
        "success": seed_statistics(success),
        "median_run": str(runs[median]),
    }


def run_env_kwargs(run: Path | str) -> dict:
    """The env keyword arguments a ``dlrhit-gym train`` run trained with (its ``summary.json``; {} without)."""
    summary = Path(run) / "summary.json"
    return json.loads(summary.read_text()).get("env_kwargs", {}) if summary.is_file() else {}


def format_seed_statistics(result: dict) -> str:
    """A few lines: the success of each seed, then mean ± sd and IQM [95 % CI]."""
    s = result["success"]
    per = ", ".join(f"seed {k}: {v:.0%}" for k, v in zip(result["seeds"], s["per_seed"], strict=True))
    lo, hi = s["iqm_ci95"]
    return (
        f"{result['task']} {result['algo'].upper()}, {s['n']} seeds — {per}\n"
        f"success {s['mean']:.0%} ± {s['sd']:.0%} (mean ± sd), IQM {s['iqm']:.0%} [95 % CI {lo:.0%}, {hi:.0%}]"
    )


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m dlrhit_gym.rl.seeds --out STEM --group LABEL RUN... [--group ...]``: curves over seeds."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m dlrhit_gym.rl.seeds", description=write_seed_curves.__doc__)
    p.add_argument("--out", required=True, help="stem of the written .csv and .png")
    p.add_argument("--title", default="success over training")
    p.add_argument(
        "--group", nargs="+", action="append", required=True, metavar="LABEL RUN", help="a label, then its runs"
    )
    p.add_argument("--task", help="with --evaluate: the task the runs trained on")
    p.add_argument("--evaluate", type=int, metavar="EPISODES", help="also evaluate every run (STEM.json)")
    p.add_argument("--eval-seed", type=int, default=1000, help="first env seed of the evaluation (default 1000)")
    p.add_argument("--model", default="best_model.zip", help="the model file of each run (default best_model.zip)")
    p.add_argument(
        "--test",
        type=int,
        metavar="EPISODES",
        help="with --evaluate: also report every run on the test range (dlrhit_gym.rl.tasks.TEST_SEEDS), which "
        "chooses nothing: the median run is chosen on --eval-seed's episodes",
    )
    a = p.parse_args(argv)
    if any(len(g) < 2 for g in a.group):
        p.error("--group needs a label and at least one run directory")
    if a.evaluate is not None and not a.task:
        p.error("--evaluate needs --task")
    groups = {g[0]: g[1:] for g in a.group}
    write_seed_curves(groups, a.out, a.title)
    if a.evaluate is not None:
        report = {k: evaluate_runs(a.task, v, a.evaluate, a.eval_seed, a.model) for k, v in groups.items()}
        if a.test is not None:
            for label, runs in groups.items():
                report[label]["test"] = evaluate_runs(a.task, runs, a.test, TEST_SEEDS[0], a.model)
        Path(a.out).with_suffix(".json").write_text(json.dumps(report, indent=2) + "\n")
        for label, r in report.items():
            print(
                f"{label}: {_line(r)}; median run {r['median_run']}"
                + (f"; test: {_line(r['test'])}" if "test" in r else "")
            )


def _line(r: dict) -> str:
    st = r["success"]
    lo, hi = st["iqm_ci95"]
    per = ", ".join(f"{v:.0%}" for v in r["success_rate"])
    return f"{per} — {st['mean']:.0%} ± {st['sd']:.0%}, IQM {st['iqm']:.0%} [95 % CI {lo:.0%}, {hi:.0%}]"


if __name__ == "__main__":
    main()

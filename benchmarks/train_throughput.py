"""Env steps per second of a real ``dlrhit-gym train`` run (learning on, after ``learning_starts``) for every
algorithm and backend side by side, on FingerPress and HandGrasp, against today's SB3 SAC in the same round;
and the two-core limit c / (t_env + t_update) measured at the same moments (issue 41).

A run is the model and envs ``train`` makes (the config's hyperparameters, VecNormalize, one env, one torch
thread, XLA on one thread), learning ``--learn`` steps after the config's ``learning_starts``; its speed is
timed over those steps less the first ``--skip`` (XLA compiles there).  After each round of runs the same
moment gets: t_env (the training env alone, random actions), t_update (one SBX SAC update alone, from the
round's last SBX SAC model; SB3's as well) and c (:class:`~dlrhit_gym.bench.vector_throughput.BareThreads`:
bare ``mj_step`` on two threads against one).  The configurations run in turn, the order reversed every round.
Each run adds its row to ``runs.jsonl`` as it ends (a stopped script reruns only what is missing);
``table.md``, ``summary.json`` and ``throughput.png`` are rewritten after each round.

    python benchmarks/train_throughput.py [--tasks FingerPress HandGrasp] [--rounds 3] [--learn 2000]
        [--out benchmarks/results/train_throughput]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
CONFIGS = {  # name → (algo, backend, overlap)
    "sb3-sac": ("sac", "sb3", False),
    "sbx-sac": ("sac", "sbx", False),
    "sbx-tqc": ("tqc", "sbx", False),
    "sbx-crossq": ("crossq", "sbx", False),
    "sbx-sac-overlap": ("sac", "sbx", True),
    "sbx-tqc-overlap": ("tqc", "sbx", True),
}


def _model(task: str, algo: str, backend: str, overlap: bool, seed: int, out: Path):
    """The model and training env :func:`dlrhit_gym.rl.training.train` makes for this run (no evaluations)."""
    import gymnasium as gym

    from dlrhit_gym.rl import training as t
    from dlrhit_gym.rl.tasks import config_env_kwargs, load_config

    cfg = load_config(task)
    cls, learner = t._learner(algo, backend, 1, overlap, False, False)
    plan = t.plan_run(task, cfg, algo, 10**6, 1, None, None, None, None)
    t._fit_hyper(plan, cls, algo, learner, False)
    t.set_threads(1)
    env, eval_env = t._training_envs(task, 1, seed, config_env_kwargs(cfg, None), cfg)
    eval_env.close()
    policy = "MultiInputPolicy" if isinstance(env.observation_space, gym.spaces.Dict) else "MlpPolicy"
    return cls(policy, env, seed=seed, verbose=0, device="cpu", **plan.hyper), env


def run(task: str, name: str, learn: int, skip: int, seed: int) -> tuple[dict, object]:
    """One training run: env steps/s over the learning steps after ``skip``; returns the row and the model."""
    from stable_baselines3.common.callbacks import BaseCallback

    algo, backend, overlap = CONFIGS[name]
    with tempfile.TemporaryDirectory() as tmp:
        model, env = _model(task, algo, backend, overlap, seed, Path(tmp))
        start = model.learning_starts + skip
        marks: dict[str, float] = {}

        class Clock(BaseCallback):
            def _on_step(self) -> bool:
                if self.num_timesteps == start:
                    marks["t0"] = time.perf_counter()
                return True

        t0 = time.perf_counter()
        model.learn(total_timesteps=start + learn, callback=Clock())
        t1 = time.perf_counter()
        env.close()
    row = {"task": task, "config": name, "steps_per_s": learn / (t1 - marks["t0"]), "wall_s": t1 - t0}
    return row, model


def t_env(task: str, steps: int = 400) -> float:
    """Seconds of one step of the training env (VecNormalize'd, random actions) alone."""
    import numpy as np

    from dlrhit_gym.rl import training as t
    from dlrhit_gym.rl.tasks import config_env_kwargs, load_config

    cfg = load_config(task)
    env, eval_env = t._training_envs(task, 1, 0, config_env_kwargs(cfg, None), cfg)
    eval_env.close()
    env.reset()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, 1, *env.action_space.shape)).astype(np.float32)
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    seconds = (time.perf_counter() - t0) / steps
    env.close()
    return seconds


def t_update(model, updates: int = 300) -> float:
    """Seconds of one update of ``model`` (its buffer as the run left it) alone, serially."""
    train = super(type(model), model).train if hasattr(model, "finish_update") else model.train
    train(gradient_steps=1, batch_size=model.batch_size)  # compiled already; one to warm the caches
    t0 = time.perf_counter()
    for _ in range(updates):
        train(gradient_steps=1, batch_size=model.batch_size)  # SBX: .item() of the losses waits for XLA
    return (time.perf_counter() - t0) / updates


def ceiling(task: str, bare: dict) -> float:
    """c: bare ``mj_step`` of ``task`` on two threads against one, now (median of 3)."""
    from dlrhit_gym.bench.vector_throughput import BareThreads

    if task not in bare:
        bare[task] = BareThreads(f"DLRHit/{task}-v0", 200)
    rounds = [bare[task].round() for _ in range(3)]
    return statistics.median(serial / both for serial, both in rounds)


def _rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def summarize(rows: list[dict], out: Path) -> dict:
    """Per task and configuration: the median over rounds of env steps/s, of its ratio to SB3 SAC in the same
    round, and of its fraction of the two-core limit of that round."""
    summary: dict = {}
    for task in sorted({r["task"] for r in rows}):
        runs = [r for r in rows if r["task"] == task and "config" in r]
        limits = {r["round"]: r for r in rows if r["task"] == task and "limit_steps_per_s" in r}
        base = {r["round"]: r["steps_per_s"] for r in runs if r["config"] == "sb3-sac"}
        per: dict = {}
        for name in CONFIGS:
            mine = [r for r in runs if r["config"] == name and r["round"] in base]
            if not mine:
                continue
            per[name] = {
                "steps_per_s": statistics.median(r["steps_per_s"] for r in mine),
                "ratio_to_sb3_sac": statistics.median(r["steps_per_s"] / base[r["round"]] for r in mine),
                "of_two_core_limit": statistics.median(
                    r["steps_per_s"] / limits[r["round"]]["limit_steps_per_s"] for r in mine if r["round"] in limits
                )
                if any(r["round"] in limits for r in mine)
                else None,
                "rounds": len(mine),
            }
        lim = list(limits.values())
        summary[task] = {
            "configs": per,
            **{
                k: statistics.median(r[k] for r in lim) if lim else None
                for k in ("c", "t_env_ms", "t_update_sbx_sac_ms", "t_update_sb3_sac_ms", "limit_steps_per_s")
            },
            "c_range": [min(r["c"] for r in lim), max(r["c"] for r in lim)] if lim else None,
        }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "table.md").write_text(table(summary))
    plot(summary, out / "throughput.png")
    return summary


def table(summary: dict) -> str:
    lines = [
        "| task | configuration | env steps/s | × SB3 SAC (same round) | of the two-core limit |",
        "|---|---|---|---|---|",
    ]
    for task, s in summary.items():
        for name, v in s["configs"].items():
            frac = "n/a" if v["of_two_core_limit"] is None else f"{v['of_two_core_limit']:.2f}"
            lines.append(f"| {task} | {name} | {v['steps_per_s']:.0f} | {v['ratio_to_sb3_sac']:.2f} | {frac} |")
    lines.append("")
    for task, s in summary.items():
        if s["c"] is not None:
            lines.append(
                f"{task}: c = {s['c']:.2f} (range {s['c_range'][0]:.2f}–{s['c_range'][1]:.2f}), t_env "
                f"{s['t_env_ms']:.2f} ms, t_update SBX SAC {s['t_update_sbx_sac_ms']:.2f} ms (SB3 SAC "
                f"{s['t_update_sb3_sac_ms']:.2f} ms): two-core limit c / (t_env + t_update) = "
                f"{s['limit_steps_per_s']:.0f} env steps/s (medians over rounds)."
            )
    return "\n".join(lines) + "\n"


def plot(summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(summary), figsize=(5.5 * len(summary), 4), squeeze=False)
    for ax, (task, s) in zip(axes[0], summary.items(), strict=True):
        names = list(s["configs"])
        ax.bar(names, [s["configs"][n]["steps_per_s"] for n in names], color="tab:blue")
        if s["limit_steps_per_s"]:
            ax.axhline(s["limit_steps_per_s"], color="tab:red", ls="--", label="two-core limit")
            ax.legend()
        ax.set_title(task)
        ax.set_ylabel("env steps/s (median over rounds)")
        ax.tick_params(axis="x", rotation=35)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", nargs="+", default=["FingerPress", "HandGrasp"])
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--learn", type=int, default=2000, help="env steps timed after learning_starts + --skip")
    ap.add_argument("--skip", type=int, default=100, help="learning steps not timed (XLA compiles there)")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/train_throughput"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    log = args.out / "runs.jsonl"
    bare: dict = {}
    for k in range(args.rounds):
        for task in args.tasks:
            order = args.configs if k % 2 == 0 else args.configs[::-1]
            models = {}
            for name in order:
                if any(r.get("config") == name and r["task"] == task and r["round"] == k for r in _rows(log)):
                    continue
                row, models[name] = run(task, name, args.learn, args.skip, seed=k)
                row["round"] = k
                print(json.dumps(row), flush=True)
                with log.open("a") as f:
                    f.write(json.dumps(row) + "\n")
            if "sbx-sac" in models and "sb3-sac" in models:  # the limit, at this moment
                te, tu, tb = t_env(task), t_update(models["sbx-sac"]), t_update(models["sb3-sac"])
                c = ceiling(task, bare)
                row = {"task": task, "round": k, "c": c, "t_env_ms": 1e3 * te, "t_update_sbx_sac_ms": 1e3 * tu}
                row |= {"t_update_sb3_sac_ms": 1e3 * tb, "limit_steps_per_s": c / (te + tu)}
                print(json.dumps(row), flush=True)
                with log.open("a") as f:
                    f.write(json.dumps(row) + "\n")
        summary = summarize(_rows(log), args.out)
    print(table(summary))
    return summary


if __name__ == "__main__":
    main()

"""Action-space study in the spirit of VICES: impedance (variable_kp, fixed) against joint-position and
motor-torque actions, on the contact tasks, with equal training budgets.

Each (task, action space, seed) trains SAC with the task's shipped hyperparameters for ``--steps``
environment steps, then is evaluated over ``--episodes`` episodes.  Writes into ``--out``: ``runs.csv``
(final success rate, mean |force error|, peak force, motor work per run), ``curves.csv`` (evaluation
success/return against steps), ``learning_curves.png`` (mean ± std over seeds), ``summary.md`` and
``command.txt``.

    python benchmarks/action_space.py --steps 20000 --seeds 0 1 2 --workers 2
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ACTION_SPACES: dict[str, dict] = {
    "impedance/variable_kp": {"control": "impedance", "impedance_mode": "variable_kp"},
    "impedance/fixed": {"control": "impedance", "impedance_mode": "fixed"},
    "joint_position": {"control": "joint_position"},
    "motor_torque": {"control": "motor_torque"},
}
TASKS = ("FingerPress", "FingerSlide")


def one_run(job: tuple[str, str, int, int, int, str]) -> dict:
    """Train and evaluate one (task, action space, seed); returns its final metrics and learning curve."""
    from dlrhit_gym.training import evaluate, train

    task, space, seed, steps, episodes, out = job
    run_dir = Path(out) / "runs" / f"{task}-{space.replace('/', '_')}-s{seed}"
    t0 = time.perf_counter()
    train(
        task,
        "sac",
        steps=steps,
        seed=seed,
        out=run_dir,
        env_kwargs=ACTION_SPACES[space],
        eval_every=max(steps // 8, 100),
        eval_episodes=5,
        progress_bar=False,
        command=f"(part of) {shlex.join([sys.executable, *sys.argv])}",
    )
    res = evaluate(
        task, policy=run_dir / "model.zip", episodes=episodes, seed=1000 + seed, env_kwargs=ACTION_SPACES[space]
    )
    ev = np.load(run_dir / "evaluations.npz")
    m = res["metrics"]
    return {
        "task": task,
        "action_space": space,
        "seed": seed,
        "steps": steps,
        "success_rate": res["success_rate"],
        "mean_return": res["mean_return"],
        "abs_force_error_n": abs(m.get("force_error", float("nan"))),
        "peak_force_n": m.get("peak_force", float("nan")),
        "motor_work_j": m.get("motor_work_j", float("nan")),
        "wall_time_s": time.perf_counter() - t0,
        "curve_steps": ev["timesteps"].tolist(),
        "curve_success": ev["successes"].mean(axis=1).tolist() if ev["successes"].size else [],
        "curve_return": ev["results"].mean(axis=1).tolist(),
    }


def _plot(rows: list[dict], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = sorted({r["task"] for r in rows})
    fig, axes = plt.subplots(1, len(tasks), figsize=(5.5 * len(tasks), 3.8), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        for space in ACTION_SPACES:
            runs = [r for r in rows if r["task"] == task and r["action_space"] == space and r["curve_success"]]
            if not runs:
                continue
            n = min(len(r["curve_success"]) for r in runs)
            steps = np.array(runs[0]["curve_steps"][:n])
            succ = np.array([r["curve_success"][:n] for r in runs])
            ax.plot(steps, succ.mean(axis=0), label=space)
            ax.fill_between(steps, succ.min(axis=0), succ.max(axis=0), alpha=0.2)
        ax.set_title(f"DLRHit/{task}-v0")
        ax.set_xlabel("environment steps")
        ax.set_ylabel("evaluation success rate")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "learning_curves.png", dpi=110)
    plt.close(fig)


def _summary(rows: list[dict]) -> str:
    lines = [
        "| task | action space | seeds | success rate (mean ± sd) | abs force error [N] | peak force [N] "
        "| motor work [J] |",
        "|---|---|---|---|---|---|---|",
    ]
    for task in sorted({r["task"] for r in rows}):
        for space in ACTION_SPACES:
            rs = [r for r in rows if r["task"] == task and r["action_space"] == space]
            if not rs:
                continue
            s = np.array([r["success_rate"] for r in rs])

            def mean(key, rs=rs):
                return np.nanmean([r[key] for r in rs])

            lines.append(
                f"| {task} | {space} | {len(rs)} | {s.mean():.2f} ± {s.std():.2f} | "
                f"{mean('abs_force_error_n'):.2f} | {mean('peak_force_n'):.2f} | {mean('motor_work_j'):.3f} |"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    ap.add_argument("--spaces", nargs="+", default=list(ACTION_SPACES), choices=list(ACTION_SPACES))
    ap.add_argument("--steps", type=int, default=20000, help="training budget per run (equal for all)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--episodes", type=int, default=20, help="final evaluation episodes per run")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/action_space"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "command.txt").write_text(
        shlex.join(["python", "benchmarks/action_space.py", *(argv or sys.argv[1:])]) + "\n"
    )
    jobs = [
        (t, s, seed, args.steps, args.episodes, str(args.out))
        for t in args.tasks
        for s in args.spaces
        for seed in args.seeds
    ]
    from tqdm import tqdm

    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            rows = list(tqdm(pool.map(one_run, jobs), total=len(jobs), desc="runs"))
    else:
        rows = [one_run(j) for j in tqdm(jobs, desc="runs")]
    keys = [
        "task",
        "action_space",
        "seed",
        "steps",
        "success_rate",
        "mean_return",
        "abs_force_error_n",
        "peak_force_n",
        "motor_work_j",
        "wall_time_s",
    ]
    lines = [",".join(keys)] + [",".join(str(r[k]) for k in keys) for r in rows]
    (args.out / "runs.csv").write_text("\n".join(lines) + "\n")
    curves = ["task,action_space,seed,timesteps,success_rate,mean_return"]
    for r in rows:
        for st, su, re in zip(
            r["curve_steps"], r["curve_success"] or [np.nan] * len(r["curve_steps"]), r["curve_return"], strict=True
        ):
            curves.append(f"{r['task']},{r['action_space']},{r['seed']},{st},{su},{re}")
    (args.out / "curves.csv").write_text("\n".join(curves) + "\n")
    _plot(rows, args.out)
    table = _summary(rows)
    (args.out / "summary.md").write_text(table + "\n")
    print(table)
    (args.out / "runs.json").write_text(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

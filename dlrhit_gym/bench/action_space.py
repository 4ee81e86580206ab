"""Action-space study in the spirit of VICES: impedance (variable_kp, fixed) against joint-position and
motor-torque actions, on the contact tasks, with equal training budgets.

Each (task, action space, seed) trains SAC with the task's shipped hyperparameters for ``--steps``
environment steps, then is evaluated over ``--episodes`` episodes (seeds 1000 + seed, …).  Writes into
``--out``: ``runs.csv`` (final success rate, return and the task metrics of :data:`METRICS` per run),
``runs.json`` (the same with every metric), ``curves.csv`` (evaluation success/return against steps),
``learning_curves.png`` (mean over seeds, band from the worst to the best seed), ``summary.md`` and
``command.txt``; the models, TensorBoard logs and checkpoints of each run go under ``--runs``.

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

from ..curves import Evaluations
from ..figures import pyplot, save

ACTION_SPACES: dict[str, dict] = {
    "impedance/variable_kp": {"control": "impedance", "impedance_mode": "variable_kp"},
    "impedance/fixed": {"control": "impedance", "impedance_mode": "fixed"},
    "joint_position": {"control": "joint_position"},
    "motor_torque": {"control": "motor_torque"},
}
TASKS = ("FingerPress", "FingerSlide")
# runs.csv column ← the evaluation's per-episode metric (mean over the final evaluation episodes)
METRICS = {
    "abs_force_error_n": "abs_force_error",  # final |F_n − F*|
    "band_fraction": "band_fraction",  # FingerSlide: share of force samples within ±0.3 N during the stroke
    "wiped_fraction": "wiped_fraction",  # FingerSlide: in-band distance travelled / stroke length
    "goal_distance_m": "goal_distance",  # FingerSlide: final in-plane distance to the goal
    "peak_force_n": "peak_force",  # FingerPress: largest contact force of the episode
    "motor_work_j": "motor_work_j",  # Σ |τ_m| |Δθ| at the policy rate
}


def one_run(job: tuple[str, str, int, int, int, str, bool]) -> dict:
    """Train and evaluate one (task, action space, seed); returns its final metrics and learning curve."""
    from dlrhit_gym.evaluation import evaluate
    from dlrhit_gym.training import train

    task, space, seed, steps, episodes, runs, resume = job
    run_dir = Path(runs) / f"{task}-{space.replace('/', '_')}-s{seed}"
    timing = run_dir / "wall_time_s.txt"

    def final_evaluation():
        return evaluate(
            task, policy=run_dir / "model.zip", episodes=episodes, seed=1000 + seed, env_kwargs=ACTION_SPACES[space]
        )

    if resume and (run_dir / "model.zip").is_file() and timing.is_file():
        res = final_evaluation()  # deterministic: the same policy and episode seeds give the same numbers
    else:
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
        res = final_evaluation()
        timing.write_text(f"{time.perf_counter() - t0:.1f}\n")
    ev = Evaluations.load(run_dir)
    m = res["metrics"]
    return {
        "task": task,
        "action_space": space,
        "seed": seed,
        "steps": steps,
        "success_rate": res["success_rate"],
        "mean_return": res["mean_return"],
        **{column: m.get(key, float("nan")) for column, key in METRICS.items()},
        "wall_time_s": float(timing.read_text()),
        "metrics": m,
        "curve_steps": ev.timesteps.tolist(),
        "curve_success": ev.success_rate.tolist() if ev.successes is not None else [],
        "curve_return": ev.returns.mean(axis=1).tolist(),
    }


def _plot(rows: list[dict], out: Path) -> None:
    plt = pyplot()

    tasks = sorted({r["task"] for r in rows})
    fig, axes = plt.subplots(2, len(tasks), figsize=(5.5 * len(tasks), 6.5), squeeze=False, sharex="col")
    for col, task in enumerate(tasks):
        for space in ACTION_SPACES:
            runs = [r for r in rows if r["task"] == task and r["action_space"] == space and r["curve_success"]]
            if not runs:
                continue
            n = min(len(r["curve_success"]) for r in runs)
            steps = np.array(runs[0]["curve_steps"][:n])
            for ax, key in zip(axes[:, col], ("curve_success", "curve_return"), strict=True):
                y = np.array([r[key][:n] for r in runs])
                (line,) = ax.plot(steps, y.mean(axis=0), label=space)
                ax.fill_between(steps, y.min(axis=0), y.max(axis=0), color=line.get_color(), alpha=0.2)
        seeds = len({r["seed"] for r in rows if r["task"] == task})
        axes[0, col].set_title(f"DLRHit/{task}-v0 ({seeds} seeds: mean, band worst–best)")
        axes[0, col].set_ylabel("evaluation success rate")
        axes[0, col].set_ylim(-0.02, 1.02)
        axes[0, col].legend(fontsize=8)
        axes[1, col].set_ylabel("evaluation return")
        axes[1, col].set_xlabel("environment steps")
    save(fig, out, "learning_curves.png")


def _summary(rows: list[dict]) -> str:
    lines = [
        "| task | action space | seeds | success rate (mean ± sd) | final \\|F_n − F*\\| [N] | force-band fraction "
        "| wiped fraction | goal distance [mm] | peak force [N] | motor work [J] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for task in sorted({r["task"] for r in rows}):
        for space in ACTION_SPACES:
            rs = [r for r in rows if r["task"] == task and r["action_space"] == space]
            if not rs:
                continue
            s = np.array([r["success_rate"] for r in rs])

            def mean(key, fmt, scale=1.0, rs=rs):
                v = np.array([r[key] for r in rs], float) * scale
                return "—" if np.isnan(v).all() else format(np.nanmean(v), fmt)

            lines.append(
                f"| {task} | {space} | {len(rs)} | {s.mean():.2f} ± {s.std():.2f} | {mean('abs_force_error_n', '.3f')} "
                f"| {mean('band_fraction', '.2f')} | {mean('wiped_fraction', '.2f')} "
                f"| {mean('goal_distance_m', '.1f', 1e3)} | {mean('peak_force_n', '.2f')} "
                f"| {mean('motor_work_j', '.3f')} |"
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
    ap.add_argument(
        "--resume", action="store_true", help="re-evaluate runs already trained under --runs instead of training them"
    )
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/action_space"), help="aggregated results")
    ap.add_argument("--runs", type=Path, default=Path("runs/action_space"), help="per-run models, logs and checkpoints")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "command.txt").write_text(
        shlex.join(["python", "benchmarks/action_space.py", *[a for a in (argv or sys.argv[1:]) if a != "--resume"]])
        + "\n"
    )
    jobs = [
        (t, s, seed, args.steps, args.episodes, str(args.runs), args.resume)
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
    keys = ["task", "action_space", "seed", "steps", "success_rate", "mean_return", *METRICS, "wall_time_s"]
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

"""Action-space study in the spirit of VICES: which action space learns the contact tasks, on today's envs.

Each run is one (task, level, action space, recipe, seed): SAC with the task's shipped hyperparameters for
``--steps`` environment steps in

- the Cartesian impedance spaces ``variable_kp`` (x_d and K), ``variable`` (x_d, K and ξ) and ``fixed`` (x_d);
- ``joint_position`` (a PD on motor positions through the same elastic joints);
- ``motor_torque`` (raw motor torques; level 0 only);

as pure RL (recipe ``sac``), and in the impedance spaces also as residual SAC on the scripted controller
(recipe ``residual``, :mod:`dlrhit_gym.envs.residual`, the settings of the agent shipped for that task and
level, :func:`residual_recipe`; the scripted base exists only in these spaces).  Nothing is
chosen: every run's *final* model plays the first ``--episodes`` test episodes
(:data:`~dlrhit_gym.rl.tasks.TEST_SEEDS`), the same for every run; the in-training evaluations (seeds
10 000 + seed) only draw the curves.  Each run writes ``result.json`` in its directory under ``--runs`` as
it ends, and the aggregate in ``--out`` is rewritten after every run; a run found in either (``runs.json``
in ``--out`` holds every result so far, curves included) is not run again, so the study resumes where it
stopped, from a fresh clone too.  The aggregate: ``runs.csv`` (one line per run), ``curves.csv``, ``summary.md``
(success IQM with a 95 % bootstrap interval over seeds, final force error, motor work), ``learning_curves.png``
and ``command.txt``.

    python benchmarks/action_space.py --steps 20000 --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..figures import pyplot, save
from ..rl.curves import Evaluations
from ..rl.seeds import seed_statistics
from ..rl.tasks import TEST_SEEDS

ACTION_SPACES: dict[str, dict] = {
    "variable_kp": {"control": "impedance", "impedance_mode": "variable_kp"},
    "variable": {"control": "impedance", "impedance_mode": "variable"},
    "fixed": {"control": "impedance", "impedance_mode": "fixed"},
    "joint_position": {"control": "joint_position"},
    "motor_torque": {"control": "motor_torque"},
}
LEVEL_0_ONLY = ("motor_torque",)  # raw torques learn nothing at level 0 (as before): not run at the top level
RECIPES = ("sac", "residual")  # pure SAC; residual SAC as shipped for the task and level (:func:`residual_recipe`)
RESIDUAL_SPACES = ("variable_kp", "variable", "fixed")  # the scripted base controller drives impedance only
TASKS = ("FingerPress", "FingerSlide")
LEVELS = (0, 2)
# runs.csv column ← the evaluation's per-episode metric (mean over the test episodes)
METRICS = {
    "abs_force_error_n": "abs_force_error",  # final |F_n − F*|
    "peak_force_n": "peak_force",  # FingerPress: largest contact force of the episode
    "band_fraction": "band_fraction",  # FingerSlide: share of force samples in the band during the stroke
    "wiped_fraction": "wiped_fraction",  # FingerSlide: in-band distance travelled / stroke length
    "motor_work_j": "motor_work_j",  # Σ |τ_m| |Δθ| at the policy rate
}
COLUMNS = ("task", "level", "action_space", "recipe", "seed", "steps", "success_rate", "mean_return", *METRICS)


class Run(NamedTuple):
    """One cell of the design, and one seed of it."""

    task: str
    level: int
    action_space: str
    recipe: str
    seed: int

    @property
    def name(self) -> str:
        return f"{self.task}-L{self.level}-{self.action_space}-{self.recipe}-s{self.seed}"

    @property
    def env_kwargs(self) -> dict:
        return {"level": self.level, **ACTION_SPACES[self.action_space]}


def design(tasks, levels, spaces, recipes, seeds) -> list[Run]:
    """Every run of the study, seed by seed (so that a study cut short has its cells evenly filled)."""
    return [
        Run(task, level, space, recipe, seed)
        for seed in seeds
        for task in tasks
        for level in levels
        for recipe in recipes
        for space in spaces
        if not (level > 0 and space in LEVEL_0_ONLY) and not (recipe == "residual" and space not in RESIDUAL_SPACES)
    ]


def residual_recipe(task: str, level: int) -> dict:
    """The residual settings of the agent shipped for ``task`` at ``level`` (its ``residual.json``: scale and
    the scripted controller's settings).  Level 0 ships clones: there the recipe is the top level's scale on
    the unchanged scripted controller (the level table's search keeps it at level 0), else the default 0.3."""
    from dlrhit_gym.rl.policies import residual_settings
    from dlrhit_gym.rl.tasks import baseline_path

    shipped = residual_settings(baseline_path(task, level)) if level else None
    top = residual_settings(baseline_path(task, max(LEVELS)))
    scale = (shipped or top or {"scale": 0.3})["scale"]
    return {"residual": scale, "residual_base": (shipped or {}).get("base_settings")}


def trained(out: Path, steps: int) -> bool:
    """Whether ``out`` holds a finished training run of ``steps`` environment steps."""
    summary = out / "summary.json"
    return summary.is_file() and (out / "model.zip").is_file() and json.loads(summary.read_text()).get("steps") == steps


def one_run(run: Run, steps: int, episodes: int, runs: Path) -> dict:
    """Train (unless its directory holds a model of ``steps`` steps already) and test one run; writes and
    returns its ``result.json``."""
    from dlrhit_gym.rl.evaluation import evaluate
    from dlrhit_gym.rl.training import train

    out = runs / run.name
    done = out / "result.json"
    if done.is_file():
        return json.loads(done.read_text())
    summary = out / "summary.json"
    t0 = time.perf_counter()
    if not trained(out, steps):
        train(
            run.task,
            "sac",
            steps=steps,
            seed=run.seed,
            out=out,
            env_kwargs=run.env_kwargs,
            eval_every=max(steps // 8, 100),
            eval_episodes=10,
            progress_bar=False,
            **(residual_recipe(run.task, run.level) if run.recipe == "residual" else {}),
            command=f"(part of) {shlex.join(['python', 'benchmarks/action_space.py', *sys.argv[1:]])}",
        )
    test = evaluate(
        run.task, policy=out / "model.zip", episodes=episodes, seed=TEST_SEEDS[0], env_kwargs=run.env_kwargs
    )
    ev = Evaluations.load(out)
    result = {
        **run._asdict(),
        "steps": steps,
        "success_rate": test["success_rate"],
        "mean_return": test["mean_return"],
        **{column: test["metrics"].get(key, float("nan")) for column, key in METRICS.items()},
        "test_episodes": [TEST_SEEDS[0], TEST_SEEDS[0] + episodes - 1],
        "train_wall_s": json.loads(summary.read_text()).get("wall_time_s"),
        "wall_s": time.perf_counter() - t0,
        "curve_steps": ev.timesteps.tolist(),
        "curve_success": ev.success_rate.tolist(),
    }
    done.write_text(json.dumps(result, indent=1) + "\n")
    return result


def cells(rows: list[dict]) -> dict[tuple, list[dict]]:
    """The runs of each (task, level, action space, recipe), in the design's order."""
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        out.setdefault((r["task"], r["level"], r["action_space"], r["recipe"]), []).append(r)
    order = {k: i for i, k in enumerate([*ACTION_SPACES, *RECIPES])}
    return dict(sorted(out.items(), key=lambda kv: (kv[0][0], kv[0][1], order[kv[0][3]], order[kv[0][2]])))


def summary(rows: list[dict], planned: int) -> str:
    """Markdown: success IQM [95 % CI] over seeds and the mean test metrics of every cell."""
    lines = [
        f"{len(rows)} of {planned} runs; each run's final model on test episodes "
        f"{rows[0]['test_episodes'][0]}–{rows[0]['test_episodes'][1]}."
        if rows
        else f"0 of {planned} runs.",
        "",
        "| task | level | action space | recipe | seeds | success IQM [95 % CI] | per seed | final \\|F_n − F*\\| [N] "
        "| peak force [N] | wiped fraction | motor work [J] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (task, level, space, recipe), rs in cells(rows).items():
        st = seed_statistics([r["success_rate"] for r in rs])
        lo, hi = st["iqm_ci95"]

        def mean(key, fmt, rs=rs):
            v = np.array([r[key] for r in rs], float)
            return "—" if np.isnan(v).all() else format(np.nanmean(v), fmt)

        per = "/".join(f"{100 * s:.0f}" for s in st["per_seed"])
        lines.append(
            f"| {task} | {level} | {space} | {recipe} | {st['n']} | {st['iqm']:.0%} [{lo:.0%}, {hi:.0%}] | {per} "
            f"| {mean('abs_force_error_n', '.3f')} | {mean('peak_force_n', '.2f')} | {mean('wiped_fraction', '.2f')} "
            f"| {mean('motor_work_j', '.3f')} |"
        )
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], out: Path) -> None:
    """``learning_curves.png``: evaluation success against steps, a panel per task and level, a line per action
    space and recipe (the mean over seeds, the band from the worst to the best seed)."""
    panels = sorted({(r["task"], r["level"]) for r in rows})
    if not panels:
        return
    plt = pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels) + 2, 3.8), squeeze=False, sharey=True)
    colors = dict(zip(ACTION_SPACES, plt.rcParams["axes.prop_cycle"].by_key()["color"], strict=False))
    for ax, (task, level) in zip(axes[0], panels, strict=True):
        for (t, lv, space, recipe), rs in cells(rows).items():
            if (t, lv) != (task, level):
                continue
            n = min(len(r["curve_success"]) for r in rs)
            steps, y = np.array(rs[0]["curve_steps"][:n]), np.array([r["curve_success"][:n] for r in rs])
            style = "--" if recipe == "residual" else "-"
            ax.plot(steps, y.mean(axis=0), style, color=colors[space], label=f"{space} ({recipe})")
            ax.fill_between(steps, y.min(axis=0), y.max(axis=0), color=colors[space], alpha=0.12)
        ax.set_title(f"{task}, level {level}")
        ax.set_xlabel("environment steps")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("evaluation success (mean, band: seeds)")
    labels = {}  # one legend for every panel: a colour per action space, dashed for the residual recipe
    for ax in axes[0]:
        labels.update(zip(*reversed(ax.get_legend_handles_labels()), strict=True))
    axes[0, -1].legend(labels.values(), labels.keys(), fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
    save(fig, out, "learning_curves.png")


def write(rows: list[dict], planned: int, out: Path) -> str:
    """Every aggregate file of ``rows`` in ``out``; returns the summary."""
    with open(out / "runs.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        w.writerows([[r[c] for c in COLUMNS] for r in rows])
    with open(out / "curves.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["task", "level", "action_space", "recipe", "seed", "timesteps", "success_rate"])
        for r in rows:
            for step, success in zip(r["curve_steps"], r["curve_success"], strict=True):
                w.writerow([*(r[c] for c in COLUMNS[:5]), step, success])
    text = summary(rows, planned)
    (out / "summary.md").write_text(text)
    plot(rows, out)
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    ap.add_argument("--levels", type=int, nargs="+", default=list(LEVELS), choices=LEVELS)
    ap.add_argument("--spaces", nargs="+", default=list(ACTION_SPACES), choices=list(ACTION_SPACES))
    ap.add_argument("--recipes", nargs="+", default=list(RECIPES), choices=list(RECIPES))
    ap.add_argument("--steps", type=int, default=20000, help="training budget per run (equal for all)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--episodes", type=int, default=50, help="test episodes per run (from 50 000 on)")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/action_space"), help="aggregated results")
    ap.add_argument("--runs", type=Path, default=Path("runs/action_space"), help="per-run models, logs, results")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument(
        "--only-trained",
        action="store_true",
        help="train nothing: test and aggregate the runs whose models are under --runs already (e.g. trained by "
        "`dlrhit-gym train` with the same budget), skip the others",
    )
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    given = sys.argv[1:] if argv is None else argv
    skip = ("--only-trained", "--no-progress")  # how this call ran, not what the study is
    command = shlex.join(["python", "benchmarks/action_space.py", *(a for a in given if a not in skip)])
    (args.out / "command.txt").write_text(command + "\n")
    runs = design(args.tasks, args.levels, args.spaces, args.recipes, args.seeds)
    from tqdm import tqdm

    saved = args.out / "runs.json"  # the results so far: a run found there (same budget) is not run again
    done = {Run(*(r[f] for f in Run._fields)): r for r in (json.loads(saved.read_text()) if saved.is_file() else [])}
    rows = []
    for run in tqdm(runs, desc="runs", disable=args.no_progress):
        old = done.get(run)
        same = (
            old is not None
            and old["steps"] == args.steps
            and old["test_episodes"][1] - old["test_episodes"][0] + 1 == args.episodes
        )
        if not same and args.only_trained and not trained(args.runs / run.name, args.steps):
            continue
        rows.append(old if same else one_run(run, args.steps, args.episodes, args.runs))
        saved.write_text(json.dumps(rows) + "\n")
        write(rows, len(runs), args.out)
    print(summary(rows, len(runs)), end="")
    return 0

"""Scripted success per level of the contact tasks, and a strategy the scripted controller lacks at each level.

For FingerPress, FingerSlide, HandGrasp and HandTurn, at every level (``gym.make(id, level=L)``):

- ``scripted``: the unchanged scripted controller (``dlrhit_gym.envs.scripted``), in the task's shipped
  ``[env]`` configuration;
- ``tuned``: the same controller with its own parameters searched over :data:`GRID` (a gentler force ramp,
  a slower and more damped stroke, a stronger grip with a third finger pressing on the object's top, a stiffer
  and firmer drag).  Each grid point plays
  ``--search-episodes`` episodes of the validation range; the best one plays the test episodes.

Both report on the test range (``dlrhit_gym.rl.tasks.TEST_SEEDS``), which chose nothing.  Resumable: each
finished row is appended to ``results.jsonl``; ``table.md`` and ``levels.png`` are rewritten after every row.

    python benchmarks/levels.py [--episodes 100] [--search-episodes 20] [--out benchmarks/results/levels]
"""

from __future__ import annotations

import argparse
import itertools
import json
import shlex
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import dlrhit_gym  # noqa: F401
from dlrhit_gym.envs import env_class
from dlrhit_gym.envs.episodes import run_episode
from dlrhit_gym.envs.scripted import scripted_policy
from dlrhit_gym.fingerprint import fingerprint
from dlrhit_gym.rl.tasks import TEST_SEEDS, VALIDATION_SEEDS, env_id, task_env_kwargs

GRID = {
    "FingerPress": {"touch_depth": (1.0, 0.6, 0.3), "gain": (0.5, 0.2, 0.1)},
    "FingerSlide": {"speed": (0.0008, 0.0005, 0.0004), "damping_ratio": (1.2, 1.5), "stiffness": (300.0, 600.0)},
    "HandGrasp": {"grip": (2.0, 3.5, 4.0, 5.0), "top_press": (0.0, 1.5)},  # 800 N/m, searched before, won nowhere
    "HandTurn": {"stiffness": (400.0, 800.0), "grip": (1.5, 3.0), "lead": (0.005, 0.006)},
}


def successes(task: str, level: int, settings: dict, seeds) -> list[bool]:
    """Each episode's success of the scripted controller of ``task`` at ``level`` with its attributes
    ``settings``."""
    env = gym.make(env_id(task), **task_env_kwargs(task, {"level": level}))
    policy = scripted_policy(env).configure(settings)
    out = [bool(run_episode(env, policy, s).success) for s in seeds]
    env.close()
    return out


def search(task: str, level: int, episodes: int) -> tuple[dict, float]:
    """The grid point of ``GRID[task]`` with the highest validation success (the first of ties)."""
    seeds = VALIDATION_SEEDS[:episodes]
    best, best_rate = {}, -1.0
    for values in itertools.product(*GRID[task].values()):
        settings = dict(zip(GRID[task], values, strict=True))
        rate = float(np.mean(successes(task, level, settings, seeds)))
        if rate > best_rate:
            best, best_rate = settings, rate
    return best, best_rate


def _rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def table(rows: list[dict]) -> str:
    """Markdown: scripted and tuned success per task and level."""
    lines = ["| task | level | scripted | tuned (its settings, validation success of episodes) |", "|---|---|---|---|"]
    for r in rows:
        found = ", ".join(f"{k}={v:g}" for k, v in r["settings"].items())
        tuned = f"{r['tuned']:.0%} ({found}; {r['validation']:.0%} of {r.get('search_episodes', 20)})"
        lines.append(f"| {r['task']} | {r['level']} | {r['scripted']:.0%} | {tuned} |")
    first, last = TEST_SEEDS[0], TEST_SEEDS[rows[0]["episodes"] - 1] if rows else TEST_SEEDS[0]
    return "\n".join(lines) + f"\n\nTest episodes {first}–{last} per cell.\n"


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(dict.fromkeys(r["task"] for r in rows))
    fig, axes = plt.subplots(1, len(tasks), figsize=(4 * len(tasks), 3.2), squeeze=False, sharey=True)
    for ax, task in zip(axes[0], tasks, strict=True):
        mine = [r for r in rows if r["task"] == task]
        levels = [r["level"] for r in mine]
        ax.plot(levels, [100 * r["scripted"] for r in mine], "o-", label="scripted")
        ax.plot(levels, [100 * r["tuned"] for r in mine], "s--", label="scripted, own parameters searched")
        ax.set(title=task, xlabel="level", xticks=levels, ylim=(-5, 105))
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success on the test episodes [%]")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=100, help="test episodes per cell")
    ap.add_argument("--search-episodes", type=int, default=20, help="validation episodes per grid point")
    ap.add_argument("--task", action="append", choices=tuple(GRID), help="repeatable; default: all")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/levels"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    commands = args.out / "command.txt"  # every call that added rows, in order
    command = shlex.join(["python", "benchmarks/levels.py", *sys.argv[1:]])
    old = commands.read_text().splitlines() if commands.exists() else []
    commands.write_text("\n".join([*(c for c in old if c != command), command]) + "\n")
    results = args.out / "results.jsonl"
    rows = _rows(results)
    done = {(r["task"], r["level"]) for r in rows}
    test = TEST_SEEDS[: args.episodes]
    for task in args.task or GRID:
        for level in range(env_class(env_id(task)).max_level + 1):
            if (task, level) in done:
                continue
            settings, validation = search(task, level, args.search_episodes)
            scripted, tuned = successes(task, level, {}, test), successes(task, level, settings, test)
            row = {
                "task": task,
                "level": level,
                "episodes": args.episodes,
                "first_seed": test[0],
                "scripted": float(np.mean(scripted)),
                "tuned": float(np.mean(tuned)),
                "settings": settings,
                "validation": validation,
                "search_episodes": args.search_episodes,
                "scripted_successes": scripted,
                "tuned_successes": tuned,
                "env_kwargs": task_env_kwargs(task, {"level": level}),
                "platform": fingerprint(),
            }
            print(
                f"{task:<12} level {level}: scripted {row['scripted']:.0%}, tuned {row['tuned']:.0%} {settings}",
                flush=True,
            )
            with results.open("a") as f:
                f.write(json.dumps(row) + "\n")
            rows.append(row)
            rows.sort(key=lambda r: (list(GRID).index(r["task"]), r["level"]))  # a task re-run lands in its place
            (args.out / "table.md").write_text(table(rows))
            plot(rows, args.out / "levels.png")


if __name__ == "__main__":
    main()

"""Success of each shipped policy and each scripted controller at the default settings and under
``randomize=True`` (100 episodes each, the same seeds): ``dlrhit-gym evaluate`` per row (a task without a
shipped policy at level 0 gets its scripted rows only).

Resumable: each finished row is appended to ``results.jsonl`` (the JSON that ``dlrhit-gym evaluate ... --json``
prints, with its command), and a rerun skips rows already there.  ``table.md`` is rewritten after every row.

    python benchmarks/robustness.py [--episodes 100] [--seed 1000] [--out benchmarks/results/robustness]
        [--setting default|randomize=True ...]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from dlrhit_gym.rl.evaluation import evaluate
from dlrhit_gym.rl.tasks import TASKS, shipped_levels

SETTINGS = {"default": {}, "randomize=True": {"randomize": True}}
ACTORS = ("scripted", "baseline")


def _rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def _table(rows: list[dict], episodes: int, settings: dict) -> str:
    """Markdown: one row per task, scripted / shipped success per setting."""
    rate = {(r["task"], r["actor"], r["setting"]): r["success_rate"] for r in rows}
    head = " | ".join(f"{s} (scripted / shipped)" for s in settings)
    lines = [f"| task | {head} |", "|---|" + "---|" * len(settings)]
    for task in TASKS:
        cells = []
        for s in settings:
            pair = [rate.get((task, a, s)) for a in ACTORS]
            cells.append(" / ".join("–" if p is None else f"{p:.0%}" for p in pair))
        lines.append(f"| {task} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + f"\n\n{episodes} episodes per cell.\n"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/robustness"))
    ap.add_argument("--setting", action="append", choices=tuple(SETTINGS), help="repeatable; default: both")
    args = ap.parse_args(argv)
    settings = {k: v for k, v in SETTINGS.items() if k in (args.setting or SETTINGS)}
    args.out.mkdir(parents=True, exist_ok=True)
    results = args.out / "results.jsonl"
    rows = _rows(results)
    done = {(r["task"], r["actor"], r["setting"]) for r in rows}
    for task in TASKS:
        for setting, kwargs in settings.items():
            for actor in ACTORS:
                if (task, actor, setting) in done or (actor == "baseline" and 0 not in shipped_levels(task)):
                    continue
                res = evaluate(task, episodes=args.episodes, seed=args.seed, env_kwargs=kwargs, **{actor: True})
                row = {**res, "setting": setting}
                print(f"{task:<12} {actor:<9} {setting:<15} {res['success_rate']:.0%}", flush=True)
                with results.open("a") as f:
                    f.write(json.dumps(row) + "\n")
                rows.append(row)
                (args.out / "table.md").write_text(_table(rows, args.episodes, settings))


if __name__ == "__main__":
    main()

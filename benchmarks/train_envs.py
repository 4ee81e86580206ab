"""Env steps per second of ``dlrhit-gym train`` (SAC) with K envs on the native thread pool and K gradient steps
per step of them all, that is at one update per env step for every K, against one env.

The configurations run in turn, one short training each (``--steps``, the 500 steps before the first update
that ``train_profile.py`` sets included), the order reversed every round, so that each round meets one moment
of this VM's speed: the ratio to one env is taken within a round, and its median over the rounds is reported.
A run's env steps/s are over its whole wall time (set-up and its one-episode evaluations included).  Each run
adds its row to ``runs.jsonl`` as it ends (a stopped script reruns the round it was in); ``summary.json`` and
``ratios.png`` are rewritten after each round.

    python benchmarks/train_envs.py [--task FingerPress] [--steps 2000] [--envs 1 2 4] [--rounds 14]
        [--out benchmarks/results/train_envs]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from train_profile import _train  # noqa: E402  (a script beside this one)


def _rounds(rows: list[dict], envs: list[int]) -> dict[int, dict[int, float]]:
    """round → n_envs → env steps/s, over the rounds in which every one of ``envs`` finished."""
    by: dict[int, dict[int, float]] = {}
    for r in rows:
        by.setdefault(r["round"], {})[r["n_envs"]] = r["steps_per_s"]
    return {k: v for k, v in by.items() if set(v) == set(envs)}


def summarize(rows: list[dict], envs: list[int], task: str, out: Path) -> dict:
    """Median and range over the rounds of each configuration's env steps/s over one env's; plotted."""
    rounds = _rounds(rows, envs)
    envs = sorted(envs)
    ratios = {n: [v[n] / v[1] for v in rounds.values()] for n in envs if n != 1}
    summary = {
        "rounds": len(rounds),
        "ratio_to_one_env": {
            str(n): {"median": statistics.median(r), "min": min(r), "max": max(r)} for n, r in ratios.items()
        },
        "steps_per_s_median": {str(n): statistics.median(v[n] for v in rounds.values()) for n in envs},
        "machine": f"{platform.machine()}, Python {platform.python_version()}",
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for n, r in ratios.items():
        ax.plot(sorted(rounds), r, "o-", label=f"{n} envs, {n} gradient steps (median {statistics.median(r):.2f})")
    ax.axhline(1.0, color="grey", lw=0.8)
    ax.set(xlabel="round", ylabel="env steps/s / one env's", title=f"SAC at one update per env step ({task})")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "ratios.png", dpi=120)
    plt.close(fig)
    return summary


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="FingerPress")
    ap.add_argument("--steps", type=int, default=2000, help="env steps per run")
    ap.add_argument("--envs", type=int, nargs="+", default=[1, 2, 4], help="numbers of envs K (1 is the referee)")
    ap.add_argument("--rounds", type=int, default=14, help="rounds in all (finished ones count)")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/train_envs"))
    a = ap.parse_args(argv)
    if 1 not in a.envs:
        raise SystemExit("--envs must include 1 (the referee)")
    a.out.mkdir(parents=True, exist_ok=True)
    log = a.out / "runs.jsonl"
    rows = [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []
    ours = [(r["task"], r["steps"]) == (a.task, a.steps) and r["n_envs"] in a.envs for r in rows]
    others = [r for r, mine in zip(rows, ours, strict=True) if not mine]  # kept in the log, not counted
    rows = [r for r, mine in zip(rows, ours, strict=True) if mine]
    done = _rounds(rows, a.envs)
    if len(done) < a.rounds:
        with tempfile.TemporaryDirectory() as tmp:
            for n in a.envs:
                _train(a.task, 600, n, n, Path(tmp) / f"warm{n}", "foreach")  # compile and load once
            for k in range(len(done), a.rounds):
                rows = [r for r in rows if r["round"] != k]  # a round cut off midway runs again
                for n in a.envs if k % 2 == 0 else a.envs[::-1]:
                    t0 = time.perf_counter()
                    _train(a.task, a.steps, n, n, Path(tmp) / f"r{k}_{n}", "foreach")
                    row = {"round": k, "task": a.task, "n_envs": n, "gradient_steps": n, "steps": a.steps}
                    rows.append({**row, "steps_per_s": a.steps / (time.perf_counter() - t0)})
                    _write_rows(log, others + rows)
                print(json.dumps(summarize(rows, a.envs, a.task, a.out)["ratio_to_one_env"]), flush=True)
    return summarize(rows, a.envs, a.task, a.out)


def _write_rows(log: Path, rows: list[dict]) -> None:
    """The rows to ``log`` in one move (a run stopped while writing loses nothing)."""
    part = log.with_suffix(".part")
    part.write_text("".join(json.dumps(r) + "\n" for r in rows))
    os.replace(part, log)


if __name__ == "__main__":
    main()

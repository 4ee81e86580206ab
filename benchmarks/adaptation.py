"""Reference controllers at the adaptation level (``level=3``) of FingerPress, on the test episodes.

- ``scripted``: the unchanged scripted controller;
- ``best constant``: the scripted controller with the one grid point of :data:`GRID` (spanning soft to stiff
  presses) that succeeds most often on the validation episodes;
- ``oracle``: per episode the grid point that succeeds most often on the validation episodes whose TRUE wall
  stiffness (``info["task_params"]``) falls in the same bin of :data:`BINS` as this episode's;
- ``adaptive``: :class:`~dlrhit_gym.envs.adaptive.AdaptivePressPolicy`, which feels the stiffness over the
  first contact (k̂), maps it onto k by a log-linear fit on the validation episodes, and takes the oracle's
  settings for that k.

The validation episodes (``dlrhit_gym.rl.tasks.VALIDATION_SEEDS``) chose everything; the test range reports.
Resumable: each grid point's validation outcomes and each finished row are appended to ``results.jsonl``;
``table.md`` and ``adaptation.png`` are rewritten after every row.

    python benchmarks/adaptation.py [--episodes 100] [--search-episodes 60] [--out benchmarks/results/adaptation]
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
from dlrhit_gym.envs.adaptive import AdaptivePressPolicy, settings_for
from dlrhit_gym.envs.episodes import run_episode
from dlrhit_gym.envs.scripted import scripted_policy
from dlrhit_gym.fingerprint import fingerprint
from dlrhit_gym.rl.tasks import TEST_SEEDS, VALIDATION_SEEDS, env_id, task_env_kwargs

TASK, LEVEL = "FingerPress", 3
GRID = {
    "stiffness": (300.0, 1000.0),
    "touch_depth": (0.5, 1.0, 3.0),
    "gain": (0.3, 0.6, 1.0),
    "approach_step": (0.003,),  # 1.5 mm (the default) lost at every other setting tried (results.jsonl)
}
BINS = (0.0, 800.0, 2000.0, 6000.0)  # N/m, low edges of the oracle's stiffness bins
PROBE = {"approach_step": 0.003, "stiffness": 1000.0}  # the adaptive controller's approach, before it feels


def make_env():
    return gym.make(env_id(TASK), **task_env_kwargs(TASK, {"level": LEVEL}))


def play(env, policy, seeds, choose=None) -> tuple[list[bool], list[float]]:
    """Successes and the drawn stiffness of each episode; ``choose(k)`` configures the policy per episode from
    the TRUE k (the oracle: the env is reset first to read it, then the episode is played from the same seed)."""
    wins, ks = [], []
    for s in seeds:
        if choose is not None:
            env.reset(seed=s)
            policy.configure(choose(env.unwrapped.task_params["surface_stiffness"]))
        ep = run_episode(env, policy, s)
        wins.append(bool(ep.success))
        ks.append(float(ep.infos[-1]["task_params"]["surface_stiffness"]))
    return wins, ks


def oracle_table(points: list[dict]) -> tuple:
    """(low, settings) per bin of :data:`BINS`: the grid point with the most validation successes there."""
    table = []
    for lo, hi in zip(BINS, (*BINS[1:], np.inf), strict=True):
        best = max(points, key=lambda p: sum(w for w, k in zip(p["successes"], p["k"], strict=True) if lo <= k < hi))
        table.append((lo, best["settings"]))
    return tuple(table)


def _rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def table_md(rows: list[dict]) -> str:
    lines = ["| controller | success on the test episodes | settings (chosen on validation) |", "|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['controller']} | {r['success']:.0%} | {r['note']} |")
    n = rows[0]["episodes"] if rows else 0
    return (
        "\n".join(lines)
        + f"\n\n{TASK} level {LEVEL}; test episodes {TEST_SEEDS[0]}–{TEST_SEEDS[0] + n - 1}; wall stiffness "
        "log-uniform in [300, 20 000] N/m, unseen.\n"
    )


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 3.4))
    edges = np.geomspace(300.0, 20_000.0, 7)
    for r in rows:
        k, w = np.array(r["k"]), np.array(r["successes"], float)
        rate = [
            w[(k >= a) & (k < b)].mean() if ((k >= a) & (k < b)).any() else np.nan for a, b in itertools.pairwise(edges)
        ]
        ax.semilogx(
            np.sqrt(edges[:-1] * edges[1:]), 100 * np.array(rate), "o-", label=f"{r['controller']} ({r['success']:.0%})"
        )
    ax.set(
        xlabel="wall stiffness k [N/m] (unseen)", ylabel="success [%]", ylim=(-5, 105), title=f"{TASK} level {LEVEL}"
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=100, help="test episodes per row")
    ap.add_argument("--search-episodes", type=int, default=60, help="validation episodes per grid point")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/adaptation"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "command.txt").write_text(shlex.join(["python", "benchmarks/adaptation.py", *sys.argv[1:]]) + "\n")
    results = args.out / "results.jsonl"
    done = _rows(results)
    env = make_env()
    policy = scripted_policy(env)
    val = VALIDATION_SEEDS[: args.search_episodes]

    def record(entry):
        with results.open("a") as f:
            f.write(json.dumps(entry) + "\n")
        done.append(entry)

    points = [r for r in done if r["kind"] == "validation"]
    for values in itertools.product(*GRID.values()):
        settings = dict(zip(GRID, values, strict=True))
        if any(p["settings"] == settings for p in points):
            continue
        wins, ks = play(env, scripted_policy(env).configure(settings), val)
        record({"kind": "validation", "settings": settings, "successes": wins, "k": ks, "seeds": list(val)})
        points.append(done[-1])
        print(f"validation {settings}: {np.mean(wins):.0%}", flush=True)
    best = max(points, key=lambda p: sum(p["successes"]))
    table = oracle_table(points)
    if not any(r["kind"] == "calibration" for r in done):  # k̂ against k on the validation episodes
        adaptive = AdaptivePressPolicy(env, ((0.0, PROBE),), PROBE)
        pairs = []
        for s in val:
            ep = run_episode(env, adaptive, s)
            pairs.append((adaptive.estimate or np.nan, ep.infos[-1]["task_params"]["surface_stiffness"]))
        est, true = np.log(np.array(pairs)).T
        ok = np.isfinite(est)
        slope, intercept = np.polyfit(est[ok], true[ok], 1)
        record({"kind": "calibration", "slope": float(slope), "intercept": float(intercept), "pairs": pairs})
    cal = next(r for r in done if r["kind"] == "calibration")

    def adaptive_table():
        # the oracle's bins moved onto k̂: log k = slope · log k̂ + intercept
        return tuple(
            (float(np.exp((np.log(lo) - cal["intercept"]) / cal["slope"])) if lo > 0 else 0.0, s) for lo, s in table
        )

    def fmt(s):
        return ", ".join(f"{k}={v:g}" for k, v in s.items())

    test = TEST_SEEDS[: args.episodes]
    bins = "; ".join(f"k ≥ {lo:g}: {fmt(s)}" for lo, s in table)
    rowspecs = {
        "scripted": (policy, None, "the shipped defaults"),
        "best constant": (
            scripted_policy(env).configure(best["settings"]),
            None,
            f"{fmt(best['settings'])} ({np.mean(best['successes']):.0%} of {len(val)} validation; "
            f"grid of {len(points)})",
        ),
        "oracle": (scripted_policy(env), lambda k: settings_for(table, k), f"true k, per bin: {bins}"),
        "adaptive": (
            AdaptivePressPolicy(env, adaptive_table(), PROBE),
            None,
            f"k̂ over the first contact, log k = {cal['slope']:.2f} log k̂ + {cal['intercept']:.2f}, the oracle's bins",
        ),
    }
    rows = [r for r in done if r["kind"] == "row"]
    for name, (pol, choose, note) in rowspecs.items():
        if any(r["controller"] == name for r in rows):
            continue
        wins, ks = play(env, pol, test, choose)
        row = {
            "kind": "row",
            "controller": name,
            "task": TASK,
            "level": LEVEL,
            "episodes": len(test),
            "first_seed": test[0],
            "success": float(np.mean(wins)),
            "successes": wins,
            "k": ks,
            "note": note,
            "table": [
                [lo, s] for lo, s in (table if name == "oracle" else adaptive_table() if name == "adaptive" else ())
            ],
            "env_kwargs": task_env_kwargs(TASK, {"level": LEVEL}),
            "platform": fingerprint(),
        }
        record(row)
        rows.append(row)
        print(f"{name}: {row['success']:.0%} ({note})", flush=True)
        (args.out / "table.md").write_text(table_md(rows))
        plot(rows, args.out / "adaptation.png")


if __name__ == "__main__":
    main()

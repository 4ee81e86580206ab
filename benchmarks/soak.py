"""A million-step soak: every task under ``randomize=True`` and ``impedance_mode="variable"``, driven by random,
bang-bang (every action component at ±1) and scripted actions, counting what should never happen.

Per (task, actor) chunk it records the steps and episodes run, non-finite observations and rewards, crashes
(an exception from ``reset`` or ``step``: the env is made anew and the soak goes on), unstable truncations
(``info["sim_unstable"]``) with their reasons, the process's resident memory (RSS) and the wall time.

One env per task lives for the whole process, and the cells are visited round-robin, ``--chunk`` steps
each; the first round of a process is its warm-up, and RSS growth is measured from its end.  Resumable:
every finished chunk is appended to ``chunks.jsonl`` (with the process that ran it), a rerun continues
after the last finished round, and ``summary.json`` and ``rss.png`` are rewritten after each
round.  Run it in pieces that
fit a session (``--rounds N`` stops after N more rounds).

    python benchmarks/soak.py [--steps 1000000] [--chunk 2000] [--rounds N] [--out benchmarks/results/soak]
"""

from __future__ import annotations

import argparse
import json
import os
import time
import traceback
from pathlib import Path

import gymnasium as gym
import numpy as np

import dlrhit_gym  # noqa: F401  (registers the tasks)
from dlrhit_gym.envs import ENV_IDS
from dlrhit_gym.envs.scripted import scripted_policy

ACTORS = ("random", "bang_bang", "scripted")
ENV_KWARGS = {"randomize": True, "impedance_mode": "variable"}


def rss_mb() -> float:
    """Resident memory of this process [MB] (Linux: /proc/self/statm)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


class Cell:
    """One task under one kind of action, with its env kept alive across chunks."""

    def __init__(self, env_id: str, actor: str, seed: int, first_round: int):
        self.env_id, self.actor, self.seed = env_id, actor, seed
        self.rng = np.random.default_rng([seed, first_round])
        self.episode = first_round * 10_000  # a resumed soak runs episodes of its own
        self._make()

    def _make(self) -> None:
        self.env = gym.make(self.env_id, **ENV_KWARGS)
        self.env.action_space.seed(int(self.rng.integers(2**31)))
        self.policy = scripted_policy(self.env) if self.actor == "scripted" else None
        self.obs = None

    def _action(self) -> np.ndarray:
        if self.actor == "scripted":
            return self.policy(self.obs)
        a = self.env.action_space.sample()
        return np.where(self.rng.random(a.shape) < 0.5, -1.0, 1.0).astype(a.dtype) if self.actor == "bang_bang" else a

    def _reset(self) -> None:
        self.obs, _ = self.env.reset(seed=self.seed * 100_000 + self.episode)
        self.episode += 1
        if self.policy is not None:
            self.policy.reset()

    def run(self, steps: int) -> dict:
        """``steps`` env steps (episodes run on across chunks); what was seen."""
        seen = {"steps": 0, "episodes": 0, "nonfinite_obs": 0, "nonfinite_reward": 0, "crashes": [], "unstable": {}}
        t0 = time.perf_counter()
        while seen["steps"] < steps:
            try:
                if self.obs is None:
                    self._reset()
                    seen["nonfinite_obs"] += int(not _finite(self.obs))
                self.obs, reward, terminated, truncated, info = self.env.step(self._action())
            except Exception as e:  # a crash: counted, and a fresh env goes on
                seen["crashes"].append(f"{type(e).__name__}: {e} | {traceback.format_exc(limit=3)[-400:]}")
                self.env.close()
                self._make()
                continue
            seen["steps"] += 1
            seen["nonfinite_obs"] += int(not _finite(self.obs))
            seen["nonfinite_reward"] += int(not np.isfinite(reward))
            if "sim_unstable" in info:
                reason = str(info["sim_unstable"])
                seen["unstable"][reason] = seen["unstable"].get(reason, 0) + 1
            if terminated or truncated:
                seen["episodes"] += 1
                self.obs = None
        seen["wall_s"] = time.perf_counter() - t0
        return seen


def _finite(obs) -> bool:
    values = obs.values() if isinstance(obs, dict) else [obs]
    return all(bool(np.all(np.isfinite(v))) for v in values)


def summarize(rows: list[dict]) -> dict:
    """Totals over all chunks, and RSS growth after each process's warm-up round."""
    unstable: dict[str, int] = {}
    for r in rows:
        for k, v in r["unstable"].items():
            unstable[k] = unstable.get(k, 0) + v
    growth = {}
    for pid in sorted({r["process"] for r in rows}):
        mine = [r for r in rows if r["process"] == pid]
        first = min(r["round"] for r in mine)
        warm = [r["rss_mb"] for r in mine if r["round"] == first]
        later = [r["rss_mb"] for r in mine if r["round"] > first]
        if later:
            growth[str(pid)] = {
                "after_warmup_mb": warm[-1],
                "max_later_mb": max(later),
                "growth_mb": max(later) - warm[-1],
            }
    per_cell = {}
    for r in rows:
        c = per_cell.setdefault(f"{r['env_id']} {r['actor']}", {"steps": 0, "episodes": 0, "unstable": 0})
        c["steps"] += r["steps"]
        c["episodes"] += r["episodes"]
        c["unstable"] += sum(r["unstable"].values())
    return {
        "env_kwargs": ENV_KWARGS,
        "steps": sum(r["steps"] for r in rows),
        "episodes": sum(r["episodes"] for r in rows),
        "nonfinite_obs": sum(r["nonfinite_obs"] for r in rows),
        "nonfinite_reward": sum(r["nonfinite_reward"] for r in rows),
        "crashes": sum(len(r["crashes"]) for r in rows),
        "crash_messages": [m for r in rows for m in r["crashes"]][:20],
        "unstable_truncations": sum(unstable.values()),
        "unstable_reasons": unstable,
        "rss_growth_after_warmup": growth,
        "max_rss_growth_mb": max((g["growth_mb"] for g in growth.values()), default=None),
        "wall_s": sum(r["wall_s"] for r in rows),
        "per_cell": per_cell,
    }


def plot_rss(rows: list[dict], out: Path) -> None:
    """``rss.png``: the process's resident memory after every chunk, one line per process (a resumed piece)."""
    from dlrhit_gym.figures import pyplot, save

    fig, ax = pyplot().subplots(figsize=(6, 3.2))
    steps = np.cumsum([r["steps"] for r in rows]) / 1e3
    for pid in sorted({r["process"] for r in rows}):
        mine = [k for k, r in enumerate(rows) if r["process"] == pid]
        ax.plot(steps[mine], [rows[k]["rss_mb"] for k in mine], ".-", ms=2, label=f"process {pid}")
    ax.set_xlabel("env steps [thousands]")
    ax.set_ylabel("RSS [MB]")
    ax.set_title(f"soak: {steps[-1]:.0f}k steps, RSS after each {rows[0]['steps']}-step chunk", fontsize=9)
    ax.legend(fontsize=8)
    save(fig, out, "rss.png")


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=1_000_000, help="env steps in total, all cells together")
    ap.add_argument("--chunk", type=int, default=2000, help="steps per cell per round")
    ap.add_argument("--rounds", type=int, default=None, help="stop after this many more rounds (a session's piece)")
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/soak"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "chunks.jsonl"
    rows = [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []
    cells_spec = [(e, a) for e in ENV_IDS for a in ACTORS]
    rounds = -(-args.steps // (args.chunk * len(cells_spec)))
    done_rounds = {r["round"] for r in rows if sum(1 for q in rows if q["round"] == r["round"]) == len(cells_spec)}
    todo = [k for k in range(rounds) if k not in done_rounds]
    if args.rounds is not None:
        todo = todo[: args.rounds]
    rows = [r for r in rows if r["round"] in done_rounds]  # a round cut short is run again whole
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    cells = {}
    for k in todo:
        for i, (env_id, actor) in enumerate(cells_spec):
            if (env_id, actor) not in cells:
                cells[env_id, actor] = Cell(env_id, actor, seed=1000 + i, first_round=k)
            seen = cells[env_id, actor].run(args.chunk)
            row = {"round": k, "env_id": env_id, "actor": actor, "process": os.getpid(), "rss_mb": rss_mb(), **seen}
            rows.append(row)
            with path.open("a") as f:
                f.write(json.dumps(row) + "\n")
        summary = summarize(rows)
        (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        plot_rss(rows, args.out)
        print(
            f"round {k + 1}/{rounds}: {summary['steps']:,} steps, {summary['nonfinite_obs']} non-finite obs, "
            f"{summary['crashes']} crashes, {summary['unstable_truncations']} unstable, "
            f"RSS {rows[-1]['rss_mb']:.0f} MB",
            flush=True,
        )
    return summarize(rows)


if __name__ == "__main__":
    main()

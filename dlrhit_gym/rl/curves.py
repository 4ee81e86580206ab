"""Learning curves: the evaluations a training run records (SB3's ``evaluations.npz``, read in one place) and
their figures — one run's return and success over training (``learning_curve.csv`` / ``.png``), and the success
of several runs of a recipe over seeds (mean, worst and best seed).
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

EVALUATIONS_FILE = "evaluations.npz"


@dataclass(frozen=True)
class Evaluations:
    """A run's evaluations: their ``timesteps`` (E,), the episodes' ``returns`` (E, N) and ``successes``
    (E, N; None where the env reports no ``is_success``)."""

    timesteps: np.ndarray
    returns: np.ndarray
    successes: np.ndarray | None

    @classmethod
    def load(cls, run: Path | str) -> Evaluations | None:
        """The evaluations of the run in ``run`` (None if it recorded none)."""
        path = Path(run) / EVALUATIONS_FILE
        if not path.exists():
            return None
        ev = np.load(path)
        successes = ev["successes"] if "successes" in ev and ev["successes"].size else None
        return cls(ev["timesteps"], ev["results"], successes)

    @property
    def success_rate(self) -> np.ndarray:
        """The success rate of each evaluation (NaN without successes)."""
        return self.successes.mean(axis=1) if self.successes is not None else np.full(len(self.timesteps), np.nan)

    def last(self) -> dict | None:
        """The final evaluation: its step, episodes, mean and sd of the return, success rate, and how many."""
        if not len(self.timesteps):
            return None
        returns = self.returns[-1]
        return {
            "timesteps": int(self.timesteps[-1]),
            "episodes": int(returns.size),
            "mean_return": float(returns.mean()),
            "std_return": float(returns.std()),
            "success_rate": float(np.mean(self.successes[-1])) if self.successes is not None else None,
            "evaluations": int(len(self.timesteps)),
        }


def last_evaluation(run: Path | str) -> dict | None:
    """:meth:`Evaluations.last` of the run in ``run`` (None if it recorded none)."""
    ev = Evaluations.load(run)
    return None if ev is None else ev.last()


def _axes(ylabel: str):
    from ..figures import pyplot

    fig, ax = pyplot().subplots(figsize=(6, 3.5))
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    return fig, ax


def write_learning_curve(out: Path, title: str, wall_time_s: float | None = None) -> None:
    """``learning_curve.csv`` and ``.png`` of the run in ``out``: mean ± sd of the evaluation return and the
    success rate at each evaluation."""
    from ..figures import save

    ev = Evaluations.load(out)
    if ev is None:
        return
    steps, returns, success = ev.timesteps, ev.returns, ev.success_rate
    rows = ["timesteps,mean_return,std_return,success_rate"]
    rows += [f"{s},{r.mean():.6g},{r.std():.6g},{p:.4g}" for s, r, p in zip(steps, returns, success, strict=True)]
    (out / "learning_curve.csv").write_text("\n".join(rows) + "\n")
    fig, ax = _axes("return")
    m, s = returns.mean(axis=1), returns.std(axis=1)
    ax.plot(steps, m, "b", label="mean evaluation return")
    ax.fill_between(steps, m - s, m + s, color="b", alpha=0.2)
    ax2 = ax.twinx()
    ax2.plot(steps, success, "g--", label="success rate")
    ax2.set_ylim(-0.02, 1.02)
    ax2.set_ylabel("success rate", color="g")
    suffix = f" — {wall_time_s / 60:.0f} min" if wall_time_s else ""
    ax.set_title(title + suffix, fontsize=9)
    save(fig, out, "learning_curve.png")


def seed_curves(runs: Sequence[Path | str]) -> dict:
    """The evaluation success rate of each run on the evaluation steps they share: ``timesteps``,
    ``per_seed`` (runs × steps), ``mean``, ``min`` and ``max`` over the runs."""
    evs = [Evaluations.load(r) for r in runs]
    if not evs:
        raise ValueError("seed_curves needs at least one run")
    steps = sorted(set.intersection(*(set(e.timesteps.tolist()) for e in evs)))
    per = np.array([[e.successes[e.timesteps.tolist().index(t)].mean() for t in steps] for e in evs])
    return {"timesteps": steps, "per_seed": per, "mean": per.mean(0), "min": per.min(0), "max": per.max(0)}


def write_seed_curves(groups: dict[str, Sequence[Path | str]], stem: Path | str, title: str) -> None:
    """``<stem>.csv`` and ``<stem>.png``: the success rate over training of each group of runs (one recipe,
    several seeds), its mean over seeds and a band from the worst to the best seed."""
    from ..figures import save

    stem = Path(stem)
    rows = ["recipe,timesteps,seeds,mean_success,min_success,max_success"]
    fig, ax = _axes("evaluation success rate")
    for label, runs in groups.items():
        c = seed_curves(runs)
        rows += [
            f"{label},{t},{len(runs)},{m:.4g},{lo:.4g},{hi:.4g}"
            for t, m, lo, hi in zip(c["timesteps"], c["mean"], c["min"], c["max"], strict=True)
        ]
        over = f"mean of {len(runs)} seeds" if len(runs) > 1 else "one seed"
        (line,) = ax.plot(c["timesteps"], c["mean"], label=f"{label} ({over})")
        ax.fill_between(c["timesteps"], c["min"], c["max"], color=line.get_color(), alpha=0.2)
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(textwrap.fill(f"{title} (band: worst to best seed)", 70), fontsize=9)
    ax.legend(fontsize=8)
    stem.parent.mkdir(parents=True, exist_ok=True)
    stem.with_suffix(".csv").write_text("\n".join(rows) + "\n")
    save(fig, stem.parent, stem.name + ".png")

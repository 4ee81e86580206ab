"""The committed record of ``benchmarks/train_envs.py`` (``benchmarks/results/train_envs``): its summary is the one
its runs give (each configuration's env steps/s over one env's within a round, the median over the rounds), and
every round compares every configuration at one update per env step."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

import pytest

RESULTS = Path(__file__).resolve().parent.parent / "benchmarks" / "results" / "train_envs"


def test_the_summary_is_the_one_its_runs_give():
    if not (RESULTS / "runs.jsonl").is_file():
        pytest.skip("no record committed")
    rows = [json.loads(line) for line in (RESULTS / "runs.jsonl").read_text().splitlines()]
    summary = json.loads((RESULTS / "summary.json").read_text())
    assert all(r["gradient_steps"] == r["n_envs"] for r in rows)  # one update per env step in every run
    rounds: dict[int, dict[int, float]] = {}
    for r in rows:
        rounds.setdefault(r["round"], {})[r["n_envs"]] = r["steps_per_s"]
    assert summary["rounds"] == len(rounds) and all(sorted(v) == [1, 2, 4] for v in rounds.values())
    for n in (2, 4):
        ratios = [v[n] / v[1] for v in rounds.values()]
        got = summary["ratio_to_one_env"][str(n)]
        assert got["median"] == pytest.approx(statistics.median(ratios), rel=1e-12)
        assert (got["min"], got["max"]) == (min(ratios), max(ratios))
    assert (RESULTS / "ratios.png").is_file() and (RESULTS / "command.txt").is_file()

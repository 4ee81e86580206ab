"""The action-space study (benchmarks/action_space.py): the script runs, and the committed results are
one complete, equal-budget design whose summary is computed from its runs."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest

from dlrhit_gym.bench import action_space

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "action_space"


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.rl
def test_script_trains_evaluates_and_writes_every_output(tmp_path):
    code = action_space.main(
        ["--tasks", "FingerPress", "--spaces", "motor_torque", "--steps", "150", "--seeds", "0", "--episodes", "1",
         "--workers", "1", "--out", str(tmp_path), "--runs", str(tmp_path / "runs")]
    )  # fmt: skip
    assert code == 0
    for name in ("runs.csv", "curves.csv", "learning_curves.png", "summary.md", "command.txt"):
        assert (tmp_path / name).is_file(), name
    (row,) = _rows(tmp_path / "runs.csv")
    assert row["task"] == "FingerPress" and row["action_space"] == "motor_torque" and int(row["steps"]) == 150
    assert 0.0 <= float(row["success_rate"]) <= 1.0 and float(row["motor_work_j"]) >= 0.0


@pytest.mark.skipif(not (RESULTS / "runs.csv").is_file(), reason="study not run")
def test_committed_study_is_complete_with_equal_budgets():
    rows = _rows(RESULTS / "runs.csv")
    cells = {(r["task"], r["action_space"]) for r in rows}
    assert cells == {(t, s) for t in action_space.TASKS for s in action_space.ACTION_SPACES}
    seeds = {cell: sorted(int(r["seed"]) for r in rows if (r["task"], r["action_space"]) == cell) for cell in cells}
    assert all(len(s) == len(set(s)) >= 3 for s in seeds.values())
    assert len({int(r["steps"]) for r in rows}) == 1  # one budget for every run
    curves = _rows(RESULTS / "curves.csv")
    assert max(int(c["timesteps"]) for c in curves) <= int(rows[0]["steps"])
    assert (RESULTS / "learning_curves.png").stat().st_size > 10_000
    assert "action_space.py" in (RESULTS / "command.txt").read_text()


@pytest.mark.skipif(not (RESULTS / "runs.csv").is_file(), reason="study not run")
def test_committed_summary_is_the_mean_of_the_runs():
    rows = _rows(RESULTS / "runs.csv")
    summary = (RESULTS / "summary.md").read_text()
    for task in action_space.TASKS:
        for space in action_space.ACTION_SPACES:
            s = [float(r["success_rate"]) for r in rows if r["task"] == task and r["action_space"] == space]
            line = re.search(rf"^\| {task} \| {re.escape(space)} \| (\d+) \| ([\d.]+) ± ([\d.]+) \|", summary, re.M)
            assert line, (task, space)
            assert int(line[1]) == len(s)
            assert float(line[2]) == pytest.approx(np.mean(s), abs=0.006)
            assert float(line[3]) == pytest.approx(np.std(s), abs=0.006)

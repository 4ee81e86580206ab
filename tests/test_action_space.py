"""The action-space study (benchmarks/action_space.py): its design, the script's outputs and its resumption,
and the committed results: one budget, each cell's seeds distinct, the summary computed from the runs."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest
from scipy.stats import trim_mean

from dlrhit_gym.bench import action_space

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "action_space"


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_design_runs_torques_at_level_0_and_the_residual_where_the_scripted_base_acts():
    runs = action_space.design(action_space.TASKS, action_space.LEVELS, action_space.ACTION_SPACES,
                               action_space.RECIPES, [0, 1, 2])  # fmt: skip
    assert len(runs) == len(set(runs)) == 2 * 3 * (5 + 4 + 3 + 3)
    assert not [r for r in runs if r.action_space == "motor_torque" and r.level > 0]
    assert {r.action_space for r in runs if r.recipe == "residual"} == {"variable_kp", "variable", "fixed"}
    assert [r.seed for r in runs] == sorted(r.seed for r in runs)  # seed by seed: a cut-short study is even
    assert runs[0].env_kwargs == {"level": 0, "control": "impedance", "impedance_mode": "variable_kp"}


@pytest.mark.rl
def test_script_trains_tests_writes_every_output_and_resumes(tmp_path):
    argv = ["--tasks", "FingerPress", "--levels", "0", "--spaces", "fixed", "motor_torque", "--steps", "150",
            "--seeds", "0", "--episodes", "2", "--out", str(tmp_path), "--no-progress"]  # fmt: skip
    assert action_space.main([*argv, "--runs", str(tmp_path / "runs")]) == 0
    for name in ("runs.csv", "runs.json", "curves.csv", "learning_curves.png", "summary.md", "command.txt"):
        assert (tmp_path / name).is_file(), name
    rows = _rows(tmp_path / "runs.csv")
    assert [(r["action_space"], r["recipe"]) for r in rows] == [
        ("fixed", "sac"), ("motor_torque", "sac"), ("fixed", "residual")
    ]  # fmt: skip
    assert all(int(r["steps"]) == 150 and 0.0 <= float(r["success_rate"]) <= 1.0 for r in rows)
    assert all(float(r["motor_work_j"]) >= 0.0 for r in rows)
    saved = json.loads((tmp_path / "runs.json").read_text())
    assert all(r["test_episodes"] == [50_000, 50_001] for r in saved)
    residual = next(r for r in saved if r["recipe"] == "residual")
    assert residual["curve_steps"][0] == 0  # the residual run is evaluated before its first step
    # a second call finds every run in runs.json and trains nothing: no run directory appears
    assert action_space.main([*argv, "--runs", str(tmp_path / "again")]) == 0
    assert not (tmp_path / "again").exists()
    assert _rows(tmp_path / "runs.csv") == rows


@pytest.mark.skipif(not (RESULTS / "runs.csv").is_file(), reason="study not run")
def test_committed_study_has_one_budget_and_distinct_seeds_in_every_cell_of_the_design():
    rows = _rows(RESULTS / "runs.csv")
    design = action_space.design(action_space.TASKS, action_space.LEVELS, action_space.ACTION_SPACES,
                                 action_space.RECIPES, sorted({int(r["seed"]) for r in rows}))  # fmt: skip
    keys = [(r["task"], int(r["level"]), r["action_space"], r["recipe"], int(r["seed"])) for r in rows]
    assert len(keys) == len(set(keys)) and set(keys) <= set(design)
    assert len({int(r["steps"]) for r in rows}) == 1  # one budget for every run
    curves = _rows(RESULTS / "curves.csv")
    assert max(int(c["timesteps"]) for c in curves) <= int(rows[0]["steps"])
    assert (RESULTS / "learning_curves.png").stat().st_size > 10_000
    assert "action_space.py" in (RESULTS / "command.txt").read_text()


@pytest.mark.skipif(not (RESULTS / "runs.csv").is_file(), reason="study not run")
def test_committed_summary_is_the_iqm_of_the_runs():
    rows = _rows(RESULTS / "runs.csv")
    summary = (RESULTS / "summary.md").read_text()
    assert summary.startswith(f"{len(rows)} of ")
    cells = {(r["task"], r["level"], r["action_space"], r["recipe"]) for r in rows}
    for task, level, space, recipe in cells:
        s = [float(r["success_rate"]) for r in rows if (r["task"], r["level"], r["action_space"], r["recipe"])
             == (task, level, space, recipe)]  # fmt: skip
        line = re.search(rf"^\| {task} \| {level} \| {space} \| {recipe} \| (\d+) \| (\d+)% \[(\d+)%, (\d+)%\] \|",
                         summary, re.M)  # fmt: skip
        assert line, (task, level, space, recipe)
        assert int(line[1]) == len(s)
        assert int(line[2]) / 100 == pytest.approx(trim_mean(s, 0.25), abs=0.006)
        assert int(line[3]) <= int(line[2]) <= int(line[4])


@pytest.mark.rl
def test_the_residual_recipe_is_the_one_shipped_for_the_task_and_level():
    saved = json.loads((RESULTS.parents[2] / "agents" / "FingerPress" / "level-2" / "residual.json").read_text())
    shipped = action_space.residual_recipe("FingerPress", 2)
    assert shipped == {"residual": saved["scale"], "residual_base": saved.get("base_settings")}
    top = json.loads((RESULTS.parents[2] / "agents" / "FingerSlide" / "level-2" / "residual.json").read_text())
    # level 0 ships clones: the top level's scale on the unchanged scripted controller
    assert action_space.residual_recipe("FingerSlide", 0) == {"residual": top["scale"], "residual_base": None}

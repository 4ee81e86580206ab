"""Baseline agents: a short smoke training of each algorithm on each task, and the shipped policies."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest

from dlrhit_gym.training import ALGOS, TASKS, evaluate, load_config, train

SMOKE = {
    "sac": {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000},
    "ppo": {"n_steps": 64, "batch_size": 32},
}


@pytest.mark.parametrize("algo", ALGOS)
@pytest.mark.parametrize("task", TASKS)
def test_smoke_training_runs_and_saves(task, algo, tmp_path):
    out = train(
        task,
        algo,
        steps=192,
        seed=0,
        out=tmp_path,
        eval_every=96,
        eval_episodes=1,
        progress_bar=False,
        algo_kwargs=SMOKE[algo],
        command="pytest",
    )
    for name in ("model.zip", "evaluations.npz", "learning_curve.csv", "learning_curve.png", "command.txt"):
        assert (out / name).exists(), name
    assert any((out / "tb").iterdir())  # TensorBoard events
    curve = np.genfromtxt(out / "learning_curve.csv", delimiter=",", names=True)
    assert np.all(np.isfinite(curve["mean_return"]))
    res = evaluate(task, policy=out / "model.zip", episodes=1, seed=5)
    assert 0.0 <= res["success_rate"] <= 1.0 and np.isfinite(res["mean_return"])
    assert res["metrics"]["motor_work_j"] >= 0.0


def test_goal_conditioned_task_uses_her():
    assert "her" in load_config("HandReach")


def test_bad_arguments():
    with pytest.raises(ValueError, match="task"):
        train("Juggle")
    with pytest.raises(ValueError, match="algo"):
        train("FingerReach", "ddpg")
    with pytest.raises(ValueError, match="exactly one"):
        evaluate("FingerReach")


def _shipped():
    root = resources.files("dlrhit_gym.agents")
    return [t for t in TASKS if (root / t / "evaluation.json").is_file()]


@pytest.mark.parametrize("task", _shipped())
def test_shipped_baseline_reproduces_its_recorded_success_rate(task):
    """`evaluate --baseline` on the first 20 of the recorded episodes (same seeds) agrees with the recorded
    success rate within three binomial standard deviations of 20 episodes out of n₀: the shipped model, its
    observation statistics and the env reproduce what was recorded."""
    recorded = json.loads((resources.files("dlrhit_gym.agents") / task / "evaluation.json").read_text())
    n, n0 = 20, recorded["episodes"]
    res = evaluate(task, baseline=True, episodes=n, seed=0)
    p = recorded["success_rate"]
    sigma = np.sqrt(max(p * (1 - p), 0.05) * (1 / n - 1 / n0))  # a subsample of the recorded episodes
    assert abs(res["success_rate"] - p) <= 3 * sigma

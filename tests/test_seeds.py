"""Training seeds in parallel (``dlrhit-gym train TASK --seeds ...``) and their statistics (rliable's IQM)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dlrhit_gym.rl.curves import seed_curves
from dlrhit_gym.rl.seeds import (
    bootstrap_interval,
    evaluate_runs,
    interquartile_mean,
    main,
    median_index,
    seed_statistics,
    train_seeds,
)

SMOKE = {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000}


def test_statistics_against_scipy_and_numpy():
    stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(3)
    for n in (1, 3, 4, 10, 13):
        x = rng.uniform(0, 1, n)
        assert interquartile_mean(x) == pytest.approx(stats.trim_mean(x, 0.25), rel=1e-12)
    x = [0.2, 0.9, 0.4, 0.6]
    s = seed_statistics(x)
    assert s["mean"] == pytest.approx(np.mean(x)) and s["sd"] == pytest.approx(np.std(x, ddof=1))
    assert s["iqm"] == pytest.approx(0.5)  # the middle two of four: 0.4 and 0.6
    lo, hi = s["iqm_ci95"]
    assert min(x) <= lo <= s["iqm"] <= hi <= max(x)
    assert bootstrap_interval([0.7, 0.7, 0.7]) == pytest.approx((0.7, 0.7))  # no spread, no interval
    with pytest.raises(ValueError, match="seed"):
        seed_statistics([])


@pytest.mark.rl
def test_seeds_in_processes_give_the_serial_results(tmp_path):
    kwargs = {"steps": 128, "eval_every": 64, "eval_episodes": 1, "algo_kwargs": SMOKE}
    serial = train_seeds("FingerPress", [0, 1], root=tmp_path / "serial", workers=1, **kwargs)
    parallel = train_seeds("FingerPress", [0, 1], root=tmp_path / "parallel", workers=2, **kwargs)
    assert [e["mean_return"] for e in serial["final_evaluations"]] == [
        e["mean_return"] for e in parallel["final_evaluations"]
    ]
    assert serial["final_evaluations"][0]["mean_return"] != serial["final_evaluations"][1]["mean_return"]
    written = json.loads((tmp_path / "parallel" / "FingerPress-sac-seeds.json").read_text())
    assert written["seeds"] == [0, 1] and written["success"]["n"] == 2
    assert (tmp_path / "parallel" / "FingerPress-sac-s1" / "model.zip").exists()
    assert (tmp_path / "parallel" / "FingerPress-sac-seeds.png").exists()
    report = evaluate_runs("FingerPress", parallel["runs"], episodes=2, seed=1000, model="model.zip")
    assert len(report["success_rate"]) == 2 and report["success"]["n"] == 2
    assert report["median_run"] == parallel["runs"][median_index(report["success_rate"])]


@pytest.mark.parametrize(
    "values, index",
    [([0.9, 0.1, 0.5], 2), ([0.3, 0.8, 0.5, 0.1], 0), ([0.5, 0.5, 0.2], 0), ([0.2, 0.7, 0.7, 0.9], 1), ([1.0], 0),
     ([0.96, 0.98, 0.92, 0.99, 0.98], 1)],
)  # fmt: skip
def test_the_median_run_is_the_lower_median_first_of_equals(values, index):
    assert median_index(values) == index


def test_evaluate_runs_ships_the_median_run(monkeypatch, tmp_path):
    """The run named median_run is the one whose evaluated success is the (lower) median, not the best or the
    first: each fake run's evaluation returns the success rate its name carries."""
    import dlrhit_gym.rl.evaluation

    rates = {"a": 0.98, "b": 0.92, "c": 1.0, "d": 0.96}
    fake = {"mean_return": 0.0}
    monkeypatch.setattr(
        dlrhit_gym.rl.evaluation,
        "evaluate",
        lambda task, policy, **kw: {**fake, "success_rate": rates[policy.parent.name]},
    )
    report = evaluate_runs("FingerPress", [tmp_path / r for r in rates], episodes=1)
    assert report["success_rate"] == list(rates.values())
    assert report["median_run"] == str(tmp_path / "d")  # 0.92 < 0.96 < 0.98 < 1.0: the lower median
    assert report["success"]["iqm"] == pytest.approx((0.96 + 0.98) / 2)


@pytest.mark.rl
def test_seeds_as_ray_tasks_in_local_mode(tmp_path):
    pytest.importorskip("ray", reason="needs the ray extra")
    kwargs = {"steps": 64, "eval_every": 64, "eval_episodes": 1, "algo_kwargs": SMOKE}
    result = train_seeds("FingerPress", [0, 1], root=tmp_path / "ray", workers=2, ray_address="local", **kwargs)
    serial = train_seeds("FingerPress", [0, 1], root=tmp_path / "serial", workers=1, **kwargs)
    assert result["final_evaluations"] == serial["final_evaluations"]  # the same runs, wherever they ran
    assert result["runs"] == [str(tmp_path / "ray" / f"FingerPress-sac-s{s}") for s in (0, 1)]


def test_bad_seeds_name_the_argument(tmp_path):
    with pytest.raises(ValueError, match="seeds"):
        train_seeds("FingerPress", [1, 1], root=tmp_path)
    with pytest.raises(ValueError, match="workers"):
        train_seeds("FingerPress", [1], root=tmp_path, workers=0)


def test_curves_over_seeds_keep_the_shared_evaluations(tmp_path):
    """Mean, worst and best seed at every evaluation step all runs have (a run cut short adds none)."""
    runs = []
    for k, (steps, succ) in enumerate([([10, 20, 30], [0.0, 0.5, 1.0]), ([10, 20], [0.2, 0.1])]):
        run = tmp_path / f"s{k}"
        run.mkdir()
        successes = np.array([[1.0] * round(10 * p) + [0.0] * (10 - round(10 * p)) for p in succ])
        np.savez(
            run / "evaluations.npz", timesteps=np.array(steps), results=np.zeros((len(steps), 10)), successes=successes
        )
        runs.append(run)
    c = seed_curves(runs)
    assert c["timesteps"] == [10, 20]
    np.testing.assert_allclose(c["mean"], [0.1, 0.3])
    np.testing.assert_allclose(c["min"], [0.0, 0.1])
    np.testing.assert_allclose(c["max"], [0.2, 0.5])
    main(["--out", str(tmp_path / "curves"), "--group", "A", *map(str, runs), "--group", "B", str(runs[0])])
    lines = (tmp_path / "curves.csv").read_text().splitlines()
    assert lines[1:] == ["A,10,2,0.1,0,0.2", "A,20,2,0.3,0.1,0.5", "B,10,1,0,0,0", "B,20,1,0.5,0.5,0.5", "B,30,1,1,1,1"]
    assert (tmp_path / "curves.png").stat().st_size > 1000

"""rl-zoo3 hyperparameter files: generated from agents/configs, read back by PyYAML, and trained on by rl-zoo3
(where it is installed) for a few hundred steps."""

from __future__ import annotations

import subprocess
import sys

import pytest

from dlrhit_gym.rl.evaluation import evaluate
from dlrhit_gym.rl.tasks import load_config
from dlrhit_gym.rl.zoo import config_path, hyperparams, stale, yaml_text


def test_shipped_files_are_the_generators_output():
    assert stale() == [], "agents/rl_zoo3 differs from agents/configs: run python -m dlrhit_gym.rl.zoo"


def test_entries_carry_the_configs_settings():
    sac, ppo = hyperparams("sac"), hyperparams("ppo")
    reach = sac["DLRHit/HandReach-v0"]
    assert reach["policy"] == "MultiInputPolicy" and reach["replay_buffer_class"] == "HerReplayBuffer"
    assert reach["replay_buffer_kwargs"] == load_config("HandReach")["her"]
    assert "replay_buffer_class" not in ppo["DLRHit/HandReach-v0"]  # HER is off-policy only
    press = ppo["DLRHit/FingerPress-v0"]
    assert press["env_kwargs"] == {"impedance_mode": "variable_kp"} and press["n_timesteps"] == 80000
    assert press["normalize"] == {"norm_obs": True, "norm_reward": False}
    assert press["n_steps"] == load_config("FingerPress")["ppo"]["n_steps"]


@pytest.mark.parametrize("algo", ["sac", "ppo"])
def test_yaml_reads_back_as_the_hyperparameters(algo):
    yaml = pytest.importorskip("yaml")
    assert yaml.safe_load(yaml_text(algo)) == hyperparams(algo)


@pytest.mark.parametrize(
    "algo, task, params",
    [
        ("sac", "HandReach", ["learning_starts:100", "batch_size:32", "buffer_size:1000"]),  # MultiInputPolicy + HER
        ("ppo", "FingerPress", ["n_steps:100", "batch_size:50", "n_epochs:2"]),
    ],
)
def test_rl_zoo3_trains_with_the_shipped_files(algo, task, params, tmp_path):
    pytest.importorskip("rl_zoo3")
    env = f"DLRHit/{task}-v0"
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", env, "--gym-packages", "dlrhit_gym"]
    cmd += ["-conf", str(config_path(algo)), "--num-threads", "1", "-n", "200", "--seed", "0", "-f", str(tmp_path)]
    cmd += ["--eval-freq", "-1", "-params", *params]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    folder = tmp_path / algo / f"DLRHit-{task}-v0_1"
    model = folder / f"DLRHit-{task}-v0.zip"
    assert model.is_file() and (folder / f"DLRHit-{task}-v0" / "vecnormalize.pkl").is_file()
    res = evaluate(task, policy=model, episodes=1)  # rl-zoo3's layout: its statistics are found
    assert res["normalization"] is not None and res["normalization"].endswith("vecnormalize.pkl")

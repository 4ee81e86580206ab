"""``dlrhit-gym collect``: demonstrations as Minari datasets, checked against the env they came from."""

from __future__ import annotations

import numpy as np
import pytest

minari = pytest.importorskip("minari", reason="needs the data extra (minari)")

from dlrhit_gym.rl.datasets import collect, dataset_id, datasets_root  # noqa: E402
from dlrhit_gym.rl.evaluation import evaluate  # noqa: E402


def test_dataset_ids_follow_the_minari_convention():
    assert dataset_id("FingerPress", "scripted") == "dlrhit/finger-press/scripted-v0"
    assert dataset_id("DLRHit/HandGrasp-v0", "baseline") == "dlrhit/hand-grasp/baseline-v0"
    assert dataset_id("FingerSlide", "runs/My Model_2.zip") == "dlrhit/finger-slide/my-model-2-v0"


def test_collected_episodes_replay_in_the_recovered_env(tmp_path):
    """The dataset loads by its id from the datasets root, holds the scripted policy's episodes (the returns and
    successes that `evaluate` measures on the same seeds), and its recovered env, reset with an episode's seed
    and fed its actions, reproduces the recorded observations, rewards and infos."""
    collect("FingerPress", "scripted", episodes=3, seed=5, out=tmp_path, progress=False)
    with datasets_root(tmp_path):
        data = minari.load_dataset("dlrhit/finger-press/scripted-v0")
    assert data.total_episodes == 3
    episodes = list(data.iterate_episodes())
    reference = evaluate("FingerPress", scripted=True, episodes=3, seed=5)
    returns = [float(np.sum(ep.rewards)) for ep in episodes]
    assert np.mean(returns) == pytest.approx(reference["mean_return"], rel=1e-12)
    assert np.mean([ep.infos["is_success"][-1] for ep in episodes]) == reference["success_rate"]
    env = data.recover_environment()
    ep = episodes[1]
    seed = next(iter(data.storage.get_episode_metadata([1])))["seed"]
    assert seed == 6
    obs, info = env.reset(seed=seed)
    np.testing.assert_array_equal(obs, ep.observations[0])
    for t, action in enumerate(ep.actions):
        obs, reward, terminated, truncated, info = env.step(action)
        np.testing.assert_array_equal(obs, ep.observations[t + 1])
        assert reward == pytest.approx(ep.rewards[t], rel=1e-6)  # stored as float32
        assert info["normal_force"] == pytest.approx(ep.infos["normal_force"][t + 1])
    assert truncated or terminated
    assert ep.truncations[-1] or ep.terminations[-1]


def test_collect_refuses_a_missing_policy_file(tmp_path):
    with pytest.raises(ValueError, match="policy"):
        collect("FingerPress", str(tmp_path / "nothing.zip"), episodes=1, out=tmp_path, progress=False)


def test_collect_under_env_kwargs_records_them_in_the_dataset(tmp_path):
    """Episodes recorded with ``env_kwargs`` come from that env: the recovered env carries the kwargs and the
    target forces lie in the range given."""
    collect("FingerPress", "scripted", 1, 3, tmp_path, False, {"force_range": (4.0, 4.5), "randomize": True})
    with datasets_root(tmp_path):
        data = minari.load_dataset("dlrhit/finger-press/scripted-v0")
    env = data.recover_environment()
    assert env.spec.kwargs["randomize"] is True and tuple(env.spec.kwargs["force_range"]) == (4.0, 4.5)
    assert 4.0 <= next(data.iterate_episodes()).infos["target_force"][-1] <= 4.5
    assert "--env-kwargs 'force_range=(4.0, 4.5)' randomize=True" in data.storage.metadata["description"]

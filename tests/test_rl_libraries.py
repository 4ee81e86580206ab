"""Every task as the wrappers of other RL libraries build and step it: TorchRL's ``GymEnv`` (which probes
``gym.make`` with ``frameskip`` and relies on Python's TypeError for an unknown keyword) with its
``check_env_specs`` and a rollout across an episode end, and skrl's ``wrap_env`` on single and vector envs.
(Gymnasium's vector envs and Stable-Baselines3's checker and SubprocVecEnv: ``test_envs.py``; rl-zoo3:
``test_rl_zoo3.py``.)  Each library's tests skip where it is not installed; CI installs them in one phase."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dlrhit_gym  # noqa: F401  (registers the tasks)
from dlrhit_gym.envs import ENV_IDS


def _episode_steps(env_id: str) -> int:
    return ENV_IDS[env_id][1]


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_torchrl_gym_env_passes_check_env_specs_and_rolls_over_an_episode_end(env_id):
    pytest.importorskip("torchrl", reason="TorchRL not installed")
    import torch
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    env = GymEnv(env_id)
    check_env_specs(env, seed=0)
    steps = _episode_steps(env_id) + 3
    rollout = env.rollout(steps, break_when_any_done=False)
    assert rollout.batch_size == torch.Size([steps])
    done = rollout["next", "done"].squeeze(-1)
    assert done.sum().item() == 1 and bool(done[steps - 4])  # the TimeLimit ends the episode, then it resets
    assert bool(rollout["next", "truncated"].squeeze(-1)[steps - 4])
    for key in rollout["next"].keys(include_nested=True, leaves_only=True):
        assert torch.isfinite(rollout["next", key].to(torch.float64)).all(), key
    assert env.observation_spec.is_in(rollout[-1].select(*env.observation_spec.keys()))
    env.close()


def test_torchrl_gym_env_keeps_frame_skip_and_pixels():
    """TorchRL's frame_skip, which the env cannot take, is applied by TorchRL (one env step = frame_skip task
    steps); from_pixels renders through the env's rgb_array mode."""
    pytest.importorskip("torchrl", reason="TorchRL not installed")
    from torchrl.envs import GymEnv

    env = GymEnv("DLRHit/FingerPress-v0", frame_skip=5, from_pixels=True, pixels_only=False)
    td = env.rollout(_episode_steps("DLRHit/FingerPress-v0") // 5 + 2, break_when_any_done=True)
    assert td.batch_size[0] == _episode_steps("DLRHit/FingerPress-v0") // 5  # 75 steps in 15 of 5
    pixels = td["next", "pixels"]
    assert pixels.shape[-1] == 3 and pixels.shape[-3:-1] == (480, 640) and pixels.float().std() > 1.0
    env.close()


@pytest.mark.parametrize("vector", [False, True])
def test_skrl_wraps_single_and_vector_envs(vector):
    pytest.importorskip("skrl", reason="skrl not installed")
    import torch
    from skrl.envs.wrappers.torch import wrap_env

    env_id = "DLRHit/FingerPress-v0"
    made = gym.make_vec(env_id, num_envs=2) if vector else gym.make(env_id)
    env = wrap_env(made)
    n = 2 if vector else 1
    assert env.num_envs == n
    obs, _ = env.reset()
    assert obs.shape == (n, *env.observation_space.shape)
    ends = 0
    for _ in range(_episode_steps(env_id) + 2):
        obs, reward, terminated, truncated, _ = env.step(torch.zeros((n, *env.action_space.shape)))
        assert torch.isfinite(obs).all() and reward.shape == (n, 1)
        if (terminated | truncated).any():
            ends += 1
            if not vector:  # skrl's trainers reset a single env themselves; a vector env resets on its own
                obs, _ = env.reset()
    assert ends == 1
    assert np.isfinite(obs.numpy()).all()
    env.close()

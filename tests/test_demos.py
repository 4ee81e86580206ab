"""SAC with demonstrations (``dlrhit-gym train TASK --demos``): the demonstrations are the scripted controller's
episodes, every batch holds the configured share of them, the warm start fits the actor to them, and the
cloning term moves the actor toward them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dlrhit_gym.training import load_config, train

pytestmark = pytest.mark.rl

SMOKE = {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000}


def test_scripted_demonstrations_are_the_scripted_episodes():
    from dlrhit_gym.demos import scripted_demonstrations
    from dlrhit_gym.evaluation import evaluate

    kwargs = load_config("FingerPress").get("env", {})
    demos = scripted_demonstrations("FingerPress", episodes=2, seed=3, env_kwargs=kwargs)
    reference = evaluate("FingerPress", scripted=True, episodes=2, seed=3)
    steps = 2 * 75  # FingerPress: 3 s at 25 Hz, no early termination
    assert len(demos) == steps
    assert float(np.sum(demos.rewards)) / 2 == pytest.approx(reference["mean_return"], rel=1e-5)
    assert demos.successes == reference["success_rate"]
    # consecutive transitions chain: the next observation of one is the observation of the next
    np.testing.assert_array_equal(demos.next_observations[:-1][:74], demos.observations[1:75])
    assert not demos.terminations.any()  # time-limit ends bootstrap


def test_every_batch_holds_the_demonstration_share():
    import gymnasium as gym

    from dlrhit_gym.demos import Demonstrations, DemoReplayBuffer

    space = gym.spaces.Box(-np.inf, np.inf, (4,), np.float32)
    actions = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    n = 50
    marked = Demonstrations(
        observations=np.full((n, 4), 7.0, np.float32),  # demonstrations carry 7s, the agent's own data 0s
        next_observations=np.full((n, 4), 7.0, np.float32),
        actions=np.zeros((n, 2), np.float32),
        rewards=np.zeros(n, np.float32),
        terminations=np.zeros(n, bool),
        successes=1.0,
    )
    buf = DemoReplayBuffer(100, space, actions, "cpu", demonstrations=marked, demo_fraction=0.25)
    for _ in range(80):
        buf.add(np.zeros((1, 4)), np.zeros((1, 4)), np.zeros((1, 2)), np.zeros(1), np.zeros(1), [{}])
    batch = buf.sample(64)
    from_demos = (batch.observations[:, 0] == 7.0).numpy()
    assert batch.observations.shape == (64, 4) and from_demos.sum() == 16
    with pytest.raises(ValueError, match="demo_fraction"):
        DemoReplayBuffer(10, space, actions, "cpu", demonstrations=marked, demo_fraction=1.5)


def test_training_with_demonstrations_warm_starts_on_them(tmp_path):
    out = train(
        "FingerPress",
        "sac",
        steps=128,
        seed=0,
        out=tmp_path / "run",
        eval_every=64,
        eval_episodes=1,
        progress_bar=False,
        algo_kwargs=SMOKE,
        demos="scripted",
        demo_episodes=2,
    )
    demo = json.loads((out / "summary.json").read_text())["demonstrations"]
    assert demo["source"] == "scripted" and demo["transitions"] == 150
    before, after = demo["warm_start_action_mse"]
    assert after < 0.1 * before  # the cloned warm start fits the demonstrated actions
    assert (out / "model.zip").exists()


def test_demonstrations_need_sac_without_her(tmp_path):
    with pytest.raises(ValueError, match="HER"):
        train("HandReach", "sac", steps=64, out=tmp_path / "a", progress_bar=False, demos="scripted")
    with pytest.raises(ValueError, match="SAC"):
        train("FingerPress", "ppo", steps=64, out=tmp_path / "b", progress_bar=False, demos="scripted")


def test_the_cloning_term_pulls_the_actor_toward_the_demonstrations_until_annealed():
    """With SAC's own actor loss left out (zero gradient), each actor step is the cloning term's alone: the
    demonstrated-action error falls while the weight is on, and nothing moves once it has annealed to 0."""
    import torch as th

    import dlrhit_gym.envs  # noqa: F401
    from dlrhit_gym.demos import _demo_action_loss, add_behaviour_cloning

    demos, model = _press_sac_with_demonstrations()
    add_behaviour_cloning(model, weight=1.0, anneal_steps=100, batch_size=32)
    everything = model.replay_buffer.demos._get_samples(np.arange(len(demos)))

    def error() -> float:
        with th.no_grad():
            return float(_demo_action_loss(model.actor, everything))

    def actor_steps(k: int) -> None:
        for _ in range(k):
            model.actor.optimizer.zero_grad()
            model.actor.optimizer.step()

    start = error()
    actor_steps(50)
    assert error() < 0.5 * start
    model.num_timesteps = 100  # annealed
    held = error()
    actor_steps(20)
    assert error() == held


@pytest.mark.rl
def test_the_cloning_term_grows_with_the_critics_scale():
    """TD3+BC's normalisation: the cloning gradient is weight · max(1, mean |Q|) times that of the bare term,
    so it keeps its share against −Q however large the returns."""
    import torch as th

    import dlrhit_gym.envs  # noqa: F401
    from dlrhit_gym.demos import add_behaviour_cloning

    grads = {}
    for q in (0.5, 40.0):
        demos, model = _press_sac_with_demonstrations()
        model.critic.forward = lambda obs, actions, q=q: (th.full((obs.shape[0], 1), -q),) * 2
        model.actor.optimizer.step = lambda *a, **k: None  # keep the gradient the hook adds
        add_behaviour_cloning(model, weight=1.0, anneal_steps=100, batch_size=len(demos))
        model.actor.optimizer.zero_grad()
        th.manual_seed(0)
        model.actor.optimizer.step()
        grads[q] = th.cat([p.grad.flatten() for p in model.actor.parameters() if p.grad is not None])
    np.testing.assert_allclose(grads[40.0].numpy(), 40.0 * grads[0.5].numpy(), rtol=1e-4, atol=1e-9)  # float32


def _press_sac_with_demonstrations():
    """One scripted FingerPress episode and a small SAC drawing half of every batch from it."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    import dlrhit_gym.envs  # noqa: F401
    from dlrhit_gym.demos import DemoReplayBuffer, scripted_demonstrations

    kwargs = load_config("FingerPress").get("env", {})
    demos = scripted_demonstrations("FingerPress", episodes=1, seed=0, env_kwargs=kwargs)
    model = SAC(
        "MlpPolicy",
        gym.make("DLRHit/FingerPress-v0", **kwargs),
        seed=0,
        device="cpu",
        replay_buffer_class=DemoReplayBuffer,
        replay_buffer_kwargs={"demonstrations": demos, "demo_fraction": 0.5},
        **SMOKE,
    )
    return demos, model

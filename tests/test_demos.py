"""SAC with demonstrations (``dlrhit-gym train TASK --demos``): the demonstrations are the scripted controller's
episodes, every batch holds the configured share of them, the warm start fits the actor to them, and the
cloning term moves the actor toward them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dlrhit_gym.rl.tasks import NORMALIZATION_FILE, load_config
from dlrhit_gym.rl.training import train

pytestmark = pytest.mark.rl

SMOKE = {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000}


def test_scripted_demonstrations_are_the_scripted_episodes():
    from dlrhit_gym.rl.demos import scripted_demonstrations
    from dlrhit_gym.rl.evaluation import evaluate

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


def test_the_config_sets_the_scripted_controller_that_records_them():
    """HandReach's ``[demos.scripted]`` table puts x_d onto the goal at once (``move_steps = 1``): the recorded
    action is then the same at every step, a function of the goal alone.  A setting the controller lacks is
    refused."""
    from dlrhit_gym.rl.demos import scripted_demonstrations

    cfg = load_config("HandReach")
    assert cfg["demos"]["scripted"] == {"move_steps": 1}
    demos = scripted_demonstrations("HandReach", 1, 0, cfg["env"], cfg["demos"]["scripted"])
    np.testing.assert_array_equal(demos.actions, np.repeat(demos.actions[:1], len(demos), axis=0))
    assert demos.successes == 1.0
    default = scripted_demonstrations("HandReach", 1, 0, cfg["env"])
    assert np.abs(default.actions[0] - default.actions[-1]).max() > 0.1  # the joint-space path moves x_d
    with pytest.raises(ValueError, match="move_step"):
        scripted_demonstrations("HandReach", 1, 0, cfg["env"], {"move_step": 1})


def test_every_batch_holds_the_demonstration_share():
    import gymnasium as gym

    from dlrhit_gym.rl.demos import Demonstrations, DemoReplayBuffer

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


def test_injected_noise_is_executed_and_the_scripted_actions_are_the_labels():
    """``action_noise`` (DART): the env steps the scripted action plus N(0, σ²) noise, clipped to [−1, 1];
    the labels are what the scripted controller itself answers to the recorded observations (a fresh
    controller fed them again); without noise the executed actions are the labels."""
    import gymnasium as gym

    import dlrhit_gym.envs  # noqa: F401
    from dlrhit_gym.envs.scripted import scripted_policy
    from dlrhit_gym.rl.demos import scripted_demonstrations

    kwargs = load_config("FingerPress").get("env", {})
    sigma, steps = 0.05, 75
    demos = scripted_demonstrations("FingerPress", episodes=2, seed=3, env_kwargs=kwargs, action_noise=sigma)
    policy = scripted_policy(gym.make("DLRHit/FingerPress-v0", **kwargs))
    for e in range(2):
        policy.reset()
        answers = [policy(o) for o in demos.observations[e * steps : (e + 1) * steps]]
        # the recorded observations are float32: the answers agree to its rounding, far inside σ
        np.testing.assert_allclose(answers, demos.labels[e * steps : (e + 1) * steps], atol=1e-4)
    np.testing.assert_array_equal(demos.cloning_targets, demos.labels)
    assert np.abs(demos.actions).max() <= 1.0
    inside = np.abs(demos.labels) < 1.0 - 4 * sigma  # where clipping cannot have cut the noise
    noise = (demos.actions - demos.labels)[inside]
    assert noise.size > 500
    assert np.std(noise) == pytest.approx(sigma, rel=0.1)
    assert abs(np.mean(noise)) < 4 * sigma / np.sqrt(noise.size)
    plain = scripted_demonstrations("FingerPress", episodes=1, seed=3, env_kwargs=kwargs)
    assert plain.labels is None and plain.cloning_targets is plain.actions
    with pytest.raises(ValueError, match="action_noise"):
        scripted_demonstrations("FingerPress", episodes=1, seed=3, env_kwargs=kwargs, action_noise=-0.1)


def test_the_actor_is_cloned_to_the_labels_the_critics_learn_the_executed_actions():
    import gymnasium as gym

    from dlrhit_gym.rl.demos import Demonstrations, DemoReplayBuffer

    space = gym.spaces.Box(-np.inf, np.inf, (4,), np.float32)
    actions = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    n = 40
    marked = Demonstrations(
        observations=np.arange(4 * n, dtype=np.float32).reshape(n, 4),
        next_observations=np.zeros((n, 4), np.float32),
        actions=np.full((n, 2), -0.5, np.float32),  # executed
        rewards=np.zeros(n, np.float32),
        terminations=np.zeros(n, bool),
        successes=1.0,
        labels=np.tile(np.linspace(-1, 1, n, dtype=np.float32)[:, None], (1, 2)),  # the demonstrator's
    )
    buf = DemoReplayBuffer(100, space, actions, "cpu", demonstrations=marked, demo_fraction=1.0)
    assert np.all(buf.sample(32).actions.numpy() == -0.5)
    batch = buf.cloning_batch(32)
    row = (batch.observations[:, 0].numpy() / 4).astype(int)  # which demonstration each sample is
    np.testing.assert_array_equal(batch.actions.numpy(), marked.labels[row])
    everything = buf.cloning_batch(None)
    np.testing.assert_array_equal(everything.observations.numpy(), marked.observations)
    np.testing.assert_array_equal(everything.actions.numpy(), marked.labels)


def _train_with_demonstrations(task: str, out, episodes: int):
    """128 SAC steps of ``task`` with ``episodes`` scripted demonstrations (smoke settings)."""
    kwargs = dict(steps=128, seed=0, out=out, eval_every=64, eval_episodes=1, progress_bar=False)
    return train(task, "sac", algo_kwargs=SMOKE, demos="scripted", demo_episodes=episodes, **kwargs)


def test_training_with_demonstrations_warm_starts_on_them(tmp_path):
    out = _train_with_demonstrations("FingerPress", tmp_path / "run", 2)
    demo = json.loads((out / "summary.json").read_text())["demonstrations"]
    assert demo["source"] == "scripted" and demo["transitions"] == 150
    before, after = demo["warm_start_action_mse"]
    assert after < 0.1 * before  # the cloned warm start fits the demonstrated actions
    from stable_baselines3 import SAC
    from stable_baselines3.common.buffers import ReplayBuffer

    _assert_saved_without_demonstrations(out, ReplayBuffer)
    assert type(SAC.load(out / "model.zip", device="cpu").replay_buffer) is ReplayBuffer


def _assert_saved_without_demonstrations(out, buffer: type) -> None:
    """The run's models name SB3's own buffer class ``buffer`` and hold none of the demonstrations."""
    from stable_baselines3.common.save_util import load_from_zip_file

    for name in ("model.zip", "best_model.zip"):
        data, _, _ = load_from_zip_file(out / name, device="cpu")
        assert data["replay_buffer_class"] is buffer
        assert not {"demonstrations", "demo_fraction"} & set(data["replay_buffer_kwargs"])


def test_the_demos_train_table_sets_the_run_with_demonstrations(tmp_path, monkeypatch):
    """``[demos.train]`` overrides ``[train]`` (steps, evaluations) for runs with demonstrations only; a key it
    may not set is refused, naming the accepted ones."""
    import dlrhit_gym.rl.training as training

    cfg = load_config("FingerPress")
    cfg["demos"]["train"] = {"steps": 240, "eval_every": 48, "eval_episodes": 1}
    monkeypatch.setattr(training, "load_config", lambda task: cfg)
    kwargs = dict(seed=0, algo_kwargs=SMOKE, progress_bar=False, demo_episodes=1)
    out = train("FingerPress", "sac", out=tmp_path / "demos", demos="scripted", **kwargs)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["requested_steps"] == 240 and summary["final_evaluation"]["episodes"] == 1
    assert list(np.load(out / "evaluations.npz")["timesteps"]) == [48, 96, 144, 192, 240]
    cfg["demos"]["train"] = {"learning_rate": 1e-3}
    with pytest.raises(ValueError, match="eval_every"):
        train("FingerPress", "sac", out=tmp_path / "bad", demos="scripted", **kwargs)


def test_demonstrations_need_sac(tmp_path):
    with pytest.raises(ValueError, match="SAC"):
        train("FingerPress", "ppo", steps=64, out=tmp_path / "b", progress_bar=False, demos="scripted")


def test_goal_conditioned_demonstrations_sit_beside_hindsight_replay(tmp_path):
    """HandReach (Dict observations, SAC + HER): the demonstrations keep their share of every batch beside the
    relabelled own transitions, and the warm start fits the actor to them."""
    from dlrhit_gym.rl.demos import DemoHerReplayBuffer, Demonstrations
    from dlrhit_gym.rl.training import make_vec_env

    out = _train_with_demonstrations("HandReach", tmp_path / "run", 1)
    demo = json.loads((out / "summary.json").read_text())["demonstrations"]
    assert demo["transitions"] == 50 and demo["success_of_demonstrations"] == 1.0
    before, after = demo["warm_start_action_mse"]
    assert after < 0.1 * before
    from stable_baselines3 import HerReplayBuffer

    _assert_saved_without_demonstrations(out, HerReplayBuffer)

    env = make_vec_env("HandReach", 1, 0, load_config("HandReach")["env"])
    n, space = 50, env.observation_space
    marked = Demonstrations(  # demonstrations carry 7s and a reward of 5, the agent's own episode its own
        observations={k: np.full((n, *v.shape), 7.0, np.float32) for k, v in space.spaces.items()},
        next_observations={k: np.full((n, *v.shape), 7.0, np.float32) for k, v in space.spaces.items()},
        actions=np.zeros((n, *env.action_space.shape), np.float32),
        rewards=np.full(n, 5.0, np.float32),
        terminations=np.zeros(n, bool),
        successes=1.0,
    )
    her = load_config("HandReach")["her"]
    buf = DemoHerReplayBuffer(
        200, space, env.action_space, env=env, device="cpu", demonstrations=marked, demo_fraction=0.25, **her
    )
    obs = env.reset()
    for _ in range(50):  # one whole episode (TimeLimit 50 steps): HER samples only finished episodes
        action = np.array([env.action_space.sample()])
        next_obs, reward, done, infos = env.step(action)
        buf.add(obs, next_obs, action, reward, done, infos)
        obs = next_obs
    batch = buf.sample(64)
    from_demos = (batch.observations["desired_goal"][:, 0] == 7.0).numpy()
    assert from_demos.sum() == 16
    rewards = batch.rewards.numpy().ravel()
    assert np.all(rewards[from_demos] == 5.0) and np.all(np.isin(rewards[~from_demos], (-1.0, 0.0)))
    env.close()


def test_the_cloning_term_pulls_the_actor_toward_the_demonstrations_until_annealed():
    """With SAC's own actor loss left out (zero gradient), each actor step is the cloning term's alone: the
    demonstrated-action error falls while the weight is on, and nothing moves once it has annealed to 0; with
    ``anneal_steps`` inf it stays on."""
    import torch as th

    import dlrhit_gym.envs  # noqa: F401
    from dlrhit_gym.rl.demos import _demo_action_loss, add_behaviour_cloning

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

    demos, model = _press_sac_with_demonstrations()  # anneal_steps inf: the term is kept
    add_behaviour_cloning(model, weight=1.0, anneal_steps=float("inf"), batch_size=32)
    model.num_timesteps = 10**9
    start = error()
    actor_steps(50)
    assert error() < 0.5 * start


@pytest.mark.rl
def test_the_cloning_term_grows_with_the_critics_scale():
    """TD3+BC's normalisation: the cloning gradient is weight · max(1, mean |Q|) times that of the bare term,
    so it keeps its share against −Q however large the returns."""
    import torch as th

    import dlrhit_gym.envs  # noqa: F401
    from dlrhit_gym.rl.demos import add_behaviour_cloning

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
    expected = 40.0 * grads[0.5].numpy()  # float32: entries far below the largest carry its rounding
    np.testing.assert_allclose(grads[40.0].numpy(), expected, rtol=1e-4, atol=1e-6 * np.abs(expected).max())


def test_during_the_critic_warm_up_the_actor_learns_from_the_cloning_term_alone():
    """Before ``critic_warmup_steps`` the gradient SAC's actor loss left on the parameters is dropped and the
    step takes the cloning term's gradient alone; from then on the two add."""
    import torch as th

    import dlrhit_gym.envs  # noqa: F401
    from dlrhit_gym.rl.demos import add_behaviour_cloning

    def gradient(num_timesteps: int, sac_gradient: float) -> th.Tensor:
        demos, model = _press_sac_with_demonstrations()
        taken = []
        model.actor.optimizer.step = lambda *a, **k: taken.append(  # a dropped gradient is None: 0
            th.cat([(th.zeros_like(p) if p.grad is None else p.grad).flatten() for p in model.actor.parameters()])
        )
        add_behaviour_cloning(model, 1.0, float("inf"), len(demos), critic_warmup_steps=100)
        model.num_timesteps = num_timesteps
        for p in model.actor.parameters():
            p.grad = th.full_like(p, sac_gradient)  # what SAC's actor loss would have left
        th.manual_seed(0)
        model.actor.optimizer.step()
        return taken[0]

    cloning = gradient(0, 0.0)
    assert float(cloning.abs().max()) > 0
    np.testing.assert_array_equal(gradient(99, 3.0).numpy(), cloning.numpy())  # warming up: dropped
    np.testing.assert_allclose(gradient(100, 3.0).numpy(), cloning.numpy() + 3.0, rtol=1e-6)  # then added
    with pytest.raises(ValueError, match="critic_warmup_steps"):
        add_behaviour_cloning(_press_sac_with_demonstrations()[1], 1.0, 1.0, 8, critic_warmup_steps=-1)


@pytest.mark.parametrize("freeze", [True, False])
def test_frozen_observation_statistics_stay_the_demonstrations(tmp_path, monkeypatch, freeze):
    """``freeze_normalizer``: the observation normaliser is set from the demonstrations (their mean, up to
    VecNormalize's prior count of 1e-4) and then learns nothing from the agent's own steps; without it the
    agent's steps enter the statistics."""
    import pickle

    import dlrhit_gym.rl.training as training
    from dlrhit_gym.rl.demos import scripted_demonstrations

    cfg = load_config("FingerPress")
    cfg["demos"].update(freeze_normalizer=freeze, critic_warmup_steps=64)
    monkeypatch.setattr(training, "load_config", lambda task: cfg)
    out = _train_with_demonstrations("FingerPress", tmp_path / "run", 1)
    rms = pickle.loads((out / NORMALIZATION_FILE).read_bytes()).obs_rms
    noise = cfg["demos"].get("action_noise", 0.0)
    demos = scripted_demonstrations(
        "FingerPress", 1, 20_000, cfg["env"], action_noise=noise
    )  # the run's: seed 20 000 + 0
    summary = json.loads((out / "summary.json").read_text())["demonstrations"]
    assert summary["freeze_normalizer"] is freeze and summary["critic_warmup_steps"] == 64
    assert summary["action_noise"] == noise
    if freeze:
        assert rms.count == pytest.approx(len(demos) + 1e-4)
        own = np.ones(rms.mean.size, bool)  # the tallies keep their bounds (dlrhit_gym.rl.normalization)
        own[rms.fixed] = False
        np.testing.assert_allclose(rms.mean[own], demos.observations.mean(axis=0)[own], rtol=1e-5, atol=1e-6)
        np.testing.assert_array_equal(rms.mean[rms.fixed], rms.low)
    else:
        assert rms.count == pytest.approx(len(demos) + 1e-4 + 1 + 128)  # and the first reset, the 128 steps
    cfg["demos"]["freeze_normalizer"] = "yes"
    with pytest.raises(ValueError, match="freeze_normalizer"):
        _train_with_demonstrations("FingerPress", tmp_path / "bad", 1)


def _press_sac_with_demonstrations():
    """One scripted FingerPress episode and a small SAC drawing half of every batch from it."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    import dlrhit_gym.envs  # noqa: F401
    from dlrhit_gym.rl.demos import DemoReplayBuffer, scripted_demonstrations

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

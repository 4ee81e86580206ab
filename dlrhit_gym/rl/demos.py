"""Demonstrations in SAC's training (``dlrhit-gym train TASK --demos scripted|DATASET_ID``; needs the rl
extra, a dataset also the data extra).

Three parts, each optional through ``agents/configs/<task>.toml``'s ``[demos]`` table:

* **symmetric sampling** (RLPD, Ball et al. 2023): the demonstrations stay in a buffer of their own, and a
  fixed ``fraction`` of every batch comes from them (:class:`DemoReplayBuffer`; :class:`DemoHerReplayBuffer`
  beside hindsight relabelling for the goal-conditioned HandReach);
* a **cloned warm start**: before the first environment step the actor is fitted to the demonstrated actions
  for ``warm_start_steps`` gradient steps (the observation normaliser first set from the demonstrations);
* a **behaviour-cloning term** in the actor loss, ``weight`` · max(1, mean |Q|) · |tanh(μ(s)) − a|² on a
  demonstration batch, annealed linearly to 0 over ``anneal_steps`` environment steps (as TD3+BC keeps the
  actor near the data, and scaled as TD3+BC scales it: against −Q, whose size grows with the returns);
* optionally (:data:`OPTIONAL_SETTINGS`) a **critic warm-up**: for the first ``critic_warmup_steps``
  environment steps the actor learns from the cloning term alone while the critics learn the returns (an
  untrained critic's action gradient is noise, and it pulls a cloned actor off the demonstrations, as in
  AWAC's and Cal-QL's offline phase), and **observation statistics frozen** at the demonstrations'
  (``freeze_normalizer``: a cloned actor sees what it was fitted on, not the exploration's), and **noise
  injected** into the recorded episodes (``action_noise``; DART, Laskey et al. 2017): the scripted
  controller's action plus Gaussian noise is executed and its own action is the label the actor is cloned
  to, so the demonstrations visit the states a clone's small errors lead to, labelled with the
  controller's corrections (with delta targets the errors add up along an episode, and in contact they
  become force).

The demonstrations are episodes of the scripted controller, recorded on the spot (``--demos scripted``), or a
Minari dataset of ``dlrhit-gym collect`` (``--demos dlrhit/finger-slide/scripted-v0``, found under
``MINARI_DATASETS_PATH``).  Transitions ending an episode by the time limit bootstrap; only terminations end
the return.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer

from ..envs.episodes import run_episode
from .extras import require
from .tasks import env_id

SETTINGS = ("episodes", "fraction", "warm_start_steps", "weight", "anneal_fraction")
"""The keys of a config's ``[demos]`` table (commented there; ``anneal_fraction``: of the run's steps); an
optional ``[demos.scripted]`` table sets attributes of the scripted controller that records them, an optional
``[demos.train]`` table the run's :data:`TRAIN_SETTINGS` with demonstrations (over the ``[train]`` table's)."""
TRAIN_SETTINGS = ("steps", "eval_every", "eval_episodes")
OPTIONAL_SETTINGS = {"critic_warmup_steps": 0, "freeze_normalizer": False, "action_noise": 0.0}
"""Keys a ``[demos]`` table may set, with their defaults: the environment steps over which the actor learns
from the cloning term alone, whether the observation statistics stay the demonstrations', and the standard
deviation of the noise added to the executed actions of scripted demonstrations (action units)."""


def non_negative(name: str, value) -> float:
    """``value`` as a float, or ValueError naming ``name`` where it is not a finite number >= 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return v


def unit_fraction(name: str, value) -> float:
    """``value`` as a float, or ValueError naming ``name`` where it is not in [0, 1]."""
    v = non_negative(name, value)
    if v > 1.0:
        raise ValueError(f"{name} must lie in [0, 1], got {value!r}")
    return v


@dataclass(frozen=True)
class Demonstrations:
    """Transitions (N, ...) of demonstrated episodes: observations, next observations, actions in the env's
    action space, rewards, and whether the transition ended the episode by termination."""

    observations: np.ndarray | dict[str, np.ndarray]
    next_observations: np.ndarray | dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    successes: float  # fraction of the episodes that succeeded
    labels: np.ndarray | None = None  # the demonstrator's own actions where noise was executed; None: ``actions``

    @property
    def cloning_targets(self) -> np.ndarray:
        """The actions the actor is cloned to: the demonstrator's (``labels``), else the executed ones."""
        return self.actions if self.labels is None else self.labels

    @classmethod
    def from_episodes(cls, episodes: list[dict]) -> Demonstrations:
        """From episodes as :meth:`dlrhit_gym.envs.episodes.Episode.columns` gives them (flat observations, or
        Dict observations as one array per key)."""
        if not episodes:
            raise ValueError("demonstrations need at least one episode")
        if isinstance(episodes[0]["observations"], dict):
            keys = list(episodes[0]["observations"])
            obs = [{k: np.asarray(ep["observations"][k], np.float32) for k in keys} for ep in episodes]
            observations = {k: np.concatenate([o[k][:-1] for o in obs]) for k in keys}
            next_observations = {k: np.concatenate([o[k][1:] for o in obs]) for k in keys}
        else:
            obs = [np.asarray(ep["observations"], np.float32) for ep in episodes]
            observations = np.concatenate([o[:-1] for o in obs])
            next_observations = np.concatenate([o[1:] for o in obs])
        return cls(
            observations=observations,
            next_observations=next_observations,
            actions=np.concatenate([np.asarray(ep["actions"], np.float32) for ep in episodes]),
            rewards=np.concatenate([np.asarray(ep["rewards"], np.float32) for ep in episodes]),
            terminations=np.concatenate([np.asarray(ep["terminations"], bool) for ep in episodes]),
            successes=float(np.mean([bool(ep["infos"]["is_success"][-1]) for ep in episodes])),
            labels=np.concatenate([np.asarray(ep["labels"], np.float32) for ep in episodes])
            if "labels" in episodes[0]
            else None,
        )

    def __len__(self) -> int:
        return len(self.actions)


class NoisyExecution:
    """A scripted controller whose actions are executed with Gaussian noise of standard deviation ``noise``
    (clipped to the action space), its own actions kept in ``labels`` (this episode's, from the last
    ``reset``)."""

    def __init__(self, policy, noise: float, space: gym.spaces.Box, rng: np.random.Generator):
        self.policy, self.noise, self.space, self.rng = policy, float(noise), space, rng
        self.labels: list[np.ndarray] = []

    def reset(self) -> None:
        self.policy.reset()
        self.labels = []

    def __call__(self, obs) -> np.ndarray:
        a = np.asarray(self.policy(obs), self.space.dtype)
        self.labels.append(a)
        noisy = a + self.rng.normal(0.0, self.noise, a.shape)
        return np.clip(noisy, self.space.low, self.space.high).astype(self.space.dtype)


def scripted_demonstrations(
    task: str,
    episodes: int,
    seed: int,
    env_kwargs: dict,
    policy_settings: dict | None = None,
    action_noise: float = 0.0,
) -> Demonstrations:
    """``episodes`` episodes (seeds ``seed``, ``seed + 1``, …) of ``task``'s scripted controller, its class
    attributes set from ``policy_settings`` (a config's ``[demos.scripted]`` table); with ``action_noise``
    > 0 its actions are executed with that noise (:class:`NoisyExecution`, seeded by ``seed``) and its own
    actions are the ``labels``."""
    action_noise = non_negative("action_noise", action_noise)
    import dlrhit_gym.envs  # noqa: F401

    from ..envs.scripted import scripted_policy

    env = gym.make(env_id(task), **env_kwargs)
    policy = scripted_policy(env)
    for name, value in (policy_settings or {}).items():
        if name.startswith("_") or not hasattr(type(policy), name):
            raise ValueError(f"[demos.scripted] sets {name!r}, not a setting of {type(policy).__name__}")
        setattr(policy, name, value)
    try:
        if action_noise == 0.0:
            return Demonstrations.from_episodes([_record(env, policy, seed + k) for k in range(episodes)])
        act = NoisyExecution(policy, action_noise, env.action_space, np.random.default_rng(seed))
        recorded = []
        for k in range(episodes):
            recorded.append(_record(env, act, seed + k))
            recorded[-1]["labels"] = act.labels
        return Demonstrations.from_episodes(recorded)
    finally:
        env.close()


def _record(env: gym.Env, policy, seed: int) -> dict:
    """One episode of ``policy``, its actions executed in the env's action dtype (as a dataset replays them)."""
    return run_episode(env, policy, seed, action_dtype=env.action_space.dtype).columns()


def dataset_demonstrations(dataset: str) -> Demonstrations:
    """The episodes of the Minari dataset ``dataset`` (an id under ``MINARI_DATASETS_PATH``)."""
    minari = require("minari", "data", "training from a Minari dataset")
    data = minari.load_dataset(dataset)
    episodes = [
        {
            "observations": ep.observations,
            "actions": ep.actions,
            "rewards": ep.rewards,
            "terminations": ep.terminations,
            "infos": {"is_success": np.asarray(ep.infos.get("is_success", [False]))},
        }
        for ep in data.iterate_episodes()
    ]
    return Demonstrations.from_episodes(episodes)


class _DemoSampling:
    """A replay buffer with the demonstrations beside it: ``demo_fraction`` of every batch is drawn from them
    (normalised like the rest when the env normalises observations), the others from the buffer itself."""

    def __init__(self, *args, demonstrations: Demonstrations, demo_fraction: float = 0.5, **kwargs):
        super().__init__(*args, **kwargs)
        self.demo_fraction = unit_fraction("demo_fraction", demo_fraction)
        d = demonstrations
        store = DictReplayBuffer if isinstance(d.observations, dict) else ReplayBuffer
        self.demos = store(len(d), self.observation_space, self.action_space, self.device, n_envs=1)

        def row(x, k):
            return {key: v[k : k + 1] for key, v in x.items()} if isinstance(x, dict) else x[k : k + 1]

        for k in range(len(d)):
            self.demos.add(
                row(d.observations, k),
                row(d.next_observations, k),
                d.actions[k : k + 1],
                d.rewards[k : k + 1],
                d.terminations[k : k + 1],
                [{}],
            )
        self.demo_targets = th.as_tensor(d.cloning_targets, device=self.device)

    def cloning_batch(self, batch_size: int | None, env=None):
        """Demonstrated transitions with the actions the actor is cloned to (``cloning_targets``):
        ``batch_size`` of them drawn as the buffer's own sampling draws them, or all (``None``)."""
        n = self.demos.size()
        inds = np.arange(n) if batch_size is None else np.random.randint(0, n, size=batch_size)  # noqa: NPY002 (SB3's own draw)
        return self.demos._get_samples(inds, env=env)._replace(actions=self.demo_targets[inds])

    def sample(self, batch_size: int, env=None):
        k = int(round(batch_size * self.demo_fraction))
        if k == 0:
            return super().sample(batch_size, env)
        demo = self.demos.sample(k, env)
        if k == batch_size:
            return demo
        own = super().sample(batch_size - k, env)
        return type(own)(*(_concatenate(a, b) for a, b in zip(own, demo, strict=True)))


def _concatenate(a, b):
    if a is None:
        return None
    return {k: th.cat([a[k], b[k]]) for k in a} if isinstance(a, dict) else th.cat([a, b])


class DemoReplayBuffer(_DemoSampling, ReplayBuffer):
    """SAC's replay buffer with the demonstrations beside it (:class:`_DemoSampling`)."""


class DemoHerReplayBuffer(_DemoSampling, HerReplayBuffer):
    """HER's replay buffer (goal-conditioned Dict observations: HandReach) with the demonstrations beside it:
    the agent's own episodes are relabelled with hindsight goals, the demonstrations (which reach their goals)
    are not."""


def unlink_demonstrations(model) -> None:
    """Let ``model`` (its buffer built) name SB3's own buffer class and keyword arguments: SB3 saves both in
    every ``model.zip``, and the demonstrations among the arguments made up nearly all of it (HandReach's
    1500 episodes: 130 MB).  A saved model then loads with SB3's buffer, without the demonstrations."""
    model.replay_buffer_class = HerReplayBuffer if isinstance(model.replay_buffer, HerReplayBuffer) else ReplayBuffer
    own = {k: v for k, v in model.replay_buffer_kwargs.items() if k not in ("demonstrations", "demo_fraction")}
    model.replay_buffer_kwargs = own


def _demo_action_loss(actor, batch):
    mean, _, _ = actor.get_action_dist_params(batch.observations)
    return ((mean.tanh() - batch.actions) ** 2).mean()


def warm_start(model, steps: int, batch_size: int) -> tuple[float, float]:
    """Fit ``model``'s actor to the demonstrated actions for ``steps`` gradient steps (the model's replay
    buffer a :class:`DemoReplayBuffer`); returns the mean squared action error before and after, on the
    whole demonstration set."""
    actor, buffer, env = model.actor, model.replay_buffer, model.get_vec_normalize_env()
    everything = buffer.cloning_batch(None, env)
    with th.no_grad():
        before = float(_demo_action_loss(actor, everything))
    for _ in range(steps):
        loss = _demo_action_loss(actor, buffer.cloning_batch(batch_size, env))
        actor.optimizer.zero_grad()
        loss.backward()
        actor.optimizer.step()
    with th.no_grad():
        after = float(_demo_action_loss(actor, everything))
    return before, after


def cloning_scale(model, batch) -> float:
    """max(1, mean |Q(s, tanh μ(s))|) over ``batch`` (the smaller of SAC's twin critics): TD3+BC's
    normalisation.  SAC's actor loss is −Q + α log π, so a cloning term of fixed weight would matter less the
    larger the returns; scaled by |Q| it keeps its share (TD3+BC: λ = 2.5 / mean |Q| on the Q term)."""
    with th.no_grad():
        mean, _, _ = model.actor.get_action_dist_params(batch.observations)
        q = th.cat(model.critic(batch.observations, mean.tanh()), dim=1).min(dim=1).values
    return max(1.0, float(q.abs().mean()))


def add_behaviour_cloning(
    model, weight: float, anneal_steps: float, batch_size: int, critic_warmup_steps: int = 0
) -> None:
    """Add ``weight`` · :func:`cloning_scale` · |tanh(μ(s)) − a|² on a demonstration batch to SAC's actor
    loss, the weight falling linearly to 0 at ``anneal_steps`` environment steps (``inf``: kept, as TD3+BC
    keeps it): the gradient is added to the actor's just before each of its optimiser steps (SAC computes the
    actor loss, calls ``backward``, then ``step``).  Before ``critic_warmup_steps`` environment steps SAC's
    own actor gradient is dropped first, so that the actor learns from the cloning term alone."""
    non_negative("critic_warmup_steps", critic_warmup_steps)
    if (weight <= 0 or anneal_steps <= 0) and critic_warmup_steps == 0:
        return
    actor = model.actor
    step = actor.optimizer.step

    def step_with_cloning(*args, **kwargs):
        if model.num_timesteps < critic_warmup_steps:
            actor.optimizer.zero_grad()
        w = weight * max(0.0, 1.0 - model.num_timesteps / anneal_steps) if anneal_steps > 0 else 0.0
        if w > 0:
            batch = model.replay_buffer.cloning_batch(batch_size, model.get_vec_normalize_env())
            (w * cloning_scale(model, batch) * _demo_action_loss(actor, batch)).backward()
        return step(*args, **kwargs)

    actor.optimizer.step = step_with_cloning


def settings(task: str, algo: str, cfg: dict) -> dict:
    """The ``[demos]`` table of ``task``'s config, checked, for ``algo`` (SAC, with HER where the config
    has it)."""
    if algo != "sac":
        raise ValueError(f"demos need SAC (with HER for HandReach); got {algo} on {task}")
    s = dict(cfg.get("demos", {}))
    given = set(s) - {"scripted", "train"}
    if not set(SETTINGS) <= given <= set(SETTINGS) | set(OPTIONAL_SETTINGS):
        raise ValueError(
            f"the [demos] table of {task}'s config must set {list(SETTINGS)} and may set "
            f"{list(OPTIONAL_SETTINGS)}, it sets {sorted(given)}"
        )
    s = {**OPTIONAL_SETTINGS, **s}
    non_negative("[demos] critic_warmup_steps", s["critic_warmup_steps"])
    non_negative("[demos] action_noise", s["action_noise"])
    if not isinstance(s["freeze_normalizer"], bool):
        raise ValueError(f"[demos] freeze_normalizer must be true or false, got {s['freeze_normalizer']!r}")
    if set(s.get("train", {})) - set(TRAIN_SETTINGS):
        raise ValueError(f"[demos.train] may set {list(TRAIN_SETTINGS)}, it sets {sorted(s['train'])}")
    unit_fraction("[demos] fraction", s["fraction"])
    if not float(s["anneal_fraction"]) >= 0.0:
        raise ValueError(f"[demos] anneal_fraction must be >= 0 (inf: kept), got {s['anneal_fraction']}")
    return s

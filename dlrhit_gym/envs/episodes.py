"""One seeded episode of a policy on a task: the loop that evaluation, dataset collection, the scripted
baselines' table and the demonstrations all run (:func:`run_episode`), and which ``info`` entries are numbers.

A policy is any callable ``obs → action``; one with a ``reset()`` (a scripted controller, an
:class:`~dlrhit_gym.rl.policies.Actor`) has it called after each env reset.  A leaf: numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np


@dataclass
class Episode:
    """What one episode saw: ``observations`` and ``infos`` from the reset on (T + 1 entries), ``actions`` as
    executed, ``rewards``, ``terminated`` and ``truncated`` per step (T), the motor work Σ|τ_m||Δθ| sampled at
    the policy rate [J], and the rendered ``frames`` where asked for."""

    seed: int
    observations: list = field(default_factory=list)
    actions: list = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    infos: list[dict] = field(default_factory=list)
    terminated: list[bool] = field(default_factory=list)
    truncated: list[bool] = field(default_factory=list)
    motor_work: float = 0.0
    frames: list[np.ndarray] = field(default_factory=list)

    @property
    def total_reward(self) -> float:
        return sum(self.rewards, 0.0)

    @property
    def success(self) -> bool:
        return bool(self.infos[-1].get("is_success", False))

    def __len__(self) -> int:
        return len(self.actions)

    def columns(self) -> dict:
        """The episode as Minari's episode buffers and :class:`~dlrhit_gym.rl.demos.Demonstrations` take it:
        ``observations`` (Dict observations as one list per key), ``actions``, ``rewards``, ``terminations``,
        ``truncations``, and ``infos`` as one list per key."""
        obs = self.observations
        if isinstance(obs[0], dict):  # Dict observations (HandReach): one list per key
            obs = {k: [o[k] for o in obs] for k in obs[0]}
        return {
            "observations": obs,
            "actions": self.actions,
            "rewards": self.rewards,
            "terminations": self.terminated,
            "truncations": self.truncated,
            "infos": {k: [i[k] for i in self.infos] for k in self.infos[0]},
        }


def run_episode(env: gym.Env, policy, seed: int, action_dtype=None, render: bool = False) -> Episode:
    """Reset ``env`` with ``seed``, then step ``policy``'s actions until the episode ends.

    ``action_dtype``: cast each action to it before the step (a dataset stores and replays that dtype);
    ``None`` executes the policy's output as it is.  ``render``: keep ``env.render()`` of every state."""
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    ep = Episode(seed=seed, observations=[obs], infos=[info])
    hand = env.unwrapped.hand
    theta = hand.motor_positions()
    if render:
        ep.frames.append(env.render())
    done = False
    while not done:
        action = policy(obs) if action_dtype is None else np.asarray(policy(obs), dtype=action_dtype)
        obs, reward, terminated, truncated, info = env.step(action)
        ep.observations.append(obs)
        ep.infos.append(info)
        ep.actions.append(action)
        ep.rewards.append(float(reward))
        ep.terminated.append(bool(terminated))
        ep.truncated.append(bool(truncated))
        done = terminated or truncated
        new = hand.motor_positions()
        ep.motor_work += float(np.sum(np.abs(hand.data.ctrl[hand.index.actuator]) * np.abs(new - theta)))
        theta = new
        if render:
            ep.frames.append(env.render())
    return ep


def is_numeric(value) -> bool:
    """Whether an ``info`` entry is a number or an array of numbers (booleans included; text is not)."""
    return np.asarray(value).dtype.kind in "biuf"


NOT_METRICS = {"tip_pos", "tip_force", "x_d", "stiffness", "TimeLimit.truncated", "episode", "terminal_observation"}
"""``info`` entries that are state, not a task metric."""


def episode_metrics(ep: Episode) -> dict[str, float]:
    """The task's metrics of an episode: the scalar numbers of its last step's ``info`` (booleans as 0/1), the
    magnitude of a signed ``force_error`` (its mean over episodes can cancel), and the motor work."""
    out = {k: float(v) for k, v in ep.infos[-1].items() if k not in NOT_METRICS and np.ndim(v) == 0 and is_numeric(v)}
    if "force_error" in out:
        out["abs_force_error"] = abs(out["force_error"])
    return {**out, "motor_work_j": ep.motor_work}

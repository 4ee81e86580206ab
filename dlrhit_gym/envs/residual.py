"""Residual actions on the scripted controller: ``a = clip(a_scripted + scale · a_policy, −1, 1)``.

Residual reinforcement learning (Johannink et al. 2019, arXiv 1812.03201; Silver et al. 2018,
arXiv 1812.06298): the policy learns a bounded correction to a frozen base controller instead of the
whole action, so a policy that outputs zero *is* the base controller and learning starts at its level.
Here the base is the task's scripted controller (:mod:`dlrhit_gym.envs.scripted`), which reads only the
observation; the wrapper appends the base's action to the observation, so that the policy sees what it
corrects.

========================  =============================================================================
action                    the env's action space; executed: clip(a_base + ``scale`` · a, −1, 1), or with
                          ``max_offset`` x_d at the base's plus an integrated offset (:class:`Residual`)
observation               the env's, then ``base_action`` (the scripted action of this observation,
                          the env's action size, in [−1, 1]), with ``max_offset`` then ``residual_offset``
                          (n × 3, the offset over ``max_offset``)
========================  =============================================================================

    env = ResidualAction(gym.make("DLRHit/FingerSlide-v0", level=2), scale=0.3, max_offset=0.02)
    env = ResidualAction(gym.make("DLRHit/FingerPress-v0", level=2), base_settings={"gain": 0.1})
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from .scripted import scripted_policy

RESIDUAL_FILE = "residual.json"  # beside a model trained on residual actions: {"scale", "max_offset", "base_settings"}


def _in_range(name: str, value, high: float, what: str) -> float:
    """``value`` as a float in (0, ``high``]; ValueError naming ``name`` and ``what`` is accepted otherwise."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and 0.0 < v <= high):
        raise ValueError(f"residual {name} must be {what}, got {value!r}")
    return v


def check_scale(scale) -> float:
    """``scale`` of the residual: a number in (0, 2] (ValueError otherwise)."""
    return _in_range("scale", scale, 2.0, "a number in (0, 2]")


def check_offset(max_offset) -> float | None:
    """``max_offset`` of the integrated x_d offset [m]: None (no integration) or a number in (0, 0.05]."""
    return None if max_offset is None else _in_range("max_offset", max_offset, 0.05, "None or a number in (0, 0.05] m")


class Residual:
    """The arithmetic and state of residual actions over a task env (``env``, a ``gym.make`` env): the scripted
    base controller and, with ``max_offset``, the integrated offset of x_d from the base's.

    Without ``max_offset`` the executed action is ``clip(a_base + scale · a, −1, 1)``: in "delta" target mode x_d
    lands within ``scale · max_target_step`` of where the base puts it.  With ``max_offset`` [m] the x_d
    components of ``a`` move an offset instead, ``o ← clip(o + scale · a · max_target_step, ±max_offset)``,
    and x_d goes to the base's x_d plus ``o`` (as far as one step allows): the policy can lag or lead the base
    by up to ``max_offset`` (a slower stroke, a firmer squeeze), and holding ``a = 0`` keeps the offset.  The
    stiffness and damping components add as without it.  ``base_settings`` (name → number) set the scripted
    controller's own parameters (:meth:`~dlrhit_gym.envs.scripted.ScriptedPolicy.configure`), e.g. the gentler
    force integrator ``{"gain": 0.1}`` that ``benchmarks/levels.py`` found on validation episodes."""

    def __init__(
        self, env: gym.Env, scale: float = 0.3, max_offset: float | None = None, base_settings: dict | None = None
    ):
        self.env = env.unwrapped
        self.scale, self.max_offset = check_scale(scale), check_offset(max_offset)
        self.base = scripted_policy(env).configure(base_settings)
        self.size = env.action_space.shape[0]
        self.extra = self.size + (3 * self.env.n if self.max_offset else 0)  # observed: base action (+ offset)
        self.reset()

    def reset(self) -> None:
        """At every env reset, before :meth:`observe` of its observation."""
        self.base.reset()
        self.offset = np.zeros((self.env.n, 3))
        self.base_action = np.zeros(self.size)

    def observe(self, obs: np.ndarray) -> np.ndarray:
        """The policy's observation of the env's ``obs``: ``obs``, the base's action (and the offset / max)."""
        self.base_action = np.asarray(self.base(obs), float)
        parts = [obs, self.base_action]
        if self.max_offset:
            parts.append((self.offset / self.max_offset).ravel())
        return np.concatenate(parts)

    def action(self, action) -> np.ndarray:
        """The env's action (float32) for the policy's ``action`` after :meth:`observe`."""
        a = np.clip(np.asarray(action, float), -1.0, 1.0)
        executed = np.clip(self.base_action + self.scale * a, -1.0, 1.0)
        if self.max_offset:
            env, per = self.env, self.env.action_per_finger
            blocks, base = a.reshape(env.n, per), self.base_action.reshape(env.n, per)
            step = self.scale * blocks[:, :3] * env.max_target_step
            self.offset = np.clip(self.offset + step, -self.max_offset, self.max_offset)
            x_d = env.target_from_action(base[:, :3]) + self.offset
            moved = np.any(self.offset != 0.0, axis=1, keepdims=True)  # else exactly the base's (no round trip)
            executed = executed.reshape(env.n, per)
            executed[:, :3] = np.where(moved, env.target_to_action(x_d), base[:, :3])
            executed = executed.ravel()
        return executed.astype(np.float32)


class ResidualAction(gym.Wrapper):
    """The policy's action is a correction to the scripted controller's (:class:`Residual`); the observation
    is the env's, then ``base_action`` (the scripted action) and with ``max_offset`` ``residual_offset``
    (the integrated x_d offset over ``max_offset``, per finger)."""

    def __init__(
        self, env: gym.Env, scale: float = 0.3, max_offset: float | None = None, base_settings: dict | None = None
    ):
        super().__init__(env)
        if not isinstance(env.observation_space, gym.spaces.Box):
            raise ValueError(f"residual actions need a Box observation, got {env.observation_space}")
        self.residual = Residual(env, scale, max_offset, base_settings)
        inner, extra = env.observation_space, self.residual.extra
        self.observation_space = gym.spaces.Box(
            np.concatenate([inner.low, -np.ones(extra)]),
            np.concatenate([inner.high, np.ones(extra)]),
            dtype=inner.dtype,
        )
        layout = dict(env.unwrapped.observation_layout)
        n0, size = inner.shape[0], self.residual.size
        layout["base_action"] = slice(n0, n0 + size)
        if self.residual.max_offset:
            layout["residual_offset"] = slice(n0 + size, n0 + extra)
        self.observation_layout = layout

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.residual.reset()
        return self.residual.observe(obs), info

    def step(self, action):
        a = np.asarray(action, float)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        obs, reward, terminated, truncated, info = self.env.step(self.residual.action(a))
        return self.residual.observe(obs), reward, terminated, truncated, info

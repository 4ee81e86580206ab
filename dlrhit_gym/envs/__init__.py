"""Gymnasium environments of the DLR/HIT Hand II under the paper's Cartesian impedance controller.

Importing this package registers the tasks::

    import gymnasium as gym
    import dlrhit_gym.envs  # noqa: F401  (``import dlrhit_gym`` does it too)
    env = gym.make("DLRHit/FingerPress-v0", impedance_mode="variable_kp")

==============================  =======  ========  ============================================  =========
id                              fingers  scene     task                                          steps
==============================  =======  ========  ============================================  =========
``DLRHit/FingerReach-v0``       index    free      fingertip to a random reachable point (2 mm)  50 (2 s)
``DLRHit/FingerPress-v0``       index    wall      press a tilted, shifted wall with F* ∈ [1,5] N  75 (3 s)
``DLRHit/FingerSlide-v0``       index    table     wipe 3–5 cm along the table holding 2 ± 0.3 N  100 (4 s)
``DLRHit/HandReach-v0``         all 5    free      15-D fingertip goal, sparse reward (HER)      50 (2 s)
``DLRHit/HandReachDense-v0``    all 5    free      the same with the dense reward −‖Δ‖           50 (2 s)
``DLRHit/HandGrasp-v0``         all 5    table     grasp, support drops, push; hold 1 s          90 (3.6 s)
``DLRHit/HandTurn-v0``          3        roller    turn a roller 90–180° by finger gaiting       150 (6 s)
==============================  =======  ========  ============================================  =========

The action/observation layout shared by all tasks is documented in :mod:`dlrhit_gym.envs.base`; each
task class documents its goal, reward and success.  Episode lengths are Gymnasium ``TimeLimit``\\ s at the
default ``policy_hz=25``; with another ``policy_hz`` pass ``max_episode_steps=round(seconds * policy_hz)``.
"""

from __future__ import annotations

import importlib

from gymnasium.envs.registration import register, registry

from .base import CONTROLS, IMPEDANCE_MODES, POLICY_HZ, TARGET_MODES, DLRHitEnv
from .randomization import RANDOMIZATION, SENSOR_RANDOMIZATION
from .vector import DLRHitVectorEnv, vector_entry_point

_TASKS: dict[str, tuple[str, dict]] = {
    "DLRHit/FingerReach-v0": ("dlrhit_gym.envs.finger_reach:FingerReachEnv", {}),
    "DLRHit/FingerPress-v0": ("dlrhit_gym.envs.finger_press:FingerPressEnv", {}),
    "DLRHit/FingerSlide-v0": ("dlrhit_gym.envs.finger_slide:FingerSlideEnv", {}),
    "DLRHit/HandReach-v0": ("dlrhit_gym.envs.hand_reach:HandReachEnv", {"reward_type": "sparse"}),
    "DLRHit/HandReachDense-v0": ("dlrhit_gym.envs.hand_reach:HandReachEnv", {"reward_type": "dense"}),
    "DLRHit/HandGrasp-v0": ("dlrhit_gym.envs.hand_grasp:HandGraspEnv", {}),
    "DLRHit/HandTurn-v0": ("dlrhit_gym.envs.hand_turn:HandTurnEnv", {}),
}


def _episode_steps(entry_point: str) -> int:
    """``max_episode_steps`` at the default ``policy_hz``: from the task class's ``episode_seconds``."""
    module, name = entry_point.split(":")
    return round(getattr(importlib.import_module(module), name).episode_seconds * POLICY_HZ)


ENV_IDS: dict[str, tuple[str, int, dict]] = {i: (ep, _episode_steps(ep), kw) for i, (ep, kw) in _TASKS.items()}
"""id → (entry point, max_episode_steps at the default policy_hz, default kwargs)."""


def env_class(env_id: str) -> type[DLRHitEnv]:
    """The task class behind a registered id (its entry point)."""
    module, name = ENV_IDS[env_id][0].split(":")
    return getattr(importlib.import_module(module), name)


def _register() -> None:
    for env_id, (entry_point, steps, kwargs) in ENV_IDS.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=entry_point,
                vector_entry_point=vector_entry_point(env_id),
                max_episode_steps=steps,
                kwargs=dict(kwargs),
            )


_register()

__all__ = [
    "CONTROLS",
    "ENV_IDS",
    "IMPEDANCE_MODES",
    "RANDOMIZATION",
    "SENSOR_RANDOMIZATION",
    "TARGET_MODES",
    "DLRHitEnv",
    "DLRHitVectorEnv",
    "env_class",
]

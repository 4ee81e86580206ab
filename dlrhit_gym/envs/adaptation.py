"""The adaptation levels' contact properties (``level=3`` of FingerPress and FingerSlide): drawn per episode,
never observed, reported in ``info["task_params"]`` for evaluation only.

A task declares each property as a range constant (``surface_stiffness``, ``surface_friction``); (0, 0) leaves
it at the task's nominal (rigid, the task's friction).  The ranges are checked when the env is built against
the physically safe ones (:class:`~dlrhit_gym.sim.params.SurfaceMount`, :data:`SAFE_FRICTION`): a property
outside them cannot be drawn."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..sim.params import HandParams, SurfaceMount

SAFE_FRICTION = (0.02, 1.0)
"""Sliding friction coefficients a drawn table may have [E]: dry contacts of lacquered wood, glass, metal and
rubber-free plastics lie within it; above 1 the fingertip sticks and the finger's springs wind up."""


def _off(value: tuple[float, float]) -> bool:
    return tuple(value) == (0.0, 0.0)


def check_property_range(name: str, value: tuple[float, float], safe: tuple[float, float], unit: str) -> None:
    """ValueError unless ``value`` is (0, 0) (off) or lies within ``safe``."""
    if _off(value):
        return
    lo, hi = value
    if not safe[0] <= lo <= hi <= safe[1]:
        raise ValueError(
            f"{name} must lie within the physically safe range [{safe[0]:g}, {safe[1]:g}] {unit} "
            f"(or be (0, 0): off), got {tuple(value)!r}"
        )


def spring_mounted(params: HandParams, stiffness: tuple[float, float]) -> HandParams:
    """``params`` with the scene's surface on a spring (:class:`SurfaceMount`) when ``stiffness`` is a range
    [N/m] (checked against the mount's safe range), unchanged when it is (0, 0)."""
    if _off(stiffness):
        return params
    mount = params.mount or SurfaceMount()
    check_property_range("surface_stiffness", stiffness, mount.safe_stiffness, "N/m")
    return dataclasses.replace(params, mount=dataclasses.replace(mount, stiffness=float(np.sqrt(np.prod(stiffness)))))


def draw_log_uniform(rng: np.random.Generator, value: tuple[float, float]) -> float:
    """A draw log-uniform in ``value`` (low, high > 0)."""
    lo, hi = value
    return float(np.clip(np.exp(rng.uniform(np.log(lo), np.log(hi))), lo, hi))  # exp(log) rounds


def is_on(value: tuple[float, float]) -> bool:
    """Whether a property range is drawn (not (0, 0))."""
    return not _off(value)

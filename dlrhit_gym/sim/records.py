"""What a run of :class:`~dlrhit_gym.Hand` returns or raises: its per-tick :class:`Trace`, the
:class:`ContactSamples` of :meth:`~dlrhit_gym.Hand.run_sampled`, the :class:`RunRecord` of
:meth:`~dlrhit_gym.Hand.recording`, the scene's :class:`Surface` and :class:`SimulationUnstable`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np


class SimulationUnstable(RuntimeError):
    """The simulation diverged; the hand must be reset.  ``reason`` says how."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class Surface:
    """A planar contact surface: a point on it and its unit normal toward the fingers (world frame)."""

    point: np.ndarray
    normal: np.ndarray


@dataclass(frozen=True)
class Trace:
    """Per-tick record of :meth:`Hand.run` (``record=True``), sampled at each control tick before its
    physics step (so sensor values, commands and true state belong together); motor arrays are (T, n, 3)."""

    time: np.ndarray  # (T,) s
    tip: np.ndarray  # (T, n, 3) true fingertip pad
    tip_theta: np.ndarray  # (T, n, 3) the controller's x(q̄(θ)) from encoder readings
    target: np.ndarray  # (T, n, 3) filtered x_d
    velocity: np.ndarray  # true motor velocity
    velocity_estimate: np.ndarray
    viscous_estimate: np.ndarray
    coulomb_estimate: np.ndarray
    motor_torque: np.ndarray  # τ_m applied from this tick to the next
    joint_torque: np.ndarray  # torque-sensor readings
    encoder: np.ndarray  # encoder readings


class RunRecord(NamedTuple):
    """One run of the Hand inside :meth:`Hand.recording`: the state it started from and its per-tick trace."""

    start: mujoco.MjData  # a copy of the data at the start of the run
    trace: Trace


class ContactSamples(NamedTuple):
    """TRUE fingertip contact forces sampled by :meth:`Hand.run_sampled` at the end of evenly spaced ticks,
    and what the sensors read at the same ticks (for estimates a robot could make:
    :meth:`Hand.sampled_force_estimates`)."""

    force: np.ndarray  # (S, n, 3) [N], world frame, acting on the finger
    tip: np.ndarray  # (S, n, 3) [m] fingertip pad site
    tip_theta: np.ndarray  # (S, n, 3) [m] the controller's fingertip x(q̄(θ)) from the encoders
    encoder: np.ndarray  # (S, n, 3) [rad] encoder readings
    joint_torque: np.ndarray  # (S, n, 3) [N·m] torque-sensor readings τ_s
    force_estimate: np.ndarray  # (S, n, 3) [N] the contact force estimated from these readings (the run's normals)

"""The three action spaces of the envs, one class each (as robosuite's controller parts): how many action
components a finger has, how an action in [−1, 1] becomes a command of the :class:`~dlrhit_gym.Hand`
(:meth:`apply`, with no call back into the env: each control holds what it needs, the impedance control its
:class:`ImpedanceActionMap`), and what the observation reports of that command (:meth:`command_obs`, with its
bounds).

=================  ===========  ===================================================================
``control``        per finger   command
=================  ===========  ===================================================================
"impedance"        3 / 6 / 9    x_d (+ K_x diagonal, + ξ): the paper's Cartesian impedance law (22)
"joint_position"   3            θ_d = L q_d, PD on the motors with gravity compensation
"motor_torque"     3            τ_m = a · torque limit, straight to the motors
=================  ===========  ===================================================================

The mapping of each component is documented in :mod:`dlrhit_gym.envs.base`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sim.arrays import diagonal_matrices
from ..sim.kinematics import L_INV
from ..sim.params import COUPLING

POSITION_BOUND = 1.0  # m: every position in the observation lies within ±1 m of the world origin


@dataclass(frozen=True)
class ImpedanceActionMap:
    """The documented mapping of impedance action components ∈ [−1, 1] (:mod:`dlrhit_gym.envs.base`): x_d
    moved by up to ``max_target_step`` ("delta") or placed in the reachable box ("absolute"), K_x on a log
    scale over ``stiffness_range``, ξ linearly over ``damping_range``; and the inverses, which the scripted
    policies use to say what they want."""

    target_mode: str
    max_target_step: float
    box_lo: np.ndarray
    box_hi: np.ndarray
    stiffness_range: tuple[float, float]
    damping_range: tuple[float, float]

    def stiffness_from_action(self, a: np.ndarray) -> np.ndarray:
        """K [N/m] of action components ``a`` ∈ [−1, 1] (log scale onto ``stiffness_range``)."""
        lo, hi = self.stiffness_range
        return lo * (hi / lo) ** ((np.asarray(a, float) + 1.0) / 2.0)

    def stiffness_to_action(self, k) -> np.ndarray:
        """Inverse of :meth:`stiffness_from_action` (values outside the range map outside [−1, 1])."""
        lo, hi = self.stiffness_range
        return 2.0 * np.log(np.asarray(k, float) / lo) / np.log(hi / lo) - 1.0

    def damping_from_action(self, a: np.ndarray) -> np.ndarray:
        lo, hi = self.damping_range
        return lo + (np.asarray(a, float) + 1.0) / 2.0 * (hi - lo)

    def damping_to_action(self, xi) -> np.ndarray:
        lo, hi = self.damping_range
        return 2.0 * (np.asarray(xi, float) - lo) / (hi - lo) - 1.0

    def target_from_action(self, a: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        """x_d (n,3) that the target components ``a`` (n,3) command from the current ``x_d`` (clipped to the box)."""
        a = np.asarray(a, float)
        if self.target_mode == "delta":
            x = x_d + a * self.max_target_step
        else:
            x = self.box_lo + (a + 1.0) / 2.0 * (self.box_hi - self.box_lo)
        return np.minimum(np.maximum(x, self.box_lo), self.box_hi)

    def target_to_action(self, x_d, current: np.ndarray) -> np.ndarray:
        """Target components (n,3) in [−1, 1] that move x_d from ``current`` toward ``x_d`` (n,3) as far as one
        step allows."""
        x_d = np.asarray(x_d, float)
        if self.target_mode == "delta":
            return np.clip((x_d - current) / self.max_target_step, -1.0, 1.0)
        return np.clip(2.0 * (x_d - self.box_lo) / (self.box_hi - self.box_lo) - 1.0, -1.0, 1.0)


class Control:
    """Base: the command the env reports (``x_d``, ``stiffness``, ``damping_ratio``), set at each reset; a
    control that does not change it keeps the reset's."""

    def reset(self, x_d: np.ndarray, stiffness: np.ndarray, damping_ratio: np.ndarray) -> None:
        self.x_d, self.stiffness, self.damping_ratio = x_d, stiffness, damping_ratio


class ImpedanceControl(Control):
    """x_d (and, by ``impedance_mode``, K_x and ξ) of its :class:`ImpedanceActionMap` through
    :meth:`Hand.set_target`."""

    name = "impedance"

    def __init__(self, env):
        self.hand, self.map, self.mode = env.hand, env.action_map, env.impedance_mode
        # "linear": x_d ramps over the whole env step (Hand.set_target's ramp of env.dt, in control ticks)
        self.ramp_ticks = env.ticks_per_step if env.target_interpolation == "linear" else 0
        self.size = {"fixed": 3, "variable_kp": 6, "variable": 9}[self.mode]
        self.command_bounds = [(-POSITION_BOUND, POSITION_BOUND)] * 3 + [(-10.0, 10.0)] * 3 + [(0.0, 10.0)] * 3

    def reset(self, x_d: np.ndarray, stiffness: np.ndarray, damping_ratio: np.ndarray) -> None:
        """Hold where the hand rests (the env's reset command); K as an action, for the observation."""
        super().reset(x_d, stiffness, damping_ratio)
        self._k_action = self.map.stiffness_to_action(stiffness)

    def apply(self, a: np.ndarray) -> None:
        """The command of the action ``a`` (n, size), checked and clipped to [−1, 1] by the env: its x_d, K_x and
        ξ are finite, in the box and positive by construction, so they go to the Hand without its checks
        (``Hand._command_impedance``; a policy explores the whole gain box: no stability warning per step, a
        diverging episode is truncated)."""
        self.x_d = self.map.target_from_action(a[:, :3], self.x_d)
        if self.mode == "fixed":  # K and ξ stay as set at reset
            self.hand._command_impedance(self.x_d, ramp_ticks=self.ramp_ticks)
            return
        self.stiffness = self.map.stiffness_from_action(a[:, 3:6])
        self._k_action = self.map.stiffness_to_action(self.stiffness)
        if self.mode == "variable":
            self.damping_ratio = self.map.damping_from_action(a[:, 6:9])
        K = diagonal_matrices(self.stiffness)
        self.hand._command_impedance(self.x_d, K, self.damping_ratio, self.ramp_ticks)

    def command_obs(self) -> np.ndarray:
        return np.concatenate([self.x_d, self._k_action, self.damping_ratio], axis=1)


class JointPositionControl(Control):
    """q_d moved ("delta") or placed ("absolute") within the joint limits; θ_d = L q_d to a motor PD."""

    name = "joint_position"
    size = 3

    def __init__(self, env):
        self.hand, self.delta = env.hand, env.target_mode == "delta"
        self.q_lo, self.q_hi, self.max_joint_step = env.q_lo, env.q_hi, env.max_joint_step
        self.kp, self.kd = np.full((env.n, 3), env.joint_kp), np.full((env.n, 3), env.joint_kd)
        self.command_bounds = [(-10.0, 10.0)] * 3

    def reset(self, x_d: np.ndarray, stiffness: np.ndarray, damping_ratio: np.ndarray) -> None:
        super().reset(x_d, stiffness, damping_ratio)
        theta = self.hand.encoder_positions()
        self.q_cmd = np.clip(theta @ L_INV.T, self.q_lo, self.q_hi)  # q = L⁻¹ θ from the encoders
        self.command = theta

    def apply(self, a: np.ndarray) -> None:
        if self.delta:
            q = self.q_cmd + a * self.max_joint_step
        else:
            q = self.q_lo + (a + 1.0) / 2.0 * (self.q_hi - self.q_lo)
        self.q_cmd = np.clip(q, self.q_lo, self.q_hi)
        self.command = self.q_cmd @ COUPLING.T
        self.hand.set_motor_position_target(self.command, self.kp, self.kd)

    def command_obs(self) -> np.ndarray:
        return self.command


class MotorTorqueControl(Control):
    """τ_m = a · (motor torque limit) through :meth:`Hand.set_motor_torque`."""

    name = "motor_torque"
    size = 3

    def __init__(self, env):
        self.hand, self.n, self.torque_limit = env.hand, env.n, env.torque_limit
        self.command_bounds = [(-x, x) for x in env.torque_limit]

    def reset(self, x_d: np.ndarray, stiffness: np.ndarray, damping_ratio: np.ndarray) -> None:
        super().reset(x_d, stiffness, damping_ratio)
        self.command = np.zeros((self.n, 3))

    def apply(self, a: np.ndarray) -> None:
        self.command = a * self.torque_limit
        self.hand.set_motor_torque(self.command)

    def command_obs(self) -> np.ndarray:
        return self.command


CONTROL_CLASSES = {c.name: c for c in (ImpedanceControl, JointPositionControl, MotorTorqueControl)}
CONTROLS = tuple(CONTROL_CLASSES)


def make_control(env):
    """The control of ``env.control`` bound to ``env``."""
    return CONTROL_CLASSES[env.control](env)

"""The three action spaces of the envs, one class each (as robosuite's controller parts): how many action
components a finger has, how an action in [−1, 1] becomes a command of the :class:`~dlrhit_gym.Hand`
(:meth:`apply`), and what the observation reports of that command (:meth:`command_obs`, with its bounds).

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

import warnings

import numpy as np

from ..kinematics import L_INV
from ..params import COUPLING
from ..stability import StabilityWarning

POSITION_BOUND = 1.0  # m: every position in the observation lies within ±1 m of the world origin


class ImpedanceControl:
    """x_d (and, by ``impedance_mode``, K_x and ξ) through :meth:`Hand.set_target`."""

    name = "impedance"

    def __init__(self, env):
        self.env = env
        self.size = {"fixed": 3, "variable_kp": 6, "variable": 9}[env.impedance_mode]
        self.command_bounds = [(-POSITION_BOUND, POSITION_BOUND)] * 3 + [(-10.0, 10.0)] * 3 + [(0.0, 10.0)] * 3

    def reset(self) -> None:
        """Hold where the hand rests (the env's reset command); K as an action, for the observation."""
        self._k_action = self.env.stiffness_to_action(self.env._K)

    def apply(self, a: np.ndarray) -> None:
        env, h = self.env, self.env.hand
        env._x_d = env.target_from_action(a[:, :3])
        ramp = env.dt if env.target_interpolation == "linear" else 0.0
        if env.impedance_mode == "fixed":  # K and ξ stay as set at reset (skips the SPD check)
            h.set_target(env._x_d, ramp=ramp)
            return
        env._K = env.stiffness_from_action(a[:, 3:6])
        self._k_action = env.stiffness_to_action(env._K)
        if env.impedance_mode == "variable":
            env._xi = env.damping_from_action(a[:, 6:9])
        with warnings.catch_warnings():  # a policy explores the whole gain box (stability.check_gain_ranges)
            warnings.simplefilter("ignore", StabilityWarning)
            h.set_target(env._x_d, stiffness=env._K, damping_ratio=env._xi, ramp=ramp)

    def command_obs(self) -> np.ndarray:
        env = self.env
        return np.concatenate([env._x_d, self._k_action, env._xi], axis=1)


class JointPositionControl:
    """q_d moved ("delta") or placed ("absolute") within the joint limits; θ_d = L q_d to a motor PD."""

    name = "joint_position"
    size = 3

    def __init__(self, env):
        self.env = env
        self.command_bounds = [(-10.0, 10.0)] * 3

    def reset(self) -> None:
        env = self.env
        theta = env.hand.encoder_positions()
        self.q_cmd = np.clip(theta @ L_INV.T, env.q_lo, env.q_hi)  # q = L⁻¹ θ from the encoders
        self.command = theta

    def apply(self, a: np.ndarray) -> None:
        env = self.env
        if env.target_mode == "delta":
            q = self.q_cmd + a * env.max_joint_step
        else:
            q = env.q_lo + (a + 1.0) / 2.0 * (env.q_hi - env.q_lo)
        self.q_cmd = np.clip(q, env.q_lo, env.q_hi)
        self.command = self.q_cmd @ COUPLING.T
        n = env.n
        env.hand.set_motor_position_target(self.command, np.full((n, 3), env.joint_kp), np.full((n, 3), env.joint_kd))

    def command_obs(self) -> np.ndarray:
        return self.command


class MotorTorqueControl:
    """τ_m = a · (motor torque limit) through :meth:`Hand.set_motor_torque`."""

    name = "motor_torque"
    size = 3

    def __init__(self, env):
        self.env = env
        self.command_bounds = [(-x, x) for x in env.torque_limit]

    def reset(self) -> None:
        self.command = np.zeros((self.env.n, 3))

    def apply(self, a: np.ndarray) -> None:
        self.command = a * self.env.torque_limit
        self.env.hand.set_motor_torque(self.command)

    def command_obs(self) -> np.ndarray:
        return self.command


CONTROL_CLASSES = {c.name: c for c in (ImpedanceControl, JointPositionControl, MotorTorqueControl)}
CONTROLS = tuple(CONTROL_CLASSES)


def make_control(env):
    """The control of ``env.control`` bound to ``env``."""
    return CONTROL_CLASSES[env.control](env)

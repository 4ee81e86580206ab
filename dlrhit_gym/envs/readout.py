"""What a DLR/HIT Hand II env reports at each step: its observation (the layout is documented in
:mod:`dlrhit_gym.envs.base`), its ``info`` and its rendered frames, assembled from the hand, the control and the
task's hooks.  A mixin of :class:`~dlrhit_gym.envs.base.DLRHitEnv`, which steps and resets; this part only reads."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from ..sim.arrays import all_finite
from ..sim.contacts import contact_forces
from ..sim.hand import SimulationUnstable
from .rendering import command_overlay


class EnvReadout:
    """Observation, info and rendering of :class:`~dlrhit_gym.envs.base.DLRHitEnv` (see there for the attributes
    they read)."""

    def true_tip_forces(self) -> np.ndarray:
        """TRUE net contact force on each fingertip (n,3) [N] (:meth:`Hand.tip_force`)."""
        return self.hand.tip_force()

    def contact_forces(self, geoms) -> np.ndarray:
        """Net contact force (k,3) [N, world] on each geom of ``geoms`` from all its contacts."""
        return contact_forces(self.model, self.data, geoms)

    def _get_obs(self) -> np.ndarray:
        """Per finger what the hand senses and its command, then the task's extras, then (``privileged``)
        the true state: flattened in the order of :attr:`observation_layout`."""
        h = self.hand
        fingers = np.concatenate([h.readings(), self.controller.command_obs()], axis=1)
        parts = [fingers.ravel(), *self._task_values(self._task_observation(), self._task_names)]
        if self.privileged:
            parts.append(np.concatenate([h.tip_position(), self._forces], axis=1).ravel())
            parts += self._task_values(self._task_privileged_observation(), self._privileged_names)
        obs = np.concatenate(parts)
        if not all_finite(obs):
            raise SimulationUnstable("non-finite sensor readings")
        # the bounds are generous physical limits; clipping only acts on a state about to diverge
        return np.minimum(np.maximum(obs, self.obs_low), self.obs_high)

    @staticmethod
    def _task_values(named: dict[str, tuple], names: tuple[str, ...]) -> list[np.ndarray]:
        if tuple(named) != names:
            raise RuntimeError(f"the task's observation parts changed: {tuple(named)} != {names}")
        return [np.ravel(v) for v, _, _ in named.values()]

    def _info(self, task_info: dict, finite: bool = True) -> dict:
        info = {
            "tip_pos": self.hand.tip_position(),
            "tip_force": self._forces.copy(),
            "x_d": np.array(self.controller.x_d, float),
            "stiffness": np.array(self.controller.stiffness, float),
            "damping_ratio": np.array(self.controller.damping_ratio, float),
        }
        if not finite:
            for k in ("tip_pos", "tip_force"):
                if not np.all(np.isfinite(info[k])):
                    info[k] = np.nan_to_num(info[k], nan=0.0, posinf=0.0, neginf=0.0)
        info.update(task_info)
        if self._fault_schedule is not None:
            info.update(self._fault_schedule.info())
        info["is_success"] = bool(info.get("is_success", False))
        return info

    @property
    def time(self) -> float:
        """Simulated seconds since reset."""
        return self._steps * self.dt

    # ------------------------------------------------------------------ rendering (envs/rendering.py)
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        shapes = self.command_shapes() if self.show_command else []
        return self._renderer.render(self.render_markers(), shapes)

    def command_shapes(self) -> list:
        """What ``show_command`` draws (:func:`~dlrhit_gym.envs.rendering.command_overlay`): x_d, K_x, and the
        true and sensed contact forces of each finger."""
        impedance = self.control == "impedance"
        x_d = np.asarray(self.controller.x_d, float) if impedance else None
        k = np.asarray(self.controller.stiffness, float) if impedance else None
        return command_overlay(self.hand.tip_position(), x_d, k, self.true_tip_forces(), self.force_estimates())

    def render_markers(self) -> list[tuple[np.ndarray, tuple[float, float, float, float]]]:
        """Goal markers drawn into rendered frames: (position [m], rgba) pairs (none by default)."""
        return []

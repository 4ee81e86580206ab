"""Domain randomisation (``randomize=True``): per episode the task's nominal model is restored, then the
plant's transmission stiffness, motor friction, link masses and contact friction are scaled and the
torque-sensor noise factor drawn, within :data:`RANDOMIZATION`, and the torque sensors' gain errors and
offsets and the sensing-to-actuation latency within :data:`SENSOR_RANDOMIZATION`.  The controller keeps
its nominal model, as on a real robot."""

from __future__ import annotations

import mujoco
import numpy as np

# Domain randomisation (``randomize=True``): multiplicative factors drawn uniformly per episode.  Every
# range is an estimate [E] — no identification data of the real hand is public; they cover the spread of
# the estimates in params.py.  The controller keeps its nominal model (hand.params), as on a real robot.
RANDOMIZATION: dict[str, tuple[float, float]] = {
    "transmission_stiffness": (0.8, 1.2),  # K of each elastic transmission (plant)
    "motor_coulomb": (0.5, 1.5),  # α, dry friction of each motor
    "motor_viscous": (0.5, 1.5),  # β, viscous friction of each motor
    "link_mass": (0.85, 1.15),  # mass and inertia of each link body
    "torque_noise": (0.5, 2.0),  # standard deviation of the joint torque sensors
    "contact_friction": (0.7, 1.3),  # sliding friction of fingertips, surface and objects
}
SENSOR_RANDOMIZATION: dict[str, tuple[float, float]] = {
    "torque_gain_error": (-0.03, 0.03),  # relative gain error of each torque sensor (strain-gauge calibration)
    "torque_offset": (-0.005, 0.005),  # N·m, bias of each torque sensor (2.5 σ of its noise; a drift of 0.4 %
    # of the 1.2 N·m range)
    "latency_ticks": (0, 1),  # control ticks from sensing to actuation, an integer drawn from the range
}
"""Sensor errors of ``randomize=True`` [E], drawn per episode (per sensor for gain and offset), additive: the
nominal values are those of ``params.sensors``."""

MODEL_FIELDS = (
    "tendon_stiffness",
    "dof_frictionloss",
    "dof_damping",
    "body_mass",
    "body_inertia",
    "geom_friction",
    "geom_size",
    "geom_rbound",
    "geom_aabb",
    "body_gravcomp",
    "geom_contype",
    "geom_conaffinity",
    "geom_rgba",
)
"""The model arrays that randomisation or a task's reset change, restored at every reset."""


class ModelRandomizer:
    """Snapshot of the nominal ``model`` (take it after the task's one-time setup); :meth:`restore` and
    :meth:`randomize` per episode.  ``index``: the :class:`~dlrhit_gym.sim.model.HandIndex` of the hand."""

    def __init__(self, model: mujoco.MjModel, index):
        self.model, self.index = model, index
        self._nominal = {k: getattr(model, k).copy() for k in MODEL_FIELDS}
        geoms = list(index.tip_geom)  # sliding friction varies on fingertips, surface and objects
        for name in ("surface", "object_sphere", "object_cylinder", "object_box"):
            gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
            if gid >= 0:
                geoms.append(gid)
        self._friction_geoms = np.array(geoms, int)

    def restore(self) -> None:
        for k, v in self._nominal.items():
            getattr(self.model, k)[:] = v

    def randomize(self, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Scale the (restored) model in place; returns the factors drawn, by name of :data:`RANDOMIZATION`."""
        m, ix, R = self.model, self.index, RANDOMIZATION
        draw = {}
        draw["transmission_stiffness"] = rng.uniform(*R["transmission_stiffness"], size=ix.tendon.shape)
        m.tendon_stiffness[ix.tendon] *= draw["transmission_stiffness"]
        draw["motor_coulomb"] = rng.uniform(*R["motor_coulomb"], size=ix.motor_dof.shape)
        m.dof_frictionloss[ix.motor_dof] *= draw["motor_coulomb"]
        draw["motor_viscous"] = rng.uniform(*R["motor_viscous"], size=ix.motor_dof.shape)
        m.dof_damping[ix.motor_dof] *= draw["motor_viscous"]
        draw["link_mass"] = rng.uniform(*R["link_mass"], size=ix.link_body.shape)
        m.body_mass[ix.link_body] *= draw["link_mass"]
        m.body_inertia[ix.link_body] *= draw["link_mass"][..., None]
        draw["contact_friction"] = rng.uniform(*R["contact_friction"], size=1)
        m.geom_friction[self._friction_geoms, 0] *= draw["contact_friction"][0]
        draw["torque_noise"] = rng.uniform(*R["torque_noise"], size=1)
        S = SENSOR_RANDOMIZATION
        draw["torque_gain_error"] = rng.uniform(*S["torque_gain_error"], size=ix.motor_dof.shape)
        draw["torque_offset"] = rng.uniform(*S["torque_offset"], size=ix.motor_dof.shape)
        lo, hi = S["latency_ticks"]
        draw["latency_ticks"] = rng.integers(lo, hi + 1, size=1)
        return draw

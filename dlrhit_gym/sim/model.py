"""Builds a scene's ``MjModel`` from :class:`~dlrhit_gym.sim.params.HandParams` for a subset of fingers, and maps
indices.

The plant knows nothing of the controller: this module only writes the drive-train parameters of
:class:`~dlrhit_gym.sim.params.DriveParams` and the contact parameters of
:class:`~dlrhit_gym.sim.params.ContactParams` into the model and records where each finger's joints,
motors, actuators, sites and geoms live.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .mjcf import LINK_JOINTS, MOTORS, SCENES, hand_xml, scene_xml
from .params import CONTACT_PRIORITY, FINGERS, HandParams


def validate_fingers(fingers) -> tuple[str, ...]:
    """Check a finger subset; returns it in model order."""
    if isinstance(fingers, str):
        fingers = (fingers,)
    try:
        names = tuple(fingers)
    except TypeError:
        raise ValueError(f"fingers must be a sequence of names from {FINGERS}, got {fingers!r}") from None
    bad = [f for f in names if f not in FINGERS]
    if bad or not names or len(set(names)) != len(names):
        raise ValueError(f"fingers must be a non-empty subset of {FINGERS} without repeats, got {fingers!r}")
    return tuple(f for f in FINGERS if f in names)


def _remove_finger(spec: mujoco.MjSpec, f: str) -> None:
    for sensor in list(spec.sensors):
        if sensor.name.startswith(f + "_"):
            spec.delete(sensor)
    for group in (spec.actuators, spec.equalities, spec.tendons, spec.excludes):
        for element in list(group):
            if element.name.startswith(f + "_"):
                spec.delete(element)
    spec.delete(spec.body(f"{f}_proximal"))
    for mot in MOTORS:
        spec.delete(spec.body(f"{f}_rotor_{mot}"))
    if f == "thumb":
        spec.delete(spec.geom("thumb_mount"))


def load_model(scene: str, fingers: tuple[str, ...], params: HandParams) -> mujoco.MjModel:
    """Compile ``scene`` generated from ``params`` (:mod:`dlrhit_gym.sim.mjcf`, the same text as ``assets/`` for
    the default parameters) with only ``fingers``; the drive and contact parameters are then written in
    exactly (the XML carries them to 9 digits).  Every override of ``params`` (geometry, layout, drive,
    contacts) so reaches the plant, and the controller reads its kinematics from this model."""
    if scene not in SCENES:
        raise ValueError(f"scene must be one of {SCENES}, got {scene!r}")
    spec = mujoco.MjSpec.from_string(scene_xml(scene, params), include={"hand.xml": hand_xml(params).encode()})
    for f in FINGERS:
        if f not in fingers:
            _remove_finger(spec, f)
    model = spec.compile()
    apply_drive(model, fingers, params)
    apply_contacts(model, params, scene)
    return model


OBJECT_GEOMS: tuple[str, ...] = ("object_sphere", "object_cylinder", "object_box", "roller")
"""The objects the hand handles: the free objects of the table scene, the roller of the roller scene."""


def contact_kinds(model: mujoco.MjModel, scene: str) -> dict[str, np.ndarray]:
    """Geom ids of each kind of :class:`~dlrhit_gym.sim.params.ContactParams`: the scene's surface ("wall" or
    "table", the geom ``surface``), "object" (the free objects) and "finger" (every other colliding geom:
    links and palm)."""
    names = [model.geom(g).name for g in range(model.ngeom)]
    surface = [g for g, n in enumerate(names) if n == "surface"]
    objects = [g for g, n in enumerate(names) if n in OBJECT_GEOMS]
    colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    finger = [g for g in np.flatnonzero(colliding) if g not in surface and g not in objects]
    kinds = {"finger": finger, "object": objects}
    if surface:
        kinds[scene] = surface
    return {k: np.array(v, int) for k, v in kinds.items()}


def apply_contacts(model: mujoco.MjModel, params: HandParams, scene: str) -> None:
    """Write ``params.contact`` into a compiled model of ``scene``: per kind of geom its priority (the higher
    one sets every parameter of a contact, so MuJoCo never mixes two geoms), condim, solref, solimp and
    friction."""
    for kind, geoms in contact_kinds(model, scene).items():
        c = getattr(params.contact, kind)
        model.geom_priority[geoms] = CONTACT_PRIORITY[kind]
        model.geom_condim[geoms] = c.condim
        model.geom_solref[geoms] = c.solref
        model.geom_solimp[geoms] = c.solimp
        model.geom_friction[geoms] = c.friction


def set_mass(model: mujoco.MjModel, body: int, mass: float, inertia, scratch: mujoco.MjData) -> None:
    """Give ``body`` a new ``mass`` [kg] and principal ``inertia`` (3,) [kg·m²] in a compiled model, and update
    what MuJoCo derives from them (``mj_setConst``, computed on ``scratch``, a spare MjData of the model).
    Writing ``body_mass`` alone changes the body's weight but not its inertia in the equations of motion:
    a body on one joint of its own ("simple", ``body_simple``) keeps the mass matrix ``dof_M0`` it was
    compiled with."""
    model.body_mass[body] = mass
    model.body_inertia[body] = inertia
    mujoco.mj_setConst(model, scratch)


def apply_drive(model: mujoco.MjModel, fingers: tuple[str, ...], params: HandParams) -> None:
    """Write K, B, β, α and the torque limits of ``params.drive`` into a compiled model."""
    d = params.drive
    for f in fingers:
        for m, mot in enumerate(MOTORS):
            dof = model.jnt_dofadr[model.joint(f"{f}_motor_{mot}").id]
            model.dof_armature[dof] = d.inertia[m]
            model.dof_damping[dof] = d.viscous[m]
            model.dof_frictionloss[dof] = d.coulomb[m]
            model.tendon_stiffness[model.tendon(f"{f}_spring_{mot}").id] = d.stiffness[m]
            a = model.actuator(f"{f}_motor_{mot}").id
            model.actuator_ctrlrange[a] = (-d.torque_limit[m], d.torque_limit[m])
        for j in LINK_JOINTS:
            model.dof_damping[model.jnt_dofadr[model.joint(f"{f}_{j}").id]] = d.link_damping


@dataclass(frozen=True)
class HandIndex:
    """Where each selected finger lives in the model; arrays are (n_fingers, ...)."""

    fingers: tuple[str, ...]
    link_qpos: np.ndarray  # (n, 4) qpos addresses of abduction, flexion, middle, distal
    link_dof: np.ndarray  # (n, 4)
    motor_qpos: np.ndarray  # (n, 3) qpos addresses of the rotors, rows of L order
    motor_dof: np.ndarray  # (n, 3)
    actuator: np.ndarray  # (n, 3)
    tendon: np.ndarray  # (n, 3)
    tip_site: np.ndarray  # (n,)
    tip_geom: np.ndarray  # (n,)
    tip_force_adr: np.ndarray  # (n,) sensordata address of the fingertip contact sensor (net force, 3)
    distal_body: np.ndarray  # (n,)
    link_body: np.ndarray  # (n, 3) proximal, medial, distal

    @classmethod
    def build(cls, model: mujoco.MjModel, fingers: tuple[str, ...]) -> HandIndex:
        def jnt(name):
            return model.joint(name).id

        link = np.array([[jnt(f"{f}_{j}") for j in LINK_JOINTS] for f in fingers])
        motor = np.array([[jnt(f"{f}_motor_{m}") for m in MOTORS] for f in fingers])
        return cls(
            fingers=fingers,
            link_qpos=model.jnt_qposadr[link],
            link_dof=model.jnt_dofadr[link],
            motor_qpos=model.jnt_qposadr[motor],
            motor_dof=model.jnt_dofadr[motor],
            actuator=np.array([[model.actuator(f"{f}_motor_{m}").id for m in MOTORS] for f in fingers]),
            tendon=np.array([[model.tendon(f"{f}_spring_{m}").id for m in MOTORS] for f in fingers]),
            tip_site=np.array([model.site(f"{f}_tip").id for f in fingers]),
            tip_geom=np.array([model.geom(f"{f}_tip").id for f in fingers]),
            tip_force_adr=np.array([model.sensor_adr[model.sensor(f"{f}_tip_force").id] for f in fingers]),
            distal_body=np.array([model.body(f"{f}_distal").id for f in fingers]),
            link_body=np.array(
                [[model.body(f"{f}_{b}").id for b in ("proximal", "medial", "distal")] for f in fingers]
            ),
        )

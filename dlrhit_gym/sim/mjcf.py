"""Writes the MJCF files of ``assets/`` from :mod:`dlrhit_gym.sim.params`.

The shipped XML is generated, never edited by hand: ``python -m dlrhit_gym.sim.mjcf`` rewrites it and
``tests/test_model.py`` fails when the shipped files and the parameters disagree.

Per finger (prefix ``<finger>_``): link joints ``abduction, flexion, middle, distal``; rotor joints
``motor_middle, motor_a, motor_b`` on bodies fixed in the palm; one fixed tendon ``spring_<m>`` per
row of L (3) whose length is ``(L q)_m − θ_m`` and whose stiffness is K (6); a joint equality
``distal = middle``; a ``motor`` actuator per rotor; a ``tip`` site at the pad.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from .params import CONTACT_PRIORITY, COUPLING, FINGERS, ContactSpec, HandParams, SurfaceMount

MOTORS: tuple[str, ...] = ("middle", "a", "b")
"""Motor coordinates in the order of the rows of L."""
LINK_JOINTS: tuple[str, ...] = ("abduction", "flexion", "middle", "distal")
SCENES: tuple[str, ...] = ("free", "wall", "table", "roller")
SURFACE_SCENES: tuple[str, ...] = ("wall", "table")
"""The scenes with a movable surface (the mocap body ``surface``, :meth:`~dlrhit_gym.Hand.set_surface`)."""
TIMESTEP = 0.0002  # s: one physics step per 5 kHz control tick


def _v(x) -> str:
    return " ".join(f"{float(c):.9g}" for c in np.ravel(x))


def _contact(kind: str, c: ContactSpec) -> str:
    """Geom attributes of one kind of contact (:class:`~dlrhit_gym.sim.params.ContactParams`)."""
    return (
        f'priority="{CONTACT_PRIORITY[kind]}" condim="{c.condim}" solref="{_v(c.solref)}" '
        f'solimp="{_v(c.solimp)}" friction="{_v(c.friction)}"'
    )


def _surface(pos: str, size: str, rgba: str, contact: str, mount: SurfaceMount | None) -> str:
    """The mocap body ``surface`` with its box geom ``surface`` (top face at the body's origin); with a
    ``mount`` the box sits on a plate body ``surface_plate``, on the slide joint ``surface_spring`` along the
    local normal (+z), with its stiffness, damping, mass and a stop ``travel`` behind its rest."""
    half = size.split()[2]
    geom = f'<geom name="surface" type="box" size="{size}" pos="0 0 -{half}" rgba="{rgba}"\n            {contact}/>'
    site = '<site name="surface" size="0.003" rgba="0 0 1 1"/>'
    if mount is None:
        return f'\n    <body name="surface" mocap="true" pos="{pos}">\n      {geom}\n      {site}\n    </body>'
    m, k = mount.mass, mount.stiffness
    b = 2.0 * mount.damping_ratio * np.sqrt(k * m)
    i = m * 1e-4  # kg·m², a thin plate of about 2 cm (it only slides)
    return f"""
    <body name="surface" mocap="true" pos="{pos}">
      {site}
      <body name="surface_plate" gravcomp="1">
        <joint name="surface_spring" type="slide" axis="0 0 1" stiffness="{k:.9g}" damping="{b:.9g}"
               range="{-mount.travel:.9g} {mount.travel:.9g}"/>
        <inertial pos="0 0 -{half}" mass="{m:.9g}" diaginertia="{i:.9g} {i:.9g} {i:.9g}"/>
        {geom}
      </body>
    </body>"""


def _mat2quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (orthonormalised first)."""
    u, _, vt = np.linalg.svd(np.asarray(r, dtype=float))
    r = u @ vt
    w = np.sqrt(max(0.0, 1.0 + np.trace(r))) / 2.0
    if w > 1e-6:
        q = np.array([w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w)])
    else:  # rotation by pi: use the largest diagonal element
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = np.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k]) * 2.0
        q = np.zeros(4)
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = s / 4.0
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    return q / np.linalg.norm(q)


# link body frame relative to the finger frame F: x along the link, y = z_F (pad side), z = -y_F (flexion axis)
_LINK_IN_F = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _finger(name: str, p: HandParams) -> str:
    g, lay = p.geometry, p.layout
    rot = np.asarray(lay.base_rotation[name]) @ _LINK_IN_F
    ab, fl, mi = g.abduction_range, g.flexion_range, g.middle_range
    r, rt = g.link_radius, g.tip_radius

    def inertial(m, com, inertia):
        return f'<inertial pos="{_v(com)}" mass="{m:.9g}" diaginertia="{_v(inertia)}"/>'

    return f"""
      <body name="{name}_proximal" pos="{_v(lay.base_position[name])}" quat="{_v(_mat2quat(rot))}">
        {inertial(g.proximal_mass, g.proximal_com, g.proximal_inertia)}
        <joint name="{name}_abduction" class="link" axis="0 1 0" range="{_v(ab)}"/>
        <joint name="{name}_flexion" class="link" axis="0 0 1" range="{_v(fl)}"/>
        <geom name="{name}_proximal" class="link" fromto="0 0 0 {g.proximal_length:.9g} 0 0" size="{r:.9g}"/>
        <body name="{name}_medial" pos="{g.proximal_length:.9g} 0 0">
          {inertial(g.medial_mass, g.medial_com, g.medial_inertia)}
          <joint name="{name}_middle" class="link" axis="0 0 1" range="{_v(mi)}"/>
          <geom name="{name}_medial" class="link" fromto="0 0 0 {g.medial_length:.9g} 0 0" size="{r:.9g}"/>
          <body name="{name}_distal" pos="{g.medial_length:.9g} 0 0">
            {inertial(g.distal_mass, g.distal_com, g.distal_inertia)}
            <joint name="{name}_distal" class="link" axis="0 0 1" range="{_v(mi)}"/>
            <geom name="{name}_tip" class="tip" fromto="0 0 0 {g.distal_length:.9g} 0 0" size="{rt:.9g}"/>
            <site name="{name}_tip" pos="{_v(g.tip_offset)}"/>
          </body>
        </body>
      </body>"""


def _rotors(name: str, p: HandParams, index: int) -> str:
    d = p.drive
    bodies = []
    for k, mot in enumerate(MOTORS):
        pos = (0.0, 0.03 - 0.015 * index, 0.02 + 0.01 * k)
        bodies.append(
            f'      <body name="{name}_rotor_{mot}" pos="{_v(pos)}">\n'
            f'        <inertial pos="0 0 0" mass="{d.rotor_mass:.9g}" diaginertia="1e-9 1e-9 1e-9"/>\n'
            f'        <joint name="{name}_motor_{mot}" class="rotor" armature="{d.inertia[k]:.9g}"'
            f' damping="{d.viscous[k]:.9g}" frictionloss="{d.coulomb[k]:.9g}"/>\n'
            f"      </body>"
        )
    return "\n".join(bodies)


def hand_xml(p: HandParams | None = None) -> str:
    """MJCF of the right hand (no scene): bodies, springs, couplings, actuators and sensors."""
    p = p or HandParams()
    d = p.drive
    fingers = "".join(_finger(f, p) for f in FINGERS)
    rotors = "\n".join(_rotors(f, p, i) for i, f in enumerate(FINGERS))
    tendons, equalities, actuators, sensors, excludes = [], [], [], [], []
    for f in FINGERS:
        for m, mot in enumerate(MOTORS):
            coefs = "".join(
                f'<joint joint="{f}_{j}" coef="{COUPLING[m, c]:.9g}"/>'
                for c, j in enumerate(LINK_JOINTS[:3])
                if COUPLING[m, c] != 0.0
            )
            tendons.append(
                f'    <fixed name="{f}_spring_{mot}" stiffness="{d.stiffness[m]:.9g}" springlength="0">'
                f'{coefs}<joint joint="{f}_motor_{mot}" coef="-1"/></fixed>'
            )
            lim = d.torque_limit[m]
            actuators.append(
                f'    <motor name="{f}_motor_{mot}" joint="{f}_motor_{mot}" ctrlrange="{-lim:.9g} {lim:.9g}"/>'
            )
            sensors.append(f'    <jointpos name="{f}_encoder_{mot}" joint="{f}_motor_{mot}"/>')
            sensors.append(f'    <tendonpos name="{f}_deflection_{mot}" tendon="{f}_spring_{mot}"/>')
        equalities.append(
            f'    <joint name="{f}_coupling" class="dlrhit" joint1="{f}_distal" joint2="{f}_middle"'
            ' polycoef="0 1 0 0 0"/>'
        )
        excludes.append(f'    <exclude name="{f}_palm" body1="palm" body2="{f}_proximal"/>')
        sensors.append(f'    <framepos name="{f}_tip_pos" objtype="site" objname="{f}_tip"/>')
        sensors.append(f'    <contact name="{f}_tip_force" geom1="{f}_tip" data="force" reduce="netforce" num="1"/>')
    lay = p.layout
    nl = "\n"
    return f"""<!-- DLR/HIT Hand II, right hand, with elastic differential transmissions.
     GENERATED by `python -m dlrhit_gym.sim.mjcf` from dlrhit_gym/sim/params.py: do not edit by hand. -->
<mujoco model="dlrhit_hand_right">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP}" integrator="implicitfast" cone="elliptic"/>
  <default>
    <default class="dlrhit">
      <geom contype="1" conaffinity="1" {_contact("finger", p.contact.finger)} rgba="0.6 0.6 0.65 1"/>
      <site size="0.002" rgba="1 0.2 0.2 1" group="4"/>
      <equality solref="0.001 1" solimp="0.95 0.99 0.001"/>
      <default class="link">
        <joint type="hinge" damping="{d.link_damping:.9g}" limited="true"/>
        <geom type="capsule"/>
      </default>
      <default class="tip">
        <geom type="capsule" rgba="0.35 0.35 0.4 1"/>
      </default>
      <default class="rotor">
        <!-- solreffriction at 2 timesteps: MuJoCo's dry friction is a soft constraint; at the default
             0.02 s it acts like a damper below about 0.5 rad/s instead of Coulomb friction -->
        <joint type="hinge" axis="0 0 1" limited="false" solreffriction="{2 * TIMESTEP:.9g} 1"/>
      </default>
      <default class="palm">
        <geom type="box" rgba="0.3 0.3 0.35 1"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="palm" childclass="dlrhit" pos="{_v(lay.world_position)}" quat="{_v(lay.world_quat)}">
      <inertial pos="0 0 0.05" mass="{lay.palm_mass:.9g}" diaginertia="1e-3 1e-3 1e-3"/>
      <geom name="palm" class="palm" pos="0 0 {lay.palm_half_size[2]:.9g}" size="{_v(lay.palm_half_size)}"/>
      <geom name="thumb_mount" class="palm" type="capsule" contype="0" conaffinity="0"
            fromto="0.012 0.04 0.06 {_v(lay.base_position["thumb"])}" size="0.01"/>
      <camera name="hand_view" pos="0.05 -0.35 -0.05" xyaxes="1 0 0 0 0.3 1" mode="fixed"/>{fingers}
{rotors}
    </body>
  </worldbody>
  <contact>
{nl.join(excludes)}
  </contact>
  <tendon>
{nl.join(tendons)}
  </tendon>
  <equality>
{nl.join(equalities)}
  </equality>
  <actuator>
{nl.join(actuators)}
  </actuator>
  <sensor>
{nl.join(sensors)}
  </sensor>
</mujoco>
"""


def scene_xml(scene: str, p: HandParams | None = None) -> str:
    """A scene that includes ``hand.xml``.

    The surface of "wall" and "table" is the top face (local +z) of a box in the mocap body
    ``surface``, placed by :class:`~dlrhit_gym.Hand` relative to the fingertips at reset.  "roller" has a
    cylinder on a hinge along world y under the fingertips (``roller``, :class:`~dlrhit_gym.sim.params.RollerParams`)
    with an encoder on its hinge; the task sets its size and place at reset.
    """
    if scene not in SCENES:
        raise ValueError(f"scene must be one of {SCENES}, got {scene!r}")
    c, mount = (p or HandParams()).contact, (p or HandParams()).mount
    surface = _contact(scene, getattr(c, scene)) if scene in ("wall", "table") else ""
    obj = _contact("object", c.object)
    extra = ""
    if scene == "wall":
        extra = _surface("0.1 0 0", "0.015 0.015 0.005", "0.5 0.6 0.8 1", surface, mount)
    elif scene == "table":
        extra = _surface("0.1 0 0.05", "0.12 0.12 0.01", "0.55 0.45 0.35 1", surface, mount)
        extra += f"""
    <body name="object_sphere" pos="0.1 0 0.075">
      <freejoint name="object_sphere"/>
      <geom name="object_sphere" type="sphere" size="0.025" mass="0.05" rgba="0.8 0.3 0.3 1"
            {obj}/>
    </body>
    <body name="object_cylinder" pos="0.1 0.08 0.075">
      <freejoint name="object_cylinder"/>
      <geom name="object_cylinder" type="cylinder" size="0.02 0.025" mass="0.05" rgba="0.3 0.8 0.3 1"
            {obj}/>
    </body>
    <body name="object_box" pos="0.1 -0.08 0.075">
      <freejoint name="object_box"/>
      <geom name="object_box" type="box" size="0.02 0.02 0.025" mass="0.05" rgba="0.3 0.3 0.8 1"
            {obj}/>
    </body>"""
    elif scene == "roller":
        r = (p or HandParams()).roller
        across = (3 * r.radius**2 + 4 * r.half_length**2) / 12  # solid cylinder, about a diameter
        inertia = _v(r.mass * np.array([across, r.radius**2 / 2, across]))
        extra = f"""
    <body name="roller" pos="{_v(r.centre)}">
      <inertial pos="0 0 0" mass="{r.mass:.9g}" diaginertia="{inertia}"/>
      <joint name="roller" type="hinge" axis="0 -1 0" damping="{r.viscous:.9g}" frictionloss="{r.coulomb:.9g}"
             armature="{r.armature:.9g}" solreffriction="{2 * TIMESTEP:.9g} 1"/>
      <geom name="roller" type="cylinder" size="{r.radius:.9g} {r.half_length:.9g}" quat="0.707106781 0.707106781 0 0"
            rgba="0.8 0.55 0.25 1" {obj}/>
      <geom name="roller_mark" type="box" size="{0.3 * r.radius:.9g} {r.half_length + 0.001:.9g} 0.002"
            pos="{0.65 * r.radius:.9g} 0 0" contype="0" conaffinity="0" rgba="0.25 0.2 0.15 1"/>
    </body>"""
    return f"""<!-- GENERATED by `python -m dlrhit_gym.sim.mjcf`: do not edit by hand. -->
<mujoco model="dlrhit_{scene}">
  <include file="hand.xml"/>
  <statistic center="0.1 0 0.12" extent="0.3"/>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.62 0.7 0.8" rgb2="0.2 0.22 0.26"
             width="64" height="64"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.27 0.3" rgb2="0.3 0.32 0.35"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light pos="0.1 -0.2 0.6" dir="0 0.3 -1" directional="true"/>
    <geom name="floor" type="plane" size="0.5 0.5 0.01" material="grid" contype="0" conaffinity="0"/>
    <camera name="task_view" pos="0.12 -0.32 0.16" xyaxes="1 0 0 0 0.25 1" mode="fixed"/>{extra}
  </worldbody>
</mujoco>
"""


def generated_files(p: HandParams | None = None) -> dict[str, str]:
    """File name → text of every generated asset."""
    files = {"hand.xml": hand_xml(p)}
    files.update({f"scene_{s}.xml": scene_xml(s, p) for s in SCENES})
    return files


def main() -> None:
    ap = argparse.ArgumentParser(description="Regenerate the MJCF files in assets/ from dlrhit_gym/sim/params.py")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent.parent / "assets")
    out = ap.parse_args().out
    out.mkdir(parents=True, exist_ok=True)
    for name, text in generated_files().items():
        (out / name).write_text(text)
        print(f"wrote {out / name}")


if __name__ == "__main__":
    main()

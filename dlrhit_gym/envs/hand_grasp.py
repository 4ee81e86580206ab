"""``DLRHit/HandGrasp-v0``: grasp an object off a support, keep it when the support drops and a push hits."""

from __future__ import annotations

import mujoco
import numpy as np

from ..sim.contacts import geom_owners, object_contacts
from ..sim.model import set_mass
from .base import DLRHitEnv
from .controls import POSITION_BOUND
from .finger_slide import park_objects

OBJECTS = ("sphere", "cylinder", "box")


class HandGraspEnv(DLRHitEnv):
    """All five fingers over a table (palm down) with one object on it: sphere, upright cylinder or box.

    The hand starts open above the object.  At t = 1.6 s the support (the table) drops 10 cm away; at a
    random t ∈ [2.6, 2.8] s a horizontal push of 0.6–1.2 × the object's weight in a random direction acts on
    it for 0.08 s.  The fingertips reach under the palm only 2–4 cm apart sideways, so the object is sized
    to be pinched across world y, between the index and the ring finger (the middle finger passes over it):
    the pad directions of this hand (all facing the palm side, the thumb mounted under the palm) leave no
    thumb–finger opposition around an object standing on a table, and a curled finger reaches only
    ±15° of abduction (about ±1.5 cm) sideways.  The hand starts open, the thumb tucked under the palm.

    Per episode: shape uniform over sphere / cylinder / box; sphere radius 15–22 mm; cylinder radius 14–20 mm,
    half-height 15–25 mm; box half-sizes 12–20 mm (x), 12–20 mm (y), 15–25 mm (z), yaw ±15°; mass 30–100 g;
    centre x ∈ [160, 170] mm, y ∈ [8, 12] mm (midway between index and ring); the object stands on the table
    top so that its grasp height is 115 mm above the world origin: 0.3 r below a sphere's equator, 12 mm
    below the top of a cylinder or box (higher up, a wall would meet the medial links first).  Object contacts are
    rigid (solref 4 ms, solimp 0.99–0.999) soft-finger contacts (condim 4, torsional friction 5 mm), set by
    the objects for every contact they make (``HandParams.contact.object``) — with MuJoCo's default soft
    contacts a pinched object creeps out of the grasp at several mm/s.

    ========================  =============================================================================
    fingers                   all five; scene "table"
    action                    15 / 30 / 45 in [−1, 1] (see :mod:`dlrhit_gym.envs.base`)
    observation               24 per finger (impedance) + ``object_type`` (3, one-hot sphere/cylinder/box) +
                              ``object_size`` (3, half-extents m: r,r,r | r,r,h | x,y,z) + ``object_start``
                              (3, m, the object's initial centre, as from vision) + ``time`` (1, s) +
                              ``held_estimate`` (1, s: how long ≥ 2 fingers have sensed contact since the
                              drop, capped at ``hold_seconds``) + ``peak_force_estimate`` (1, N: the largest sensed
                              fingertip force since reset, capped at ``force_limit``)
    privileged extras         true fingertip positions and forces (5 × (3 + 3)), ``object_position`` (3),
                              ``object_quat`` (4), ``object_velocity`` (6, linear then angular),
                              ``support_height`` (1, m)
    reward                    held + touching − 10 · min(‖p_obj − p_start‖, 0.2 m) − max(0, F_peak − 6 N)
                              per step: touching = 1 while ≥ 2 fingers touch the object, held = 1 while it is held
                              after the drop, F_peak the step's largest fingertip contact force (TRUE)
    success (``is_success``)  the support has dropped and the object was held at every step of the last
                              1 s (≥ 2 fingers touch it, nothing but the hand touches it, its centre at
                              most 2 cm below where it stood), and no fingertip contact force above 6 N
                              since reset
    episode                   3.6 s = 90 steps at 25 Hz; never terminates early
    info metrics              ``held`` (bool), ``held_time`` (s), ``fingers_touching``, ``object_drop`` (m,
                              how far below its start), ``peak_force`` (N), ``support_dropped``,
                              ``pushed``, ``object_type``
    Markov                    reward and success depend on the drop and push (scheduled: ``time``), the grasp
                              (``*/joint_torque``, ``*/tip_force``, ``*/tip_position``) and the tallies of
                              success: the held time up to ``hold_seconds`` (``held_estimate``) and the peak
                              fingertip force up to 6 N (``peak_force_estimate``).  The tallies are made
                              from the torque sensors' force estimate averaged over each step's 250 Hz ticks:
                              a finger senses contact while it exceeds ``touch_force``; the peak is its largest.
                              Not sensed: the object's pose (from the fingertips while it is held; the
                              displacement term and the 2 cm of "held" read it) and its contacts with
                              anything but the hand — ``privileged=True`` adds the pose
    ========================  =============================================================================

    ``reset(options={"object": "box"})`` picks the shape instead of drawing it.
    """

    scene = "table"
    task_fingers = ("thumb", "index", "middle", "ring", "little")
    episode_seconds = 3.6
    default_stiffness = 400.0
    force_sample_hz = 250.0
    drop_time = 1.6  # s
    drop_distance = 0.1  # m
    push_window = (2.6, 2.8)  # s, start of the push
    push_duration = 0.08  # s
    push_scale = (0.6, 1.2)  # × the object's weight
    hold_seconds = 1.0
    force_limit = 6.0  # N
    max_fall = 0.02  # m
    lost_distance = 0.2  # m: the displacement penalty saturates here (a dropped object falls without a floor)
    grasp_height = 0.115  # m, world z: the fingertips reach it with the distal links vertical
    grip_below_top = 0.012  # m: cylinders and boxes are pinched this far below their top — a wall higher
    # up would meet the medial links first (9 mm radius against the fingertips' 7 mm)
    mass_range = (0.03, 0.1)  # kg
    tally_components = ("held_estimate", "peak_force_estimate")
    touch_force = 0.3  # N: a finger senses contact above this (in free motion the step-averaged estimate
    # stays below 0.14 N, the scripted grasp's fingers press 1.6–2.3 N)
    parameters = {
        "drop_time": "when the support drops [s]",
        "drop_distance": "how far the support drops [m]",
        "push_window": "the push starts within [s]",
        "push_duration": "length of the push [s]",
        "push_scale": "push force drawn from, times the object's weight",
        "hold_seconds": "time held after the drop that success needs [s]",
        "force_limit": "largest fingertip force allowed [N]",
        "max_fall": "the object may sink by at most this and count as held [m]",
        "lost_distance": "the displacement penalty saturates here [m]",
        "mass_range": "object mass drawn from [kg]",
        "touch_force": "a finger senses contact above this step-averaged force estimate [N]",
    }
    # Levels: heavier objects (of unknown mass) and stronger pushes: a 2 N pinch (the scripted grip) no longer holds
    levels = ({}, {"mass_range": (0.05, 0.2)}, {"mass_range": (0.15, 0.3), "push_scale": (0.6, 1.5)})
    open_posture = {"thumb": (-15.0, 35.0, 50.0), "other": (0.0, 10.0, 10.0)}  # deg: thumb tucked under the palm
    camera_config = {"lookat": (0.165, -0.005, 0.12), "distance": 0.3, "azimuth": 160.0, "elevation": -20.0}

    def _setup(self):
        m = self.model
        self._bodies = [m.body(f"object_{s}").id for s in OBJECTS]
        self._geoms = [m.geom(f"object_{s}").id for s in OBJECTS]
        self._surface = m.geom("surface").id
        self._scratch = mujoco.MjData(m)  # for set_mass
        self._geom_finger = geom_owners(m, self.hand.index.link_body, m.body("palm").id)

    # ------------------------------------------------------------------ episode
    def _reset_posture(self, rng):
        deg = [self.open_posture["thumb" if f == "thumb" else "other"] for f in self.fingers]
        return np.deg2rad(np.array(deg, float))

    def _reset_task(self, rng, options):
        m, d = self.model, self.data
        kind = int(rng.integers(3))
        if options and "object" in options:
            kind = OBJECTS.index(options["object"])
        b, g = self._bodies[kind], self._geoms[kind]
        park_objects(self, self._bodies, keep=b)
        if kind == 0:
            r = rng.uniform(0.015, 0.022)
            size, half, rb = np.array([r, 0.0, 0.0]), np.array([r, r, r]), r
            above_grip = 0.3 * r  # grasped below its equator: the fingertips cradle it
            inertia = np.full(3, 0.4 * r * r)
        elif kind == 1:
            r, hz = rng.uniform(0.014, 0.02), rng.uniform(0.015, 0.025)
            size, half, rb = np.array([r, hz, 0.0]), np.array([r, r, hz]), np.hypot(r, hz)
            above_grip = self.grip_below_top - hz  # the centre lies below the grasp height
            inertia = np.array([(3 * r * r + 4 * hz * hz) / 12, (3 * r * r + 4 * hz * hz) / 12, r * r / 2])
        else:
            half = np.array([rng.uniform(0.012, 0.02), rng.uniform(0.012, 0.02), rng.uniform(0.015, 0.025)])
            size, rb = half.copy(), float(np.linalg.norm(half))
            above_grip = self.grip_below_top - half[2]
            inertia = (
                np.array([half[1] ** 2 + half[2] ** 2, half[0] ** 2 + half[2] ** 2, half[0] ** 2 + half[1] ** 2]) / 3
            )
        mass = rng.uniform(*self.mass_range)
        m.geom_size[g] = size
        m.geom_rbound[g] = rb
        m.geom_aabb[g] = np.concatenate([np.zeros(3), half])
        set_mass(m, b, mass, mass * inertia, self._scratch)
        yaw = rng.uniform(-np.pi / 12, np.pi / 12) if kind > 0 else 0.0
        for _ in range(50):
            centre = np.array([rng.uniform(0.160, 0.170), rng.uniform(0.008, 0.012), self.grasp_height + above_grip])
            jnt = m.body_jntadr[b]
            qadr, dadr = m.jnt_qposadr[jnt], m.jnt_dofadr[jnt]
            d.qpos[qadr : qadr + 7] = (*centre, np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
            d.qvel[dadr : dadr + 6] = 0.0
            support = centre[2] - half[2]
            self.hand.set_surface([centre[0], centre[1], support], [0.0, 0.0, 1.0])
            if not self.posture_collides(self._reset_posture(rng), clearance=0.003):
                break
        self.object_kind, self.object_body, self.object_geom = kind, b, g
        self.object_half, self.object_mass, self.object_start = half, mass, centre.copy()
        self._qadr, self._dadr = qadr, dadr
        self.support_top = support
        self._drop_step = int(round(self.drop_time * self.policy_hz))
        self._push_step = int(round(rng.uniform(*self.push_window) * self.policy_hz))
        self._push_steps = max(1, int(round(self.push_duration * self.policy_hz)))
        angle = rng.uniform(0.0, 2.0 * np.pi)
        self._push = (rng.uniform(*self.push_scale) * mass * 9.81) * np.array([np.cos(angle), np.sin(angle), 0.0])
        self._hold_steps = int(round(self.hold_seconds * self.policy_hz))
        self._peak = self._step_peak = 0.0
        self._held_steps = 0
        self._sensed_peak, self._sensed_held_steps = 0.0, 0  # the tallies of the observation
        self.support_dropped = False
        self.pushed = False

    def _before_step(self):
        k = self._steps  # index of the step about to run
        if k == self._drop_step and not self.support_dropped:
            p = self.hand.surface.point.copy()
            p[2] -= self.drop_distance
            self.hand.set_surface(p, [0.0, 0.0, 1.0])
            self.support_dropped = True
        push_on = self._push_step <= k < self._push_step + self._push_steps
        self.data.xfrc_applied[self.object_body, :3] = self._push if push_on else 0.0
        self.pushed = self.pushed or push_on
        self._step_peak = 0.0

    def _on_samples(self, samples):
        f = samples.force
        self._step_peak = max(self._step_peak, float(np.sqrt((f * f).sum(axis=-1).max())))
        self._peak = max(self._peak, self._step_peak)
        f_hat = np.linalg.norm(samples.force_estimate.mean(axis=0), axis=-1)  # averaged: the
        # sensor noise of single ticks would lift the peak by about 0.4 N
        self._sensed_peak = max(self._sensed_peak, float(f_hat.max()))
        touching = int(np.sum(f_hat > self.touch_force))
        held = touching >= 2 and self.support_dropped
        self._sensed_held_steps = self._sensed_held_steps + 1 if held else 0

    # ------------------------------------------------------------------ observation and score
    def _task_observation(self):
        onehot = np.zeros(3)
        onehot[self.object_kind] = 1.0
        return {
            "object_type": (onehot, 0.0, 1.0),
            "object_size": (self.object_half, 0.0, 0.1),
            "object_start": (self.object_start, -POSITION_BOUND, POSITION_BOUND),
            "time": (self.time, 0.0, 1e3),
            "held_estimate": (min(self._sensed_held_steps * self.dt, self.hold_seconds), 0.0, self.hold_seconds),
            "peak_force_estimate": (min(self._sensed_peak, self.force_limit), 0.0, self.force_limit),
        }

    def _task_privileged_observation(self):
        d = self.data
        return {
            "object_position": (d.qpos[self._qadr : self._qadr + 3], -10.0, 10.0),
            "object_quat": (d.qpos[self._qadr + 3 : self._qadr + 7], -1.0, 1.0),
            "object_velocity": (d.qvel[self._dadr : self._dadr + 6], -1e3, 1e3),
            "support_height": (self.hand.surface.point[2], -10.0, 10.0),
        }

    def _grasp(self) -> tuple[np.ndarray, int, float, bool]:
        """Object position, fingers touching it, how far it fell and whether it is held (no other contact)."""
        pos = self.data.qpos[self._qadr : self._qadr + 3]
        n_fingers, other = object_contacts(self.data, self.object_geom, self._geom_finger, self.n)
        fall = float(self.object_start[2] - pos[2])
        return pos, n_fingers, fall, n_fingers >= 2 and not other and fall <= self.max_fall

    def _track(self):
        self._grasp_now = self._grasp()  # once per step: _evaluate reads it
        held = self._grasp_now[3]
        self._held_steps = self._held_steps + 1 if (held and self.support_dropped) else 0

    def _evaluate(self):
        pos, n_fingers, fall, held = self._grasp_now
        after_drop = self.support_dropped
        success = after_drop and self._held_steps >= self._hold_steps and self._peak <= self.force_limit
        reward, terms = self.reward_from_terms(
            {
                "held": float(held and after_drop),
                "contact": float(n_fingers >= 2),
                "displacement": -10.0 * min(float(np.linalg.norm(pos - self.object_start)), self.lost_distance),
                "force_excess": -max(0.0, self._step_peak - self.force_limit),
            }
        )
        info = {
            **terms,
            "is_success": success,
            "held": held,
            "held_time": self._held_steps * self.dt,
            "fingers_touching": n_fingers,
            "object_drop": fall,
            "peak_force": self._peak,
            "support_dropped": self.support_dropped,
            "pushed": self.pushed,
            "object_type": OBJECTS[self.object_kind],
        }
        return float(reward), False, info

"""``DLRHit/HandTurn-v0``: turn a roller by a target angle, the fingers taking turns on its rim."""

from __future__ import annotations

import mujoco
import numpy as np

from ..sim.contacts import geom_owners, object_contacts
from ..sim.model import set_mass
from .base import DLRHitEnv

ENCODER_COUNTS = 4096  # per revolution of the roller's hinge encoder [E]: 0.09° per count


class HandTurnEnv(DLRHitEnv):
    """Index, middle and ring finger over a roller on a hinge; turn it by a target angle that no single
    stroke reaches, and keep it there.

    The roller's axis runs across the fingers (world y) under the curled fingertips, its top 12 cm up:
    this hand's pads face the palm side and the thumb sits under the palm, so there is no opposition
    around an object, but every finger can press on the roller's top and drag it along by a flexion stroke
    (about 2.5 cm, 55–70° of roller per stroke).  Turning it by 90–180° takes two to four strokes.  The
    hinge has Coulomb and viscous friction and no spring, so the roller stays where the last finger left it;
    a finger lifting off and reaching back must not drag it back, so one finger holds it down while another
    lifts and re-grips (finger gaiting).  Thumb and little finger are not simulated.

    Per episode: radius 20–30 mm (the centre moves so that the top stays 12 cm up), mass 50–150 g (a solid
    cylinder: inertia m r² / 2 about the axis), hinge Coulomb friction 1–3 mN·m and viscous friction
    0.5–2 · 10⁻⁴ N·m·s/rad, target angle 90–180° in the stroke direction (a fingertip moving toward the
    palm, world −x, over the top).  The roller's contacts with the fingers are the objects' rigid
    soft-finger contacts (``HandParams.contact.object``, set by priority).  The roller reports its angle
    through an encoder on its hinge (``ENCODER_COUNTS`` = 4096 per turn, 0.09°), as a real test rig
    would; its velocity is the encoder's difference over the step.

    ========================  =============================================================================
    fingers                   index, middle, ring; scene "roller"
    action                    9 / 18 / 27 in [−1, 1] (see :mod:`dlrhit_gym.envs.base`)
    observation               24 per finger (impedance) + ``target_angle`` (1, rad) + ``roller_angle`` (1,
                              rad, encoder) + ``roller_velocity`` (1, rad/s, encoder difference over the
                              step) + ``roller_radius`` (1, m, a known fixture) + ``settled_estimate`` (1, s:
                              how long the encoder angle has been within tolerance, capped at
                              ``hold_seconds``) + ``peak_force_estimate`` (1, N: the largest sensed
                              fingertip force since reset, capped at ``force_limit``)
    privileged extras         true fingertip positions and forces (3 × (3 + 3)), ``true_angle`` (1, rad),
                              ``true_velocity`` (1, rad/s)
    reward                    on_target − ‖φ − φ*‖ − max(0, F_peak − 6 N) per step: on_target = 1 while the
                              angle φ is within ±10° of the target φ* [rad], F_peak the step's largest
                              fingertip contact force (TRUE)
    success (``is_success``)  ‖φ − φ*‖ ≤ 10° at every step of the last 0.5 s and no fingertip contact force
                              above 6 N since reset
    episode                   6 s = 150 steps at 25 Hz; never terminates early
    info metrics              ``angle`` (rad, TRUE), ``angle_error`` (rad, φ − φ*), ``settled_time`` (s),
                              ``peak_force`` (N), ``fingers_touching``, ``target_angle``
    Markov                    reward and success depend on the angle (``roller_angle``; the encoder's 0.09°
                              against the 10° tolerance), the time within tolerance up to ``hold_seconds``
                              (``settled_estimate``) and the peak fingertip force up to 6 N
                              (``peak_force_estimate``, from the torque sensors' estimate averaged over each
                              step's 250 Hz ticks, as HandGrasp's)
    ========================  =============================================================================

    ``reset(options={"target_angle": φ})`` sets the target [rad] instead of drawing it.
    """

    scene = "roller"
    task_fingers = ("index", "middle", "ring")
    episode_seconds = 6.0
    default_stiffness = 400.0
    force_sample_hz = 250.0
    target_range = (np.pi / 2, np.pi)  # rad
    tolerance = float(np.deg2rad(10.0))  # rad
    hold_seconds = 0.5
    force_limit = 6.0  # N
    radius_range = (0.02, 0.03)  # m
    mass_range = (0.05, 0.15)  # kg
    coulomb_range = (1e-3, 3e-3)  # N·m on the hinge
    viscous_range = (0.5e-4, 2e-4)  # N·m·s/rad on the hinge
    top_height = 0.12  # m, world z of the roller's top
    tally_components = ("settled_estimate", "peak_force_estimate")
    parameters = {
        "target_range": "target angle drawn from [rad]",
        "tolerance": "the band ‖φ − φ*‖ of success [rad]",
        "hold_seconds": "time within the band that success needs [s]",
        "force_limit": "largest fingertip force allowed [N]",
        "radius_range": "roller radius drawn from [m]",
        "mass_range": "roller mass drawn from [kg]",
        "coulomb_range": "hinge Coulomb friction drawn from [N·m]",
        "viscous_range": "hinge viscous friction drawn from [N·m·s/rad]",
    }
    # Levels: heavier and stickier rollers, then larger targets (more strokes, so more hand-overs)
    levels = (
        {},
        {"mass_range": (0.15, 0.4), "coulomb_range": (0.004, 0.01)},
        {"mass_range": (0.15, 0.4), "coulomb_range": (0.008, 0.016), "target_range": (np.pi, 1.5 * np.pi)},
    )
    open_posture = (0.0, 10.0, 10.0)  # deg (abduction, flexion, middle): the fingertips 4-5 cm above the roller
    # from the front and the side: the fingertips on the rim, the end face with its mark (the roller's angle)
    camera_config = {"lookat": (0.15, 0.01, 0.115), "distance": 0.26, "azimuth": 300.0, "elevation": -15.0}

    def _setup(self):
        m = self.model
        self._body = m.body("roller").id
        self._geom = m.geom("roller").id
        self._mark = m.geom("roller_mark").id
        jnt = m.joint("roller").id
        self._qadr, self._dadr = m.jnt_qposadr[jnt], m.jnt_dofadr[jnt]
        self._scratch = mujoco.MjData(m)  # for set_mass
        self._geom_finger = geom_owners(m, self.hand.index.link_body, m.body("palm").id)

    # ------------------------------------------------------------------ episode
    def _reset_posture(self, rng):
        return np.tile(np.deg2rad(np.array(self.open_posture, float)), (self.n, 1))

    def _reset_task(self, rng, options):
        m, d = self.model, self.data
        r = rng.uniform(*self.radius_range)
        mass = rng.uniform(*self.mass_range)
        half = self.hand.params.roller.half_length
        m.geom_size[self._geom, :2] = (r, half)
        m.geom_rbound[self._geom] = np.hypot(r, half)
        m.geom_aabb[self._geom] = (0.0, 0.0, 0.0, r, r, half)
        m.geom_size[self._mark] = (0.3 * r, half + 0.001, 0.002)
        m.geom_pos[self._mark] = (0.65 * r, 0.0, 0.0)
        centre = np.array(self.hand.params.roller.centre, float)
        centre[2] = self.top_height - r
        m.body_pos[self._body] = centre
        across = (3 * r * r + 4 * half * half) / 12  # a solid cylinder's, about a diameter and about its axis (y)
        set_mass(m, self._body, mass, mass * np.array([across, r * r / 2, across]), self._scratch)
        m.dof_frictionloss[self._dadr] = rng.uniform(*self.coulomb_range)
        m.dof_damping[self._dadr] = rng.uniform(*self.viscous_range)
        d.qpos[self._qadr] = 0.0
        d.qvel[self._dadr] = 0.0
        mujoco.mj_forward(m, d)
        self.roller_radius, self.roller_mass, self.roller_centre = r, mass, centre
        self.target_angle = float(rng.uniform(*self.target_range))
        if options and "target_angle" in options:
            self.target_angle = float(options["target_angle"])
        self._hold_steps = int(np.ceil(self.hold_seconds * self.policy_hz - 1e-9))
        self._peak = self._step_peak = 0.0
        self._sensed_peak = 0.0
        self._settled_steps = self._sensed_settled_steps = 0
        self._encoder_start = self._read_encoder()  # the reading at the start of the step (velocity)

    def _read_encoder(self) -> float:
        """The hinge encoder's reading [rad]: the angle rounded to whole counts."""
        count = 2.0 * np.pi / ENCODER_COUNTS
        return float(np.round(self.data.qpos[self._qadr] / count) * count)

    def _before_step(self):
        self._step_peak = 0.0
        self._encoder_start = self._read_encoder()

    def _on_samples(self, samples):
        f = samples.force
        self._step_peak = max(self._step_peak, float(np.sqrt((f * f).sum(axis=-1).max())))
        self._peak = max(self._peak, self._step_peak)
        f_hat = np.linalg.norm(samples.force_estimate.mean(axis=0), axis=-1)
        self._sensed_peak = max(self._sensed_peak, float(f_hat.max()))
        sensed = abs(self._read_encoder() - self.target_angle) <= self.tolerance  # the tally the observation shows
        self._sensed_settled_steps = self._sensed_settled_steps + 1 if sensed else 0

    def _track(self):
        self._settled_steps = self._settled_steps + 1 if abs(self.angle - self.target_angle) <= self.tolerance else 0

    @property
    def angle(self) -> float:
        """The roller's TRUE angle φ [rad] from its reset, positive in the stroke direction."""
        return float(self.data.qpos[self._qadr])

    # ------------------------------------------------------------------ observation and score
    def _task_observation(self):
        reading = self._read_encoder()
        settled = min(self._sensed_settled_steps / self.policy_hz, self.hold_seconds)
        return {
            "target_angle": (self.target_angle, -4 * np.pi, 4 * np.pi),
            "roller_angle": (reading, -100.0, 100.0),
            "roller_velocity": ((reading - self._encoder_start) * self.policy_hz, -1e3, 1e3),
            "roller_radius": (self.roller_radius, 0.0, 0.1),
            "settled_estimate": (settled, 0.0, self.hold_seconds),
            "peak_force_estimate": (min(self._sensed_peak, self.force_limit), 0.0, self.force_limit),
        }

    def _task_privileged_observation(self):
        d = self.data
        return {
            "true_angle": (d.qpos[self._qadr], -100.0, 100.0),
            "true_velocity": (d.qvel[self._dadr], -1e3, 1e3),
        }

    def _evaluate(self):
        error = self.angle - self.target_angle
        success = self._settled_steps >= self._hold_steps and self._peak <= self.force_limit
        reward, terms = self.reward_from_terms(
            {
                "on_target": float(abs(error) <= self.tolerance),
                "angle_error": -abs(error),
                "force_excess": -max(0.0, self._step_peak - self.force_limit),
            }
        )
        info = {
            **terms,
            "is_success": success,
            "angle": self.angle,
            "angle_error": error,
            "settled_time": self._settled_steps / self.policy_hz,
            "peak_force": self._peak,
            "fingers_touching": object_contacts(self.data, self._geom, self._geom_finger, self.n)[0],
            "target_angle": self.target_angle,
        }
        return float(reward), False, info

"""``DLRHit/FingerSlide-v0``: wipe the index fingertip 3–5 cm along a table while holding 2 N on it."""

from __future__ import annotations

import numpy as np

from ..sim.arrays import norm
from ..sim.params import DISTAL_MAP
from ..sim.workspace import solve_ik
from .base import DLRHitEnv
from .controls import POSITION_BOUND
from .observations import FORCE_BOUND


class FingerSlideEnv(DLRHitEnv):
    """Index finger over a table (palm down); press on it with F* = 2 N and slide to a goal point.

    Why the table: the index fingertip's workspace cut by a horizontal plane 9–10 cm below the palm spans
    about 9 cm along the finger (world x) but only 3 cm sideways, and a wall facing the pad leaves less
    than 2 cm of stroke — a 3–5 cm wiping stroke fits only along x on a table under the finger.  Per
    episode: table height 110 ± 2 mm (world z), stroke length L ∈ [3, 5] cm, direction ±x (toward or away
    from the palm) turned by up to ±8°, stroke centre x ∈ [122, 128] mm, y ∈ [36, 44] mm (closer to the
    palm the curled finger loses its sideways authority: the abduction axis passes 2 cm from the tip).  The finger
    starts 8 mm above the start point.  The goal point lies on the table (it tells the policy the table
    height, as a vision system would).  The other objects of the table scene are parked out of the way.
    The table is rigid and smooth (μ = 0.15, ``contact_friction``); by default x_d moves linearly over each
    step (``target_interpolation="linear"``): on a rigid table both matter — a fingertip dragged at 2 N
    chatters above μ ≈ 0.25, and a 25 Hz step of x_d jolts it from stick to slip at every step.

    ========================  =============================================================================
    fingers                   ("index",); scene "table"
    action                    3 / 6 / 9 in [−1, 1] (see :mod:`dlrhit_gym.envs.base`)
    observation               24 per finger (impedance) + ``goal`` (3, m) + ``target_force`` (1, N) +
                              ``surface_normal`` (3) + ``normal_force_estimate`` (1, N, sensed) +
                              ``stroke_start`` (3, m) + the stroke's progress so far, sensed:
                              ``wiped_distance_estimate`` (1, m) and ``band_fraction_estimate`` (1)
    privileged extras         true fingertip position and force (3 + 3), ``surface_point`` (3),
                              ``normal_force`` (1, N, true)
    reward                    −100 · max(d_goal, d_unwiped) − 2 · mean ‖F_n − F*‖ + 10 · success per step:
                              d_goal the in-plane distance of the TRUE fingertip to the goal [m],
                              d_unwiped = max(0, 0.8 L − wiped distance) the part of the required stroke
                              not yet wiped in the force band (reaching the goal pays only once it was
                              wiped there), the force error averaged over the step's 250 Hz samples (TRUE
                              F_n), success = 1 while the success test passes (``success_reward``): the
                              dense terms alone rank a faster stroke that misses the test above the
                              scripted wipe that passes it
    success (``is_success``)  d_goal < 5 mm and ‖F_n − F*‖ < 0.3 N now, and since the first in-band sample
                              ≥ 90 % of the 250 Hz force samples within ±0.3 N, and ≥ 80 % of L travelled
                              (in-plane) between in-band samples — i.e. the stroke was wiped, not flown
    Markov                    reward and success depend on the fingertip (``tip_position``), the force
                              (``normal_force_estimate``), ``goal`` and the stroke so far: the progress
                              components are the score's own tally (:class:`WipeTally`) over the sensed
                              force and x(q̄(θ)) at the same 250 Hz ticks, so they follow ``info``'s
                              ``wiped_distance`` and ``band_fraction`` up to sensor error
    episode                   4 s = 100 steps at 25 Hz; never terminates early
    info metrics              ``goal_distance`` (m), ``normal_force``, ``force_error`` (N), ``band_fraction``,
                              ``wiped_distance`` (m), ``wiped_fraction`` (of L), ``stroke_length`` (m),
                              ``target_force``
    ========================  =============================================================================
    """

    scene = "table"
    task_fingers = ("index",)
    episode_seconds = 4.0
    default_stiffness = 300.0
    force_sample_hz = 250.0
    target_force_value = 2.0  # N
    force_tolerance = 0.3  # N
    goal_tolerance = 0.005  # m
    band_fraction_required = 0.9
    wiped_fraction_required = 0.8
    table_height = (0.108, 0.112)  # m, world z of the table top
    stroke_length = (0.03, 0.05)  # m
    stroke_centre_x = (0.122, 0.128)
    stroke_centre_y = (0.036, 0.044)
    max_turn = np.deg2rad(8.0)
    hover = 0.008  # m above the start point at reset
    # sliding friction of the table (it sets the contact's: HandParams.contact): a smooth (lacquered, glass)
    # surface [E].  The rigid table makes the finger chatter above μ ≈ 0.25 (see ContactParams)
    contact_friction = 0.15
    default_target_interpolation = "linear"  # x_d ramps over each step: a 25 Hz step of x_d is a stick-slip jolt
    success_reward = 10.0  # per step while the success test passes: without it a faster, sloppier stroke scores higher
    parameters = {
        "target_force_value": "normal force F* to hold [N]",
        "force_tolerance": "the force band ±[N]",
        "goal_tolerance": "in-plane distance to the goal of success [m]",
        "band_fraction_required": "fraction of force samples in the band that success needs",
        "wiped_fraction_required": "fraction of the stroke wiped in the band that success needs",
        "table_height": "world z of the table top drawn from [m]",
        "stroke_length": "stroke length L drawn from [m]",
        "stroke_centre_x": "world x of the stroke centre drawn from [m]",
        "stroke_centre_y": "world y of the stroke centre drawn from [m]",
        "max_turn": "stroke direction turned by up to this [rad]",
        "hover": "height of the fingertip above the start point at reset [m]",
        "contact_friction": "sliding friction of the table",
        "success_reward": "reward per step while the success test passes",
    }
    # Levels: a rougher table.  The drag μ F* grows, and the tip sticks and slips: the scripted wipe chatters
    # out of the force band (band fraction 0.80-0.91 at μ = 0.25, 0.9 needed); a slower stroke holds it longer
    levels = ({}, {"contact_friction": 0.2}, {"contact_friction": 0.25})
    camera_config = {"lookat": (0.12, 0.04, 0.12), "distance": 0.24, "azimuth": 135.0, "elevation": -25.0}

    def _setup(self):
        self._objects = [self.model.body(name).id for name in ("object_sphere", "object_cylinder", "object_box")]
        m = self.model
        m.geom_friction[m.geom("surface").id, 0] = self.contact_friction

    # ------------------------------------------------------------------ episode
    def _reset_posture(self, rng):
        for _ in range(100):
            z = rng.uniform(*self.table_height)
            length = rng.uniform(*self.stroke_length)
            sign = rng.choice([-1.0, 1.0])
            turn = rng.uniform(-self.max_turn, self.max_turn)
            u = sign * np.array([np.cos(turn), np.sin(turn), 0.0])
            centre = np.array([rng.uniform(*self.stroke_centre_x), rng.uniform(*self.stroke_centre_y), z])
            start, goal = centre - 0.5 * length * u, centre + 0.5 * length * u
            # the pad point over the start, with the lowest point of the fingertip capsule `hover` above the table
            target = start + [0.0, 0.0, self.hover]
            q = self.hand_default_posture()
            for _ in range(3):
                q, err = solve_ik(self.hand, 0, target, q)
                target[2] += z + self.hover - self.lowest_tip_point(q)
            if err < 1e-4 and abs(self.lowest_tip_point(q) - z - self.hover) < 2e-4 and self._reachable(goal, q):
                break
        self.stroke = (start, goal, length, z)
        return q[None]

    def _reachable(self, goal: np.ndarray, q0: np.ndarray) -> bool:
        """Whether the pad point can sit over ``goal`` with the fingertip capsule 1 mm into the table."""
        target = goal + [0.0, 0.0, 0.0]
        q = q0
        for _ in range(3):
            q, err = solve_ik(self.hand, 0, target, q)
            target[2] += goal[2] - 0.001 - self.lowest_tip_point(q)
        return err < 1e-4 and abs(self.lowest_tip_point(q) - goal[2] + 0.001) < 2e-4

    def lowest_tip_point(self, q: np.ndarray) -> float:
        """World z of the lowest point of the index fingertip capsule at joint posture ``q`` (3,)."""
        R, P, *_ = self.hand.chains.forward(0, DISTAL_MAP @ q)
        end = P[2] + self._tip_length * R[2][:, 0]
        return min(P[2][2], end[2]) - self._tip_radius

    def hand_default_posture(self) -> np.ndarray:
        return np.array(self.hand.params.posture.reset["index"], float)

    def _reset_task(self, rng, options):
        park_objects(self, self._objects)
        start, goal, length, z = self.stroke
        self.hand.set_surface([start[0], start[1], z], [0.0, 0.0, 1.0])
        self.goal, self.start, self.length = goal, start, length
        self.target_force = self.target_force_value
        self._normal_force = 0.0
        self._sample_normals[0] = (0.0, 0.0, 1.0)  # the sensed force where the table touches the fingertip
        self._step_force_error = _NO_SAMPLES
        self._wipe = WipeTally()  # TRUE force and pad position: reward and success
        self._sensed_wipe = WipeTally()  # sensed force and x(q̄(θ)): the observation

    def _before_step(self):
        self._step_force_error = _NO_SAMPLES

    def _on_samples(self, samples):
        fn = samples.force[:, 0, 2]
        self._normal_force = float(fn[-1])
        self._step_force_error = np.abs(fn - self.target_force)  # a step's samples (one run_sampled per step)
        self._wipe.add(fn, samples.tip[:, 0, :2], self.target_force, self.force_tolerance)
        fn_hat = samples.force_estimate[:, 0, 2]
        self._sensed_wipe.add(fn_hat, samples.tip_theta[:, 0, :2], self.target_force, self.force_tolerance)

    def render_markers(self):
        return [(self.start, (0.9, 0.6, 0.1, 0.8)), (self.goal, (0.1, 0.8, 0.2, 0.8))]

    # ------------------------------------------------------------------ observation and score
    def _task_observation(self):
        return {
            "goal": (self.goal, -POSITION_BOUND, POSITION_BOUND),
            "target_force": (self.target_force, 0.0, FORCE_BOUND),
            "surface_normal": (np.array([0.0, 0.0, 1.0]), -1.0, 1.0),
            "normal_force_estimate": (float(self._sensed_surface_force[0, 2]), -FORCE_BOUND, FORCE_BOUND),
            "stroke_start": (self.start, -POSITION_BOUND, POSITION_BOUND),
            "wiped_distance_estimate": (self._sensed_wipe.wiped, 0.0, POSITION_BOUND),
            "band_fraction_estimate": (self._sensed_wipe.band_fraction, 0.0, 1.0),
        }

    def _task_privileged_observation(self):
        return {
            "surface_point": (self.hand.surface.point, -POSITION_BOUND, POSITION_BOUND),
            "normal_force": (self._normal_force, -FORCE_BOUND, FORCE_BOUND),
        }

    def _evaluate(self):
        tip = self.hand.tip_position()[0]
        d = norm(tip[:2] - self.goal[:2])
        fn, fs = self._normal_force, self.target_force
        frac, wiped = self._wipe.band_fraction, self._wipe.wiped
        success = (
            d < self.goal_tolerance
            and abs(fn - fs) < self.force_tolerance
            and frac >= self.band_fraction_required
            and wiped >= self.wiped_fraction_required * self.length
        )
        unwiped = max(0.0, self.wiped_fraction_required * self.length - wiped)
        force_error = self._step_force_error.mean() if self._step_force_error.size else abs(fn - fs)
        reward, terms = self.reward_from_terms(
            {
                "progress": -100.0 * max(d, unwiped),
                "force": -2.0 * force_error,
                "success": self.success_reward * success,
            }
        )
        info = {
            **terms,
            "is_success": success,
            "goal_distance": d,
            "normal_force": fn,
            "force_error": fn - fs,
            "band_fraction": frac,
            "wiped_distance": wiped,
            "wiped_fraction": wiped / self.length,
            "stroke_length": self.length,
            "target_force": fs,
        }
        return float(reward), False, info


_NO_SAMPLES = np.zeros(0)


class WipeTally:
    """The running score of a stroke over force samples: the fraction of samples within the force band since
    the first in-band one, and the in-plane distance travelled between consecutive in-band samples."""

    def __init__(self):
        self.started = False
        self.samples = self.in_band = 0
        self.wiped = 0.0
        self._last_xy: np.ndarray | None = None

    @property
    def band_fraction(self) -> float:
        return self.in_band / self.samples if self.samples else 0.0

    def add(self, normal_force: np.ndarray, xy: np.ndarray, target: float, tolerance: float) -> None:
        """Samples of the normal force (S,) [N] and the fingertip's in-plane position (S,2) [m]."""
        for band, p in zip((np.abs(normal_force - target) < tolerance).tolist(), xy, strict=True):
            if band:
                self.started = True
                if self._last_xy is not None:
                    self.wiped += float(np.linalg.norm(p - self._last_xy))
                self._last_xy = p
            else:
                self._last_xy = None
            if self.started:
                self.samples += 1
                self.in_band += band


def park_objects(env: DLRHitEnv, bodies, keep: int | None = None) -> None:
    """Take the free objects ``bodies`` (body ids) out of the scene, except ``keep``: invisible, without
    collisions, and held still by a large damping on their free joints, far below the floor."""
    m, d = env.model, env.data
    for k, b in enumerate(bodies):
        if b == keep:
            continue
        jnt = m.body_jntadr[b]
        qadr, dadr = m.jnt_qposadr[jnt], m.jnt_dofadr[jnt]
        d.qpos[qadr : qadr + 7] = (0.3 * k, 0.5, -1.0, 1.0, 0.0, 0.0, 0.0)
        d.qvel[dadr : dadr + 6] = 0.0
        m.dof_damping[dadr : dadr + 6] = 1e6
        geoms = np.flatnonzero(m.geom_bodyid == b)
        m.geom_contype[geoms] = 0
        m.geom_conaffinity[geoms] = 0
        m.geom_rgba[geoms, 3] = 0.0

"""``DLRHit/FingerPress-v0``: press a shifted, tilted wall with a target normal force."""

from __future__ import annotations

import numpy as np

from .adaptation import draw_log_uniform, is_on, spring_mounted
from .base import DLRHitEnv
from .controls import POSITION_BOUND
from .observations import FORCE_BOUND


def rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """``v`` rotated by ``angle`` [rad] about the unit ``axis`` (Rodrigues)."""
    c, s = np.cos(angle), np.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * (axis @ v) * (1.0 - c)


def band_streak(streak: int, force: np.ndarray, target: float, tolerance: float) -> int:
    """The count of consecutive samples within ``target ± tolerance`` after ``force``'s samples, in order."""
    for value in force.tolist():  # a dozen samples a step: a loop of floats beats numpy's calls
        streak = streak + 1 if abs(value - target) < tolerance else 0  # NaN counts as out of the band
    return streak


class FingerPressEnv(DLRHitEnv):
    """Index finger and a rigid wall facing its pad; reach a target normal force and hold it.

    Per episode the wall (the paper's Fig. 3 setup: 11 mm from the pad) is moved by δ ∈ [−4, 4] mm along
    its normal and tilted by up to 15° about a random axis in its plane; the target force F* is drawn from
    [1, 5] N.  The policy is told F* and the wall normal n (the task: "press along n"), not where the wall
    is — it finds the wall by touch.  F_n is the TRUE contact force on the fingertip along n, sampled at
    250 Hz inside each step (``force_sample_hz``).

    ========================  =============================================================================
    fingers                   ("index",); scene "wall"
    action                    3 / 6 / 9 in [−1, 1] (see :mod:`dlrhit_gym.envs.base`)
    observation               24 per finger (impedance) + ``target_force`` (1, N) + ``surface_normal``
                              (3, world, toward the finger) + ``normal_force_estimate`` (1, N: the sensed
                              fingertip force along n) + ``hold_estimate`` (1, s: the sensed in-band streak,
                              capped at ``hold_seconds``) + ``peak_force_estimate`` (1, N: the largest sensed F_n
                              since reset, capped at ``force_limit``)
    privileged extras         true fingertip position and force (3 + 3), ``surface_point`` (3, m),
                              ``normal_force`` (1, N, true)
    reward                    −‖F_n − F*‖ − 100 · gap − max(0, F_peak − 8 N) per step, gap = distance
                              fingertip–wall [m] while not touching, F_peak the step's largest F_n
    success (``is_success``)  ‖F_n − F*‖ < 0.25 N at every sample of the last 0.5 s and F_n never above 8 N
                              since reset (evaluated every step; read it at the episode's end)
    episode                   3 s = 75 steps at 25 Hz; never terminates early
    info metrics              ``normal_force`` (N), ``force_error`` (N), ``peak_force`` (N, episode max),
                              ``in_band_time`` (s of the current streak within ±0.25 N), ``target_force``,
                              ``gap`` (m)
    Markov                    reward and success depend on F_n (``normal_force_estimate``), the gap (found
                              by touch from ``index/tip_position``), the in-band streak up to
                              ``hold_seconds`` (``hold_estimate``) and the peak F_n up to 8 N
                              (``peak_force_estimate``); the tallies are made from the torque sensors'
                              force estimate at the same 250 Hz ticks as the TRUE ones of success
    ========================  =============================================================================

    ``reset(options={"target_force": F})`` sets F* instead of drawing it.

    Level 3 (adaptation) mounts the wall on a spring along its normal (:class:`~dlrhit_gym.sim.params.SurfaceMount`:
    a 20 g plate on a slide joint, damping ratio 0.3, 40 mm of travel) whose stiffness k is drawn per episode
    log-uniform from ``surface_stiffness`` = [300, 20 000] N/m (a foam pad to a stiff spring; the fingertip
    contact itself, about 60 kN/m, is in series).  k is never in the observation, not even with
    ``privileged=True`` (whose extras are the contact state, not the task's properties): the policy feels it,
    from the sensed force against the encoder-based fingertip position within the first contact (1 N more
    presses a 300 N/m wall 3.3 mm, a 20 000 N/m one 0.07 mm).  ``info["task_params"]`` reports it
    (``{"surface_stiffness": k}``) for evaluation and analysis only.  The range is checked when the env is
    built: it must lie within the mount's ``safe_stiffness`` [200, 50 000] N/m (ValueError).
    """

    scene = "wall"
    task_fingers = ("index",)
    episode_seconds = 3.0
    default_stiffness = 300.0
    force_sample_hz = 250.0
    force_range = (1.0, 5.0)  # N, F*
    force_tolerance = 0.25  # N
    hold_seconds = 0.5
    force_limit = 8.0  # N
    wall_distance = 0.011  # m, nominal pad–wall distance (the paper's Fig. 3)
    wall_shift = 0.004  # m, ± along the normal
    max_tilt = np.deg2rad(15.0)
    surface_stiffness = (0.0, 0.0)  # N/m, the wall's spring mount (log-uniform); (0, 0): a rigid wall
    tally_components = ("hold_estimate", "peak_force_estimate")
    parameters = {
        "force_range": "target normal force F* drawn from [N]",
        "force_tolerance": "the band ‖F_n − F*‖ of success [N]",
        "hold_seconds": "time in the band that success needs [s]",
        "force_limit": "largest normal force allowed [N]",
        "wall_distance": "nominal pad–wall distance at reset [m] (Fig. 3)",
        "wall_shift": "wall shifted by up to ± this along its normal [m]",
        "max_tilt": "wall tilted by up to this [rad]",
        "surface_stiffness": "the wall's spring mount: stiffness drawn log-uniform from [N/m]; (0, 0): rigid",
    }
    # Levels: the target comes closer to the force limit, so the approach and the force ramp must not overshoot
    # (the scripted press, integrating the force error at gain 0.5, overshoots F* = 5-7.5 N by 2.1-2.8 N),
    # and the wall lies further off and more tilted
    levels = (
        {},
        {"force_range": (3.0, 6.5)},
        {"force_range": (5.0, 7.5), "wall_shift": 0.006, "max_tilt": float(np.deg2rad(25.0))},
        # adaptation: level 2's wall on a spring of unseen stiffness, and 2.4 s of the 3 s to hold F*: the press
        # must reach F* within about 0.6 s of the reset.  A soft wall wants x_d far beyond the contact at once, a
        # stiff one overshoots the 8 N limit with the same depth (benchmarks/results/adaptation)
        {
            "force_range": (5.0, 7.5),
            "wall_shift": 0.006,
            "max_tilt": float(np.deg2rad(25.0)),
            "hold_seconds": 2.4,
            "surface_stiffness": (300.0, 20_000.0),
        },
    )
    # side-on to the wall (whose normal is about world +x): the pad, the wall face and the contact in view
    camera_config = {"lookat": (0.15, 0.04, 0.135), "distance": 0.15, "azimuth": 90.0, "elevation": -10.0}

    def _plant_params(self, params):
        return spring_mounted(params, self.surface_stiffness)

    def _setup(self):
        self.task_params: dict[str, float] = {}
        self._tip_body = self.hand.index.distal_body[0]
        self._tip_len = self.hand.params.geometry.distal_length
        self._tip_radius = self.hand.params.geometry.tip_radius
        self._surface_geom = self.model.geom("surface").id
        self._tip_xpos = self.data.xpos[self._tip_body]  # views of MjData (its arrays never move)
        self._tip_xmat = self.data.xmat[self._tip_body]

    # ------------------------------------------------------------------ episode
    def _reset_task(self, rng, options):
        h = self.hand
        tip = h.tip_position()[0]
        pad = self.data.xmat[self._tip_body].reshape(3, 3)[:, 1].copy()
        q_now = h.joint_positions()[:, :3]
        for _ in range(100):
            dist = self.wall_distance + rng.uniform(-self.wall_shift, self.wall_shift)
            n = -pad
            axis = np.cross(n, rng.normal(size=3))
            axis /= np.linalg.norm(axis)
            n = rotate(n, axis, rng.uniform(0.0, self.max_tilt))
            point = tip + dist * pad
            h.set_surface(point, n)  # the wall (30 x 30 mm) is centred on the pad
            if not self.posture_collides(q_now, clearance=0.003):
                break
        self.surface_point, self.surface_normal = point, n
        if is_on(self.surface_stiffness):  # level 3: the wall's spring, unseen
            self.task_params = {"surface_stiffness": draw_log_uniform(rng, self.surface_stiffness)}
            h.set_surface_stiffness(self.task_params["surface_stiffness"])
        self.target_force = float(rng.uniform(*self.force_range))
        if options and "target_force" in options:
            self.target_force = float(options["target_force"])
        self._peak = 0.0
        self._step_peak = 0.0
        self._streak = 0
        self._sensed_peak = 0.0  # the tallies of the torque sensors' estimate: the observation
        self._sensed_streak = 0
        self._normal_force = 0.0
        self._sample_normals[0] = n  # the sensed force where the wall touches the fingertip
        self._hold_samples = int(np.ceil(self.hold_seconds / self._sample_dt - 1e-9))

    def _before_step(self):
        self._step_peak = 0.0

    def _on_samples(self, samples):
        fn = samples.force[:, 0] @ self.surface_normal
        self._normal_force = float(fn[-1])
        self._step_peak = max(self._step_peak, float(fn.max()))
        self._peak = max(self._peak, self._step_peak)
        self._streak = band_streak(self._streak, fn, self.target_force, self.force_tolerance)
        fn_hat = samples.force_estimate[:, 0] @ self.surface_normal
        self._sensed_peak = max(self._sensed_peak, float(fn_hat.max()))
        self._sensed_streak = band_streak(self._sensed_streak, fn_hat, self.target_force, self.force_tolerance)

    def gap(self) -> float:
        """Distance between the fingertip capsule and the wall plane [m] (0 when touching)."""
        x = self._tip_xpos
        axis = self._tip_xmat.reshape(3, 3)[:, 0]
        ends = np.array([x, x + self._tip_len * axis])
        return max(0.0, float(np.min((ends - self.surface_point) @ self.surface_normal)) - self._tip_radius)

    # ------------------------------------------------------------------ observation and score
    def _task_observation(self):
        return {
            "target_force": (self.target_force, 0.0, FORCE_BOUND),
            "surface_normal": (self.surface_normal, -1.0, 1.0),
            "normal_force_estimate": (
                float(self._sensed_surface_force[0] @ self.surface_normal),
                -FORCE_BOUND,
                FORCE_BOUND,
            ),
            "hold_estimate": (min(self._sensed_streak * self._sample_dt, self.hold_seconds), 0.0, self.hold_seconds),
            "peak_force_estimate": (min(self._sensed_peak, self.force_limit), 0.0, self.force_limit),
        }

    def _task_privileged_observation(self):
        return {
            "surface_point": (self.surface_point, -POSITION_BOUND, POSITION_BOUND),
            "normal_force": (self._normal_force, -FORCE_BOUND, FORCE_BOUND),
        }

    def _evaluate(self):
        fn, fs = self._normal_force, self.target_force
        gap = self.gap() if fn <= 0.0 else 0.0
        success = self._peak <= self.force_limit and self._streak >= self._hold_samples
        reward, terms = self.reward_from_terms(
            {
                "force_error": -abs(fn - fs),
                "gap": -100.0 * gap,
                "force_excess": -max(0.0, self._step_peak - self.force_limit),
            }
        )
        info = {
            **terms,
            "is_success": success,
            "normal_force": fn,
            "force_error": fn - fs,
            "peak_force": self._peak,
            "in_band_time": self._streak * self._sample_dt,
            "target_force": fs,
            "gap": gap,
        }
        if self.task_params:
            info["task_params"] = dict(self.task_params)  # for evaluation only: never in the observation
        return float(reward), False, info

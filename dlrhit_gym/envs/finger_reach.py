"""``DLRHit/FingerReach-v0``: move the index fingertip to a random reachable point in free space."""

from __future__ import annotations

import numpy as np

from ..sim.arrays import norm
from .base import DLRHitEnv


class FingerReachEnv(DLRHitEnv):
    """Index finger in free space; reach a random point of its workspace and hold it there.

    The goal is the forward kinematics of a joint posture drawn uniformly inside the joint limits (10 %
    margin on each range), at least 1 cm from the start and collision free, so every goal is reachable.

    ========================  =============================================================================
    fingers                   ("index",); scene "free"
    action                    3 (fixed) / 6 (variable_kp) / 9 (variable) in [−1, 1] — see
                              :mod:`dlrhit_gym.envs.base`
    observation               24 per finger (impedance; 18 otherwise) + ``goal`` (3, m, world)
    privileged extras         true fingertip position (3) and contact force (3)
    reward                    distance = −100 · ‖x_tip − goal‖ (distance in cm, TRUE fingertip), success =
                              1 while the fingertip is within the success distance (``success_reward``):
                              the distance alone ranks a fast reach that ends 2.2 mm off above a
                              reach that passes the test after a 0.4 s approach
    success (``is_success``)  TRUE fingertip within 2 mm of the goal
    episode                   2 s = 50 steps at 25 Hz (TimeLimit); never terminates early
    info metrics              ``distance`` (true, m), ``sensed_distance`` (encoder-based, m), ``goal``
    ========================  =============================================================================

    ``reset(options={"goal": xyz})`` sets the goal instead of drawing it.
    """

    scene = "free"
    task_fingers = ("index",)
    episode_seconds = 2.0
    default_stiffness = 500.0
    success_distance = 0.002
    success_reward = 1.0  # per step within the success distance: the distance alone pays speed over precision
    parameters = {
        "success_distance": "fingertip–goal distance of success [m]",
        "success_reward": "reward per step within the success distance",
    }
    camera_config = {"lookat": (0.14, 0.045, 0.14), "distance": 0.28, "azimuth": 100.0, "elevation": -15.0}

    def _reset_task(self, rng, options):
        start = self.hand.tip_position()[0]
        goal = None
        for _ in range(200):
            q = self.sample_posture(rng, margin=0.1)
            cand = self.tips_at(q)[0]
            if np.linalg.norm(cand - start) >= 0.01 and not self.posture_collides(q):
                goal = cand
                break
        if options and "goal" in options:
            goal = np.asarray(options["goal"], float).reshape(3)
        self.goal = goal if goal is not None else cand

    def render_markers(self):
        return [(self.goal, (0.1, 0.8, 0.2, 0.8))]

    def _task_observation(self):
        return {"goal": (self.goal, -1.0, 1.0)}

    def _evaluate(self):
        d = norm(self.hand.tip_position()[0] - self.goal)
        sensed = norm(self.hand.controller_tip_position()[0] - self.goal)
        success = d < self.success_distance
        reward, terms = self.reward_from_terms({"distance": -100.0 * d, "success": self.success_reward * success})
        info = {
            "is_success": success,
            "distance": d,
            "sensed_distance": sensed,
            "goal": self.goal.copy(),
            **terms,
        }
        return reward, False, info

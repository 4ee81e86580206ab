"""``DLRHit/HandReach-v0`` / ``DLRHit/HandReachDense-v0``: all five fingertips to a 15-D goal (HER-ready)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from .base import DLRHitEnv, check_choice
from .controls import POSITION_BOUND

REWARD_TYPES = ("sparse", "dense")


def goal_distance(goal_a: np.ndarray, goal_b: np.ndarray) -> np.ndarray:
    """Euclidean norm of the whole 15-D difference (as Gymnasium-Robotics' HandReach), batched on axis −1."""
    return np.linalg.norm(np.asarray(goal_a, float) - np.asarray(goal_b, float), axis=-1)


class HandReachEnv(DLRHitEnv):
    """All five fingers in free space; bring the fingertips to a random 15-D goal — goal-conditioned in the
    convention of Gymnasium-Robotics' ``HandReach`` so that HER and its results carry over.

    The goal is the forward kinematics of five joint postures drawn uniformly inside the joint limits (10 %
    margin), kept only if no two fingers (nor a finger and the palm) come closer than 3 mm there — every
    goal is reachable.

    ========================  =============================================================================
    fingers                   all five (thumb, index, middle, ring, little); scene "free"
    action                    15 (fixed) / 30 (variable_kp) / 45 (variable) in [−1, 1]
    observation (Dict)        ``observation``: 24 per finger (impedance; 18 otherwise) as in
                              :mod:`dlrhit_gym.envs.base` (+ true tips and forces with ``privileged``);
                              ``achieved_goal`` (15, m): the fingertips x(q̄(θ)) from the encoders, fingers
                              in model order; ``desired_goal`` (15, m)
    reward                    ``compute_reward``, vectorised over a batch: sparse −1 if ‖achieved − desired‖
                              > 0.01 m else 0 (float32, as Gymnasium-Robotics); dense −‖achieved − desired‖ [m]
    success (``is_success``)  ‖x_tip − desired‖ < 0.01 m over the 15-D vector of TRUE fingertips
    episode                   2 s = 50 steps at 25 Hz (as HandReach); never terminates early
    info metrics              ``distance`` (true, m), ``sensed_distance`` (from achieved_goal, m)
    ========================  =============================================================================

    ``reward_type``: "sparse" (``DLRHit/HandReach-v0``) or "dense" (``DLRHit/HandReachDense-v0``);
    ``reset(options={"goal": g})`` sets the 15-D goal instead of drawing it.
    """

    scene = "free"
    task_fingers = ("thumb", "index", "middle", "ring", "little")
    episode_seconds = 2.0
    default_stiffness = 500.0
    distance_threshold = 0.01
    goal_clearance = 0.003
    parameters = {
        "distance_threshold": "15-D fingertip distance of success [m]",
        "goal_clearance": "least distance between fingers in a goal posture [m]",
    }
    camera_config = {"lookat": (0.15, 0.0, 0.15), "distance": 0.35, "azimuth": 150.0, "elevation": -25.0}

    def __init__(self, reward_type: str = "sparse", **kwargs):
        check_choice("reward_type", reward_type, REWARD_TYPES)
        self.reward_type = reward_type
        super().__init__(**kwargs)

    def _make_observation_space(self):
        goal = spaces.Box(-POSITION_BOUND, POSITION_BOUND, shape=(3 * self.n,), dtype=np.float64)
        return spaces.Dict(
            {
                "observation": spaces.Box(self.obs_low, self.obs_high, dtype=np.float64),
                "achieved_goal": goal,
                "desired_goal": goal,
            }
        )

    def _reset_task(self, rng, options):
        q = None
        for _ in range(200):
            q = self.sample_posture(rng, margin=0.1)
            if not self.posture_collides(q, clearance=self.goal_clearance):
                break
        self.goal = self.tips_at(q).ravel()
        if options and "goal" in options:
            self.goal = np.asarray(options["goal"], float).reshape(3 * self.n)

    def render_markers(self):
        return [(g, (0.1, 0.8, 0.2, 0.8)) for g in self.goal.reshape(-1, 3)]

    def _get_obs(self):
        flat = super()._get_obs()
        achieved = np.clip(self.hand.controller_tip_position().ravel(), -POSITION_BOUND, POSITION_BOUND)
        return {"observation": flat, "achieved_goal": achieved, "desired_goal": self.goal.copy()}

    def compute_reward(self, achieved_goal, desired_goal, info):
        """Reward of (batches of) goals; ``info`` is unused (HER passes an array of dicts)."""
        d = goal_distance(achieved_goal, desired_goal)
        if self.reward_type == "sparse":
            return -(d > self.distance_threshold).astype(np.float32)
        return -d

    def _evaluate(self):
        achieved = np.clip(self.hand.controller_tip_position().ravel(), -POSITION_BOUND, POSITION_BOUND)
        d_true = float(goal_distance(self.hand.tip_position().ravel(), self.goal))
        reward, terms = self.reward_from_terms({"goal": float(self.compute_reward(achieved, self.goal, None))})
        info = {
            **terms,
            "is_success": d_true < self.distance_threshold,
            "distance": d_true,
            "sensed_distance": float(goal_distance(achieved, self.goal)),
        }
        return reward, False, info

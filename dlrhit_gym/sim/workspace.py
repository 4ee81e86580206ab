"""The fingertip workspace of the controller's model: joint limits, the box each fingertip can reach, and
inverse kinematics onto it (used by the envs for goals, x_d bounds and scripted policies)."""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from .arrays import norm
from .hand import Hand
from .params import DISTAL_MAP, HandParams

_WORKSPACE_CACHE: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
_IK_DAMPING = 1e-6 * np.eye(3)  # of the Gauss-Newton step of solve_ik


def joint_limits(params: HandParams) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper limits (3,) of q = (abduction, flexion, middle) [rad]."""
    g = params.geometry
    lims = np.array([g.abduction_range, g.flexion_range, g.middle_range], float)
    return lims[:, 0].copy(), lims[:, 1].copy()


def fingertip_box(hand: Hand, points: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box (lo, hi), each (n,3), around every finger's fingertip workspace [m].

    Forward kinematics of the controller's model over a ``points``³ grid of joint postures within the
    limits (the box is cached per finger set).
    """
    key = (hand.fingers, points)
    if key not in _WORKSPACE_CACHE:
        lo, hi = joint_limits(hand.params)
        grid = np.stack(np.meshgrid(*[np.linspace(lo[k], hi[k], points) for k in range(3)], indexing="ij"), -1)
        grid = grid.reshape(-1, 3)
        los, his = [], []
        for f in range(hand.n):
            tips = np.array([hand.chains.tip_position(f, DISTAL_MAP @ q) for q in grid])
            los.append(tips.min(0))
            his.append(tips.max(0))
        _WORKSPACE_CACHE[key] = (np.array(los), np.array(his))
    lo, hi = _WORKSPACE_CACHE[key]
    return lo.copy(), hi.copy()


def solve_ik(hand: Hand, f: int, target, q0, iterations: int = 50, tol: float = 1e-6) -> tuple[np.ndarray, float]:
    """Joint posture q (3,) of finger ``f`` whose (model) fingertip reaches ``target``, within the limits.

    Damped Gauss–Newton on the controller's kinematics from ``q0``; returns (q, residual distance [m]).
    """
    lo, hi = joint_limits(hand.params)
    q = np.clip(np.asarray(q0, float).copy(), lo, hi)
    target = np.asarray(target, float)
    err = np.inf
    # FingerSlide's reset takes ~1000 steps of this loop: one forward pass each, np.linalg.norm's own
    # sqrt(e·e) (norm) and np.clip's min/max without their wrappers (the same numbers)
    for _ in range(iterations):
        q4 = DISTAL_MAP @ q
        x, J4 = hand.chains.tip_position_and_jacobian(f, q4)
        e = target - x
        err = norm(e)
        if err < tol:
            break
        J = J4 @ DISTAL_MAP
        dq = J.T @ np.linalg.solve(J @ J.T + _IK_DAMPING, e)
        q = np.minimum(np.maximum(q + dq, lo), hi)
    return q, err


class CollisionCheck:
    """Whether the hand at joint postures q (n,3) comes closer than ``clearance`` [m] to itself or to the
    scene (surface, objects) as they are placed now: MuJoCo's collision detection on a scratch copy of the
    model whose geom margins are the clearance (the hand's state is not touched)."""

    def __init__(self, hand: Hand):
        self.hand = hand
        self._scratch = None

    def __call__(self, q: np.ndarray, clearance: float = 0.002) -> bool:
        hand = self.hand
        if self._scratch is None or self._scratch[2] != clearance:
            m = copy.deepcopy(hand.model)
            m.geom_margin[:] = clearance / 2  # MuJoCo adds the margins of the two geoms of a pair
            self._scratch = (m, mujoco.MjData(m), clearance)
        m, d, _ = self._scratch
        for k in ("geom_size", "geom_rbound", "geom_aabb", "geom_contype", "geom_conaffinity"):
            getattr(m, k)[:] = getattr(hand.model, k)
        d.qpos[:] = hand.data.qpos
        d.mocap_pos[:], d.mocap_quat[:] = hand.data.mocap_pos, hand.data.mocap_quat
        for f in range(hand.n):
            d.qpos[hand.index.link_qpos[f]] = DISTAL_MAP @ q[f]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        if d.ncon == 0:
            return False
        finger = np.isin(m.geom_bodyid, hand.index.link_body.ravel())
        return bool(np.any(finger[d.contact.geom1] | finger[d.contact.geom2]))

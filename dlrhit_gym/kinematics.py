"""Finger kinematics and statics on motor positions: x(θ), J_x(θ), g(q), M(q) and q̄(θ).

Compiled (numba) functions for the 5 kHz loop, one finger at a time; their constants come from the
compiled ``MjModel`` (:class:`FingerChains`), so the controller's model and the plant share one
geometry.  Joint coordinates ``q3 = (abduction, flexion, middle)`` map onto the four link joints by
``S`` (distal = middle) and onto motor coordinates by ``θ = L q3`` (1)–(3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np
from numba import njit

from .params import COUPLING

JOINT_LINK = np.array([0, 0, 1, 2])  # which link body carries each of the 4 joints
L_INV = np.linalg.inv(COUPLING)


@njit(cache=True)
def _post_rotate(Rm, axis, angle):
    """Rm ← Rm · Rot(axis, angle) in place (Rodrigues; ``axis`` a unit vector in the frame of Rm)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = axis[0], axis[1], axis[2]
    t = 1.0 - c
    r00, r01, r02 = c + x * x * t, x * y * t - z * s, x * z * t + y * s
    r10, r11, r12 = y * x * t + z * s, c + y * y * t, y * z * t - x * s
    r20, r21, r22 = z * x * t - y * s, z * y * t + x * s, c + z * z * t
    for i in range(3):
        a0, a1, a2 = Rm[i, 0], Rm[i, 1], Rm[i, 2]
        Rm[i, 0] = a0 * r00 + a1 * r10 + a2 * r20
        Rm[i, 1] = a0 * r01 + a1 * r11 + a2 * r21
        Rm[i, 2] = a0 * r02 + a1 * r12 + a2 * r22


@njit(cache=True)
def _frame_point(Rm, origin, local, out):
    """out = origin + Rm · local."""
    for k in range(3):
        out[k] = origin[k] + Rm[k, 0] * local[0] + Rm[k, 1] * local[1] + Rm[k, 2] * local[2]


@njit(cache=True)
def finger_fk(q4, base_pos, base_rot, off, axes, com, tip, R, P, A, C, x):
    """Forward kinematics of one finger at link joints ``q4`` (4,).

    Outputs (written in place): ``R`` (3,3,3) link rotations, ``P`` (3,3) link origins (= joint
    anchors), ``A`` (4,3) joint axes, ``C`` (3,3) link COMs, ``x`` (3,) the fingertip pad — all world frame.
    """
    j = 0
    for link in range(3):
        Rl = R[link]
        if link == 0:
            Rl[:, :] = base_rot
            P[0, :] = base_pos
        else:
            Rl[:, :] = R[link - 1]
            _frame_point(Rl, P[link - 1], off[link], P[link])
        for _ in range(2 if link == 0 else 1):
            for k in range(3):
                A[j, k] = Rl[k, 0] * axes[j, 0] + Rl[k, 1] * axes[j, 1] + Rl[k, 2] * axes[j, 2]
            _post_rotate(Rl, axes[j], q4[j])
            j += 1
        _frame_point(Rl, P[link], com[link], C[link])
    _frame_point(R[2], P[2], tip, x)


@njit(cache=True)
def point_jacobian(p, link, A, P, J):
    """J (3,4): ∂p/∂q4 of a point ``p`` fixed on link ``link`` (joints beyond that link give 0)."""
    for j in range(4):
        lj = JOINT_LINK[j]
        if lj > link:
            J[0, j] = 0.0
            J[1, j] = 0.0
            J[2, j] = 0.0
        else:
            r0, r1, r2 = p[0] - P[lj, 0], p[1] - P[lj, 1], p[2] - P[lj, 2]
            a0, a1, a2 = A[j, 0], A[j, 1], A[j, 2]
            J[0, j] = a1 * r2 - a2 * r1
            J[1, j] = a2 * r0 - a0 * r2
            J[2, j] = a0 * r1 - a1 * r0


@njit(cache=True)
def link_dynamics(mass, inertia, gravity, R, A, P, C, Jc, IA, g4, M4, with_mass):
    """Gravity torque g(q) (4,) and, if ``with_mass``, the link inertia M(q) (4,4) of (4).

    ``g`` is the joint torque that holds the finger still (∂V_g/∂q); ``M`` comes from the CAD masses
    and inertias (``inertia`` about the COM in link frames).  ``Jc`` (3,3,4) receives the COM
    Jacobians, ``IA`` (4,3) is work space.
    """
    g4[:] = 0.0
    if with_mass:
        M4[:, :] = 0.0
    for link in range(3):
        J = Jc[link]
        point_jacobian(C[link], link, A, P, J)
        m = mass[link]
        for j in range(4):
            g4[j] -= m * (J[0, j] * gravity[0] + J[1, j] * gravity[1] + J[2, j] * gravity[2])
        if not with_mass:
            continue
        Rl, Il = R[link], inertia[link]
        n_rot = link + 2  # joints upstream of (and on) this link: 2, 3, 4
        for j in range(n_rot):
            # IA_j = R I Rᵀ a_j
            b0 = Rl[0, 0] * A[j, 0] + Rl[1, 0] * A[j, 1] + Rl[2, 0] * A[j, 2]
            b1 = Rl[0, 1] * A[j, 0] + Rl[1, 1] * A[j, 1] + Rl[2, 1] * A[j, 2]
            b2 = Rl[0, 2] * A[j, 0] + Rl[1, 2] * A[j, 1] + Rl[2, 2] * A[j, 2]
            c0 = Il[0, 0] * b0 + Il[0, 1] * b1 + Il[0, 2] * b2
            c1 = Il[1, 0] * b0 + Il[1, 1] * b1 + Il[1, 2] * b2
            c2 = Il[2, 0] * b0 + Il[2, 1] * b1 + Il[2, 2] * b2
            for k in range(3):
                IA[j, k] = Rl[k, 0] * c0 + Rl[k, 1] * c1 + Rl[k, 2] * c2
        for i in range(4):
            for j in range(i, 4):
                acc = m * (J[0, i] * J[0, j] + J[1, i] * J[1, j] + J[2, i] * J[2, j])
                if j < n_rot:
                    acc += A[i, 0] * IA[j, 0] + A[i, 1] * IA[j, 1] + A[i, 2] * IA[j, 2]
                M4[i, j] += acc
                if j != i:
                    M4[j, i] += acc


@njit(cache=True)
def fold_distal(q3, q4):
    """q4 = S q3: the distal joint follows the middle joint 1:1."""
    q4[0] = q3[0]
    q4[1] = q3[1]
    q4[2] = q3[2]
    q4[3] = q3[2]


@njit(cache=True)
def gravity_equilibrium_step(theta, g4, compliance, L_inv, qbar):
    """One fixed-point step of q̄(θ), the link posture in static equilibrium with motors at ``theta``.

    ``Lᵀ K (θ − L q̄) = Sᵀ g(S q̄)`` is solved by ``q̄ ← L⁻¹θ − (LᵀKL)⁻¹ Sᵀ g`` with ``g`` evaluated
    at the previous q̄ (controller.md §3); ``compliance`` is (LᵀKL)⁻¹.  The step contracts by about
    |∂g/∂q| / K ≈ 10⁻³, so warm-started once per 5 kHz tick it tracks the fixed point.
    """
    g0, g1, g2 = g4[0], g4[1], g4[2] + g4[3]
    for i in range(3):
        q_theta = L_inv[i, 0] * theta[0] + L_inv[i, 1] * theta[1] + L_inv[i, 2] * theta[2]
        qbar[i] = q_theta - (compliance[i, 0] * g0 + compliance[i, 1] * g1 + compliance[i, 2] * g2)


def joint_compliance(stiffness: np.ndarray) -> np.ndarray:
    """(LᵀKL)⁻¹ = L⁻¹ K⁻¹ L⁻ᵀ of one finger's motor stiffnesses K (3,)."""
    return L_INV @ np.diag(1.0 / np.asarray(stiffness, float)) @ L_INV.T


class ChainArrays(NamedTuple):
    """:class:`FingerChains` as the compiled kernels take it (a numba named tuple)."""

    base_pos: np.ndarray
    base_rot: np.ndarray
    off: np.ndarray
    axes: np.ndarray
    com: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    tip: np.ndarray
    gravity: np.ndarray


@dataclass(frozen=True)
class FingerChains:
    """Kinematic and inertial constants of the selected fingers, read from a compiled model."""

    base_pos: np.ndarray  # (n,3)
    base_rot: np.ndarray  # (n,3,3)
    off: np.ndarray  # (n,3,3) link origins in the parent link frame (row 0 unused)
    axes: np.ndarray  # (n,4,3) joint axes in their link frames
    com: np.ndarray  # (n,3,3)
    mass: np.ndarray  # (n,3)
    inertia: np.ndarray  # (n,3,3,3) link inertia about the COM, link frame
    tip: np.ndarray  # (n,3)
    gravity: np.ndarray  # (3,)

    @classmethod
    def from_model(cls, model: mujoco.MjModel, index) -> FingerChains:
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        n = len(index.fingers)
        out = {k: [] for k in ("base_pos", "base_rot", "off", "axes", "com", "mass", "inertia", "tip")}
        for f in range(n):
            bodies = index.link_body[f]
            parent = model.body_parentid[bodies[0]]
            rb = np.empty(9)
            mujoco.mju_quat2Mat(rb, model.body_quat[bodies[0]])
            pr = data.xmat[parent].reshape(3, 3)
            out["base_pos"].append(data.xpos[parent] + pr @ model.body_pos[bodies[0]])
            out["base_rot"].append(pr @ rb.reshape(3, 3))
            out["off"].append(np.array([np.zeros(3), model.body_pos[bodies[1]], model.body_pos[bodies[2]]]))
            for b in bodies[1:]:
                if not np.allclose(model.body_quat[b], (1, 0, 0, 0)):
                    raise ValueError("medial and distal link frames must be aligned with their parents")
            jnts = [model.dof_jntid[d] for d in index.link_dof[f]]
            if not np.allclose(model.jnt_pos[jnts], 0.0):
                raise ValueError("link joints must sit at their body origins")
            out["axes"].append(model.jnt_axis[jnts].copy())
            out["com"].append(model.body_ipos[bodies].copy())
            out["mass"].append(model.body_mass[bodies].copy())
            inert = []
            for b in bodies:
                ri = np.empty(9)
                mujoco.mju_quat2Mat(ri, model.body_iquat[b])
                ri = ri.reshape(3, 3)
                inert.append(ri @ np.diag(model.body_inertia[b]) @ ri.T)
            out["inertia"].append(np.array(inert))
            out["tip"].append(model.site_pos[index.tip_site[f]].copy())
        arrays = {k: np.ascontiguousarray(np.array(v, dtype=float)) for k, v in out.items()}
        return cls(gravity=np.array(model.opt.gravity, dtype=float), **arrays)

    def compiled(self) -> ChainArrays:
        """The constants as the compiled kernels take them (one named tuple)."""
        return ChainArrays(
            self.base_pos,
            self.base_rot,
            self.off,
            self.axes,
            self.com,
            self.mass,
            self.inertia,
            self.tip,
            self.gravity,
        )

    # Python-side conveniences (tests, resets, experiments); the 5 kHz loop calls the njit functions.
    def forward(self, f: int, q4: np.ndarray):
        """(R, P, A, C, x) of finger ``f`` at link joints ``q4``."""
        R, P, A, C, x = np.empty((3, 3, 3)), np.empty((3, 3)), np.empty((4, 3)), np.empty((3, 3)), np.empty(3)
        finger_fk(
            np.asarray(q4, float),
            self.base_pos[f],
            self.base_rot[f],
            self.off[f],
            self.axes[f],
            self.com[f],
            self.tip[f],
            R,
            P,
            A,
            C,
            x,
        )
        return R, P, A, C, x

    def tip_position(self, f: int, q4: np.ndarray) -> np.ndarray:
        return self.forward(f, q4)[4]

    def tip_jacobian(self, f: int, q4: np.ndarray) -> np.ndarray:
        """∂x/∂q4 (3,4) of the fingertip pad."""
        R, P, A, C, x = self.forward(f, q4)
        J = np.empty((3, 4))
        point_jacobian(x, 2, A, P, J)
        return J

    def _dynamics(self, f: int, q4: np.ndarray, with_mass: bool):
        R, P, A, C, x = self.forward(f, q4)
        g, M = np.empty(4), np.empty((4, 4))
        link_dynamics(
            self.mass[f],
            self.inertia[f],
            self.gravity,
            R,
            A,
            P,
            C,
            np.empty((3, 3, 4)),
            np.empty((4, 3)),
            g,
            M,
            with_mass,
        )
        return g, M

    def holding_torque(self, f: int, q4: np.ndarray) -> np.ndarray:
        """g(q) (4,) of finger ``f``."""
        return self._dynamics(f, q4, False)[0]

    def mass_matrix(self, f: int, q4: np.ndarray) -> np.ndarray:
        """M(q) (4,4) of finger ``f``."""
        return self._dynamics(f, q4, True)[1]

    def equilibrium(self, f: int, theta: np.ndarray, stiffness: np.ndarray, iterations: int = 20) -> np.ndarray:
        """q̄(θ) (3,) of finger ``f``, iterated to convergence (for resets and tests)."""
        theta = np.asarray(theta, float)
        compliance = joint_compliance(stiffness)
        qbar = L_INV @ theta
        q4 = np.empty(4)
        for _ in range(iterations):
            fold_distal(qbar, q4)
            gravity_equilibrium_step(theta, self.holding_torque(f, q4), compliance, L_INV, qbar)
        return qbar

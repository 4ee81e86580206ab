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
def _post_rotate(R, link, x, y, z, c, s):
    """R[link] ← R[link] · Rot(axis, angle) in place, ``c, s`` = cos, sin of the angle (Rodrigues; the axis
    (x, y, z) a unit vector in the frame of R[link])."""
    t = 1.0 - c
    r00, r01, r02 = c + x * x * t, x * y * t - z * s, x * z * t + y * s
    r10, r11, r12 = y * x * t + z * s, c + y * y * t, y * z * t - x * s
    r20, r21, r22 = z * x * t - y * s, z * y * t + x * s, c + z * z * t
    for i in range(3):
        a0, a1, a2 = R[link, i, 0], R[link, i, 1], R[link, i, 2]
        R[link, i, 0] = a0 * r00 + a1 * r10 + a2 * r20
        R[link, i, 1] = a0 * r01 + a1 * r11 + a2 * r21
        R[link, i, 2] = a0 * r02 + a1 * r12 + a2 * r22


@njit(cache=True)
def finger_fk(q4, ch, f, R, P, A, C, x):
    """Forward kinematics of finger ``f`` of the chains ``ch`` (:class:`ChainArrays`) at link joints ``q4`` (4,).

    Outputs (written in place): ``R`` (3,3,3) link rotations, ``P`` (3,3) link origins (= joint
    anchors), ``A`` (4,3) joint axes, ``C`` (3,3) link COMs, ``x`` (3,) the fingertip pad — all world frame.
    Whole arrays and indices, no slices: a view handed to a call costs an atomic reference count.
    """
    j = 0
    for link in range(3):
        if link == 0:
            for a in range(3):
                P[0, a] = ch.base_pos[f, a]
                for b in range(3):
                    R[0, a, b] = ch.base_rot[f, a, b]
        else:
            for a in range(3):
                for b in range(3):
                    R[link, a, b] = R[link - 1, a, b]
            o0, o1, o2 = ch.off[f, link, 0], ch.off[f, link, 1], ch.off[f, link, 2]
            for k in range(3):
                P[link, k] = P[link - 1, k] + R[link, k, 0] * o0 + R[link, k, 1] * o1 + R[link, k, 2] * o2
        for _ in range(2 if link == 0 else 1):
            ax, ay, az = ch.axes[f, j, 0], ch.axes[f, j, 1], ch.axes[f, j, 2]
            for k in range(3):
                A[j, k] = R[link, k, 0] * ax + R[link, k, 1] * ay + R[link, k, 2] * az
            if j == 0 or q4[j] != q4[j - 1]:  # the distal joint usually equals the middle one (S q3)
                c, s = np.cos(q4[j]), np.sin(q4[j])
            _post_rotate(R, link, ax, ay, az, c, s)
            j += 1
        c0, c1, c2 = ch.com[f, link, 0], ch.com[f, link, 1], ch.com[f, link, 2]
        for k in range(3):
            C[link, k] = P[link, k] + R[link, k, 0] * c0 + R[link, k, 1] * c1 + R[link, k, 2] * c2
    t0, t1, t2 = ch.tip[f, 0], ch.tip[f, 1], ch.tip[f, 2]
    for k in range(3):
        x[k] = P[2, k] + R[2, k, 0] * t0 + R[2, k, 1] * t1 + R[2, k, 2] * t2


@njit(cache=True)
def point_jacobian(p0, p1, p2, link, A, P, J, k):
    """J[k] (3,4): ∂p/∂q4 of the point p = (p0, p1, p2) fixed on link ``link`` (joints beyond it give 0)."""
    for j in range(4):
        lj = JOINT_LINK[j]
        if lj > link:
            J[k, 0, j] = 0.0
            J[k, 1, j] = 0.0
            J[k, 2, j] = 0.0
        else:
            r0, r1, r2 = p0 - P[lj, 0], p1 - P[lj, 1], p2 - P[lj, 2]
            a0, a1, a2 = A[j, 0], A[j, 1], A[j, 2]
            J[k, 0, j] = a1 * r2 - a2 * r1
            J[k, 1, j] = a2 * r0 - a0 * r2
            J[k, 2, j] = a0 * r1 - a1 * r0


@njit(cache=True, inline="always")  # inlined into the 5 kHz loop: a call would refcount every array argument
def link_gravity(mass, gravity, f, A, P, C, Jc, g):
    """Gravity torque g(q) (4,) of finger ``f`` into row ``f`` of ``g`` (n,4): the joint torque that holds the
    finger still (∂V_g/∂q), from the kinematics ``A, P, C`` of :func:`finger_fk` and the CAD link masses
    ``mass`` (n,3).  ``Jc`` (3,3,4) receives the COM Jacobians (for :func:`link_inertia`).  Sums run in local
    variables (numba cannot rule out that the arrays alias, so accumulating in them would reload operands).
    """
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    g0 = g1 = g2 = g3 = 0.0
    for link in range(3):
        point_jacobian(C[link, 0], C[link, 1], C[link, 2], link, A, P, Jc, link)
        m = mass[f, link]
        g0 -= m * (Jc[link, 0, 0] * gx + Jc[link, 1, 0] * gy + Jc[link, 2, 0] * gz)
        g1 -= m * (Jc[link, 0, 1] * gx + Jc[link, 1, 1] * gy + Jc[link, 2, 1] * gz)
        g2 -= m * (Jc[link, 0, 2] * gx + Jc[link, 1, 2] * gy + Jc[link, 2, 2] * gz)
        g3 -= m * (Jc[link, 0, 3] * gx + Jc[link, 1, 3] * gy + Jc[link, 2, 3] * gz)
    g[f, 0], g[f, 1], g[f, 2], g[f, 3] = g0, g1, g2, g3


@njit(cache=True, inline="always")
def link_inertia(mass, inertia, f, R, A, Jc, IA, M4):
    """Link inertia M(q) (4,4) of (4) of finger ``f`` into ``M4``, from the rotations ``R`` and axes ``A`` of
    :func:`finger_fk`, the COM Jacobians ``Jc`` of :func:`link_gravity` and the CAD masses ``mass`` (n,3) and
    inertias ``inertia`` (n,3,3,3, about the COM in link frames); ``IA`` (3,4,3) is work space."""
    for link in range(3):
        for j in range(link + 2):  # joints upstream of (and on) this link: 2, 3, 4
            # IA_j = R I Rᵀ a_j
            b0 = R[link, 0, 0] * A[j, 0] + R[link, 1, 0] * A[j, 1] + R[link, 2, 0] * A[j, 2]
            b1 = R[link, 0, 1] * A[j, 0] + R[link, 1, 1] * A[j, 1] + R[link, 2, 1] * A[j, 2]
            b2 = R[link, 0, 2] * A[j, 0] + R[link, 1, 2] * A[j, 1] + R[link, 2, 2] * A[j, 2]
            c0 = inertia[f, link, 0, 0] * b0 + inertia[f, link, 0, 1] * b1 + inertia[f, link, 0, 2] * b2
            c1 = inertia[f, link, 1, 0] * b0 + inertia[f, link, 1, 1] * b1 + inertia[f, link, 1, 2] * b2
            c2 = inertia[f, link, 2, 0] * b0 + inertia[f, link, 2, 1] * b1 + inertia[f, link, 2, 2] * b2
            for k in range(3):
                IA[link, j, k] = R[link, k, 0] * c0 + R[link, k, 1] * c1 + R[link, k, 2] * c2
    for i in range(4):
        for j in range(i, 4):
            acc = 0.0
            for link in range(3):  # M = Σ_links m Jcᵀ Jc + Aᵀ (R I Rᵀ) A
                term = mass[f, link] * (
                    Jc[link, 0, i] * Jc[link, 0, j] + Jc[link, 1, i] * Jc[link, 1, j] + Jc[link, 2, i] * Jc[link, 2, j]
                )
                if j < link + 2:
                    term += A[i, 0] * IA[link, j, 0] + A[i, 1] * IA[link, j, 1] + A[i, 2] * IA[link, j, 2]
                acc += term
            M4[i, j] = acc
            M4[j, i] = acc


@njit(cache=True)
def fold_distal(q3, f, q4):
    """q4 = S q3[f] (``q3`` (n,3)): the distal joint follows the middle joint 1:1."""
    q4[0] = q3[f, 0]
    q4[1] = q3[f, 1]
    q4[2] = q3[f, 2]
    q4[3] = q3[f, 2]


@njit(cache=True)
def gravity_equilibrium_step(theta, g, compliance, L_inv, qbar, f):
    """One fixed-point step of q̄(θ) of finger ``f``, the link posture in static equilibrium with its motors
    at ``theta[3f : 3f + 3]``; ``g`` (n,4) holds g(S q̄) at the previous q̄, ``compliance`` (n,3,3)
    (LᵀKL)⁻¹, ``qbar`` (n,3) receives the step (row ``f``).

    ``Lᵀ K (θ − L q̄) = Sᵀ g(S q̄)`` is solved by ``q̄ ← L⁻¹θ − (LᵀKL)⁻¹ Sᵀ g`` (controller.md §3).  The step
    contracts by about |∂g/∂q| / K ≈ 10⁻³, so warm-started once per 5 kHz tick it tracks the fixed point.
    """
    g0, g1, g2 = g[f, 0], g[f, 1], g[f, 2] + g[f, 3]
    t0, t1, t2 = theta[3 * f], theta[3 * f + 1], theta[3 * f + 2]
    for i in range(3):
        q_theta = L_inv[i, 0] * t0 + L_inv[i, 1] * t1 + L_inv[i, 2] * t2
        qbar[f, i] = q_theta - (compliance[f, i, 0] * g0 + compliance[f, i, 1] * g1 + compliance[f, i, 2] * g2)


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
        finger_fk(np.ascontiguousarray(q4, dtype=float), self.compiled(), f, R, P, A, C, x)
        return R, P, A, C, x

    def tip_position(self, f: int, q4: np.ndarray) -> np.ndarray:
        return self.forward(f, q4)[4]

    def tip_jacobian(self, f: int, q4: np.ndarray) -> np.ndarray:
        """∂x/∂q4 (3,4) of the fingertip pad."""
        return self.tip_position_and_jacobian(f, q4)[1]

    def tip_position_and_jacobian(self, f: int, q4: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The fingertip pad's position (3,) and ∂x/∂q4 (3,4), from one forward pass."""
        R, P, A, C, x = self.forward(f, q4)
        J = np.empty((1, 3, 4))
        point_jacobian(x[0], x[1], x[2], 2, A, P, J, 0)
        return x, J[0]

    def _dynamics(self, f: int, q4: np.ndarray, with_mass: bool):
        R, P, A, C, x = self.forward(f, q4)
        g, M = np.empty((self.mass.shape[0], 4)), np.empty((4, 4))
        Jc = np.empty((3, 3, 4))
        link_gravity(self.mass, self.gravity, f, A, P, C, Jc, g)
        if with_mass:
            link_inertia(self.mass, self.inertia, f, R, A, Jc, np.empty((3, 4, 3)), M)
        return g[f], M

    def holding_torque(self, f: int, q4: np.ndarray) -> np.ndarray:
        """g(q) (4,) of finger ``f``."""
        return self._dynamics(f, q4, False)[0]

    def mass_matrix(self, f: int, q4: np.ndarray) -> np.ndarray:
        """M(q) (4,4) of finger ``f``."""
        return self._dynamics(f, q4, True)[1]

    def equilibrium(self, f: int, theta: np.ndarray, stiffness: np.ndarray, iterations: int = 20) -> np.ndarray:
        """q̄(θ) (3,) of finger ``f``, iterated to convergence (for resets and tests)."""
        theta = np.ascontiguousarray(theta, dtype=float)
        compliance = joint_compliance(stiffness)[None]
        qbar = (L_INV @ theta)[None]
        q4 = np.empty(4)
        for _ in range(iterations):
            fold_distal(qbar, 0, q4)
            gravity_equilibrium_step(theta, self.holding_torque(f, q4)[None], compliance, L_INV, qbar, 0)
        return qbar[0]

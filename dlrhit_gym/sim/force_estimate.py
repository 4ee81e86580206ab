"""Sensor-side fingertip force estimate behind :meth:`dlrhit_gym.Hand.estimated_tip_force`, compiled and
batched over fingers.

Quasi-static: the links balance ``Lᵀ τ_s + J_qᵀ F = g``, hence ``J_θ(q̄)ᵀ F = ḡ(θ) − τ_s`` with q̄(θ) the
gravity equilibrium of the encoder readings — for all fingers in one call (an env step must stay cheap
beside the 5 kHz loop), and
optionally with the Jacobian at the point where a surface of known normal touches the fingertip capsule
instead of at the pad point (under friction the moment arm matters).  Only sensor readings (encoders,
torque sensors) and the robot's own model go in.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kinematics import finger_fk, fold_distal, gravity_equilibrium_step, link_gravity, point_jacobian
from .linalg3 import inv3

_ITERATIONS = 3  # fixed-point steps of q̄(θ) from q = L⁻¹θ; each contracts the error by about 1e-3


@njit(cache=True, nogil=True)
def force_estimates(theta, tau_s, normals, tip_length, tip_radius, ch, compliance, L_inv, out):
    """Estimated contact force (n,3) [N, world, on the finger] into ``out``.

    ``theta``, ``tau_s`` (3n,): encoder and torque-sensor readings per motor (motor ``3 f + m``).
    ``normals`` (n,3): where a row is zero the force is taken to act at the pad point (as the Hand's
    estimate); otherwise at the point of the fingertip capsule (``tip_length``, ``tip_radius``) lowest
    along that unit normal.  ``ch``: the controller's :class:`~dlrhit_gym.sim.kinematics.ChainArrays`.
    """
    n = theta.shape[0] // 3
    R = np.empty((3, 3, 3))
    P = np.empty((3, 3))
    A = np.empty((4, 3))
    C = np.empty((3, 3))
    x = np.empty(3)
    Jc = np.empty((3, 3, 4))
    g = np.empty((n, 4))
    q4 = np.empty(4)
    J4 = np.empty((1, 3, 4))
    Jth = np.empty((3, 3))
    qbar = np.empty((n, 3))
    p = np.empty(3)
    b = np.empty(3)
    G = np.empty((3, 3))
    Ginv = np.empty((3, 3))
    Jb = np.empty(3)
    for f in range(n):
        t0, t1, t2 = theta[3 * f], theta[3 * f + 1], theta[3 * f + 2]
        for i in range(3):
            qbar[f, i] = L_inv[i, 0] * t0 + L_inv[i, 1] * t1 + L_inv[i, 2] * t2
        for it in range(_ITERATIONS + 1):
            fold_distal(qbar, f, q4)
            finger_fk(q4, ch, f, R, P, A, C, x)
            link_gravity(ch.mass, ch.gravity, f, A, P, C, Jc, g)
            if it < _ITERATIONS:
                gravity_equilibrium_step(theta, g, compliance, L_inv, qbar, f)
        nrm = normals[f]
        if nrm[0] == 0.0 and nrm[1] == 0.0 and nrm[2] == 0.0:
            p[:] = x
        else:  # capsule from the distal joint P[2] along the link axis R[2][:, 0]
            ax = R[2, 0, 0] * nrm[0] + R[2, 1, 0] * nrm[1] + R[2, 2, 0] * nrm[2]
            s = tip_length if ax < 0.0 else 0.0
            for k in range(3):
                p[k] = P[2, k] + s * R[2, k, 0] - tip_radius * nrm[k]
        point_jacobian(p[0], p[1], p[2], 2, A, P, J4, 0)
        # J_θ = J4 S L⁻¹ (S folds the distal joint onto the middle one)
        for r in range(3):
            j0, j1, j2 = J4[0, r, 0], J4[0, r, 1], J4[0, r, 2] + J4[0, r, 3]
            for c in range(3):
                Jth[r, c] = j0 * L_inv[0, c] + j1 * L_inv[1, c] + j2 * L_inv[2, c]
        # b = ḡ(θ) − τ_s, ḡ = L⁻ᵀ Sᵀ g
        g0, g1, g2 = g[f, 0], g[f, 1], g[f, 2] + g[f, 3]
        for c in range(3):
            b[c] = L_inv[0, c] * g0 + L_inv[1, c] * g1 + L_inv[2, c] * g2 - tau_s[3 * f + c]
        # damped least squares of J_θᵀ F = b: (J_θ J_θᵀ + λ I) F = J_θ b, 3×3 by hand (no BLAS, no scipy)
        for r in range(3):
            for c in range(3):
                G[r, c] = Jth[r, 0] * Jth[c, 0] + Jth[r, 1] * Jth[c, 1] + Jth[r, 2] * Jth[c, 2]
        lam = 1e-6 * (G[0, 0] + G[1, 1] + G[2, 2])
        for k in range(3):
            G[k, k] += lam
            Jb[k] = Jth[k, 0] * b[0] + Jth[k, 1] * b[1] + Jth[k, 2] * b[2]
        inv3(G, Ginv)
        for k in range(3):
            out[f, k] = Ginv[k, 0] * Jb[0] + Ginv[k, 1] * Jb[1] + Ginv[k, 2] * Jb[2]
    return out


@njit(cache=True, nogil=True)
def sampled_force_estimates(theta, tau_s, normals, tip_length, tip_radius, ch, compliance, L_inv, out):
    """:func:`force_estimates` at each of S samples in one call: ``theta``, ``tau_s`` (S, 3n) → ``out``
    (S, n, 3) (an env step estimates at every force sample it took; one call instead of one per sample)."""
    for k in range(theta.shape[0]):
        force_estimates(theta[k], tau_s[k], normals, tip_length, tip_radius, ch, compliance, L_inv, out[k])
    return out

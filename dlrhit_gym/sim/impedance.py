"""The Cartesian impedance law (22) on motor positions, its damping design, and the torque loop (7)–(9).

All functions are compiled (numba) and act on one finger (3 motors); :mod:`dlrhit_gym.sim.hand` runs
them in the 5 kHz kernel.  Matrices are 3×3 (Cartesian position of the fingertip pad).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .linalg3 import inv3, matmul


@njit(cache=True)
def symmetric_eig3(a, w, V, t0):
    """Eigen-decomposition of a symmetric 3×3 ``a`` by cyclic Jacobi rotations: ``a = V diag(w) Vᵀ``.

    ``V`` holds an initial guess of the eigenvectors on entry (the identity, or last tick's result: the
    matrix changes little between ticks, so one sweep usually suffices); ``a`` is overwritten; ``t0`` is a
    (3,3) scratch array.
    """
    for i in range(3):  # a ← Vᵀ a V
        for j in range(3):
            t0[i, j] = a[i, 0] * V[0, j] + a[i, 1] * V[1, j] + a[i, 2] * V[2, j]
    for i in range(3):
        for j in range(i, 3):
            acc = V[0, i] * t0[0, j] + V[1, i] * t0[1, j] + V[2, i] * t0[2, j]
            a[i, j] = acc
            a[j, i] = acc
    for _ in range(12):
        off = a[0, 1] * a[0, 1] + a[0, 2] * a[0, 2] + a[1, 2] * a[1, 2]
        if off < 1e-24 * (a[0, 0] * a[0, 0] + a[1, 1] * a[1, 1] + a[2, 2] * a[2, 2]) + 1e-300:
            break
        for p in range(2):
            for q in range(p + 1, 3):
                if a[p, q] == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * a[p, q])
                t = np.sign(theta) / (abs(theta) + np.sqrt(theta * theta + 1.0)) if theta != 0.0 else 1.0
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for k in range(3):
                    akp, akq = a[k, p], a[k, q]
                    a[k, p] = c * akp - s * akq
                    a[k, q] = s * akp + c * akq
                for k in range(3):
                    apk, aqk = a[p, k], a[q, k]
                    a[p, k] = c * apk - s * aqk
                    a[q, k] = s * apk + c * aqk
                for k in range(3):
                    vkp, vkq = V[k, p], V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
    for i in range(3):
        w[i] = a[i, i]


@njit(cache=True)
def cholesky3(A, C):
    """Lower-triangular ``C`` with ``C Cᵀ = A`` (A symmetric positive definite, 3×3)."""
    for i in range(3):
        for j in range(3):
            C[i, j] = 0.0
    for j in range(3):
        s = A[j, j]
        for k in range(j):
            s -= C[j, k] * C[j, k]
        C[j, j] = np.sqrt(s)
        for i in range(j + 1, 3):
            s = A[i, j]
            for k in range(j):
                s -= C[i, k] * C[j, k]
            C[i, j] = s / C[j, j]


@njit(cache=True)
def double_diagonalization(Lam, Kx, xi, D, work, W):
    """Damping matrix D_x by double diagonalization (Albu-Schäffer et al. 2003; the paper's Sec. 5).

    With ``Λ = C Cᵀ`` and ``C⁻¹ K_x C⁻ᵀ = W diag(λ) Wᵀ``, the generalized eigenvectors
    ``V = C⁻ᵀ W`` satisfy ``Vᵀ Λ V = I`` and ``Vᵀ K_x V = diag(λ)``, and
    ``D_x = Λ V diag(2 ξ √λ) Vᵀ Λ = C W diag(2 √λ) Wᵀ Cᵀ`` (for ξ = 1) gives every mode of
    ``Λ ẍ + D_x ẋ + K_x x = 0`` the damping ratio 1.  Per-axis damping ratios ``xi`` (3,) scale it as
    ``diag(√ξ) D_x diag(√ξ)``, which is exactly double diagonalization when all ξ are equal.
    ``work`` is a (7,3,3) scratch array; ``W`` (3,3) the eigenvectors of the last call (warm start),
    updated in place.
    """
    C, Ci, T, A, CW = work[0], work[1], work[2], work[3], work[5]
    w, sq = work[6, 0], work[6, 1]
    cholesky3(Lam, C)
    inv3(C, Ci)
    matmul(Ci, Kx, T)
    for i in range(3):
        for j in range(i, 3):
            acc = T[i, 0] * Ci[j, 0] + T[i, 1] * Ci[j, 1] + T[i, 2] * Ci[j, 2]
            A[i, j] = acc
            A[j, i] = acc
    symmetric_eig3(A, w, W, work[4])
    matmul(C, W, CW)
    for k in range(3):
        w[k] = 2.0 * np.sqrt(max(w[k], 0.0))
        sq[k] = np.sqrt(xi[k])
    for i in range(3):
        for j in range(i, 3):
            acc = CW[i, 0] * w[0] * CW[j, 0] + CW[i, 1] * w[1] * CW[j, 1] + CW[i, 2] * w[2] * CW[j, 2]
            acc *= sq[i] * sq[j]
            D[i, j] = acc
            D[j, i] = acc


@njit(cache=True)
def cartesian_inertia(J, M, eps, Lam, work):
    """Λ = (J M⁻¹ Jᵀ + ε̄ I)⁻¹ (15), regularised by damped least squares near the stretched finger.

    ``ε̄ = eps · tr(J M⁻¹ Jᵀ) / 3`` bounds Λ where J loses rank, so the damping design stays finite.
    ``work`` is a (3,3,3) scratch array.
    """
    Mi, JMi, Li = work[0], work[1], work[2]
    inv3(M, Mi)
    matmul(J, Mi, JMi)
    for i in range(3):
        for j in range(i, 3):
            acc = JMi[i, 0] * J[j, 0] + JMi[i, 1] * J[j, 1] + JMi[i, 2] * J[j, 2]
            Li[i, j] = acc
            Li[j, i] = acc
    reg = eps * (Li[0, 0] + Li[1, 1] + Li[2, 2]) / 3.0
    for i in range(3):
        Li[i, i] += reg
    inv3(Li, Lam)


@njit(cache=True)
def impedance_torque(J, x, x_d, Kx, Dx, f, velocity, g_bar, u):
    """The impedance law (22) with gravity compensation, in motor coordinates, for finger ``f``:

    ``u = −J_x(θ)ᵀ (K_x (x(θ) − x_d) + D_x J_x(θ) θ̇) + ḡ(θ)``, with ``x_d`` (n,3), ``Kx`` and ``Dx`` (n,3,3)
    and ``velocity`` θ̇ (3n,) read at finger ``f`` (whole arrays and an index: no views in the 5 kHz loop).
    """
    e0, e1, e2 = x[0] - x_d[f, 0], x[1] - x_d[f, 1], x[2] - x_d[f, 2]
    w0, w1, w2 = velocity[3 * f], velocity[3 * f + 1], velocity[3 * f + 2]
    v0 = J[0, 0] * w0 + J[0, 1] * w1 + J[0, 2] * w2
    v1 = J[1, 0] * w0 + J[1, 1] * w1 + J[1, 2] * w2
    v2 = J[2, 0] * w0 + J[2, 1] * w1 + J[2, 2] * w2
    F0 = Kx[f, 0, 0] * e0 + Kx[f, 0, 1] * e1 + Kx[f, 0, 2] * e2 + Dx[f, 0, 0] * v0 + Dx[f, 0, 1] * v1 + Dx[f, 0, 2] * v2
    F1 = Kx[f, 1, 0] * e0 + Kx[f, 1, 1] * e1 + Kx[f, 1, 2] * e2 + Dx[f, 1, 0] * v0 + Dx[f, 1, 1] * v1 + Dx[f, 1, 2] * v2
    F2 = Kx[f, 2, 0] * e0 + Kx[f, 2, 1] * e1 + Kx[f, 2, 2] * e2 + Dx[f, 2, 0] * v0 + Dx[f, 2, 1] * v1 + Dx[f, 2, 2] * v2
    for i in range(3):
        u[i] = g_bar[i] - (J[0, i] * F0 + J[1, i] * F1 + J[2, i] * F2)


@njit(cache=True)
def torque_loop(u, f, tau_s, inertia, inertia_scaled, friction_comp, tau_m):
    """Motor-inertia shaping (7)–(9) in motor coordinates, plus friction compensation, for the motors of
    finger ``f`` (entries ``3f … 3f + 2`` of the per-motor arrays ``tau_s``, ``inertia``, ``inertia_scaled``,
    ``friction_comp``; ``u`` and ``tau_m`` (3,)):

    ``τ_m = B B_θ⁻¹ u + (I − B B_θ⁻¹) τ_s + τ̂_f``, so that the closed loop reads
    ``B_θ θ̈ + τ_s + B_θ B⁻¹ (τ_f − τ̂_f) = u``: the motor appears with inertia B_θ and its friction is
    scaled by B_θ/B.  (Equivalently a torque P-controller with gain ``K_T = B B_θ⁻¹ − I``.)
    """
    for i in range(3):
        k = 3 * f + i
        ratio = inertia[k] / inertia_scaled[k]
        tau_m[i] = ratio * u[i] + (1.0 - ratio) * tau_s[k] + friction_comp[k]

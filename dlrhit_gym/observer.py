"""Velocity and friction observer: the paper's extended Kalman filter (31)–(37), and finite differences.

Per motor the EKF state is ``(θ, θ̇, τ, b, c)``: motor position, velocity, net drive torque
``τ = τ_m − τ_s``, viscous and Coulomb friction (33).  ``τ``, ``b`` and ``c`` are random walks; the
encoder (θ) and the torque sensor together with the commanded motor torque (τ) are measured.
The motor obeys ``B θ̈ = τ − b θ̇ − c s(θ̇)`` with the smoothed sign ``s`` of (36).  Prediction uses
the exact discretisation (37) of the locally linear velocity dynamics with
``σ = b + c s'(θ̇)``; the covariance is propagated as ``P⁻ = F P⁺ Fᵀ + Q`` (the paper's (31) omits
``Fᵀ``).  Writing the correction into the state and restarting from a zero error state is the
paper's error-state reset after (32).  The friction states are updated only while the motor slides
faster than the smoothed-sign band; in stiction they are held (a Schmidt "consider" update, which
keeps the covariance consistent).  All motors are filtered in one compiled call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .friction import smoothed_sign, smoothed_sign_slope

N_STATE = 5


@njit(cache=True)
def transition_coefficients(sigma: float, inertia: float, dt: float):
    """a₁, a₂, a₃ of (37), with the limits σ → 0 (a₁ → 1, a₂ → t_s, a₃ → t_s²/(2B))."""
    x = sigma * dt / inertia
    if x < 1e-6:
        a1 = 1.0 - x
        a2 = dt * (1.0 - 0.5 * x)
        a3 = dt * dt / (2.0 * inertia) * (1.0 - x / 3.0)
    else:
        e = np.exp(-x)
        a1 = e
        a2 = inertia / sigma * (1.0 - e)
        a3 = inertia / (sigma * sigma) * (e - 1.0 + x)
    return a1, a2, a3


@njit(cache=True)
def ekf_update(x, P, theta_meas, tau_meas, inertia, dt, q, r, band):
    """One predict + update of the EKF for every motor, in place.

    ``x`` (m,5) and ``P`` (m,5,5) hold the estimates, ``theta_meas`` and ``tau_meas`` (m,) the new
    measurements, ``inertia`` (m,) the motor inertia B, ``q`` (5,) the process noise intensities
    (per second), ``r`` (2,) the variances of the θ and τ measurements, ``band`` the smoothed-sign
    limit of (36).
    """
    F = np.empty((2, N_STATE))
    FP = np.empty((N_STATE, N_STATE))
    K0 = np.empty(N_STATE)
    K2 = np.empty(N_STATE)
    row0 = np.empty(N_STATE)
    row2 = np.empty(N_STATE)
    for i in range(x.shape[0]):
        th, v, tau, b, c = x[i, 0], x[i, 1], x[i, 2], x[i, 3], x[i, 4]
        s = smoothed_sign(v, band)
        ds = smoothed_sign_slope(v, band)
        sigma = b + c * ds
        a1, a2, a3 = transition_coefficients(sigma, inertia[i], dt)
        # friction, linearised about v: f(v') ≈ f(v) + σ (v' − v)  →  B v̇ = τ_eff − σ v'
        tau_eff = tau - c * s + c * ds * v
        x[i, 0] = th + a2 * v + a3 * tau_eff
        x[i, 1] = a1 * v + a2 / inertia[i] * tau_eff
        # F = ∂x⁺/∂x: (37) extended by the friction-parameter columns of (35); rows τ, b, c are identity
        F[0, 0], F[0, 1], F[0, 2], F[0, 3], F[0, 4] = 1.0, a2, a3, -a3 * v, -a3 * s
        g = a2 / inertia[i]
        F[1, 0], F[1, 1], F[1, 2], F[1, 3], F[1, 4] = 0.0, a1, g, -g * v, -g * s
        Pi = P[i]
        # P⁻ = F P Fᵀ + Q, using the identity rows of F
        for a in range(2):
            for bb in range(N_STATE):
                acc = 0.0
                for k in range(N_STATE):
                    acc += F[a, k] * Pi[k, bb]
                FP[a, bb] = acc
        for a in range(2, N_STATE):
            FP[a, :] = Pi[a, :]
        for a in range(N_STATE):
            for bb in range(2):
                acc = 0.0
                for k in range(N_STATE):
                    acc += FP[a, k] * F[bb, k]
                Pi[a, bb] = acc
        for a in range(2):
            for bb in range(2, N_STATE):
                Pi[a, bb] = FP[a, bb]
        # b and c are adapted only while the motor slides (|θ̇| > limit), where (28) holds; in stiction
        # the friction torque is indeterminate and would drive ĉ up (Schmidt "consider" update below)
        adapt = abs(x[i, 1]) > band
        for a in range(N_STATE if adapt else 3):
            Pi[a, a] += q[a] * dt
        # update (32) with H selecting θ (row 0) and τ (row 2)
        s00 = Pi[0, 0] + r[0]
        s02 = Pi[0, 2]
        s22 = Pi[2, 2] + r[1]
        det = s00 * s22 - s02 * s02
        i00, i02, i22 = s22 / det, -s02 / det, s00 / det
        e0 = theta_meas[i] - x[i, 0]
        e2 = tau_meas[i] - x[i, 2]
        for a in range(N_STATE):
            K0[a] = Pi[a, 0] * i00 + Pi[a, 2] * i02
            K2[a] = Pi[a, 0] * i02 + Pi[a, 2] * i22
        if not adapt:
            K0[3] = K0[4] = K2[3] = K2[4] = 0.0
        for a in range(N_STATE):
            x[i, a] += K0[a] * e0 + K2[a] * e2
        row0[:] = Pi[0]
        row2[:] = Pi[2]
        for a in range(N_STATE):  # P⁺ = P⁻ − K H P⁻, kept exactly symmetric
            for bb in range(a, N_STATE):
                val = Pi[a, bb] - (K0[a] * row0[bb] + K2[a] * row2[bb])
                Pi[a, bb] = val
                Pi[bb, a] = val
        # friction coefficients are non-negative
        if x[i, 3] < 0.0:
            x[i, 3] = 0.0
        if x[i, 4] < 0.0:
            x[i, 4] = 0.0


def ekf_initial_state(theta: np.ndarray, viscous: np.ndarray, coulomb: np.ndarray):
    """EKF state (m,5) at rest at ``theta`` with prior friction estimates, and its covariance (m,5,5)."""
    m = theta.size
    x = np.zeros((m, N_STATE))
    x[:, 0] = theta
    x[:, 3] = viscous
    x[:, 4] = coulomb
    P = np.zeros((m, N_STATE, N_STATE))
    P[:, 0, 0] = 1e-10
    P[:, 1, 1] = 1e-4
    P[:, 2, 2] = 1e-4
    P[:, 3, 3] = (0.5 * np.maximum(viscous, 1e-4)) ** 2
    P[:, 4, 4] = (0.5 * np.maximum(coulomb, 1e-3)) ** 2
    return x, P


@njit(cache=True)
def finite_difference(theta_meas, theta_prev, dt, out):
    """Velocity by backward differences of the encoder readings (the comparison the EKF must beat)."""
    for i in range(theta_meas.shape[0]):
        out[i] = (theta_meas[i] - theta_prev[i]) / dt

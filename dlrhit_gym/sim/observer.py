"""Velocity and friction observer: the paper's extended Kalman filter (31)–(37), and finite differences.

Per motor the EKF state is ``(θ, θ̇, τ, b, c)``: motor position, velocity, the joint torque ``τ`` (the
transmission spring's, what the torque sensor measures), viscous and Coulomb friction (33).  ``τ``, ``b``
and ``c`` are random walks; the encoder (θ) and the torque sensor (τ) are measured.  The known input of
(31) over [k−1, k] is the motor torque τ_m(k−1) that the controller sent for that interval: the motor
obeys ``B θ̈ = τ_m − τ − b θ̇ − c s(θ̇)`` with the smoothed sign ``s`` of (36).  (A state of the net drive
torque τ_m − τ rebuilt from the previous command would lag the input by a tick and bias b̂.)  Prediction uses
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


@njit(cache=True, inline="always")  # inlined into the 5 kHz loop: a call would refcount every array argument
def ekf_update(x, P, theta_meas, tau_meas, command, inertia, dt, q, r, band):
    """One predict + update of the EKF for every motor, in place.

    ``x`` (m,5) and ``P`` (m,5,5) hold the estimates, ``theta_meas`` (encoder) and ``tau_meas`` (torque
    sensor) (m,) the new measurements, ``command`` (m,) the motor torque applied since the last update (the
    input of (31)), ``inertia`` (m,) the motor inertia B, ``q`` (5,) the process noise intensities (per
    second), ``r`` (2,) the variances of the θ and τ measurements, ``band`` the smoothed-sign limit of (36).
    The symmetric P is handled as its 15 upper entries in local variables (at this size array traffic, not
    arithmetic, is the cost).
    """
    for i in range(x.shape[0]):
        th, v, tau, b, c = x[i, 0], x[i, 1], x[i, 2], x[i, 3], x[i, 4]
        s = smoothed_sign(v, band)
        ds = smoothed_sign_slope(v, band)
        sigma = b + c * ds
        a1, a2, a3 = transition_coefficients(sigma, inertia[i], dt)
        # friction, linearised about v: f(v') ≈ f(v) + σ (v' − v)  →  B v̇ = τ_eff − σ v'
        tau_eff = command[i] - tau - c * s + c * ds * v
        x0 = th + a2 * v + a3 * tau_eff
        x1 = a1 * v + a2 / inertia[i] * tau_eff
        # F = ∂x⁺/∂x: (37) extended by the friction-parameter columns of (35); rows τ, b, c are identity
        f01, f02, f03, f04 = a2, -a3, -a3 * v, -a3 * s
        g = a2 / inertia[i]
        f11, f12, f13, f14 = a1, -g, -g * v, -g * s
        p00, p01, p02, p03, p04 = P[i, 0, 0], P[i, 0, 1], P[i, 0, 2], P[i, 0, 3], P[i, 0, 4]
        p11, p12, p13, p14 = P[i, 1, 1], P[i, 1, 2], P[i, 1, 3], P[i, 1, 4]
        p22, p23, p24 = P[i, 2, 2], P[i, 2, 3], P[i, 2, 4]
        p33, p34, p44 = P[i, 3, 3], P[i, 3, 4], P[i, 4, 4]
        # P⁻ = F P Fᵀ + Q: rows 0, 1 of F P, then their products with Fᵀ; rows τ, b, c of F are identity
        r00 = p00 + f01 * p01 + f02 * p02 + f03 * p03 + f04 * p04
        r01 = p01 + f01 * p11 + f02 * p12 + f03 * p13 + f04 * p14
        r02 = p02 + f01 * p12 + f02 * p22 + f03 * p23 + f04 * p24
        r03 = p03 + f01 * p13 + f02 * p23 + f03 * p33 + f04 * p34
        r04 = p04 + f01 * p14 + f02 * p24 + f03 * p34 + f04 * p44
        r11 = f11 * p11 + f12 * p12 + f13 * p13 + f14 * p14
        r12 = f11 * p12 + f12 * p22 + f13 * p23 + f14 * p24
        r13 = f11 * p13 + f12 * p23 + f13 * p33 + f14 * p34
        r14 = f11 * p14 + f12 * p24 + f13 * p34 + f14 * p44
        p00 = r00 + f01 * r01 + f02 * r02 + f03 * r03 + f04 * r04
        p01 = f11 * r01 + f12 * r02 + f13 * r03 + f14 * r04
        p11 = f11 * r11 + f12 * r12 + f13 * r13 + f14 * r14
        p02, p03, p04 = r02, r03, r04
        p12, p13, p14 = r12, r13, r14
        # b and c are adapted only while the motor slides (|θ̇| > limit), where (28) holds; in stiction
        # the friction torque is indeterminate and would drive ĉ up (Schmidt "consider" update below)
        adapt = abs(x1) > band
        p00 += q[0] * dt
        p11 += q[1] * dt
        p22 += q[2] * dt
        if adapt:
            p33 += q[3] * dt
            p44 += q[4] * dt
        # update (32) with H selecting θ (row 0) and τ (row 2)
        s00 = p00 + r[0]
        s22 = p22 + r[1]
        det = s00 * s22 - p02 * p02
        i00, i02, i22 = s22 / det, -p02 / det, s00 / det
        e0 = theta_meas[i] - x0
        e2 = tau_meas[i] - tau
        k00, k20 = p00 * i00 + p02 * i02, p00 * i02 + p02 * i22
        k01, k21 = p01 * i00 + p12 * i02, p01 * i02 + p12 * i22
        k02, k22 = p02 * i00 + p22 * i02, p02 * i02 + p22 * i22
        k03, k23 = p03 * i00 + p23 * i02, p03 * i02 + p23 * i22
        k04, k24 = p04 * i00 + p24 * i02, p04 * i02 + p24 * i22
        if not adapt:
            k03 = k04 = k23 = k24 = 0.0
        x[i, 0] = x0 + (k00 * e0 + k20 * e2)
        x[i, 1] = x1 + (k01 * e0 + k21 * e2)
        x[i, 2] = tau + (k02 * e0 + k22 * e2)
        x[i, 3] = max(b + (k03 * e0 + k23 * e2), 0.0)  # friction coefficients are non-negative
        x[i, 4] = max(c + (k04 * e0 + k24 * e2), 0.0)
        # P⁺ = P⁻ − K H P⁻ (H P⁻ = rows 0 and 2 of P⁻), written symmetric
        q00 = p00 - (k00 * p00 + k20 * p02)
        q01 = p01 - (k00 * p01 + k20 * p12)
        q02 = p02 - (k00 * p02 + k20 * p22)
        q03 = p03 - (k00 * p03 + k20 * p23)
        q04 = p04 - (k00 * p04 + k20 * p24)
        q11 = p11 - (k01 * p01 + k21 * p12)
        q12 = p12 - (k01 * p02 + k21 * p22)
        q13 = p13 - (k01 * p03 + k21 * p23)
        q14 = p14 - (k01 * p04 + k21 * p24)
        q22 = p22 - (k02 * p02 + k22 * p22)
        q23 = p23 - (k02 * p03 + k22 * p23)
        q24 = p24 - (k02 * p04 + k22 * p24)
        q33 = p33 - (k03 * p03 + k23 * p23)
        q34 = p34 - (k03 * p04 + k23 * p24)
        q44 = p44 - (k04 * p04 + k24 * p24)
        P[i, 0, 0], P[i, 1, 1], P[i, 2, 2], P[i, 3, 3], P[i, 4, 4] = q00, q11, q22, q33, q44
        P[i, 0, 1] = P[i, 1, 0] = q01
        P[i, 0, 2] = P[i, 2, 0] = q02
        P[i, 0, 3] = P[i, 3, 0] = q03
        P[i, 0, 4] = P[i, 4, 0] = q04
        P[i, 1, 2] = P[i, 2, 1] = q12
        P[i, 1, 3] = P[i, 3, 1] = q13
        P[i, 1, 4] = P[i, 4, 1] = q14
        P[i, 2, 3] = P[i, 3, 2] = q23
        P[i, 2, 4] = P[i, 4, 2] = q24
        P[i, 3, 4] = P[i, 4, 3] = q34


def ekf_initial_state(theta: np.ndarray, tau: np.ndarray, viscous: np.ndarray, coulomb: np.ndarray):
    """EKF state (m,5) at rest at ``theta`` with joint torques ``tau`` and prior friction estimates, and its
    covariance (m,5,5)."""
    m = theta.size
    x = np.zeros((m, N_STATE))
    x[:, 0] = theta
    x[:, 2] = tau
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

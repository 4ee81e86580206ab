"""The EKF velocity and friction observer (31)–(37) against truth and against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from dlrhit_gym import experiments
from dlrhit_gym.observer import ekf_initial_state, ekf_update, transition_coefficients


def test_transition_coefficients_exact_and_limits():
    """(37) against the exact solution of B v̇ = τ − σ v, and its σ → 0 limits."""
    B, dt = 4e-3, 2e-4
    for sigma in (1e-12, 1e-6, 3e-3, 0.8, 40.0):
        a1, a2, a3 = transition_coefficients(sigma, B, dt)
        x = sigma * dt / B
        assert a1 == pytest.approx(np.exp(-x), rel=1e-12)
        v0, tau = 0.7, 0.05
        # exact position and velocity after dt
        v = v0 * np.exp(-x) + tau / max(sigma, 1e-300) * (1 - np.exp(-x)) if x > 1e-8 else v0 + tau * dt / B
        assert a1 * v0 + a2 / B * tau == pytest.approx(v, rel=1e-9)
        assert a2 == pytest.approx(dt, rel=x + 1e-12)
        assert a3 == pytest.approx(dt**2 / (2 * B), rel=x + 1e-12)


@pytest.fixture(scope="module")
def comparison():
    return experiments.observer_comparison(seed=0, duration=4.0)


def test_ekf_velocity_beats_finite_differences_under_quantization(comparison):
    """Backward differences of an encoder with resolution q have RMSE ≈ q / (t_s √6); the EKF must do
    far better because it integrates the motor model."""
    res, dt = 2.0e-5, 2.0e-4
    assert comparison["rmse_fd"] == pytest.approx(res / (dt * np.sqrt(6)), rel=0.15)
    assert comparison["rmse_ekf"] < 0.5 * comparison["rmse_fd"]


def test_ekf_friction_estimates_converge_from_wrong_priors(comparison):
    """Started 50 % low, ĉ must reach the plant's Coulomb friction during 4 s of excitation."""
    true_c = np.array(comparison["true_coulomb"])
    final_c = np.array(comparison["final_coulomb"])
    assert np.all(np.abs(final_c / true_c - 1) < 0.15)
    # b̂ leaves its prior (0.5 β) and moves toward β; it is weakly excited next to α here
    true_b = np.array(comparison["true_viscous"])
    final_b = np.array(comparison["final_viscous"])
    assert np.all(final_b > 0.7 * true_b) and np.all(final_b < 2.0 * true_b)


def test_friction_states_are_held_in_stiction():
    """At rest with an unbalanced torque (stiction) the Coulomb term is indeterminate: b̂, ĉ stay put."""
    x, P = ekf_initial_state(np.zeros(2), np.full(2, 3e-3), np.full(2, 0.04))
    q = np.array([0.0, 0.03, 3.0, 1e-7, 1e-4])
    r = np.array([1e-12, 4e-6])
    for _ in range(2000):
        ekf_update(x, P, np.zeros(2), np.full(2, 0.03), np.full(2, 4e-3), 2e-4, q, r, 0.05)
    np.testing.assert_allclose(x[:, 3:], [[3e-3, 0.04]] * 2)
    assert np.abs(x[:, 1]).max() < 0.05  # the observer agrees that it is not moving
    assert np.all(np.linalg.eigvalsh(P) > -1e-15)  # the covariance stays positive semi-definite

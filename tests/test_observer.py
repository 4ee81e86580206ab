"""The EKF velocity and friction observer (31)–(37) against truth and against finite differences."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dlrhit_gym import Hand
from dlrhit_gym.paper import experiments
from dlrhit_gym.sim.observer import ekf_initial_state, ekf_update, transition_coefficients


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


def _friction_after_excitation(prior: float) -> tuple[np.ndarray, np.ndarray]:
    """b̂/β and ĉ/α of every motor after 4 s of multi-sine excitation, the EKF started at ``prior`` × truth."""
    probe = Hand(scene="free", fingers=("index",))
    start = [
        dataclasses.replace(p, viscous=prior * p.viscous, coulomb=prior * p.coulomb)
        for p in experiments.true_friction(probe)
    ]
    hand, trace = experiments.excitation(seed=0, duration=4.0, friction_params=start)
    truth = experiments.true_friction(hand)
    b = trace.viscous_estimate[-1, 0] / [p.viscous for p in truth]
    c = trace.coulomb_estimate[-1, 0] / [p.coulomb for p in truth]
    return b, c


@pytest.mark.parametrize("prior", [1.0, 0.5])
def test_ekf_friction_estimates_are_unbiased(prior):
    """Started at the truth or 50 % low: after 4 s of excitation b̂ within 30 % of β and ĉ within 15 % of α
    (with the command two ticks old as its input, b̂ ran 54–77 % high)."""
    b, c = _friction_after_excitation(prior)
    assert np.all(np.abs(b - 1) < 0.30), b
    assert np.all(np.abs(c - 1) < 0.15), c


def test_friction_states_are_held_in_stiction():
    """At rest with an unbalanced torque (stiction) the Coulomb term is indeterminate: b̂, ĉ stay put."""
    x, P = ekf_initial_state(np.zeros(2), np.zeros(2), np.full(2, 3e-3), np.full(2, 0.04))
    q = np.array([0.0, 0.03, 3.0, 1e-7, 1e-4])
    r = np.array([1e-12, 4e-6])
    for _ in range(2000):  # 0.03 N·m of motor torque against 0.04 N·m of Coulomb friction, no spring torque
        ekf_update(x, P, np.zeros(2), np.zeros(2), np.full(2, 0.03), np.full(2, 4e-3), 2e-4, q, r, 0.05)
    np.testing.assert_allclose(x[:, 3:], [[3e-3, 0.04]] * 2)
    assert np.abs(x[:, 1]).max() < 0.05  # the observer agrees that it is not moving
    assert np.all(np.linalg.eigvalsh(P) > -1e-15)  # the covariance stays positive semi-definite

"""Damping design by double diagonalization, Λ near the stretched finger, and the torque loop (7)–(9)."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
import scipy.linalg

from dlrhit_gym import Hand, HandParams
from dlrhit_gym.sim.impedance import cartesian_inertia, double_diagonalization, symmetric_eig3, torque_loop
from dlrhit_gym.sim.kinematics import L_INV
from dlrhit_gym.sim.params import COUPLING, DISTAL_MAP


def _random_spd(rng, scale):
    a = rng.normal(size=(3, 3))
    return scale * (a @ a.T + 0.3 * np.eye(3))


def _modal_damping_ratios(lam, K, D):
    """ξ of each mode of Λẍ + Dẋ + Kx = 0 in the generalized eigenvectors of (K, Λ) — scipy as the referee."""
    w, V = scipy.linalg.eigh(K, lam)
    Dm = V.T @ D @ V
    return np.diag(Dm) / (2 * np.sqrt(w)), Dm


@pytest.mark.parametrize("xi", [0.3, 0.7, 1.0, 1.5])
def test_double_diagonalization_gives_xi_in_every_mode(xi):
    rng = np.random.default_rng(int(xi * 10))
    for _ in range(20):
        lam, K = _random_spd(rng, 0.05), _random_spd(rng, 800.0)
        D = np.empty((3, 3))
        double_diagonalization(lam, K, np.full(3, xi), D, np.empty((7, 3, 3)), np.eye(3))
        ratios, Dm = _modal_damping_ratios(lam, K, D)
        np.testing.assert_allclose(ratios, xi, rtol=1e-9)
        # modes decoupled: the damping is diagonal in the modal basis
        assert np.abs(Dm - np.diag(np.diag(Dm))).max() < 1e-9 * np.abs(Dm).max()
        np.testing.assert_allclose(D, D.T)


def test_per_axis_damping_ratios_scale_symmetrically():
    rng = np.random.default_rng(3)
    lam, K = _random_spd(rng, 0.05), np.diag([300.0, 600.0, 900.0])
    xi = np.array([0.4, 0.9, 1.3])
    D, D1 = np.empty((3, 3)), np.empty((3, 3))
    double_diagonalization(lam, K, xi, D, np.empty((7, 3, 3)), np.eye(3))
    double_diagonalization(lam, K, np.ones(3), D1, np.empty((7, 3, 3)), np.eye(3))
    np.testing.assert_allclose(D, np.sqrt(np.outer(xi, xi)) * D1, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(D) > 0)


def test_jacobi_eigensolver():
    rng = np.random.default_rng(4)
    for _ in range(50):
        A = _random_spd(rng, 1.0) - 1.5 * np.eye(3)  # also indefinite
        w, V = np.empty(3), np.linalg.qr(rng.normal(size=(3, 3)))[0]  # any orthonormal start
        symmetric_eig3(A.copy(), w, V, np.empty((3, 3)))
        np.testing.assert_allclose(V @ np.diag(w) @ V.T, A, atol=1e-12)
        np.testing.assert_allclose(np.sort(w), np.linalg.eigvalsh(A), atol=1e-12)


def test_cartesian_inertia_is_bounded_at_the_stretched_finger():
    """At q = 0 the finger is straight: J is ill-conditioned (only the 7 mm pad offset keeps it regular), and
    where it loses rank altogether Λ must still stay finite (damped least squares)."""
    hand = Hand(fingers=("index",))
    eps = hand.params.controller.singularity_damping
    ch = hand.chains
    M = DISTAL_MAP.T @ ch.mass_matrix(0, np.zeros(4)) @ DISTAL_MAP + COUPLING.T @ np.diag([8e-4] * 3) @ COUPLING
    J = ch.tip_jacobian(0, np.zeros(4)) @ DISTAL_MAP
    sv = np.linalg.svd(J, compute_uv=False)
    assert sv[-1] < 0.1 * sv[0]  # ill-conditioned when stretched
    J[:, 2] = J[:, 1]  # now exactly rank deficient
    lam = np.empty((3, 3))
    cartesian_inertia(J, M, eps, lam, np.empty((3, 3, 3)))
    inv = J @ np.linalg.solve(M, J.T)
    bound = 3.0 / (eps * np.trace(inv))  # λ_max(Λ) ≤ 1 / ε̄
    assert np.all(np.isfinite(lam)) and np.linalg.eigvalsh(lam).max() <= bound * (1 + 1e-9)
    D = np.empty((3, 3))
    double_diagonalization(lam, np.eye(3) * 500.0, np.full(3, 0.7), D, np.empty((7, 3, 3)), np.eye(3))
    assert np.all(np.isfinite(D))


def test_stretched_finger_stays_stable_under_control():
    hand = Hand(fingers=("index",), seed=0)
    hand.reset(posture=[[0.0, np.deg2rad(5.5), np.deg2rad(5.5)]])  # at the DH lower limits: nearly straight
    x0 = hand.target
    hand.set_target(x0 + [[0.0, 0.0, 0.01]], stiffness=[[1000.0] * 3])  # pull along the singular direction
    hand.run(0.5)
    hand.set_target(x0)
    hand.run(0.5)
    assert np.all(np.isfinite(hand.data.qpos)) and np.abs(hand.data.qvel).max() < 1.0


def test_torque_loop_shapes_the_motor_inertia():
    """(7)–(9): with τ_m from the loop, B θ̈ = τ_m − τ_s − τ_f equals B B_θ⁻¹ (u − τ_s − B_θ B⁻¹ τ_f)."""
    rng = np.random.default_rng(5)
    B, Bt = np.full(3, 4e-3), np.full(3, 8e-4)
    u, tau_s, tau_f = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 0.04
    tau_m = np.empty(3)
    torque_loop(u, 0, tau_s, B, Bt, np.zeros(3), tau_m)
    acc_plant = (tau_m - tau_s - tau_f) / B
    acc_shaped = (u - tau_s - Bt / B * tau_f) / Bt
    np.testing.assert_allclose(acc_plant, acc_shaped)
    # friction compensation adds τ̂_f: a perfect estimate removes friction from the closed loop
    torque_loop(u, 0, tau_s, B, Bt, tau_f, tau_m)
    np.testing.assert_allclose((tau_m - tau_s - tau_f) / B, (u - tau_s) / Bt)


def test_motor_side_jacobian_in_the_law():
    """(22) in the compiled loop: moving x_d by δ along axis k changes the first tick's motor torque by
    (B/B_θ) J_θᵀ K_x δ e_k (the torque loop (7)–(9) scales u by B/B_θ), with J_θ = J S L⁻¹ from MuJoCo's own
    site Jacobian at the rest posture (where q̄(θ) = q)."""
    p = HandParams()
    p = dataclasses.replace(p, controller=dataclasses.replace(p.controller, target_time_constant=0.0))
    K_x, delta = 800.0, 1e-4

    def first_tick(offset):
        hand = Hand(fingers=("index",), seed=0, params=p, perfect_sensors=True, friction_compensation=False)
        hand.set_target(hand.target + offset, stiffness=[[K_x] * 3])
        return hand, hand.run(hand.dt, record=True).motor_torque[0, 0]

    hand, base = first_tick(np.zeros((1, 3)))
    jac = np.zeros((3, hand.model.nv))
    mujoco.mj_jacSite(hand.model, hand.data, jac, None, hand.index.tip_site[0])
    J_theta = jac[:, hand.index.link_dof[0]] @ DISTAL_MAP @ L_INV
    ratio = 1.0 / p.controller.inertia_scale  # B / B_θ
    for k in range(3):
        e = np.zeros((1, 3))
        e[0, k] = delta
        moved = first_tick(e)[1]
        np.testing.assert_allclose((moved - base) / delta, ratio * K_x * J_theta.T[:, k], rtol=1e-5)

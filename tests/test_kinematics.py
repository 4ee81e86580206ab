"""x(θ), J_x(θ), g(q), M(q) and q̄(θ) against MuJoCo and finite differences."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dlrhit_gym.sim.kinematics import L_INV, FingerChains, joint_compliance
from dlrhit_gym.sim.model import HandIndex, load_model
from dlrhit_gym.sim.params import COUPLING, DISTAL_MAP, FINGERS, HandParams


@pytest.fixture(scope="module")
def plant():
    m = load_model("free", FINGERS, HandParams())
    ix = HandIndex.build(m, FINGERS)
    return m, mujoco.MjData(m), ix, FingerChains.from_model(m, ix)


def _posture(rng):
    return np.array([rng.uniform(-0.2, 0.2), rng.uniform(0.2, 1.3), rng.uniform(0.2, 1.0)])


def test_tip_jacobian_gravity_and_inertia_match_mujoco(plant):
    m, d, ix, ch = plant
    rng = np.random.default_rng(1)
    for f in range(len(FINGERS)):
        q4 = DISTAL_MAP @ _posture(rng)
        d.qpos[:] = 0
        d.qpos[ix.link_qpos[f]] = q4
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(ch.tip_position(f, q4), d.site_xpos[ix.tip_site[f]], atol=1e-12)
        jac = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jac, None, ix.tip_site[f])
        np.testing.assert_allclose(ch.tip_jacobian(f, q4), jac[:, ix.link_dof[f]], atol=1e-12)
        # with q̇ = 0, qfrc_bias is the torque that holds the finger against gravity
        np.testing.assert_allclose(ch.holding_torque(f, q4), d.qfrc_bias[ix.link_dof[f]], atol=1e-12)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        dofs = ix.link_dof[f]
        np.testing.assert_allclose(
            ch.mass_matrix(f, q4), full[np.ix_(dofs, dofs)] - np.diag(m.dof_armature[dofs]), rtol=1e-9, atol=1e-15
        )


def test_motor_side_jacobian_against_finite_differences(plant):
    """J_x(θ) = ∂x(q̄(θ))/∂θ ≈ J S L⁻¹ (the gravity deflection's dependence on θ is of order |∂g/∂q|/K)."""
    _, _, _, ch = plant
    k = np.asarray(HandParams().drive.stiffness)
    theta = COUPLING @ np.array([0.05, 0.7, 0.5])
    J = ch.tip_jacobian(1, DISTAL_MAP @ ch.equilibrium(1, theta, k)) @ DISTAL_MAP @ L_INV
    h = 1e-6
    fd = np.empty((3, 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        xp = ch.tip_position(1, DISTAL_MAP @ ch.equilibrium(1, theta + e, k))
        xm = ch.tip_position(1, DISTAL_MAP @ ch.equilibrium(1, theta - e, k))
        fd[:, i] = (xp - xm) / (2 * h)
    # the neglected term: dq̄/dθ = (I + C ∂g/∂q)⁻¹ L⁻¹, relative size ‖C Sᵀ ∂g/∂q S‖ (C = (LᵀKL)⁻¹)
    q3 = ch.equilibrium(1, theta, k)
    dg = np.empty((3, 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        gp = DISTAL_MAP.T @ ch.holding_torque(1, DISTAL_MAP @ (q3 + e))
        gm = DISTAL_MAP.T @ ch.holding_torque(1, DISTAL_MAP @ (q3 - e))
        dg[:, i] = (gp - gm) / (2 * h)
    eps = np.linalg.norm(joint_compliance(k) @ dg, 2)
    assert 0 < eps < 0.01
    np.testing.assert_allclose(J, fd, atol=2 * eps * np.linalg.norm(J, 2) + 1e-8)


def test_gravity_equilibrium_satisfies_the_statics(plant):
    """q̄(θ) solves Lᵀ K (θ − L q̄) = Sᵀ g(S q̄) (26)."""
    m, d, ix, ch = plant
    k = np.asarray(HandParams().drive.stiffness)
    theta = COUPLING @ np.array([-0.1, 0.9, 0.6])
    qbar = ch.equilibrium(2, theta, k)
    lhs = COUPLING.T @ (k * (theta - COUPLING @ qbar))
    d.qpos[:] = 0
    d.qvel[:] = 0
    d.qpos[ix.link_qpos[2]] = DISTAL_MAP @ qbar
    mujoco.mj_forward(m, d)  # MuJoCo's gravity torque at S q̄ (the referee, not the controller's g)
    rhs = DISTAL_MAP.T @ d.qfrc_bias[ix.link_dof[2]]
    assert np.abs(rhs).max() > 1e-3
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-12)
    # the deflection is K⁻¹-small and non-zero: gravity really sags the links
    dq = L_INV @ theta - qbar
    assert 0 < np.abs(dq).max() < np.abs(joint_compliance(k)).max() * np.abs(rhs).max() * 3

"""The energy audit (dlrhit_gym.bench.passivity): its books against physics worked out here, and its bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dlrhit_gym import Hand
from dlrhit_gym.bench import passivity
from dlrhit_gym.bench.passivity import EnergyMeter, audit_run
from dlrhit_gym.sim.kinematics import L_INV, joint_compliance
from dlrhit_gym.sim.params import DISTAL_MAP, HandParams


def _hand(scene="free", filter_s=None, **kw) -> Hand:
    p = HandParams()
    if filter_s is not None:
        p = dataclasses.replace(p, controller=dataclasses.replace(p.controller, target_time_constant=filter_s))
    return Hand(scene=scene, fingers=("index",), seed=0, perfect_sensors=True, params=p, **kw)


def _loop_frequency(hand: Hand) -> float:
    """The fastest mode the torque loop acts through: a shaped motor B_θ on its spring k, ω = √(k / B_θ)."""
    b_theta = hand.params.controller.inertia_scale * min(hand.params.drive.inertia)
    return math.sqrt(max(hand.params.drive.stiffness) / b_theta)


def test_constant_gains_in_free_space_add_no_energy_beyond_the_sampling_bound():
    """Push, let go, constant K_x and x_d, no latency: E_added ≤ ε and ≥ −(dissipation) − ε, where ε is the
    zero-order hold's error: the torque is held for one tick, i.e. late by h/2 on average, which changes a
    power P through a mode of frequency ω by about (ω h / 2) P; ε = (ω h / 2) × the energy the controller's
    springs and damper pass (W_ext + D_damp)."""
    hand = _hand(friction_compensation=False)
    hand.set_target(hand.target, stiffness=[[800.0] * 3], damping_ratio=0.7)
    hand.run(0.1)
    meter = EnergyMeter(hand)
    meter.run(0.1, force=[[0.8, -0.4, 0.6]])
    meter.run(0.15)
    t = meter.totals
    eps = 0.5 * _loop_frequency(hand) * hand.dt * (abs(t["W_ext"]) + t["D_damp"])
    assert t["W_ext"] > 1e-4  # the push did work
    assert abs(t["W_K"]) < 1e-12 and abs(t["W_xd"]) < 1e-12  # nothing moved the gains
    assert t["E_added"] <= eps
    assert t["E_added"] >= -(t["D_damp"] + t["D_fric"] + t["D_link"]) - eps
    assert abs(t["made"]) <= eps


def test_raising_the_stiffness_under_a_deflection_adds_half_delta_k_e_squared():
    """K_x raised in one tick (no command filter) while a held tip force deflects the spring by e: V jumps by
    ½ ΔK |e|², e measured here from the Hand's target and the fingertip at q̄(θ) (kinematics, not the audit)."""
    k1, k2, force = 200.0, 1200.0, np.array([[0.0, 0.6, 0.6]])
    hand = _hand(filter_s=0.0)
    hand.set_target(hand.target, stiffness=[[k1] * 3])
    hand.apply_tip_force(force, 0.3)
    qbar = hand.chains.equilibrium(0, hand.motor_positions()[0], np.asarray(hand.params.drive.stiffness))
    e = hand.target[0] - hand.chains.tip_position(0, DISTAL_MAP @ qbar)
    expected = 0.5 * (k2 - k1) * float(e @ e)
    meter = EnergyMeter(hand)
    meter.force = force
    hand.set_target(hand.target, stiffness=[[k2] * 3], check_stability=False)
    meter.tick()
    assert expected > 1e-4
    assert meter.totals["W_K"] == pytest.approx(expected, rel=0.1)
    assert meter.totals["W_xd"] == pytest.approx(0.0, abs=1e-3 * expected)


def test_port_work_of_a_constant_tip_force_is_force_times_the_series_compliance():
    """A constant force F from rest, until the tip settles: W = Fᵀ δx with δx = (K_x⁻¹ + J (LᵀKL)⁻¹ Jᵀ) F (the
    controller's spring in series with the joint springs); δx is uncertain by the friction band the torque loop
    leaves without compensation, α B_θ/B mapped through (J_θᵀ K_x)⁻¹, so |ΔW| ≤ |F|₁ · max band."""
    K, F = 500.0, np.array([0.8, 0.0, 0.8])
    hand = _hand(friction_compensation=False)
    hand.set_target(hand.target, stiffness=[[K] * 3])
    hand.run(0.2)
    q4 = hand.joint_positions()[0]
    J = hand.chains.tip_jacobian(0, q4) @ DISTAL_MAP
    compliance = np.eye(3) / K + J @ joint_compliance(hand.params.drive.stiffness) @ J.T
    J_theta = hand.chains.tip_jacobian(0, DISTAL_MAP @ L_INV @ hand.motor_positions()[0]) @ DISTAL_MAP @ L_INV
    alpha = np.asarray(hand.params.drive.coulomb) * hand.params.controller.inertia_scale
    band = float(np.max(np.abs(np.linalg.inv(J_theta.T * K)) @ alpha))
    meter = EnergyMeter(hand)
    meter.run(0.4, force=F[None])
    w = float(F @ compliance @ F)
    assert meter.totals["W_ext"] == pytest.approx(w, abs=np.abs(F).sum() * band)


def test_audit_run_books_balance_and_stiffen_makes_w_k():
    row = audit_run("stiffen", stiffness=1000.0, latency=0)
    assert row["W_K"] > 1e-3  # raising K in the press stores energy from nothing
    assert row["E_added"] > 0.5 * row["W_K"] - row["D_damp"]
    total = row["E_added"] - row["W_K"] - row["W_xd"] + row["D_damp"] + row["D_fric"] + row["D_link"]
    assert row["made"] == pytest.approx(total, abs=1e-12)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"scenario": "orbit"}, "scenario"),
        ({"stiffness": 10.0}, "stiffness"),
        ({"stiffness": 5000.0}, "stiffness"),
        ({"damping_ratio": 2.0}, "damping_ratio"),
        ({"latency": -1}, "latency"),
        ({"latency": 1.5}, "latency"),
    ],
)
def test_bad_input_names_the_argument_and_the_accepted_values(kwargs, name):
    with pytest.raises(ValueError, match=name) as err:
        audit_run(**kwargs)
    accepted = {"scenario": "free", "stiffness": "2000", "damping_ratio": "1.5", "latency": ">= 0"}[name]
    assert accepted in str(err.value)


def test_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError):
        audit_run("free", stiffnes=500.0)


def test_quick_cli_writes_table_csv_plot_and_command(tmp_path):
    assert passivity.main(["--quick", "--out", str(tmp_path), "--env-steps", "2"]) == 0
    for name in ("passivity.csv", "passivity.png", "table.md", "command.txt", "envs.csv"):
        assert (tmp_path / name).stat().st_size > 0
    assert "Where energy is made" in (tmp_path / "table.md").read_text()

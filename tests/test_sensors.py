"""Sensor realism (``HandParams.sensors``): torque-sensor gain error and offset, sensing-to-actuation latency,
and what they do to the closed loop, against MuJoCo's own spring torques and commands and a closed form."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dlrhit_gym import Hand, HandParams
from dlrhit_gym.sim.kinematics import L_INV
from dlrhit_gym.sim.params import DISTAL_MAP, SensorParams


def _params(**sensors) -> HandParams:
    p = HandParams()
    return dataclasses.replace(p, sensors=dataclasses.replace(p.sensors, **sensors))


def test_torque_sensors_read_the_plant_springs_with_their_gain_and_offset():
    """A sensor reads (1 + e) τ + offset, τ = MuJoCo's spring torque −K · tendon length; per-sensor errors
    override those of params.sensors from the next reset, and clearing them restores the params' values."""
    hand = Hand(fingers=("index", "ring"), seed=0, perfect_sensors=True, params=_params(torque_offset=0.004))
    m, d, ix = hand.model, hand.data, hand.index
    spring = -m.tendon_stiffness[ix.tendon] * d.ten_length[ix.tendon]
    np.testing.assert_allclose(hand.joint_torques(), spring + 0.004, rtol=1e-12, atol=1e-12)
    gain = np.array([[0.03, -0.02, 0.01], [0.0, 0.02, -0.03]])
    offset = np.array([[0.005, -0.003, 0.0], [0.001, 0.002, -0.004]])
    hand.set_torque_sensor_errors(gain, offset)
    hand.reset()
    spring = -m.tendon_stiffness[ix.tendon] * d.ten_length[ix.tendon]
    np.testing.assert_allclose(hand.joint_torques(), (1 + gain) * spring + offset, rtol=1e-12, atol=1e-12)
    hand.set_torque_sensor_errors()
    hand.reset()
    np.testing.assert_allclose(hand.joint_torques(), spring + 0.004, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("latency", [0, 1, 3])
def test_latency_delays_the_motor_torque_by_whole_ticks(latency):
    """The torque commanded at tick k reaches MuJoCo's actuators (data.ctrl) at tick k + latency; until then
    the torques already in flight act (at reset: the ones that hold the rest posture)."""
    hand = Hand(fingers=("index",), seed=0, perfect_sensors=True, params=_params(latency_ticks=latency))
    act = hand.index.actuator[0]
    holding = hand.joint_torques()[0]
    torque = np.array([[0.05, -0.04, 0.03]])
    hand.set_motor_torque(torque)
    applied = []
    for _ in range(latency + 2):
        hand.run(hand.dt)
        applied.append(hand.data.ctrl[act].copy())
    for k, ctrl in enumerate(applied):
        np.testing.assert_allclose(ctrl, torque[0] if k >= latency else holding, rtol=1e-12, atol=1e-15)
    # the trace logs the torque that acts in each tick (the EKF's known input)
    hand.reset()
    hand.set_motor_torque(torque)
    trace = hand.run((latency + 2) * hand.dt, record=True)
    np.testing.assert_allclose(trace.motor_torque[latency:, 0], np.tile(torque[0], (2, 1)), rtol=1e-12)


def test_torque_sensor_offset_shifts_the_rest_point_by_the_torque_loop_gain():
    """With the torque loop τ_m = B B_θ⁻¹ u + (1 − B B_θ⁻¹) τ_s (7)–(9), a sensor offset δ held at rest
    (τ_m = τ, τ_s = τ + δ) gives u = τ + (1 − r) δ, r = B_θ/B: the impedance law holds (1 − r) δ too much, and
    the fingertip rests −(1 − r) K_x⁻¹ J_θ⁻ᵀ δ away from where it rests without the offset (frictionless
    motors, ideal sensors otherwise)."""
    K_x, delta = 500.0, np.array([0.008, -0.006, 0.004])
    p = HandParams()
    drive = dataclasses.replace(p.drive, coulomb=(0.0, 0.0, 0.0))

    def rest(offset):
        hand = Hand(
            fingers=("index",),
            seed=0,
            perfect_sensors=True,
            friction_compensation=False,
            params=dataclasses.replace(p, drive=drive),
        )
        hand.set_torque_sensor_errors(offset=offset[None])
        hand.reset()
        hand.set_target(hand.target, stiffness=[[K_x] * 3])
        hand.run(1.5)
        return hand

    plain, biased = rest(np.zeros(3)), rest(delta)
    r = p.controller.inertia_scale
    q4 = DISTAL_MAP @ L_INV @ biased.motor_positions()[0]
    J_theta = biased.chains.tip_jacobian(0, q4) @ DISTAL_MAP @ L_INV
    predicted = -np.linalg.solve(J_theta.T, (1.0 - r) * delta) / K_x
    measured = biased.tip_position()[0] - plain.tip_position()[0]
    assert np.linalg.norm(predicted) > 2e-4  # a shift well above the test's resolution
    np.testing.assert_allclose(measured, predicted, atol=0.05 * np.linalg.norm(predicted))


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"latency_ticks": -1}, "latency_ticks"),
        ({"latency_ticks": 1.5}, "latency_ticks"),
        ({"torque_offset": float("nan")}, "torque_offset"),
        ({"torque_gain_error": -1.0}, "torque_gain_error"),
    ],
)
def test_bad_sensor_parameters_name_the_field(kwargs, word):
    with pytest.raises(ValueError, match=word):
        SensorParams(**kwargs)


def test_bad_per_sensor_errors_name_the_argument():
    hand = Hand(fingers=("index",), seed=0)
    with pytest.raises(ValueError, match="gain_error"):
        hand.set_torque_sensor_errors(gain_error=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="gain_error"):
        hand.set_torque_sensor_errors(gain_error=-1.5)
    with pytest.raises(ValueError, match="offset"):
        hand.set_torque_sensor_errors(offset=[np.nan, 0.0, 0.0])

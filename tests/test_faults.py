"""Sensor faults that end safely (issue 43, part 3): each kind injected and detected (or, by design, not),
the episode truncated with ``info["fault"]``, the fingertip force between fault and detection within its
derived bound, deterministic draws, the default envs unchanged, bad input refused.  Every tolerance below
comes from the monitor's own derivation (:func:`dlrhit_gym.sim.faults.monitor_limits`), none from a run."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import dlrhit_gym.envs  # noqa: F401
from dlrhit_gym import Hand
from dlrhit_gym.envs.faults import FAULT_MODEL, check_sensor_faults
from dlrhit_gym.envs.randomization import RANDOMIZATION, SENSOR_RANDOMIZATION
from dlrhit_gym.envs.scripted import FingerPressPolicy
from dlrhit_gym.sim import faults as F
from dlrhit_gym.sim.params import HandParams

PRESS = "DLRHit/FingerPress-v0"


def _pressing_hand(monitor=True, **kw):
    """The index finger pressing the wall of Fig. 3 at 2000 N/m (x_d 15 mm beyond it), settled for 0.3 s."""
    h = Hand(scene="wall", fingers=("index",), seed=0, fault_monitor=monitor, **kw)
    h.set_target(h.target - 0.015 * h.surface.normal, stiffness=[[2000.0] * 3])
    h.run(0.3)
    return h


def _spec(kind, limits, time=0.3, sensor="index_a"):
    """A fault each check must see: a spike twice the range, an offset of the residual band's floor times 3
    (the band grows with the load: its gain term at the sensor's torque is added), an encoder jump of 10 x
    the step limit."""
    magnitude = {
        "spike": 2.0 * limits["tau_range"],
        "offset": 3.0 * limits["residual_floor"] + 2.0 * limits["residual_gain"] * 1.0,
        "encoder": 10.0 * limits["encoder_step"],
    }.get(kind)
    return F.SensorFault(kind, time, sensor, magnitude, 1.0 / 5000.0 if kind == "spike" else None)


def _deadline(kind, limits, magnitude, threshold, dt):
    """The latest tick after the fault at which the monitor must flag it, from its derivation: range and
    encoder_step at the fault's tick; flatline after N repeats; the residual once the observer's step response
    S_k to the sensor error m exceeds twice the band (the healthy part of d̂ is within one band)."""
    if kind in ("spike", "encoder"):
        return 0
    if kind in ("stuck", "dropout"):
        return limits["flat_ticks"]
    h = F.residual_responses(HandParams().drive.inertia[0], limits["gains"][0], dt, 2000)
    S = np.abs(np.cumsum(h["tau"]))  # the step response of |d̂| to a sensor reading 1 N·m off
    return int(np.argmax(np.abs(magnitude) * S > 2.0 * threshold))


@pytest.mark.parametrize("kind", F.KINDS)
def test_each_fault_is_flagged_in_time_and_the_force_stays_within_its_bound(kind):
    """A pressing finger and its healthy twin run tick by tick from the fault on: until the monitor flags the
    faulty one, their fingertip forces differ by at most :func:`force_deviation_bound` of the time since the
    fault (and not at all when it is flagged at its own tick); the flag names the sensor and comes by the
    deadline the check's derivation gives."""
    faulty, twin = _pressing_hand(), _pressing_hand()
    limits = F.monitor_limits(faulty)
    spec = _spec(kind, limits)
    faulty.inject_sensor_fault(spec)
    first = round(spec.time * faulty.control_hz)
    while round(faulty.time * faulty.control_hz) < first:
        faulty.run(faulty.dt)
        twin.run(twin.dt)
    np.testing.assert_array_equal(faulty.tip_force(), twin.tip_force())  # nothing differs before the fault
    report = None
    for k in range(400):
        bound = F.force_deviation_bound(twin, (k + 1) * twin.dt)  # the faulty torques act over k + 1 ticks
        try:
            faulty.run(faulty.dt)
        except F.SensorFaultDetected as e:
            report = e.report
            break
        twin.run(twin.dt)
        deviation = np.linalg.norm(faulty.tip_force() - twin.tip_force(), axis=1)
        assert np.all(deviation <= bound), (k, deviation, bound)
    assert report is not None, f"{kind} not flagged within 400 ticks"
    assert report.sensor == spec.sensor
    delay = round((report.time - spec.time) * faulty.control_hz)
    assert 0 <= delay <= _deadline(kind, limits, spec.magnitude, report.threshold, faulty.dt)
    assert np.all(np.isfinite(faulty.tip_force())) and np.all(np.isfinite(faulty.readings()))
    if delay == 0:  # flagged before the reading reached the motors
        np.testing.assert_array_equal(faulty.tip_force(), twin.tip_force())
    with pytest.raises(F.SensorFaultDetected):  # until reset
        faulty.run(faulty.dt)
    faulty.reset()
    faulty.run(0.01)


def test_a_healthy_monitored_hand_never_flags():
    """No false alarm where nothing failed: pressing at the top of the stiffness range, a fast free move, raw
    motor torques (the fastest motors: the range and encoder limits hold for them too)."""
    h = _pressing_hand()
    h.run(0.5)
    h = Hand(scene="free", fingers=("index", "thumb"), seed=1, fault_monitor=True)
    h.set_target(h.target + 0.01, stiffness=np.full((2, 3), 2000.0), damping_ratio=0.3)
    h.run(0.3)
    rng = np.random.default_rng(0)
    for _ in range(10):
        h.set_motor_torque(rng.uniform(-1, 1, (2, 3)) * np.asarray(h.params.drive.torque_limit))
        h.run(0.04)


def _episode(env, seed, options=None, steps=75, policy=None, rng_seed=0):
    obs, info = env.reset(seed=seed, options=options)
    rng = np.random.default_rng(rng_seed)
    out = [obs]
    for _ in range(steps):
        a = policy(obs) if policy else rng.uniform(-1, 1, env.action_space.shape)
        obs, r, term, trunc, info = env.step(a)
        out.append(obs)
        if term or trunc:
            break
    return np.array(out), info, trunc


def test_default_and_monitored_healthy_episodes_are_bit_identical():
    """``sensor_faults=None`` is the default env; with the monitor on and no fault, the same episode bit for bit
    (randomised, variable gains, random actions)."""
    kw = dict(randomize=True, impedance_mode="variable", disable_env_checker=True)
    plain, _, _ = _episode(gym.make(PRESS, **kw), 3, steps=15)
    none, _, _ = _episode(gym.make(PRESS, sensor_faults=None, **kw), 3, steps=15)
    monitored, info, trunc = _episode(gym.make(PRESS, sensor_faults="offset", **kw), 3, {"sensor_fault": None}, 15)
    np.testing.assert_array_equal(plain, none)
    np.testing.assert_array_equal(plain, monitored)
    assert not trunc and "fault" not in info and info["injected_fault"] is None


@pytest.mark.parametrize("kind", F.KINDS)
def test_env_episodes_end_truncated_with_the_fault_named(kind):
    """Each kind, explicit and large, in a scripted FingerPress episode: truncated, ``info["fault"]`` names the
    sensor and the kind, the observation stays finite, the episode is the healthy one up to the fault."""
    env = gym.make(PRESS, sensor_faults=kind, disable_env_checker=True)
    limits = F.monitor_limits(env.unwrapped.hand)
    spec = _spec(kind, limits, time=1.5, sensor="index_b")
    obs, info, trunc = _episode(env, 0, {"sensor_fault": spec}, policy=FingerPressPolicy(env))
    assert trunc and info["fault"]["kind"] == kind and info["fault"]["sensor"] == "index_b"
    assert not info["fault"]["false_alarm"] and info["fault"]["delay"] >= 0
    assert info["fault"]["time"] == pytest.approx(1.5 + info["fault"]["delay"])
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(info["tip_force"]))
    again = env.step(env.action_space.sample())  # after the end: truncated again, no crash
    assert again[3] and again[4]["fault"] == info["fault"]
    healthy, _, _ = _episode(env, 0, {"sensor_fault": None}, steps=len(obs) - 1, policy=FingerPressPolicy(env))
    np.testing.assert_array_equal(obs[:-1], healthy[: len(obs) - 1])


def test_faults_under_the_residual_band_stay_undetected_by_design():
    """An offset of a tenth of the residual's floor, on a sensor without noise (no flatline check) a stuck
    reading: undetected, reported in ``info["injected_fault"]``, the episode runs to its time limit."""
    env = gym.make(PRESS, sensor_faults=["offset", "stuck"], sensor_noise=False, disable_env_checker=True)
    hand = env.unwrapped.hand
    limits = F.monitor_limits(hand)
    assert limits["flat_ticks"] == 0  # no noise: a repeated reading is no sign of a fault
    small = {"kind": "offset", "time": 1.0, "sensor": "index_a", "magnitude": 0.1 * limits["residual_floor"]}
    obs, info, trunc = _episode(env, 0, {"sensor_fault": small}, policy=FingerPressPolicy(env))
    assert trunc and "fault" not in info and len(obs) == 76
    assert info["injected_fault"]["magnitude"] == small["magnitude"]


def test_the_draw_is_deterministic_inside_the_episode_and_of_every_kind():
    """The same seed draws the same fault; over seeds every listed kind and every sensor comes, at times inside
    the episode's :data:`FAULT_MODEL` share, on the control ticks."""
    env = gym.make(PRESS, sensor_faults=list(F.KINDS), disable_env_checker=True)
    draws = []
    for seed in range(40):
        env.reset(seed=seed)
        f = env.unwrapped._fault_schedule.info()["injected_fault"]
        env.reset(seed=seed)
        assert env.unwrapped._fault_schedule.info()["injected_fault"] == f
        draws.append(f)
    seconds = env.unwrapped.episode_seconds
    assert {d["kind"] for d in draws} == set(F.KINDS)
    assert {d["sensor"] for d in draws} == set(F.sensor_names(("index",)))
    lo, hi = FAULT_MODEL["time"]
    assert all(lo * seconds - 1e-3 <= d["time"] <= hi * seconds + 1e-3 for d in draws)
    assert all(abs(d["time"] * 5000 - round(d["time"] * 5000)) < 1e-6 for d in draws)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="stuck.*dropout.*spike.*offset.*encoder"):
        gym.make(PRESS, sensor_faults="melted")
    for bad in ([], ["stuck", 3], 3):
        with pytest.raises(ValueError, match="sensor_faults"):
            check_sensor_faults(bad)
    with pytest.raises(TypeError, match="sensor_fault"):
        gym.make(PRESS, sensor_fault="stuck")
    with pytest.raises(ValueError, match=">= 0"):
        F.SensorFault("stuck", -0.1, "index_a")
    with pytest.raises(ValueError, match="one of"):
        F.SensorFault("melted", 0.1)
    env = gym.make(PRESS, sensor_faults="stuck", disable_env_checker=True)
    with pytest.raises(ValueError, match="index_middle"):
        env.reset(options={"sensor_fault": {"kind": "stuck", "sensor": "thumb_a"}})
    with pytest.raises(ValueError, match=">= 0"):
        env.reset(options={"sensor_fault": {"kind": "stuck", "time": -1.0}})
    with pytest.raises(TypeError):
        env.reset(options={"sensor_fault": {"kind": "stuck", "when": 1.0}})
    with pytest.raises(ValueError, match="sensor_faults"):
        gym.make(PRESS, disable_env_checker=True).reset(options={"sensor_fault": None})
    with pytest.raises(ValueError, match="magnitude"):
        Hand(fingers=("index",)).inject_sensor_fault(F.SensorFault("offset", 0.1, "index_a"))


def test_the_monitor_envelope_covers_the_domain_randomisation():
    """The healthy plant the thresholds assume (``params.fault_monitor``) contains every randomised one."""
    fm = HandParams().fault_monitor
    assert 1 - fm.friction_uncertainty <= RANDOMIZATION["motor_coulomb"][0]
    assert RANDOMIZATION["motor_coulomb"][1] <= 1 + fm.friction_uncertainty
    assert RANDOMIZATION["motor_viscous"][1] <= 1 + fm.friction_uncertainty
    assert 1 - fm.stiffness_uncertainty <= RANDOMIZATION["transmission_stiffness"][0]
    assert RANDOMIZATION["transmission_stiffness"][1] <= 1 + fm.stiffness_uncertainty
    assert (
        fm.noise_factor[0] <= RANDOMIZATION["torque_noise"][0] <= RANDOMIZATION["torque_noise"][1] <= fm.noise_factor[1]
    )
    assert max(map(abs, SENSOR_RANDOMIZATION["torque_gain_error"])) <= fm.torque_gain_error
    assert max(map(abs, SENSOR_RANDOMIZATION["torque_offset"])) <= fm.torque_offset


def test_thresholds_follow_the_parameters():
    """A stiffer transmission widens the range, a finer encoder narrows the encoder step, more noise shortens the
    flat run: the thresholds are functions of the model, and the observer's residual sums to one (unbiased)."""
    base = F.monitor_limits(Hand(fingers=("index",)))
    p = HandParams()
    stiff = dataclasses.replace(p, drive=dataclasses.replace(p.drive, stiffness=(60.0, 60.0, 60.0)))
    assert F.monitor_limits(Hand(fingers=("index",), params=stiff))["tau_range"] > base["tau_range"]
    fine = dataclasses.replace(p, sensors=dataclasses.replace(p.sensors, encoder_resolution=1e-6))
    assert F.monitor_limits(Hand(fingers=("index",), params=fine))["encoder_step"] < base["encoder_step"]
    noisy = dataclasses.replace(p, sensors=dataclasses.replace(p.sensors, torque_noise=2e-2))
    assert F.monitor_limits(Hand(fingers=("index",), params=noisy))["flat_ticks"] < base["flat_ticks"]
    assert base["H1"] == pytest.approx(1.0, abs=1e-9)

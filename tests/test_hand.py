"""The Hand API and the closed loop: energy (24)–(25), static error, contact force against stiffness."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from dlrhit_gym import Hand, HandParams
from dlrhit_gym.paper.experiments import felt_stiffness, press_into_wall, series_stiffness_force
from dlrhit_gym.sim.contacts import contact_forces
from dlrhit_gym.sim.hand import SimulationUnstable
from dlrhit_gym.sim.kinematics import L_INV, joint_compliance
from dlrhit_gym.sim.params import COUPLING, DISTAL_MAP


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"scene": "moon"}, "scene"),
        ({"fingers": ("index", "pinky")}, "fingers"),
        ({"fingers": "palm"}, "fingers"),
        ({"observer": "kalman"}, "observer"),
        ({"control_hz": 3000}, "control_hz"),
        ({"control_hz": -5}, "control_hz"),
    ],
)
def test_bad_constructor_arguments(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Hand(**kwargs)


def test_bad_targets_name_the_argument():
    hand = Hand(fingers=("index", "middle"))
    with pytest.raises(ValueError, match="x_d"):
        hand.set_target(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="x_d"):
        hand.set_target([[np.nan, 0, 0], [0, 0, 0]])
    with pytest.raises(ValueError, match="stiffness"):
        hand.set_target(hand.target, stiffness=[[100, -1, 100]] * 2)
    with pytest.raises(ValueError, match="stiffness"):
        hand.set_target(hand.target, stiffness=np.ones((2, 4)))
    with pytest.raises(ValueError, match="damping_ratio"):
        hand.set_target(hand.target, damping_ratio=0.0)
    with pytest.raises(ValueError, match="force"):
        hand.apply_tip_force(np.ones((1, 3)), 0.1)
    with pytest.raises(ValueError, match="duration"):
        hand.run(-1.0)
    with pytest.raises(ValueError, match="surface"):
        hand.set_surface([0, 0, 0], [0, 0, 1])


def test_full_spd_stiffness_is_accepted():
    hand = Hand(fingers=("index",))
    K = np.array([[600.0, 100.0, 0.0], [100.0, 400.0, 50.0], [0.0, 50.0, 300.0]])
    hand.set_target(hand.target, stiffness=K[None])
    np.testing.assert_allclose(hand.stiffness[0], K)


# ---------------------------------------------------------------- determinism and instability
def test_same_seed_same_trajectory_different_seed_differs():
    def tips(seed):
        hand = Hand(fingers=("index",), seed=seed)
        hand.set_target(hand.target + [[0.0, 0.0, -0.005]])
        return hand.run(0.1, record=True).tip

    np.testing.assert_array_equal(tips(3), tips(3))
    assert not np.array_equal(tips(3), tips(4))


def test_instability_raises_and_keeps_state_finite():
    """A transmission far stiffer than the 200 µs step can integrate (ω t_s ≫ 2) must diverge cleanly."""
    p = HandParams()
    p = dataclasses.replace(p, drive=dataclasses.replace(p.drive, stiffness=(1e5, 1e5, 1e5)))
    hand = Hand(fingers=("index",), params=p, seed=0)
    hand.set_target(hand.target + [[0.0, 0.0, -0.003]])
    with pytest.raises(SimulationUnstable):
        hand.run(0.5)
    assert hand.unstable_reason
    with pytest.raises(SimulationUnstable):
        hand.run(0.01)
    hand.reset()
    assert np.all(np.isfinite(hand.tip_position()))


def test_a_state_mujoco_resets_ends_the_run():
    """A link position beyond MuJoCo's limit (mjMAXVAL, 1e10) makes ``mj_step`` warn (mjWARN_BADQPOS) and reset
    the data to rest, with finite velocities: the run must still end unstable, naming MuJoCo's reset."""
    hand = Hand(fingers=("index",), seed=0)
    hand.run(0.01)
    hand.data.qpos[hand.index.link_qpos[0, 1]] = 1e11
    with pytest.raises(SimulationUnstable, match="MuJoCo"):
        hand.run(0.01)
    assert "MuJoCo" in hand.unstable_reason
    hand.reset()
    hand.run(0.01)  # a reset clears it
    assert hand.unstable_reason is None


# ---------------------------------------------------------------- energy (24)–(25)
def _lyapunov(hand: Hand, x_d: np.ndarray, K_x: float) -> float:
    """V of (24) with gravity off: link and shaped-motor kinetic energy, springs, Cartesian spring."""
    d, ix = hand.data, hand.index
    q, qd = d.qpos[ix.link_qpos[0]], d.qvel[ix.link_dof[0]]
    th, thd = d.qpos[ix.motor_qpos[0]], d.qvel[ix.motor_dof[0]]
    M = hand.chains.mass_matrix(0, q)
    B_theta = hand.params.controller.inertia_scale * np.asarray(hand.params.drive.inertia)
    defl = COUPLING @ q[:3] - th
    x = hand.chains.tip_position(0, DISTAL_MAP @ (L_INV @ th))  # x(θ), the motor-side fingertip
    return float(
        0.5 * qd @ M @ qd
        + 0.5 * thd @ (B_theta * thd)
        + 0.5 * defl @ (np.asarray(hand.params.drive.stiffness) * defl)
        + 0.5 * K_x * np.sum((x - x_d) ** 2)
    )


def test_energy_does_not_grow_with_fixed_target_and_no_contact():
    hand = Hand(fingers=("index",), seed=0, perfect_sensors=True, friction_compensation=False, observer="fd")
    hand.model.opt.gravity[:] = 0.0
    hand.chains.gravity[:] = 0.0
    hand.reset()
    K_x = 800.0
    hand.set_target(hand.target, stiffness=[[K_x] * 3])
    hand.apply_tip_force([[1.0, -0.5, 1.0]], 0.3)  # store energy in the springs, then let go
    x_d = hand.target[0]
    V = [_lyapunov(hand, x_d, K_x)]
    for _ in range(150):
        hand.run(0.002)
        V.append(_lyapunov(hand, x_d, K_x))
    V = np.array(V)
    assert V[0] > 1e-4  # something to dissipate
    assert np.max(np.diff(V)) < 1e-3 * V[0]  # non-increasing up to discretization
    assert V[-1] < 0.05 * V[0]


# ---------------------------------------------------------------- static error after release (Fig. 4)
def _friction_band_bound(hand: Hand, K_x: float) -> float:
    """Largest static error friction can leave: motor torque errors up to α B_θ/B, mapped through the
    Cartesian stiffness, |δx| ≤ ‖(J_θᵀ K_x)⁻¹‖₁ · α B_θ/B per axis (the paper's torque loop scales friction)."""
    p = hand.params
    q4 = DISTAL_MAP @ L_INV @ hand.motor_positions()[0]
    J_theta = hand.chains.tip_jacobian(0, q4) @ DISTAL_MAP @ L_INV
    alpha = np.asarray(p.drive.coulomb) * p.controller.inertia_scale
    return float(np.max(np.abs(np.linalg.inv(J_theta.T * K_x)) @ alpha))


@pytest.mark.parametrize("compensation", [True, False])
def test_static_error_after_release(compensation):
    K_x = 500.0
    hand = Hand(fingers=("index",), seed=1, friction_compensation=compensation)
    hand.set_target(hand.target, stiffness=[[K_x] * 3])
    x_d = hand.target[0]
    bound = _friction_band_bound(hand, K_x)
    worst = np.zeros(3)
    for push in ([1.5, 0, 0], [0, -1.5, 0], [0, 0, 1.5], [-1.0, 1.0, -1.0]):
        hand.apply_tip_force([push], 0.3)
        assert np.linalg.norm(hand.tip_position()[0] - x_d) > 1e-3  # the push really moved it
        hand.run(1.0)
        worst = np.maximum(worst, np.abs(hand.tip_position()[0] - x_d))
    assert np.all(worst < bound * 1.1)
    if compensation:
        assert np.all(worst < 2e-4)  # the paper: < 0.2 mm in x, y and z


def test_displacement_under_a_tip_force_matches_the_series_compliance():
    """Under a steady force F the tip yields by (K_x⁻¹ + J (LᵀKL)⁻¹ Jᵀ) F (controller spring in series with
    the joint springs), up to the friction band."""
    K_x = 400.0
    hand = Hand(fingers=("index",), seed=0)
    hand.set_target(hand.target, stiffness=[[K_x] * 3])
    x_d = hand.target[0]
    F = np.array([0.8, 0.4, -0.6])
    hand.apply_tip_force([F], 0.6)
    q4 = hand.joint_positions()[0]
    J = hand.chains.tip_jacobian(0, q4) @ DISTAL_MAP
    predicted = (np.eye(3) / K_x + J @ joint_compliance(hand.params.drive.stiffness) @ J.T) @ F
    measured = hand.tip_position()[0] - x_d
    assert np.abs(measured - predicted).max() < _friction_band_bound(hand, K_x) * 1.2
    assert np.linalg.norm(measured) > 2e-3


def _step_response(damping_design_hz: float) -> np.ndarray:
    p = HandParams()
    params = dataclasses.replace(p, controller=dataclasses.replace(p.controller, damping_design_hz=damping_design_hz))
    hand = Hand(scene="free", fingers=("index",), seed=0, params=params, perfect_sensors=True)
    hand.set_target(hand.target + [[0.0, 0.005, -0.003]], stiffness=[[300, 800, 1500]])
    return hand.run(0.3, record=True).tip[:, 0]


def test_damping_designed_at_1_khz_follows_the_per_tick_design():
    """D_x designed every 5th tick and held (the default, 1 kHz) against D_x designed every tick (5 kHz): the
    fingertip's response to a 5.8 mm step of x_d differs by under 1 % of the step."""
    held, every_tick = _step_response(1000.0), _step_response(5000.0)
    deviation = np.abs(held - every_tick).max()
    assert 0.0 < deviation < 0.01 * np.hypot(0.005, 0.003)  # > 0: the design really is held between ticks
    with pytest.raises(ValueError, match="damping_design_hz"):
        _step_response(0.0)


def test_noise_drawn_in_blocks_is_the_noise_of_one_draw_per_run():
    from dlrhit_gym.sim.sensors import TorqueNoise

    noise = TorqueNoise(np.random.default_rng(5), 6)
    blocks = [noise.take(n, 2e-3) for n in (3, 40000, 1, 250)]
    reference = np.random.default_rng(5)
    for block in blocks:
        np.testing.assert_array_equal(block, reference.normal(0.0, 2e-3, size=block.shape))
    assert not np.any(noise.take(4, 0.0))


# ---------------------------------------------------------------- wall contact (Fig. 3)
def _press(K_x: float, penetration: float):
    hand = Hand(scene="wall", fingers=("index",), seed=0)
    n = press_into_wall(hand, K_x, penetration)
    force = hand.tip_force()[0]
    q4 = DISTAL_MAP @ L_INV @ hand.motor_positions()[0]
    J_theta = hand.chains.tip_jacobian(0, q4) @ DISTAL_MAP @ L_INV
    p = hand.params
    alpha = np.asarray(p.drive.coulomb) * p.controller.inertia_scale
    band = float(np.abs(np.linalg.solve(J_theta, n)) @ alpha)  # |nᵀ J_θ⁻ᵀ e| for motor torque errors |e| ≤ α B_θ/B
    return float(force @ n), series_stiffness_force(hand, 0, n, penetration, K_x), band, hand


@pytest.mark.parametrize("K_x", [300.0, 800.0])
def test_steady_wall_force_matches_the_commanded_stiffness(K_x):
    """Fig. 3 against a rigid wall: the force is K_x in series with the joint springs, within the friction
    band, and the fingertip sinks less than 0.05 mm per 2 N into the wall (MuJoCo's contact distance)."""
    penetration = 0.003
    f_n, predicted, band, hand = _press(K_x, penetration)
    assert f_n > 0.3 * K_x * penetration  # in contact, pressing
    assert predicted <= K_x * penetration  # the joint springs in series only soften
    # the wall itself gives way by the contact's penetration: a rigid one adds nothing beyond the band
    assert abs(f_n - predicted) < band
    d = hand.data
    sink = -float(np.min(d.contact.dist[: d.ncon]))
    assert 0.0 < sink < 0.05e-3 * f_n / 2.0


def test_wall_friction_is_the_declared_coefficient():
    """Dragged along the wall, the fingertip slides with |F_t| = μ F_n for the wall's μ (0.4 here, below
    the finger's 1.0: MuJoCo's own mixing would take the larger)."""
    mu = 0.4
    contact = HandParams().contact
    wall = dataclasses.replace(contact.wall, friction=(mu, 0.005, 0.0001))
    params = dataclasses.replace(HandParams(), contact=dataclasses.replace(contact, wall=wall))
    hand = Hand(scene="wall", fingers=("index",), params=params, seed=0)
    n = press_into_wall(hand, 500.0, 0.004)
    t = np.cross(n, [0.0, 0.0, 1.0])
    t /= np.linalg.norm(t)
    x_d = hand.target[0].copy()
    ratios = []
    for k in range(100):  # x_d along the wall at 20 mm/s for 0.4 s
        x_d += 0.02 * 0.004 * t
        hand.set_target(x_d[None])
        p0 = hand.tip_position()[0].copy()
        hand.run(0.004)
        speed = np.linalg.norm(hand.tip_position()[0] - p0) / 0.004
        f = hand.tip_force()[0]
        f_n = float(f @ n)
        if k > 20 and speed > 0.005 and f_n > 0.5:
            ratios.append(np.linalg.norm(f - f_n * n) / f_n)
    assert len(ratios) > 30, "the fingertip does not slide"
    np.testing.assert_allclose(np.median(ratios), mu, rtol=0.01)


def test_sampled_contact_forces_are_the_solver_forces_on_the_finger():
    """Hand.tip_force (MuJoCo's contact sensor) and the in-loop samples of run_sampled against the forces read
    straight from the constraint solver (contacts.contact_forces, the efc_force of every contact)."""
    f_n, _, _, hand = _press(500.0, 0.003)
    ref = contact_forces(hand.model, hand.data, hand.index.tip_geom)
    np.testing.assert_allclose(hand.tip_force(), ref, rtol=1e-12, atol=1e-12)  # the finger's force, not the wall's
    assert ref[0] @ hand.surface.normal > 1.0  # the wall pushes the pad back along its normal
    samples = hand.run_sampled(0.1, 25)  # every 20 ticks
    assert samples.force.shape == samples.tip.shape == (25, 1, 3)
    np.testing.assert_array_equal(samples.force[-1], hand.tip_force())
    np.testing.assert_array_equal(samples.tip[-1], hand.tip_position())
    # in the steady press each in-loop sample (the force of one physics step earlier) is the same force
    np.testing.assert_allclose(samples.force[:, 0], np.broadcast_to(ref[0], (25, 3)), rtol=0, atol=0.02 * f_n)
    np.testing.assert_allclose(samples.tip[:, 0], np.broadcast_to(hand.tip_position()[0], (25, 3)), atol=2e-5)
    with pytest.raises(ValueError, match="n_samples"):
        hand.run_sampled(0.1, 7)  # 500 ticks are not 7 equal parts


def test_samples_carry_the_sensor_readings_of_their_ticks():
    """The sensor side of run_sampled's samples is what the per-tick trace of the same run records at the
    same ticks (encoders, torque sensors, x(q̄(θ))), and the sensed force of the last sample is the Hand's."""
    twins = []
    for _ in range(2):
        hand = Hand(scene="wall", fingers=("index",), seed=3)
        hand.set_target(hand.target - 0.015 * hand.surface.normal)
        hand.run(0.3)
        twins.append(hand)
    samples = twins[0].run_sampled(0.1, 25)
    trace = twins[1].run(0.1, record=True)
    ticks = np.arange(19, 500, 20)
    np.testing.assert_array_equal(samples.encoder, trace.encoder[ticks])
    np.testing.assert_array_equal(samples.joint_torque, trace.joint_torque[ticks])
    np.testing.assert_array_equal(samples.tip_theta, trace.tip_theta[ticks])
    np.testing.assert_array_equal(samples.force[-1], twins[1].tip_force())
    sensed = twins[0].sampled_force_estimates(samples)
    np.testing.assert_array_equal(sensed[-1], twins[0].estimated_tip_force())
    assert sensed[-1, 0] @ twins[0].surface.normal > 1.0
    # the compiled loop's own estimates at the samples: those of the same readings, at the pad point or where
    # the wall of the given normal touches the fingertip capsule
    np.testing.assert_array_equal(samples.force_estimate, sensed)
    normals = twins[0].surface.normal[None]
    on_wall = twins[0].run_sampled(0.1, 25, normals)
    np.testing.assert_array_equal(on_wall.force_estimate, twins[0].sampled_force_estimates(on_wall, normals))
    np.testing.assert_array_equal(on_wall.force_estimate[-1], twins[0].estimated_tip_force(normals))
    assert not np.array_equal(on_wall.force_estimate[-1], twins[0].estimated_tip_force())  # the moment arm
    with pytest.raises(ValueError, match="normals"):
        twins[0].run_sampled(0.1, 25, np.zeros((2, 3)))


def test_recorded_runs_replay_through_bare_mujoco_to_the_same_state():
    """Hand.recording keeps each run's start and torques; MuJoCo alone, fed those torques, lands on the same
    state (the referee of the throughput benchmarks)."""
    from dlrhit_gym.bench.bare import BareReplay

    hand = Hand(scene="wall", fingers=("index",), seed=0)
    hand.set_target(hand.target - 0.015 * hand.surface.normal)  # into the wall: contacts in the replay
    with hand.recording() as records:
        assert hand.run(0.1) is None
        hand.run_sampled(0.1, 5)
    assert len(records) == 2 and records[1].trace.motor_torque.shape == (500, 1, 3)
    assert hand.tip_force()[0] @ hand.surface.normal > 0.5
    bare = BareReplay(hand.model, hand.index.actuator, hand.n_sub)
    bare.seconds(records[1])
    np.testing.assert_array_equal(bare.final_qpos(), hand.data.qpos)
    hand.run(0.01)  # outside the block nothing is kept
    assert len(records) == 2


def _felt_stiffness(K_x: float) -> dict:
    """Felt stiffness against the wall facing the pad, x_d 6 mm beyond it, with frictionless motors and
    perfect sensors (the spring path alone), with and without compensation, and the series-spring model."""
    p = HandParams()
    p = dataclasses.replace(p, drive=dataclasses.replace(p.drive, coulomb=(0.0, 0.0, 0.0)))
    return {k: v[0] for k, v in felt_stiffness([K_x], params=p, perfect_sensors=True).items()}


@pytest.mark.parametrize("K_x", [300.0, 1000.0])
def test_stiffness_compensation_removes_the_joint_springs_in_series(K_x):
    """Without compensation the fingertip feels K_x in series with the joint springs (the series model
    predicts what it feels); with it, K_x.  The springs take K_x·J C Jᵀ ≈ 7 % (300 N/m) and 24 % (1000 N/m)
    of the compliance, so a 10 % error in J C Jᵀ moves the compensated ratio by 0.7 % and 2.4 %: the
    1000 N/m case is the one that can tell.  What is left (about 1–2 %) is the compliance of the distal
    coupling and of the contact, which the controller does not model."""
    felt = _felt_stiffness(K_x)
    plain, series, compensated = felt["plain"], felt["series"], felt["compensated"]
    assert series < 0.95  # the springs in series are there to compensate
    assert abs(plain / series - 1.0) < 0.03
    assert abs(compensated - 1.0) < 0.025


def test_felt_stiffness_equals_the_command_with_motor_friction():
    """The shipped plant (Coulomb friction on the motors, noisy sensors): at 300 and 1000 N/m the compensated
    fingertip feels the command within 5 %; the friction that holds at rest (about ±0.15 N at the
    fingertip) is the rest of the error at 1.8 N (300 N/m · 6 mm)."""
    felt = felt_stiffness([300.0, 1000.0])
    assert all(0.95 <= k <= 1.05 for k in felt["compensated"]), felt["compensated"]
    assert all(k < 0.93 for k in felt["plain"]), felt["plain"]


def test_stiffness_compensation_is_clamped_where_the_springs_cannot_follow():
    from dlrhit_gym.sim.stability import StabilityWarning

    hand = Hand(scene="free", fingers=("index",), seed=0, stiffness_compensation=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        hand.set_target(hand.target, stiffness=[[20000.0] * 3])
    assert any(w.category is StabilityWarning and "stiffness_compensation" in str(w.message) for w in caught)
    assert np.allclose(hand.stiffness[0], 20000.0 * np.eye(3))  # the command as given
    assert np.linalg.eigvalsh(hand.motor_side_stiffness[0]).max() <= 5.0 * 20000.0 * 1.0001
    plain = Hand(scene="free", fingers=("index",), seed=0)
    plain.set_target(plain.target, stiffness=[[500.0] * 3])
    np.testing.assert_array_equal(plain.motor_side_stiffness, plain.stiffness)


def test_larger_stiffness_presses_harder():
    f_soft = _press(300.0, 0.003)[0]
    f_stiff = _press(900.0, 0.003)[0]
    assert f_stiff > 1.8 * f_soft


def test_reset_reading_of_the_torque_sensors_is_the_plant_spring_torque():
    """With a plant whose springs differ from the controller's model (as ``randomize=True`` draws them),
    the first torque-sensor reading is K_plant (θ − L q), MuJoCo's own spring torque −K · tendon length."""
    hand = Hand(scene="free", fingers=("index",), seed=0, perfect_sensors=True)
    m, d, ix = hand.model, hand.data, hand.index
    m.tendon_stiffness[ix.tendon] *= np.array([[1.2, 0.8, 1.1]])
    hand.reset()
    spring = -m.tendon_stiffness[ix.tendon] * d.ten_length[ix.tendon]
    np.testing.assert_allclose(hand.joint_torques(), spring, rtol=1e-9, atol=1e-12)
    hand.run(0.0002)  # one tick: the sensors read the same springs
    np.testing.assert_allclose(
        hand.joint_torques(), -m.tendon_stiffness[ix.tendon] * d.ten_length[ix.tendon], rtol=0.02
    )


def test_the_kernel_loads_the_mujoco_library_of_the_running_bindings():
    from dlrhit_gym.sim._kernel import mujoco_library

    files = ["README.dylib", "__init__.py", "libmujoco.so.4.0.1", "libmujoco.so.4.1.0", "_structs.so"]
    assert mujoco_library(files, "4.1.0") == "libmujoco.so.4.1.0"  # not the stale 4.0.1, not README.dylib
    assert mujoco_library(["libmujoco.4.1.0.dylib", "x.dylib"], "4.1.0") == "libmujoco.4.1.0.dylib"
    assert mujoco_library(["libmujoco.so.4.0.1"], "4.1.0") == "libmujoco.so.4.0.1"
    assert mujoco_library(["_structs.so"], "4.1.0") is None


def test_commands_of_any_memory_layout_run_the_one_compiled_kernel():
    """Hand calls its compiled kernel without numba's type dispatch, so every command it passes must keep its
    type: Fortran-ordered or broadcast inputs become C-contiguous float arrays and give the same run."""
    from dlrhit_gym.sim import _kernel

    tips, compiled = {}, []
    for order in ("C", "F"):
        hand = Hand(scene="free", fingers=("index", "thumb"), seed=0)
        x_d = np.asarray(hand.target + 0.003, order=order)
        hand.set_target(x_d, stiffness=np.asarray(np.full((2, 3), 400.0), order=order), damping_ratio=0.8)
        hand.run(0.05)
        tips[order] = hand.tip_position()
        compiled.append(len(_kernel.run_ticks.overloads))
    np.testing.assert_array_equal(tips["C"], tips["F"])
    assert compiled[0] == compiled[1]  # no second specialisation


def test_compiled_functions_take_few_named_arguments():
    """State travels as a few named tuples (Plant, Constants, Command, State, Log): no compiled function
    has more than 12 parameters, where two neighbours of one type could be swapped unnoticed."""
    import importlib
    import inspect
    import pkgutil

    from numba.core.registry import CPUDispatcher

    import dlrhit_gym

    found = {}
    for mod in pkgutil.walk_packages(dlrhit_gym.__path__, "dlrhit_gym."):
        if mod.name.split(".")[1] in ("agents", "assets"):
            continue
        try:
            module = importlib.import_module(mod.name)
        except ModuleNotFoundError as e:  # a module of an optional extra (rl) that is not installed
            assert e.name.split(".")[0] in ("stable_baselines3", "torch", "jax", "sbx"), e
            continue
        for name, obj in vars(module).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod.name:
                found[f"{mod.name}.{name}"] = len(inspect.signature(obj.py_func).parameters)
    assert "dlrhit_gym.sim._kernel.run_ticks" in found and "dlrhit_gym.sim.force_estimate.force_estimates" in found
    assert {k: v for k, v in found.items() if v > 12} == {}


def test_a_ramped_target_moves_linearly_and_a_new_command_starts_where_the_ramp_is():
    """set_target(ramp=T): the loop's x_d follows the line from the old to the new target, lagging it by the
    first-order filter's time constant (a ramp at speed v through a filter τ trails by v τ), and ends there;
    a command in mid-ramp starts its own ramp from the point reached."""
    hand = Hand(fingers=("index",), seed=0, perfect_sensors=True)
    x0 = hand.target[0]
    step = np.array([0.004, -0.002, 0.003])
    T, tau = 0.04, hand.params.controller.target_time_constant
    hand.set_target((x0 + step)[None], ramp=T)
    trace = hand.run(T, record=True)
    t = trace.time - trace.time[0] + hand.dt  # the ramp's tick k ends at (k + 1) dt
    s = np.clip(t / T, 0.0, 1.0)
    steady = t > 4 * tau  # past the filter's start-up transient the lag is v τ
    expected = x0 + np.outer(s - tau / T, step)
    np.testing.assert_allclose(trace.target[steady, 0], expected[steady], atol=0.02 * np.linalg.norm(step))
    np.testing.assert_allclose(hand.target[0], x0 + step)  # the commanded x_d: the ramp's end
    hand.set_target(x0[None], ramp=T)
    hand.run(T / 2)
    hand.set_target((x0 - step)[None], ramp=T)  # from x0 + step/2, where the second ramp is now
    trace = hand.run(T, record=True)
    t = trace.time - trace.time[0] + hand.dt
    mid = x0 + 0.5 * step
    expected = mid + np.outer(np.clip(t / T, 0, 1) - tau / T, x0 - step - mid)
    steady = t > 4 * tau
    np.testing.assert_allclose(trace.target[steady, 0], expected[steady], atol=0.03 * np.linalg.norm(step))
    with pytest.raises(ValueError, match="ramp"):
        hand.set_target(x0[None], ramp=-1.0)


def test_a_run_pauses_mujocos_profiler_clock_and_puts_it_back():
    """MuJoCo's profiler clock (``mjcb_time``, read by every mj_step to fill ``MjData.timer``) does not run while
    the Hand runs, and is back after each run: after a plain run, a diverging one and runs on two threads at
    once; a clock set during a run stays, where MuJoCo put its default back the user's returns.  The referee is
    MuJoCo's own bookkeeping: a user's clock that counts its calls, and ``MjData.timer``."""
    import threading

    import mujoco

    from dlrhit_gym.sim._kernel import PROFILER_CLOCK

    calls = []
    previous = mujoco.get_mjcb_time()
    default = PROFILER_CLOCK._pointer.value  # the bindings' own clock
    mujoco.set_mjcb_time(lambda: float(len(calls.append(0) or calls)))
    try:
        hands = [Hand(fingers=("index",), seed=s) for s in (0, 1)]
        step = hands[0].data.timer[int(mujoco.mjtTimer.mjTIMER_STEP)]
        number, duration = int(step.number), float(step.duration)
        calls.clear()  # making and resetting the hands ran MuJoCo from Python, clock and all
        hands[0].run(0.01)
        assert not calls and step.number == number + 50 and step.duration == duration  # 50 steps, no clock
        assert PROFILER_CLOCK.installed
        mujoco.mj_step(hands[0].model, hands[0].data)  # outside a run the user's clock runs again
        assert calls and step.duration > duration
        runs = [threading.Thread(target=h.run, args=(0.2,)) for h in hands]
        for t in runs:
            t.start()
        for t in runs:
            t.join()
        assert PROFILER_CLOCK.installed and mujoco.get_mjcb_time() is not None
        hands[0].data.qvel[:] = 1e9  # diverges at the first tick
        with pytest.raises(SimulationUnstable):
            hands[0].run(0.01)
        count = len(calls)
        mujoco.mj_step(hands[1].model, hands[1].data)
        assert len(calls) > count
        user = PROFILER_CLOCK._pointer.value  # the bindings' trampoline to the counting clock
        PROFILER_CLOCK.pause()
        PROFILER_CLOCK._pointer.value = default  # MuJoCo puts its default back meanwhile: the user's returns
        PROFILER_CLOCK.resume()
        assert PROFILER_CLOCK._pointer.value == user
        other = []
        PROFILER_CLOCK.pause()
        mujoco.set_mjcb_time(lambda: float(len(other.append(0) or other)))  # set meanwhile: it stays
        PROFILER_CLOCK.resume()
        count = len(calls)
        mujoco.mj_step(hands[1].model, hands[1].data)
        assert other and len(calls) == count
    finally:
        mujoco.set_mjcb_time(previous)

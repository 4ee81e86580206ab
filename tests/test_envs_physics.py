"""The environments mean what they say: the action sets the impedance the fingertip shows, the tasks'
reset distributions are what their docstrings promise, and the scripted baselines solve the tasks."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import dlrhit_gym.envs  # noqa: F401
from dlrhit_gym.envs import RANDOMIZATION
from dlrhit_gym.envs.scripted import POLICIES, evaluate
from dlrhit_gym.sim.kinematics import joint_compliance
from dlrhit_gym.sim.params import COUPLING, DISTAL_MAP
from dlrhit_gym.sim.workspace import solve_ik

STATIC_ERROR = 2e-4  # m: the paper's static positioning error bound (< 0.2 mm), which the Hand reproduces


def make(env_id, **kw):
    kw.setdefault("disable_env_checker", True)
    return gym.make(env_id, **kw)


def hold(env, action, steps):
    for _ in range(steps):
        out = env.step(action)
    return out


def cartesian_compliance(hand, K_x):
    """Compliance the fingertip shows (index finger): the commanded K_x in series with the joint springs —
    the impedance law acts on motor positions, so the transmission's deflection under load adds on."""
    q = hand.joint_positions()[0, :3]
    J = hand.chains.tip_jacobian(0, DISTAL_MAP @ q) @ DISTAL_MAP
    return np.linalg.inv(K_x) + J @ joint_compliance(hand.params.drive.stiffness) @ J.T


# ---------------------------------------------------------------- the impedance the action commands
@pytest.mark.parametrize(("mode", "k"), [("fixed", (300.0, 600.0, 900.0)), ("variable_kp", (1200.0, 150.0, 400.0))])
def test_commanded_stiffness_is_the_stiffness_the_fingertip_shows(mode, k):
    env = make("DLRHit/FingerReach-v0", impedance_mode=mode, stiffness=(300.0, 600.0, 900.0))
    u = env.unwrapped
    env.reset(seed=1)
    a = np.zeros(3) if mode == "fixed" else np.concatenate([np.zeros(3), u.stiffness_to_action(k)])
    _, _, _, _, info = hold(env, a.astype(np.float32), 10)
    np.testing.assert_allclose(info["stiffness"][0], k, rtol=1e-6)  # float32 actions
    np.testing.assert_allclose(np.diagonal(u.hand.stiffness[0]), info["stiffness"][0], rtol=1e-12)
    hand = u.hand
    for axis in range(3):
        x0 = hand.tip_position()[0]
        force = np.zeros(3)
        force[axis] = min(0.5, 0.0015 * k[axis])  # about 1.5 mm: the compliance is a linearisation
        hand.apply_tip_force(force[None], 0.6)  # hold x_d, push the fingertip, let it settle
        dx = hand.tip_position()[0] - x0
        expected = cartesian_compliance(hand, np.diag(k)) @ force
        np.testing.assert_allclose(dx, expected, atol=STATIC_ERROR)
        hand.run(0.4)  # release


def test_stiffness_and_damping_actions_map_onto_their_ranges():
    env = make("DLRHit/FingerReach-v0", impedance_mode="variable", stiffness_range=(50, 2000), damping_range=(0.3, 1.5))
    u = env.unwrapped
    env.reset(seed=0)
    a = np.array([0, 0, 0, -1, 0, 1, -1, 0, 1], np.float32)
    _, _, _, _, info = env.step(a)
    np.testing.assert_allclose(info["stiffness"][0], [50.0, np.sqrt(50.0 * 2000.0), 2000.0])
    np.testing.assert_allclose(info["damping_ratio"][0], [0.3, 0.9, 1.5])
    np.testing.assert_allclose(u.hand.damping_ratio[0], [0.3, 0.9, 1.5])
    k = np.array([77.0, 444.0, 1999.0])
    np.testing.assert_allclose(u.stiffness_from_action(u.stiffness_to_action(k)), k)
    np.testing.assert_allclose(u.damping_from_action(u.damping_to_action([0.4, 1.0])), [0.4, 1.0])


def test_delta_targets_step_from_the_commanded_target_and_stay_in_the_box():
    env = make("DLRHit/FingerReach-v0", max_target_step=0.004)
    u = env.unwrapped
    env.reset(seed=0)
    x0 = u.hand.target[0]
    _, _, _, _, info = env.step(np.array([1.0, -0.5, 0.25], np.float32))
    np.testing.assert_allclose(info["x_d"][0] - x0, [0.004, -0.002, 0.001], atol=1e-12)
    for _ in range(60):  # keep pushing: x_d stops at the box
        _, _, _, _, info = env.step(np.array([1.0, 1.0, 1.0], np.float32))
    np.testing.assert_allclose(info["x_d"][0], u.box_hi[0])


def test_absolute_targets_span_the_reachable_box():
    env = make("DLRHit/FingerReach-v0", target_mode="absolute")
    u = env.unwrapped
    env.reset(seed=0)
    for a, corner in ((-1.0, u.box_lo), (1.0, u.box_hi)):
        _, _, _, _, info = env.step(np.full(3, a, np.float32))
        np.testing.assert_allclose(info["x_d"], corner)
    # the box is the fingertip workspace: every corner is the extreme of some posture within the limits
    q = np.stack(np.meshgrid(*[np.linspace(u.q_lo[k], u.q_hi[k], 5) for k in range(3)]), -1).reshape(-1, 3)
    tips = np.array([u.hand.chains.tip_position(0, DISTAL_MAP @ p) for p in q])
    assert np.all(tips >= u.box_lo[0] - 1e-9) and np.all(tips <= u.box_hi[0] + 1e-9)


def test_joint_position_control_reaches_the_commanded_joints():
    env = make("DLRHit/FingerReach-v0", control="joint_position", target_mode="absolute")
    u = env.unwrapped
    env.reset(seed=0)
    a = np.array([0.3, -0.2, 0.4], np.float32)
    q_d = u.q_lo + (a + 1) / 2 * (u.q_hi - u.q_lo)
    obs, *_ = hold(env, a, 25)
    np.testing.assert_allclose(obs[u.observation_layout["index/command"]], COUPLING @ q_d)
    # PD on the motors with gravity compensation: the motors settle on θ_d up to the residual motor friction
    # (α B_θ/B after compensation, ≤ 0.008 N·m) over kp, and the links sag by K⁻¹ g through the springs
    theta = u.hand.motor_positions()[0]
    assert np.max(np.abs(theta - COUPLING @ q_d)) < 0.04 * 0.2 / u.joint_kp
    q = u.hand.joint_positions()[0, :3]
    assert np.max(np.abs(q - q_d)) < 5e-3


def test_motor_torque_control_drives_the_motors():
    env = make("DLRHit/FingerReach-v0", control="motor_torque")
    u = env.unwrapped
    lim = np.asarray(u.hand.params.drive.torque_limit)
    for motor in range(3):
        for sign in (1.0, -1.0):
            env.reset(seed=0)
            theta0 = u.hand.motor_positions()[0]
            a = np.zeros(3, np.float32)
            a[motor] = 0.5 * sign
            obs, *_ = env.step(a)
            np.testing.assert_allclose(obs[u.observation_layout["index/command"]], a * lim)
            np.testing.assert_allclose(u.data.ctrl[u.hand.index.actuator[0]], a * lim)
            moved = u.hand.motor_positions()[0] - theta0
            assert np.sign(moved[motor]) == sign  # the torque turns its motor its way
            assert abs(moved[motor]) > np.max(np.abs(np.delete(moved, motor)))


# ---------------------------------------------------------------- sensing
def _reference_force_estimate(hand):
    """The quasi-static estimate written out in numpy: F = J_θ(q̄)⁻ᵀ (ḡ(θ) − τ_s), q̄ iterated to convergence."""
    from dlrhit_gym.sim.kinematics import L_INV
    from dlrhit_gym.sim.params import DISTAL_MAP

    out = []
    for f in range(hand.n):
        qbar = hand.chains.equilibrium(f, hand.encoder_positions()[f], hand.params.drive.stiffness)
        q4 = DISTAL_MAP @ qbar
        J_theta = hand.chains.tip_jacobian(f, q4) @ DISTAL_MAP @ L_INV
        g_bar = L_INV.T @ (DISTAL_MAP.T @ hand.chains.holding_torque(f, q4))
        out.append(np.linalg.solve(J_theta.T, g_bar - hand.joint_torques()[f]))
    return np.array(out)


def test_batched_force_estimate_matches_the_hands_estimate_and_contact_forces_match():
    env = make("DLRHit/HandGrasp-v0")
    u = env.unwrapped
    env.reset(seed=2)
    policy = POLICIES["DLRHit/HandGrasp-v0"](env)
    obs, _ = env.reset(seed=2)
    for _ in range(40):
        obs, *_ = env.step(policy(obs))
    assert u.data.ncon >= 2
    # referee: MuJoCo's mj_contactForce, contact by contact (force of geom1 on geom2 in the contact frame)
    ref = np.zeros((u.n, 3))
    f6 = np.zeros(6)
    for k in range(u.data.ncon):
        c = u.data.contact[k]
        mujoco.mj_contactForce(u.model, u.data, k, f6)
        fw = c.frame.reshape(3, 3).T @ f6[:3]
        for f, g in enumerate(u.hand.index.tip_geom):
            ref[f] += fw if g == c.geom2 else -fw if g == c.geom1 else 0.0
    assert np.abs(ref).max() > 0.1  # fingertips are touching the object
    np.testing.assert_allclose(u.true_tip_forces(), ref, atol=1e-9)
    est = u.force_estimates()
    # the compiled estimate solves by damped least squares (λ = 1e-6 tr JJᵀ): relative change ≲ 1e-6 cond(J)²
    np.testing.assert_allclose(est, _reference_force_estimate(u.hand), rtol=1e-3, atol=1e-4)
    for f in u.fingers:
        np.testing.assert_allclose(obs[u.observation_layout[f"{f}/tip_force"]], est[u.fingers.index(f)])


def test_surface_force_estimate_tracks_the_true_normal_force_while_wiping():
    env = make("DLRHit/FingerSlide-v0", impedance_mode="variable")
    policy = POLICIES["DLRHit/FingerSlide-v0"](env)
    obs, _ = env.reset(seed=4)
    L = env.unwrapped.observation_layout
    errors = []
    for _ in range(70):
        obs, _, _, _, info = env.step(policy(obs))
        if info["normal_force"] > 1.0:
            errors.append(obs[L["normal_force_estimate"]][0] - info["tip_force"][0, 2])
    assert len(errors) > 30
    # quasi-static estimate from the torque sensors (σ = 2 mN·m): a few percent of the 2 N
    assert np.sqrt(np.mean(np.square(errors))) < 0.1


# ---------------------------------------------------------------- task distributions
def test_reach_goals_are_reachable_postures():
    env = make("DLRHit/FingerReach-v0")
    u = env.unwrapped
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        goal = obs[u.observation_layout["goal"]]
        q, err = solve_ik(u.hand, 0, goal, np.array(u.hand.params.posture.reset["index"]))
        assert err < 1e-6 and np.all(q >= u.q_lo) and np.all(q <= u.q_hi)
        assert info["distance"] >= 0.01


def test_reach_return_ranks_a_precise_reach_above_a_fast_one_that_stops_short():
    """The return agrees with the success test: a reach that ramps x_d to the goal over 0.4 s and then
    corrects the static error (the scripted policy) passes; a reach that throws x_d past the goal for three
    steps and then holds it 2.2 mm beyond, misses.  The distance term alone ranks the fast one higher on these
    seeds (it pays the approach more than the last millimetre), the success term makes the ranking right."""
    env = make("DLRHit/FingerReach-v0", target_mode="absolute")
    scripted = POLICIES["DLRHit/FingerReach-v0"](env)

    def run(seed, precise):
        obs, _ = env.reset(seed=seed)
        scripted.reset()
        start = obs[env.unwrapped.observation_layout["index/tip_position"]].copy()
        goal = obs[env.unwrapped.observation_layout["goal"]].copy()
        total = dense = 0.0
        for k in range(1, 51):
            if precise:
                action = scripted(obs) if k >= 10 else scripted.action(obs, (start + k / 10 * (goal - start))[None])
            else:
                beyond = 0.0022 * (goal - start) / np.linalg.norm(goal - start)
                action = scripted.action(obs, (2 * goal - start if k <= 3 else goal + beyond)[None])
            obs, reward, _, _, info = env.step(action)
            total += reward
            dense += info["reward_distance"]
        return info["is_success"], total, dense

    dense_misranks = []
    for seed in (0, 2, 3):
        (passed, precise, precise_dense), (fast_passed, fast, fast_dense) = run(seed, True), run(seed, False)
        assert passed and not fast_passed
        assert precise > fast
        dense_misranks.append(fast_dense > precise_dense)
    assert sum(dense_misranks) >= 1


def test_hand_reach_goals_are_collision_free_and_reward_is_vectorised():
    env = make("DLRHit/HandReach-v0")
    u = env.unwrapped
    obs, info = env.reset(seed=0)
    assert obs["desired_goal"].shape == (15,)
    achieved, desired = obs["achieved_goal"], obs["desired_goal"]
    np.testing.assert_allclose(achieved, u.hand.controller_tip_position().ravel())
    batch = u.compute_reward(np.stack([achieved, desired]), np.stack([desired, desired]), [info, info])
    assert batch.shape == (2,) and batch.dtype == np.float32
    assert batch[0] == -1.0 and batch[1] == 0.0
    dense = make("DLRHit/HandReachDense-v0").unwrapped
    d = dense.compute_reward(np.stack([achieved, desired]), np.stack([desired, desired]), None)
    np.testing.assert_allclose(d, [-np.linalg.norm(achieved - desired), 0.0])
    obs, reward, *_ = env.step(env.action_space.sample())
    assert reward == u.compute_reward(obs["achieved_goal"], obs["desired_goal"], {})


def test_her_trains_on_hand_reach():
    pytest.importorskip("stable_baselines3", reason="needs the rl extra")
    from stable_baselines3 import SAC, HerReplayBuffer

    env = make("DLRHit/HandReach-v0", max_episode_steps=5)
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 2, "goal_selection_strategy": "future"},
        learning_starts=20,
        batch_size=16,
        policy_kwargs={"net_arch": [32]},
        seed=0,
        device="cpu",
    )
    model.learn(40)
    assert model.replay_buffer.size() > 0


def test_press_wall_varies_as_documented():
    env = make("DLRHit/FingerPress-v0")
    u = env.unwrapped
    tilts, forces, gaps = [], [], []
    for seed in range(12):
        obs, info = env.reset(seed=seed)
        h = u.hand
        pad = h.data.xmat[h.index.distal_body[0]].reshape(3, 3)[:, 1]
        tilts.append(np.degrees(np.arccos(np.clip(-pad @ u.surface_normal, -1, 1))))
        forces.append(obs[u.observation_layout["target_force"]][0])
        gaps.append((u.surface_point - h.tip_position()[0]) @ pad)
        np.testing.assert_allclose(h.surface.normal, obs[u.observation_layout["surface_normal"]])
        assert u.data.ncon == 0  # the wall does not touch the finger at reset
    assert max(tilts) <= 15.0 + 1e-9 and max(tilts) > 5.0
    assert 1.0 <= min(forces) and max(forces) <= 5.0
    assert np.all(np.abs(np.array(gaps) - 0.011) <= 0.004 + 1e-12)


def test_slide_reward_pays_for_the_goal_only_once_the_stroke_is_wiped():
    """Flying over the table to the goal and pressing there must not pay: the distance term is
    max(d_goal, 0.8 L − wiped) and the wiped distance grows only in the force band; the scripted wipe, which
    presses while it slides, ends with a small penalty."""
    env = make("DLRHit/FingerSlide-v0", impedance_mode="variable", target_mode="absolute")
    u = env.unwrapped
    env.reset(seed=2)
    for _ in range(40):  # 1.6 s: x_d 25 mm above the table over the goal
        *_, info = env.step(u.target_to_action((u.goal + [0.0, 0.0, 0.025])[None]).ravel().tolist() + [0.0] * 6)
    assert info["goal_distance"] < 0.005 and info["wiped_distance"] == 0.0 and info["normal_force"] == 0.0
    z = u.goal[2] + 0.025
    for _ in range(40):  # lower x_d at the goal until the fingertip presses F* = 2 N: on target, never wiped
        z -= 0.002 * (u.target_force - info["normal_force"])
        x_d = np.array([[u.goal[0], u.goal[1], z]])
        *_, reward, _, _, info = env.step(u.target_to_action(x_d).ravel().tolist() + [0.0] * 6)
    assert abs(info["normal_force"] - u.target_force) < u.force_tolerance and info["goal_distance"] < 0.005
    assert info["wiped_fraction"] < 0.3
    # a reward of the goal distance and the force error alone would be ≈ 0 here
    assert reward <= -100.0 * (0.8 - info["wiped_fraction"]) * info["stroke_length"] + 1e-9

    env = make("DLRHit/FingerSlide-v0", impedance_mode="variable")
    policy = POLICIES["DLRHit/FingerSlide-v0"](env)
    obs, _ = env.reset(seed=2)
    for _ in range(100):
        obs, reward, _, _, info = env.step(policy(obs))
    assert info["is_success"]
    # goal within 5 mm, force within 0.3 N: the penalty of a finished wipe
    assert reward >= -100.0 * env.unwrapped.goal_tolerance - 2.0 * env.unwrapped.force_tolerance


def test_slide_return_ranks_a_passing_stroke_above_a_faster_failing_one():
    """The return agrees with the success test: the scripted wipe (which passes it) scores more than the same
    wipe at 2.2 × the speed, which reaches the goal but leaves the force band and misses the test.  The
    dense terms alone (progress and force) rank the faster stroke higher on some of these episodes — a learner
    maximising them learns to miss — so the success term is what makes the ranking right there.  (How many of
    the three the dense terms misrank depends on the build: 2 on MuJoCo 4.2 with numba 0.68, 1 on MuJoCo 4.0.1
    with numba 0.60; each build ranks every one right by the return.)"""
    env = make("DLRHit/FingerSlide-v0", impedance_mode="variable_kp")
    slow, fast = POLICIES["DLRHit/FingerSlide-v0"](env), POLICIES["DLRHit/FingerSlide-v0"](env)
    fast.speed = fast.slow_speed = 2.2 * slow.slow_speed
    dense_misranks = []
    for seed in (300, 303, 305):
        score = []
        for policy in (slow, fast):
            obs, _ = env.reset(seed=seed)
            policy.reset()
            total = dense = 0.0
            for _ in range(100):
                obs, reward, _, _, info = env.step(policy(obs))
                total += reward
                dense += info["reward_progress"] + info["reward_force"]
            score.append((info["is_success"], total, dense))
        (passed, slow_return, slow_dense), (fast_passed, fast_return, fast_dense) = score
        assert passed and not fast_passed
        assert slow_return > fast_return
        dense_misranks.append(fast_dense > slow_dense)
    assert sum(dense_misranks) >= 1


def test_slide_observes_the_stroke_progress_its_score_depends_on():
    """FingerSlide is Markov: its score depends on the stroke so far, and the observation carries that
    tally, made from the sensors (the sensed normal force and x(q̄(θ)) at the score's own 250 Hz ticks).  It
    follows the true tally of ``info`` up to sensor error: samples near the edge of the ±0.3 N band may be
    counted differently, which moves the wiped distance by a few steps' travel (bound: 10 % of the stroke)
    and the final in-band fraction by a few per cent (bound 0.05)."""
    env = make("DLRHit/FingerSlide-v0", impedance_mode="variable")
    u, layout = env.unwrapped, env.unwrapped.observation_layout
    for name in ("index/tip_position", "goal", "normal_force_estimate", "stroke_start"):
        assert name in layout
    policy = POLICIES["DLRHit/FingerSlide-v0"](env)
    for seed in (3, 4):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        np.testing.assert_allclose(obs[layout["stroke_start"]], u.start)
        assert obs[layout["wiped_distance_estimate"]][0] == 0.0 == obs[layout["band_fraction_estimate"]][0]
        for _ in range(100):
            obs, _, _, _, info = env.step(policy(obs))
            wiped = obs[layout["wiped_distance_estimate"]][0]
            assert abs(wiped - info["wiped_distance"]) <= 0.1 * info["stroke_length"]
        assert info["wiped_fraction"] > 0.8  # the stroke was wiped: the comparison covered a whole tally
        assert abs(obs[layout["band_fraction_estimate"]][0] - info["band_fraction"]) <= 0.05


def _tally_episode(env_id: str, hold_key: str, hold_name: str, seed: int, **kw) -> tuple[np.ndarray, dict, dict]:
    """One scripted episode: per step, the observed hold tally minus ``min(info[hold_key], hold_seconds)``;
    the last observation's components and the last info."""
    env = make(env_id, **kw)
    u, layout = env.unwrapped, env.unwrapped.observation_layout
    policy = POLICIES[env_id](env)
    obs, _ = env.reset(seed=seed, options={"target_force": 3.0} if "Press" in env_id else None)
    policy.reset()
    assert obs[layout[hold_name]][0] == 0.0 == obs[layout["peak_force_estimate"]][0]
    errors, truncated = [], False
    while not truncated:
        obs, _, _, truncated, info = env.step(policy(obs))
        errors.append(obs[layout[hold_name]][0] - min(info[hold_key], u.hold_seconds))
    return np.abs(errors), {k: obs[sl] for k, sl in layout.items()}, info


@pytest.mark.parametrize(
    "env_id, hold_key, hold_name, peak_tolerance",
    [
        ("DLRHit/FingerPress-v0", "in_band_time", "hold_estimate", 0.05),
        ("DLRHit/HandGrasp-v0", "held_time", "held_estimate", 0.15),
    ],
)
def test_contact_tasks_observe_the_tallies_their_success_depends_on(env_id, hold_key, hold_name, peak_tolerance):
    """FingerPress and HandGrasp are Markov: success needs the force held in the band (FingerPress) or the
    object held (HandGrasp) for ``hold_seconds`` and no force above ``force_limit`` since reset; the
    observation carries both tallies, made from the torque sensors' force estimate, each capped where
    success stops caring.  The hold follows ``info`` up to sensor error (a sample near the band's edge counted
    differently restarts one streak only: within 5 samples at 95 % of the steps, and at the end).  The peak
    follows the TRUE peak within the estimate's error: 5 % for one finger along the known wall normal, 15 %
    for the hand, whose estimate puts each contact at the pad point and averages a step's ticks (measured
    1–2 % and 2–10 %); with the limit below the grip it stays at the limit."""
    u = make(env_id).unwrapped
    assert set(u.tally_components) == {hold_name, "peak_force_estimate"}
    assert all(f"``{name}``" in type(u).__doc__ for name in u.tally_components)
    for seed in (3, 4):
        errors, obs, info = _tally_episode(env_id, hold_key, hold_name, seed)
        assert info["is_success"], "the scripted policy fails: the comparison would not cover a full tally"
        assert obs[hold_name][0] == u.hold_seconds  # saturated: the hold that success needs is observed
        assert np.mean(errors <= 5 * u._sample_dt) >= 0.95 and errors[-1] <= 5 * u._sample_dt
        assert abs(obs["peak_force_estimate"][0] - info["peak_force"]) <= peak_tolerance * info["peak_force"]
        limit = info["peak_force"] / (1.0 + 2.0 * peak_tolerance)
        _, low_obs, low_info = _tally_episode(env_id, hold_key, hold_name, seed, force_limit=limit)
        assert not low_info["is_success"] and low_info["peak_force"] == info["peak_force"]  # the score, not the run
        assert low_obs["peak_force_estimate"][0] == limit


def test_press_band_streak_counts_the_samples_in_the_band_since_the_last_one_outside():
    """``band_streak`` over a step's samples equals the sample-by-sample count (NaN counts as outside)."""
    from dlrhit_gym.envs.finger_press import band_streak

    rng = np.random.default_rng(0)
    for _ in range(200):
        force = rng.uniform(2.5, 3.5, size=int(rng.integers(1, 12)))
        if rng.random() < 0.2:
            force[rng.integers(force.size)] = np.nan
        streak = start = int(rng.integers(0, 50))
        for f in force:
            streak = streak + 1 if abs(f - 3.0) < 0.25 else 0
        assert band_streak(start, force, 3.0, 0.25) == streak


def test_slide_stroke_fits_the_workspace():
    env = make("DLRHit/FingerSlide-v0")
    u = env.unwrapped
    for seed in range(6):
        obs, info = env.reset(seed=seed)
        goal = obs[u.observation_layout["goal"]]
        assert 0.03 <= info["stroke_length"] <= 0.05
        assert goal[2] == pytest.approx(u.hand.surface.point[2])
        # the fingertip hovers 8 mm above the table, over the start point
        q = u.hand.joint_positions()[0, :3]
        assert u.lowest_tip_point(q) - goal[2] == pytest.approx(0.008, abs=3e-4)
        assert np.linalg.norm(u.hand.tip_position()[0, :2] - u.start[:2]) < 1e-3
        assert u.data.ncon == 0


def test_grasp_support_drops_and_push_hits_on_schedule():
    env = make("DLRHit/HandGrasp-v0", privileged=True)
    u = env.unwrapped
    obs, info = env.reset(seed=5)
    L = u.observation_layout
    half = obs[L["object_size"]]
    assert 0.012 <= half[1] <= 0.022 and 0.03 <= u.object_mass <= 0.1
    top = u.hand.surface.point[2]
    np.testing.assert_allclose(top, u.object_start[2] - half[2])
    parked = [b for b in u._bodies if b != u.object_body]
    assert all(u.model.geom_contype[u.model.body_geomadr[b]] == 0 for b in parked)
    a = np.zeros(env.action_space.shape, np.float32)
    pushes = []
    for k in range(1, 91):
        obs, _, _, _, info = env.step(a)
        assert info["support_dropped"] == (k > u._drop_step)
        pushes.append(np.linalg.norm(u.data.xfrc_applied[u.object_body, :3]))
    assert obs[L["support_height"]][0] == pytest.approx(top - 0.1)
    assert sum(p > 0 for p in pushes) == u._push_steps
    assert info["pushed"] and not info["is_success"]  # an open hand drops the object
    assert info["object_drop"] > 0.05


@pytest.mark.parametrize(("level", "seed"), [(0, 1), (0, 2), (2, 3)])
def test_a_grasp_object_falls_freely_with_its_drawn_mass(level, seed):
    """With the table moved away and the hand open, the object falls as z0 − g t²/2 and MuJoCo's mass matrix
    holds its drawn mass: its weight and its inertia are the same mass (a stale inertia makes a heavier
    object fall faster than g)."""
    u = make("DLRHit/HandGrasp-v0", level=level).unwrapped
    u.reset(seed=seed)
    m, d = u.model, u.data
    mass_matrix = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, mass_matrix)  # MuJoCo 4.2
    except TypeError:
        mujoco.mj_fullM(m, mass_matrix, d.qM)  # earlier: from the sparse qM
    translation = [u._dadr + k for k in range(3)]
    np.testing.assert_allclose(np.diag(mass_matrix)[translation], u.object_mass, rtol=1e-9)
    u.hand.set_surface(u.hand.surface.point - [0.0, 0.0, 0.1], [0.0, 0.0, 1.0])
    z0, t = d.qpos[u._qadr + 2], 0.1
    u.hand.run(t)
    gravity = -m.opt.gravity[2]
    assert d.qpos[u._qadr + 2] == pytest.approx(z0 - gravity * t * t / 2, abs=0.01 * gravity * t * t / 2)


@pytest.mark.parametrize("seed", [1, 2])
def test_the_scripted_grasps_top_press_presses_a_box_with_its_force(seed):
    """With ``top_press`` the middle finger presses down on the box's flat top: integral action drives its
    sensed force to the setting, and MuJoCo's contact force (the referee, not the torque sensors' estimate)
    agrees within the estimate's 10 %; the pinch holds the box's weight and the press through drop and push."""
    env = make("DLRHit/HandGrasp-v0")
    u = env.unwrapped
    policy = POLICIES["DLRHit/HandGrasp-v0"](env).configure({"top_press": 1.0})
    obs, _ = env.reset(seed=seed, options={"object": "box"})
    policy.reset()
    middle, forces = u.fingers.index("middle"), []
    for _ in range(90):
        obs, _, _, _, info = env.step(policy(obs))
        forces.append(u.hand.tip_force()[middle].copy())
    f = np.mean(forces[-10:], axis=0)  # over the last 0.4 s
    assert f[2] == pytest.approx(1.0, rel=0.1)
    assert np.hypot(f[0], f[1]) < 0.3 * f[2]  # along the top's normal, within friction's share
    assert not np.any(forces[0])  # it starts clear of the object
    assert info["is_success"]


def test_randomisation_changes_the_plant_not_the_controller():
    env = make("DLRHit/FingerPress-v0", randomize=True)
    u = env.unwrapped
    m, ix = u.model, u.hand.index
    nominal_k = np.asarray(u.hand.params.drive.stiffness)
    seen = []
    for seed in range(4):
        env.reset(seed=seed)
        ratio = m.tendon_stiffness[ix.tendon[0]] / nominal_k
        lo, hi = RANDOMIZATION["transmission_stiffness"]
        assert np.all((ratio >= lo) & (ratio <= hi))
        seen.append(ratio)
        np.testing.assert_allclose(u.hand.params.drive.stiffness, nominal_k)  # the controller's belief
        assert u.hand.params.sensors.torque_noise != pytest.approx(2e-3) or seed > 0
    assert np.ptp(np.array(seen), axis=0).min() > 0
    plain = make("DLRHit/FingerPress-v0")
    plain.reset(seed=0)
    np.testing.assert_allclose(plain.unwrapped.model.tendon_stiffness[ix.tendon[0]], nominal_k)


def test_other_policy_rates_keep_the_simulated_time():
    env = make("DLRHit/FingerReach-v0", policy_hz=50)
    u = env.unwrapped
    env.reset(seed=0)
    assert u.ticks_per_step == 100
    hold(env, np.zeros(3, np.float32), 5)
    assert u.hand.time == pytest.approx(0.1)


# ---------------------------------------------------------------- scripted baselines
def test_scripted_press_reaches_the_target_force():
    env = make("DLRHit/FingerPress-v0")
    policy = POLICIES["DLRHit/FingerPress-v0"](env)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(policy(obs))
            done = term or trunc
        assert abs(info["normal_force"] - info["target_force"]) < 0.25
        assert info["peak_force"] <= 8.0 and info["is_success"]


@pytest.mark.parametrize(
    ("env_id", "kwargs", "episodes"),
    [
        ("DLRHit/FingerReach-v0", {}, 3),
        ("DLRHit/HandReach-v0", {"impedance_mode": "variable_kp"}, 2),
        ("DLRHit/FingerSlide-v0", {"impedance_mode": "variable"}, 2),
        ("DLRHit/HandGrasp-v0", {"target_mode": "delta"}, 2),
    ],
)
def test_scripted_baselines_solve_their_tasks(env_id, kwargs, episodes):
    result = evaluate(env_id, episodes=episodes, seed=0, **kwargs)
    assert result["success_rate"] == 1.0, result


def test_scripted_policy_lookup():
    from dlrhit_gym.envs.hand_reach import HandReachEnv
    from dlrhit_gym.envs.scripted import HandReachPolicy, scripted_policy

    assert isinstance(scripted_policy(make("DLRHit/HandReachDense-v0").unwrapped), HandReachPolicy)
    assert isinstance(scripted_policy(HandReachEnv()), HandReachPolicy)  # not made by gym.make


def test_scripted_policies_refuse_other_controls():
    with pytest.raises(ValueError, match="impedance"):
        POLICIES["DLRHit/FingerReach-v0"](make("DLRHit/FingerReach-v0", control="motor_torque"))


def test_env_throughput_benchmark_reports_rows():
    from dlrhit_gym.bench.env_throughput import env_throughput

    (row,) = env_throughput(["DLRHit/FingerReach-v0"], seconds=0.2, repeats=1)
    assert row["task"] == "DLRHit/FingerReach-v0" and row["steps_per_s"] > 0
    assert 0.5 < row["ratio"] < 20  # a sanity bound on a 5-step timing (load can move it), not a speed claim


def test_success_evaluation_has_no_side_effects():
    """``_evaluate`` only reads the state: evaluating twice gives the same reward and info (HandGrasp's
    held-time counter advances once per step, in ``_track``)."""
    env = make("DLRHit/HandGrasp-v0")
    u = env.unwrapped
    policy = POLICIES["DLRHit/HandGrasp-v0"](env)
    obs, _ = env.reset(seed=2)
    for _ in range(50):  # past the support drop at 1.6 s, holding
        obs, *_, info = env.step(policy(obs))
    assert info["support_dropped"] and info["held_time"] > 0, "the scripted grasp does not hold at 2 s"
    first, second = u._evaluate(), u._evaluate()
    assert first[0] == second[0] and first[2]["held_time"] == second[2]["held_time"] == info["held_time"]


def test_throughput_benchmark_writes_json_beside_its_table(tmp_path):
    import json

    from dlrhit_gym.bench.throughput import main

    out = tmp_path / "throughput.json"
    main(["--seconds", "0.05", "--repeats", "1", "--no-envs", "--no-vector", "--json", str(out)])
    data = json.loads(out.read_text())
    assert [r["fingers"] for r in data["ticks"]] == [1, 5]
    assert all(r["tick_us"] > 0 and r["mj_step_us"] > 0 for r in data["ticks"]) and data["mujoco"]


def test_slide_table_is_rigid_and_slides_with_the_tasks_friction():
    """While the scripted wipe slides, the fingertip sinks less than 0.05 mm per 2 N into the table (MuJoCo's
    contact distance) and the true contact force lies on the friction cone of ``contact_friction``."""
    env = make("DLRHit/FingerSlide-v0", impedance_mode="variable")
    u = env.unwrapped
    policy = POLICIES["DLRHit/FingerSlide-v0"](env)
    obs, _ = env.reset(seed=1)
    ratios, sinks = [], []
    tip = u.hand.tip_position()[0].copy()
    for _ in range(100):
        obs, _, _, _, info = env.step(policy(obs))
        new = u.hand.tip_position()[0].copy()
        speed = np.linalg.norm((new - tip)[:2]) * u.policy_hz
        tip = new
        f = info["tip_force"][0]
        d = u.data
        if f[2] > 1.0 and speed > 0.005:
            ratios.append(np.linalg.norm(f[:2]) / f[2])
            sinks.append(-float(np.min(d.contact.dist[: d.ncon])) / f[2])
    assert len(ratios) > 20, "the fingertip does not slide on the table"
    np.testing.assert_allclose(np.median(ratios), u.contact_friction, rtol=0.02)
    assert 0.0 < max(sinks) < 0.05e-3 / 2.0

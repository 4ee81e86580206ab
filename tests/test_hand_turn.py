"""DLRHit/HandTurn-v0: the roller MuJoCo simulates is the documented one, its encoder and tallies are what
the observation says, and the scripted finger gait turns it."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import dlrhit_gym  # noqa: F401
from dlrhit_gym.envs.episodes import run_episode
from dlrhit_gym.envs.hand_turn import ENCODER_COUNTS, HandTurnEnv
from dlrhit_gym.envs.scripted import scripted_policy


def _env(**kw) -> HandTurnEnv:
    return gym.make("DLRHit/HandTurn-v0", **kw).unwrapped


@pytest.mark.parametrize("seed", [0, 3])
def test_a_spinning_roller_stops_where_coulomb_and_viscous_friction_say(seed):
    """Spun at ω0 with the fingers away, I ω̇ = −c − b ω (I = m r²/2 of the drawn roller): it stops after
    t* = (I/b) ln(1 + b ω0/c), having turned (I/b) (ω0 − (c/b) ln(1 + b ω0/c))."""
    env = _env()
    env.reset(seed=seed)
    m, d = env.model, env.data
    r, mass = env.roller_radius, env.roller_mass
    inertia = mass * r * r / 2
    c, b = float(m.dof_frictionloss[env._dadr]), float(m.dof_damping[env._dadr])
    assert HandTurnEnv.coulomb_range[0] <= c <= HandTurnEnv.coulomb_range[1]
    assert HandTurnEnv.viscous_range[0] <= b <= HandTurnEnv.viscous_range[1]
    omega0 = 20.0
    d.qvel[env._dadr] = omega0
    log = np.log1p(b * omega0 / c)
    t_stop, turned = inertia / b * log, inertia / b * (omega0 - c / b * log)
    t, dt = 0.0, 0.001
    while d.qvel[env._dadr] > 1e-3 * omega0 and t < 3 * t_stop:
        env.hand.run(dt)
        t += dt
    assert t == pytest.approx(t_stop, rel=0.1)
    assert env.angle == pytest.approx(turned, rel=0.05)


@pytest.mark.parametrize("seed", range(4))
def test_the_roller_top_stays_at_its_height_and_its_axis_along_world_y(seed):
    env = _env()
    env.reset(seed=seed)
    m, d = env.model, env.data
    geomid = np.zeros(1, np.int32)
    centre = env.roller_centre
    for dy in (-0.03, 0.0, 0.03):  # a ray down onto the roller's top, along its length
        start = np.array([centre[0], centre[1] + dy, 0.14])  # below the open fingertips (16-17 cm up)
        dist = mujoco.mj_ray(m, d, start, np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid)
        assert geomid[0] == m.geom("roller").id
        assert start[2] - dist == pytest.approx(env.top_height, abs=1e-9)
    sideways = mujoco.mj_ray(m, d, np.array([centre[0] + 0.3, centre[1], centre[2]]), np.array([-1.0, 0, 0]),
                             None, 1, -1, geomid)  # fmt: skip
    assert 0.3 - sideways == pytest.approx(env.roller_radius, abs=1e-9)
    assert HandTurnEnv.radius_range[0] <= env.roller_radius <= HandTurnEnv.radius_range[1]


def test_the_encoder_reads_whole_counts_and_the_velocity_is_its_difference():
    env = gym.make("DLRHit/HandTurn-v0")
    u = env.unwrapped
    obs, _ = env.reset(seed=1)
    policy = scripted_policy(env)
    count = 2 * np.pi / ENCODER_COUNTS
    lay = u.observation_layout
    previous = obs[lay["roller_angle"]][0]
    for _ in range(40):
        obs, _, _, _, info = env.step(policy(obs))
        reading = obs[lay["roller_angle"]][0]
        assert reading / count == pytest.approx(round(reading / count), abs=1e-9)
        assert abs(reading - info["angle"]) <= count / 2 + 1e-12
        assert obs[lay["roller_velocity"]][0] == pytest.approx((reading - previous) * u.policy_hz)
        previous = reading
    assert info["angle"] > 0.3  # the gait turned it


def test_the_settled_tally_is_the_in_band_streak_of_the_observed_angle():
    """``settled_estimate`` is, step by step, the streak of observed angles within tolerance (capped), and
    success at the end is that streak over the true angle reaching ``hold_seconds`` with no force above the limit."""
    env = gym.make("DLRHit/HandTurn-v0")
    u = env.unwrapped
    lay = u.observation_layout
    policy = scripted_policy(env)
    obs, _ = env.reset(seed=2)
    streak, true_streak, done = 0, 0, False
    while not done:
        obs, _, term, trunc, info = env.step(policy(obs))
        done = term or trunc
        inside = abs(obs[lay["roller_angle"]][0] - obs[lay["target_angle"]][0]) <= u.tolerance
        streak = streak + 1 if inside else 0
        true_streak = true_streak + 1 if abs(info["angle_error"]) <= u.tolerance else 0
        assert obs[lay["settled_estimate"]][0] == pytest.approx(min(streak / u.policy_hz, u.hold_seconds))
        assert info["settled_time"] == pytest.approx(true_streak / u.policy_hz)
    hold = int(np.ceil(u.hold_seconds * u.policy_hz - 1e-9))
    assert info["is_success"] == (true_streak >= hold and info["peak_force"] <= u.force_limit)
    assert info["is_success"]


def test_reset_options_set_the_target_and_the_reward_adds_up():
    env = gym.make("DLRHit/HandTurn-v0")
    obs, info = env.reset(seed=0, options={"target_angle": 2.0})
    lay = env.unwrapped.observation_layout
    assert obs[lay["target_angle"]][0] == 2.0 and info["target_angle"] == 2.0
    obs, reward, *_, info = env.step(env.action_space.sample())
    assert reward == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")))
    assert info["reward_angle_error"] == pytest.approx(-abs(info["angle"] - 2.0))


@pytest.mark.parametrize(("mode", "targets"), [("fixed", "delta"), ("variable", "delta"), ("fixed", "absolute")])
def test_the_scripted_gait_turns_the_roller_to_its_target_in_every_mode(mode, targets):
    env = gym.make("DLRHit/HandTurn-v0", impedance_mode=mode, target_mode=targets)
    policy = scripted_policy(env)
    runs = [run_episode(env, policy, seed) for seed in (50_000, 50_001)]
    assert all(run.success for run in runs)


def test_the_shipped_agent_climbs_from_the_scripted_gait_and_meets_its_target():
    """The shipped residual run starts at the scripted gait (its step-0 evaluation), never falls below it by
    more than two binomial standard deviations (of a rate one failure in the evaluation's episodes from a
    perfect start: 20 of 20 does not make a single miss a fall), ends at least there with a higher return
    (the gait turns faster), and on the test episodes (``evaluation.json``) succeeds in at least 80 % (the
    task's target for a learned agent)."""
    import json
    from pathlib import Path

    from dlrhit_gym.rl.tasks import TEST_SEEDS

    folder = Path(__file__).parents[1] / "agents" / "HandTurn"
    curve = np.genfromtxt(folder / "learning_curve.csv", delimiter=",", names=True)
    episodes = json.loads((folder / "summary.json").read_text())["final_evaluation"]["episodes"]
    assert curve["timesteps"][0] == 0 and json.loads((folder / "residual.json").read_text())["base"] == "scripted"
    p0 = curve["success_rate"][0]
    p = min(max(p0, 1 / episodes), 1 - 1 / episodes)
    sd = np.sqrt(p * (1 - p) / episodes)
    assert np.all(curve["success_rate"] >= p0 - 2 * sd) and curve["success_rate"][-1] >= p0
    assert curve["mean_return"][-1] > curve["mean_return"][0]
    recorded = json.loads((folder / "evaluation.json").read_text())
    assert recorded["seeds"][0] == TEST_SEEDS[0] and recorded["episodes"] >= 100
    assert recorded["success_rate"] >= 0.8

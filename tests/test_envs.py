"""The Gymnasium environments: registration, API conformance, vector envs, determinism, bad input, instability."""

from __future__ import annotations

import dataclasses
import importlib
import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dlrhit_gym.envs  # noqa: F401  (registers the ids)

try:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env
except ImportError:  # without the rl extra: Gymnasium's checker alone
    sb3_check_env = None
from dlrhit_gym import HandParams
from dlrhit_gym.envs import CONTROLS, ENV_IDS, IMPEDANCE_MODES, TARGET_MODES
from dlrhit_gym.sim._kernel import VELOCITY_LIMIT

TASKS = list(ENV_IDS)
SHORT = 4  # max_episode_steps for the API tests


def make(env_id="DLRHit/FingerReach-v0", **kw):
    kw.setdefault("max_episode_steps", SHORT)
    return gym.make(env_id, **kw)


def _flat(obs):
    return np.concatenate([obs[k] for k in sorted(obs)]) if isinstance(obs, dict) else obs


def rollout(env, seed, steps, action_seed=0):
    """Observations, rewards and infos of ``steps`` random actions (seeded separately) after reset(seed)."""
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(action_seed)
    obs_list, rewards, infos = [_flat(obs)], [], [info]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        obs_list.append(_flat(obs))
        rewards.append(r)
        infos.append(info)
        if term or trunc:
            break
    return np.array(obs_list), np.array(rewards), infos


# ---------------------------------------------------------------- registration
def test_every_task_is_registered_with_its_episode_length():
    for env_id, (entry_point, steps, _) in ENV_IDS.items():
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == steps
        module, name = entry_point.split(":")
        cls = getattr(importlib.import_module(module), name)
        assert steps == round(cls.episode_seconds * 25)  # at the default policy_hz
    assert set(TASKS) == {
        "DLRHit/FingerReach-v0",
        "DLRHit/FingerPress-v0",
        "DLRHit/FingerSlide-v0",
        "DLRHit/HandReach-v0",
        "DLRHit/HandReachDense-v0",
        "DLRHit/HandGrasp-v0",
        "DLRHit/HandTurn-v0",
    }


def test_module_prefixed_make_imports_the_package():
    code = (
        "import gymnasium as gym; e = gym.make('dlrhit_gym.envs:DLRHit/FingerReach-v0'); "
        "o, _ = e.reset(seed=0); print(o.shape)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "(27,)"


def test_package_prefixed_make_without_import():
    code = "import gymnasium as gym; gym.make('dlrhit_gym:DLRHit/HandReach-v0').reset(seed=0)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr


# ---------------------------------------------------------------- API conformance
def _checks(env):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
        if sb3_check_env is not None:
            sb3_check_env(env.unwrapped, warn=True)
    messages = [str(w.message) for w in caught]
    assert not messages, messages


@pytest.mark.parametrize("mode", IMPEDANCE_MODES)
@pytest.mark.parametrize("env_id", TASKS)
def test_env_checkers_pass_in_every_impedance_mode(env_id, mode):
    env = make(env_id, impedance_mode=mode)
    n = env.unwrapped.n
    assert env.action_space.shape == ({"fixed": 3, "variable_kp": 6, "variable": 9}[mode] * n,)
    _checks(env)


@pytest.mark.parametrize("control", [c for c in CONTROLS if c != "impedance"])
@pytest.mark.parametrize("env_id", ["DLRHit/FingerReach-v0", "DLRHit/HandGrasp-v0"])
def test_env_checkers_pass_for_the_comparison_controls(env_id, control):
    env = make(env_id, control=control)
    assert env.action_space.shape == (3 * env.unwrapped.n,)
    _checks(env)


@pytest.mark.parametrize("env_id", ["DLRHit/FingerPress-v0", "DLRHit/HandReach-v0"])
def test_env_checkers_pass_with_absolute_targets_privileged_obs_and_randomisation(env_id):
    _checks(make(env_id, target_mode="absolute", privileged=True, randomize=True, impedance_mode="variable"))


def test_time_limit_truncates_at_the_registered_length():
    env = gym.make("DLRHit/FingerReach-v0")
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    for k in range(1, 51):
        _, _, term, trunc, _ = env.step(a)
        assert not term
        assert trunc == (k == 50)


def test_info_carries_the_true_state_and_the_command():
    env = make("DLRHit/HandGrasp-v0", impedance_mode="variable", privileged=True)
    obs, info = env.reset(seed=3)
    u = env.unwrapped
    for key in ("tip_pos", "tip_force", "x_d", "stiffness", "damping_ratio"):
        assert info[key].shape == (5, 3)
    assert isinstance(info["is_success"], bool)
    obs, _, _, _, info = env.step(env.action_space.sample())
    np.testing.assert_allclose(info["tip_pos"], u.hand.tip_position())
    np.testing.assert_allclose(info["x_d"], u.hand.target)
    np.testing.assert_allclose(info["stiffness"], np.diagonal(u.hand.stiffness, axis1=1, axis2=2))
    L = u.observation_layout
    np.testing.assert_allclose(obs[L["ring/true_tip_position"]], info["tip_pos"][3])
    np.testing.assert_allclose(obs[L["ring/true_tip_force"]], info["tip_force"][3])
    np.testing.assert_allclose(obs[L["ring/command"]][:3], info["x_d"][3])


def test_observation_layout_covers_the_vector_without_overlap():
    for env_id in TASKS:
        env = make(env_id, privileged=True)
        u = env.unwrapped
        covered = np.zeros(u.obs_size, int)
        for sl in u.observation_layout.values():
            covered[sl] += 1
        assert np.all(covered == 1), env_id
        assert not any(k.endswith("true_tip_position") for k in make(env_id).unwrapped.observation_layout)


def test_rgb_array_render_frames_the_task():
    env = make("DLRHit/FingerPress-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not a blank image
    named = make("DLRHit/FingerPress-v0", render_mode="rgb_array", camera="task_view", width=160, height=120)
    named.reset(seed=0)
    assert named.render().shape == (120, 160, 3)
    env.close()
    named.close()


@pytest.mark.skipif(bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")), reason="has a display")
def test_human_render_without_display_warns_once_and_renders_nothing():
    env = gym.make("DLRHit/FingerReach-v0", render_mode="human", disable_env_checker=True)
    with pytest.warns(UserWarning, match="rgb_array"):
        env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said once, not on every step
        env.step(env.action_space.sample())
        assert env.render() is None


@pytest.mark.skipif(bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")), reason="has a display")
@pytest.mark.parametrize("env_id", TASKS)
def test_gymnasium_check_env_passes_headless_as_a_user_calls_it(env_id):
    """``check_env(gym.make(id))`` with default arguments also makes, resets and renders every declared
    render mode, "human" included."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its advice (wrapped env, bounds) is not a failure
        check_env(gym.make(env_id))


def test_step_before_reset_asks_for_a_reset():
    env = gym.make("DLRHit/FingerReach-v0", disable_env_checker=True).unwrapped
    with pytest.raises(gym.error.ResetNeeded):
        env.step(env.action_space.sample())


# ---------------------------------------------------------------- vector envs
def test_sync_and_async_vector_envs_step():
    for cls in (gym.vector.SyncVectorEnv, gym.vector.AsyncVectorEnv):
        vec = cls([lambda: make("DLRHit/FingerPress-v0"), lambda: make("DLRHit/FingerPress-v0")])
        obs, _ = vec.reset(seed=[1, 2])
        assert obs.shape == (2, *make("DLRHit/FingerPress-v0").observation_space.shape)
        assert not np.allclose(obs[0], obs[1])  # different episodes
        for _ in range(3):
            obs, rew, term, trunc, info = vec.step(vec.action_space.sample())
        assert np.all(np.isfinite(obs)) and rew.shape == (2,)
        vec.close()


def test_async_vector_env_with_dict_observations():
    vec = gym.vector.AsyncVectorEnv([lambda: make("DLRHit/HandReach-v0")] * 2)
    obs, _ = vec.reset(seed=0)
    assert obs["desired_goal"].shape == (2, 15)
    obs, *_ = vec.step(vec.action_space.sample())
    assert obs["observation"].shape == (2, 120)
    vec.close()


def test_sb3_subproc_vec_env_steps():
    pytest.importorskip("stable_baselines3", reason="needs the rl extra")
    from stable_baselines3.common.vec_env import SubprocVecEnv

    vec = SubprocVecEnv([lambda: make("DLRHit/FingerReach-v0") for _ in range(2)])
    vec.seed(0)
    obs = vec.reset()
    assert obs.shape == (2, 27)
    for _ in range(SHORT + 1):  # crosses an episode end: auto-reset
        obs, rew, done, info = vec.step(np.array([vec.action_space.sample() for _ in range(2)]))
    assert np.all(np.isfinite(obs))
    vec.close()


# ---------------------------------------------------------------- determinism
@pytest.mark.parametrize("env_id", ["DLRHit/FingerPress-v0", "DLRHit/HandGrasp-v0"])
def test_same_seed_same_trajectory_and_different_seeds_differ(env_id):
    kw = {"randomize": True, "impedance_mode": "variable", "max_episode_steps": 6}
    o1, r1, i1 = rollout(gym.make(env_id, **kw), seed=7, steps=6)
    env = gym.make(env_id, **kw)
    rollout(env, seed=3, steps=6)  # an earlier episode must not leak into the next
    o2, r2, i2 = rollout(env, seed=7, steps=6)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    np.testing.assert_array_equal(i1[-1]["tip_force"], i2[-1]["tip_force"])
    o3, _, _ = rollout(gym.make(env_id, **kw), seed=8, steps=6)
    assert not np.allclose(o1[0], o3[0])


def test_sensor_noise_is_seeded_from_the_env():
    env = make("DLRHit/FingerReach-v0")
    a, _, _ = rollout(env, seed=5, steps=3)
    b, _, _ = rollout(env, seed=5, steps=3)
    np.testing.assert_array_equal(a, b)
    quiet = make("DLRHit/FingerReach-v0", sensor_noise=False)
    c, _, _ = rollout(quiet, seed=5, steps=3)
    tau = env.unwrapped.observation_layout["index/joint_torque"]
    assert not np.allclose(a[:, tau], c[:, tau])  # the noise is there, and switchable


# ---------------------------------------------------------------- bad input
@pytest.mark.filterwarnings("ignore:.*render_mode='ascii'")
@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"control": "position"}, "control"),
        ({"impedance_mode": "variable_kd"}, "impedance_mode"),
        ({"target_mode": "relative"}, "target_mode"),
        ({"observer": "kalman"}, "observer"),
        ({"render_mode": "ascii"}, "render_mode"),
        ({"policy_hz": 30}, "policy_hz"),
        ({"policy_hz": -1}, "policy_hz"),
        ({"control_hz": 3000}, "control_hz"),
        ({"stiffness": -5}, "stiffness"),
        ({"stiffness_range": (100, 50)}, "stiffness_range"),
        ({"sensor_noise": -1.0}, "sensor_noise"),
        ({"camera": "nowhere"}, "camera"),
    ],
)
def test_bad_kwargs_raise_value_errors_naming_the_argument(kwargs, word):
    with pytest.raises(ValueError, match=word):
        env = gym.make(
            "DLRHit/FingerReach-v0",
            disable_env_checker=True,
            render_mode="rgb_array" if "camera" in kwargs else kwargs.pop("render_mode", None),
            **kwargs,
        )
        env.reset(seed=0)
        env.render()


def test_unknown_choices_are_listed():
    with pytest.raises(ValueError, match=r"\('impedance', 'joint_position', 'motor_torque'\)"):
        gym.make("DLRHit/FingerReach-v0", control="cartesian")
    with pytest.raises(ValueError, match=r"\('sparse', 'dense'\)"):
        gym.make("DLRHit/HandReach-v0", reward_type="shaped")
    assert TARGET_MODES == ("delta", "absolute")


@pytest.mark.parametrize("bad", [np.zeros(4), np.zeros((1, 3)), [np.nan, 0, 0], [0, np.inf, 0], "abc", None])
def test_bad_actions_raise_value_errors(bad):
    env = gym.make("DLRHit/FingerReach-v0", disable_env_checker=True)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


def test_out_of_range_actions_are_clipped():
    env = make("DLRHit/FingerReach-v0", disable_env_checker=True)
    env.reset(seed=0)
    x0 = env.unwrapped.hand.target
    _, _, _, _, info = env.step(np.array([7.0, -7.0, 0.0]))
    step = env.unwrapped.max_target_step
    np.testing.assert_allclose(info["x_d"][0] - x0[0], [step, -step, 0.0], atol=1e-12)


# ---------------------------------------------------------------- instability
def test_unstable_simulation_truncates_with_finite_observations():
    p = HandParams()
    absurd = dataclasses.replace(p, drive=dataclasses.replace(p.drive, stiffness=(1e5, 1e5, 1e5)))
    env = gym.make("DLRHit/FingerPress-v0", params=absurd, impedance_mode="variable_kp")
    obs, first_info = env.reset(seed=0)
    last = obs
    for _ in range(20):
        obs, reward, term, trunc, info = env.step(np.ones(env.action_space.shape, np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        if "sim_unstable" in info:
            break
        last = obs
    assert trunc and not term
    assert "velocity" in info["sim_unstable"] or "finite" in info["sim_unstable"]
    # the info keeps every step's keys (datasets record one list per key), its reward terms the last reward's
    assert set(info) == set(first_info) | {"sim_unstable"} and not info["is_success"]
    assert sum(v for k, v in info.items() if k.startswith("reward_")) == pytest.approx(reward)
    np.testing.assert_array_equal(obs, last)  # the last finite observation
    assert all(np.all(np.isfinite(v)) for v in info.values() if isinstance(v, np.ndarray))
    # stepping on without reset keeps answering (truncated) instead of crashing
    _, _, _, trunc2, info2 = env.unwrapped.step(np.zeros(env.action_space.shape))
    assert trunc2 and "sim_unstable" in info2


def test_runaway_object_truncates_the_episode():
    """A free object that diverges (a velocity no falling or flicked object reaches) ends the episode like
    a diverging hand; a dropped object's displacement penalty is bounded."""
    env = gym.make("DLRHit/HandGrasp-v0")
    u = env.unwrapped
    env.reset(seed=0)
    u.data.qvel[u._dadr + 2] = -2.0 * VELOCITY_LIMIT  # the object's vertical velocity [m/s]
    obs, reward, term, trunc, info = env.step(np.zeros(env.action_space.shape))
    assert trunc and not term and "velocity" in info["sim_unstable"]
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)

    env.reset(seed=0)
    u.data.qpos[u._qadr + 2] -= 50.0  # fallen far below the table
    _, reward, _, trunc, _ = env.step(np.zeros(env.action_space.shape))
    assert not trunc and reward >= -10.0 * u.lost_distance - 1e-9 - max(0.0, u._step_peak - u.force_limit)


def test_finger_press_default_camera_shows_the_fingertip_at_the_wall():
    """Segmentation of the default view: the fingertip pressing the wall is not hidden behind it."""
    import mujoco

    from dlrhit_gym.envs.scripted import scripted_policy

    env = gym.make("DLRHit/FingerPress-v0", disable_env_checker=True)
    act = scripted_policy(env)
    obs, _ = env.reset(seed=0)
    act.reset()
    for _ in range(30):
        obs, *_ = env.step(act(obs))
    u = env.unwrapped
    assert np.linalg.norm(u.true_tip_forces()) > 0.5, "the scripted press does not touch the wall"
    m, wall, tip = u.model, u.model.geom("surface").id, u.hand.index.tip_geom[0]
    renderer = mujoco.Renderer(m, 120, 160)
    renderer.enable_segmentation_rendering()
    camera = u._renderer.camera()

    def pixels(geom, hide_wall):
        opt = mujoco.MjvOption()
        if hide_wall:
            m.geom_group[wall] = 5
            opt.geomgroup[5] = 0
        renderer.update_scene(u.data, camera=camera, scene_option=opt)
        seg = renderer.render()
        m.geom_group[wall] = 0
        return int(np.sum((seg[..., 0] == geom) & (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)))

    alone = pixels(tip, hide_wall=True)
    assert alone > 100, "the fingertip is not in the default view"
    assert pixels(tip, hide_wall=False) > 0.8 * alone  # at most 20 % of it behind the wall
    assert pixels(wall, hide_wall=False) > 100  # and the wall is in view too
    renderer.close()


def test_env_defaults_come_from_the_hand_parameters():
    """One source: the env's damping ratio and controller rate default to ``params.controller``."""
    base = HandParams()
    params = dataclasses.replace(
        base, controller=dataclasses.replace(base.controller, damping_ratio=0.9, control_hz=2500.0)
    )
    env = gym.make("DLRHit/FingerReach-v0", params=params, disable_env_checker=True)
    _, info = env.reset(seed=0)
    np.testing.assert_array_equal(info["damping_ratio"], 0.9)
    assert env.unwrapped.hand.control_hz == 2500.0 and env.unwrapped.ticks_per_step == 100
    _, info = gym.make("DLRHit/FingerReach-v0", disable_env_checker=True).reset(seed=0)
    np.testing.assert_array_equal(info["damping_ratio"], base.controller.damping_ratio)


@pytest.mark.parametrize("env_id", TASKS)
def test_reward_terms_in_info_add_up_to_the_reward(env_id):
    env = make(env_id, max_episode_steps=6)
    _, info = env.reset(seed=3)
    assert any(k.startswith("reward_") for k in info)
    for _ in range(5):
        _, reward, _, _, info = env.step(env.action_space.sample())
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert terms and sum(terms) == pytest.approx(reward, rel=1e-12, abs=1e-12)


def test_task_constants_are_keyword_arguments():
    env = gym.make("DLRHit/FingerReach-v0", success_distance=1.0, disable_env_checker=True)
    _, info = env.reset(seed=0)
    assert env.unwrapped.success_distance == 1.0 and info["is_success"]  # every start is within 1 m
    _, info = gym.make("DLRHit/FingerReach-v0", disable_env_checker=True).reset(seed=0)
    assert not info["is_success"]  # the default 2 mm is not met at the start (goals lie ≥ 1 cm away)
    press = gym.make("DLRHit/FingerPress-v0", force_range=(2.0, 2.0), disable_env_checker=True)
    _, info = press.reset(seed=0)
    assert info["target_force"] == 2.0
    assert "``force_limit``" in type(press.unwrapped).__doc__  # the Arguments table
    # an unknown name is Python's TypeError (which wrappers such as TorchRL's GymEnv probe for), listing the
    # accepted names: the task's constants, the common arguments, and a subclass's own (HandReach's reward_type)
    with pytest.raises(TypeError, match="unexpected keyword argument 'force_limt'; it accepts .*'force_limit'"):
        gym.make("DLRHit/FingerPress-v0", force_limt=6.0)
    with pytest.raises(TypeError, match="unexpected keyword argument 'frameskip'; it accepts .*'reward_type'"):
        gym.make("DLRHit/HandReach-v0", frameskip=2)
    with pytest.raises(ValueError, match="force_range must be 2 finite numbers"):
        gym.make("DLRHit/FingerPress-v0", force_range=(5.0, 1.0))
    with pytest.raises(ValueError, match="force_limit must be a number"):
        gym.make("DLRHit/FingerPress-v0", force_limit="high")

"""``show_command=True``: rendered frames show the impedance command (x_d, K_x) and the contact forces, each
drawn where the simulation says it is."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import dlrhit_gym  # noqa: F401
from dlrhit_gym.envs.rendering import FORCE_SCALE, STIFFNESS_SCALE
from dlrhit_gym.envs.scripted import scripted_policy

G = mujoco.mjtGeom


def _pressing(**kwargs):
    """A FingerPress env after 40 scripted steps: the finger presses the wall."""
    env = gym.make("DLRHit/FingerPress-v0", render_mode="rgb_array", width=160, height=120, **kwargs)
    obs, _ = env.reset(seed=3)
    policy = scripted_policy(env)
    for _ in range(40):
        obs, _, _, _, info = env.step(policy(obs))
    return env, obs, info


def test_shapes_put_x_d_the_stiffness_and_both_forces_where_the_simulation_has_them():
    env, obs, info = _pressing(show_command=True, impedance_mode="variable_kp")
    u = env.unwrapped
    shapes = u.command_shapes()
    by_kind = {k: [s for s in shapes if s.kind == k] for k in (G.mjGEOM_SPHERE, G.mjGEOM_ELLIPSOID, G.mjGEOM_ARROW)}
    (x_d,), (ellipsoid,) = by_kind[G.mjGEOM_SPHERE], by_kind[G.mjGEOM_ELLIPSOID]
    np.testing.assert_allclose(x_d.pos, info["x_d"][0])
    np.testing.assert_allclose(ellipsoid.size, info["stiffness"][0] / STIFFNESS_SCALE)
    true_arrow, sensed_arrow = by_kind[G.mjGEOM_ARROW]
    # the true arrow is MuJoCo's contact force on the tip, the sensed one the torque-sensor estimate observed
    np.testing.assert_allclose((true_arrow.to - true_arrow.pos) / FORCE_SCALE, info["tip_force"][0], atol=1e-9)
    sensed = obs[u.observation_layout["index/tip_force"]]
    np.testing.assert_allclose((sensed_arrow.to - sensed_arrow.pos) / FORCE_SCALE, sensed, atol=1e-3)
    np.testing.assert_allclose(true_arrow.pos, info["tip_pos"][0])
    assert np.linalg.norm(info["tip_force"][0]) > 1.0  # the finger presses: the arrows are drawn


def test_frames_carry_the_shapes_only_when_asked():
    shown, _, _ = _pressing(show_command=True)
    plain, _, _ = _pressing()
    frame_shown, frame_plain = shown.render(), plain.render()
    scene = shown.unwrapped._renderer._renderer.scene
    assert scene.ngeom - plain.unwrapped._renderer._renderer.scene.ngeom == len(shown.unwrapped.command_shapes())
    assert np.abs(frame_shown.astype(int) - frame_plain).sum(axis=2).astype(bool).mean() > 0.002
    assert not gym.make("DLRHit/FingerPress-v0").unwrapped.show_command  # off by default


def test_joint_position_control_has_no_impedance_command_to_show():
    env = gym.make("DLRHit/FingerPress-v0", render_mode="rgb_array", show_command=True, control="joint_position")
    env.reset(seed=0)
    kinds = {s.kind for s in env.unwrapped.command_shapes()}
    assert G.mjGEOM_SPHERE not in kinds and G.mjGEOM_ELLIPSOID not in kinds
    assert env.render().shape == (480, 640, 3)


@pytest.mark.parametrize("bad", ["yes", 1, None])
def test_show_command_takes_a_bool(bad):
    with pytest.raises(ValueError, match="show_command"):
        gym.make("DLRHit/FingerPress-v0", show_command=bad)

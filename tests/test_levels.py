"""Levels of the contact tasks (``gym.make(id, level=L)``), the committed level table, and residual actions
on the scripted controller (``dlrhit_gym.envs.residual``)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from reproduction import strict

import dlrhit_gym  # noqa: F401
from dlrhit_gym.envs import env_class
from dlrhit_gym.envs.episodes import run_episode
from dlrhit_gym.envs.residual import ResidualAction
from dlrhit_gym.envs.scripted import scripted_policy
from dlrhit_gym.fingerprint import fingerprint
from dlrhit_gym.rl.tasks import TEST_SEEDS, VALIDATION_SEEDS, env_id, task_env_kwargs

LEVELS = Path(__file__).parents[1] / "benchmarks" / "results" / "levels" / "results.jsonl"
CONTACT = ("FingerPress", "FingerSlide", "HandGrasp", "HandTurn")


@pytest.mark.parametrize("task", CONTACT)
def test_each_level_sets_its_constants_and_keyword_arguments_win(task):
    cls = env_class(env_id(task))
    assert cls.max_level >= 1 and len(cls.levels) == cls.max_level + 1 and cls.levels[0] == {}
    for level, overrides in enumerate(cls.levels):
        env = gym.make(env_id(task), level=level).unwrapped
        assert env.level == level
        for name in cls.parameters:
            expected = overrides.get(name, getattr(cls, name))
            assert getattr(env, name) == pytest.approx(expected), (level, name)
        assert f"    {level}  " in cls.__doc__  # its row of the docstring's Levels table
    name, overrides = next((k, v) for k, v in cls.levels[-1].items())
    given = tuple(x * 0.9 for x in overrides) if isinstance(overrides, tuple) else overrides * 0.9
    env = gym.make(env_id(task), level=cls.max_level, **{name: given}).unwrapped
    assert getattr(env, name) == pytest.approx(given)


@pytest.mark.parametrize("level", [-1, 4, 1.0, True, "1", None])
def test_a_level_out_of_range_is_a_value_error_naming_the_range(level):
    with pytest.raises(ValueError, match=r"level must be an integer from 0 to FingerPressEnv.max_level = 3"):
        gym.make("DLRHit/FingerPress-v0", level=level)
    with pytest.raises(ValueError, match=r"from 0 to FingerReachEnv.max_level = 0, got 1"):
        gym.make("DLRHit/FingerReach-v0", level=1)


def test_the_levels_act_on_the_simulated_scene():
    """What each top level sets is what MuJoCo simulates: the table's friction, the object's mass, the
    wall's tilt and the target force (read from the model and the env, not from the level table)."""
    slide = gym.make("DLRHit/FingerSlide-v0", level=2).unwrapped
    slide.reset(seed=0)
    assert slide.model.geom_friction[slide.model.geom("surface").id, 0] == pytest.approx(0.25)
    grasp = gym.make("DLRHit/HandGrasp-v0", level=2).unwrapped
    masses = []
    for seed in range(6):
        grasp.reset(seed=seed)
        visible = [b for b in grasp._bodies if grasp.model.geom_rgba[grasp.model.body_geomadr[b], 3] > 0]
        masses.append(float(grasp.model.body_mass[visible[0]]))
    assert min(masses) >= 0.15 - 1e-12 and max(masses) <= 0.3 + 1e-12
    press = gym.make("DLRHit/FingerPress-v0", level=2).unwrapped
    tilts, targets = [], []
    for seed in range(20):
        press.reset(seed=seed)
        pad = press.data.xmat[press._tip_body].reshape(3, 3)[:, 1]
        tilts.append(np.degrees(np.arccos(np.clip(-pad @ press.surface_normal, -1, 1))))
        targets.append(press.target_force)
    assert max(tilts) <= 25.0 + 1e-6 and max(tilts) > 15.0  # beyond level 0's 15°
    assert 5.0 <= min(targets) and max(targets) <= 7.5


def _level_rows() -> list[dict]:
    return [json.loads(line) for line in LEVELS.read_text().splitlines()]


def test_the_level_table_is_complete_and_reported_on_the_test_range():
    rows = {(r["task"], r["level"]): r for r in _level_rows()}
    for task in CONTACT:
        top = env_class(env_id(task)).max_level
        assert {lv for t, lv in rows if t == task} == set(range(top + 1))
        for level in range(top + 1):
            r = rows[task, level]
            assert r["first_seed"] == TEST_SEEDS[0] and len(r["scripted_successes"]) == r["episodes"] >= 100
            assert r["scripted"] == pytest.approx(np.mean(r["scripted_successes"]))
        hard = rows[task, top]
        assert hard["scripted"] <= 0.5, task  # the unchanged scripted controller fails at the top level ...
        assert hard["tuned"] > hard["scripted"] and hard["tuned"] > 0.3, task  # ... a strategy it lacks does not


@pytest.mark.parametrize("task", CONTACT)
def test_the_level_table_replays(task):
    """The first test episodes of the top level replay the recorded scripted outcomes: all of them on the row's
    platform, all but one elsewhere (another CPU's rounding can tip a marginal episode)."""
    top = env_class(env_id(task)).max_level
    row = next(r for r in _level_rows() if r["task"] == task and r["level"] == top)
    env = gym.make(env_id(task), **task_env_kwargs(task, {"level": top}))
    policy = scripted_policy(env)
    got = [bool(run_episode(env, policy, TEST_SEEDS[k]).success) for k in range(3)]
    same = np.equal(got, row["scripted_successes"][:3])
    assert same.all() if strict(row.get("platform"), fingerprint()) else same.sum() >= 2, (got, row.get("platform"))


def test_the_validation_and_test_ranges_are_disjoint():
    assert not set(VALIDATION_SEEDS) & set(TEST_SEEDS)
    training = set(range(0, 10)) | set(range(10_000, 10_010)) | set(range(20_000, 21_000))  # runs' own seeds
    assert not training & (set(VALIDATION_SEEDS) | set(TEST_SEEDS))


def test_a_zero_residual_is_the_scripted_controller_and_a_correction_is_scaled():
    make = dict(task_env_kwargs("FingerPress", {"level": 1}))
    plain = gym.make("DLRHit/FingerPress-v0", **make)
    scripted = run_episode(plain, scripted_policy(plain), seed=3)
    wrapped = ResidualAction(gym.make("DLRHit/FingerPress-v0", **make), scale=0.3)
    zero = run_episode(wrapped, lambda obs: np.zeros(wrapped.action_space.shape), seed=3)
    assert zero.rewards == scripted.rewards and zero.success == scripted.success
    obs, _ = wrapped.reset(seed=3)
    base = obs[wrapped.observation_layout["base_action"]]
    assert wrapped.observation_space.contains(obs) and obs.size == plain.observation_space.shape[0] + base.size
    assert np.array_equal(base, np.asarray(scripted.actions[0], float))
    correction = np.full(wrapped.action_space.shape, 0.5)
    wrapped.step(correction)  # x_d moves by the base's step plus 0.3 · 0.5 of the largest step per axis
    env = wrapped.unwrapped
    executed = np.clip(base + 0.3 * correction, -1, 1)
    expected = env.target_from_action(executed[:3].reshape(1, 3), np.asarray(scripted.infos[0]["x_d"]))
    assert np.allclose(env.controller.x_d, expected, atol=1e-12)


def test_an_integrated_offset_starts_at_the_scripted_controller_and_moves_x_d_by_its_sum():
    """With ``max_offset`` a zero correction is the scripted controller; a constant one moves x_d away from the
    scripted x_d by the sum of its steps, up to ``max_offset``, per axis."""
    make = task_env_kwargs("FingerSlide", {"level": 2})
    plain = gym.make("DLRHit/FingerSlide-v0", **make)
    scripted = run_episode(plain, scripted_policy(plain), seed=4)
    wrapped = ResidualAction(gym.make("DLRHit/FingerSlide-v0", **make), scale=0.5, max_offset=0.004)
    zero = run_episode(wrapped, lambda obs: np.zeros(wrapped.action_space.shape), seed=4)
    assert zero.rewards == scripted.rewards
    env = wrapped.unwrapped
    obs, _ = wrapped.reset(seed=4)
    push = np.zeros(wrapped.action_space.shape)
    push[:3] = (1.0, -0.4, 0.0)  # +x at 0.5 · 5 mm = 2.5 mm per step: capped at 4 mm after 2 steps
    for k in range(1, 5):
        base = obs[wrapped.observation_layout["base_action"]]
        before = env.controller.x_d.copy()
        base_x_d = env.target_from_action(base.reshape(1, -1)[:, :3], before)
        obs, *_ = wrapped.step(push)
        offset = np.clip(np.array([2.5e-3, -1e-3, 0.0]) * k, -0.004, 0.004)
        assert np.allclose(obs[wrapped.observation_layout["residual_offset"]], offset / 0.004, atol=1e-12)
        want = np.clip(base_x_d + offset, before - env.max_target_step, before + env.max_target_step)
        assert np.allclose(env.controller.x_d, np.clip(want, env.box_lo, env.box_hi), atol=1e-12), k


@pytest.mark.parametrize("scale", [0, -0.1, 2.5, float("nan"), "big"])
def test_a_bad_residual_scale_is_a_value_error(scale):
    with pytest.raises(ValueError, match=r"residual scale must be a number in \(0, 2\]"):
        ResidualAction(gym.make("DLRHit/FingerPress-v0"), scale=scale)


def _residual_run(out, steps: int, eval_episodes: int, algo: dict, env_kwargs: dict):
    """A short residual SAC run on FingerPress, evaluated at its start and its end."""
    from dlrhit_gym.rl.training import train

    return train(
        "FingerPress",
        steps=steps,
        out=out,
        eval_every=steps,
        eval_episodes=eval_episodes,
        progress_bar=False,
        algo_kwargs=algo,
        env_kwargs=env_kwargs,
        residual=0.3,
        command="pytest",
    )


@pytest.mark.rl
def test_a_residual_run_starts_as_the_scripted_controller_and_evaluates_so(tmp_path):
    """Before its first gradient step a residual run's policy is the scripted controller: its evaluation at
    step 0, and ``dlrhit-gym evaluate`` of its saved model, score what the scripted controller scores."""
    from dlrhit_gym.rl.evaluation import evaluate

    kw = {"level": 1}
    algo = {"learning_starts": 1000, "batch_size": 32, "buffer_size": 2000}
    out = _residual_run(tmp_path, 150, 2, algo, kw)
    assert json.loads((out / "residual.json").read_text()) == {"base": "scripted", "scale": 0.3, "max_offset": None}
    ev = np.load(out / "evaluations.npz")
    assert ev["timesteps"][0] == 0 and len(ev["timesteps"]) == 2
    model = evaluate("FingerPress", policy=out / "model.zip", episodes=2, seed=TEST_SEEDS[0], env_kwargs=kw)
    script = evaluate("FingerPress", scripted=True, episodes=2, seed=TEST_SEEDS[0], env_kwargs=kw)
    assert model["episode_returns"] == script["episode_returns"]


def _json_line(capsys) -> dict:
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_level_on_the_command_line_reaches_the_env_and_the_record(capsys):
    from dlrhit_gym.cli import main

    argv = ["evaluate", "FingerPress", "--scripted", "--episodes", "2", "--seed", str(TEST_SEEDS[0]), "--json"]
    assert main([*argv, "--level", "2"]) == 0
    got = _json_line(capsys)
    assert got["env_kwargs"]["level"] == 2 and 5.0 <= got["metrics"]["target_force"] <= 7.5
    row = next(r for r in _level_rows() if r["task"] == "FingerPress" and r["level"] == 2)
    assert got["episode_successes"] == row["scripted_successes"][:2]
    assert main([*argv, "--env-kwargs", "level=2"]) == 0  # the same as the keyword argument
    assert _json_line(capsys)["episode_returns"] == got["episode_returns"]
    with pytest.raises(SystemExit) as e:
        main([*argv, "--level", "5"])
    assert e.value.code == 2 and "from 0 to FingerPressEnv.max_level = 3, got 5" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main([*argv, "--level", "1", "--env-kwargs", "level=2"])
    assert e.value.code == 2 and "disagree" in capsys.readouterr().err


@pytest.mark.rl
def test_a_level_without_a_shipped_agent_is_a_clear_error(capsys):
    from dlrhit_gym.cli import main
    from dlrhit_gym.rl.tasks import shipped_levels

    assert 0 in shipped_levels("FingerPress")
    missing = next(k for k in range(3) if k not in shipped_levels("FingerPress"))
    with pytest.raises(SystemExit) as e:
        main(["evaluate", "FingerPress", "--baseline", "--level", str(missing), "--episodes", "1"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and f"at level {missing}" in err and str(shipped_levels("FingerPress")) in err


@pytest.mark.rl
def test_residual_runs_refuse_demonstrations_and_ppo(tmp_path):
    from dlrhit_gym.rl.training import train

    for kw in ({"demos": "scripted"}, {"algo": "ppo"}):
        with pytest.raises(ValueError, match="residual runs train SAC without --demos"):
            train("FingerPress", steps=10, out=tmp_path, progress_bar=False, residual=0.3, **kw)


@pytest.mark.rl
def test_a_residual_run_freezes_its_observation_statistics_once_learning_starts(tmp_path):
    """The standardisation's running statistics count one observation per step until ``learning_starts``
    (here 50, within the first 75-step episode: the reset's and 50 steps'), then stay: a policy whose inputs
    keep being re-standardised changes without a gradient step."""
    import pickle

    algo = {"learning_starts": 50, "batch_size": 16, "buffer_size": 500}
    out = _residual_run(tmp_path, 120, 1, algo, {"level": 2})
    with open(out / "vecnormalize.pkl", "rb") as f:
        count = pickle.load(f).obs_rms.count
    assert count == pytest.approx(1 + 50, abs=0.01)


def _level_agents() -> list[Path]:
    root = Path(__file__).parents[1] / "agents"
    return sorted(p.parent for p in root.glob("*/level-*/model.zip"))


@pytest.mark.parametrize("folder", _level_agents(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_a_shipped_level_agent_climbs_from_the_scripted_level_and_beats_it_by_30_points(folder):
    """The shipped run's learning curve starts at the scripted controller's level (a residual run's step-0
    evaluation), never falls below it by more than two binomial standard deviations, and ends above it; on
    the test episodes (``evaluation.json``) the agent succeeds at least 30 points more often than the scripted
    controller on the same episodes (the level table)."""
    task, level = folder.parent.name, int(folder.name.split("-")[1])
    curve = np.genfromtxt(folder / "learning_curve.csv", delimiter=",", names=True)
    episodes = json.loads((folder / "summary.json").read_text())["final_evaluation"]["episodes"]
    assert curve["timesteps"][0] == 0
    p0 = curve["success_rate"][0]
    sd = np.sqrt(max(p0 * (1 - p0), 1e-12) / episodes)
    assert np.all(curve["success_rate"] >= p0 - 2 * sd) and curve["success_rate"][-1] > p0
    recorded = json.loads((folder / "evaluation.json").read_text())
    row = next(r for r in _level_rows() if r["task"] == task and r["level"] == level)
    assert recorded["seeds"][0] == row["first_seed"] == TEST_SEEDS[0] and recorded["episodes"] == row["episodes"]
    assert recorded["success_rate"] >= row["scripted"] + 0.3


def test_the_scripted_settings_are_checked_and_set():
    env = gym.make("DLRHit/FingerPress-v0")
    policy = scripted_policy(env)
    assert set(policy.parameters()) >= {"gain", "touch_depth", "stiffness"}
    assert policy.configure({"gain": 0.1}) is policy and policy.gain == 0.1
    assert type(policy).gain == 0.5  # the class keeps its default
    for bad, match in (({"gian": 0.1}, "has no setting 'gian'; it has"), ({"gain": float("nan")}, "finite number"),
                       ({"gain": True}, "finite number")):  # fmt: skip
        with pytest.raises(ValueError, match=match):
            scripted_policy(env).configure(bad)
    reach = scripted_policy(gym.make("DLRHit/HandReach-v0"))
    with pytest.raises(ValueError, match="move_steps must be a whole number"):
        reach.configure({"move_steps": 2.5})
    assert reach.configure({"move_steps": 10.0}).move_steps == 10 and isinstance(reach.move_steps, int)


def test_a_residual_on_configured_settings_starts_at_that_controller():
    """``base_settings`` change the controller under the corrections: a zero residual replays the scripted
    controller with those settings, not the default one."""
    make = task_env_kwargs("FingerPress", {"level": 2})
    plain = gym.make("DLRHit/FingerPress-v0", **make)
    gentle = run_episode(plain, scripted_policy(plain).configure({"gain": 0.1}), seed=5)
    default = run_episode(plain, scripted_policy(plain), seed=5)
    wrapped = ResidualAction(gym.make("DLRHit/FingerPress-v0", **make), base_settings={"gain": 0.1})
    zero = run_episode(wrapped, lambda obs: np.zeros(wrapped.action_space.shape), seed=5)
    assert zero.rewards == gentle.rewards and zero.rewards != default.rewards


@pytest.mark.rl
def test_a_residual_run_records_its_base_settings_and_evaluation_applies_them(tmp_path):
    from dlrhit_gym.rl.evaluation import evaluate
    from dlrhit_gym.rl.training import train

    kw = {"level": 2}
    algo = {"learning_starts": 1000, "batch_size": 32, "buffer_size": 2000}
    run = {"eval_every": 100, "eval_episodes": 1, "progress_bar": False, "algo_kwargs": algo, "env_kwargs": kw}
    out = train("FingerPress", steps=100, out=tmp_path, residual=0.3, residual_base={"gain": 0.1}, **run)
    assert json.loads((out / "residual.json").read_text())["base_settings"] == {"gain": 0.1}
    model = evaluate("FingerPress", policy=out / "model.zip", episodes=2, seed=TEST_SEEDS[0], env_kwargs=kw)
    env = gym.make("DLRHit/FingerPress-v0", **task_env_kwargs("FingerPress", kw))
    gentle = [run_episode(env, scripted_policy(env).configure({"gain": 0.1}), s).total_reward for s in TEST_SEEDS[:2]]
    assert model["episode_returns"] == pytest.approx(gentle, rel=1e-6)
    with pytest.raises(ValueError, match="residual_base needs residual"):
        train("FingerPress", steps=10, out=tmp_path / "x", progress_bar=False, residual_base={"gain": 0.1})


@pytest.mark.rl
@pytest.mark.parametrize("warmup", [0, 10_000])
def test_the_critic_warmup_holds_the_actor_at_the_scripted_controller(tmp_path, monkeypatch, warmup):
    """With ``[residual] critic_warmup_steps`` beyond the run, the critic learns and the actor's mean layer stays
    zero (the policy the scripted controller) and its exploration at ``initial_std``; without, the first
    gradient steps move both."""
    import math

    import torch

    import dlrhit_gym.rl.training as training

    cfg = training.load_config("FingerPress")
    cfg["residual"] = {**cfg.get("residual", {}), "critic_warmup_steps": warmup, "initial_std": 0.1}
    monkeypatch.setattr(training, "load_config", lambda task: cfg)
    out = _residual_run(tmp_path, 120, 1, {"learning_starts": 50, "batch_size": 16, "buffer_size": 500}, {"level": 2})
    from stable_baselines3 import SAC

    model = SAC.load(out / "model.zip", device="cpu")
    mu = torch.cat([model.actor.mu.weight.ravel(), model.actor.mu.bias.ravel()])
    assert bool((mu == 0).all()) == (warmup > 0)
    log_std = model.actor.log_std
    held = bool((log_std.weight == 0).all()) and bool(torch.allclose(log_std.bias, torch.tensor(math.log(0.1))))
    assert held == (warmup > 0)

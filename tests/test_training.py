"""Baseline agents: a short smoke training of each algorithm on each task, short runs that still evaluate and
report, PPO within its step budget, policies on the wrong task, and the shipped policies."""

from __future__ import annotations

import json
import shlex
from importlib import resources

import gymnasium as gym
import numpy as np
import pytest
from reproduction import EPS, strict

from dlrhit_gym.cli import main
from dlrhit_gym.rl.evaluation import evaluate
from dlrhit_gym.rl.extras import set_threads
from dlrhit_gym.rl.tasks import ALGOS, TASKS, baseline_path, load_config, task_name
from dlrhit_gym.rl.training import ppo_rollout, train, training_summary

SMOKE = {
    "sac": {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000},
    "ppo": {"n_steps": 64, "batch_size": 32},
}


def _smoke_train(task: str, algo: str, out):
    """192 steps of ``algo`` on ``task`` with the small SMOKE settings, evaluated twice on one episode."""
    return train(
        task,
        algo,
        steps=192,
        seed=0,
        out=out,
        eval_every=96,
        eval_episodes=1,
        progress_bar=False,
        algo_kwargs=SMOKE[algo],
        command="pytest",
        backend="sb3",  # the SB3 path (auto takes SBX where the jax extra is installed: tests/test_training_jax.py)
    )


@pytest.mark.rl
@pytest.mark.parametrize("algo", ALGOS)
@pytest.mark.parametrize("task", TASKS)
def test_smoke_training_runs_and_saves(task, algo, tmp_path):
    out = _smoke_train(task, algo, tmp_path)
    for name in ("model.zip", "evaluations.npz", "learning_curve.csv", "learning_curve.png", "command.txt"):
        assert (out / name).exists(), name
    assert any((out / "tb").iterdir())  # TensorBoard events
    curve = np.genfromtxt(out / "learning_curve.csv", delimiter=",", names=True)
    assert np.all(np.isfinite(curve["mean_return"]))
    # evaluate's return and success are those of the saved model rolled out by SB3's own loading code
    res = evaluate(task, policy=out / "model.zip", episodes=1, seed=5)
    returned, success = _rollout_with_sb3(task, out, algo, seed=5)
    assert res["episode_returns"] == [returned] and res["episode_successes"] == [success]
    assert res["success_rate"] == float(success) and res["mean_return"] == returned
    # SAC on the goal-conditioned HandReach learns from HER's relabelled goals (its replay buffer class)
    from stable_baselines3.common.save_util import load_from_zip_file

    buffer = load_from_zip_file(out / "model.zip", device="cpu")[0].get("replay_buffer_class")
    uses_her = buffer is not None and buffer.__name__ == "HerReplayBuffer"
    assert uses_her == (algo == "sac" and task == "HandReach")


def _rollout_with_sb3(task: str, run, algo: str, seed: int) -> tuple[float, bool]:
    """Return and success of one episode of ``run``'s model.zip, loaded and normalised by SB3 directly."""
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    env = gym.make(f"DLRHit/{task}-v0", **load_config(task).get("env", {}))
    model = {"sac": SAC, "ppo": PPO}[algo].load(run / "model.zip", env=env, device="cpu")
    norm = (lambda o: o) if not (run / "vecnormalize.pkl").exists() else None
    if norm is None:
        vn = VecNormalize.load(str(run / "vecnormalize.pkl"), DummyVecEnv([lambda: env]))
        vn.training = False
        norm = vn.normalize_obs
    obs, _ = env.reset(seed=seed)
    total, done, info = 0.0, False, {}
    while not done:
        obs, reward, terminated, truncated, info = env.step(model.predict(norm(obs), deterministic=True)[0])
        total += float(reward)
        done = terminated or truncated
    return total, bool(info["is_success"])


def test_motor_work_is_zero_at_rest_and_positive_in_motion(monkeypatch):
    """Motor work Σ|τ_m||Δθ| of a policy that keeps x_d where it is (delta mode, zero action) is that of
    holding still: the motors barely turn, so it is under a hundredth of the scripted reach's, which moves
    the fingertip by at least a centimetre."""
    import dlrhit_gym.rl.evaluation as ev
    from dlrhit_gym.rl.policies import Actor

    moving = ev.evaluate("FingerReach", scripted=True, episodes=1, seed=3)["metrics"]["motor_work_j"]
    monkeypatch.setattr(ev, "make_actor", lambda task, env, *a: Actor(lambda obs: np.zeros(env.action_space.shape)))
    kw = {"target_mode": "delta"}
    still = ev.evaluate("FingerReach", scripted=True, episodes=1, seed=3, env_kwargs=kw)["metrics"]["motor_work_j"]
    assert moving > 0.0 and still < 0.01 * moving


@pytest.mark.rl
def test_tallies_are_scaled_by_their_bounds_not_by_running_statistics(tmp_path):
    """A trained policy sees FingerPress's hold and peak tallies on [0, 1] (0 at reset, 1 at a full hold and
    at the force limit), whatever the exploration's statistics; the other components are standardised by
    the run's running statistics (a finger's motor positions are not centred on 0 rad)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    out = _smoke_train("FingerPress", "sac", tmp_path)
    env = gym.make("DLRHit/FingerPress-v0", **load_config("FingerPress")["env"])
    u, layout = env.unwrapped, env.unwrapped.observation_layout
    vn = VecNormalize.load(str(out / "vecnormalize.pkl"), DummyVecEnv([lambda: env]))
    obs, _ = env.reset(seed=0)
    full = obs.copy()
    full[layout["hold_estimate"]], full[layout["peak_force_estimate"]] = u.hold_seconds, u.force_limit
    scaled = vn.normalize_obs(np.stack([obs, full]))
    for name in u.tally_components:
        np.testing.assert_allclose(scaled[:, layout[name]].ravel(), [0.0, 1.0], atol=1e-6)
    motor = layout["index/motor_position"]
    assert np.all(np.abs(vn.obs_rms.mean[motor]) > 1e-3) and not np.allclose(vn.obs_rms.var[motor], 1.0)


def test_bad_arguments():
    with pytest.raises(ValueError, match="task"):
        train("Juggle")
    with pytest.raises(ValueError, match="algo"):
        train("FingerReach", "ddpg")
    with pytest.raises(ValueError, match="exactly one"):
        evaluate("FingerReach")
    with pytest.raises(ValueError, match="threads"):
        set_threads(0)


def test_task_names_and_ids():
    for name in ("HandReach", "handreach", "DLRHit/HandReach-v0", "dlrhit_gym:DLRHit/HandReach-v0"):
        assert task_name(name) == "HandReach"
    for bad, msg in (("DLRHit/Juggle-v0", "one of FingerReach"), ("other:DLRHit/HandReach-v0", "dlrhit_gym"),
                     ("HandReachDense", "no training config")):  # fmt: skip
        with pytest.raises(ValueError, match=msg):
            task_name(bad)


@pytest.mark.rl
def test_short_cli_run_evaluates_checkpoints_and_reports(tmp_path, capsys):
    """A run far shorter than the config's evaluation period (5000) still evaluates five times (the last at
    its end), checkpoints with the observation statistics, and ends with the success rate and return."""
    out = tmp_path / "run"
    argv = ["train", "DLRHit/FingerReach-v0", "--steps", "200", "--eval-episodes", "1", "--no-progress"]
    argv += ["--backend", "sb3"]
    argv += ["--env-kwargs", "success_distance=0.003"]
    assert main([*argv, "--out", str(out)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) <= 6 and max(map(len, lines)) < 300  # nothing enormous
    assert "success rate" in lines[-1] and "mean return" in lines[-1] and "200 steps" in lines[-1]
    assert np.load(out / "evaluations.npz")["timesteps"].tolist() == [40, 80, 120, 160, 200]
    assert (out / "learning_curve.png").exists() and len((out / "learning_curve.csv").read_text().splitlines()) == 6
    assert (out / "checkpoints" / "model_200_steps.zip").exists()
    assert (out / "checkpoints" / "model_vecnormalize_200_steps.pkl").exists()
    summary = training_summary(out)
    assert summary["steps"] == 200 and summary["final_evaluation"]["timesteps"] == 200
    assert summary["env_kwargs"]["success_distance"] == 0.003  # --env-kwargs reached the training envs
    res = evaluate("FingerReach", policy=out / "checkpoints" / "model_200_steps.zip", episodes=1)
    assert res["normalization"].endswith("model_vecnormalize_200_steps.pkl")  # the checkpoint's own statistics
    # best_model.zip: the evaluation of the highest success rate, ties broken by return, the first of equals
    ev = np.load(out / "evaluations.npz")
    keys = list(zip(ev["successes"].mean(axis=1), ev["results"].mean(axis=1), strict=True))
    best = ev["timesteps"][max(range(len(keys)), key=lambda i: (keys[i], -i))]
    from stable_baselines3 import SAC

    chosen = SAC.load(out / "best_model.zip", device="cpu").policy.state_dict()
    saved = SAC.load(out / "checkpoints" / f"model_{best}_steps.zip", device="cpu").policy.state_dict()
    assert all(np.array_equal(chosen[k].numpy(), saved[k].numpy()) for k in chosen)
    res = evaluate("FingerReach", policy=out / "best_model.zip", episodes=1)
    assert res["normalization"].endswith("best_vecnormalize.pkl")


@pytest.mark.rl
def test_gradient_steps_keep_one_update_per_env_step_over_several_envs(tmp_path, capsys):
    """SB3's gradient steps follow each step of all envs together: with --n-envs 2 the plan says the
    config's one update per env step halves; --gradient-steps 2 gives it back, and reaches the model."""
    from stable_baselines3 import SAC

    argv = ["train", "FingerReach", "--steps", "20", "--n-envs", "2", "--eval-episodes", "1", "--no-progress"]
    argv += ["--backend", "sb3"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    assert (
        "SAC: 0.5 gradient steps per env step over the 2 envs; --gradient-steps 2 makes it 1" in capsys.readouterr().out
    )
    assert main([*argv, "--gradient-steps", "2", "--out", str(tmp_path / "b")]) == 0
    assert "SAC: 1 gradient step per env step over the 2 envs\n" in capsys.readouterr().out
    assert SAC.load(tmp_path / "b" / "model.zip", device="cpu").gradient_steps == 2
    with pytest.raises(SystemExit):
        main(["train", "FingerReach", "--algo", "ppo", "--gradient-steps", "2", "--out", str(tmp_path / "c")])
    assert "--gradient-steps is SAC's" in capsys.readouterr().err


@pytest.mark.rl
def test_the_last_evaluation_and_checkpoint_are_at_the_end(tmp_path):
    out = train(
        "FingerPress", "sac", steps=150, out=tmp_path, eval_every=100, eval_episodes=1, progress_bar=False,
        algo_kwargs=SMOKE["sac"], command="pytest", backend="sb3",
    )  # fmt: skip
    assert np.load(out / "evaluations.npz")["timesteps"].tolist() == [100, 150]
    assert sorted(p.name for p in (out / "checkpoints").glob("*.zip")) == ["model_100_steps.zip", "model_150_steps.zip"]


@pytest.mark.rl
def test_ppo_runs_exactly_the_requested_steps(tmp_path):
    """PPO collects whole rollouts: n_steps (1000 in the config) shrinks so that 2 envs × n_steps divide 300."""
    out = train("FingerReach", "ppo", steps=300, n_envs=2, out=tmp_path, eval_episodes=1, progress_bar=False)
    summary = training_summary(out)
    assert summary["steps"] == 300
    assert any("n_steps 1000 → 150" in note for note in summary["notes"])
    assert np.load(out / "evaluations.npz")["timesteps"][-1] == 300


@pytest.mark.parametrize(
    "steps, n_envs, n_steps, batch",
    [(1200, 2, 1024, 128), (80000, 1, 1000, 125), (2000, 1, 1024, 128), (1201, 1, 1024, 128), (100, 3, 1024, 128),
     (192, 1, 64, 32), (7, 2, 1024, 128), (60000, 4, 1000, 250)],
)  # fmt: skip
def test_ppo_rollout_fits_the_budget(steps, n_envs, n_steps, batch):
    n, b = ppo_rollout(steps, n_envs, n_steps, batch)
    rollout = n * n_envs
    assert 2 <= n <= n_steps and 2 <= b <= batch and rollout % b == 0  # no truncated mini-batch
    assert rollout <= max(steps, 2 * n_envs)
    if steps % n_envs == 0 and steps // n_envs <= 2 * n_steps:
        assert -steps % rollout < n_envs * 8  # whole rollouts end (nearly) at the budget
    if steps % (n_steps * n_envs) == 0:
        assert (n, b) == (n_steps, batch)  # a budget the config already divides keeps it


@pytest.mark.rl
def test_threads_are_set(tmp_path):
    import torch

    before = torch.get_num_threads()
    try:
        for n in (2, 1, 3):
            set_threads(n)
            assert torch.get_num_threads() == n
    finally:
        torch.set_num_threads(before)


@pytest.mark.rl
def test_adam_kernels_make_sb3s_updates_bit_for_bit_or_rounded_differently(tmp_path):
    """The Adam kernel swaps the code of the optimisers' step, not the update.  From the same initial weights and
    the same batches of one replay buffer, 100 SAC gradient steps with the run's ``policy_kwargs``: the default
    multi-tensor Adam of :func:`use_adam_kernel` ends at SB3's own weights (torch's loop over the parameters) bit
    for bit; the fused one at weights equal to rounding, here 1e-7 apart at most, where a 10 % change of the
    learning rate moves them by 2e-2.  A run with the fused one says so, and its saved model has the fused
    optimisers; PPO keeps SB3's own Adam epsilon (1e-5) beside the kernel."""
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed

    from dlrhit_gym.rl.training import Plan, use_adam_kernel

    set_threads(1)
    env = gym.make("DLRHit/FingerReach-v0")
    env.action_space.seed(0)
    rng = np.random.default_rng(0)  # observations of a standardised scale, as training's normaliser makes them
    shape = env.observation_space.shape
    data = [
        (rng.uniform(-1, 1, shape).astype(np.float32), env.action_space.sample(), rng.normal(size=1))
        for _ in range(200)
    ]
    weights = {}
    for kernel in ("sb3", "foreach", "fused"):
        plan = Plan(100, 100, 1, {**load_config("FingerReach")["sac"], **SMOKE["sac"]})
        if kernel != "sb3":
            use_adam_kernel(plan, "sac", fused=kernel == "fused")
        model = SAC("MlpPolicy", env, seed=0, device="cpu", **plan.hyper)
        assert model.actor.optimizer.defaults["foreach"] is (True if kernel == "foreach" else None)
        model.set_logger(configure(None, []))
        for obs, action, reward in data:
            model.replay_buffer.add(obs, obs, action, reward, np.array([0.0]), [{}])
        set_random_seed(0)
        model.train(gradient_steps=100, batch_size=32)
        weights[kernel] = torch.cat([p.detach().flatten() for p in model.policy.parameters()])
    assert torch.equal(weights["foreach"], weights["sb3"])
    assert not torch.equal(weights["fused"], weights["sb3"])  # another kernel's rounding ...
    torch.testing.assert_close(weights["fused"], weights["sb3"], rtol=1e-4, atol=1e-5)  # ... of the same updates
    plan = Plan(100, 100, 1, {"policy_kwargs": {"net_arch": [8]}})
    use_adam_kernel(plan, "ppo")
    defaults = PPO("MlpPolicy", env, device="cpu", n_steps=8, batch_size=8, **plan.hyper).policy.optimizer.defaults
    assert defaults["eps"] == 1e-5 and defaults["foreach"]
    kw = {"steps": 96, "seed": 0, "eval_every": 96, "eval_episodes": 1, "progress_bar": False, "command": "pytest"}
    out = train("FingerReach", "sac", out=tmp_path, algo_kwargs=SMOKE["sac"], fused_adam=True, backend="sb3", **kw)
    model = SAC.load(out / "model.zip", device="cpu")
    assert model.actor.optimizer.defaults["fused"] and model.critic.optimizer.defaults["fused"]
    assert any("fused Adam" in n for n in json.loads((out / "summary.json").read_text())["notes"])


@pytest.mark.rl
def test_policy_of_another_task_is_a_short_clear_error():
    with pytest.raises(ValueError) as e:
        evaluate("FingerPress", policy=baseline_path("FingerReach"), episodes=1)
    msg = str(e.value)
    press = gym.make("DLRHit/FingerPress-v0").observation_space.shape
    assert "fits DLRHit/FingerReach-v0" in msg and "shape (27,)" in msg and f"shape {press}" in msg
    assert len(msg) < 600  # shapes, not the spaces' bound arrays


def _shipped():
    """(task, folder) of every shipped agent: ``agents/<task>/`` (level 0) and ``agents/<task>/level-<L>/``."""
    root = resources.files("dlrhit_gym.agents")
    folders = ["", *(f"level-{k}" for k in range(1, 3))]
    return [(t, f) for t in TASKS for f in folders if (root / t / f / "evaluation.json").is_file()]


CHAOS_RTOL = 1e-3
"""An episode whose return moves by more than this (relative) when every action is nudged by one ulp is
chaotic: another platform's rounding, of the same size, gives it another trajectory."""
NUDGE_FACTOR = 100
"""Another platform's return may differ from the recorded one by this many times what the one-ulp nudge of
every action moves it: both are a rounding-size perturbation at every step (torch's float32 kernels round
an action by an ulp or two; numpy's dot products an observation by one float64 ulp), the factor covers the
few ulps and the different places."""


def _evaluate_again(argv: list[str], capsys) -> dict:
    assert main(argv[1:]) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def _binomial_interval(n: int, p: float, alpha: float = 1e-3) -> tuple[int, int]:
    """The successes out of ``n`` episodes of rate ``p`` outside which a count falls with probability ≤ alpha."""
    from math import comb

    pmf = [comb(n, k) * p**k * (1 - p) ** (n - k) for k in range(n + 1)]
    lo = next(k for k in range(n + 1) if sum(pmf[: k + 1]) > alpha / 2)
    hi = next(k for k in range(n, -1, -1) if sum(pmf[k:]) > alpha / 2)
    return lo, hi


@pytest.mark.rl
@pytest.mark.parametrize(("task", "folder"), _shipped())
def test_shipped_baseline_reproduces_its_recorded_evaluation(task, folder, capsys, monkeypatch):
    """``agents/<task>/[level-<L>/]evaluation.json`` is what its recorded command prints: the same keys,
    aggregates that are those of its per-episode records, and, run again on its first 10 episodes, the same
    episodes.  Bit for bit on the recording's platform (evaluation is deterministic).  Elsewhere each episode is
    run a second time with every action nudged by one ulp: where that moves the return by less than
    :data:`CHAOS_RTOL`, the episode must give the recorded success and, on the same versions (another CPU), a
    return within :data:`NUDGE_FACTOR` times the nudge's effect; the chaotic rest must give a success count
    within the binomial interval of the recorded rate."""
    from dlrhit_gym.fingerprint import differences, fingerprint
    from dlrhit_gym.rl import evaluation as evaluation_module
    from dlrhit_gym.rl.policies import Actor

    recorded = json.loads((resources.files("dlrhit_gym.agents") / task / folder / "evaluation.json").read_text())
    assert recorded["env_kwargs"].get("level", 0) == (int(folder.split("-")[1]) if folder else 0)
    argv = shlex.split(recorded["command"])
    assert argv[:4] == ["dlrhit-gym", "evaluate", task, "--baseline"] and argv[-1] == "--json"
    n, episodes = 10, recorded["episodes"]
    assert len(recorded["episode_returns"]) == len(recorded["episode_successes"]) == episodes
    assert recorded["success_rate"] == np.mean(recorded["episode_successes"])
    assert recorded["mean_return"] == pytest.approx(np.mean(recorded["episode_returns"]), rel=1e-12)
    argv[argv.index("--episodes") + 1] = str(n)
    got = _evaluate_again(argv, capsys)
    assert sorted(got) == sorted(recorded)
    assert got["env_kwargs"] == recorded["env_kwargs"] and got["seeds"][0] == recorded["seeds"][0]
    want_r, want_s = np.array(recorded["episode_returns"][:n]), np.array(recorded["episode_successes"][:n])
    was, here = recorded.get("platform"), fingerprint(with_rl=True)
    if strict(was, here):
        assert got["episode_returns"] == list(want_r) and got["episode_successes"] == list(want_s)
        return
    make_actor = evaluation_module.make_actor

    def nudged(*args, **kwargs):
        actor = make_actor(*args, **kwargs)

        def act(obs):
            action = np.asarray(actor(obs))
            return np.nextafter(action, np.inf, dtype=action.dtype)

        return Actor(act, actor.reset, actor.normalization)

    monkeypatch.setattr(evaluation_module, "make_actor", nudged)
    moved = np.abs(np.array(_evaluate_again(argv, capsys)["episode_returns"]) - got["episode_returns"])
    r, s = np.array(got["episode_returns"]), np.array(got["episode_successes"])
    calm = moved <= CHAOS_RTOL * np.abs(r)
    where = differences(was, here)
    assert np.all(np.isfinite(r)), where
    assert np.array_equal(s[calm], want_s[calm]), where
    if (was or {}).get("versions") == here["versions"]:  # another build may also change the physics a little
        tol = NUDGE_FACTOR * moved + 64 * EPS * np.abs(r)
        assert np.all(np.abs(r - want_r)[calm] <= tol[calm]), (r[calm], want_r[calm], tol[calm], where)
    lo, hi = _binomial_interval(int((~calm).sum()), recorded["success_rate"])
    assert lo <= s[~calm].sum() <= hi, (s[~calm], recorded["success_rate"], where)

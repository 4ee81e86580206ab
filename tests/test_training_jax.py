"""The JAX learner (issue 41): which backend trains (``--algo``, ``--backend``, the log), bad input, XLA's
threads, SBX's SAC deterministic with and without the overlap, and SBX models evaluated as SB3's are.  The tests
that train skip without the jax extra (``pip install 'dlrhit-gym[jax]'``)."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys

import numpy as np
import pytest

from dlrhit_gym.rl import backends
from dlrhit_gym.rl.backends import resolve_backend, saved_model
from dlrhit_gym.rl.extras import MissingDependency
from dlrhit_gym.rl.tasks import baseline_path

pytestmark = pytest.mark.rl
SHORT = {"learning_starts": 100, "batch_size": 32, "buffer_size": 2000}
RUN = {"steps": 260, "eval_every": 10**6, "eval_episodes": 1, "progress_bar": False, "command": "pytest"}


@pytest.mark.parametrize(
    "algo, backend, kw, match",
    [
        ("ddpg", "auto", {}, "algo must be one of"),
        ("sac", "torch", {}, "backend must be one of"),
        ("tqc", "sb3", {}, "tqc trains on SBX only.*dlrhit-gym\\[jax\\]"),
        ("ppo", "sbx", {}, "ppo trains on SB3 only"),
        ("sac", "sbx", {"demos": True}, "demonstrations patch SB3's torch internals"),
        ("sac", "sbx", {"residual": True}, "residual actions patch SB3's"),
        ("crossq", "auto", {"demos": True}, "demonstrations train SAC on SB3"),
    ],
)
def test_bad_algorithm_or_backend_names_what_is_accepted(algo, backend, kw, match):
    with pytest.raises(ValueError, match=match):
        resolve_backend(algo, backend, **kw)


def test_auto_takes_sb3_for_what_only_sb3_runs():
    assert resolve_backend("ppo")[0] == "sb3"
    assert resolve_backend("sac", demos=True) == ("sb3", "auto: demonstrations need SB3")
    assert resolve_backend("sac", "sb3") == ("sb3", "SB3 (torch), as asked")


def test_without_the_jax_extra_auto_is_sb3_and_sbx_names_the_extra(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "sbx" else real(name, *a))
    monkeypatch.setitem(sys.modules, "sbx", None)  # import sbx fails
    backend, why = resolve_backend("sac")
    assert backend == "sb3" and "pip install 'dlrhit-gym[jax]'" in why
    for algo, backend in (("sac", "sbx"), ("tqc", "auto"), ("crossq", "sbx")):
        with pytest.raises(MissingDependency, match=r"optional extra 'jax'.*pip install 'dlrhit-gym\[jax\]'"):
            resolve_backend(algo, backend)


def test_overlap_refuses_the_sb3_backend(tmp_path):
    from dlrhit_gym.rl.training import train

    with pytest.raises(ValueError, match="--overlap needs the SBX backend"):
        train("FingerPress", backend="sb3", overlap=True, out=tmp_path, **RUN)


def _configure(threads: str, taskset: bool = False) -> str:
    code = f"from dlrhit_gym.rl.backends import configure_xla; import os; print(configure_xla({threads}))"
    cmd = [sys.executable, "-c", code]
    if taskset:
        cmd = ["taskset", "-c", "0", *cmd]
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    return subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout


def test_xla_on_one_thread_where_asked_or_pinned():
    assert backends.XLA_ONE_THREAD in _configure("1") and "threads 1" in _configure("1")
    assert _configure("None").strip() == "None" or (os.cpu_count() or 1) > len(os.sched_getaffinity(0))
    if (os.cpu_count() or 1) > 1 and subprocess.run(["which", "taskset"], capture_output=True).returncode == 0:
        assert "pinned to 1 of" in _configure("None", taskset=True)


def test_a_shipped_model_is_sb3s():
    assert saved_model(baseline_path("FingerPress")) == ("sb3", "sac")


def test_not_a_model_is_a_clear_error(tmp_path):
    (tmp_path / "x.zip").write_text("nope")
    with pytest.raises(ValueError, match="not a saved Stable-Baselines3 model"):
        saved_model(tmp_path / "x.zip")


def _params(out) -> list[np.ndarray]:
    import jax

    from dlrhit_gym.rl.backends import sbx_class

    model = sbx_class("sac").load(str(out / "model.zip"), device="cpu")
    return [np.asarray(x) for x in jax.tree_util.tree_leaves((model.policy.actor_state, model.policy.qf_state))]


def _same(a, b) -> bool:
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.fixture(scope="module")
def sbx_runs(tmp_path_factory):
    """Two serial and two overlapped SBX SAC runs of one seed (FingerPress, 160 updates each)."""
    pytest.importorskip("sbx")
    from dlrhit_gym.rl.training import train

    root = tmp_path_factory.mktemp("sbx")
    runs = {}
    for name, overlap in (("serial", False), ("serial2", False), ("overlap", True), ("overlap2", True)):
        runs[name] = train("FingerPress", out=root / name, algo_kwargs=SHORT, overlap=overlap, verbose=True, **RUN)
    return runs


def test_sbx_runs_are_deterministic_with_and_without_overlap(sbx_runs):
    serial, overlap = _params(sbx_runs["serial"]), _params(sbx_runs["overlap"])
    assert _same(serial, _params(sbx_runs["serial2"]))
    assert _same(overlap, _params(sbx_runs["overlap2"]))
    assert not _same(serial, overlap)  # acting one update behind is another trajectory


def test_the_summary_and_the_log_say_which_path(sbx_runs, capsys):
    import json

    summary = json.loads((sbx_runs["overlap"] / "summary.json").read_text())
    assert (summary["backend"], summary["overlap"], summary["steps"]) == ("sbx", True, 260)
    assert saved_model(sbx_runs["serial"] / "model.zip") == ("sbx", "sac")
    assert (sbx_runs["serial"] / "vecnormalize.pkl").is_file()


def test_an_sbx_model_evaluates_with_its_statistics(sbx_runs):
    from dlrhit_gym.rl.evaluation import evaluate
    from dlrhit_gym.rl.policies import make_actor

    res = evaluate("FingerPress", policy=sbx_runs["serial"] / "model.zip", episodes=1, seed=3)
    assert res["episodes"] == 1 and np.isfinite(res["mean_return"])
    import gymnasium as gym

    env = gym.make("DLRHit/FingerPress-v0", impedance_mode="variable_kp")
    actor = make_actor("FingerPress", env, sbx_runs["serial"] / "model.zip", {})
    assert actor.normalization is not None and actor.normalization.name == "vecnormalize.pkl"
    env.close()


def test_the_log_names_the_backend(tmp_path, capsys):
    pytest.importorskip("sbx")
    from dlrhit_gym.cli import main

    main(["train", "FingerPress", "--algo", "tqc", "--steps", "110", "--eval-episodes", "1", "--no-progress",
          "--out", str(tmp_path)])  # fmt: skip
    out = capsys.readouterr().out
    assert "learner: auto: SBX (JAX), the fastest path installed" in out
    assert "TQC on DLRHit/FingerPress-v0" in out


def test_crossq_is_sized_for_a_cpu():
    pytest.importorskip("sbx")
    from dlrhit_gym.rl.backends import sbx_class, sbx_hyper
    from dlrhit_gym.rl.tasks import load_config

    hyper, notes = sbx_hyper(sbx_class("crossq"), load_config("FingerPress")["sac"])
    assert "tau" not in hyper and any("no tau" in n for n in notes)
    assert hyper["policy_kwargs"]["net_arch"] == [128, 128]  # actor and critic alike, not a 1024-wide critic
